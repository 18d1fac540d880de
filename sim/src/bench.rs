//! The hover throughput benchmark, shared by `cargo bench`, the examples and any peer
//! comparison: N drones on a 1 m grid take off to 0.6 m and hover, all loops at full rate.
//!
//! Benchmarks may read the clock; the [`World`] never does.

use crate::{DroneSpawn, World, WorldConfig};
use serde::Serialize;
use swarmdeck_firmware::Command;

/// Result of [`run_hover_bench`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimBenchResult {
    /// Which simulator produced it (`"swarmdeck"`).
    pub peer: &'static str,
    /// Number of drones.
    pub n_drones: usize,
    /// Physics rate [Hz].
    pub physics_hz: u32,
    /// Drone physics steps per wall-clock second [1/s].
    pub drone_steps_per_s: f64,
    /// Simulated drone-seconds per wall-clock second [-].
    pub drone_seconds_per_s: f64,
    /// Wall-clock time of the timed part [s].
    pub wall_s: f64,
    /// Worker threads in force.
    pub threads: usize,
    /// How it ran, for the side-by-side table (e.g. `"1 thread"`).
    pub mode: String,
    /// What runs per drone, for the side-by-side table.
    pub control: &'static str,
}

/// A world of `n_drones` resting on a 1 m grid, each commanded to take off to 0.6 m.
///
/// The firmware refuses a take-off before it has a fresh mocap pose, so the world first runs
/// 0.1 s on the ground, then the take-off is commanded.
pub fn hover_world(n_drones: usize, threads: usize) -> Option<World> {
    let side = (n_drones as f64).sqrt().ceil().max(1.0) as usize;
    let spawns: Vec<DroneSpawn> = (0..n_drones)
        .map(|i| {
            DroneSpawn::on_ground((i % side) as f32, (i / side) as f32)
                .with_params(swarmdeck_firmware::Params::full())
        })
        .collect();
    let mut world = World::new(WorldConfig::default(), &spawns).ok()?;
    world.set_threads(threads);
    world.run_for(0.1);
    for i in 0..n_drones {
        // A refused take-off only changes what is measured, not whether it can be.
        let _ = world.command(i, Command::Takeoff { height_m: 0.6 });
    }
    Some(world)
}

/// Hover benchmark: `n_drones` on a 1 m grid take off (`Command::Takeoff { height_m: 0.6 }`),
/// run 1 s untimed, then `secs` simulated seconds timed, on `threads` threads (0 = all cores).
pub fn run_hover_bench(n_drones: usize, threads: usize, secs: f64) -> SimBenchResult {
    let physics_hz = WorldConfig::default().physics_hz;
    let mut empty = SimBenchResult {
        peer: "swarmdeck",
        n_drones,
        physics_hz,
        drone_steps_per_s: 0.0,
        drone_seconds_per_s: 0.0,
        wall_s: 0.0,
        threads: 0,
        mode: String::new(),
        control: "full firmware: AHRS+attitude @500 Hz, position+observers @100 Hz, mocap @250 Hz",
    };
    let Some(mut world) = hover_world(n_drones, threads) else {
        return empty;
    };
    empty.threads = world.threads();
    empty.mode = format!(
        "{} thread{}",
        empty.threads,
        if empty.threads == 1 { "" } else { "s" }
    );
    world.run_for(1.0);
    let steps = if secs.is_finite() && secs > 0.0 {
        (secs * f64::from(physics_hz)).round() as u64
    } else {
        0
    };
    let start = std::time::Instant::now();
    world.run_steps(steps);
    let wall_s = start.elapsed().as_secs_f64();
    if wall_s <= 0.0 || steps == 0 {
        return SimBenchResult { wall_s, ..empty };
    }
    let drone_steps = steps as f64 * n_drones as f64;
    SimBenchResult {
        drone_steps_per_s: drone_steps / wall_s,
        drone_seconds_per_s: drone_steps / f64::from(physics_hz) / wall_s,
        wall_s,
        ..empty
    }
}
