//! Mocap frame → radio packet: the server-side latency of pose broadcasts. The mission server
//! (in this process) flies N drones over CRTP/UDP links to sockets standing in for the drones,
//! poses from a 100 Hz motion-capture replay. Prints the latency from a frame's arrival at the
//! server to the link taking the packet that carries it (p50, p99, max) as one JSON line.
//!
//! `cargo bench -p swarmdeck-server --bench mocap_latency [-- DRONES SECONDS]`

use std::io::Write as _;
use std::time::Duration;

use swarmdeck_server::api::ApiConfig;
use swarmdeck_server::link::LinkUri;
use swarmdeck_server::mocap::{self, BodyMap, MocapUri};
use swarmdeck_server::real::RealBackend;
use swarmdeck_server::runtime::{Runtime, RuntimeConfig};
use swarmdeck_server::serve::Server;
use tokio::net::UdpSocket;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let drones: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(10);
    let secs: f64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(10.0);
    let path = std::env::temp_dir().join(format!(
        "swarmdeck-mocap-latency-{}.jsonl",
        std::process::id()
    ));
    let mut f = std::fs::File::create(&path).expect("create");
    let frames = ((secs + 2.0) * 100.0) as usize;
    for k in 0..frames {
        let bodies: Vec<String> = (0..drones)
            .map(|i| {
                format!(
                    r#"{{"name": "cf{i}", "position_m": [{}, 0.0, 0.02]}}"#,
                    i as f64 * 0.3
                )
            })
            .collect();
        writeln!(
            f,
            r#"{{"t_s": {}, "bodies": [{}]}}"#,
            k as f64 * 0.01,
            bodies.join(",")
        )
        .expect("write");
    }
    drop(f);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    let mocap_text = format!("replay:{}", path.display());
    rt.block_on(async move {
        let mut sinks = Vec::new();
        let mut uris: Vec<LinkUri> = Vec::new();
        for _ in 0..drones {
            let s = UdpSocket::bind("127.0.0.1:0").await.expect("bind");
            uris.push(
                format!("udp://{}", s.local_addr().expect("addr"))
                    .parse()
                    .expect("uri"),
            );
            sinks.push(s);
        }
        // Drain the sockets so nothing backs up.
        for s in sinks {
            tokio::spawn(async move {
                let mut buf = [0u8; 64];
                while s.recv_from(&mut buf).await.is_ok() {}
            });
        }
        let mocap_uri: MocapUri = mocap_text.parse().expect("uri");
        let handle = mocap::start(&mocap_uri, BodyMap::new())
            .await
            .expect("mocap");
        let backend = RealBackend::open(&uris, handle, 0.5).await.expect("links");
        let runtime = Runtime::with_real(RuntimeConfig::default(), backend).expect("runtime");
        let server = Server::start_runtime(
            runtime,
            ApiConfig::default(),
            "127.0.0.1:0".parse().expect("addr"),
        )
        .await
        .expect("server");
        tokio::time::sleep(Duration::from_secs_f64(secs + 1.0)).await;
        let stats = server
            .hub
            .stats
            .lock()
            .map(|s| s.clone())
            .unwrap_or_default();
        println!(
            "{}",
            serde_json::json!({
                "bench": "mocap_to_radio",
                "drones": drones,
                "seconds": secs,
                "mocap_rate_hz": stats["mocap"]["rate_hz"],
                "latency_ms": stats["mocap_to_radio_ms"],
            })
        );
        server.shutdown().await;
    });
    let _ = std::fs::remove_file(&path);
}
