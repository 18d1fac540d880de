//! Helpers of the tests that run the real `swarmdeck` binary: start it on a free loopback port
//! and talk HTTP/1.1 to it over a plain socket, with exactly the headers a test gives.

#![allow(dead_code, reason = "each test binary uses part of these helpers")]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};

/// A running `swarmdeck`, killed when dropped.
pub struct Running(pub Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `swarmdeck ARGS --listen 127.0.0.1:0` (with `RUST_LOG` set to `rust_log`, and stderr
/// piped when it is set) and returns it with its `host:port`, read from the banner's "console
/// at" line.
pub fn start(args: &[&str], rust_log: Option<&str>) -> (Running, String) {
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
    let running = Running(child);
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
