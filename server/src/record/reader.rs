//! [`Recording`]: a recording read back into memory.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use mcap::parse_record;
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde::de::DeserializeOwned;
use swarmdeck_protocol::console::{Event, TelemetryFrame};

use super::{RecordError, RecordedCommand, TOPIC_COMMANDS, TOPIC_EVENTS, TOPIC_TELEMETRY};

/// The 8 bytes every MCAP file starts (and ends) with.
const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// A recording in memory: telemetry, events and commands, each sorted by flight time.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Recording {
    /// The file it was read from.
    pub path: PathBuf,
    /// Telemetry frames, by `t_s`.
    pub telemetry: Vec<TelemetryFrame>,
    /// Events, by `t_s`.
    pub events: Vec<Event>,
    /// Commands, by `t_s`.
    pub commands: Vec<RecordedCommand>,
    /// Messages on these topics whose JSON did not parse (e.g. a NaN written as `null`).
    pub unreadable_messages: u64,
    /// Why reading stopped before the file's end, for a file that was not finished (the writer
    /// crashed) or is damaged; everything before that point is above. `None`: read whole.
    pub damage: Option<String>,
}

impl Recording {
    /// Reads a recording. A file that ends early (the writer crashed) gives what it holds up to
    /// its last complete chunk, with [`damage`](Self::damage) saying why it stopped.
    ///
    /// Only uncompressed chunks can be read (the `mcap` crate is built without its lz4 and zstd
    /// C bindings): a file from another writer with compressed chunks reads up to its first
    /// compressed chunk, with [`damage`](Self::damage) saying so.
    ///
    /// Errors: the file cannot be read, is not MCAP ([`RecordError::NotMcap`]) or has no
    /// `/telemetry` channel ([`RecordError::NoTelemetry`]).
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        let bytes = std::fs::read(path).map_err(|source| RecordError::Io {
            what: "reading",
            path: path.to_owned(),
            source,
        })?;
        Self::from_bytes(path, &bytes)
    }

    /// Reads a recording from its bytes; `path` is for messages and [`file_name`](Self::file_name).
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Self, RecordError> {
        if !bytes.starts_with(MAGIC) {
            return Err(RecordError::NotMcap {
                path: path.to_owned(),
            });
        }
        let mut rec = Self {
            path: path.to_owned(),
            ..Self::default()
        };
        // No record can be longer than the file: a corrupt length is an error, not a huge
        // allocation.
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default().with_record_length_limit(bytes.len()),
        );
        let mut rest = bytes;
        let mut topics: HashMap<u16, String> = HashMap::new();
        let mut has_telemetry = false;
        while let Some(event) = reader.next_event() {
            let record = match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let len = need.min(rest.len());
                    if len == 0 {
                        rec.damage = Some("the file ends in the middle of a record".to_owned());
                        break;
                    }
                    reader.insert(len).copy_from_slice(&rest[..len]);
                    reader.notify_read(len);
                    rest = &rest[len..];
                    continue;
                }
                Ok(LinearReadEvent::Record { data, opcode }) => match parse_record(opcode, data) {
                    Ok(r) => r,
                    Err(err) => {
                        rec.damage = Some(err.to_string());
                        break;
                    }
                },
                Err(err) => {
                    rec.damage = Some(err.to_string());
                    break;
                }
            };
            match record {
                Record::Channel(ch) => {
                    has_telemetry |= ch.topic == TOPIC_TELEMETRY;
                    topics.insert(ch.id, ch.topic);
                }
                Record::Message { header, data } => {
                    let Some(topic) = topics.get(&header.channel_id) else {
                        rec.damage = Some(format!(
                            "message {} on unknown channel {}",
                            header.sequence, header.channel_id
                        ));
                        break;
                    };
                    match topic.as_str() {
                        TOPIC_TELEMETRY => rec.push(&data, |r| &mut r.telemetry),
                        TOPIC_EVENTS => rec.push(&data, |r| &mut r.events),
                        TOPIC_COMMANDS => rec.push(&data, |r| &mut r.commands),
                        _ => {}
                    }
                }
                // The data section ends here; the summary after it repeats channels.
                Record::DataEnd(_) => break,
                _ => {}
            }
        }
        if !has_telemetry {
            return Err(RecordError::NoTelemetry {
                path: path.to_owned(),
            });
        }
        rec.telemetry.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        rec.events.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        rec.commands.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        Ok(rec)
    }

    fn push<T: DeserializeOwned>(&mut self, data: &[u8], list: impl Fn(&mut Self) -> &mut Vec<T>) {
        match serde_json::from_slice::<T>(data) {
            Ok(v) => list(self).push(v),
            Err(_) => self.unreadable_messages += 1,
        }
    }

    /// The file's name (without its folder), as [`ReplayStatus::file`] shows it.
    ///
    /// [`ReplayStatus::file`]: swarmdeck_protocol::console::ReplayStatus::file
    pub fn file_name(&self) -> String {
        self.path.file_name().map_or_else(
            || self.path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        )
    }

    /// Flight time of the first and last item (telemetry, event or command) [s]; `None` when
    /// the recording holds none.
    pub fn span_s(&self) -> Option<(f64, f64)> {
        let times = self
            .telemetry
            .iter()
            .map(|f| f.t_s)
            .chain(self.events.iter().map(|e| e.t_s))
            .chain(self.commands.iter().map(|c| c.t_s))
            .filter(|t| t.is_finite());
        times.fold(None, |acc, t| match acc {
            None => Some((t, t)),
            Some((a, b)) => Some((f64::min(a, t), f64::max(b, t))),
        })
    }

    /// Length from the first to the last item [s]; 0 when empty.
    pub fn duration_s(&self) -> f64 {
        self.span_s().map_or(0.0, |(a, b)| b - a)
    }
}
