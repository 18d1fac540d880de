//! Helpers shared by the world-level integration tests (`world.rs`, `plant.rs`, `sensors.rs`):
//! building a world that must be valid, reading a drone's truth, and driving every motor by hand.

use swarmdeck_sim::{DroneSpawn, GroundTruth, World, WorldConfig};

/// A world from a configuration the test knows to be valid.
pub fn world(config: WorldConfig, spawns: &[DroneSpawn]) -> World {
    World::new(config, spawns).expect("valid config")
}

/// Drone `i`'s ground truth.
pub fn gt(w: &World, i: usize) -> GroundTruth {
    w.ground_truth(i).expect("drone exists")
}

/// Drives every motor of every drone at `pwm`, whatever the firmware commands.
pub fn overrides(w: &mut World, pwm: [u16; 4]) {
    for i in 0..w.drone_count() {
        w.set_motor_override(i, Some(pwm)).expect("drone exists");
    }
}
