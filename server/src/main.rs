//! `swarmdeck`: the one binary of the project.
//!
//! With no subcommand: the mission server and web console (`serve.rs`). Subcommands: the
//! paper's scenarios (`swarmdeck scenario NAME`), the simulator benchmark (`swarmdeck bench
//! sim`), the simulated swarm as CRTP/UDP endpoints for stock clients (`swarmdeck sim
//! --crtp-udp BASEPORT`), and a link check (`swarmdeck link-check URI...`).

mod cli_scenario;
mod cli_serve;
mod cli_world;
mod plot;

use cli_scenario::{ScenarioArgs, parse_scenario_drones, parse_scenario_name, run_scenario};
use cli_serve::ServeArgs;
use cli_world::WorldArgs;

use std::io::Write as _;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{CommandFactory, Parser, Subcommand};
use swarmdeck_server::link::{AnyLink, Delivery, Link as _, LinkUri};
use swarmdeck_server::sim_serve::{self, SimServeConfig, SimServer};
use swarmdeck_sim::scenario::ScenarioName;

/// Largest swarm the benchmark may step (memory stays well under 1 GB).
const MAX_BENCH_DRONES: usize = 100_000;

/// Swarmdeck: a mission console for Crazyflie-class nano quadrotor swarms.
///
/// With no subcommand it runs the mission server: a simulated swarm (8 drones by default) on
/// the simulated radio, the web console and the API at http://127.0.0.1:8080.
#[derive(Debug, Parser)]
#[command(name = "swarmdeck", version, about, long_about = None, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(flatten)]
    serve: ServeArgs,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fly one of the paper's scenarios in the simulator and score it.
    Scenario(ScenarioArgs),
    /// Run the simulated swarm paced to wall-clock time, drone i a CRTP/UDP endpoint on
    /// 127.0.0.1:(BASEPORT + i) for the stock Python client (`udp://127.0.0.1:BASEPORT`);
    /// the simulator sends the drones their mocap poses. Runs until Ctrl-C or SIGTERM.
    Sim(SimArgs),
    /// Open links and report on them: radio://DONGLE/CHANNEL/RATE[/ADDRESS][?safelink=0],
    /// radiobroadcast://DONGLE/CHANNEL/RATE or udp://IP:PORT. A missing Crazyradio is an error (exit 1).
    LinkCheck {
        /// The links.
        #[arg(value_name = "URI", value_parser = parse_link_uri, required = true)]
        links: Vec<LinkUri>,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        bench: BenchCommand,
    },
    /// Fly every scenario under every perturbation of the robustness matrix (both controllers,
    /// several seeds) and print the markdown table that `cargo xtask robustness` writes into
    /// BENCHMARKS.md.
    Robustness(RobustnessArgs),
}

#[derive(Debug, clap::Args)]
struct RobustnessArgs {
    /// Seeds, comma-separated; each flies every cell once.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3")]
    seeds: Vec<u64>,
    /// Drones per run (the swarm scenario always flies its own 8).
    #[arg(long, default_value_t = 4, value_parser = parse_scenario_drones)]
    drones: usize,
    /// Only these scenarios (comma-separated names); all by default.
    #[arg(long, value_delimiter = ',', value_parser = parse_scenario_name)]
    scenarios: Vec<ScenarioName>,
}

#[derive(Debug, clap::Args)]
struct SimArgs {
    /// Number of drones, 1 to 100, on a 1 m grid.
    #[arg(long, default_value_t = 1, value_parser = parse_sim_drones)]
    drones: usize,
    /// Drone i answers CRTP over UDP on 127.0.0.1:(BASEPORT + i) (cflib scans 19850..=19859).
    #[arg(long = "crtp-udp", value_name = "BASEPORT", value_parser = clap::value_parser!(u16).range(1..))]
    crtp_udp: u16,
    /// RNG seed of the world.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Play the motion-capture system for a ground station: publish the drones' mocap frames
    /// (the world's mocap noise, latency, jitter, dropouts) as a Vicon UDP object stream to
    /// vicon-udp://HOST:PORT, bodies cf0, cf1, …, instead of sending the drones their poses
    /// (docs/mocap-stream.md).
    #[arg(long = "mocap-out", value_name = "URI", value_parser = parse_mocap_out_arg)]
    mocap_out: Option<std::net::SocketAddr>,
    #[command(flatten)]
    world: WorldArgs,
}

