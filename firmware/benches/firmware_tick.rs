//! Firmware cost per tick: the 500 Hz attitude tick (AHRS + attitude control + observer +
//! allocation + PWM), the 100 Hz position step (filters, force observer, force law, desired
//! attitude, collision filter), and a whole `Firmware::tick` averaged over a 100 Hz period.
#![allow(
    missing_docs,
    reason = "criterion's macros generate undocumented items"
)]

use criterion::{Criterion, Throughput, black_box, criterion_group, criterion_main};
use swarmdeck_firmware::ahrs::{Ahrs, AhrsGains};
use swarmdeck_firmware::allocation::Allocator;
use swarmdeck_firmware::attitude::{AttitudeController, AttitudeGains};
use swarmdeck_firmware::detect::{CollisionDetector, CollisionGains};
use swarmdeck_firmware::motor::pwm_command;
use swarmdeck_firmware::position::{PositionController, PositionGains, desired_attitude};
use swarmdeck_firmware::{
    Command, Firmware, ImuSample, MocapPose, Params, PowerSample, Quat, TickInput, Vec3,
};

fn attitude_tick(c: &mut Criterion) {
    let p = Params::full();
    let ahrs_gains = AhrsGains {
        kp_acc: p.ahrs_kp_acc,
        kp_mocap: p.ahrs_kp_mocap,
        ki: p.ahrs_ki,
        mocap_delay_updates: 4,
    };
    let gains = AttitudeGains {
        inertia: Vec3::new(p.inertia_xx, p.inertia_yy, p.inertia_zz),
        kp: Vec3::new(p.att_kp_xy, p.att_kp_xy, p.att_kp_z),
        kd: Vec3::new(p.att_kd_xy, p.att_kd_xy, p.att_kd_z),
        alpha: p.att_prefilter_alpha,
        critically_damped: true,
        do_gain: p.att_do_gain,
        do_limit_nm: p.att_do_limit_nm,
        ff_accel: p.att_ff_accel,
    };
    let alloc = Allocator::new(p.arm_m, p.torque_per_thrust_m, p.motor_thrust_max_n);
    let mut ahrs = Ahrs::new_at(Quat::IDENTITY);
    let mut att = AttitudeController::default();
    let q_di = Quat::from_euler_zyx(0.1, -0.05, 0.3);
    let mocap = Quat::from_euler_zyx(0.09, -0.04, 0.31);
    let mut group = c.benchmark_group("firmware");
    group.throughput(Throughput::Elements(1));
    let mut k = 0u32;
    group.bench_function("attitude_tick_500hz", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            // Half the ticks carry a mocap pose (250 Hz poses into the 500 Hz loop).
            let pose = if k.is_multiple_of(2) {
                Some(mocap)
            } else {
                None
            };
            let gyro = Vec3::new(0.01, -0.02, 0.005);
            let accel = Vec3::new(0.1, 0.2, 9.7);
            ahrs.update(
                black_box(gyro),
                black_box(accel),
                black_box(pose),
                &ahrs_gains,
                0.002,
            );
            let tau = att.update(black_box(q_di), ahrs.world_from_body, gyro, &gains, 0.002);
            let a = alloc.allocate(black_box(0.33), tau);
            att.observe(a.torque_nm, gyro, &gains, 0.002);
            let m = a.motor_thrust_n;
            black_box([
                pwm_command(m[0], 3.9, 3.7),
                pwm_command(m[1], 3.9, 3.7),
                pwm_command(m[2], 3.9, 3.7),
                pwm_command(m[3], 3.9, 3.7),
            ])
        })
    });

    let pos_gains = PositionGains {
        mass_kg: p.mass_kg,
        kp: Vec3::new(p.pos_kp_xy, p.pos_kp_xy, p.pos_kp_z),
        kd: Vec3::new(p.pos_kd_xy, p.pos_kd_xy, p.pos_kd_z),
        ki: Vec3::new(p.pos_ki_xy, p.pos_ki_xy, p.pos_ki_z),
        i_limit_m_s: p.pos_i_limit_m_s,
        fdo: Vec3::new(p.pos_fdo_xy, p.pos_fdo_xy, p.pos_fdo_z),
        f_limit_xy_n: p.pos_f_limit_xy_n,
        f_limit_z_n: p.pos_f_limit_z_n,
        fe_limit_n: p.pos_fe_limit_n,
        meas_lead: p.pos_meas_lead,
        pose_latency_s: p.mocap_latency_s,
    };
    let coll_gains = CollisionGains {
        lpf_gain: 20.0,
        hpf_time_s: 0.5,
        textbook_hpf: true,
    };
    let mut pos = PositionController::new(5.0, 30.0, 0.01);
    let mut coll = CollisionDetector::default();
    group.bench_function("position_step_100hz", |b| {
        b.iter(|| {
            pos.observe_force(
                black_box(Vec3::new(0.0, 0.1, 9.8)),
                black_box(Vec3::new(0.0, 0.0, 0.32)),
                &pos_gains,
                0.01,
            );
            coll.update(pos.f_e, &coll_gains, 0.01);
            let f = pos.update(
                black_box(Vec3::new(1.0, 0.0, 0.6)),
                black_box(Vec3::new(0.9, 0.0, 0.6)),
                true,
                &pos_gains,
                0.01,
            );
            black_box((desired_attitude(f, 0.2), coll.detect(0.015)))
        })
    });

    // The whole entry point, hovering, averaged over one 100 Hz period (5 ticks).
    let mut fw = Firmware::new(Params::full());
    let pose = MocapPose {
        position_m: Vec3::ZERO,
        mocap_from_marker: Quat::IDENTITY,
    };
    let input = |pose: Option<MocapPose>| TickInput {
        imu: ImuSample {
            gyro_rad_s: Vec3::ZERO,
            accel_m_s2: Vec3::new(0.0, 0.0, 9.81),
        },
        power: PowerSample {
            battery_v: 3.9,
            current_a: 2.0,
        },
        pose,
    };
    for _ in 0..10 {
        fw.tick(&input(Some(pose)));
    }
    fw.command(Command::Takeoff { height_m: 0.6 })
        .expect("takeoff accepted");
    group.throughput(Throughput::Elements(5));
    group.bench_function("firmware_tick_x5", |b| {
        b.iter(|| {
            for i in 0..5u32 {
                black_box(fw.tick(black_box(&input(if i.is_multiple_of(2) {
                    Some(pose)
                } else {
                    None
                }))));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, attitude_tick);
criterion_main!(benches);
