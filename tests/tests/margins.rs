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

/// Like [`worst`] with one decimal (degrees).
fn worst_deg(reports: &[ScenarioReport], f: impl Fn(&ScenarioReport) -> Option<f64>) -> String {
    let v: Vec<f64> = reports.iter().filter_map(f).collect();
    if v.is_empty() {
        "–".into()
    } else {
        let max = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        format!("{mean:.1} / {max:.1}")
    }
}

/// Mean over the runs of each run's mean, and the largest of each run's max.
fn mean_max(
    reports: &[ScenarioReport],
    mean: impl Fn(&ScenarioReport) -> Option<f64>,
    max: impl Fn(&ScenarioReport) -> Option<f64>,
    digits: usize,
) -> String {
    let means: Vec<f64> = reports.iter().filter_map(mean).collect();
    let top = reports.iter().filter_map(max).reduce(f64::max);
    match top {
        Some(top) if !means.is_empty() => {
            let m = means.iter().sum::<f64>() / means.len() as f64;
            format!("{m:.digits$} / {top:.digits$}")
        }
        _ => "–".into(),
    }
}

#[test]
#[ignore = "prints figures for BENCHMARKS.md; run explicitly"]
fn print_margins() {
    let seeds: Vec<u64> = (1..=10).collect();
    let drones = 4;
    println!(
        "10 seeds × {drones} drones each (swarm: 8); cells are mean / worst over the seeds; \
         counts are totals over the seeds.\n"
    );
    println!(
        "| scenario | tilt | controller | rmse_m | rmse_raw_m | offset_xy_m | overshoot_m | max tilt flown [deg] | tilt needed [deg] | landing delay [s] | pushes missed | detection delay mean / max [s] | direction error mean / max [deg] | false detections | crashes | min separation [m] |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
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
            let pushes: usize = reports.iter().map(|r| r.pushes.unwrap_or(0)).sum();
            let missed: usize = reports
                .iter()
                .map(|r| r.pushes.unwrap_or(0) - r.detected.unwrap_or(0))
                .sum();
            let false_det: usize = reports.iter().map(|r| r.false_detections).sum();
            let crashes = reports.iter().filter(|r| r.crashed).count();
            println!(
                "| {} | {tilt}° | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {false_det} | {crashes} of {} | {} |",
                name.name(),
                c.name(),
                worst(&reports, |r| Some(r.rmse_m)),
                worst(&reports, |r| Some(r.rmse_raw_m)),
                worst(&reports, |r| Some(r.offset_xy_m)),
                worst(&reports, |r| r.max_overshoot_m),
                worst_deg(&reports, |r| Some(r.max_tilt_deg)),
                worst_deg(&reports, |r| r.required_tilt_deg),
                worst(&reports, |r| match (r.contact_t_s, r.detected_t_s) {
                    (Some(c), Some(d)) => Some(d - c),
                    _ => None,
                }),
                if pushes > 0 {
                    format!("{missed} of {pushes}")
                } else {
                    "–".into()
                },
                mean_max(
                    &reports,
                    |r| r.detection_delay_mean_s,
                    |r| r.detection_delay_max_s,
                    3
                ),
                mean_max(
                    &reports,
                    |r| r.direction_error_mean_deg,
                    |r| r.direction_error_max_deg,
                    1
                ),
                reports.len(),
                worst(&reports, |r| r.min_separation_m),
            );
        }
    }
}
