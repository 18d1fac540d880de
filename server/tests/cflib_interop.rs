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
mod support;

use std::io::Read as _;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use cflib::{CFLIB_VERSION, cflib_python_or_skip};
use support::{f64_at, run_script, start_sim_on_a_free_port, wait_bounded};

/// The script's own waits add up to about 17 s; this bounds it whatever happens.
const SCRIPT_TIMEOUT: Duration = Duration::from_secs(45);

#[test]
fn stock_cflib_connects_logs_tunes_takes_off_and_lands() {
    let Some(python) = cflib_python_or_skip() else {
        return;
    };

    // cflib's scan probes 19850..=19859: serve on one of those if free (the script then checks
    // the scan finds it), else on any free port.
    let (mut sim, banner, port) = start_sim_on_a_free_port();
    let uri = format!("udp://127.0.0.1:{port}");
    assert!(
        banner.iter().any(|l| l.contains(&uri)),
        "the banner names {uri}: {banner:?}"
    );

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cflib_interop.py");
    let run = run_script(&python, &script, &[&uri], SCRIPT_TIMEOUT);
    let (status, out, err) = (run.status, run.stdout, run.stderr);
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
