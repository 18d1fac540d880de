//! WebSocket clients of the real `swarmdeck` binary: each client's messages are answered in
//! the order it sent them, and a client that sends faster than it reads the answers is closed
//! with a reason once its bounded queue is full, instead of growing the server's memory; the
//! server keeps serving everyone else.

mod support;

use futures_util::{SinkExt, StreamExt};
use std::time::{Duration, Instant};
use support::{request, start};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::protocol::frame::coding::CloseCode;

/// Resident memory of process `pid` [kB] (Linux).
fn rss_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

fn command(request: u64) -> Message {
    Message::Text(
        format!(r#"{{"op":"command","request":{request},"command":{{"type":"reset"}}}}"#).into(),
    )
}

#[tokio::test]
async fn replies_come_in_the_order_of_the_requests() {
    let (_server, addr) = start(&["--drones", "2"], None);
    let (mut ws, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/api/v1/ws"))
        .await
        .expect("WebSocket");
    for r in 1..=40 {
        ws.send(command(r)).await.expect("send");
    }
    let mut got = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(20);
    while got.len() < 40 && Instant::now() < deadline {
        let Ok(Some(Ok(Message::Text(t)))) =
            tokio::time::timeout(Duration::from_secs(5), ws.next()).await
        else {
            continue;
        };
        let v: serde_json::Value = serde_json::from_str(&t).expect("JSON");
        if v["kind"] == "reply" {
            got.push(v["request"].as_u64().expect("request id"));
        }
    }
    assert_eq!(got, (1..=40).collect::<Vec<_>>());
}

#[tokio::test]
async fn a_client_that_floods_without_reading_is_closed_and_memory_stays_flat() {
    let (server, addr) = start(&["--drones", "2"], None);
    let pid = server.0.id();
    let before = rss_kb(pid).expect("RSS");
    let (ws, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/api/v1/ws"))
        .await
        .expect("WebSocket");
    let (mut sink, mut stream) = ws.split();
    // 20,000 commands as fast as the socket takes them, reading nothing meanwhile.
    let flood = tokio::spawn(async move {
        for r in 0..20_000 {
            if sink.send(command(r)).await.is_err() {
                break;
            }
        }
    });
    let _ = tokio::time::timeout(Duration::from_secs(30), flood).await;
    // Now read: the server closed the client, saying why.
    let mut close = None;
    let deadline = Instant::now() + Duration::from_secs(20);
    while close.is_none() && Instant::now() < deadline {
        match tokio::time::timeout(Duration::from_secs(5), stream.next()).await {
            Ok(Some(Ok(Message::Close(frame)))) => close = Some(frame),
            Ok(Some(Ok(_))) | Err(_) => {}
            Ok(Some(Err(_)) | None) => break,
        }
    }
    let frame = close
        .expect("a close frame")
        .expect("with a code and reason");
    assert_eq!(frame.code, CloseCode::Policy, "{frame:?}");
    assert!(frame.reason.contains("waiting for an answer"), "{frame:?}");
    let after = rss_kb(pid).expect("RSS");
    assert!(
        after < before + 64 * 1024,
        "the server grew from {before} kB to {after} kB"
    );
    let (status, _) = request(&addr, "GET", "/api/v1/health", "");
    assert_eq!(status, 200);
}
