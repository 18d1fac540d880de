//! The stock Python client (cflib 0.1.34 from PyPI) against `swarmdeck sim --crtp-udp`: it
//! scans, connects (downloading the log and param TOCs), streams `stateEstimate.z`, reads and
//! writes a parameter, commands a high-level take-off to 0.5 m and a landing, and the
//! simulated drone does both.
//!
//! `cflib_interop.py` (next to this file) drives cflib through its public API and prints what
//! it saw as JSON; this test starts the simulator, runs the script and checks the JSON.
//! The Python is `$SWARMDECK_CFLIB_PYTHON`, else `target/pyenv/bin/python` (created with
//! `python3 -m venv target/pyenv && target/pyenv/bin/pip install cflib==0.1.34` if absent,
//! as `cargo xtask test` does). Without it the test fails, unless `SWARMDECK_SKIP_CFLIB=1` is
//! set outside CI (`CI=true` always fails). Every wait is bounded; the whole test takes about
//! 20 s.

#[path = "../../protocol/tests/support/cflib.rs"]
mod cflib;

use std::io::{BufRead as _, BufReader, Read as _};
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use cflib::{CFLIB_VERSION, cflib_python_or_skip};

/// The script's own waits add up to about 17 s; this bounds it whatever happens.
const SCRIPT_TIMEOUT: Duration = Duration::from_secs(45);
const STARTUP_TIMEOUT: Duration = Duration::from_secs(10);

/// Kills the child when dropped (a failed assertion included).
struct Reaper(Child);

impl Drop for Reaper {
    fn drop(&mut self) {
        if matches!(self.0.try_wait(), Ok(None)) {
            let _ = self.0.kill();
        }
        let _ = self.0.wait();
    }
}

/// Starts `swarmdeck sim --drones 1 --crtp-udp PORT` and waits for its "ready" line; `None`
/// if it exits first (the port is taken) or is not ready in time.
fn start_sim(port: u16) -> Option<(Reaper, Vec<String>)> {
    let child = Command::new(env!("CARGO_BIN_EXE_swarmdeck"))
        .args(["sim", "--drones", "1", "--crtp-udp", &port.to_string()])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start swarmdeck sim");
    let mut sim = Reaper(child);
    let stdout = sim.0.stdout.take().expect("piped stdout");
    let (tx, rx) = mpsc::sync_channel(64);
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { return };
            if tx.send(line).is_err() {
                return;
            }
        }
    });
    let deadline = Instant::now() + STARTUP_TIMEOUT;
    let mut lines = Vec::new();
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left.min(Duration::from_millis(100))) {
            Ok(line) if line == "ready" => return Some((sim, lines)),
            Ok(line) => lines.push(line),
            Err(mpsc::RecvTimeoutError::Timeout) if !left.is_zero() => {
                if !matches!(sim.0.try_wait(), Ok(None)) {
                    return None;
                }
            }
            Err(_) => return None,
        }
    }
}

