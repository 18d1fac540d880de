//! Prints a resting drone's state (diagnostics).
use swarmdeck_sim::{DroneSpawn, World, WorldConfig};
fn main() {
    let Ok(mut w) = World::new(WorldConfig::default(), &[DroneSpawn::on_ground(0.0, 0.0)]) else {
        return;
    };
    let _ = w.set_motor_override(0, Some([0; 4]));
    for _ in 0..4 {
        w.run_for(0.5);
        if let Some(g) = w.ground_truth(0) {
            println!(
                "{:?} {:?} {:?} {:?}",
                g.position_m, g.velocity_m_s, g.body_rate_rad_s, g.world_from_body
            );
        }
    }
}
