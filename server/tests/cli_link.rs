//! `swarmdeck --link URI` (the mission server) and `swarmdeck link-check URI` as a user runs
//! them: a missing Crazyradio is one line on stderr and exit code 1, never a panic.

use std::process::Command;

#[test]
fn no_dongle_is_one_clear_line_and_exit_code_1() {
    let out = Command::new(env!("CARGO_BIN_EXE_swarmdeck"))
        .args(["--link", "radio://9/80/2M"])
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("run swarmdeck");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "stderr: {stderr}");
    assert!(
        stderr.starts_with("swarmdeck: error: radio://9/80/2M/E7E7E7E7E7: no Crazyradio found"),
        "stderr: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "stderr: {stderr}");
}

#[test]
fn link_check_reports_a_missing_dongle_the_same_way() {
    let out = Command::new(env!("CARGO_BIN_EXE_swarmdeck"))
        .args(["link-check", "radio://9/80/2M"])
        .output()
        .expect("run swarmdeck");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "stderr: {stderr}");
}

#[test]
fn a_bad_uri_is_a_usage_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_swarmdeck"))
        .args(["link-check", "radio://0/80/5M"])
        .output()
        .expect("run swarmdeck");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("rate must be 250K, 1M or 2M"));
}

#[test]
fn a_udp_link_opens() {
    let out = Command::new(env!("CARGO_BIN_EXE_swarmdeck"))
        .args(["link-check", "udp://127.0.0.1:19850"])
        .output()
        .expect("run swarmdeck");
    assert!(out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stdout)
            .starts_with("udp://127.0.0.1:19850: open: CRTP over UDP")
    );
}
