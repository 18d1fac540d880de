//! Unit tests of the recorder, the reader and the replay logic.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use serde_json::Value;
use swarmdeck_protocol::console::{
    Activity, Command, DroneState, Event, EventKind, FlightStatus, Severity, TelemetryFrame,
};

use super::writer::{log_time_ns, poses_in_frame, utc_stamp};
use super::*;

/// A fresh, empty folder for one test.
fn temp_dir(name: &str) -> PathBuf {
    static N: AtomicU32 = AtomicU32::new(0);
    let dir = std::env::temp_dir().join(format!(
        "swarmdeck-record-{}-{}-{name}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn drone(id: u32, t_s: f64) -> DroneState {
    let a = (t_s as f32) * 0.5 + id as f32;
    DroneState {
        id,
        name: format!("cf{id}"),
        status: FlightStatus::Flying,
        activity: Activity::Goto,
        position_m: [a.cos(), a.sin(), 0.5 + 0.1 * id as f32],
        velocity_m_s: [-a.sin() * 0.5, a.cos() * 0.5, 0.0],
        attitude_wxyz: [(a / 2.0).cos(), 0.0, 0.0, (a / 2.0).sin()],
        setpoint_m: [1.0, 2.0, 0.5],
        force_n: [0.0, 0.01, -0.02],
        thrust_n: 0.33,
        battery_v: 3.9,
        current_a: 4.2,
        link_quality_pct: if id == 0 { None } else { Some(98.5) },
        mocap_ok: true,
        waypoint_index: if id == 1 { Some(3) } else { None },
        no_force_estimate: id == 2,
    }
}

fn frame(seq: u64, t_s: f64, drones: u32) -> TelemetryFrame {
    TelemetryFrame {
        seq,
        t_s,
        wall_us: 1_700_000_000_000_000 + (t_s * 1e6) as u64,
        drones: (0..drones).map(|i| drone(i, t_s)).collect(),
    }
}

fn event(t_s: f64, message: &str) -> Event {
    Event {
        t_s,
        drone: Some(1),
        kind: EventKind::WaypointReached,
        severity: Severity::Info,
        message: message.to_owned(),
    }
}

/// A recording of `frames` frames at 50 Hz (t = 1 s + k/50), 2 drones, events every 10 frames.
fn record_flight(dir: &Path, frames: u64) -> (RecordingSummary, Vec<TelemetryFrame>, Vec<Event>) {
    let mut rec = Recorder::create(dir).expect("create");
    let mut fs = Vec::new();
    let mut es = Vec::new();
    rec.record_command(
        1.0,
        &[0, 1],
        &Command::Takeoff {
            height_m: Some(0.5),
        },
    )
    .unwrap();
    for k in 0..frames {
        let t = 1.0 + k as f64 / 50.0;
        let f = frame(k, t, 2);
        rec.record_telemetry(&f).unwrap();
        fs.push(f);
        if k % 10 == 5 {
            let e = event(t, &format!("event {k}"));
            rec.record_event(&e).unwrap();
            es.push(e);
        }
    }
    (rec.finish().expect("finish"), fs, es)
}

#[test]
fn utc_stamps_are_right() {
    assert_eq!(utc_stamp(0), "19700101-000000");
    assert_eq!(utc_stamp(1_700_000_000), "20231114-221320");
    assert_eq!(utc_stamp(951_782_400), "20000229-000000");
    assert_eq!(utc_stamp(4_102_444_799), "20991231-235959");
}

#[test]
fn log_times_are_nanoseconds_and_bad_times_are_refused() {
    assert_eq!(log_time_ns(0.0).unwrap(), 0);
    assert_eq!(log_time_ns(1.5).unwrap(), 1_500_000_000);
    assert_eq!(log_time_ns(0.02).unwrap(), 20_000_000);
    for bad in [-0.1, f64::NAN, f64::INFINITY, 1e11] {
        assert!(matches!(
            log_time_ns(bad),
            Err(RecordError::InvalidTime { .. })
        ));
    }
}

#[test]
fn a_flight_round_trips() {
    let dir = temp_dir("roundtrip");
    let (summary, frames, events) = record_flight(&dir, 200);
    assert_eq!(summary.telemetry, 200);
    assert_eq!(summary.poses, 200);
    assert_eq!(summary.commands, 1);
    assert_eq!(summary.events, 20);
    assert_eq!(summary.dropped, 0);
    assert_eq!(summary.span_s, Some((1.0, 1.0 + 199.0 / 50.0)));
    let name = summary
        .path
        .file_name()
        .unwrap()
        .to_str()
        .unwrap()
        .to_owned();
    assert!(
        name.starts_with("swarmdeck-") && name.ends_with(".mcap") && name.len() == 30,
        "{name}"
    );
    assert_eq!(summary.path.parent(), Some(dir.as_path()));

    let rec = Recording::open(&summary.path).expect("open");
    assert_eq!(rec.damage, None);
    assert_eq!(rec.unreadable_messages, 0);
    assert_eq!(rec.telemetry, frames);
    assert_eq!(rec.events, events);
    assert_eq!(
        rec.commands,
        vec![RecordedCommand {
            t_s: 1.0,
            drones: vec![0, 1],
            command: Command::Takeoff {
                height_m: Some(0.5)
            }
        }]
    );
    assert_eq!(rec.file_name(), name);
    assert!((rec.duration_s() - 199.0 / 50.0).abs() < 1e-12);

    // Several chunks, each with its messages: the summary lists them.
    let bytes = std::fs::read(&summary.path).unwrap();
    let s = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    assert!(
        s.chunk_indexes.len() >= 2,
        "{} chunks",
        s.chunk_indexes.len()
    );
    let stats = s.stats.expect("statistics");
    assert_eq!(stats.message_count, 200 + 200 + 1 + 20);
    assert_eq!(stats.message_start_time, 1_000_000_000);
    let topics: BTreeSet<_> = s.channels.values().map(|c| c.topic.clone()).collect();
    assert_eq!(
        topics,
        BTreeSet::from(
            [TOPIC_TELEMETRY, TOPIC_POSES, TOPIC_COMMANDS, TOPIC_EVENTS].map(String::from)
        )
    );
    for c in s.channels.values() {
        assert_eq!(c.message_encoding, "json");
        let schema = c.schema.as_ref().expect("a schema");
        assert_eq!(schema.encoding, "jsonschema");
        let _: Value = serde_json::from_slice(&schema.data).expect("schema is JSON");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn files_are_never_overwritten() {
    let dir = temp_dir("no-overwrite");
    let a = Recorder::create(&dir).unwrap();
    let b = Recorder::create(&dir).unwrap();
    assert_ne!(a.path(), b.path());
    let pa = a.finish().unwrap().path;
    let pb = b.finish().unwrap().path;
    assert!(pa.exists() && pb.exists());
    assert!(Recorder::create_new(&pa).is_err());
    // An empty recording still opens: it has its channels.
    let rec = Recording::open(&pa).unwrap();
    assert!(rec.telemetry.is_empty());
    assert_eq!(rec.duration_s(), 0.0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_time_is_an_error_and_writes_nothing() {
    let dir = temp_dir("bad-time");
    let mut rec = Recorder::create(&dir).unwrap();
    assert!(rec.record_telemetry(&frame(0, f64::NAN, 1)).is_err());
    assert!(rec.record_event(&event(-1.0, "x")).is_err());
    assert!(
        rec.record_command(f64::INFINITY, &[1], &Command::Land {})
            .is_err()
    );
    rec.record_telemetry(&frame(1, 0.0, 1)).unwrap();
    let summary = rec.finish().unwrap();
    assert_eq!(
        (
            summary.telemetry,
            summary.poses,
            summary.events,
            summary.commands
        ),
        (1, 1, 0, 0)
    );
    let r = Recording::open(&summary.path).unwrap();
    assert_eq!(r.telemetry.len(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn non_mcap_and_foreign_mcap_files_are_clear_errors() {
    let dir = temp_dir("foreign");
    std::fs::create_dir_all(&dir).unwrap();
    let text = dir.join("notes.mcap");
    std::fs::write(&text, "not a recording").unwrap();
    assert!(matches!(
        Recording::open(&text),
        Err(RecordError::NotMcap { .. })
    ));
    let empty = dir.join("empty.mcap");
    std::fs::write(&empty, "").unwrap();
    assert!(matches!(
        Recording::open(&empty),
        Err(RecordError::NotMcap { .. })
    ));
    assert!(matches!(
        Recording::open(&dir.join("missing.mcap")),
        Err(RecordError::Io { .. })
    ));

    // A valid MCAP file with other topics only.
    let other = dir.join("other.mcap");
    {
        let file = std::io::BufWriter::new(std::fs::File::create(&other).unwrap());
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .create(file)
            .unwrap();
        let ch = w
            .add_channel(0, "/camera", "json", &Default::default())
            .unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: 1,
                log_time: 5,
                publish_time: 5,
            },
            b"{}",
        )
        .unwrap();
        w.finish().unwrap();
    }
    let err = Recording::open(&other).unwrap_err();
    assert!(matches!(err, RecordError::NoTelemetry { .. }), "{err}");
    assert!(err.to_string().contains("/telemetry"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unfinished_file_is_readable_up_to_its_last_chunk() {
    let dir = temp_dir("crash");
    let mut rec = Recorder::create(&dir).unwrap();
    let path = rec.path().to_owned();
    // 6 drones: about 6 kB per frame and its poses, so a chunk every ~10 frames.
    for k in 0..95u64 {
        rec.record_telemetry(&frame(k, k as f64 / 50.0, 6)).unwrap();
    }
    // The recorder is still open: what is on disk is what a crash would leave.
    let on_disk = std::fs::read(&path).unwrap();
    let r = Recording::from_bytes(&path, &on_disk).expect("readable");
    assert!(r.damage.is_some(), "an unfinished file is reported");
    assert!(
        (80..95).contains(&r.telemetry.len()),
        "{} of 95 frames",
        r.telemetry.len()
    );
    for (k, f) in r.telemetry.iter().enumerate() {
        assert_eq!(f.seq, k as u64);
    }
    let summary = rec.finish().unwrap();
    let r = Recording::open(&summary.path).unwrap();
    assert_eq!(r.damage, None);
    assert_eq!(r.telemetry.len(), 95);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn truncated_and_corrupt_files_never_panic() {
    let dir = temp_dir("corrupt");
    let (summary, frames, _) = record_flight(&dir, 120);
    let bytes = std::fs::read(&summary.path).unwrap();
    // Truncated anywhere: an error or a prefix of the frames.
    for cut in (0..bytes.len()).step_by(97) {
        match Recording::from_bytes(&summary.path, &bytes[..cut]) {
            Ok(r) => {
                assert_eq!(r.telemetry[..], frames[..r.telemetry.len()]);
            }
            Err(RecordError::NotMcap { .. } | RecordError::NoTelemetry { .. }) => {}
            Err(e) => panic!("unexpected error {e}"),
        }
    }
    // Bytes flipped anywhere: whatever comes back, no panic.
    let mut x = 0x2545_f491_4f6c_dd1d_u64;
    for _ in 0..400 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let mut b = bytes.clone();
        let at = (x % b.len() as u64) as usize;
        b[at] ^= (x >> 32) as u8 | 1;
        let _ = Recording::from_bytes(&summary.path, &b);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn poses_follow_foxglove_poses_in_frame() {
    let f = frame(0, 2.25, 2);
    let v = poses_in_frame(&f, log_time_ns(f.t_s).unwrap());
    assert_eq!(v["timestamp"]["sec"], 2);
    assert_eq!(v["timestamp"]["nsec"], 250_000_000);
    assert_eq!(v["frame_id"], "world");
    let poses = v["poses"].as_array().unwrap();
    assert_eq!(poses.len(), 2);
    let d = &f.drones[1];
    let p = &poses[1];
    assert_eq!(p["position"]["z"].as_f64().unwrap() as f32, d.position_m[2]);
    assert_eq!(
        p["orientation"]["w"].as_f64().unwrap() as f32,
        d.attitude_wxyz[0]
    );
    assert_eq!(
        p["orientation"]["z"].as_f64().unwrap() as f32,
        d.attitude_wxyz[3]
    );
    let keys: BTreeSet<_> = p["orientation"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    assert_eq!(keys, BTreeSet::from(["x", "y", "z", "w"].map(String::from)));
}

fn keys(v: &Value) -> BTreeSet<String> {
    v.as_object().unwrap().keys().cloned().collect()
}

/// `value`'s keys are the schema's properties and include every required one.
fn fits(schema: &Value, value: &Value, all_optional_present: bool) {
    let props = keys(&schema["properties"]);
    let have = keys(value);
    assert!(have.is_subset(&props), "{have:?} not in {props:?}");
    if all_optional_present {
        assert_eq!(have, props);
    }
    for r in schema["required"].as_array().unwrap() {
        assert!(have.contains(r.as_str().unwrap()), "{r} missing in {value}");
    }
}

#[test]
fn schemas_are_true_to_the_types() {
    let f = frame(3, 1.0, 2);
    let v = serde_json::to_value(&f).unwrap();
    let ts = schema::telemetry();
    fits(&ts, &v, true);
    let ds = &ts["properties"]["drones"]["items"];
    fits(ds, &v["drones"][1], true);
    fits(ds, &v["drones"][0], false);

    let enum_of = |s: &Value| -> BTreeSet<String> {
        s["enum"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_str().unwrap().to_owned())
            .collect()
    };
    let name = |x: Value| x.as_str().unwrap().to_owned();
    use FlightStatus as F;
    let statuses = [
        F::Idle,
        F::TakingOff,
        F::Flying,
        F::Landing,
        F::Landed,
        F::CollisionReaction,
        F::FailsafeDescent,
        F::EmergencyStop,
        F::Unreachable,
    ];
    let got: BTreeSet<_> = statuses
        .iter()
        .map(|s| name(serde_json::to_value(s).unwrap()))
        .collect();
    assert_eq!(got, enum_of(&ds["properties"]["status"]));
    use Activity as A;
    let acts = [
        A::Idle,
        A::Takeoff,
        A::Hover,
        A::Goto,
        A::Mission,
        A::Manual,
        A::Land,
        A::Stopped,
    ];
    let got: BTreeSet<_> = acts
        .iter()
        .map(|s| name(serde_json::to_value(s).unwrap()))
        .collect();
    assert_eq!(got, enum_of(&ds["properties"]["activity"]));
    use EventKind as K;
    let kinds = [
        K::Command,
        K::CommandRejected,
        K::TakeoffComplete,
        K::Landed,
        K::Collision,
        K::WaypointReached,
        K::MissionComplete,
        K::GeofenceBreach,
        K::SeparationWarning,
        K::LowBattery,
        K::LinkLost,
        K::LinkRestored,
        K::MocapLost,
        K::MocapRestored,
        K::EmergencyStop,
        K::DeadMan,
        K::Notice,
    ];
    let es = schema::event();
    let got: BTreeSet<_> = kinds
        .iter()
        .map(|s| name(serde_json::to_value(s).unwrap()))
        .collect();
    assert_eq!(got, enum_of(&es["properties"]["kind"]));
    let sev = [Severity::Info, Severity::Warning, Severity::Error];
    let got: BTreeSet<_> = sev
        .iter()
        .map(|s| name(serde_json::to_value(s).unwrap()))
        .collect();
    assert_eq!(got, enum_of(&es["properties"]["severity"]));
    fits(&es, &serde_json::to_value(event(1.0, "m")).unwrap(), true);

    let commands = [
        Command::Takeoff {
            height_m: Some(0.5),
        },
        Command::Land {},
        Command::Hover {},
        Command::Goto {
            position_m: [1.0, 2.0, 0.5],
            yaw_rad: Some(0.1),
            speed_m_s: Some(1.0),
        },
        Command::Waypoints {
            waypoints: vec![[0.0; 3]],
            speed_m_s: Some(1.0),
        },
        Command::Manual {
            axes: [0.0, 1.0, 0.0],
            yaw: 0.5,
        },
        Command::EmergencyStop {},
        Command::Reset {},
    ];
    let cs = schema::recorded_command();
    let variants = cs["properties"]["command"]["oneOf"].as_array().unwrap();
    assert_eq!(variants.len(), commands.len());
    for c in &commands {
        let v = serde_json::to_value(c).unwrap();
        let matching: Vec<_> = variants
            .iter()
            .filter(|s| s["properties"]["type"]["const"] == v["type"])
            .collect();
        assert_eq!(matching.len(), 1, "{v}");
        fits(matching[0], &v, true);
        let rc = RecordedCommand {
            t_s: 1.0,
            drones: vec![1],
            command: c.clone(),
        };
        fits(&cs, &serde_json::to_value(&rc).unwrap(), true);
    }
}

#[test]
fn the_task_records_everything_sent() {
    let dir = temp_dir("task");
    let (tx, task) = RecorderTask::spawn(Recorder::create(&dir).unwrap()).unwrap();
    let tx2 = tx.clone();
    for k in 0..100 {
        assert!(tx.send_telemetry(frame(k, k as f64 * 0.02, 1)));
    }
    assert!(tx2.send_event(event(0.5, "e")));
    assert!(tx2.send_command(0.6, vec![0], Command::Hover {}));
    assert!(!task.is_finished());
    drop(tx);
    assert!(!task.is_finished() || tx2.dropped() == 0);
    drop(tx2);
    let summary = task.join().unwrap();
    assert_eq!(
        (summary.telemetry, summary.events, summary.commands),
        (100, 1, 1)
    );
    assert_eq!((summary.dropped, summary.failed), (0, 0));
    let r = Recording::open(&summary.path).unwrap();
    assert_eq!(r.telemetry.len(), 100);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn queue_overflow_is_counted_and_noted_in_the_file() {
    let dir = temp_dir("overflow");
    let (gate_tx, gate_rx) = std::sync::mpsc::sync_channel(1);
    let (tx, task) =
        RecorderTask::spawn_gated(Recorder::create(&dir).unwrap(), 4, Some(gate_rx)).unwrap();
    let sent: Vec<bool> = (0..10)
        .map(|k| tx.send_telemetry(frame(k, k as f64 * 0.02, 1)))
        .collect();
    assert_eq!(
        sent,
        [
            true, true, true, true, false, false, false, false, false, false
        ]
    );
    assert_eq!(tx.dropped(), 6);
    // A time the writer refuses: counted as failed.
    gate_tx.send(()).unwrap();
    drop(gate_tx);
    drop(tx);
    let summary = task.join().unwrap();
    assert_eq!(summary.telemetry, 4);
    assert_eq!(summary.dropped, 6);
    assert_eq!(summary.events, 1, "the drop notice");
    let r = Recording::open(&summary.path).unwrap();
    assert_eq!(r.telemetry.len(), 4);
    assert_eq!(r.events.len(), 1);
    assert!(
        r.events[0].message.contains("6 items dropped"),
        "{:?}",
        r.events[0]
    );
    assert_eq!(r.events[0].severity, Severity::Warning);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn writer_failures_are_counted() {
    let dir = temp_dir("failed");
    let (tx, task) = RecorderTask::spawn(Recorder::create(&dir).unwrap()).unwrap();
    assert!(tx.send_telemetry(frame(0, 0.0, 1)));
    assert!(tx.send_telemetry(frame(1, f64::NAN, 1)));
    drop(tx);
    let summary = task.join().unwrap();
    assert_eq!((summary.telemetry, summary.failed), (1, 1));
    assert!(summary.first_error.unwrap().contains("NaN"));
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------
// Replayer
// ---------------------------------------------------------------------------------------------

/// Frames every 0.1 s from t = 10 s to 11 s; events at 10.25 s and 10.55 s.
fn replay_recording() -> Recording {
    Recording {
        path: PathBuf::from("/flights/swarmdeck-20260101-120000.mcap"),
        telemetry: (0..=10)
            .map(|k| frame(k, 10.0 + k as f64 * 0.1, 1))
            .collect(),
        events: vec![event(10.25, "a"), event(10.55, "b")],
        ..Recording::default()
    }
}

fn seqs(items: &[ReplayItem]) -> Vec<String> {
    items
        .iter()
        .map(|i| match i {
            ReplayItem::Telemetry(f) => format!("f{}", f.seq),
            ReplayItem::Event(e) => e.message.clone(),
        })
        .collect()
}

#[test]
fn replay_starts_paused_and_sends_the_first_frame() {
    let mut r = Replayer::new(replay_recording());
    let s = r.status();
    assert_eq!(s.file, "swarmdeck-20260101-120000.mcap");
    assert!((s.duration_s - 1.0).abs() < 1e-9);
    assert_eq!(s.position_s, 0.0);
    assert!(s.paused);
    assert_eq!(seqs(&r.advance(0.5)), ["f0"]);
    assert!(r.advance(0.5).is_empty(), "paused: nothing new");
    assert_eq!(r.position_s(), 0.0);
}

#[test]
fn replay_sends_the_newest_frame_and_every_event_passed() {
    let mut r = Replayer::new(replay_recording());
    r.advance(0.0);
    r.play();
    assert_eq!(seqs(&r.advance(0.05)), Vec::<String>::new());
    assert_eq!(seqs(&r.advance(0.05)), ["f1"]);
    // 0.1 → 0.6: frames 2..=6 and both events passed: only f6, the events in time order.
    assert_eq!(seqs(&r.advance(0.5)), ["a", "b", "f6"]);
    assert!((r.position_s() - 0.6).abs() < 1e-9);
    r.pause();
    assert!(r.advance(1.0).is_empty());
    assert!(r.status().paused);
    // Play to the end: pauses there.
    r.play();
    assert_eq!(seqs(&r.advance(5.0)), ["f10"]);
    assert_eq!(r.position_s(), r.duration_s());
    assert!(r.is_paused());
    assert!(r.advance(1.0).is_empty());
    // Play at the end starts over.
    r.play();
    assert_eq!(r.position_s(), 0.0);
    assert_eq!(seqs(&r.advance(0.0)), ["f0"]);
    // Bad steps count as 0.
    assert!(r.advance(f64::NAN).is_empty());
    assert!(r.advance(-1.0).is_empty());
    assert_eq!(r.position_s(), 0.0);
}

#[test]
fn seeking_resends_the_frame_there() {
    let mut r = Replayer::new(replay_recording());
    r.play();
    assert_eq!(seqs(&r.advance(0.7)), ["a", "b", "f7"]);
    // Back, while playing: the frame at 0.3 s again; event "b" will be sent again.
    r.seek(0.32).unwrap();
    assert!(!r.is_paused());
    assert_eq!(seqs(&r.advance(0.0)), ["f3"]);
    assert_eq!(seqs(&r.advance(0.3)), ["b", "f6"]);
    // Forward, paused: the frame there, events in between skipped.
    r.pause();
    r.seek(0.95).unwrap();
    assert_eq!(seqs(&r.advance(0.2)), ["f9"]);
    assert!(r.advance(0.2).is_empty());
    // Clamped.
    r.seek(-3.0).unwrap();
    assert_eq!(r.position_s(), 0.0);
    assert_eq!(seqs(&r.advance(0.0)), ["f0"]);
    r.seek(1e9).unwrap();
    assert_eq!(r.position_s(), r.duration_s());
    assert_eq!(seqs(&r.advance(0.0)), ["f10"]);
    r.seek(f64::INFINITY).unwrap();
    assert_eq!(r.position_s(), r.duration_s());
    // NaN is an error and changes nothing.
    assert!(matches!(
        r.seek(f64::NAN),
        Err(RecordError::InvalidSeek { .. })
    ));
    assert_eq!(r.position_s(), r.duration_s());
}

#[test]
fn replay_of_an_empty_recording_is_inert() {
    let mut r = Replayer::new(Recording::default());
    assert_eq!(r.duration_s(), 0.0);
    r.play();
    assert!(r.advance(1.0).is_empty());
    r.seek(5.0).unwrap();
    assert_eq!(r.position_s(), 0.0);
    assert!(r.advance(1.0).is_empty());
}

#[test]
fn a_recorded_flight_replays() {
    let dir = temp_dir("replay-file");
    let (summary, frames, events) = record_flight(&dir, 100);
    let mut r = Replayer::new(Recording::open(&summary.path).unwrap());
    r.play();
    let mut got_events = Vec::new();
    let mut last = None;
    let mut calls = 0;
    while !r.is_paused() || calls == 0 {
        calls += 1;
        for item in r.advance(0.1) {
            match item {
                ReplayItem::Telemetry(f) => last = Some(f),
                ReplayItem::Event(e) => got_events.push(e),
            }
        }
        assert!(calls < 1000);
    }
    assert_eq!(got_events, events);
    assert_eq!(last.as_ref(), frames.last());
    let _ = std::fs::remove_dir_all(&dir);
}
