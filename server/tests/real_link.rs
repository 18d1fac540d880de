//! The mission server flying "real" drones: CRTP over UDP to two sockets that stand in for the
//! drones (the one boundary this machine cannot reach), poses from a motion-capture replay file.
//! Checks that mocap poses reach each drone as packed-position broadcasts, that a take-off goes
//! out as arm + high-level take-off, that each drone's log client starts its TOC download,
//! what the API reports, and the mocap-to-radio latency.

use std::io::Write as _;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

use swarmdeck_protocol::console::Command;
use swarmdeck_protocol::high_level::HighLevel;
use swarmdeck_protocol::localization::Localization;
use swarmdeck_protocol::supervisor::SupervisorCommand;
use swarmdeck_protocol::{RawPacket, Uplink};
use swarmdeck_server::api::ApiConfig;
use swarmdeck_server::link::LinkUri;
use swarmdeck_server::mocap::{self, BodyMap, MocapUri};
use swarmdeck_server::real::RealBackend;
use swarmdeck_server::runtime::{Runtime, RuntimeConfig};
use swarmdeck_server::serve::Server;
use tokio::net::UdpSocket;

/// 20 s of two resting bodies at 100 Hz.
fn replay_file() -> std::path::PathBuf {
    let path =
        std::env::temp_dir().join(format!("swarmdeck-real-link-{}.jsonl", std::process::id()));
    let mut f = std::fs::File::create(&path).expect("create");
    for k in 0..2000 {
        let t = f64::from(k) * 0.01;
        writeln!(
            f,
            r#"{{"t_s": {t}, "bodies": [{{"name": "cf0", "position_m": [0.5, -0.25, 0.02], "quat_xyzw": [0, 0, 0, 1]}}, {{"name": "cf1", "position_m": [-0.5, 0.75, 0.02], "quat_xyzw": [0, 0, 0, 1]}}]}}"#
        )
        .expect("write");
    }
    path
}

/// A stand-in drone: answers every datagram with a null packet (as the simulator and a real
/// drone's acks do: over UDP, a drone that never answers is out of reach) and hands the packets
/// it got to the test.
fn stand_in(sock: UdpSocket) -> tokio::sync::mpsc::Receiver<Uplink> {
    // Packets beyond the capacity while the test does not read are dropped (it drains first).
    let (tx, rx) = tokio::sync::mpsc::channel(4096);
    tokio::spawn(async move {
        let mut buf = [0u8; 64];
        while let Ok((n, from)) = sock.recv_from(&mut buf).await {
            let _ = sock.send_to(&[0xFF], from).await;
            if let Ok(raw) = RawPacket::from_bytes(&buf[..n])
                && let Ok(p) = Uplink::decode(&raw)
                && let Err(tokio::sync::mpsc::error::TrySendError::Closed(_)) = tx.try_send(p)
            {
                return;
            }
        }
    });
    rx
}

