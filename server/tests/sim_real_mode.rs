//! The real road without hardware: `swarmdeck sim --crtp-udp BASE --mocap-out vicon-udp://…`
//! plays three Crazyflies and the Vicon system, and the mission server, started as a user starts
//! it (`swarmdeck --link udp://… --mocap vicon-udp://…`, real mode: links, schedulers at
//! wall-clock time, mocap forwarded to the drones over CRTP, a log client per drone), flies them
//! through its REST API: take-off, a formation move, waypoint missions, a link cut, landing.
//! Every check is on telemetry and events the server reports; every wait polls with a deadline.
//!
//! Drone 2's link runs through a UDP relay in this test that can stop forwarding (a drone out
//! of radio range): the server must report the link lost while the others finish, the drone,
//! without setpoints or poses, must come down by itself on its own watchdogs (no fall), and the
//! link must be reported back when the relay forwards again.

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpStream, UdpSocket};

const DRONES: usize = 3;
/// The drone whose link is cut.
const CUT: usize = 2;

/// A child process killed when dropped, its stderr in a file for failure messages.
struct Proc {
    child: Child,
    stderr: PathBuf,
}

impl Proc {
    fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_file(&self.stderr);
    }
}

/// Starts `swarmdeck ARGS` and returns it once a stdout line starts with `ready_prefix`, with
/// that line; the rest of its stdout is drained by a thread.
fn spawn(name: &str, args: &[String], ready_prefix: &str) -> Result<(Proc, String), String> {
    let stderr = std::env::temp_dir().join(format!(
        "swarmdeck-sim-real-{}-{name}.stderr",
        std::process::id()
    ));
    let file = std::fs::File::create(&stderr).map_err(|e| e.to_string())?;
    let mut child = Command::new(env!("CARGO_BIN_EXE_swarmdeck"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(file)
        .spawn()
        .map_err(|e| format!("start {name}: {e}"))?;
    let stdout = child.stdout.take().expect("piped");
    let proc = Proc { child, stderr };
    let (tx, rx) = std::sync::mpsc::sync_channel(1);
    let prefix = ready_prefix.to_owned();
    std::thread::spawn(move || {
        let mut sent = false;
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if !sent && line.starts_with(&prefix) {
                let _ = tx.send(line);
                sent = true;
            }
        }
    });
    match rx.recv_timeout(Duration::from_secs(30)) {
        Ok(line) => Ok((proc, line)),
        Err(_) => Err(format!("{name} did not get ready: {}", proc.stderr())),
    }
}

/// A free UDP port (bound and released: a later bind may race, callers retry).
fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// The simulator on `DRONES` consecutive free ports, publishing its mocap to `mocap_port`.
fn start_sim(mocap_port: u16) -> (Proc, u16) {
    let mut last = String::new();
    for _ in 0..10 {
        let base = free_udp_port();
        if base > 65_000
            || (1..DRONES as u16)
                .any(|k| std::net::UdpSocket::bind(("127.0.0.1", base + k)).is_err())
        {
            continue;
        }
        let args: Vec<String> = [
            "sim",
            "--drones",
            &DRONES.to_string(),
            "--crtp-udp",
            &base.to_string(),
            "--seed",
            "3",
            "--mocap-out",
            &format!("vicon-udp://127.0.0.1:{mocap_port}"),
        ]
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
        match spawn("sim", &args, "ready") {
            Ok((p, _)) => return (p, base),
            Err(e) => last = e,
        }
    }
    panic!("could not start the simulator: {last}");
}

/// A UDP relay between the server (which talks to `listen`) and the drone at `drone`; while
/// `cut` is set nothing goes through, either way.
async fn relay(drone: SocketAddr, cut: Arc<AtomicBool>) -> SocketAddr {
    let front = UdpSocket::bind("127.0.0.1:0").await.expect("relay bind");
    let back = UdpSocket::bind("127.0.0.1:0").await.expect("relay bind");
    back.connect(drone).await.expect("relay connect");
    let listen = front.local_addr().expect("addr");
    tokio::spawn(async move {
        let mut server: Option<SocketAddr> = None;
        let (mut a, mut b) = ([0u8; 64], [0u8; 64]);
        loop {
            tokio::select! {
                r = front.recv_from(&mut a) => if let Ok((n, from)) = r {
                    server = Some(from);
                    if !cut.load(Ordering::Relaxed) {
                        let _ = back.send(&a[..n]).await;
                    }
                },
                r = back.recv(&mut b) => if let (Ok(n), Some(to)) = (r, server)
                    && !cut.load(Ordering::Relaxed)
                {
                    let _ = front.send_to(&b[..n], to).await;
                },
            }
        }
    });
    listen
}

/// One HTTP/1.1 request, `Connection: close`; the status and the JSON body.
async fn http(addr: SocketAddr, method: &str, path: &str, body: Option<&Value>) -> (u16, Value) {
    let mut s = TcpStream::connect(addr)
        .await
        .expect("connect to the server");
    let body = body.map(|b| b.to_string()).unwrap_or_default();
    let req = format!(
        "{method} /api/v1{path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    s.write_all(req.as_bytes()).await.expect("write");
    let mut out = Vec::new();
    s.read_to_end(&mut out).await.expect("read");
    let text = String::from_utf8_lossy(&out);
    let (head, body) = text.split_once("\r\n\r\n").expect("a response");
    let status = head
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .expect("a status");
    (status, serde_json::from_str(body).unwrap_or(Value::Null))
}

struct Api {
    addr: SocketAddr,
}

impl Api {
    async fn drones(&self) -> Vec<Value> {
        let (status, v) = http(self.addr, "GET", "/drones", None).await;
        assert_eq!(status, 200, "{v}");
        v.as_array().cloned().expect("a list")
    }

    async fn command(&self, command: Value) {
        let (status, v) = http(self.addr, "POST", "/swarm/commands", Some(&command)).await;
        assert_eq!(status, 200, "{command} refused: {v}");
    }

    async fn events(&self) -> Vec<Value> {
        let (status, v) = http(self.addr, "GET", "/events", None).await;
        assert_eq!(status, 200, "{v}");
        v.as_array().cloned().unwrap_or_default()
    }

    async fn has_event(&self, kind: &str, drone: usize) -> bool {
        self.events()
            .await
            .iter()
            .any(|e| e["kind"] == kind && e["drone"].as_u64() == Some(drone as u64))
    }

    /// Polls the drones until `done` holds, or panics after `secs` with `what` and the last
    /// snapshot.
    async fn wait(&self, what: &str, secs: f64, mut done: impl FnMut(&[Value]) -> bool) {
        let end = Instant::now() + Duration::from_secs_f64(secs);
        loop {
            let d = self.drones().await;
            if done(&d) {
                return;
            }
            assert!(
                Instant::now() < end,
                "{what}: not within {secs} s; drones: {}; events: {}",
                Value::from(d.clone()),
                Value::from(self.events().await)
            );
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    async fn wait_event(&self, kind: &str, drone: usize, secs: f64) {
        let end = Instant::now() + Duration::from_secs_f64(secs);
        while !self.has_event(kind, drone).await {
            assert!(
                Instant::now() < end,
                "no {kind} event for drone {drone} within {secs} s: {}",
                Value::from(self.events().await)
            );
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }
}

fn pos(d: &Value) -> [f64; 3] {
    let p = &d["position_m"];
    [0, 1, 2].map(|k| p[k].as_f64().expect("a position"))
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    a.iter()
        .zip(&b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn status(d: &Value) -> &str {
    d["status"].as_str().unwrap_or("")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_server_in_real_mode_flies_simulated_crazyflies_over_udp_with_their_mocap() {
    let mocap_port = free_udp_port();
    let (sim, base) = start_sim(mocap_port);
    let cut = Arc::new(AtomicBool::new(false));
    let relayed = relay(
        SocketAddr::from(([127, 0, 0, 1], base + CUT as u16)),
        cut.clone(),
    )
    .await;
    let mut args = Vec::new();
    for i in 0..DRONES {
        args.push("--link".to_owned());
        args.push(if i == CUT {
            format!("udp://{relayed}")
        } else {
            format!("udp://127.0.0.1:{}", base + i as u16)
        });
    }
    args.extend(
        [
            "--mocap",
            &format!("vicon-udp://127.0.0.1:{mocap_port}"),
            "--listen",
            "127.0.0.1:0",
        ]
        .map(str::to_owned),
    );
    let (server, line) = spawn("server", &args, "swarmdeck: console at ")
        .unwrap_or_else(|e| panic!("{e}; sim: {}", sim.stderr()));
    let url = line
        .trim_start_matches("swarmdeck: console at http://")
        .trim_end_matches('/');
    let api = Api {
        addr: url.parse().expect("the console's address"),
    };

    // Mocap seen, each drone's log client streaming (battery and flight state from its log).
    api.wait("mocap and telemetry of every drone", 20.0, |d| {
        d.len() == DRONES
            && d.iter().all(|d| {
                d["mocap_ok"] == true
                    && d["battery_v"].as_f64().unwrap_or(0.0) > 3.0
                    && status(d) == "idle"
            })
    })
    .await;
    let home: Vec<[f64; 3]> = api.drones().await.iter().map(pos).collect();
    for (i, h) in home.iter().enumerate() {
        assert!(h[2] < 0.05, "drone {i} starts on the floor: {h:?}");
    }

    let started = Instant::now();
    // Take-off: the drone's own high-level commander, the height from its mocap.
    api.command(json!({"type": "takeoff", "height_m": 0.6}))
        .await;
    // Our firmware's log: a force estimate (noisy, never exactly zero in flight), not the
    // stock fallback.
    api.wait("force estimates in flight", 5.0, |d| {
        d.iter().all(|d| {
            d.get("no_force_estimate").is_none()
                && d["force_n"]
                    .as_array()
                    .is_some_and(|f| f.iter().any(|v| v.as_f64().unwrap_or(0.0) != 0.0))
        })
    })
    .await;
    api.wait("take-off to 0.6 m", 15.0, |d| {
        d.iter()
            .all(|d| status(d) == "flying" && (pos(d)[2] - 0.6).abs() < 0.08)
    })
    .await;
    for i in 0..DRONES {
        api.wait_event("takeoff_complete", i, 3.0).await;
    }

    // A formation move: the centroid 0.5 m along x and y, 0.2 m up; each drone keeps its offset.
    api.command(json!({"type": "goto", "position_m": [0.83, 0.83, 0.8], "speed_m_s": 0.8}))
        .await;
    let moved: Vec<[f64; 3]> = home.iter().map(|h| [h[0] + 0.5, h[1] + 0.5, 0.8]).collect();
    api.wait("the formation move", 15.0, |d| {
        d.iter()
            .zip(&moved)
            .all(|(d, m)| d["activity"] == "hover" && dist(pos(d), *m) < 0.1)
    })
    .await;

    // Missions: waypoints for drones 0 and 1; drone 2 flies off and loses its link on the way.
    let paths: [Vec<[f64; 3]>; 2] = [
        vec![[0.0, -0.5, 1.0], [-0.5, 0.5, 0.7]],
        vec![[2.0, 0.5, 1.0], [1.5, -0.5, 0.9]],
    ];
    for (i, wps) in paths.iter().enumerate() {
        api.command(
            json!({"type": "waypoints", "waypoints": wps, "speed_m_s": 0.8, "drones": [i]}),
        )
        .await;
    }
    api.command(
        json!({"type": "goto", "position_m": [0.5, 0.5, 1.0], "speed_m_s": 0.5, "drones": [CUT]}),
    )
    .await;
    api.wait("drone 2 under way", 5.0, |d| d[CUT]["activity"] == "goto")
        .await;
    cut.store(true, Ordering::Relaxed);
    let cut_at = Instant::now();
    api.wait_event("link_lost", CUT, 3.0).await;
    let detect_s = cut_at.elapsed().as_secs_f64();
    // Without setpoints and poses the drone comes down by itself; the mocap still sees it.
    let mut trace: Vec<(f64, f64)> = Vec::new();
    api.wait(
        "the cut-off drone on the floor, the others at their last waypoint",
        30.0,
        |d| {
            trace.push((cut_at.elapsed().as_secs_f64(), pos(&d[CUT])[2]));
            let cut_down = status(&d[CUT]) == "unreachable" && pos(&d[CUT])[2] < 0.08;
            let others = (0..2).all(|i| {
                d[i]["activity"] == "hover"
                    && status(&d[i]) == "flying"
                    && dist(pos(&d[i]), *paths[i].last().expect("a point")) < 0.1
            });
            cut_down && others
        },
    )
    .await;
    for i in 0..2 {
        for k in 0..2 {
            let reached = api.events().await.iter().any(|e| {
                e["kind"] == "waypoint_reached"
                    && e["drone"] == i
                    && e["message"]
                        .as_str()
                        .is_some_and(|m| m.ends_with(&format!("waypoint {k}")))
            });
            assert!(reached, "drone {i} waypoint {k}");
        }
        assert!(api.has_event("mission_complete", i).await, "drone {i}");
    }
    // It came down, not fell: from the mocap polled at ~20 Hz, no 0.3 s window with more than
    // 0.45 m of drop (1.5 m/s; a free fall from 1 m takes 0.45 s), and it was still airborne
    // 0.2 s after the cut was noticed.
    for (k, &(t, z)) in trace.iter().enumerate() {
        if let Some(&(_, z2)) = trace[k..].iter().take_while(|(t2, _)| t2 - t <= 0.3).last() {
            assert!(z - z2 < 0.45, "drone {CUT} fell: {trace:?}");
        }
    }
    assert!(
        trace.iter().any(|&(t, z)| t > detect_s + 0.2 && z > 0.4),
        "drone {CUT} came down at once: {trace:?}"
    );

    let down = api.drones().await;
    eprintln!(
        "link cut: lost after {detect_s:.2} s; drone {CUT} on the floor at {:?} after {:.1} s; \
         flight took {:.1} s so far",
        pos(&down[CUT]),
        trace.last().map_or(0.0, |t| t.0),
        started.elapsed().as_secs_f64()
    );

    // The link back: reported, and the drone tells its own state again (landed).
    cut.store(false, Ordering::Relaxed);
    api.wait_event("link_restored", CUT, 5.0).await;
    api.wait("drone 2 reachable and landed", 10.0, |d| {
        status(&d[CUT]) == "landed"
    })
    .await;

    // Land the others.
    api.command(json!({"type": "land", "drones": [0, 1]})).await;
    api.wait("landing", 20.0, |d| {
        (0..2).all(|i| status(&d[i]) == "landed" && pos(&d[i])[2] < 0.05)
    })
    .await;
    let events = api.events().await;
    for kind in [
        "collision",
        "mocap_lost",
        "geofence_breach",
        "emergency_stop",
    ] {
        assert!(
            !events.iter().any(|e| e["kind"] == kind),
            "unexpected {kind}: {}",
            Value::from(events.clone())
        );
    }
    let (_, stats) = http(api.addr, "GET", "/stats", None).await;
    eprintln!(
        "mocap {} / mocap-to-link latency [ms] {}",
        stats["mocap"], stats["mocap_to_radio_ms"]
    );
    assert!(
        stats["mocap"]["rate_hz"].as_f64().unwrap_or(0.0) > 200.0,
        "the 250 Hz stream: {stats}"
    );
    drop(server);
    drop(sim);
}
