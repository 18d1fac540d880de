//! Prints one drone's take-off with the firmware in the loop (height and state every 0.5 s).

use swarmdeck_firmware::Command;
use swarmdeck_sim::{DroneSpawn, World, WorldConfig};

fn main() {
    let spawns = [DroneSpawn::on_ground(0.0, 0.0).with_params(swarmdeck_firmware::Params::full())];
    let config = if std::env::args().any(|a| a == "ideal") {
        WorldConfig::ideal()
    } else {
        WorldConfig::default()
    };
    let mut config = config;
    let has = |f: &str| std::env::args().any(|a| a == f);
    if has("nolat") {
        config.mocap.latency_s = 0.0;
    }
    if has("noimu") {
        config.imu = swarmdeck_sim::ImuConfig::ideal();
    }
    if has("nospread") {
        config.plant.thrust_scale = [swarmdeck_sim::Draw::Fixed(1.0); 4];
    }
    if has("nomocap") {
        config.mocap = swarmdeck_sim::MocapConfig::ideal(250);
    }
    if has("fixedmass") {
        config.plant.mass = swarmdeck_sim::MassModel::Fixed(0.033);
    }
    let Ok(mut world) = World::new(config, &spawns) else {
        return;
    };
    world.run_for(0.1);
    println!(
        "takeoff: {:?}",
        world.command(0, Command::Takeoff { height_m: 0.6 })
    );
    for _ in 0..20 {
        world.run_for(0.5);
        if let (Some(gt), Some(fw)) = (world.ground_truth(0), world.firmware(0)) {
            println!(
                "t={:.1} p=({:.3},{:.3},{:.3}) thrust={:.4} V={:.2} I={:.2} state={:?}",
                world.time_s(),
                gt.position_m.x,
                gt.position_m.y,
                gt.position_m.z,
                gt.motor_thrust_n.iter().sum::<f32>(),
                gt.battery_v,
                gt.current_a,
                fw.telemetry().state
            );
        }
    }
    for (t, i, e) in world.drain_events() {
        println!("{t:.3} drone {i}: {}", e.kind.name());
    }
}