/// The packets a stand-in drone gets in the next `for_s` seconds (older ones dropped).
async fn packets(rx: &mut tokio::sync::mpsc::Receiver<Uplink>, for_s: f64) -> Vec<Uplink> {
    while rx.try_recv().is_ok() {}
    let mut out = Vec::new();
    let end = Instant::now() + Duration::from_secs_f64(for_s);
    while let Ok(Some(p)) =
        tokio::time::timeout(end.saturating_duration_since(Instant::now()), rx.recv()).await
    {
        out.push(p);
    }
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn real_links_carry_mocap_poses_and_commands() {
    let drones = [
        UdpSocket::bind("127.0.0.1:0").await.expect("bind"),
        UdpSocket::bind("127.0.0.1:0").await.expect("bind"),
    ];
    let uris: Vec<LinkUri> = drones
        .iter()
        .map(|d| {
            let a: SocketAddr = d.local_addr().expect("addr");
            format!("udp://{a}").parse().expect("uri")
        })
        .collect();
    let [d0, d1] = drones;
    let mut drones = [stand_in(d0), stand_in(d1)];
    let mocap_uri: MocapUri = format!("replay:{}", replay_file().display())
        .parse()
        .expect("mocap uri");
    let handle = mocap::start(&mocap_uri, BodyMap::new())
        .await
        .expect("mocap");
    let backend = RealBackend::open(&uris, handle, 0.5).await.expect("links");
    let rt = Runtime::with_real(RuntimeConfig::default(), backend).expect("runtime");
    let server = Server::start_runtime(rt, ApiConfig::default(), "127.0.0.1:0".parse().unwrap())
        .await
        .expect("server");

    // Poses: each drone gets packed positions with its id and its mocap position.
    let got = packets(&mut drones[1], 1.0).await;
    let positions: Vec<[i16; 3]> = got
        .iter()
        .filter_map(|p| match p {
            Uplink::Localization(Localization::ExtPositionPacked(v)) => {
                v.iter().find(|pp| pp.id == 1).map(|pp| pp.pos_mm)
            }
            _ => None,
        })
        .collect();
    assert!(
        positions.len() >= 50,
        "{} poses in 1 s: {got:?}",
        positions.len()
    );
    assert!(
        positions.iter().all(|&p| p == [-500, 750, 20]),
        "{positions:?}"
    );

    // Its log client asks for the log TOC (the stand-in answers only null packets: it retries).
    assert!(
        got.iter().any(|p| matches!(p, Uplink::LogToc(_))),
        "no log TOC request: {got:?}"
    );

    // The API shows the mocap positions (once the next snapshot is out).
    let shown =
        |s: &swarmdeck_server::runtime::Snapshot| s.drones.len() == 2 && s.drones[0].mocap_ok;
    let deadline = Instant::now() + Duration::from_secs(5);
    while !shown(&server.hub.snapshot.borrow()) && Instant::now() < deadline {
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let snap = server.hub.snapshot.borrow().clone();
    assert_eq!(snap.drones.len(), 2);
    assert!((snap.drones[0].position_m[0] - 0.5).abs() < 1e-6 && snap.drones[0].mocap_ok);

    // Take-off: arm, then a high-level take-off to 0.6 m.
    server
        .hub
        .command(
            Some(vec![0]),
            Command::Takeoff {
                height_m: Some(0.6),
            },
        )
        .await
        .expect("takeoff");
    let got = packets(&mut drones[0], 0.5).await;
    let arm = got
        .iter()
        .position(|p| matches!(p, Uplink::Supervisor(SupervisorCommand::Arm(true))));
    let takeoff = got.iter().position(|p| {
        matches!(p, Uplink::HighLevel(HighLevel::Takeoff(t)) if (t.height_m - 0.6).abs() < 1e-6)
    });
    assert!(
        matches!((arm, takeoff), (Some(a), Some(t)) if a < t),
        "{got:?}"
    );
    assert_eq!(
        server.hub.snapshot.borrow().drones[0].status,
        swarmdeck_protocol::console::FlightStatus::TakingOff
    );

    // Faults are for simulated drones only.
    assert!(server.hub.fault(Default::default()).await.is_err());

    // Latency from a mocap frame's arrival to the link taking its packet, once the stats
    // have a rate and a latency figure (the rate needs about a second of frames).
    let stats_now = || {
        server
            .hub
            .stats
            .lock()
            .map(|s| s.clone())
            .unwrap_or_default()
    };
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut stats = stats_now();
    while Instant::now() < deadline
        && !(stats["mocap_to_radio_ms"]["p99"].is_number()
            && stats["mocap"]["rate_hz"].as_f64().unwrap_or(0.0) > 80.0)
    {
        tokio::time::sleep(Duration::from_millis(50)).await;
        stats = stats_now();
    }
    let p99 = stats["mocap_to_radio_ms"]["p99"]
        .as_f64()
        .unwrap_or(f64::NAN);
    assert!(p99 < 50.0, "{stats}");
    assert!(
        stats["mocap"]["rate_hz"].as_f64().unwrap_or(0.0) > 80.0,
        "{stats}"
    );
    server.shutdown().await;
}
