//! Evidence for the physics-rate choice: every scenario flown with the `full` controller at
//! 1 kHz (the default) and at 500 Hz, the same seeds (so the same drawn drones), 4 drones each,
//! side by side: median RMSE against `p_d`, median peak tilt, crashes, false detections, pushes
//! detected. A rate is good enough when the scores do not move beyond their seed-to-seed spread.
//!
//! ```text
//! cargo run --release -p swarmdeck-sim --example physics_rate [-- SEEDS]   (default 5)
//! ```

use swarmdeck_sim::scenario::{self, ScenarioConfig, ScenarioName, ScenarioReport};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn main() {
    let seeds: u64 = match std::env::args().nth(1).map(|s| s.parse()) {
        None => 5,
        Some(Ok(n)) if n > 0 => n,
        Some(_) => {
            eprintln!("usage: physics_rate [SEEDS > 0]");
            std::process::exit(2);
        }
    };
    println!(
        "| scenario | rate | median RMSE [m] | RMSE range [m] | median peak tilt [deg] | crashed | false detections | pushes detected |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for name in ScenarioName::ALL {
        for hz in [1000u32, 500] {
            let reports: Vec<ScenarioReport> = (1..=seeds)
                .filter_map(|seed| {
                    let config = ScenarioConfig {
                        seed,
                        drones: 4,
                        physics_hz: hz,
                        ..ScenarioConfig::default()
                    };
                    match scenario::run(name, &config) {
                        Ok(r) => Some(r),
                        Err(e) => {
                            eprintln!("{name:?} seed {seed} at {hz} Hz: {e}");
                            None
                        }
                    }
                })
                .collect();
            let rmse: Vec<f64> = reports.iter().map(|r| r.rmse_m).collect();
            let lo = rmse.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = rmse.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let tilt = median(reports.iter().map(|r| r.max_tilt_deg).collect());
            let crashed = reports.iter().filter(|r| r.crashed).count();
            let false_det: usize = reports.iter().map(|r| r.false_detections).sum();
            let pushes: usize = reports.iter().filter_map(|r| r.pushes).sum();
            let detected: usize = reports.iter().filter_map(|r| r.detected).sum();
            let pushes = if pushes > 0 {
                format!("{detected}/{pushes}")
            } else {
                "—".to_string()
            };
            println!(
                "| {name:?} | {hz} Hz | {:.4} | {lo:.4}–{hi:.4} | {tilt:.1} | {crashed}/{} | {false_det} | {pushes} |",
                median(rmse.clone()),
                reports.len(),
            );
        }
    }
}
