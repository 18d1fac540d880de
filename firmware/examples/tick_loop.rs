//! `Firmware::tick` in a loop, hovering after a take-off with the `full` controller and a mocap
//! pose every other tick: for instruction counts that do not depend on the machine's load,
//! `valgrind --tool=callgrind target/release/examples/tick_loop 200000`
//! (instructions per tick = total / ticks). Prints the wall time per tick too.

use std::hint::black_box;
use swarmdeck_firmware::{
    Command, Firmware, ImuSample, MocapPose, Params, PowerSample, Quat, TickInput, Vec3,
};

fn main() {
    let ticks: u32 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    let pose = MocapPose {
        position_m: Vec3::ZERO,
        mocap_from_marker: Quat::IDENTITY,
    };
    let input = |pose: Option<MocapPose>| TickInput {
        imu: ImuSample {
            gyro_rad_s: Vec3::new(0.01, 0.0, 0.0),
            accel_m_s2: Vec3::new(0.0, 0.0, 9.81),
        },
        power: PowerSample {
            battery_v: 3.9,
            current_a: 2.0,
        },
        pose,
    };
    let mut fw = Firmware::new(Params::full());
    for _ in 0..10 {
        fw.tick(&input(Some(pose)));
    }
    if let Err(e) = fw.command(Command::Takeoff { height_m: 0.6 }) {
        eprintln!("take-off refused: {e:?}");
        return;
    }
    let start = std::time::Instant::now();
    for i in 0..ticks {
        let pose = if i.is_multiple_of(2) {
            Some(pose)
        } else {
            None
        };
        black_box(fw.tick(black_box(&input(pose))));
    }
    let per_tick = start.elapsed().as_nanos() as f64 / f64::from(ticks.max(1));
    println!("{ticks} ticks, {per_tick:.1} ns per tick");
}
