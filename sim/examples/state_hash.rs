//! Prints a hash of every drone's true state after the hover benchmark's take-off and `secs`
//! simulated seconds, to check that a change to the simulator is bit-identical:
//! `cargo run -p swarmdeck-sim --example state_hash -- [n_drones] [threads] [secs] [stack]`.
//! With `stack`, the drones instead stand in a 0.3 m grid at two heights, motors on a fixed PWM
//! near hover, so the downwash of the upper ones acts on the lower ones.

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(64);
    let threads = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let secs = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(2.0);
    let stack = args.get(4).is_some_and(|s| s == "stack");
    let world = if stack {
        let spawns: Vec<_> = (0..n)
            .map(|i| {
                let (x, y) = ((i % 4) as f32 * 0.3, ((i / 4) % 4) as f32 * 0.3);
                let z = 0.5 + 0.4 * (i / 16) as f32;
                swarmdeck_sim::DroneSpawn::at(swarmdeck_firmware::math::Vec3::new(x, y, z))
            })
            .collect();
        swarmdeck_sim::World::new(swarmdeck_sim::WorldConfig::default(), &spawns)
            .ok()
            .map(|mut w| {
                w.set_threads(threads);
                for i in 0..n {
                    let _ = w.set_motor_override(i, Some([40_000, 40_500, 40_000, 39_500]));
                }
                w
            })
    } else {
        swarmdeck_sim::bench::hover_world(n, threads)
    };
    let Some(mut world) = world else {
        return;
    };
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut mix = |x: u32| {
        h ^= u64::from(x);
        h = h.wrapping_mul(0x0100_0000_01b3);
    };
    let steps = (secs * 1000.0) as u64;
    for _ in 0..steps / 10 {
        world.run_steps(10);
        for i in 0..n {
            if let Some(g) = world.ground_truth(i) {
                let q = g.world_from_body;
                for v in [g.position_m, g.velocity_m_s, g.body_rate_rad_s] {
                    mix(v.x.to_bits());
                    mix(v.y.to_bits());
                    mix(v.z.to_bits());
                }
                for c in [q.w, q.x, q.y, q.z, g.battery_v] {
                    mix(c.to_bits());
                }
            }
            if let Some(t) = world.last_tick_input(i) {
                for v in [t.imu.gyro_rad_s, t.imu.accel_m_s2] {
                    mix(v.x.to_bits());
                    mix(v.y.to_bits());
                    mix(v.z.to_bits());
                }
            }
        }
    }
    println!(
        "{n} drones, {} threads, {secs} s: {h:016x}",
        world.threads()
    );
}
