//! The robustness matrix: every scenario under a named list of perturbations, both controllers,
//! several seeds, each cell judged against stated thresholds.
//!
//! A perturbation is a list of world-file overrides (`KEY=VALUE`, the syntax of `--set`, see
//! `docs/world-file.md`) applied on top of the matrix's baseline, so any cell can be flown again
//! by hand: `swarmdeck scenario NAME --controller C --seed S --set KEY=VALUE ...`.
//!
//! The baseline (`calm`) is the default world with ground effect and downwash switched off, so
//! that those two can be rows of their own; the last row (`default`) is the default world itself.
//!
//! A cell passes when, over all its seeds: no drone crashed, no false detection was raised, the
//! worst RMSE is at most [`RMSE_RATIO_LIMIT`] times the same scenario's and controller's baseline
//! mean, and (collision scenarios) at least [`MIN_DETECTED_SHARE`] of the pushes were detected.
//! `swarmdeck robustness` runs it and prints the markdown table that `cargo xtask robustness`
//! writes into BENCHMARKS.md.

use crate::WorldConfig;
use crate::scenario::{self, Controller, ScenarioConfig, ScenarioName, ScenarioReport};
use crate::world_file::{WorldFile, WorldFileError};
use rayon::prelude::*;
use std::fmt::Write as _;

/// A cell fails when its worst RMSE exceeds this multiple of the baseline's mean RMSE [-].
pub const RMSE_RATIO_LIMIT: f64 = 3.0;
/// A collision cell fails when fewer than this share of its pushes were detected [-].
pub const MIN_DETECTED_SHARE: f64 = 0.95;

/// One named perturbation of the world.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Perturbation {
    /// Short name (the row label).
    pub name: &'static str,
    /// What it does, at which level, in words.
    pub level: &'static str,
    /// World-file overrides on top of the baseline, `KEY=VALUE`.
    pub sets: &'static [&'static str],
}

/// The overrides that turn the default world into the matrix's baseline.
pub const BASELINE_SETS: &[&str] = &["env.ground_effect=false", "env.downwash=false"];

/// The rows of the matrix; the first is the baseline itself.
pub const PERTURBATIONS: &[Perturbation] = &[
    Perturbation {
        name: "calm",
        level: "the default world without ground effect and downwash (the baseline)",
        sets: &[],
    },
    Perturbation {
        name: "slow-motors",
        level: "motor time constants 60 ms up, 90 ms down (the controller assumes 30 ms)",
        sets: &["plant.motor_tau_up_s=0.06", "plant.motor_tau_down_s=0.09"],
    },
    Perturbation {
        name: "inertia+30%",
        level: "inertia 1.3× the published diagonal on every drone",
        sets: &["plant.inertia_scale=1.3"],
    },
    Perturbation {
        name: "inertia-30%",
        level: "inertia 0.7× the published diagonal on every drone",
        sets: &["plant.inertia_scale=0.7"],
    },
    Perturbation {
        name: "damaged-prop",
        level: "motor M3's propeller gives 20 % less thrust",
        sets: &["plant.thrust_scale=[1.0, 1.0, 0.8, 1.0]"],
    },
    Perturbation {
        name: "latency-30ms",
        level: "pose latency 30 ms (the controller assumes 8 ms)",
        sets: &["mocap.latency_s=0.03"],
    },
    Perturbation {
        name: "latency-60ms",
        level: "pose latency 60 ms",
        sets: &["mocap.latency_s=0.06"],
    },
    Perturbation {
        name: "jitter",
        level: "pose latency jitter uniform in 0–10 ms",
        sets: &["mocap.jitter_s=0.01"],
    },
    Perturbation {
        name: "mocap-50hz",
        level: "poses at 50 Hz instead of 250 Hz",
        sets: &["mocap.rate_hz=50"],
    },
    Perturbation {
        name: "dropouts-200ms",
        level: "occlusion bursts of 200 ms on average, one every 2 s",
        sets: &["mocap.dropout_rate_hz=0.5", "mocap.dropout_mean_s=0.2"],
    },
    Perturbation {
        name: "outliers",
        level: "two outlier frames a second, each 0.1 m off",
        sets: &["mocap.outlier_rate_hz=2", "mocap.outlier_m=0.1"],
    },
    Perturbation {
        name: "vibration",
        level: "accelerometer vibration 10 m/s² at hover rotor speed",
        sets: &["imu.vibration_m_s2=10"],
    },
    Perturbation {
        name: "gusts",
        level: "0.5 m/s mean wind along x with 0.3 m/s turbulence",
        sets: &["env.wind_m_s=[0.5, 0.0, 0.0]", "env.gust_m_s=0.3"],
    },
    Perturbation {
        name: "radio-loss-20%",
        level: "a fifth of all radio transmissions lost (poses lost, commands retried)",
        sets: &["radio.loss=0.2"],
    },
    Perturbation {
        name: "ground-effect",
        level: "ground effect on (floor and box tops)",
        sets: &["env.ground_effect=true"],
    },
    Perturbation {
        name: "downwash",
        level: "downwash of drones above on drones below",
        sets: &["env.downwash=true"],
    },
    Perturbation {
        name: "default",
        level: "the default world: ground effect and downwash on",
        sets: &["env.ground_effect=true", "env.downwash=true"],
    },
];

