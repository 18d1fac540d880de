//! `swarmdeck` with no subcommand: the mission server. Settings come from the command line and,
//! beneath it, an optional TOML file (`--config FILE`, the same names with `_` for `-`):
//!
//! ```toml
//! drones = 8
//! listen = "127.0.0.1:8080"
//! links = ["sim"]
//! mocap = "sim"
//! record = "flights"
//! seed = 1
//! allow_hosts = ["drones.lab"] # names besides loopback and the bound address (Host header)
//! manual_speed_m_s = 1.5
//! world = "worlds/gusty.toml" # a world file, relative to this file (docs/world-file.md)
//! [geofence]
//! min_m = [-3.0, -3.0, 0.0]
//! max_m = [3.0, 3.0, 2.0]
//! ```

use std::io::Write as _;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use swarmdeck_protocol::console::Aabb;
use swarmdeck_server::api::ApiConfig;
use swarmdeck_server::link::{AnyLink, LinkUri};
use swarmdeck_server::mocap::{self, BodyMap, MocapUri};
use swarmdeck_server::real::RealBackend;
use swarmdeck_server::record::{Recorder, RecorderTask, Recording};
use swarmdeck_server::runtime::{Observer, Runtime};
use swarmdeck_server::runtime::{Pace, RuntimeConfig};
use swarmdeck_server::serve::Server;
use swarmdeck_server::swarm::SwarmConfig;
use swarmdeck_server::web_assets::WebSource;

/// Default address of the console.
pub const DEFAULT_LISTEN: &str = "127.0.0.1:8080";

/// The mission server's options.
#[derive(Debug, Default, clap::Args)]
pub struct ServeArgs {
    /// Simulated drones [default: 8].
    #[arg(long)]
    drones: Option<usize>,
    /// Address to serve the console and API on [default: 127.0.0.1:8080]. Beyond loopback an
    /// access token is needed (given with --token, or generated and printed).
    #[arg(long, value_name = "ADDR")]
    listen: Option<SocketAddr>,
    /// Where the drones are (repeatable): sim (the simulated radio), udp://IP:PORT, or
    /// radio://DONGLE/CHANNEL/RATE[/ADDRESS] [default: sim].
    #[arg(long = "link", value_name = "URI", value_parser = parse_link_arg)]
    pub(crate) links: Vec<String>,
    /// Motion capture: sim, natnet://HOST, vicon-udp://:PORT or replay:FILE [default: sim].
    #[arg(long, value_name = "URI")]
    mocap: Option<String>,
    /// Record every flight (telemetry, commands, events) to an MCAP file in DIR.
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// Replay a recording (an MCAP file made with --record) to the console instead of flying,
    /// with play, pause and seek.
    #[arg(long, value_name = "FILE")]
    replay: Option<PathBuf>,
    /// A TOML file with these settings (the command line wins).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Access token for the API and console (`?token=` or `Authorization: Bearer`).
    #[arg(long, value_name = "TOKEN")]
    token: Option<String>,
    /// Simulator seed [default: 1].
    #[arg(long)]
    seed: Option<u64>,
    /// realtime (paced to the wall clock) or lockstep (flight time moves only on
    /// `POST /api/v1/sim/step`, for scripts and tests) [default: realtime].
    #[arg(long, value_name = "PACE")]
    pace: Option<String>,
    /// Flight seconds per wall second in realtime pace [default: 1].
    #[arg(long, value_name = "SCALE")]
    time_scale: Option<f64>,
    /// Serve the web console from this folder [default: the copy embedded in the binary, else
    /// the `web` folder beside the binary or its parent, i.e. `target/web` after
    /// `cargo xtask build-web`].
    #[arg(long, value_name = "DIR")]
    web_dir: Option<PathBuf>,
    /// Another origin whose pages may use the API and WebSocket, as browsers send it
    /// (`http://host:port`; repeatable).
    #[arg(long = "allow-origin", value_name = "ORIGIN")]
    allow_origins: Vec<String>,
    /// Another name this server may be reached by (the `Host` header; loopback names and the
    /// bound address always work; repeatable).
    #[arg(long = "allow-host", value_name = "NAME")]
    allow_hosts: Vec<String>,
    /// The simulated swarm's world (`--world FILE`, `--set KEY=VALUE`).
    #[command(flatten)]
    pub(crate) world: crate::cli_world::WorldArgs,
}

/// Checks a `--link` value at parse time: `sim` or a link URI.
fn parse_link_arg(text: &str) -> Result<String, String> {
    if text == "sim" {
        return Ok(text.to_owned());
    }
    text.parse::<LinkUri>()
        .map(|_| text.to_owned())
        .map_err(|e| format!("{e}"))
}

