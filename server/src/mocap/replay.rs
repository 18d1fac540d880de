//! Replay of a recorded pose file: JSON lines, one frame per line, played at wall-clock pace.
//!
//! ```text
//! {"t_s": 0.00, "bodies": [{"name": "cf1", "position_m": [0.0, 0.0, 0.5], "quat_xyzw": [0, 0, 0, 1]}]}
//! {"t_s": 0.01, "bodies": [{"name": "cf1", "position_m": [0.0, 0.0, 0.51], "quat_xyzw": null, "tracked": false}]}
//! ```
//!
//! - `t_s` [s]: the frame's time, finite and never decreasing from line to line; playback
//!   starts with the first line at once and plays line *i* `(t_s[i] − t_s[0]) / speed` later;
//! - `bodies`: `name`, `position_m` [m] (world frame, z up), `quat_xyzw` (optional or `null`),
//!   `tracked` (optional, default `true`). Other fields are ignored.
//! - Blank lines are skipped. Frame numbers (`seq`) count the frames played, from 0, across
//!   loops, so a replay has no frame gaps.
//! - With `loop=1` the file starts again one mean frame interval after its last line (0.01 s
//!   for a one-line file).

use std::path::Path;
use std::time::{Duration, Instant};

use serde::Deserialize;

use super::{MocapBody, MocapError, MocapFrame, Publisher, ReplayConfig};

/// One frame of a replay file.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayRecord {
    /// The recorded time [s].
    pub t_s: f64,
    /// The bodies.
    pub bodies: Vec<MocapBody>,
}

/// A line that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct ReplayParseError {
    /// The line number, from 1.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

#[derive(Deserialize)]
struct LineJson {
    t_s: f64,
    bodies: Vec<BodyJson>,
}

#[derive(Deserialize)]
struct BodyJson {
    name: String,
    position_m: [f32; 3],
    #[serde(default)]
    quat_xyzw: Option<[f32; 4]>,
    #[serde(default = "yes")]
    tracked: bool,
}

fn yes() -> bool {
    true
}

/// Parses one line (without its newline).
pub fn parse_line(line: &str) -> Result<ReplayRecord, String> {
    let json: LineJson = serde_json::from_str(line).map_err(|e| e.to_string())?;
    if !json.t_s.is_finite() {
        return Err(format!("t_s {} is not finite", json.t_s));
    }
    let bodies = json
        .bodies
        .into_iter()
        .map(|b| MocapBody::new(b.name, b.position_m, b.quat_xyzw, b.tracked))
        .collect();
    Ok(ReplayRecord {
        t_s: json.t_s,
        bodies,
    })
}

/// Parses a whole file: every non-blank line must parse and `t_s` must never decrease.
pub fn parse_replay(text: &str) -> Result<Vec<ReplayRecord>, ReplayParseError> {
    let mut records: Vec<ReplayRecord> = Vec::new();
    for (index, line) in text.lines().enumerate() {
        let line_number = index + 1;
        if line.trim().is_empty() {
            continue;
        }
        let record = parse_line(line).map_err(|message| ReplayParseError {
            line: line_number,
            message,
        })?;
        if let Some(prev) = records.last()
            && record.t_s < prev.t_s
        {
            return Err(ReplayParseError {
                line: line_number,
                message: format!(
                    "t_s {} is earlier than the previous line's {}",
                    record.t_s, prev.t_s
                ),
            });
        }
        records.push(record);
    }
    Ok(records)
}

/// Reads and parses a replay file.
pub(crate) async fn load(path: &Path) -> Result<Vec<ReplayRecord>, MocapError> {
    let owned = path.to_path_buf();
    let text = tokio::task::spawn_blocking(move || std::fs::read_to_string(owned))
        .await
        .map_err(|e| MocapError::io(format!("read {}", path.display()), std::io::Error::other(e)))?
        .map_err(|e| MocapError::io(format!("read {}", path.display()), e))?;
    let records = parse_replay(&text).map_err(|e| MocapError::Replay {
        path: path.to_path_buf(),
        line: e.line,
        message: e.message,
    })?;
    if records.is_empty() {
        return Err(MocapError::Replay {
            path: path.to_path_buf(),
            line: 0,
            message: "the file has no frames".into(),
        });
    }
    Ok(records)
}

