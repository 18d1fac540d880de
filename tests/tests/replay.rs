//! A flight recorded by the server replays to a console over the real API: the WebSocket's
//! hello announces the replay, frames come at the recorded pace, pause stops them, seek jumps.

use std::time::Duration;

use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use swarmdeck_protocol::console::Command;
use swarmdeck_server::api::ApiConfig;
use swarmdeck_server::record::{Recorder, RecorderTask, Recording};
use swarmdeck_server::runtime::{Pace, Runtime, RuntimeConfig};
use swarmdeck_server::serve::Server;
use swarmdeck_tests::client::Api;
use tokio_tungstenite::tungstenite::Message;

async fn next_json(
    ws: &mut tokio_tungstenite::WebSocketStream<
        tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>,
    >,
) -> Option<Value> {
    match tokio::time::timeout(Duration::from_secs(5), ws.next()).await {
        Ok(Some(Ok(msg))) => serde_json::from_str(msg.to_text().ok()?).ok(),
        _ => None,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_recorded_flight_replays_with_pause_and_seek() {
    // Record: 2 drones take off to 0.7 m and hover, 6 s of flight.
    let dir = std::env::temp_dir().join(format!("swarmdeck-replay-{}", std::process::id()));
    let (tx, task) = RecorderTask::spawn(Recorder::create(&dir).expect("recorder")).expect("spawn");
    let live = Server::start(
        RuntimeConfig {
            drones: 2,
            pace: Pace::Lockstep,
            ..RuntimeConfig::default()
        },
        ApiConfig::default(),
        "127.0.0.1:0".parse().unwrap(),
        vec![Box::new(tx)],
    )
    .await
    .expect("server");
    live.hub.step(0.5).await.expect("step");
    live.hub
        .command(
            None,
            Command::Takeoff {
                height_m: Some(0.7),
            },
        )
        .await
        .expect("takeoff");
    live.hub.step(5.5).await.expect("step");
    live.shutdown().await;
    let summary = tokio::task::spawn_blocking(move || task.join())
        .await
        .expect("join")
        .expect("recording");

    // Replay it at 4× speed.
    let recording = Recording::open(&summary.path).expect("open");
    let rt = Runtime::new(RuntimeConfig {
        drones: 1,
        pace: Pace::RealTime { scale: 4.0 },
        ..RuntimeConfig::default()
    })
    .expect("runtime")
    .with_replay(recording)
    .expect("replay");
    let server = Server::start_runtime(rt, ApiConfig::default(), "127.0.0.1:0".parse().unwrap())
        .await
        .expect("replay server");
    let api = Api::new(server.addr);
    let (mut ws, _) = tokio_tungstenite::connect_async(format!("ws://{}/api/v1/ws", server.addr))
        .await
        .expect("ws");
    let hello = next_json(&mut ws).await.expect("hello");
    assert_eq!(hello["kind"], "hello");
    assert!(
        (hello["replay"]["duration_s"].as_f64().unwrap_or(0.0) - 6.0).abs() < 0.2,
        "{hello}"
    );
    // Frames come with the recorded drones; the highest climbs to the take-off height.
    let mut max_z = 0.0f64;
    let mut frames = 0;
    while frames < 150 {
        let Some(v) = next_json(&mut ws).await else {
            break;
        };
        if v["kind"] == "telemetry" {
            frames += 1;
            for d in v["frame"]["drones"].as_array().into_iter().flatten() {
                max_z = max_z.max(d["position_m"][2].as_f64().unwrap_or(0.0));
            }
        }
    }
    assert_eq!(frames, 150);
    assert!((max_z - 0.7).abs() < 0.07, "replayed peak {max_z}");
    // Commands are refused while replaying.
    let r = api.post("/swarm/commands", &json!({"type": "land"})).await;
    assert_eq!(r.status, 409);
    // Pause: the position stops.
    ws.send(Message::Text(
        json!({"op": "replay", "request": 1, "control": {"action": "pause"}})
            .to_string()
            .into(),
    ))
    .await
    .expect("send");
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    let mut a = api.get("/replay").await.json();
    while a["paused"] != true && std::time::Instant::now() < deadline {
        tokio::time::sleep(Duration::from_millis(20)).await;
        a = api.get("/replay").await.json();
    }
    assert_eq!(a["paused"], true, "{a}");
    // Paused for half a second: the position does not move.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let b = api.get("/replay").await.json();
    assert_eq!(a["position_s"], b["position_s"]);
    // Seek back to 1 s: the frame from there comes at once (drones still on the ground).
    let r = api
        .post("/replay", &json!({"action": "seek", "position_s": 1.0}))
        .await;
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    // A frame sent before the seek may still be on its way: wait (a bounded number of frames)
    // for the first one from before the old position.
    let mut seen = None;
    let mut frames_after_seek = 0;
    while let Some(v) = next_json(&mut ws).await {
        if v["kind"] == "telemetry" {
            frames_after_seek += 1;
            let t = v["frame"]["t_s"].as_f64().unwrap_or(-1.0);
            if t < 3.0 || frames_after_seek > 10 {
                seen = Some(v);
                break;
            }
        }
    }
    let frame = seen.expect("a frame after the seek");
    let t = frame["frame"]["t_s"].as_f64().unwrap_or(-1.0);
    assert!((t - 1.0).abs() < 0.1, "frame at {t}");
    let z = frame["frame"]["drones"][0]["position_m"][2]
        .as_f64()
        .unwrap_or(9.0);
    assert!(z < 0.2, "at 1 s the drone was low: {z}");
    let r = api
        .post(
            "/replay",
            &json!({"action": "seek", "position_s": f64::NAN}),
        )
        .await;
    assert_eq!(r.status, 400);
    server.shutdown().await;
}