/// The TOML file.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FileConfig {
    drones: Option<usize>,
    listen: Option<SocketAddr>,
    #[serde(default)]
    links: Vec<String>,
    mocap: Option<String>,
    record: Option<PathBuf>,
    token: Option<String>,
    seed: Option<u64>,
    pace: Option<String>,
    time_scale: Option<f64>,
    web_dir: Option<PathBuf>,
    #[serde(default)]
    allow_origins: Vec<String>,
    #[serde(default)]
    allow_hosts: Vec<String>,
    geofence: Option<Aabb>,
    #[serde(default)]
    obstacles: Vec<Aabb>,
    manual_speed_m_s: Option<f32>,
    cruise_speed_m_s: Option<f32>,
    min_separation_m: Option<f32>,
    low_battery_v: Option<f32>,
    /// A world file, relative to the config file.
    world: Option<PathBuf>,
}

fn read_file_config(path: &Path) -> Result<FileConfig> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the config file {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("config file {}", path.display()))
}

/// A fresh random access token (128 bits, hex).
fn generate_token() -> Result<String> {
    let mut bytes = [0u8; 16];
    let mut f = std::fs::File::open("/dev/urandom").context("opening /dev/urandom for a token")?;
    std::io::Read::read_exact(&mut f, &mut bytes).context("reading /dev/urandom")?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// The page when no folder is given: the copy embedded in the binary, else a built site beside it.
fn default_web() -> Option<WebSource> {
    WebSource::embedded().or_else(|| {
        let exe = std::env::current_exe().ok()?;
        let dir = exe.parent()?;
        [dir.join("web"), dir.parent()?.join("web")]
            .iter()
            .find_map(|d| WebSource::dir(d))
    })
}

/// Runs the mission server until Ctrl-C or SIGTERM.
pub fn run(args: ServeArgs) -> Result<()> {
    let file = match &args.config {
        Some(p) => read_file_config(p)?,
        None => FileConfig::default(),
    };
    // The world is checked before anything starts (a bad one is a usage error, exit code 2).
    let file_world = match (&file.world, &args.config) {
        (Some(w), Some(cfg)) => Some(cfg.parent().unwrap_or(Path::new("")).join(w)),
        _ => None,
    };
    let world = args
        .world
        .world_config(file_world.as_deref())
        .context("the simulated world")?;
    let drones = args.drones.or(file.drones).unwrap_or(8);
    let listen = match args.listen.or(file.listen) {
        Some(a) => a,
        None => DEFAULT_LISTEN.parse().context("default address")?,
    };
    let links = if args.links.is_empty() {
        file.links.clone()
    } else {
        args.links.clone()
    };
    let mocap = args
        .mocap
        .clone()
        .or(file.mocap.clone())
        .unwrap_or_else(|| "sim".into());
    let record = args.record.clone().or(file.record.clone());
    let seed = args.seed.or(file.seed).unwrap_or(1);
    let pace = match args
        .pace
        .as_deref()
        .or(file.pace.as_deref())
        .unwrap_or("realtime")
    {
        "realtime" => Pace::RealTime {
            scale: args.time_scale.or(file.time_scale).unwrap_or(1.0),
        },
        "lockstep" => Pace::Lockstep,
        other => bail!("--pace {other:?}: must be realtime or lockstep"),
    };
    let mut swarm = SwarmConfig::default();
    if let Some(g) = file.geofence {
        swarm.geofence = g;
    }
    if let Some(v) = file.manual_speed_m_s {
        swarm.manual_speed_m_s = v;
    }
    if let Some(v) = file.cruise_speed_m_s {
        swarm.cruise_speed_m_s = v;
    }
    if let Some(v) = file.min_separation_m {
        swarm.min_separation_m = v;
    }
    if let Some(v) = file.low_battery_v {
        swarm.low_battery_v = v;
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    runtime.block_on(async move {
        // Real links are opened first so a missing dongle is one clear error.
        let mut real = Vec::new();
        for text in &links {
            if text == "sim" {
                continue;
            }
            let uri: LinkUri = text
                .parse()
                .map_err(|e| anyhow::anyhow!("--link {text}: {e}"))?;
            let link = AnyLink::open(&uri).await.with_context(|| uri.to_string())?;
            real.push((uri, link));
        }
        let mocap_uri: MocapUri = mocap
            .parse()
            .map_err(|e| anyhow::anyhow!("--mocap {mocap}: {e}"))?;
        if !real.is_empty() && links.iter().any(|l| l == "sim") {
            bail!("--link sim and real links cannot be mixed in one server");
        }
        let real_backend = if real.is_empty() {
            if mocap_uri != MocapUri::Sim {
                bail!(
                    "--mocap {mocap}: the simulated swarm uses the simulator's mocap; an \
                     external mocap source is for real links (--link radio://… or udp://…)"
                );
            }
            None
        } else {
            if mocap_uri == MocapUri::Sim {
                bail!(
                    "real drones need a motion-capture source: --mocap natnet://HOST, \
                     vicon-udp://:PORT or replay:FILE"
                );
            }
            let handle = mocap::start(&mocap_uri, BodyMap::new())
                .await
                .with_context(|| format!("--mocap {mocap}"))?;
            let uris: Vec<LinkUri> = real.into_iter().map(|(u, _)| u).collect();
            Some(
                RealBackend::open(&uris, handle, RuntimeConfig::default().link_timeout_s)
                    .await
                    .context("opening the links")?,
            )
        };
        let mut observers: Vec<Box<dyn Observer>> = Vec::new();
        let mut recorder = None;
        if let Some(dir) = &record {
            let r = Recorder::create(dir).with_context(|| format!("--record {}", dir.display()))?;
            let path = r.path().to_path_buf();
            let (tx, task) = RecorderTask::spawn(r).context("starting the recorder")?;
            observers.push(Box::new(tx));
            recorder = Some((path, task));
        }
        let token = match args.token.clone().or(file.token.clone()) {
            Some(t) if t.is_empty() => bail!("--token: must not be empty"),
            Some(t) => Some(t),
            None if !listen.ip().is_loopback() => Some(generate_token()?),
            None => None,
        };
        let web = match args.web_dir.clone().or(file.web_dir.clone()) {
            Some(dir) => Some(WebSource::dir(&dir).with_context(|| {
                format!("web dir {}: no index.html there (run `cargo xtask build-web`)", dir.display())
            })?),
            None => default_web(),
        };
        let mut allowed_origins = file.allow_origins.clone();
        allowed_origins.extend(args.allow_origins.iter().cloned());
        let mut allowed_hosts = file.allow_hosts.clone();
        allowed_hosts.extend(args.allow_hosts.iter().cloned());
        let mut rt_config = RuntimeConfig {
            drones,
            seed,
            swarm,
            obstacles: file.obstacles.clone(),
            pace,
            world,
            ..RuntimeConfig::default()
        };
        if file.geofence.is_none() {
            rt_config.fit_geofence_to_spawns();
        }
        let api = ApiConfig {
            token: token.clone(),
            web: web.clone(),
            allowed_origins,
            allowed_hosts,
        };
        let real_drones = real_backend.as_ref().map(RealBackend::drone_count);
        let server = match (&args.replay, real_backend) {
            (Some(_), Some(_)) => bail!("--replay and real links cannot be combined"),
            (None, Some(backend)) => {
                let mut rt = Runtime::with_real(rt_config, backend)?;
                for o in observers {
                    rt.add_observer(o);
                }
                Server::start_runtime(rt, api, listen).await?
            }
            (None, None) => Server::start(rt_config, api, listen, observers).await?,
            (Some(path), None) => {
                let recording = Recording::open(path)
                    .with_context(|| format!("--replay {}", path.display()))?;
                let rt = Runtime::new(RuntimeConfig {
                    drones: 1,
                    ..rt_config
                })?
                .with_replay(recording)?;
                Server::start_runtime(rt, api, listen).await?
            }
        };
        let mut out = std::io::stdout().lock();
        let query = token
            .as_ref()
            .map(|t| format!("?token={t}"))
            .unwrap_or_default();
        if let Some(status) = server.hub.replay_status() {
            writeln!(
                out,
                "swarmdeck: replaying {} ({:.1} s): play, pause and seek in the console or POST /api/v1/replay",
                status.file, status.duration_s
            )?;
        } else if let Some(n) = real_drones {
            writeln!(
                out,
                "swarmdeck: {n} real {} over {}, mocap from {mocap}, real time",
                if n == 1 { "drone" } else { "drones" },
                links.join(", ")
            )?;
        } else {
            writeln!(
                out,
                "swarmdeck: {drones} simulated drones on the simulated radio, {}",
                match pace {
                    Pace::Lockstep => "lock-stepped (POST /api/v1/sim/step)".to_owned(),
                    Pace::RealTime { scale: 1.0 } => "real time".to_owned(),
                    Pace::RealTime { scale } => format!("{scale}× real time"),
                }
            )?;
        }
        match &web {
            Some(site) => writeln!(out, "swarmdeck: web console {}", site.describe())?,
            None => writeln!(
                out,
                "swarmdeck: the web console is not built (run `cargo xtask run`)"
            )?,
        }
        if let Some((path, _)) = &recorder {
            writeln!(out, "swarmdeck: recording to {}", path.display())?;
        }
        if let Some(t) = &token {
            writeln!(out, "swarmdeck: access token {t}")?;
        }
        writeln!(out, "swarmdeck: console at {}/{query}", server.url())?;
        out.flush()?;
        drop(out);
        tokio::select! {
            () = crate::shutdown_signal() => {}
            () = async { std::future::pending::<()>().await } => {}
        }
        server.shutdown().await;
        if let Some((_, task)) = recorder {
            let summary = tokio::task::spawn_blocking(move || task.join())
                .await
                .context("the recorder thread")?
                .context("finishing the recording")?;
            eprintln!(
                "swarmdeck: recorded {} frames, {} commands, {} events to {} ({} dropped)",
                summary.telemetry,
                summary.commands,
                summary.events,
                summary.path.display(),
                summary.dropped
            );
        }
        Ok(())
    })
}
