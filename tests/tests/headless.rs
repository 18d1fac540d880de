//! Headless server tests with simulated drones: each test starts the mission server in-process on
//! a free port, lock-stepped (flight time moves only on `POST /api/v1/sim/step`), drives it only
//! through its public HTTP and WebSocket API like a script, and checks the outcome in simulator
//! truth (the world's own positions, not what the drones report).

use std::net::SocketAddr;
use std::time::Duration;

use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use swarmdeck_server::api::ApiConfig;
use swarmdeck_server::runtime::{Pace, RuntimeConfig, Truth};
use swarmdeck_server::serve::Server;
use swarmdeck_tests::client::{Api, request};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

async fn start_with(drones: usize, api: ApiConfig) -> (Server, Api) {
    let config = RuntimeConfig {
        drones,
        pace: Pace::Lockstep,
        ..RuntimeConfig::default()
    };
    let listen: SocketAddr = "127.0.0.1:0".parse().unwrap();
    let server = Server::start(config, api, listen, Vec::new())
        .await
        .expect("server starts");
    let mut client = Api::new(server.addr);
    client.token = None;
    (server, client)
}

async fn start(drones: usize) -> (Server, Api) {
    start_with(drones, ApiConfig::default()).await
}

async fn truth(server: &Server) -> Vec<Truth> {
    server.hub.truth().await.expect("truth")
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f32>().sqrt()
}

fn events_of(events: &Value, kind: &str, drone: Option<u64>) -> usize {
    events
        .as_array()
        .map(|e| {
            e.iter()
                .filter(|e| e["kind"] == kind && (drone.is_none() || e["drone"].as_u64() == drone))
                .count()
        })
        .unwrap_or(0)
}