fn parse_mocap_out_arg(text: &str) -> Result<std::net::SocketAddr, String> {
    sim_serve::parse_mocap_out(text).map_err(|e| e.to_string())
}

impl SimArgs {
    fn config(&self) -> Result<SimServeConfig, swarmdeck_sim::world_file::WorldFileError> {
        Ok(SimServeConfig {
            drones: self.drones,
            base_port: self.crtp_udp,
            seed: self.seed,
            world: self.world.world_config(None)?,
            mocap_out: self.mocap_out,
        })
    }
}

#[derive(Debug, Subcommand)]
enum BenchCommand {
    /// Hover-swarm simulator throughput; prints one JSON line.
    Sim(BenchSimArgs),
}

#[derive(Debug, clap::Args)]
struct BenchSimArgs {
    /// Number of drones.
    #[arg(long, value_parser = parse_bench_drones)]
    drones: usize,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Simulated seconds timed, after 1 s of untimed warm-up [s].
    #[arg(long, default_value_t = 5.0, value_parser = parse_bench_secs)]
    secs: f64,
}

fn main() -> ExitCode {
    // Usage errors exit with 2 (clap, and a bad world file or key); run-time errors with 1,
    // as one line and its causes.
    let cli = Cli::parse();
    init_logging();
    if let Some(Command::Sim(args)) = &cli.command {
        match args.config() {
            Err(e) => {
                eprintln!("swarmdeck: error: {e}");
                return ExitCode::from(2);
            }
            Ok(config) => {
                if let Err(e) = config.validate() {
                    let mut cli = Cli::command();
                    cli.build();
                    let mut sim = cli.find_subcommand_mut("sim").cloned().unwrap_or(cli);
                    sim.error(clap::error::ErrorKind::ValueValidation, e).exit();
                }
            }
        }
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // A closed stdout (`swarmdeck ... | head`) ends the run quietly.
        Err(err) if is_broken_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("swarmdeck: error: {err:#}");
            exit_code(&err)
        }
    }
}

/// 2 for a usage error (a bad world file or key), else 1.
fn exit_code(err: &anyhow::Error) -> ExitCode {
    if cli_world::is_world_error(err) {
        ExitCode::from(2)
    } else {
        ExitCode::FAILURE
    }
}

fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain()
        .filter_map(|cause| cause.downcast_ref::<std::io::Error>())
        .any(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Some(Command::Scenario(args)) => run_scenario(&args),
        Some(Command::Sim(args)) => run_sim(&args),
        Some(Command::Bench {
            bench: BenchCommand::Sim(args),
        }) => run_bench_sim(&args),
        Some(Command::LinkCheck { links }) => run_links(&links),
        Some(Command::Robustness(args)) => run_robustness(&args),
        None => cli_serve::run(cli.serve),
    }
}

fn run_robustness(args: &RobustnessArgs) -> Result<()> {
    use swarmdeck_sim::robustness::{self, MatrixConfig};
    if args.seeds.is_empty() {
        anyhow::bail!("--seeds needs at least one seed");
    }
    let mut config = MatrixConfig {
        seeds: args.seeds.clone(),
        drones: args.drones,
        ..MatrixConfig::default()
    };
    if !args.scenarios.is_empty() {
        config.scenarios = args.scenarios.clone();
    }
    let started = std::time::Instant::now();
    let matrix = robustness::run(&config).context("flying the robustness matrix")?;
    let (pass, total) = matrix.passed();
    eprintln!(
        "robustness: {pass} of {total} cells pass ({:.0} s)",
        started.elapsed().as_secs_f64()
    );
    let mut stdout = std::io::stdout().lock();
    write!(stdout, "{}", matrix.to_markdown())?;
    stdout.flush()?;
    Ok(())
}

fn parse_link_uri(text: &str) -> Result<LinkUri, String> {
    text.parse().map_err(|e| format!("{e}"))
}

/// Null polls sent to a radio link's drone to report whether it answers.
const LINK_PROBE_POLLS: u32 = 10;

