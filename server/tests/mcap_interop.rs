//! Foxglove's Python `mcap` package (PyPI, pinned in [`MCAP_VERSION`]) reads a recording made
//! by `swarmdeck_server::record::Recorder`: the same messages per topic, the schema names
//! Foxglove Studio looks for, JSON payloads, `/poses` as `foxglove.PosesInFrame`.
//!
//! `mcap_interop.py` (next to this file) opens the file with `mcap.reader.make_reader`,
//! iterates the messages and prints what it saw as JSON; this test records a short synthetic
//! flight, runs the script and compares.
//!
//! The Python is `$SWARMDECK_CFLIB_PYTHON`, else `target/pyenv/bin/python` (as for the cflib
//! tests: `cargo xtask test` makes it with cflib and mcap; created here with
//! `python3 -m venv target/pyenv && target/pyenv/bin/pip install mcap==MCAP_VERSION` if
//! absent). Without it the test fails, unless `SWARMDECK_SKIP_MCAP=1` is set outside CI
//! (`CI=true` always fails).

use std::path::{Path, PathBuf};
use std::process::{Command as Process, Stdio};

use serde_json::Value;
use swarmdeck_protocol::console::{
    Command, DroneState, Event, EventKind, FlightStatus, Severity, TelemetryFrame,
};
use swarmdeck_server::record::{Recorder, RecorderTask, Recording};

/// The Python `mcap` release this test pins (as xtask's `MCAP_SPEC`).
const MCAP_VERSION: &str = "1.6.0";

fn workspace_target() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target"))
}

