//! Prints a hash of every drone's true state after the hover benchmark's take-off and `secs`
//! simulated seconds, to check that a change to the simulator is bit-identical:
//! `cargo run -p swarmdeck-sim --example state_hash -- [n_drones] [threads] [secs]`.

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(64);
    let threads = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let secs = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(2.0);
    let Some(mut world) = swarmdeck_sim::bench::hover_world(n, threads) else {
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