/// What to fly.
#[derive(Clone, Debug, PartialEq)]
pub struct MatrixConfig {
    /// Seeds, each a run of every cell.
    pub seeds: Vec<u64>,
    /// Drones per run (the swarm scenario always flies its own 8).
    pub drones: usize,
    /// Scenarios (rows are grouped by scenario).
    pub scenarios: Vec<ScenarioName>,
    /// Controllers.
    pub controllers: Vec<Controller>,
    /// Perturbations (the first must be the baseline, `calm`).
    pub perturbations: Vec<Perturbation>,
}

impl Default for MatrixConfig {
    fn default() -> Self {
        Self {
            seeds: vec![1, 2, 3],
            drones: 4,
            scenarios: ScenarioName::ALL.to_vec(),
            controllers: vec![Controller::Full, Controller::Paper],
            perturbations: PERTURBATIONS.to_vec(),
        }
    }
}

/// The world of one perturbation: the default world, the baseline overrides, then its own.
pub fn world_for(p: &Perturbation) -> Result<WorldConfig, WorldFileError> {
    let mut file = WorldFile::new();
    for s in BASELINE_SETS {
        file.set(s)?;
    }
    let mut world = file.applied_to(WorldConfig::default())?;
    let mut own = WorldFile::new();
    for s in p.sets {
        own.set(s)?;
    }
    own.apply(&mut world)?;
    Ok(world)
}

/// One cell: a scenario, a controller and a perturbation, over all seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// Scenario.
    pub scenario: ScenarioName,
    /// Controller.
    pub controller: Controller,
    /// Perturbation name.
    pub perturbation: &'static str,
    /// Mean RMSE against `p_d` over the seeds [m].
    pub rmse_mean_m: f64,
    /// Worst RMSE over the seeds [m].
    pub rmse_worst_m: f64,
    /// Largest tilt over all seeds [deg].
    pub max_tilt_deg: f64,
    /// Runs (seeds) in which a drone crashed.
    pub crashed_runs: usize,
    /// The first crash's reason, if any.
    pub crash_reason: Option<String>,
    /// False detections, all seeds and drones.
    pub false_detections: usize,
    /// Pushes applied and detected, all seeds (collision scenarios).
    pub pushes: Option<(usize, usize)>,
    /// Verdict against the thresholds.
    pub pass: bool,
    /// Why it failed (empty when it passed).
    pub why: String,
}

/// The flown matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct Matrix {
    /// What was flown.
    pub config: MatrixConfig,
    /// Cells in scenario, controller, perturbation order.
    pub cells: Vec<Cell>,
}

/// Why the matrix could not be flown.
#[derive(Debug, thiserror::Error)]
pub enum MatrixError {
    /// A perturbation's overrides are not a valid world.
    #[error("perturbation {name}: {source}")]
    World {
        /// Perturbation name.
        name: &'static str,
        /// The world-file error.
        source: WorldFileError,
    },
    /// The simulator refused a scenario's configuration.
    #[error("{scenario} under {perturbation}: {source}")]
    Scenario {
        /// Scenario name.
        scenario: &'static str,
        /// Perturbation name.
        perturbation: &'static str,
        /// The simulator's error.
        source: crate::ConfigError,
    },
    /// The first perturbation is not the baseline, or a list is empty.
    #[error("the matrix needs seeds, scenarios, controllers and `calm` as its first perturbation")]
    Shape,
}

