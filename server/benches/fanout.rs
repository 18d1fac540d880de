//! Telemetry fan-out: `swarmdeck --drones 1000` (real time, 30 Hz telemetry) in its own process,
//! 20 WebSocket clients in this one. Prints the server's CPU share (from /proc, user + system)
//! with no clients and with the clients, and the frame latency (frame made → frame parsed by a
//! client; same machine, same clock) as median and 99th percentile.
//!
//! `cargo bench -p swarmdeck-server --bench fanout [-- DRONES CLIENTS SECONDS]`

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use futures_util::StreamExt;

fn cpu_ticks(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name in parentheses; utime and stime are the 14th and 15th.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split(' ').collect();
    Some(f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?)
}

fn clock_ticks_per_s() -> f64 {
    // sysconf(_SC_CLK_TCK) is 100 on Linux x86_64 and aarch64.
    100.0
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .unwrap_or(18080)
}

fn start_server(drones: usize, port: u16) -> Child {
    let child = Command::new(env!("CARGO_BIN_EXE_swarmdeck"))
        .args([
            "--drones",
            &drones.to_string(),
            "--listen",
            &format!("127.0.0.1:{port}"),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start swarmdeck");
    let deadline = Instant::now() + Duration::from_secs(30);
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(Instant::now() < deadline, "server did not come up");
        std::thread::sleep(Duration::from_millis(50));
    }
    child
}

fn share(pid: u32, secs: f64) -> f64 {
    let (t0, w0) = (cpu_ticks(pid).unwrap_or(0), Instant::now());
    std::thread::sleep(Duration::from_secs_f64(secs));
    let (t1, w1) = (cpu_ticks(pid).unwrap_or(0), Instant::now());
    (t1 - t0) as f64 / clock_ticks_per_s() / (w1 - w0).as_secs_f64()
}

fn now_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0)
}

fn wall_us_of(text: &str) -> Option<u64> {
    let at = text.find("\"wall_us\":")? + "\"wall_us\":".len();
    let digits: String = text[at..]
        .chars()
        .take_while(|c| c.is_ascii_digit())
        .collect();
    digits.parse().ok()
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let drones: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(1000);
    let clients: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(20);
    let secs: f64 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(10.0);
    let port = free_port();
    let mut server = start_server(drones, port);
    let pid = server.id();
    std::thread::sleep(Duration::from_secs(2));
    let idle = share(pid, secs);

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    let (latencies, frames, bytes, with_clients) = rt.block_on(async move {
        let mut tasks = Vec::new();
        for _ in 0..clients {
            let url = format!("ws://127.0.0.1:{port}/api/v1/ws");
            tasks.push(tokio::spawn(async move {
                let (mut ws, _) = tokio_tungstenite::connect_async(url).await.expect("ws");
                let mut lat = Vec::new();
                let (mut frames, mut bytes) = (0u64, 0u64);
                let end = Instant::now() + Duration::from_secs_f64(secs + 2.0);
                while Instant::now() < end {
                    let Ok(Some(Ok(msg))) =
                        tokio::time::timeout(Duration::from_secs(2), ws.next()).await
                    else {
                        break;
                    };
                    let text = msg.to_text().unwrap_or("");
                    bytes += text.len() as u64;
                    // Only the frame's time stamp, without parsing the whole frame (the clients
                    // share this machine's two cores with the server).
                    if let Some(w) = wall_us_of(text) {
                        frames += 1;
                        lat.push(now_us().saturating_sub(w) as f64 / 1000.0);
                    }
                }
                (lat, frames, bytes)
            }));
        }
        tokio::time::sleep(Duration::from_secs(2)).await;
        let with = tokio::task::spawn_blocking(move || share(pid, secs))
            .await
            .unwrap_or(f64::NAN);
        let (mut all, mut frames, mut bytes) = (Vec::new(), 0, 0);
        for t in tasks {
            if let Ok((l, f, b)) = t.await {
                all.extend(l);
                frames += f;
                bytes += b;
            }
        }
        (all, frames, bytes, with)
    });
    let _ = server.kill();
    let _ = server.wait();
    let mut sorted = latencies;
    sorted.sort_by(|a, b| a.total_cmp(b));
    let expected = (clients as f64) * 30.0 * (secs + 2.0);
    println!(
        "{}",
        serde_json::json!({
            "bench": "telemetry_fanout",
            "drones": drones,
            "clients": clients,
            "seconds": secs,
            "server_cpu_cores_no_clients": (idle * 1000.0).round() / 1000.0,
            "server_cpu_cores_with_clients": (with_clients * 1000.0).round() / 1000.0,
            "fanout_cpu_cores": ((with_clients - idle) * 1000.0).round() / 1000.0,
            "frames_received": frames,
            "frames_per_client_per_s": (frames as f64 / clients as f64 / (secs + 2.0) * 10.0).round() / 10.0,
            "delivered_fraction": (frames as f64 / expected * 1000.0).round() / 1000.0,
            "mean_frame_kb": ((bytes as f64 / frames.max(1) as f64) / 1024.0 * 10.0).round() / 10.0,
            "latency_ms_p50": (percentile(&sorted, 0.5) * 100.0).round() / 100.0,
            "latency_ms_p99": (percentile(&sorted, 0.99) * 100.0).round() / 100.0,
        })
    );
}
