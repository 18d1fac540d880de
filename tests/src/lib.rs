//! Shared helpers for the workspace-level tests: scenario runs over several seeds, and a
//! client of the mission server's API ([`client`]).

pub mod client;

use swarmdeck_sim::scenario::{self, Controller, ScenarioConfig, ScenarioName, ScenarioReport};

/// Runs one scenario whose configuration the test built, failing the test if it is refused.
pub fn fly(name: ScenarioName, config: &ScenarioConfig) -> ScenarioReport {
    scenario::run(name, config).unwrap_or_else(|e| panic!("{name:?} refused {config:?}: {e}"))
}

/// Runs `name` with `controller` for each seed, `drones` drones each, default noise and mass
/// spread, and returns the reports.
pub fn run_seeds(
    name: ScenarioName,
    controller: Controller,
    seeds: &[u64],
    drones: usize,
) -> Vec<ScenarioReport> {
    seeds
        .iter()
        .map(|&seed| {
            fly(
                name,
                &ScenarioConfig {
                    seed,
                    drones,
                    controller,
                    ..ScenarioConfig::default()
                },
            )
        })
        .collect()
}

/// One line per report for assertion messages.
pub fn describe(reports: &[ScenarioReport]) -> String {
    reports
        .iter()
        .map(|r| {
            format!(
                "seed {} rmse {:.4} raw {:.4} offset {:.4} overshoot {:?} tilt {:.1} (needs {:?}) contact {:?} detected {:?} pushes {:?}/{:?} false {} crash {:?} delay {:?}/{:?} s dir err {:?}/{:?} deg min sep {:?}",
                r.seed,
                r.rmse_m,
                r.rmse_raw_m,
                r.offset_xy_m,
                r.max_overshoot_m,
                r.max_tilt_deg,
                r.required_tilt_deg,
                r.contact_t_s,
                r.detected_t_s,
                r.detected,
                r.pushes,
                r.false_detections,
                r.crash_reason,
                r.detection_delay_mean_s,
                r.detection_delay_max_s,
                r.direction_error_mean_deg,
                r.direction_error_max_deg,
                r.min_separation_m
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}