/// Flies every run of the matrix (in parallel over runs) and judges each cell.
pub fn run(config: &MatrixConfig) -> Result<Matrix, MatrixError> {
    if config.seeds.is_empty()
        || config.scenarios.is_empty()
        || config.controllers.is_empty()
        || config.perturbations.first().map(|p| p.name) != Some("calm")
    {
        return Err(MatrixError::Shape);
    }
    let mut worlds = Vec::with_capacity(config.perturbations.len());
    for p in &config.perturbations {
        worlds.push(world_for(p).map_err(|source| MatrixError::World {
            name: p.name,
            source,
        })?);
    }
    let mut jobs = Vec::new();
    for &s in &config.scenarios {
        for &c in &config.controllers {
            for (pi, _) in config.perturbations.iter().enumerate() {
                for &seed in &config.seeds {
                    jobs.push((s, c, pi, seed));
                }
            }
        }
    }
    let reports: Vec<Result<ScenarioReport, MatrixError>> = jobs
        .par_iter()
        .map(|&(s, c, pi, seed)| {
            let sc = ScenarioConfig {
                seed,
                drones: config.drones,
                controller: c,
                world: worlds[pi].clone(),
                ..ScenarioConfig::default()
            };
            scenario::run(s, &sc).map_err(|source| MatrixError::Scenario {
                scenario: s.name(),
                perturbation: config.perturbations[pi].name,
                source,
            })
        })
        .collect();
    let mut flown = Vec::with_capacity(reports.len());
    for r in reports {
        let mut r = r?;
        r.trace = Vec::new();
        flown.push(r);
    }
    let per_cell = config.seeds.len();
    let mut cells = Vec::new();
    let mut baseline_rmse = 0.0;
    for (k, chunk) in flown.chunks(per_cell).enumerate() {
        let (s, c, pi, _) = jobs[k * per_cell];
        let mut cell = judge(s, c, config.perturbations[pi].name, chunk);
        if pi == 0 {
            baseline_rmse = cell.rmse_mean_m;
        }
        let limit = RMSE_RATIO_LIMIT * baseline_rmse;
        // Written so that a NaN baseline or figure fails the cell.
        let within = cell.rmse_worst_m <= limit;
        if !within {
            cell.pass = false;
            push_reason(
                &mut cell.why,
                &format!(
                    "RMSE {:.3} m > {RMSE_RATIO_LIMIT}× calm ({:.3} m)",
                    cell.rmse_worst_m, baseline_rmse
                ),
            );
        }
        cells.push(cell);
    }
    Ok(Matrix {
        config: config.clone(),
        cells,
    })
}

fn push_reason(why: &mut String, text: &str) {
    if !why.is_empty() {
        why.push_str("; ");
    }
    why.push_str(text);
}

