//! Firmware cost per tick, measured on the real entry point, hovering after a take-off:
//! - `tick_500hz_attitude`: one `Firmware::tick` that runs only the 500 Hz work (IMU, AHRS with
//!   a mocap pose every other tick, attitude control, observer, allocation, PWM);
//! - `tick_500hz_with_position`: the tick that also runs the 100 Hz position step (filters,
//!   force observer, force law, detection, state machine);
//! - `tick_mean`: the mean over one 100 Hz period (5 ticks).
#![allow(
    missing_docs,
    reason = "criterion's macros generate undocumented items"
)]

use criterion::{Criterion, Throughput, black_box, criterion_group, criterion_main};
use std::time::{Duration, Instant};
use swarmdeck_firmware::{
    Command, Firmware, ImuSample, MocapPose, POSITION_DIVIDER, Params, PowerSample, Quat,
    TickInput, Vec3,
};

fn input(k: u32) -> TickInput {
    // A small wobble so the loops do real work; a pose on every other tick (250 Hz).
    let s = (k as f32 * 0.01).sin();
    TickInput {
        imu: ImuSample {
            gyro_rad_s: Vec3::new(0.02 * s, -0.01 * s, 0.005),
            accel_m_s2: Vec3::new(0.1 * s, -0.05 * s, 9.81),
        },
        power: PowerSample {
            battery_v: 3.9,
            current_a: 2.0,
        },
        pose: k.is_multiple_of(2).then_some(MocapPose {
            position_m: Vec3::new(0.001 * s, 0.0, 0.6),
            mocap_from_marker: Quat::from_euler_zyx(0.001 * s, 0.0, 0.0),
        }),
    }
}

fn hovering() -> (Firmware, u32) {
    let mut fw = Firmware::new(Params::full());
    let mut k = 0;
    for _ in 0..50 {
        fw.tick(&input(k));
        k += 1;
    }
    fw.command(Command::Takeoff { height_m: 0.6 })
        .expect("take-off accepted");
    for _ in 0..500 {
        fw.tick(&input(k));
        k += 1;
    }
    (fw, k)
}

/// Times only the ticks for which `timed(tick_index_in_period)` holds; the rest run untimed.
fn bench_ticks(c: &mut Criterion, name: &str, timed: impl Fn(u32) -> bool + Copy) {
    let (mut fw, mut k) = hovering();
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let mut spent = Duration::ZERO;
            let mut done = 0;
            while done < iters {
                // The firmware's own tick counter decides which tick runs the position step.
                let phase = (fw.telemetry().tick + 1) % POSITION_DIVIDER;
                let inp = input(k);
                k += 1;
                if timed(phase) {
                    let start = Instant::now();
                    black_box(fw.tick(black_box(&inp)));
                    spent += start.elapsed();
                    done += 1;
                } else {
                    black_box(fw.tick(black_box(&inp)));
                }
            }
            spent
        })
    });
}

fn firmware_ticks(c: &mut Criterion) {
    bench_ticks(c, "tick_500hz_attitude", |phase| phase != 0);
    bench_ticks(c, "tick_500hz_with_position", |phase| phase == 0);
    let (mut fw, mut k) = hovering();
    let mut group = c.benchmark_group("firmware");
    group.throughput(Throughput::Elements(u64::from(POSITION_DIVIDER)));
    group.bench_function("tick_mean_x5", |b| {
        b.iter(|| {
            for _ in 0..POSITION_DIVIDER {
                black_box(fw.tick(black_box(&input(k))));
                k += 1;
            }
        })
    });
    group.finish();
}

criterion_group!(benches, firmware_ticks);
criterion_main!(benches);