/// Opens each link and reports it; the first that fails to open ends the run with its error.
fn run_links(uris: &[LinkUri]) -> Result<()> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    runtime.block_on(async {
        let mut stdout = std::io::stdout().lock();
        for uri in uris {
            let mut link = AnyLink::open(uri).await.with_context(|| uri.to_string())?;
            writeln!(stdout, "{uri}: open: {}", link.describe())?;
            if let LinkUri::Radio(radio) = uri
                && !radio.broadcast
            {
                let mut acked = 0;
                for _ in 0..LINK_PROBE_POLLS {
                    if let Delivery::Acked { .. } = link
                        .poll(radio.address)
                        .await
                        .with_context(|| uri.to_string())?
                    {
                        acked += 1;
                    }
                }
                writeln!(
                    stdout,
                    "{uri}: drone {}: {acked}/{LINK_PROBE_POLLS} polls acknowledged",
                    radio.address
                )?;
            }
        }
        stdout.flush()?;
        Ok(())
    })
}

/// Serves the simulated swarm over CRTP/UDP until Ctrl-C or SIGTERM.
fn run_sim(args: &SimArgs) -> Result<()> {
    let config = args.config()?;
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    runtime.block_on(async {
        let server = SimServer::bind(config.clone()).await?;
        let mut stdout = std::io::stdout().lock();
        let drones = if config.drones == 1 { "drone" } else { "drones" };
        let mocap = match config.mocap_out {
            Some(dest) => format!("mocap published as Vicon UDP to {dest} (bodies cf0…), no poses sent to the drones"),
            None => "mocap poses sent over CRTP".to_owned(),
        };
        writeln!(
            stdout,
            "swarmdeck sim: {} {drones}, seed {}, paced to wall-clock time, {mocap}",
            config.drones, config.seed
        )?;
        for (i, uri) in server.uris().iter().enumerate() {
            let (x, y) = config.spawn_xy(i);
            writeln!(stdout, "drone {i}: {uri} (x {x:.1} m, y {y:.1} m)")?;
        }
        writeln!(stdout, "ready")?;
        stdout.flush()?;
        drop(stdout);
        let stats = server.run(shutdown_signal()).await;
        eprintln!(
            "swarmdeck sim: stopped after {:.3} s simulated; datagrams in {}, out {}, null probes {}, malformed {}, refused {}, send failures {}, lag drops {}, mocap packets {} ({} failed)",
            stats.sim_time_ms as f64 / 1000.0,
            stats.datagrams_in,
            stats.datagrams_out,
            stats.null_probes,
            stats.malformed,
            stats.refused,
            stats.send_failed,
            stats.lag_drops,
            stats.mocap_packets,
            stats.mocap_send_failed
        );
        Ok(())
    })
}

/// Completes on Ctrl-C (SIGINT) or, on Unix, SIGTERM. If the handlers cannot be installed it
/// never completes (the process then ends by the default action of the signal).
pub(crate) async fn shutdown_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {}
        () = term => {}
    }
}

fn run_bench_sim(args: &BenchSimArgs) -> Result<()> {
    let line = hover_bench_json(args.drones, args.threads, args.secs)?;
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{line}")?;
    stdout.flush()?;
    Ok(())
}

/// Runs the hover-swarm benchmark and returns its result as one JSON line.
fn hover_bench_json(n_drones: usize, threads: usize, secs: f64) -> Result<String> {
    let result = swarmdeck_sim::bench::run_hover_bench(n_drones, threads, secs);
    serde_json::to_string(&result).context("serialising the benchmark result")
}

fn parse_count(text: &str, max: usize) -> Result<usize, String> {
    let n: usize = text
        .parse()
        .map_err(|e| format!("not a whole number: {e}"))?;
    if (1..=max).contains(&n) {
        Ok(n)
    } else {
        Err(format!("must be between 1 and {max}"))
    }
}

/// Log lines on stderr, filtered by `RUST_LOG` (default `warn`: link, mocap and radio
/// warnings only; `RUST_LOG=info` adds one line per HTTP request and every swarm event). The
/// `log` records of the crates below (nusb, tungstenite, mcap) arrive through tracing-log.
fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .try_init();
}

fn parse_sim_drones(text: &str) -> Result<usize, String> {
    parse_count(text, sim_serve::MAX_DRONES)
}

fn parse_bench_drones(text: &str) -> Result<usize, String> {
    parse_count(text, MAX_BENCH_DRONES)
}

