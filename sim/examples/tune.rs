//! Parameter sweeps of the `full` controller without the server build: flies one scenario over
//! seeds 1..=N (4 drones) for each variant of the firmware parameters and prints, per variant,
//! the mean and worst RMSE against `p_d` [m], the peak tilt [deg], false detections, crashes,
//! the profile's required tilt [deg], each seed's RMSE, and overshoot, landing delay or pushes
//! detected where the scenario has them. How issue 9's robustness changes were measured.
//!
//! ```text
//! cargo run --release -p swarmdeck-sim --example tune -- SCENARIO SEEDS WORLD VARIANT...
//!   WORLD:   `-` (default world) or world-file overrides `key=value;key=value`
//!   VARIANT: `-` (Params::full) or parameter overrides `name=value,name=value`
//! cargo run --release -p swarmdeck-sim --example tune -- matrix SEEDS [SCENARIO,...]
//!   the robustness matrix for `full` only, as markdown
//! ```
//!
//! `DUMP=SEED` also prints that seed's events.
use swarmdeck_sim::scenario::{self, Controller, ScenarioConfig, ScenarioName};
use swarmdeck_sim::world_file::WorldFile;
use swarmdeck_sim::*;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args[0] == "matrix" {
        let seeds: u64 = args[1].parse().unwrap();
        let mut cfg = swarmdeck_sim::robustness::MatrixConfig {
            seeds: (1..=seeds).collect(),
            controllers: vec![Controller::Full],
            ..Default::default()
        };
        if let Some(sc) = args.get(2) {
            cfg.scenarios = sc
                .split(',')
                .map(|n| ScenarioName::parse(n).unwrap())
                .collect();
        }
        let m = swarmdeck_sim::robustness::run(&cfg).unwrap();
        println!("{}", m.to_markdown());
        return;
    }
    let scen = ScenarioName::parse(&args[0]).unwrap();
    let seeds: u64 = args[1].parse().unwrap();
    let mut world = WorldConfig::default();
    if args[2] != "-" {
        let mut wf = WorldFile::new();
        for s in args[2].split(';') {
            wf.set(s).unwrap();
        }
        wf.apply(&mut world).unwrap();
    }
    for v in &args[3..] {
        let mut params = Controller::Full.params();
        if v != "-" {
            for kv in v.split(',') {
                let (k, x) = kv.split_once('=').unwrap();
                params.set(k, x.parse().unwrap()).unwrap();
            }
        }
        let mut out = Vec::new();
        let (mut sum, mut worst, mut tilt, mut fd, mut crash, mut need) =
            (0.0, 0.0f64, 0.0f64, 0usize, 0usize, 0.0f64);
        let mut extra = String::new();
        for seed in 1..=seeds {
            let r = scenario::run(
                scen,
                &ScenarioConfig {
                    seed,
                    drones: 4,
                    controller: Controller::Full,
                    params: Some(params),
                    world: world.clone(),
                    ..ScenarioConfig::default()
                },
            )
            .unwrap();
            sum += r.rmse_m;
            worst = worst.max(r.rmse_m);
            tilt = tilt.max(r.max_tilt_deg);
            fd += r.false_detections;
            if std::env::var("DUMP").is_ok()
                && seed == std::env::var("DUMP").unwrap().parse::<u64>().unwrap()
            {
                for e in &r.events {
                    println!("  {:.2} d{} {}", e.t_s, e.drone, e.kind);
                }
            }
            crash += usize::from(r.crashed);
            if let Some(c) = &r.crash_reason {
                println!("  seed {seed} crash {c} at {:?}", r.crash_t_s);
            }
            need = need.max(r.required_tilt_deg.unwrap_or(0.0));
            if let (Some(p), Some(d)) = (r.pushes, r.detected) {
                extra += &format!(" {d}/{p}");
            }
            if let (Some(c), Some(d)) = (r.contact_t_s, r.detected_t_s) {
                extra += &format!(" L{:.2}", d - c);
            }
            if let Some(o) = r.max_overshoot_ratio {
                extra += &format!(" o{:.2}", o);
            }
            out.push(format!("{:.3}", r.rmse_m));
        }
        println!(
            "{v:50} mean {:.4} worst {:.4} tilt {:.1} fd {fd} crash {crash} need {need:.1} | {} |{extra}",
            sum / seeds as f64,
            worst,
            tilt,
            out.join(" ")
        );
    }
}
