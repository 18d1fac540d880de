//! The stock PC client (cfclient 2026.8.1 from PyPI, with PyQt6) against `swarmdeck sim
//! --crtp-udp`: its own main window, every tab, on Qt's offscreen platform. It connects
//! through the interface list its scan filled, every tab initialises and is shown, every log
//! configuration it ships plots data, and its flight tab's Take off and Land buttons fly the
//! simulated drone while the tab shows attitude, thrust and motors. Nothing it logs is a
//! warning or an exception (`cfclient_interop.py` lists the few records it sets aside and
//! why: no network, no OpenGL on the offscreen platform).
//!
//! The Python is `$SWARMDECK_CFCLIENT_PYTHON`, else `target/pyenv/bin/python`, which `cargo
//! xtask pyenv` (and `cargo xtask test`) fill; without cfclient there the test fails, saying
//! so. It takes about 20 s.

#[path = "../../protocol/tests/support/cflib.rs"]
mod cflib;
mod support;

use std::path::Path;
use std::time::Duration;

use cflib::{CFCLIENT_VERSION, CFLIB_VERSION, PYQT6_VERSION, cfclient_python};
use support::{f64_at, run_script, start_sim_on_a_free_port};

/// The script's own waits add up to about 25 s at most; this bounds it whatever happens.
const SCRIPT_TIMEOUT: Duration = Duration::from_secs(75);

/// The tabs cfclient 2026.8.1 ships (all of them are opened).
const TABS: usize = 13;

/// A number the flight tab shows, such as `"0.46"` or `"63.77%"`.
fn shown(v: &serde_json::Value, path: &[&str]) -> f64 {
    let mut x = v;
    for key in path {
        x = &x[*key];
    }
    let text = x.as_str().unwrap_or_default();
    text.trim_end_matches('%')
        .parse()
        .unwrap_or_else(|_| panic!("{} shows {x}, not a number", path.join(".")))
}

#[test]
fn stock_cfclient_connects_every_tab_plots_and_flies_with_its_buttons() {
    let python = cfclient_python();
    let (_sim, _banner, port) = start_sim_on_a_free_port();
    let uri = format!("udp://127.0.0.1:{port}");

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cfclient_interop.py");
    let run = run_script(&python, &script, &[&uri], SCRIPT_TIMEOUT);
    let (out, err) = (&run.stdout, &run.stderr);
    let status = run.status.unwrap_or_else(|| {
        panic!("cfclient_interop.py ran past {SCRIPT_TIMEOUT:?}\nstdout:\n{out}\nstderr:\n{err}")
    });
    assert!(
        status.success(),
        "cfclient_interop.py failed ({status})\nstdout:\n{out}\nstderr:\n{err}"
    );
    let report = out
        .lines()
        .find_map(|l| l.strip_prefix("CFCLIENT_REPORT "))
        .unwrap_or_else(|| panic!("no report\nstdout:\n{out}\nstderr:\n{err}"));
    let v: serde_json::Value = serde_json::from_str(report).expect("the report is JSON");

    // No warning, exception or message box: each is printed in full.
    let problems = v["problems"].as_array().expect("problems");
    let listed: Vec<String> = problems
        .iter()
        .map(|p| format!("[{}] {}", p["kind"], p["text"].as_str().unwrap_or("")))
        .collect();
    assert!(
        problems.is_empty(),
        "cfclient reported {} problem(s):\n{}\nstderr:\n{err}",
        problems.len(),
        listed.join("\n")
    );
    println!("set aside: {:#}", v["expected"]);

    assert_eq!(v["cfclient"], CFCLIENT_VERSION);
    assert_eq!(v["cflib"], CFLIB_VERSION);
    assert_eq!(v["PyQt6"], PYQT6_VERSION);
    assert_eq!(v["open_tabs"], TABS as u64, "{v}");
    assert_eq!(v["connected"], true, "{v}");
    assert_eq!(v["params_updated"], true, "{v}");
    if (19850..=19859).contains(&port) {
        assert_eq!(v["connected_via"], "scan", "{:?}", v["scan_listed"]);
    }
    assert_eq!(v["window_title"], format!("Connected on {uri}"));

    // Every log configuration cfclient ships (its Plotter list: the stabilizer and PID
    // tuning sets, and the blocks its tabs made) found its variables and got data for each.
    let plots = v["plots"].as_object().expect("plots");
    for name in [
        "stabilizer",
        "PID_tuning/Attitude",
        "PID_tuning/Attitude_rate",
        "PID_tuning/Position",
        "PID_tuning/Velocity",
        "Motors",
        "Pose",
        "Battery",
    ] {
        assert!(plots.contains_key(name), "no {name} in {:?}", plots.keys());
    }
    for (name, p) in plots {
        let asked: Vec<&str> = p["asked"]
            .as_array()
            .expect("asked")
            .iter()
            .filter_map(|a| a.as_str())
            .collect();
        let sample = p["sample"].as_object().expect("sample");
        assert!(!asked.is_empty(), "{name} asks for nothing");
        for var in &asked {
            assert!(sample.contains_key(*var), "{name}: no data for {var}: {p}");
        }
    }
    // On the ground, before take-off: "can fly", auto-armed, no thrust.
    let motors = &plots["Motors"]["sample"];
    assert_eq!(f64_at(motors, &["sys.canfly"]), 1.0, "{motors}");
    assert_eq!(f64_at(motors, &["stabilizer.thrust"]), 0.0, "{motors}");

    // The flight tab: command-based flight offered, the drone auto-armed.
    assert_eq!(v["commander_enabled"], true, "{:#}", v["before"]);
    assert_eq!(v["before"]["arm_button"], "Auto armed");
    assert_eq!(shown(&v, &["before", "thrust"]), 0.0);

    // Take off: the height cfclient logs rose by 0.3 m and more; the tab shows it flying,
    // with its attitude, thrust and motors.
    let z0 = f64_at(&v, &["z_before_m"]);
    assert!(z0.abs() < 0.1, "z before {z0}");
    assert_eq!(v["rose"], true, "{v:#}");
    let z_max = f64_at(&v, &["z_max_m"]);
    assert!(z_max > z0 + 0.3, "rose to {z_max} m from {z0} m");
    let flying = &v["flying"];
    assert_eq!(flying["supervisor"], "Flying", "{flying}");
    assert_eq!(flying["arm_button"], "Emergency stop", "{flying}");
    assert!(
        (shown(&v, &["flying", "z"]) - z_max).abs() < 0.2,
        "{flying}"
    );
    for angle in ["roll", "pitch"] {
        let deg = shown(&v, &["flying", angle]);
        assert!(deg.abs() < 10.0, "{angle} {deg} deg while hovering");
    }
    assert!(shown(&v, &["flying", "yaw"]).abs() < 30.0, "{flying}");
    let thrust = shown(&v, &["flying", "thrust"]);
    assert!((20.0..95.0).contains(&thrust), "hover thrust {thrust} %");
    for m in flying["motors"].as_array().expect("motors") {
        let pwm = m.as_f64().expect("motor value");
        assert!((10_000.0..65_536.0).contains(&pwm), "motor {pwm}: {flying}");
    }

    // Land: back on the ground, not flying, motors off.
    assert_eq!(v["landed"], true, "{v:#}");
    let z_after = f64_at(&v, &["z_after_m"]);
    assert!(z_after < z0 + 0.05, "landed at {z_after} m");
    assert_ne!(v["after"]["supervisor"], "Flying");
    assert_eq!(v["after"]["motors"], serde_json::json!([0, 0, 0, 0]));
    assert_eq!(v["disconnected"], true);
}