/// Judges one cell's runs against the thresholds that do not need the baseline.
fn judge(
    scenario: ScenarioName,
    controller: Controller,
    perturbation: &'static str,
    runs: &[ScenarioReport],
) -> Cell {
    let n = runs.len().max(1) as f64;
    let rmse_mean_m = runs.iter().map(|r| r.rmse_m).sum::<f64>() / n;
    // NaN-propagating maxima: a run with a NaN score makes the cell's figure NaN (and fail).
    let nan_max = |a: f64, b: f64| {
        if a.is_nan() || b.is_nan() {
            f64::NAN
        } else {
            a.max(b)
        }
    };
    let rmse_worst_m = runs.iter().map(|r| r.rmse_m).fold(0.0, nan_max);
    let max_tilt_deg = runs.iter().map(|r| r.max_tilt_deg).fold(0.0, nan_max);
    let crashed_runs = runs.iter().filter(|r| r.crashed).count();
    let crash_reason = runs.iter().find_map(|r| r.crash_reason.clone());
    let false_detections = runs.iter().map(|r| r.false_detections).sum();
    let pushes = runs
        .iter()
        .filter_map(|r| Some((r.pushes?, r.detected?)))
        .reduce(|a, b| (a.0 + b.0, a.1 + b.1));
    let mut why = String::new();
    if crashed_runs > 0 {
        push_reason(
            &mut why,
            &format!(
                "crashed in {crashed_runs} of {} runs ({})",
                runs.len(),
                crash_reason.as_deref().unwrap_or("?")
            ),
        );
    }
    if false_detections > 0 {
        push_reason(&mut why, &format!("{false_detections} false detections"));
    }
    if let Some((p, d)) = pushes
        && p > 0
        && (d as f64) < MIN_DETECTED_SHARE * p as f64
    {
        push_reason(&mut why, &format!("{d} of {p} pushes detected"));
    }
    if !rmse_worst_m.is_finite() || !rmse_mean_m.is_finite() {
        push_reason(&mut why, "RMSE not finite");
    }
    if scenario == ScenarioName::Landing && runs.iter().any(|r| r.motors_stopped == Some(false)) {
        push_reason(&mut why, "motors not stopped after the landing");
    }
    Cell {
        scenario,
        controller,
        perturbation,
        rmse_mean_m,
        rmse_worst_m,
        max_tilt_deg,
        crashed_runs,
        crash_reason,
        false_detections,
        pushes,
        pass: why.is_empty(),
        why,
    }
}

impl Matrix {
    /// Cells that passed, and all cells.
    pub fn passed(&self) -> (usize, usize) {
        (
            self.cells.iter().filter(|c| c.pass).count(),
            self.cells.len(),
        )
    }

    /// The markdown section for BENCHMARKS.md: the perturbations, then one table per
    /// controller (rows: perturbations, columns: scenarios; each cell the worst RMSE and the
    /// verdict), then every failure with its reason.
    pub fn to_markdown(&self) -> String {
        let c = &self.config;
        let mut out = String::new();
        let seeds: Vec<String> = c.seeds.iter().map(u64::to_string).collect();
        let _ = writeln!(
            out,
            "Seeds {} × {} drones each (the swarm scenario: its own 8). A cell passes when no run \
             crashed, no false detection was raised, the worst RMSE is at most {RMSE_RATIO_LIMIT}× \
             the `calm` row's mean for that scenario and controller, and (collision scenarios) at \
             least {:.0} % of the pushes were detected. Cells: worst RMSE against `p_d` [m], ✓ pass, \
             ✗ fail.\n",
            seeds.join(", "),
            c.drones,
            MIN_DETECTED_SHARE * 100.0
        );
        let _ = writeln!(out, "| perturbation | level | overrides |\n|---|---|---|");
        for p in &c.perturbations {
            let sets: Vec<String> = p.sets.iter().map(|s| format!("`{s}`")).collect();
            let _ = writeln!(
                out,
                "| {} | {} | {} |",
                p.name,
                p.level,
                if sets.is_empty() {
                    "(baseline: `env.ground_effect=false`, `env.downwash=false`)".to_owned()
                } else {
                    sets.join(" ")
                }
            );
        }
        for &ctl in &c.controllers {
            let _ = writeln!(out, "\n`{}` controller:\n", ctl.name());
            let _ = write!(out, "| perturbation |");
            for s in &c.scenarios {
                let _ = write!(out, " {} |", s.name());
            }
            let _ = write!(out, "\n|---|");
            for _ in &c.scenarios {
                let _ = write!(out, "---|");
            }
            out.push('\n');
            for p in &c.perturbations {
                let _ = write!(out, "| {} |", p.name);
                for &s in &c.scenarios {
                    match self.cell(s, ctl, p.name) {
                        Some(cell) => {
                            let _ = write!(
                                out,
                                " {:.3} {} |",
                                cell.rmse_worst_m,
                                if cell.pass { "✓" } else { "✗" }
                            );
                        }
                        None => out.push_str(" – |"),
                    }
                }
                out.push('\n');
            }
            let (pass, total) = self.passed_for(ctl);
            let _ = writeln!(out, "\n{pass} of {total} cells pass.");
        }
        let failures: Vec<&Cell> = self.cells.iter().filter(|c| !c.pass).collect();
        if !failures.is_empty() {
            let _ = writeln!(
                out,
                "\nFailures:\n\n| controller | scenario | perturbation | why |\n|---|---|---|---|"
            );
            for f in failures {
                let _ = writeln!(
                    out,
                    "| {} | {} | {} | {} |",
                    f.controller.name(),
                    f.scenario.name(),
                    f.perturbation,
                    f.why
                );
            }
        }
        out
    }