fn parse_bench_secs(text: &str) -> Result<f64, String> {
    let secs: f64 = text.parse().map_err(|e| format!("not a number: {e}"))?;
    if secs.is_finite() && secs > 0.0 && secs <= 3600.0 {
        Ok(secs)
    } else {
        Err("must be a positive number of seconds, at most 3600".to_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli_scenario::{FlightComputerArg, summary};
    use swarmdeck_sim::scenario::ScenarioEvent;
    use swarmdeck_sim::scenario::{self, Controller, ScenarioConfig, ScenarioReport};

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("swarmdeck").chain(args.iter().copied()))
    }

    #[test]
    fn links_are_repeatable_and_checked_at_parse_time() {
        let cli = parse(&[
            "--link",
            "radio://0/80/2M",
            "--link",
            "udp://127.0.0.1:19850",
        ])
        .unwrap();
        assert_eq!(cli.serve.links.len(), 2);
        assert!(cli.command.is_none());
        let err = parse(&["--link", "radio://0/200/2M"]).unwrap_err();
        assert_eq!(err.exit_code(), 2);
        assert!(err.to_string().contains("channel"), "{err}");
        // Links are a top-level mode: not mixed with a subcommand.
        assert!(parse(&["--link", "radio://0/80/2M", "scenario", "hover"]).is_err());
    }

    #[test]
    fn a_missing_dongle_is_a_one_line_error() {
        let uri: LinkUri = "radio://7/80/2M".parse().unwrap();
        let err = run_links(&[uri]).unwrap_err();
        let text = format!("{err:#}");
        assert!(
            text.starts_with("radio://7/80/2M/E7E7E7E7E7: no Crazyradio found"),
            "{text}"
        );
        assert!(!text.contains('\n'));
    }

    #[test]
    fn cli_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn scenario_defaults_match_the_config_defaults() {
        let Some(Command::Scenario(args)) = parse(&["scenario", "hover"]).unwrap().command else {
            panic!("not a scenario command");
        };
        let defaults = ScenarioConfig::default();
        assert_eq!(args.name, ScenarioName::Hover);
        assert_eq!(args.seed, defaults.seed);
        assert_eq!(args.drones, defaults.drones);
        assert_eq!(args.mocap_tilt_deg, None);
        assert_eq!(Controller::from(args.controller), defaults.controller);
        assert!(!args.json);
        assert_eq!(args.config().unwrap(), defaults);
    }

    #[test]
    fn the_c_abi_flight_computer_is_chosen_on_the_command_line() {
        let Some(Command::Scenario(args)) =
            parse(&["scenario", "step", "--flight-computer", "c-abi"])
                .unwrap()
                .command
        else {
            panic!("not a scenario command");
        };
        assert!(matches!(args.flight_computer, FlightComputerArg::CAbi));
        assert!(parse(&["scenario", "step", "--flight-computer", "pil"]).is_err());
    }

    fn example_world(name: &str) -> String {
        format!("{}/../examples/worlds/{name}", env!("CARGO_MANIFEST_DIR"))
    }

    fn scenario_args(args: &[&str]) -> ScenarioArgs {
        let Some(Command::Scenario(args)) = parse(args).unwrap().command else {
            panic!("not a scenario command");
        };
        args
    }

    #[test]
    fn scenario_world_file_set_and_tilt_shorthand() {
        let world = example_world("gusty.toml");
        let args = scenario_args(&[
            "scenario",
            "hover",
            "--world",
            &world,
            "--set",
            "env.gust_m_s=0.7",
            "--set",
            "mocap.tilt_deg=2",
        ]);
        let config = args.config().unwrap();
        assert_eq!(config.world.env.gust_m_s, 0.7, "--set wins over the file");
        assert_eq!(config.world.mocap.rate_hz, 100, "from the file");
        assert_eq!(config.world.mocap.tilt_deg, 2.0);
        // The shorthand wins over the file and --set, even when 0.
        let args = scenario_args(&[
            "scenario",
            "hover",
            "--set",
            "mocap.tilt_deg=2",
            "--mocap-tilt-deg",
            "0",
        ]);
        assert_eq!(args.config().unwrap().world.mocap.tilt_deg, 0.0);
        let args = scenario_args(&["scenario", "hover", "--mocap-tilt-deg", "-3"]);
        let config = args.config().unwrap();
        assert_eq!(
            (config.mocap_tilt_deg, config.world.mocap.tilt_deg),
            (-3.0, -3.0)
        );
    }

    #[test]
    fn bad_world_keys_and_files_are_usage_errors() {
        for args in [
            &["scenario", "hover", "--set", "env.gust=1"][..],
            &["scenario", "hover", "--set", "radio.loss=2"],
            &["scenario", "hover", "--set", "env.downwash"],
            &["scenario", "hover", "--world", "no-such-world.toml"],
            &["sim", "--crtp-udp", "19850", "--set", "imu.delay_s=1"],
            &["--set", "plant.mass_kg=0"],
        ] {
            let cli = parse(args).unwrap();
            let err = match &cli.command {
                Some(Command::Sim(sim)) => anyhow::Error::from(sim.config().unwrap_err()),
                _ => run(cli).unwrap_err(),
            };
            let text = format!("{err:#}");
            assert!(cli_world::is_world_error(&err), "{args:?}: {text}");
            assert!(!text.contains('\n'), "{text}");
            assert_eq!(exit_code(&err), ExitCode::from(2), "{args:?}");
        }
        let err = run(parse(&["scenario", "hover", "--set", "env.gust=1"]).unwrap()).unwrap_err();
        assert!(
            format!("{err:#}").contains("did you mean `env.gust_m_s`"),
            "{err:#}"
        );
    }

    #[test]
    fn sim_and_server_take_the_world() {
        let world = example_world("damaged-prop.toml");
        let cli = parse(&["sim", "--crtp-udp", "19850", "--world", &world]).unwrap();
        let Some(Command::Sim(args)) = cli.command else {
            panic!("not a sim command");
        };
        let config = args.config().unwrap();
        assert_eq!(config.world.imu.vibration_m_s2, 1.5);
        assert!(config.world().is_ok());
        let cli = parse(&["--world", &world, "--set", "env.downwash=true"]).unwrap();
        let world = cli.serve.world.world_config(None).unwrap();
        assert!(world.env.downwash);
        assert_eq!(world.imu.vibration_m_s2, 1.5);
    }

    #[test]
    fn scenario_runs_end_to_end_in_a_world_file() {
        let world = example_world("damaged-prop.toml");
        let args = scenario_args(&[
            "scenario",
            "hover",
            "--world",
            &world,
            "--set",
            "env.gust_m_s=0.1",
            "--json",
        ]);
        assert!(args.json);
        let config = args.config().unwrap();
        let report = scenario::run(args.name, &config).unwrap();
        assert_eq!(report.scenario, "hover");
        assert!(
            report.rmse_m.is_finite() && report.rmse_m < 0.5,
            "{}",
            report.rmse_m
        );
        assert!(serde_json::to_string(&report).is_ok());
    }

    #[test]
    fn unknown_scenario_lists_the_valid_ones_and_exits_2() {
        let err = parse(&["scenario", "loop"]).unwrap_err();
        assert_eq!(err.exit_code(), 2);
        let message = err.to_string();
        for name in ScenarioName::ALL {
            assert!(message.contains(name.name()), "{message}");
        }
    }

    #[test]
    fn out_of_range_inputs_are_errors() {
        for args in [
            &["scenario", "hover", "--drones", "0"][..],
            &["scenario", "hover", "--drones", "1001"],
            &["scenario", "hover", "--mocap-tilt-deg", "45.5"],
            &["scenario", "hover", "--mocap-tilt-deg", "NaN"],
            &["scenario", "hover", "--mocap-tilt-deg", "inf"],
            &["scenario", "hover", "--controller", "pid"],
            &["bench", "sim"],
            &["bench", "sim", "--drones", "0"],
            &["bench", "sim", "--drones", "10", "--secs", "0"],
        ] {
            let err = parse(args).unwrap_err();
            assert_eq!(err.exit_code(), 2, "{args:?}");
        }
    }

    #[test]
    fn sim_args_parse_and_ranges_are_checked() {
        let cli = parse(&["sim", "--drones", "3", "--crtp-udp", "19850", "--seed", "7"]).unwrap();
        let Some(Command::Sim(args)) = cli.command else {
            panic!("not a sim command");
        };
        assert_eq!(
            args.config().unwrap(),
            SimServeConfig {
                drones: 3,
                base_port: 19850,
                seed: 7,
                world: swarmdeck_sim::WorldConfig::default(),
                mocap_out: None,
            }
        );
        let cli = parse(&[
            "sim",
            "--crtp-udp",
            "19850",
            "--mocap-out",
            "vicon-udp://127.0.0.1:51009",
        ])
        .unwrap();
        let Some(Command::Sim(args)) = cli.command else {
            panic!("not a sim command");
        };
        assert_eq!(
            args.config().unwrap().mocap_out,
            Some("127.0.0.1:51009".parse().unwrap())
        );
        assert!(args.config().unwrap().validate().is_ok());
        for bad in [
            &["sim"][..],
            &["sim", "--crtp-udp", "0"],
            &["sim", "--crtp-udp", "65536"],
            &["sim", "--crtp-udp", "19850", "--drones", "0"],
            &[
                "sim",
                "--crtp-udp",
                "19850",
                "--mocap-out",
                "natnet://127.0.0.1",
            ],
            &["sim", "--crtp-udp", "19850", "--drones", "101"],
        ] {
            assert_eq!(parse(bad).unwrap_err().exit_code(), 2, "{bad:?}");
        }
        // Parses, but the ports run past 65535: refused before anything is bound.
        let cli = parse(&["sim", "--drones", "10", "--crtp-udp", "65530"]).unwrap();
        let Some(Command::Sim(args)) = cli.command else {
            panic!("not a sim command");
        };
        let err = args.config().unwrap().validate().unwrap_err().to_string();
        assert!(err.contains("65530..=65539"), "{err}");
    }

    #[test]
    fn negative_tilt_and_paper_controller_parse() {
        let cli = parse(&[
            "scenario",
            "step",
            "--mocap-tilt-deg",
            "-5",
            "--controller",
            "paper",
        ]);
        let Some(Command::Scenario(args)) = cli.unwrap().command else {
            panic!("not a scenario command");
        };
        assert_eq!(args.mocap_tilt_deg, Some(-5.0));
        assert_eq!(Controller::from(args.controller), Controller::Paper);
    }

    #[test]
    fn bench_sim_defaults() {
        let cli = parse(&["bench", "sim", "--drones", "100"]).unwrap();
        let Some(Command::Bench {
            bench: BenchCommand::Sim(args),
        }) = cli.command
        else {
            panic!("not a bench command");
        };
        assert_eq!((args.drones, args.threads, args.secs), (100, 1, 5.0));
    }

    #[test]
    fn summary_shows_landing_and_collision_fields_only_when_present() {
        let mut report = ScenarioReport {
            scenario: "hover".into(),
            drones: 1,
            ..Default::default()
        };
        let text = summary(&report);
        assert!(text.contains("rmse:"));
        assert!(!text.contains("landing:"));
        assert!(!text.contains("collision:"));
        assert!(!text.contains("overshoot:"));
        report.contact_t_s = Some(10.0);
        report.detected_t_s = Some(10.25);
        report.motors_stopped = Some(true);
        report.pushes = Some(8);
        report.detected = Some(7);
        report.false_detections = 0;
        report.detection_delay_mean_s = Some(0.05);
        report.detection_delay_max_s = Some(0.08);
        report.direction_error_mean_deg = Some(10.0);
        report.direction_error_max_deg = Some(20.0);
        report.required_tilt_deg = Some(12.0);
        report.max_overshoot_m = Some(0.05);
        report.max_overshoot_ratio = Some(0.05);
        let text = summary(&report);
        assert!(text.contains("+0.250 s"), "{text}");
        assert!(text.contains("motors stopped: yes"));
        assert!(text.contains("8 pushes, 7 detected, 0 false detections"));
        assert!(text.contains("5.0 % of the step"));
        assert!(text.contains("delay mean 50.0 ms, max 80.0 ms"), "{text}");
        assert!(
            text.contains("direction error mean 10.0 °, max 20.0 °"),
            "{text}"
        );
        assert!(text.contains("the setpoints need 12.00°"), "{text}");
        assert!(text.contains("crashed:   no"), "{text}");
        report.crashed = true;
        report.crash_reason = Some("drone 1 at 3.00 s: floor contact at 2.00 m/s".into());
        assert!(summary(&report).contains("CRASHED: drone 1 at 3.00 s"));
        report.events = [
            "takeoff_complete",
            "collision_detected",
            "collision_detected",
        ]
        .into_iter()
        .enumerate()
        .map(|(i, kind)| ScenarioEvent {
            t_s: i as f64,
            drone: 0,
            kind: kind.into(),
        })
        .collect();
        let text = summary(&report);
        assert!(
            text.contains("events:    3 (takeoff_complete 1, collision_detected 2)"),
            "{text}"
        );
    }
}
