//! What the tests that run a stock Python client against `swarmdeck sim --crtp-udp` share
//! (`cflib_interop.rs`, `cfclient_interop.rs`): starting the simulator on a free port,
//! running a Python script with every wait bounded, reading its JSON report. (Finding the
//! Python is `protocol/tests/support/cflib.rs`'s.)

#![allow(dead_code)] // Each test file uses part of it.

use std::io::{BufRead as _, BufReader, Read as _};
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const STARTUP_TIMEOUT: Duration = Duration::from_secs(10);

/// Kills the child when dropped (a failed assertion included).
pub struct Reaper(pub Child);

impl Drop for Reaper {
    fn drop(&mut self) {
        if matches!(self.0.try_wait(), Ok(None)) {
            let _ = self.0.kill();
        }
        let _ = self.0.wait();
    }
}

/// Starts `swarmdeck sim --drones 1 --crtp-udp PORT` and waits for its "ready" line; `None`
/// if it exits first (the port is taken) or is not ready in time. Also returns the lines it
/// printed before "ready".
pub fn start_sim(port: u16) -> Option<(Reaper, Vec<String>)> {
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

/// Starts the simulator on one of the ports cflib's scan probes (19850..=19859) when one is
/// free, else on any free port; returns it, its banner and its port.
pub fn start_sim_on_a_free_port() -> (Reaper, Vec<String>, u16) {
    (19850..=19859)
        .chain(std::iter::repeat_with(free_udp_port).take(5))
        .find_map(|port| start_sim(port).map(|(sim, banner)| (sim, banner, port)))
        .expect("swarmdeck sim starts on some port")
}

/// Waits for `child` at most `timeout`, killing it then; its exit status if it ended itself.
pub fn wait_bounded(child: &mut Child, timeout: Duration) -> Option<ExitStatus> {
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

/// A free UDP port on the loopback (free when asked; the caller copes with a race).
pub fn free_udp_port() -> u16 {
    let s = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind an ephemeral port");
    s.local_addr().expect("local address").port()
}

/// What a script run printed, and how it ended.
pub struct ScriptRun {
    /// Its exit status; `None` when it ran past the timeout and was killed.
    pub status: Option<ExitStatus>,
    /// Everything it wrote on stdout.
    pub stdout: String,
    /// Everything it wrote on stderr.
    pub stderr: String,
}

/// Runs `python script args…` with both pipes read on threads (so that neither can fill and
/// stall it), killed after `timeout`.
pub fn run_script(python: &Path, script: &Path, args: &[&str], timeout: Duration) -> ScriptRun {
    let mut py = Reaper(
        Command::new(python)
            .arg(script)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("start {}: {e}", script.display())),
    );
    let drain = |mut r: Box<dyn std::io::Read + Send>| {
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = r.read_to_string(&mut s);
            s
        })
    };
    let out = drain(Box::new(py.0.stdout.take().expect("piped stdout")));
    let err = drain(Box::new(py.0.stderr.take().expect("piped stderr")));
    let status = wait_bounded(&mut py.0, timeout);
    ScriptRun {
        status,
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    }
}

/// The number at `path` in a JSON report; panics (failing the test) with the report when it is
/// missing or not a number.
pub fn f64_at(v: &serde_json::Value, path: &[&str]) -> f64 {
    let mut x = v;
    for key in path {
        x = &x[*key];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{} is not a number in {v}", path.join(".")))
}
