//! Helpers shared by the world-level integration tests (`world.rs`, `plant.rs`, `sensors.rs`,
//! `flight_computer.rs`, `manual_tilt.rs`, `step_dropout.rs`): building a world that must be
//! valid, reading a drone's truth, driving every motor by hand, and one drone taken off to a
//! settled hover.

#![allow(dead_code, reason = "each test binary uses part of these helpers")]

use swarmdeck_firmware::{Command, FlightState, Params};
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

/// One drone on the ground at the origin flying `params` in a world of `config`, taken off to
/// 0.6 m (after 0.5 s on the ground), flying, and given 2 s more to settle.
pub fn hovering_drone(config: WorldConfig, params: Params) -> World {
    let mut w = world(
        config,
        &[DroneSpawn::on_ground(0.0, 0.0).with_params(params)],
    );
    w.run_for(0.5);
    w.command(0, Command::Takeoff { height_m: 0.6 })
        .expect("take-off accepted");
    for _ in 0..1000 {
        w.run_for(0.01);
        if w.firmware(0).map(|f| f.state()) == Some(FlightState::Flying) {
            break;
        }
    }
    w.run_for(2.0);
    w
}
