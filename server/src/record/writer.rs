//! [`Recorder`]: writes one flight to an MCAP file.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, ErrorKind};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use mcap::records::MessageHeader;
use serde_json::json;
use swarmdeck_protocol::console::{Command, Event, TelemetryFrame};

use super::schema;
use super::{
    RecordError, RecordedCommand, TOPIC_COMMANDS, TOPIC_EVENTS, TOPIC_POSES, TOPIC_TELEMETRY,
};

/// A chunk is closed (and the file flushed) once it holds this many bytes of messages.
pub const CHUNK_TARGET_BYTES: u64 = 64 * 1024;

/// A chunk is also closed once it spans this much flight time [s], so a quiet recording is
/// flushed regularly too.
pub const CHUNK_MAX_FLIGHT_S: f64 = 2.0;

/// The largest flight time that fits a `u64` of nanoseconds, with margin [s].
const MAX_T_S: f64 = 1.8e10;

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RecordingSummary {
    /// The file.
    pub path: PathBuf,
    /// Messages on `/telemetry`.
    pub telemetry: u64,
    /// Messages on `/poses` (one per telemetry frame).
    pub poses: u64,
    /// Messages on `/commands`.
    pub commands: u64,
    /// Messages on `/events` (with the recorder's own notice of drops, if any).
    pub events: u64,
    /// Items lost because the [`super::RecorderTask`] queue was full.
    pub dropped: u64,
    /// Items that reached the writer but could not be written (bad time, write error).
    pub failed: u64,
    /// The first error behind `failed`, for the log.
    pub first_error: Option<String>,
    /// Flight time of the first and last message [s]; `None` for an empty recording.
    pub span_s: Option<(f64, f64)>,
}

/// Channel ids in the file.
struct Channels {
    telemetry: u16,
    poses: u16,
    commands: u16,
    events: u16,
}

/// Writes one flight to an MCAP file: see the [module docs](super) for its layout.
///
/// Call [`finish`](Self::finish) at the end; a recorder dropped without it still writes the
/// file's summary (errors then go unreported).
pub struct Recorder {
    writer: mcap::Writer<BufWriter<File>>,
    path: PathBuf,
    channels: Channels,
    summary: RecordingSummary,
    /// Message sequence number (per file).
    sequence: u32,
    /// Bytes of messages in the open chunk.
    chunk_bytes: u64,
    /// Flight time of the open chunk's first message [s].
    chunk_start_s: Option<f64>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("path", &self.path)
            .field("summary", &self.summary)
            .finish_non_exhaustive()
    }
}

/// `yyyymmdd-hhmmss` in UTC of a time since the Unix epoch [s].
pub(crate) fn utc_stamp(unix_s: u64) -> String {
    let days = (unix_s / 86_400) as i64;
    let secs = unix_s % 86_400;
    // Howard Hinnant's days-to-civil.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    )
}

/// Flight time [s] as log time [ns].
pub(crate) fn log_time_ns(t_s: f64) -> Result<u64, RecordError> {
    if t_s.is_finite() && (0.0..MAX_T_S).contains(&t_s) {
        Ok((t_s * 1e9).round() as u64)
    } else {
        Err(RecordError::InvalidTime { t_s })
    }
}

impl Recorder {
    /// Creates `dir/swarmdeck-<UTC yyyymmdd-hhmmss>.mcap` (and `dir` if missing) and writes
    /// its header, schemas and channels. An existing file is never overwritten: a second
    /// recording in the same second gets `-2`, `-3`, … before `.mcap`.
    pub fn create(dir: &Path) -> Result<Self, RecordError> {
        std::fs::create_dir_all(dir).map_err(|source| RecordError::Io {
            what: "creating folder",
            path: dir.to_owned(),
            source,
        })?;
        let now_s = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let stem = format!("swarmdeck-{}", utc_stamp(now_s));
        for n in 1..=1000u32 {
            let name = if n == 1 {
                format!("{stem}.mcap")
            } else {
                format!("{stem}-{n}.mcap")
            };
            match Self::create_new(&dir.join(name)) {
                Err(RecordError::Io { source, .. })
                    if source.kind() == ErrorKind::AlreadyExists => {}
                other => return other,
            }
        }
        Err(RecordError::Io {
            what: "finding a free file name in",
            path: dir.to_owned(),
            source: ErrorKind::AlreadyExists.into(),
        })
    }

