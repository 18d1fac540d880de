//! `swarmdeck scenario NAME`: one of the paper's scenarios (or this project's harsher ones) flown
//! in the simulator and scored (`docs/scenarios.md`): its options, the flight (with drone 0 on
//! the simulator's own firmware or on the Crazyflie app through the C ABI), the one-screen
//! summary and the SVG plot.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::ValueEnum;
use swarmdeck_sim::scenario::{self, Controller, ScenarioConfig, ScenarioName, ScenarioReport};

use crate::cli_world::WorldArgs;
use crate::plot;

/// Largest swarm a scenario may fly.
pub(crate) const MAX_SCENARIO_DRONES: usize = 1000;
/// Largest mocap frame tilt a scenario accepts [deg].
pub(crate) const MAX_MOCAP_TILT_DEG: f32 = 45.0;
#[derive(Debug, clap::Args)]
pub(crate) struct ScenarioArgs {
    /// Scenario to fly: hover, step, manual, landing, collision, collision-hard or swarm.
    #[arg(value_name = "NAME", value_parser = parse_scenario_name)]
    pub(crate) name: ScenarioName,
    /// RNG seed: the same seed gives the same run.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Number of drones, 1 to 1000 (each flies the same script, offset on a grid).
    #[arg(long, default_value_t = 1, value_parser = parse_scenario_drones)]
    pub(crate) drones: usize,
    /// Tilt of the mocap frame against gravity [deg], within ±45; a shorthand for
    /// `--set mocap.tilt_deg=DEG` that wins over the world file [default: the world's, 0].
    #[arg(long, value_parser = parse_mocap_tilt, allow_negative_numbers = true)]
    pub(crate) mocap_tilt_deg: Option<f32>,
    /// Controller preset: the paper's law as published, or with this project's fixes.
    #[arg(long, value_enum, default_value_t = ControllerArg::Full)]
    pub(crate) controller: ControllerArg,
    /// What flies drone 0: the simulator's own firmware build, or the Crazyflie app through the
    /// C ABI of the stock firmware's app layer, called as the stock stabilizer loop calls it
    /// (docs/crazyflie-app.md; the other drones fly on their own firmware).
    #[arg(long, value_enum, default_value_t = FlightComputerArg::Native)]
    pub(crate) flight_computer: FlightComputerArg,
    /// Print the report as one JSON object on stdout (no plot unless --plot is given).
    #[arg(long)]
    pub(crate) json: bool,
    /// Where to write the SVG plot of drone 0 [default: swarmdeck-<NAME>-seed<SEED>.svg].
    #[arg(long, value_name = "PATH")]
    pub(crate) plot: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) world: WorldArgs,
}

