//! The example script in `examples/fly_mission.py` flies a mission through the API of a real
//! server (in-process, lock-stepped, on a free port), and the simulator agrees it happened.

use std::process::Command;

use swarmdeck_server::api::ApiConfig;
use swarmdeck_server::runtime::{Pace, RuntimeConfig};
use swarmdeck_server::serve::Server;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_example_script_flies_a_mission() {
    let config = RuntimeConfig {
        drones: 4,
        pace: Pace::Lockstep,
        ..RuntimeConfig::default()
    };
    let server = Server::start(
        config,
        ApiConfig::default(),
        "127.0.0.1:0".parse().unwrap(),
        Vec::new(),
    )
    .await
    .expect("server");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/fly_mission.py");
    let url = server.url();
    let out = tokio::task::spawn_blocking(move || {
        Command::new("python3")
            .arg(script)
            .args(["--url", &url])
            .output()
    })
    .await
    .expect("join")
    .expect("python3 runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "script failed: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("drone 0 reached 4 of 4 waypoints"),
        "{stdout}"
    );
    assert!(
        stdout.contains("refused (422 outside_geofence)"),
        "{stdout}"
    );
    assert!(stdout.contains("mission complete"), "{stdout}");
    let truth = server.hub.truth().await.expect("truth");
    for (i, t) in truth.iter().enumerate() {
        assert!(t.position_m[2] < 0.05 && !t.motors_on, "drone {i}: {t:?}");
    }
    server.shutdown().await;
}
