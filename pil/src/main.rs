//! `swarmdeck-pil`: flies a scenario with each drone's flight code on an emulated STM32F405
//! and prints the scenario report with the processor-in-the-loop figures (`docs/pil.md`).
//! `cargo xtask pil` builds the guest, makes sure QEMU is installed and runs this.
//!
//! Exit status: 0 when the flight matches the host build and the stack fits the stock
//! stabilizer task's, 1 when either check fails, 2 on a usage or start-up error.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use swarmdeck_pil::{PilReport, QemuOptions, default_elf, fly};
use swarmdeck_sim::scenario::{Controller, ScenarioConfig, ScenarioName};

const USAGE: &str = "\
usage: swarmdeck-pil [--scenario hover|step|...] [--json] [--drones N] [--seed N]
                     [--controller full|paper] [--tolerance-pwm N] [--elf PATH] [--qemu PATH]
                     [--guest-param NAME=VALUE]

Flies the scenario with every drone's firmware on QEMU's netduinoplus2 (STM32F405), lock-stepped
with the simulator, and compares each tick's motor output with the host build's.
  --scenario NAME     scenario to fly (default hover)
  --json              print the report as one JSON object
  --drones N          drones (default 1; one QEMU each)
  --seed N            seed (default 1)
  --controller NAME   full (default) or paper
  --tolerance-pwm N   largest |pwm difference| accepted (default 0: bit-identical)
  --elf PATH          guest ELF (default target/thumbv7em-none-eabihf/release/swarmdeck-pil-guest)
  --qemu PATH         emulator (default qemu-system-arm)
  --guest-param NAME=VALUE
                      the guest gets this parameter value instead of the host's (the
                      self-check: the run must then be reported as diverging)
";

struct Args {
    scenario: ScenarioName,
    json: bool,
    config: ScenarioConfig,
    tolerance_pwm: u16,
    options: QemuOptions,
}

fn parse(args: &[String]) -> Result<Args, String> {
    let target_dir = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("target"));
    let mut out = Args {
        scenario: ScenarioName::Hover,
        json: false,
        config: ScenarioConfig::default(),
        tolerance_pwm: 0,
        options: QemuOptions {
            qemu: PathBuf::from("qemu-system-arm"),
            elf: default_elf(&target_dir),
            timeout: Duration::from_secs(20),
            guest_param_override: None,
        },
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |name: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| format!("{name} needs a value"))
        };
        match a.as_str() {
            "--scenario" => {
                let v = value(a)?;
                out.scenario =
                    ScenarioName::parse(&v).ok_or_else(|| format!("unknown scenario {v:?}"))?;
            }
            "--json" => out.json = true,
            "--drones" => {
                let v = value(a)?;
                out.config.drones = v
                    .parse()
                    .ok()
                    .filter(|&n| (1..=64).contains(&n))
                    .ok_or_else(|| format!("--drones takes 1..=64, not {v:?}"))?;
            }
            "--seed" => {
                let v = value(a)?;
                out.config.seed = v.parse().map_err(|_| format!("bad seed {v:?}"))?;
            }
            "--controller" => {
                let v = value(a)?;
                out.config.controller =
                    Controller::parse(&v).ok_or_else(|| format!("unknown controller {v:?}"))?;
            }
            "--tolerance-pwm" => {
                let v = value(a)?;
                out.tolerance_pwm = v.parse().map_err(|_| format!("bad tolerance {v:?}"))?;
            }
            "--guest-param" => {
                let v = value(a)?;
                let (name, x) = v
                    .split_once('=')
                    .ok_or_else(|| format!("--guest-param takes NAME=VALUE, not {v:?}"))?;
                let index = swarmdeck_firmware::Params::index_of(name)
                    .ok_or_else(|| format!("unknown parameter {name:?}"))?;
                let x: f32 = x.parse().map_err(|_| format!("bad value in {v:?}"))?;
                out.options.guest_param_override = Some((index, x));
            }
            "--elf" => out.options.elf = PathBuf::from(value(a)?),
            "--qemu" => out.options.qemu = PathBuf::from(value(a)?),
            "-h" | "--help" => return Err(String::new()),
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    Ok(out)
}

fn summary(r: &PilReport) -> String {
    let mut s = format!(
        "{} ({} drone{}, seed {}): rmse {:.4} m, max tilt {:.2}°\n",
        r.report.scenario,
        r.report.drones,
        if r.report.drones == 1 { "" } else { "s" },
        r.report.seed,
        r.report.rmse_m,
        r.report.max_tilt_deg
    );
    for d in &r.drones {
        s += &format!(
            "  drone {}: {} ticks on the STM32F405, {} differing (max |Δpwm| {}), events {}, refused {}{}\n",
            d.drone,
            d.ticks,
            d.differing_ticks,
            d.max_abs_dpwm,
            if d.events.matches { "match" } else { "DIFFER" },
            d.refused,
            d.error
                .as_ref()
                .map_or(String::new(), |e| format!(", error: {e}"))
        );
    }
    s += &format!(
        "  max_stack_bytes {} (budget {}: the stock stabilizer task stack), instructions_per_tick median {} max {}\n",
        r.max_stack_bytes,
        r.stack_budget_bytes,
        r.instructions_per_tick.median,
        r.instructions_per_tick.max
    );
    s += &format!(
        "  matches host build: {}, stack fits: {}, counter counts instructions: {} ({} for {})",
        r.matches_host,
        r.stack_fits,
        r.counter_counts_instructions,
        r.counter_calibration[0],
        r.counter_calibration[1]
    );
    s
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let args = match parse(&args) {
        Ok(a) => a,
        Err(e) => {
            if !e.is_empty() {
                eprintln!("swarmdeck-pil: {e}");
            }
            eprint!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    let report = match fly(
        args.scenario,
        &args.config,
        &args.options,
        args.tolerance_pwm,
    ) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("swarmdeck-pil: {e:#}");
            return ExitCode::from(2);
        }
    };
    if args.json {
        match serde_json::to_string(&report) {
            Ok(s) => println!("{s}"),
            Err(e) => {
                eprintln!("swarmdeck-pil: {e}");
                return ExitCode::from(2);
            }
        }
    } else {
        println!("{}", summary(&report));
    }
    if report.passed() {
        ExitCode::SUCCESS
    } else {
        eprintln!("swarmdeck-pil: {}", summary(&report));
        ExitCode::FAILURE
    }
}
