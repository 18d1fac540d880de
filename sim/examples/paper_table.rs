//! The paper's hardware table beside the simulator: the `paper` preset (and `full` for
//! comparison) flies hover with the paper's mocap calibration fault (a 2° tilted frame), the
//! four 1 m steps and the manual stick profile, one drone per run (the paper flew one drone),
//! each seed a different drone drawn from the default plant. Prints a markdown table of the
//! median and range of the RMSE against `p_d`, the peak tilt, and how many runs crashed or
//! raised false detections (docs/scenarios.md, "The paper's table, reproduced").
//!
//! ```text
//! cargo run --release -p swarmdeck-sim --example paper_table [-- SEEDS]   (default 20)
//! ```

use swarmdeck_sim::scenario::{self, Controller, ScenarioConfig, ScenarioName, ScenarioReport};

/// The paper's hardware figures: (scenario, mocap tilt [deg], RMSE [m], what the paper says).
const PAPER: [(ScenarioName, f32, f64, &str); 3] = [
    (
        ScenarioName::Hover,
        2.0,
        0.129,
        "x/y offset up to 0.25 m from the frame misalignment",
    ),
    (
        ScenarioName::Step,
        0.0,
        0.263,
        "roll/pitch to ±30°, peaks 40°; significant overshoot and oscillation",
    ),
    (ScenarioName::Manual, 0.0, 0.327, "phase lag"),
];

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn main() {
    let seeds: u64 = match std::env::args().nth(1).map(|s| s.parse()) {
        None => 20,
        Some(Ok(n)) if n > 0 => n,
        Some(_) => {
            eprintln!("usage: paper_table [SEEDS]  (a positive number of seeds)");
            std::process::exit(2);
        }
    };
    println!(
        "| scenario | paper (hardware) | controller | RMSE median [min–max] [m] | peak tilt median [max] [deg] | runs crashed | runs with false detections |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (name, tilt, paper_rmse, paper_note) in PAPER {
        for controller in [Controller::Paper, Controller::Full] {
            let mut runs: Vec<ScenarioReport> = Vec::new();
            for seed in 1..=seeds {
                let config = ScenarioConfig {
                    seed,
                    drones: 1,
                    controller,
                    mocap_tilt_deg: tilt,
                    ..ScenarioConfig::default()
                };
                match scenario::run(name, &config) {
                    Ok(r) => runs.push(r),
                    Err(e) => {
                        eprintln!("{} seed {seed}: {e}", name.name());
                        std::process::exit(1);
                    }
                }
            }
            let rmse: Vec<f64> = runs.iter().map(|r| r.rmse_m).collect();
            let tilt_deg: Vec<f64> = runs.iter().map(|r| r.max_tilt_deg).collect();
            let lo = rmse.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = rmse.iter().copied().fold(0.0, f64::max);
            let tilt_max = tilt_deg.iter().copied().fold(0.0, f64::max);
            println!(
                "| {}{} | {paper_rmse} m ({paper_note}) | {} | {:.3} [{lo:.3}–{hi:.3}] | {:.0} [{tilt_max:.0}] | {} of {seeds} | {} of {seeds} |",
                name.name(),
                if tilt != 0.0 {
                    format!(", mocap tilted {tilt}°")
                } else {
                    String::new()
                },
                controller.name(),
                median(rmse),
                median(tilt_deg),
                runs.iter().filter(|r| r.crashed).count(),
                runs.iter().filter(|r| r.false_detections > 0).count(),
            );
        }
    }
}
