//! What the tests that run the real `swarmdeck` binary share:
//! - for the stock Python clients against `swarmdeck sim --crtp-udp` (`cflib_interop.rs`,
//!   `cfclient_interop.rs`): starting the simulator on a free port, running a Python script
//!   with every wait bounded, reading its JSON report (finding the Python is
//!   `protocol/tests/support/cflib.rs`'s);
//! - for the mission server (`serve_cli.rs`, `browser_guard.rs`): starting it on a free
//!   loopback port and talking HTTP/1.1 to it over a plain socket, with exactly the headers a
//!   test gives.

#![allow(dead_code)] // Each test file uses part of it.

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::TcpStream;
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

/// Starts `swarmdeck ARGS --listen 127.0.0.1:0` (with `RUST_LOG` set to `rust_log`, and stderr
/// piped when it is set) and returns it with its `host:port`, read from the banner's "console
/// at" line.
pub fn start(args: &[&str], rust_log: Option<&str>) -> (Reaper, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_swarmdeck"));
    cmd.args(args)
        .args(["--listen", "127.0.0.1:0"])
        .env_remove("RUST_LOG")
        .stdout(Stdio::piped())
        .stderr(Stdio::null());
    if let Some(filter) = rust_log {
        cmd.env("RUST_LOG", filter).stderr(Stdio::piped());
    }
    let mut child = cmd.spawn().expect("run swarmdeck");
    let stdout = child.stdout.take().expect("piped stdout");
    let running = Reaper(child);
    for line in BufReader::new(stdout).lines() {
        let line = line.expect("banner line");
        if let Some(rest) = line.split("console at http://").nth(1) {
            let addr = rest.split('/').next().expect("host:port").to_owned();
            return (running, addr);
        }
    }
    panic!("swarmdeck ended without printing its address");
}

/// An HTTP answer: status code, head (status line and headers) and body.
#[derive(Debug)]
pub struct Answer {
    /// The status code.
    pub status: u16,
    /// Status line and headers.
    pub head: String,
    /// The body as text.
    pub body: String,
}

/// One request with exactly `headers` (plus `Content-Length` and `Connection: close`; a `Host`
/// header only if the test gives one).
pub fn raw(addr: &str, method: &str, path: &str, headers: &[(&str, &str)], body: &str) -> Answer {
    let mut s = TcpStream::connect(addr).expect("connect");
    let mut head = format!("{method} {path} HTTP/1.1\r\n");
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str(&format!(
        "Content-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    ));
    s.write_all(head.as_bytes()).expect("send head");
    s.write_all(body.as_bytes()).expect("send body");
    let mut answer = String::new();
    if headers
        .iter()
        .any(|(k, _)| k.eq_ignore_ascii_case("upgrade"))
    {
        // An accepted upgrade keeps the connection open: read the head only.
        let mut byte = [0u8; 1];
        while !answer.ends_with("\r\n\r\n") && s.read(&mut byte).is_ok_and(|n| n == 1) {
            answer.push(char::from(byte[0]));
        }
    } else {
        let _ = s.read_to_string(&mut answer);
    }
    let status = answer
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let (head, body) = answer
        .split_once("\r\n\r\n")
        .map(|(h, b)| (h.to_owned(), b.to_owned()))
        .unwrap_or((answer.clone(), String::new()));
    Answer { status, head, body }
}

/// A request as a script sends it: `Host` and, with a body, `Content-Type: application/json`.
pub fn request(addr: &str, method: &str, path: &str, body: &str) -> (u16, String) {
    let mut headers = vec![("Host", addr)];
    if !body.is_empty() {
        headers.push(("Content-Type", "application/json"));
    }
    let a = raw(addr, method, path, &headers, body);
    (a.status, a.body)
}