fn has_mcap(python: &Path) -> bool {
    Process::new(python)
        .args([
            "-c",
            &format!(
                "import importlib.metadata as m, mcap.reader; \
                 assert m.version('mcap') == '{MCAP_VERSION}'"
            ),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// The venv's Python with `mcap` installed, setting it up if needed; or why not.
fn mcap_python() -> Result<PathBuf, String> {
    if let Some(p) = std::env::var_os("SWARMDECK_CFLIB_PYTHON") {
        let p = PathBuf::from(p);
        return if has_mcap(&p) {
            Ok(p)
        } else {
            Err(format!("{} has no mcap {MCAP_VERSION}", p.display()))
        };
    }
    let venv = workspace_target().join("pyenv");
    let python = venv.join("bin/python");
    if python.exists() && has_mcap(&python) {
        return Ok(python);
    }
    let run = |cmd: &mut Process| -> Result<(), String> {
        let out = cmd.output().map_err(|e| format!("{cmd:?}: {e}"))?;
        if out.status.success() {
            Ok(())
        } else {
            Err(format!(
                "{cmd:?} failed: {}",
                String::from_utf8_lossy(&out.stderr)
            ))
        }
    };
    if !python.exists() {
        run(Process::new("python3").args(["-m", "venv"]).arg(&venv))?;
    }
    run(Process::new(venv.join("bin/pip")).args([
        "install",
        "--quiet",
        "--disable-pip-version-check",
        &format!("mcap=={MCAP_VERSION}"),
    ]))?;
    if has_mcap(&python) {
        Ok(python)
    } else {
        Err(format!(
            "mcap {MCAP_VERSION} not importable from {}",
            python.display()
        ))
    }
}

/// The Python to run; `None` when the test is to be skipped (only outside CI, with
/// `SWARMDECK_SKIP_MCAP=1`). Panics, failing the test, otherwise.
fn mcap_python_or_skip() -> Option<PathBuf> {
    match mcap_python() {
        Ok(p) => Some(p),
        Err(why) => {
            let ci = std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0");
            if !ci && std::env::var("SWARMDECK_SKIP_MCAP").is_ok_and(|v| v == "1") {
                println!("SKIPPED: mcap {MCAP_VERSION} unavailable ({why}); SWARMDECK_SKIP_MCAP=1");
                return None;
            }
            panic!(
                "Python mcap {MCAP_VERSION} is needed for this test and could not be set up: {why}\n\
                 install it with `python3 -m venv target/pyenv && target/pyenv/bin/pip install mcap=={MCAP_VERSION}`, \
                 or set SWARMDECK_CFLIB_PYTHON; outside CI, SWARMDECK_SKIP_MCAP=1 skips the test"
            );
        }
    }
}

fn drone(id: u32, t_s: f64) -> DroneState {
    let a = t_s as f32 + id as f32;
    DroneState {
        id,
        name: format!("cf{id}"),
        status: FlightStatus::Flying,
        position_m: [a.cos(), a.sin(), 0.5],
        attitude_wxyz: [(a / 2.0).cos(), 0.0, 0.0, (a / 2.0).sin()],
        link_quality_pct: Some(100.0),
        mocap_ok: true,
        ..DroneState::default()
    }
}

const FRAMES: u64 = 500;
const EVENTS: u64 = 7;
const COMMANDS: u64 = 3;

/// Records a 10 s synthetic flight of 3 drones at 50 Hz through the recorder thread.
fn record(dir: &Path) -> PathBuf {
    let (tx, task) = RecorderTask::spawn_with_capacity(
        Recorder::create(dir).expect("create recording"),
        FRAMES as usize * 2,
    )
    .expect("spawn");
    let commands = [
        Command::Takeoff {
            height_m: Some(0.5),
        },
        Command::Goto {
            position_m: [1.0, 0.0, 0.5],
            yaw_rad: None,
            speed_m_s: Some(0.5),
        },
        Command::Land {},
    ];
    for (i, c) in commands.into_iter().enumerate() {
        assert!(tx.send_command(i as f64 * 4.0, vec![0, 1, 2], c));
    }
    for k in 0..FRAMES {
        let t_s = k as f64 * 0.02;
        assert!(tx.send_telemetry(TelemetryFrame {
            seq: k,
            t_s,
            wall_us: 1_800_000_000_000_000 + k * 20_000,
            drones: (0..3).map(|i| drone(i, t_s)).collect(),
        }));
    }
    for k in 0..EVENTS {
        assert!(tx.send_event(Event {
            t_s: k as f64 * 1.3,
            drone: Some(k as u32 % 3),
            kind: EventKind::Notice,
            severity: Severity::Info,
            message: format!("event {k}"),
        }));
    }
    drop(tx);
    let summary = task.join().expect("finish recording");
    assert_eq!(
        (
            summary.telemetry,
            summary.poses,
            summary.events,
            summary.commands
        ),
        (FRAMES, FRAMES, EVENTS, COMMANDS)
    );
    assert_eq!((summary.dropped, summary.failed), (0, 0));
    summary.path
}

/// Runs `mcap_interop.py ARGS` and parses what it prints.
fn run_script(python: &Path, args: &[&std::ffi::OsStr]) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mcap_interop.py");
    let out = Process::new(python)
        .arg(&script)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("run python");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{} failed: {}\n{stdout}",
        script.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let seen: Value =
        serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    println!("{seen:#}");
    seen
}

#[test]
fn python_mcap_reads_our_recordings() {
    let Some(python) = mcap_python_or_skip() else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("swarmdeck-mcap-interop-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let path = record(&dir);

    // Our own reader agrees first.
    let ours = Recording::open(&path).expect("read back");
    assert_eq!(ours.telemetry.len() as u64, FRAMES);
    assert_eq!(ours.events.len() as u64, EVENTS);
    assert_eq!(ours.commands.len() as u64, COMMANDS);

    let seen = run_script(&python, &[path.as_os_str()]);

    assert_eq!(seen["problems"], Value::Array(vec![]), "{seen:#}");
    assert_eq!(seen["schemas_are_json"], true);
    assert_eq!(seen["message_count"], FRAMES * 2 + EVENTS + COMMANDS);
    assert!(seen["chunks"].as_u64().unwrap() >= 2, "{seen:#}");
    assert!(seen["library"].as_str().unwrap().starts_with("swarmdeck "));
    let topics = seen["topics"].as_object().expect("topics");
    let expect = [
        ("/telemetry", FRAMES, "swarmdeck.TelemetryFrame"),
        ("/poses", FRAMES, "foxglove.PosesInFrame"),
        ("/events", EVENTS, "swarmdeck.Event"),
        ("/commands", COMMANDS, "swarmdeck.RecordedCommand"),
    ];
    assert_eq!(topics.len(), expect.len(), "{seen:#}");
    for (topic, count, schema) in expect {
        let t = &topics[topic];
        assert_eq!(t["count"], count, "{topic}");
        assert_eq!(t["schema_name"], schema, "{topic}");
        assert_eq!(t["schema_encoding"], "jsonschema", "{topic}");
        assert_eq!(t["message_encoding"], "json", "{topic}");
    }
    assert_eq!(topics["/telemetry"]["first_log_time_ns"], 0);
    assert_eq!(
        topics["/telemetry"]["last_log_time_ns"],
        (FRAMES - 1) * 20_000_000
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A recorder that has not finished (as after a crash) leaves a file that Python's linear
/// reader reads up to the last flushed chunk: the same messages our reader gets.
#[test]
fn python_mcap_reads_an_unfinished_recording() {
    let Some(python) = mcap_python_or_skip() else {
        return;
    };
    let dir =
        std::env::temp_dir().join(format!("swarmdeck-mcap-unfinished-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut rec = Recorder::create(&dir).expect("create recording");
    for k in 0..FRAMES {
        let t_s = k as f64 * 0.02;
        rec.record_telemetry(&TelemetryFrame {
            seq: k,
            t_s,
            wall_us: 0,
            drones: (0..3).map(|i| drone(i, t_s)).collect(),
        })
        .expect("record");
    }
    // A copy of what is on disk now, while the recorder is still open.
    let copy = dir.join("crashed.mcap");
    std::fs::copy(rec.path(), &copy).expect("copy");
    let ours = Recording::open(&copy).expect("our reader reads it");
    assert!(ours.damage.is_some());
    let frames = ours.telemetry.len() as u64;
    assert!(
        (FRAMES * 8 / 10..FRAMES).contains(&frames),
        "{frames} of {FRAMES} frames"
    );

    let seen = run_script(
        &python,
        &[std::ffi::OsStr::new("--unfinished"), copy.as_os_str()],
    );
    assert!(
        seen["error"].is_string(),
        "an unfinished file ends early: {seen:#}"
    );
    assert_eq!(seen["topics"]["/telemetry"], frames, "{seen:#}");
    assert_eq!(seen["topics"]["/poses"], frames, "{seen:#}");
    rec.finish().expect("finish");
    let _ = std::fs::remove_dir_all(&dir);
}