    /// Creates a recording at exactly `path`; fails if the file exists.
    pub fn create_new(path: &Path) -> Result<Self, RecordError> {
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|source| RecordError::Io {
                what: "creating",
                path: path.to_owned(),
                source,
            })?;
        let mcap_err = |what| {
            let path = path.to_owned();
            move |source| RecordError::Mcap { what, path, source }
        };
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("swarmdeck ", env!("CARGO_PKG_VERSION")))
            // Chunks are closed by `after_write`, by size and flight time.
            .chunk_size(None)
            .create(BufWriter::new(file))
            .map_err(mcap_err("writing header to"))?;
        let no_metadata = BTreeMap::new();
        let mut channel = |topic: &str, name: &str, schema: serde_json::Value| {
            let data = serde_json::to_vec(&schema)?;
            let schema_id = writer
                .add_schema(name, "jsonschema", &data)
                .map_err(mcap_err("adding a schema to"))?;
            writer
                .add_channel(schema_id, topic, "json", &no_metadata)
                .map_err(mcap_err("adding a channel to"))
        };
        let channels = Channels {
            telemetry: channel(TOPIC_TELEMETRY, schema::TELEMETRY_NAME, schema::telemetry())?,
            poses: channel(TOPIC_POSES, schema::POSES_NAME, schema::poses_in_frame())?,
            commands: channel(
                TOPIC_COMMANDS,
                schema::COMMAND_NAME,
                schema::recorded_command(),
            )?,
            events: channel(TOPIC_EVENTS, schema::EVENT_NAME, schema::event())?,
        };
        // Schemas and channels on disk before the first message.
        writer.flush().map_err(mcap_err("flushing"))?;
        Ok(Self {
            writer,
            path: path.to_owned(),
            channels,
            summary: RecordingSummary {
                path: path.to_owned(),
                ..RecordingSummary::default()
            },
            sequence: 0,
            chunk_bytes: 0,
            chunk_start_s: None,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What has been written so far.
    pub fn summary(&self) -> &RecordingSummary {
        &self.summary
    }

    fn write(&mut self, channel_id: u16, t_s: f64, data: &[u8]) -> Result<(), RecordError> {
        let log_time = log_time_ns(t_s)?;
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|source| RecordError::Mcap {
                what: "writing a message to",
                path: self.path.clone(),
                source,
            })?;
        self.chunk_bytes += data.len() as u64;
        let start = *self.chunk_start_s.get_or_insert(t_s);
        self.summary.span_s = Some(match self.summary.span_s {
            None => (t_s, t_s),
            Some((a, b)) => (a.min(t_s), b.max(t_s)),
        });
        if self.chunk_bytes >= CHUNK_TARGET_BYTES || (t_s - start).abs() >= CHUNK_MAX_FLIGHT_S {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the open chunk and flushes the file, so everything so far survives a crash.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.chunk_bytes = 0;
        self.chunk_start_s = None;
        self.writer.flush().map_err(|source| RecordError::Mcap {
            what: "flushing",
            path: self.path.clone(),
            source,
        })
    }

    /// Records a telemetry frame on `/telemetry` and the drones' poses on `/poses`.
    pub fn record_telemetry(&mut self, frame: &TelemetryFrame) -> Result<(), RecordError> {
        let log_time = log_time_ns(frame.t_s)?;
        let data = serde_json::to_vec(frame)?;
        let poses = serde_json::to_vec(&poses_in_frame(frame, log_time))?;
        self.write(self.channels.telemetry, frame.t_s, &data)?;
        self.summary.telemetry += 1;
        self.write(self.channels.poses, frame.t_s, &poses)?;
        self.summary.poses += 1;
        Ok(())
    }

    /// Records a command the server applied at flight time `t_s` [s] to `drones`.
    pub fn record_command(
        &mut self,
        t_s: f64,
        drones: &[u32],
        command: &Command,
    ) -> Result<(), RecordError> {
        let data = serde_json::to_vec(&RecordedCommand {
            t_s,
            drones: drones.to_vec(),
            command: command.clone(),
        })?;
        self.write(self.channels.commands, t_s, &data)?;
        self.summary.commands += 1;
        Ok(())
    }

    /// Records an event on `/events`.
    pub fn record_event(&mut self, event: &Event) -> Result<(), RecordError> {
        let data = serde_json::to_vec(event)?;
        self.write(self.channels.events, event.t_s, &data)?;
        self.summary.events += 1;
        Ok(())
    }

    /// Writes the last chunk, the summary and the footer; the file is then complete.
    pub fn finish(mut self) -> Result<RecordingSummary, RecordError> {
        self.writer.finish().map_err(|source| RecordError::Mcap {
            what: "finishing",
            path: self.path.clone(),
            source,
        })?;
        Ok(std::mem::take(&mut self.summary))
    }
}

/// The `/poses` message of a frame: Foxglove's `PosesInFrame`, one pose per drone, in
/// `frame_id = "world"` (z up), at log time `log_time_ns` [ns].
pub(crate) fn poses_in_frame(frame: &TelemetryFrame, log_time_ns: u64) -> serde_json::Value {
    let poses: Vec<_> = frame
        .drones
        .iter()
        .map(|d| {
            let [x, y, z] = d.position_m;
            let [qw, qx, qy, qz] = d.attitude_wxyz;
            json!({
                "position": {"x": x, "y": y, "z": z},
                "orientation": {"x": qx, "y": qy, "z": qz, "w": qw},
            })
        })
        .collect();
    json!({
        "timestamp": {
            "sec": log_time_ns / 1_000_000_000,
            "nsec": log_time_ns % 1_000_000_000,
        },
        "frame_id": "world",
        "poses": poses,
    })
}