    fn passed_for(&self, controller: Controller) -> (usize, usize) {
        let cells = self.cells.iter().filter(|c| c.controller == controller);
        let total = cells.clone().count();
        (cells.filter(|c| c.pass).count(), total)
    }

    /// One cell.
    pub fn cell(
        &self,
        scenario: ScenarioName,
        controller: Controller,
        perturbation: &str,
    ) -> Option<&Cell> {
        self.cells.iter().find(|c| {
            c.scenario == scenario && c.controller == controller && c.perturbation == perturbation
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_perturbation_is_a_valid_world_that_differs_from_the_baseline() {
        assert!(PERTURBATIONS.len() >= 13, "at least 12 perturbations");
        assert_eq!(PERTURBATIONS[0].name, "calm");
        let calm = world_for(&PERTURBATIONS[0]).expect("baseline");
        assert!(!calm.env.ground_effect && !calm.env.downwash);
        for p in &PERTURBATIONS[1..] {
            let w = world_for(p).unwrap_or_else(|e| panic!("{}: {e}", p.name));
            assert_ne!(w, calm, "{} changes nothing", p.name);
        }
        let mut names: Vec<&str> = PERTURBATIONS.iter().map(|p| p.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), PERTURBATIONS.len());
    }

    #[test]
    fn a_nan_score_fails_its_cell() {
        let nan = judge(
            ScenarioName::Hover,
            Controller::Full,
            "x",
            &[report(0.01, false, 0), report(f64::NAN, false, 0)],
        );
        assert!(!nan.pass && nan.why.contains("not finite"), "{}", nan.why);
    }

    #[test]
    fn a_matrix_without_the_baseline_first_is_refused() {
        let config = MatrixConfig {
            perturbations: PERTURBATIONS[1..].to_vec(),
            ..MatrixConfig::default()
        };
        assert!(matches!(run(&config), Err(MatrixError::Shape)));
    }

    fn report(rmse_m: f64, crashed: bool, false_detections: usize) -> ScenarioReport {
        ScenarioReport {
            rmse_m,
            crashed,
            crash_reason: crashed.then(|| "floor hit at 2.0 m/s".to_owned()),
            false_detections,
            ..ScenarioReport::default()
        }
    }

    #[test]
    fn a_crash_or_a_false_detection_fails_a_cell_whatever_its_rmse() {
        let ok = judge(
            ScenarioName::Hover,
            Controller::Full,
            "x",
            &[report(0.01, false, 0)],
        );
        assert!(ok.pass, "{}", ok.why);
        let crashed = judge(
            ScenarioName::Hover,
            Controller::Full,
            "x",
            &[report(0.01, false, 0), report(0.01, true, 0)],
        );
        assert!(!crashed.pass && crashed.why.contains("crashed in 1 of 2"));
        let false_det = judge(
            ScenarioName::Hover,
            Controller::Full,
            "x",
            &[report(0.01, false, 1)],
        );
        assert!(!false_det.pass && false_det.why.contains("1 false detections"));
        let mut missed = report(0.01, false, 0);
        missed.pushes = Some(20);
        missed.detected = Some(18);
        let missed = judge(ScenarioName::Collision, Controller::Full, "x", &[missed]);
        assert!(!missed.pass && missed.why.contains("18 of 20"));
    }

    #[test]
    fn a_small_matrix_flies_and_renders() {
        let config = MatrixConfig {
            seeds: vec![1],
            drones: 1,
            scenarios: vec![ScenarioName::Hover],
            controllers: vec![Controller::Full],
            perturbations: vec![PERTURBATIONS[0], PERTURBATIONS[5]],
        };
        let m = run(&config).expect("flies");
        assert_eq!(m.cells.len(), 2);
        let md = m.to_markdown();
        assert!(md.contains("| latency-30ms |"), "{md}");
        assert!(md.contains("`mocap.latency_s=0.03`"), "{md}");
    }
}