/// The time from the first line's start of one pass to the next pass [s].
fn loop_period_s(records: &[ReplayRecord]) -> f64 {
    match (records.first(), records.last()) {
        (Some(first), Some(last)) if records.len() >= 2 => {
            let span = last.t_s - first.t_s;
            span + span / (records.len() - 1) as f64
        }
        _ => 0.01,
    }
    .max(1e-3)
}

/// Plays the records; returns after the last one unless looping.
pub(crate) async fn run(records: Vec<ReplayRecord>, config: ReplayConfig, publisher: Publisher) {
    let Some(first) = records.first() else { return };
    let t0_s = first.t_s;
    let period_s = loop_period_s(&records);
    let start = Instant::now();
    let mut seq = 0u64;
    let mut pass = 0u64;
    loop {
        for record in &records {
            let offset_s = ((record.t_s - t0_s) + pass as f64 * period_s) / config.speed;
            let Some(due) = Duration::try_from_secs_f64(offset_s)
                .ok()
                .and_then(|d| start.checked_add(d))
            else {
                publisher.set_error("replay: time beyond the clock's range".into());
                return;
            };
            tokio::time::sleep_until(due.into()).await;
            publisher.publish(MocapFrame {
                seq,
                received_at: Instant::now(),
                bodies: record.bodies.clone(),
            });
            seq += 1;
        }
        if !config.looping {
            return;
        }
        pass += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_parse_with_defaults() {
        let text = r#"{"t_s": 0.0, "bodies": [{"name": "cf1", "position_m": [1, 2, 3], "quat_xyzw": [0, 0, 0, 1]}]}

{"t_s": 0.5, "bodies": [{"name": "cf2", "position_m": [0, 0, 0], "quat_xyzw": null, "tracked": false}], "extra": 1}
"#;
        let records = parse_replay(text).unwrap();
        assert_eq!(records.len(), 2);
        assert_eq!(records[0].bodies[0].position_m, [1.0, 2.0, 3.0]);
        assert_eq!(records[0].bodies[0].quat_xyzw, Some([0.0, 0.0, 0.0, 1.0]));
        assert!(records[0].bodies[0].tracked);
        assert_eq!(records[1].bodies[0].quat_xyzw, None);
        assert!(!records[1].bodies[0].tracked);
    }

    #[test]
    fn bad_lines_name_their_line_number() {
        let ok = r#"{"t_s": 0.0, "bodies": []}"#;
        let err = parse_replay(&format!("{ok}\n{ok}\n{{\"t_s\": 1}}\n")).unwrap_err();
        assert_eq!(err.line, 3);
        assert!(err.message.contains("bodies"), "{}", err.message);
        let err = parse_replay(&format!("{ok}\nnot json\n")).unwrap_err();
        assert_eq!(err.line, 2);
        let err = parse_replay("{\"t_s\": 1, \"bodies\": []}\n{\"t_s\": 0.5, \"bodies\": []}")
            .unwrap_err();
        assert_eq!(err.line, 2);
        assert!(err.message.contains("earlier"), "{}", err.message);
        let err = parse_replay(r#"{"t_s": 0, "bodies": [{"name": "a", "position_m": [1, 2]}]}"#)
            .unwrap_err();
        assert_eq!(err.line, 1);
    }

    #[test]
    fn loop_period_adds_one_mean_interval() {
        let rec = |t_s| ReplayRecord {
            t_s,
            bodies: vec![],
        };
        assert!((loop_period_s(&[rec(1.0), rec(1.1), rec(1.2)]) - 0.3).abs() < 1e-9);
        assert_eq!(loop_period_s(&[rec(5.0)]), 0.01);
    }
}
