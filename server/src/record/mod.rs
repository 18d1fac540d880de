//! Flight recording to MCAP (the format Foxglove Studio opens) and replay.
//!
//! - [`Recorder`] writes one flight to `DIR/swarmdeck-<UTC yyyymmdd-hhmmss>.mcap`;
//!   [`RecorderTask`] runs it on its own thread behind a bounded queue, so the async server
//!   never waits for the disk.
//! - [`Recording`] reads a file back into memory; [`Replayer`] decides, from wall time passed in,
//!   what to send to the console.
//!
//! # The file
//!
//! Every channel has `message_encoding = "json"` and a `jsonschema` schema:
//!
//! | topic | schema name | message |
//! | --- | --- | --- |
//! | [`TOPIC_TELEMETRY`] `/telemetry` | `swarmdeck.TelemetryFrame` | a [`TelemetryFrame`](swarmdeck_protocol::console::TelemetryFrame) |
//! | [`TOPIC_POSES`] `/poses` | `foxglove.PosesInFrame` | every drone's pose in that frame, `frame_id = "world"` |
//! | [`TOPIC_COMMANDS`] `/commands` | `swarmdeck.RecordedCommand` | a [`RecordedCommand`] |
//! | [`TOPIC_EVENTS`] `/events` | `swarmdeck.Event` | an [`Event`](swarmdeck_protocol::console::Event) |
//!
//! **Times.** A message's `log_time` and `publish_time` are its flight time `t_s` in
//! nanoseconds (`round(t_s · 1e9)`), the same clock as [`TelemetryFrame::t_s`](swarmdeck_protocol::console::TelemetryFrame::t_s): simulated time,
//! or wall-clock time since the server started. The `/poses` `timestamp` is that time too, as
//! `{sec, nsec}`. A time that is negative, not finite or past `u64` nanoseconds is refused
//! ([`RecordError::InvalidTime`]). Foxglove shows these as times near 1970; that is expected.
//!
//! **Robustness.** Messages are written uncompressed, in chunks of about
//! [`CHUNK_TARGET_BYTES`] or [`CHUNK_MAX_FLIGHT_S`] of flight time, whichever comes first, and the
//! file is flushed after every chunk: if the server dies, everything up to the last complete
//! chunk can be read ([`Recording::open`] does, and says the file is damaged).
//!
//! **JSON numbers.** `serde_json` writes a non-finite `f32` (a NaN estimate) as `null`; such a
//! message is stored as written but cannot be read back into the Rust types: [`Recording`]
//! counts it in [`Recording::unreadable_messages`] instead of failing the file.

mod reader;
mod replay;
mod schema;
mod task;
#[cfg(test)]
mod tests;
mod writer;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use swarmdeck_protocol::console::Command;

pub use reader::Recording;
pub use replay::{ReplayItem, Replayer};
pub use task::{DEFAULT_QUEUE_CAPACITY, RecordItem, RecorderSender, RecorderTask};
pub use writer::{CHUNK_MAX_FLIGHT_S, CHUNK_TARGET_BYTES, Recorder, RecordingSummary};

/// Topic of the telemetry frames.
pub const TOPIC_TELEMETRY: &str = "/telemetry";
/// Topic of the drones' poses, for Foxglove's 3D panel.
pub const TOPIC_POSES: &str = "/poses";
/// Topic of the commands.
pub const TOPIC_COMMANDS: &str = "/commands";
/// Topic of the events.
pub const TOPIC_EVENTS: &str = "/events";

/// A command as recorded on `/commands`: when, to which drones, what.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordedCommand {
    /// Flight time when the server accepted it [s].
    pub t_s: f64,
    /// The drones it was applied to.
    pub drones: Vec<u32>,
    /// The command.
    pub command: Command,
}

/// What went wrong recording or reading a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// A file system operation failed.
    #[error("{what} {}: {source}", path.display())]
    Io {
        /// What was being done (`"creating"`, `"reading"`, ...).
        what: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The MCAP library refused to write or read.
    #[error("MCAP {what} {}: {source}", path.display())]
    Mcap {
        /// What was being done.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The cause.
        source: mcap::McapError,
    },
    /// The file does not start with the MCAP magic bytes.
    #[error("{} is not an MCAP file (no MCAP magic at its start)", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The file is MCAP but has no `/telemetry` channel: not a swarmdeck recording.
    #[error("{} has no /telemetry channel: not a swarmdeck recording", path.display())]
    NoTelemetry {
        /// The file.
        path: PathBuf,
    },
    /// A flight time that cannot be a log time: negative, not finite, or too large.
    #[error("flight time {t_s} s cannot be recorded (must be finite, ≥ 0 and < 1.8e10 s)")]
    InvalidTime {
        /// The time [s].
        t_s: f64,
    },
    /// A seek to a position that is not a number.
    #[error("cannot seek to {position_s} s")]
    InvalidSeek {
        /// The position asked for [s].
        position_s: f64,
    },
    /// A message could not be serialized.
    #[error("serializing a message: {0}")]
    Json(#[from] serde_json::Error),
    /// The recorder thread panicked; the file may be incomplete.
    #[error("the recorder thread panicked")]
    ThreadPanicked,
}
