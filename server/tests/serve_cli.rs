//! `swarmdeck` (the mission server) started as a user starts it, on a free loopback port:
//! - the defaults fly what they spawn: with no geofence configured it grows around the spawn
//!   grid, so "take off all" is accepted for any swarm size; a configured geofence that cannot
//!   hold the grid is a clear start-up error instead;
//! - a script that waits for `/api/v1/health` to say ok can take off at once;
//! - `RUST_LOG=info` logs one line per HTTP request on stderr.

mod support;

use std::io::{BufRead, BufReader};
use std::process::Command;
use support::{request, start};

#[test]
fn two_hundred_default_drones_can_all_take_off() {
    let (_server, addr) = start(&["--drones", "200"], None);
    let (status, scene) = request(&addr, "GET", "/api/v1/scene", "");
    assert_eq!(status, 200, "{scene}");
    // A script waits for the health check to say ok; then its first take-off works.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
    loop {
        let (status, health) = request(&addr, "GET", "/api/v1/health", "");
        assert_eq!(status, 200, "{health}");
        if health.contains(r#""status":"ok""#) {
            break;
        }
        assert!(health.contains(r#""status":"starting""#), "{health}");
        assert!(
            std::time::Instant::now() < deadline,
            "never ready: {health}"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let (status, body) = request(
        &addr,
        "POST",
        "/api/v1/swarm/commands",
        r#"{"type":"takeoff"}"#,
    );
    assert!(
        (200..300).contains(&status),
        "take off all: {status} {body} (scene {scene})"
    );
}

#[test]
fn a_configured_geofence_too_small_for_the_grid_is_a_start_error() {
    let dir = std::env::temp_dir().join(format!("swarmdeck-defaults-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let config = dir.join("small.toml");
    std::fs::write(
        &config,
        "[geofence]\nmin_m = [-1.0, -1.0, 0.0]\nmax_m = [1.0, 1.0, 2.0]\n",
    )
    .expect("write config");
    let out = Command::new(env!("CARGO_BIN_EXE_swarmdeck"))
        .args(["--drones", "50", "--listen", "127.0.0.1:0", "--config"])
        .arg(&config)
        .output()
        .expect("run swarmdeck");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("outside the geofence"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn rust_log_info_logs_each_request() {
    let (mut server, addr) = start(&["--drones", "2"], Some("info"));
    let (status, _) = request(&addr, "GET", "/api/v1/health", "");
    assert_eq!(status, 200);
    let stderr = server.0.stderr.take().expect("piped stderr");
    // Read lines until the request's (the reader ends when the process is killed).
    let (tx, rx) = std::sync::mpsc::sync_channel(256);
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    let mut seen = Vec::new();
    while let Ok(line) =
        rx.recv_timeout(deadline.saturating_duration_since(std::time::Instant::now()))
    {
        if line.contains("/api/v1/health") && line.contains("200") {
            return;
        }
        seen.push(line);
    }
    panic!("no request line on stderr; saw: {seen:#?}");
}
