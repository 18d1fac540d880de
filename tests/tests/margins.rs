//! Prints the scores behind the scenario thresholds as a markdown table for BENCHMARKS.md:
//! `cargo test --release -p swarmdeck-tests --test margins -- --ignored --nocapture`.

use swarmdeck_sim::scenario::{Controller, ScenarioConfig, ScenarioName, ScenarioReport};

fn worst(reports: &[ScenarioReport], f: impl Fn(&ScenarioReport) -> Option<f64>) -> String {
    let v: Vec<f64> = reports.iter().filter_map(f).collect();
    if v.is_empty() {
        "–".into()
    } else {
        let max = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        format!("{mean:.4} / {max:.4}")
    }
}

#[test]
#[ignore = "prints figures for BENCHMARKS.md; run explicitly"]
fn print_margins() {
    let seeds: Vec<u64> = (1..=10).collect();
    let drones = 4;
    println!("10 seeds × {drones} drones each; cells are mean / worst over the seeds.\n");
    println!(
        "| scenario | tilt | controller | rmse_m | rmse_raw_m | offset_xy_m | overshoot_m | max tilt [deg] | detection delay [s] | pushes missed | false detections |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let cases = ScenarioName::ALL
        .into_iter()
        .map(|n| (n, 0.0f32))
        .chain([(ScenarioName::Hover, 2.0)]);
    for (name, tilt) in cases {
        for c in [Controller::Paper, Controller::Full] {
            let reports: Vec<ScenarioReport> = seeds
                .iter()
                .map(|&seed| {
                    swarmdeck_tests::fly(
                        name,
                        &ScenarioConfig {
                            seed,
                            drones,
                            controller: c,
                            mocap_tilt_deg: tilt,
                            ..ScenarioConfig::default()
                        },
                    )
                })
                .collect();
            let missed: usize = reports
                .iter()
                .map(|r| r.pushes.unwrap_or(0) - r.detected.unwrap_or(0))
                .sum();
            let false_det: usize = reports
                .iter()
                .map(|r| r.false_detections.unwrap_or(0))
                .sum();
            let is_collision = name == ScenarioName::Collision;
            println!(
                "| {} | {tilt}° | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                name.name(),
                c.name(),
                worst(&reports, |r| Some(r.rmse_m)),
                worst(&reports, |r| Some(r.rmse_raw_m)),
                worst(&reports, |r| Some(r.offset_xy_m)),
                worst(&reports, |r| r.max_overshoot_m),
                worst(&reports, |r| Some(r.max_tilt_deg)),
                worst(&reports, |r| match (r.contact_t_s, r.detected_t_s) {
                    (Some(c), Some(d)) => Some(d - c),
                    _ => None,
                }),
                if is_collision {
                    format!(
                        "{missed} of {}",
                        reports.iter().map(|r| r.pushes.unwrap_or(0)).sum::<usize>()
                    )
                } else {
                    "–".into()
                },
                if is_collision {
                    false_det.to_string()
                } else {
                    "–".into()
                },
            );
        }
    }
}