/// Takes off every drone to `h` and waits until all fly.
async fn take_off(api: &Api, h: f64) {
    api.step(0.5).await; // first poses
    api.swarm(json!({"type": "takeoff", "height_m": h})).await;
    for _ in 0..40 {
        api.step(0.25).await;
        if api.drones().await.iter().all(|d| d["status"] == "flying") {
            api.step(1.0).await;
            return;
        }
    }
    panic!("not all drones took off: {:?}", api.drones().await);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn all_drones_take_off_to_the_commanded_height() {
    let (server, api) = start(4).await;
    let health = api.get("/health").await;
    assert_eq!(health.status, 200);
    assert_eq!(health.json()["drones"], 4);
    assert_eq!(api.drones().await.len(), 4);
    take_off(&api, 0.6).await;
    for (i, t) in truth(&server).await.iter().enumerate() {
        assert!(
            (t.position_m[2] - 0.6).abs() < 0.05,
            "drone {i} at {:?}",
            t.position_m
        );
    }
    let events = api.get("/events").await.json();
    assert_eq!(events_of(&events, "takeoff_complete", None), 4, "{events}");
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_waypoint_mission_visits_every_point() {
    let (server, api) = start(2).await;
    take_off(&api, 0.5).await;
    let p0 = truth(&server).await[0].position_m;
    let wps = [
        [p0[0] + 0.6, p0[1], 0.8],
        [p0[0] + 0.6, p0[1] + 0.6, 0.8],
        [p0[0], p0[1] + 0.6, 0.5],
    ];
    let r = api
        .post(
            "/drones/0/commands",
            &json!({"type": "waypoints", "waypoints": wps, "speed_m_s": 0.8}),
        )
        .await;
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    // Sample the truth along the way: it must pass near every waypoint, in order.
    let mut next = 0;
    for _ in 0..200 {
        api.step(0.05).await;
        let p = truth(&server).await[0].position_m;
        if next < wps.len() && dist(p, wps[next]) < 0.06 {
            next += 1;
        }
        if next == wps.len() {
            break;
        }
    }
    assert_eq!(next, wps.len(), "reached {next} of the waypoints in order");
    api.step(2.0).await;
    let events = api.get("/events").await.json();
    assert_eq!(
        events_of(&events, "waypoint_reached", Some(0)),
        3,
        "{events}"
    );
    assert_eq!(events_of(&events, "mission_complete", Some(0)), 1);
    let p = truth(&server).await[0].position_m;
    assert!(dist(p, wps[2]) < 0.05, "ended at {p:?}");
    // The other drone stayed where it was.
    let d1 = &api.drones().await[1];
    assert_eq!(d1["activity"], "hover");
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_formation_move_keeps_the_offsets() {
    let (server, api) = start(3).await;
    take_off(&api, 0.5).await;
    let before = truth(&server).await;
    let sel = [0u32, 1];
    let centroid: Vec<f32> = (0..3)
        .map(|k| (before[0].position_m[k] + before[1].position_m[k]) / 2.0)
        .collect();
    let target = [centroid[0] + 0.8, centroid[1] - 0.4, 1.0];
    api.swarm(json!({"type": "goto", "position_m": target, "drones": sel}))
        .await;
    api.step(5.0).await;
    let after = truth(&server).await;
    for i in 0..2 {
        let moved: Vec<f32> = (0..3)
            .map(|k| after[i].position_m[k] - before[i].position_m[k])
            .collect();
        let want = [0.8, -0.4, 1.0 - before[i].position_m[2]];
        for k in 0..3 {
            assert!(
                (moved[k] - want[k]).abs() < 0.06,
                "drone {i} moved {moved:?}, want {want:?}"
            );
        }
    }
    assert!(
        dist(after[2].position_m, before[2].position_m) < 0.05,
        "drone 2 was not in the selection"
    );
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn manual_control_moves_the_drone_and_the_dead_man_stops_it() {
    let (server, api) = start(1).await;
    take_off(&api, 0.5).await;
    let x0 = truth(&server).await[0].position_m[0];
    // Full stick forward (+x) for 1 s, sent at 25 Hz.
    for _ in 0..25 {
        let r = api
            .post(
                "/drones/0/commands",
                &json!({"type": "manual", "axes": [1.0, 0.0, 0.0], "yaw": 0.0}),
            )
            .await;
        assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
        api.step(0.04).await;
    }
    let t = truth(&server).await[0];
    let moved = t.position_m[0] - x0;
    assert!(
        moved > 0.7 && moved < 1.55,
        "moved {moved} m in 1 s at up to 1.5 m/s"
    );
    // Stick released: the setpoint stops at once; the drone settles within the leash.
    let manual = |axes: [f32; 3]| json!({"type": "manual", "axes": axes, "yaw": 0.0});
    api.post("/drones/0/commands", &manual([0.0; 3])).await;
    api.step(2.0).await;
    let a = truth(&server).await[0];
    assert!(
        a.position_m[0] - t.position_m[0] < 0.5,
        "overran the release: {a:?}"
    );
    // One input, then silence: the dead man stops the setpoint after 0.5 s.
    api.post("/drones/0/commands", &manual([0.0, 1.0, 0.0]))
        .await;
    api.step(3.0).await;
    let b = truth(&server).await[0];
    api.step(1.0).await;
    let c = truth(&server).await[0];
    let dy = b.position_m[1] - a.position_m[1];
    assert!(
        dy > 0.2 && dy < 0.75 + 0.5 + 0.1,
        "moved {dy} m on one input"
    );
    assert!(
        dist(b.position_m, c.position_m) < 0.03,
        "still moving: {b:?} → {c:?}"
    );
    let events = api.get("/events").await.json();
    assert!(events_of(&events, "dead_man", Some(0)) >= 1, "{events}");
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn emergency_stop_stops_everything() {
    let (server, api) = start(3).await;
    take_off(&api, 0.6).await;
    api.swarm(json!({"type": "emergency_stop"})).await;
    api.step(1.5).await;
    for (i, t) in truth(&server).await.iter().enumerate() {
        assert!(!t.motors_on, "drone {i} motors on");
        assert!(
            t.position_m[2] < 0.05,
            "drone {i} still up: {:?}",
            t.position_m
        );
    }
    assert!(
        api.drones()
            .await
            .iter()
            .all(|d| d["status"] == "emergency_stop")
    );
    // Take-off is refused until a reset.
    let r = api
        .post("/swarm/commands", &json!({"type": "takeoff"}))
        .await;
    assert_eq!(r.status, 409);
    assert_eq!(r.json()["code"], "invalid_state");
    api.swarm(json!({"type": "reset"})).await;
    api.step(0.5).await;
    assert!(api.drones().await.iter().all(|d| d["status"] == "idle"));
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_waypoint_outside_the_geofence_is_refused_and_nothing_moves() {
    let (server, api) = start(2).await;
    take_off(&api, 0.5).await;
    let before = truth(&server).await;
    let drones_before = api.drones().await;
    let r = api
        .post(
            "/swarm/commands",
            &json!({"type": "goto", "position_m": [10.0, 0.0, 1.0]}),
        )
        .await;
    assert_eq!(r.status, 422);
    assert_eq!(r.json()["code"], "outside_geofence");
    assert!(
        r.json()["message"]
            .as_str()
            .unwrap_or("")
            .contains("geofence")
    );
    let r = api
        .post(
            "/drones/1/commands",
            &json!({"type": "waypoints", "waypoints": [[0.0, 0.0, 1.0], [0.0, 0.0, 9.0]]}),
        )
        .await;
    assert_eq!(r.status, 422);
    api.step(2.0).await;
    let after = truth(&server).await;
    for i in 0..2 {
        assert!(
            dist(before[i].position_m, after[i].position_m) < 0.03,
            "drone {i} moved"
        );
        assert_eq!(
            api.drones().await[i]["activity"],
            drones_before[i]["activity"]
        );
    }
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn link_loss_is_reported_and_the_drone_lands_by_its_watchdog() {
    let (server, api) = start(2).await;
    take_off(&api, 0.6).await;
    let p1 = truth(&server).await[1].position_m;
    // Drone 1 on a slow streamed move, then out of radio range.
    api.swarm(json!({"type": "goto", "position_m": [p1[0] + 1.0, p1[1], 0.6], "speed_m_s": 0.2, "drones": [1]}))
        .await;
    api.step(1.0).await;
    let r = api
        .post("/sim/faults", &json!({"drone": 1, "link_lost": true}))
        .await;
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    api.step(6.0).await;
    let events = api.get("/events").await.json();
    assert_eq!(events_of(&events, "link_lost", Some(1)), 1, "{events}");
    assert_eq!(api.drones().await[1]["status"], "unreachable");
    let t = truth(&server).await;
    assert!(t[1].position_m[2] < 0.1, "drone 1 did not land: {:?}", t[1]);
    assert!(
        (t[0].position_m[2] - 0.6).abs() < 0.05,
        "drone 0 affected: {:?}",
        t[0]
    );
    api.post("/sim/faults", &json!({"drone": 1, "link_lost": false}))
        .await;
    api.step(1.0).await;
    let events = api.get("/events").await.json();
    assert_eq!(events_of(&events, "link_restored", Some(1)), 1, "{events}");
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mocap_loss_is_reported_and_the_drone_descends() {
    let (server, api) = start(2).await;
    take_off(&api, 0.6).await;
    api.post("/sim/faults", &json!({"drone": 0, "mocap_lost": true}))
        .await;
    api.step(8.0).await;
    let events = api.get("/events").await.json();
    assert_eq!(events_of(&events, "mocap_lost", Some(0)), 1, "{events}");
    let t = truth(&server).await;
    assert!(t[0].position_m[2] < 0.1, "drone 0 still up: {:?}", t[0]);
    assert!(!t[0].motors_on, "drone 0 motors still on");
    assert!((t[1].position_m[2] - 0.6).abs() < 0.05);
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn drones_on_different_simulated_radios_collide() {
    // 17 drones: drones 0..=15 on the first simulated radio, drone 16 on the second. On the
    // 5-column grid drone 16 stands next to drone 15.
    let (server, api) = start(17).await;
    take_off(&api, 0.5).await;
    let t = truth(&server).await;
    let (a, b) = (15, 16);
    let start_a = t[a].position_m;
    assert!(
        dist(start_a, t[b].position_m) > 0.5,
        "{:?} {:?}",
        start_a,
        t[b].position_m
    );
    // Drone 16 flies into drone 15's place; drone 15 holds it.
    let r = api
        .post(
            &format!("/drones/{b}/commands"),
            &json!({"type": "goto", "position_m": start_a, "speed_m_s": 0.4}),
        )
        .await;
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    // Closest approach of the centres, and how far drone 15 was pushed off its place [m].
    let mut closest_m = f32::INFINITY;
    let mut pushed_m = 0.0f32;
    let mut contact = false;
    for _ in 0..250 {
        api.step(0.02).await;
        let t = truth(&server).await;
        closest_m = closest_m.min(dist(t[a].position_m, t[b].position_m));
        pushed_m = pushed_m.max(dist(t[a].position_m, start_a));
        contact |= t[a].drone_contact && t[b].drone_contact;
    }
    // Contact spheres of 0.05 m radius: the centres met at about 0.1 m and went no closer than
    // the contact spring lets them (a few millimetres). Drones that do not feel each other
    // would have passed through to about 0 m (and drone 15 would have stayed within about
    // 0.03 m of its place).
    assert!(closest_m < 0.11, "they never met: closest {closest_m} m");
    assert!(
        closest_m > 0.08,
        "drone 16 flew through drone 15: closest {closest_m} m"
    );
    assert!(
        pushed_m > 0.05,
        "drone 15 was not pushed: {pushed_m} m off its place"
    );
    assert!(contact, "the simulator never flagged the contact on both");
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn low_battery_returns_the_drone_home_and_lands_it() {
    let (server, api) = start(1).await;
    let home = truth(&server).await[0].position_m;
    take_off(&api, 0.5).await;
    api.swarm(json!({"type": "goto", "position_m": [home[0] + 1.0, home[1] + 0.5, 0.7]}))
        .await;
    api.step(5.0).await;
    api.post(
        "/sim/faults",
        &json!({"drone": 0, "battery_offset_v": -1.0}),
    )
    .await;
    api.step(12.0).await;
    let t = truth(&server).await[0];
    assert!(t.position_m[2] < 0.05, "not landed: {t:?}");
    assert!(
        (t.position_m[0] - home[0]).hypot(t.position_m[1] - home[1]) < 0.1,
        "landed at {:?}, home {home:?}",
        t.position_m
    );
    let events = api.get("/events").await.json();
    assert_eq!(events_of(&events, "low_battery", Some(0)), 1, "{events}");
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_malformed_input_barrage_is_refused_and_changes_nothing() {
    let (server, api) = start(2).await;
    take_off(&api, 0.5).await;
    let before = api.drones().await;
    let truth_before = truth(&server).await;
    let bad_bodies: Vec<Vec<u8>> = vec![
        b"".to_vec(),
        b"{".to_vec(),
        b"null".to_vec(),
        b"[]".to_vec(),
        b"{\"type\":\"fly_away\"}".to_vec(),
        b"{\"type\":\"goto\"}".to_vec(),
        b"{\"type\":\"goto\",\"position_m\":[1,2]}".to_vec(),
        b"{\"type\":\"goto\",\"position_m\":[1e39,0,1]}".to_vec(),
        b"{\"type\":\"goto\",\"position_m\":[\"a\",0,1]}".to_vec(),
        b"{\"type\":\"takeoff\",\"height_m\":-1}".to_vec(),
        b"{\"type\":\"land\",\"now\":true}".to_vec(),
        b"{\"type\":\"manual\",\"axes\":[5,0,0]}".to_vec(),
        b"{\"type\":\"waypoints\",\"waypoints\":[]}".to_vec(),
        b"{\"type\":\"land\",\"drones\":[99]}".to_vec(),
        b"{\"type\":\"land\",\"drones\":[]}".to_vec(),
        b"{\"type\":\"land\",\"drones\":\"all\"}".to_vec(),
        vec![0xff, 0xfe, 0x00, 0x7b],
        vec![b'{'; 70_000],
    ];
    for body in &bad_bodies {
        let r = api.post_raw("/swarm/commands", body).await;
        assert!(
            (400..500).contains(&r.status),
            "{:?} → {}",
            String::from_utf8_lossy(&body[..body.len().min(60)]),
            r.status
        );
        assert!(
            r.json()["code"].is_string(),
            "typed error for {:?}",
            String::from_utf8_lossy(&body[..body.len().min(60)])
        );
    }
    for path in [
        "/drones/x/commands",
        "/drones/99/commands",
        "/drones/-1/commands",
    ] {
        let r = api.post(path, &json!({"type": "land"})).await;
        assert!((400..500).contains(&r.status), "{path} → {}", r.status);
    }
    assert_eq!(api.get("/nope").await.status, 404);
    assert_eq!(api.get("/drones/99").await.status, 404);
    let big = api.post_raw("/swarm/commands", &vec![b' '; 100_000]).await;
    assert_eq!(big.status, 413);
    // Raw protocol junk on the socket.
    for junk in [
        &b"GARBAGE\r\n\r\n"[..],
        b"POST /api/v1/swarm/commands HTTP/1.1\r\nContent-Length: 99999999999\r\n\r\n{",
    ] {
        let _ = tokio::time::timeout(Duration::from_secs(2), raw(server.addr, junk)).await;
    }
    // Over the WebSocket too.
    let (mut ws, _) = tokio_tungstenite::connect_async(format!("ws://{}/api/v1/ws", server.addr))
        .await
        .expect("ws");
    for text in [
        "{",
        "{\"op\":\"command\",\"request\":5}",
        "{\"op\":\"fly\"}",
        "{\"op\":\"command\",\"request\":6,\"command\":{\"type\":\"goto\",\"position_m\":[99,0,1]}}",
    ] {
        ws.send(Message::Text(text.into())).await.expect("send");
    }
    ws.send(Message::Binary(vec![1, 2, 3].into()))
        .await
        .expect("send");
    let mut errors = 0;
    while errors < 5 {
        let Ok(Some(Ok(Message::Text(t)))) =
            tokio::time::timeout(Duration::from_secs(5), ws.next()).await
        else {
            break;
        };
        let v: Value = serde_json::from_str(&t).unwrap_or(Value::Null);
        if v["kind"] == "reply" {
            assert!(v["error"]["code"].is_string(), "{v}");
            errors += 1;
        }
    }
    assert_eq!(
        errors, 5,
        "every bad WebSocket message answered with an error"
    );
    // Still healthy, and nothing changed.
    assert_eq!(api.get("/health").await.status, 200);
    let after = api.drones().await;
    for (b, a) in before.iter().zip(&after) {
        assert_eq!(b["activity"], a["activity"]);
        assert_eq!(b["status"], a["status"]);
        assert_eq!(b["setpoint_m"], a["setpoint_m"]);
    }
    api.step(1.0).await;
    let truth_after = truth(&server).await;
    for i in 0..2 {
        assert!(dist(truth_before[i].position_m, truth_after[i].position_m) < 0.03);
    }
    server.shutdown().await;
}

async fn raw(addr: SocketAddr, bytes: &[u8]) {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    if let Ok(mut s) = tokio::net::TcpStream::connect(addr).await {
        let _ = s.write_all(bytes).await;
        let mut buf = Vec::new();
        let _ = s.read_to_end(&mut buf).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_websocket_streams_telemetry_and_takes_commands() {
    let (server, api) = start(3).await;
    let (mut ws, _) = tokio_tungstenite::connect_async(format!("ws://{}/api/v1/ws", server.addr))
        .await
        .expect("ws");
    let first = ws.next().await.expect("hello").expect("hello");
    let hello: Value = serde_json::from_str(first.to_text().unwrap_or("")).unwrap_or(Value::Null);
    assert_eq!(hello["kind"], "hello", "{hello}");
    assert!(hello["scene"]["geofence"]["min_m"].is_array());
    api.step(0.5).await;
    ws.send(Message::Text(
        json!({"op": "command", "request": 42, "command": {"type": "takeoff", "height_m": 0.7}})
            .to_string()
            .into(),
    ))
    .await
    .expect("send");
    // The answer comes first (nothing else happens in a lock-stepped server meanwhile).
    let mut reply = None;
    while reply.is_none() {
        let msg = tokio::time::timeout(Duration::from_secs(10), ws.next())
            .await
            .expect("a reply in time")
            .expect("open")
            .expect("ok");
        let v: Value = serde_json::from_str(msg.to_text().unwrap_or("")).unwrap_or(Value::Null);
        if v["kind"] == "reply" {
            reply = Some(v);
        }
    }
    let stepper = {
        let api = api.clone();
        tokio::spawn(async move { api.step(4.0).await })
    };
    let (mut frames, mut last) = (0, Value::Null);
    while frames < 1 {
        let msg = tokio::time::timeout(Duration::from_secs(10), ws.next())
            .await
            .unwrap_or_else(|_| panic!("telemetry in time: {frames} frames, reply {reply:?}"))
            .expect("open")
            .expect("ok");
        let v: Value = serde_json::from_str(msg.to_text().unwrap_or("")).unwrap_or(Value::Null);
        if v["kind"] == "telemetry" {
            frames += 1;
            last = v;
        }
    }
    stepper.await.expect("step");
    // The newest frames, after the 4 s of flight.
    while let Ok(Some(Ok(msg))) = tokio::time::timeout(Duration::from_secs(1), ws.next()).await {
        let v: Value = serde_json::from_str(msg.to_text().unwrap_or("")).unwrap_or(Value::Null);
        if v["kind"] == "telemetry" {
            last = v;
        }
    }
    let reply = reply.unwrap_or(Value::Null);
    assert_eq!(reply["request"], 42);
    assert_eq!(reply["ok"]["drones"], json!([0, 1, 2]));
    let drones = last["frame"]["drones"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    assert_eq!(drones.len(), 3);
    for d in &drones {
        for field in ["position_m", "setpoint_m", "force_n", "attitude_wxyz"] {
            assert!(d[field].is_array(), "{field} in {d}");
        }
        assert!(d["battery_v"].as_f64().unwrap_or(0.0) > 3.0);
        assert!(
            d["current_a"].as_f64().unwrap_or(0.0) > 0.5,
            "hover current {d}"
        );
        assert!(d["link_quality_pct"].as_f64().unwrap_or(0.0) > 90.0);
    }
    // A page of another origin may not open the WebSocket.
    let mut req = format!("ws://{}/api/v1/ws", server.addr)
        .into_client_request()
        .expect("request");
    req.headers_mut()
        .insert("Origin", "http://evil.example".parse().expect("header"));
    assert!(tokio_tungstenite::connect_async(req).await.is_err());
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_slow_websocket_client_loses_old_frames_not_memory() {
    let (server, api) = start(2).await;
    let (mut slow, _) = tokio_tungstenite::connect_async(format!("ws://{}/api/v1/ws", server.addr))
        .await
        .expect("ws");
    // 20 s of flight = 600 frames, not read by the slow client meanwhile.
    api.step(20.0).await;
    let mut seqs = Vec::new();
    loop {
        let Ok(Some(Ok(msg))) = tokio::time::timeout(Duration::from_secs(5), slow.next()).await
        else {
            break;
        };
        let v: Value = serde_json::from_str(msg.to_text().unwrap_or("")).unwrap_or(Value::Null);
        if let Some(s) = v["frame"]["seq"].as_u64() {
            seqs.push(s);
        }
    }
    // The newest frame arrives; old ones were dropped on the way.
    assert!(seqs.last().is_some_and(|&s| s >= 595), "{seqs:?}");
    assert!(seqs.len() < 600, "no frame dropped: {} frames", seqs.len());
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_a_token_the_api_needs_it() {
    let (server, mut api) = start_with(
        1,
        ApiConfig {
            token: Some("s3cret".into()),
            ..ApiConfig::default()
        },
    )
    .await;
    assert_eq!(api.get("/health").await.status, 200);
    let r = api.get("/drones").await;
    assert_eq!(r.status, 401);
    assert_eq!(r.json()["code"], "unauthorized");
    let r = request(server.addr, "GET", "/api/v1/drones?token=wrong", &[], b"")
        .await
        .expect("http");
    assert_eq!(r.status, 401);
    let r = request(server.addr, "GET", "/api/v1/drones?token=s3cret", &[], b"")
        .await
        .expect("http");
    assert_eq!(r.status, 200);
    api.token = Some("s3cret".into());
    assert_eq!(api.get("/drones").await.status, 200);
    assert!(
        tokio_tungstenite::connect_async(format!("ws://{}/api/v1/ws", server.addr))
            .await
            .is_err()
    );
    assert!(
        tokio_tungstenite::connect_async(format!("ws://{}/api/v1/ws?token=s3cret", server.addr))
            .await
            .is_ok()
    );
    // Listening beyond loopback without a token is refused.
    let err = Server::start(
        RuntimeConfig::default(),
        ApiConfig::default(),
        "0.0.0.0:0".parse().unwrap(),
        Vec::new(),
    )
    .await;
    assert!(err.is_err());
    server.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_openapi_document_describes_the_api() {
    let (server, api) = start(1).await;
    let r = api.get("/openapi.json").await;
    assert_eq!(r.status, 200);
    let doc = r.json();
    assert_eq!(doc["openapi"], "3.1.0");
    assert!(doc["paths"]["/swarm/commands"]["post"].is_object());
    let root = request(server.addr, "GET", "/", &[], b"")
        .await
        .expect("http");
    assert_eq!(root.status, 200);
    assert!(
        root.header("content-type")
            .unwrap_or("")
            .starts_with("text/html")
    );
    server.shutdown().await;
}