impl ScenarioArgs {
    /// The scenario's configuration: the world file and `--set`s, then `--mocap-tilt-deg`.
    pub(crate) fn config(&self) -> Result<ScenarioConfig> {
        let mut world = self.world.world_config(None)?;
        let mut mocap_tilt_deg = 0.0;
        if let Some(deg) = self.mocap_tilt_deg {
            world.mocap.tilt_deg = deg;
            mocap_tilt_deg = deg;
        }
        Ok(ScenarioConfig {
            seed: self.seed,
            drones: self.drones,
            mocap_tilt_deg,
            controller: self.controller.into(),
            world,
            ..ScenarioConfig::default()
        })
    }
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub(crate) enum FlightComputerArg {
    /// The simulator's own firmware build.
    Native,
    /// The Crazyflie app (firmware/crazyflie-app) through the stock firmware's C ABI.
    CAbi,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub(crate) enum ControllerArg {
    /// The paper's law exactly as published.
    Paper,
    /// The paper's law with this project's fixes and tuning.
    Full,
}

impl From<ControllerArg> for Controller {
    fn from(arg: ControllerArg) -> Self {
        match arg {
            ControllerArg::Paper => Self::Paper,
            ControllerArg::Full => Self::Full,
        }
    }
}

pub(crate) fn run_scenario(args: &ScenarioArgs) -> Result<()> {
    let config = args.config()?;
    let report = match args.flight_computer {
        FlightComputerArg::Native => scenario::run(args.name, &config),
        FlightComputerArg::CAbi => {
            let mut attached = Ok(());
            let report = scenario::run_with(args.name, &config, &mut |world| {
                attached = swarmdeck_sim::c_abi::CAbiFlightComputer::attach(
                    world,
                    swarmdeck_sim::c_abi::UnitMistake::None,
                );
            });
            attached.context("attaching the C-ABI flight computer")?;
            report
        }
    }
    .context("the scenario's configuration")?;
    if args.json {
        let json = serde_json::to_string(&report).context("serialising the report")?;
        let mut stdout = std::io::stdout().lock();
        writeln!(stdout, "{json}")?;
        stdout.flush()?;
        if let Some(path) = &args.plot {
            write_plot(&report, path)?;
            eprintln!("plot: {}", path.display());
        }
    } else {
        let mut stdout = std::io::stdout().lock();
        write!(stdout, "{}", summary(&report))?;
        let path = args
            .plot
            .clone()
            .unwrap_or_else(|| default_plot_path(args.name, args.seed));
        write_plot(&report, &path)?;
        writeln!(stdout, "plot:      {}", path.display())?;
        stdout.flush()?;
    }
    Ok(())
}

pub(crate) fn default_plot_path(name: ScenarioName, seed: u64) -> PathBuf {
    PathBuf::from(format!("swarmdeck-{}-seed{seed}.svg", name.name()))
}

pub(crate) fn write_plot(report: &ScenarioReport, path: &Path) -> Result<()> {
    let svg = plot::render_report(report);
    std::fs::write(path, svg).with_context(|| format!("writing the plot to {}", path.display()))
}

/// The human-readable summary of a report, one field a line.
pub(crate) fn summary(report: &ScenarioReport) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let drones = if report.drones == 1 {
        "1 drone".to_owned()
    } else {
        format!("{} drones", report.drones)
    };
    let _ = writeln!(
        out,
        "scenario:  {} (controller {}, seed {}, {drones}, mocap tilt {}°)",
        report.scenario, report.controller, report.seed, report.mocap_tilt_deg
    );
    let [x, y, z] = report.rmse_axis_m;
    let _ = writeln!(
        out,
        "rmse:      {:.4} m vs p_d (x {x:.4}, y {y:.4}, z {z:.4}); {:.4} m vs raw setpoint",
        report.rmse_m, report.rmse_raw_m
    );
    let [start, end] = report.scored_window_s;
    let _ = writeln!(out, "window:    {start:.2} s to {end:.2} s");
    if let Some(overshoot) = report.max_overshoot_m {
        let ratio = report
            .max_overshoot_ratio
            .map(|r| format!(" ({:.1} % of the step)", r * 100.0));
        let _ = writeln!(
            out,
            "overshoot: {overshoot:.4} m{}",
            ratio.unwrap_or_default()
        );
    }
    let needed = report
        .required_tilt_deg
        .map(|t| format!(" (the setpoints need {t:.2}°)"))
        .unwrap_or_default();
    let _ = writeln!(out, "max tilt:  {:.2}° flown{needed}", report.max_tilt_deg);
    let _ = writeln!(
        out,
        "false:     {} false detections ({} of them landings)",
        report.false_detections, report.false_landings
    );
    let crash = if report.crashed {
        format!(
            "CRASHED: {}",
            report
                .crash_reason
                .as_deref()
                .unwrap_or("no reason recorded")
        )
    } else {
        "no".to_owned()
    };
    let _ = writeln!(out, "crashed:   {crash}");
    if let Some(sep) = report.min_separation_m {
        let _ = writeln!(out, "min sep:   {sep:.3} m between drone centres");
    }
    if report.radio_sent > 0 {
        let _ = writeln!(
            out,
            "radio:     {} command packets, {} dropped",
            report.radio_sent, report.radio_dropped
        );
    }
    // Counts per kind, in order of first appearance.
    let mut kinds: Vec<(&str, usize)> = Vec::new();
    for event in &report.events {
        match kinds.iter_mut().find(|(kind, _)| *kind == event.kind) {
            Some((_, count)) => *count += 1,
            None => kinds.push((&event.kind, 1)),
        }
    }
    let kinds: Vec<String> = kinds
        .iter()
        .map(|(kind, count)| format!("{kind} {count}"))
        .collect();
    let by_kind = if kinds.is_empty() {
        String::new()
    } else {
        format!(" ({})", kinds.join(", "))
    };
    let _ = writeln!(out, "events:    {}{by_kind}", report.events.len());
    const SHOWN_EVENTS: usize = 10;
    for event in report.events.iter().take(SHOWN_EVENTS) {
        let _ = writeln!(
            out,
            "           {:>8.3} s  drone {:<3} {}",
            event.t_s, event.drone, event.kind
        );
    }
    if report.events.len() > SHOWN_EVENTS {
        let _ = writeln!(
            out,
            "           … {} more (see --json)",
            report.events.len() - SHOWN_EVENTS
        );
    }
    if report.contact_t_s.is_some()
        || report.detected_t_s.is_some()
        || report.motors_stopped.is_some()
    {
        let secs = |t: Option<f64>| t.map_or_else(|| "none".to_owned(), |t| format!("{t:.3} s"));
        let delay = match (report.contact_t_s, report.detected_t_s) {
            (Some(contact), Some(detected)) => format!(" (+{:.3} s)", detected - contact),
            _ => String::new(),
        };
        let stopped = match report.motors_stopped {
            Some(true) => "yes",
            Some(false) => "NO",
            None => "n/a",
        };
        let _ = writeln!(
            out,
            "landing:   contact {}, detected {}{delay}, motors stopped: {stopped}",
            secs(report.contact_t_s),
            secs(report.detected_t_s)
        );
    }
    if report.pushes.is_some() || report.detected.is_some() {
        let count = |n: Option<usize>| n.map_or_else(|| "n/a".to_owned(), |n| n.to_string());
        let _ = writeln!(
            out,
            "collision: {} pushes, {} detected, {} false detections",
            count(report.pushes),
            count(report.detected),
            report.false_detections
        );
        let pair = |mean: Option<f64>, max: Option<f64>, scale: f64, unit: &str| match (mean, max) {
            (Some(mean), Some(max)) => {
                format!(
                    "mean {:.1} {unit}, max {:.1} {unit}",
                    mean * scale,
                    max * scale
                )
            }
            _ => "n/a".to_owned(),
        };
        let _ = writeln!(
            out,
            "           delay {}; direction error {}",
            pair(
                report.detection_delay_mean_s,
                report.detection_delay_max_s,
                1000.0,
                "ms"
            ),
            pair(
                report.direction_error_mean_deg,
                report.direction_error_max_deg,
                1.0,
                "°"
            )
        );
    }
    let _ = writeln!(out, "wall:      {:.3} s", report.wall_s);
    out
}

pub(crate) fn parse_scenario_name(name: &str) -> Result<ScenarioName, String> {
    ScenarioName::parse(name).ok_or_else(|| {
        let valid: Vec<&str> = ScenarioName::ALL.iter().map(|s| s.name()).collect();
        format!("unknown scenario; valid scenarios: {}", valid.join(", "))
    })
}

pub(crate) fn parse_scenario_drones(text: &str) -> Result<usize, String> {
    crate::parse_count(text, MAX_SCENARIO_DRONES)
}

pub(crate) fn parse_mocap_tilt(text: &str) -> Result<f32, String> {
    let deg: f32 = text.parse().map_err(|e| format!("not a number: {e}"))?;
    if deg.is_finite() && deg.abs() <= MAX_MOCAP_TILT_DEG {
        Ok(deg)
    } else {
        Err(format!(
            "must be a finite angle within ±{MAX_MOCAP_TILT_DEG} degrees"
        ))
    }
}