/// Waits for `child` at most `timeout`, killing it then; its exit status if it ended itself.
fn wait_bounded(child: &mut Child, timeout: Duration) -> Option<ExitStatus> {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        if let Ok(Some(status)) = child.try_wait() {
            return Some(status);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

fn free_udp_port() -> u16 {
    let s = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind an ephemeral port");
    s.local_addr().expect("local address").port()
}

fn f64_at(v: &serde_json::Value, path: &[&str]) -> f64 {
    let mut x = v;
    for key in path {
        x = &x[*key];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{} is not a number in {v}", path.join(".")))
}

#[test]
fn stock_cflib_connects_logs_tunes_takes_off_and_lands() {
    let Some(python) = cflib_python_or_skip() else {
        return;
    };

    // cflib's scan probes 19850..=19859: serve on one of those if free (the script then checks
    // the scan finds it), else on any free port.
    let candidates: Vec<u16> = (19850..=19859)
        .chain(std::iter::repeat_with(free_udp_port).take(5))
        .collect();
    let (mut sim, banner, port) = candidates
        .into_iter()
        .find_map(|port| start_sim(port).map(|(sim, banner)| (sim, banner, port)))
        .expect("swarmdeck sim starts on some port");
    let uri = format!("udp://127.0.0.1:{port}");
    assert!(
        banner.iter().any(|l| l.contains(&uri)),
        "the banner names {uri}: {banner:?}"
    );

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cflib_interop.py");
    let mut py = Reaper(
        Command::new(&python)
            .arg(&script)
            .arg(&uri)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start cflib_interop.py"),
    );
    // Read both pipes on threads so that neither can fill and stall the script.
    let drain = |mut r: Box<dyn std::io::Read + Send>| {
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = r.read_to_string(&mut s);
            s
        })
    };
    let out = drain(Box::new(py.0.stdout.take().expect("piped stdout")));
    let err = drain(Box::new(py.0.stderr.take().expect("piped stderr")));
    let status = wait_bounded(&mut py.0, SCRIPT_TIMEOUT);
    let (out, err) = (
        out.join().unwrap_or_default(),
        err.join().unwrap_or_default(),
    );
    let status = status.unwrap_or_else(|| {
        panic!("cflib_interop.py ran past {SCRIPT_TIMEOUT:?}\nstdout:\n{out}\nstderr:\n{err}")
    });
    assert!(
        status.success(),
        "cflib_interop.py failed ({status})\nstdout:\n{out}\nstderr:\n{err}"
    );
    // cflib prints its own chatter on stdout; the report is the last JSON line.
    let report = out
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .unwrap_or_else(|| panic!("no JSON report\nstdout:\n{out}\nstderr:\n{err}"));
    let v: serde_json::Value = serde_json::from_str(report).expect("the report is JSON");
    println!("cflib saw: {v:#}");
    assert!(
        v.get("error").is_none(),
        "cflib raised: {}\n{}",
        v["error"],
        v["traceback"].as_str().unwrap_or("")
    );

    assert_eq!(v["cflib"], CFLIB_VERSION);
    assert_eq!(v["connected"], true, "{v}");
    if (19850..=19859).contains(&port) {
        let scan = v["scan"].as_array().expect("scan results");
        assert!(scan.iter().any(|u| u == &uri), "scan found {scan:?}");
    }
    assert_eq!(v["protocol_version"], 12);
    assert!(f64_at(&v, &["log_toc_vars"]) >= 10.0, "log TOC: {v}");
    assert!(f64_at(&v, &["param_toc_vars"]) >= 10.0, "param TOC: {v}");
    assert_eq!(v["params_updated"], true);

    // The parameter write took effect: echoed, and read back fresh from the drone.
    assert_eq!(v["param"]["echoed"], true, "{v}");
    let set = f64_at(&v, &["param", "set"]);
    assert!((f64_at(&v, &["param", "before"]) - set).abs() > 0.05);
    assert!((f64_at(&v, &["param", "after"]) - set).abs() < 1e-6, "{v}");

    // stateEstimate.z streamed at the asked 20 Hz (drone clock), through the whole flight.
    assert_eq!(v["log_started"], true);
    assert_eq!(v["timestamps_increase"], true);
    assert!((f64_at(&v, &["log_rate_hz"]) - 20.0).abs() < 1.0, "{v}");
    assert!(f64_at(&v, &["samples"]) >= 200.0, "{v}");

    // Took off to 0.5 m and landed.
    assert!(f64_at(&v, &["z_ground"]).abs() < 0.1, "{v}");
    let z_max = f64_at(&v, &["z_max"]);
    assert!((z_max - 0.5).abs() < 0.1, "max z {z_max}");
    let hover = f64_at(&v, &["z_hover_mean"]);
    assert!((hover - 0.5).abs() < 0.1, "hover z {hover}");
    let z_final = f64_at(&v, &["z_final"]);
    assert!(z_final < 0.1, "final z {z_final}");

    // SIGTERM ends the simulator cleanly, with its counters.
    let pid = sim.0.id().to_string();
    let term = Command::new("kill").args(["-TERM", &pid]).status();
    if term.is_ok_and(|s| s.success()) {
        let status = wait_bounded(&mut sim.0, Duration::from_secs(5)).expect("sim stops");
        assert!(status.success(), "sim exit {status}");
        let mut stderr = String::new();
        if let Some(mut e) = sim.0.stderr.take() {
            let _ = e.read_to_string(&mut stderr);
        }
        assert!(stderr.contains("stopped after"), "{stderr}");
        assert!(stderr.contains("malformed 0"), "{stderr}");
    }
}
