//! [`LogClient`]: the sans-IO state machine that downloads the log TOC, creates and starts
//! the log blocks, and decodes their data.

use std::collections::HashMap;
use std::sync::Arc;

use swarmdeck_protocol::log::{
    LOG_MAX_VALUE_BYTES, LOG_MAX_VARS_PER_PACKET, LogControl, LogControlReply, LogData,
    LogTocReply, LogVariable, TocRequest,
};
use swarmdeck_protocol::{BoundedVec, Downlink, LogType, LogValue, Port, RawPacket, Uplink};

use super::telemetry::{Field, Partial, Telemetry, field_of};
use super::toc::{LogToc, TocCache, TocVariable};

/// Errno values the log service answers with (newlib).
const ENOENT: u8 = 2;
const E2BIG: u8 = 7;
const EEXIST: u8 = 17;

/// The type a float variable is asked to be sent as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FloatFetch {
    /// IEEE half floats: 2 bytes instead of 4, about 3 significant digits (1 mm resolution
    /// at 1–2 m, 4 mm at 4–8 m). The firmware converts (CREATE_BLOCK's fetch type).
    #[default]
    Fp16,
    /// The TOC's type (full `f32`).
    Native,
}

/// How a [`LogClient`] behaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogClientConfig {
    /// Log period of every block [ms] (1..=65535).
    pub period_ms: u16,
    /// What floats are sent as.
    pub float_fetch: FloatFetch,
    /// A request without reply is sent again after this long [µs].
    pub reply_timeout_us: u64,
    /// Sends of one request without progress before the client gives up.
    pub max_attempts: u32,
    /// TOC item requests in flight at once (1 = strictly one by one).
    pub toc_window: usize,
    /// While streaming, no log data for this long [µs] means the drone lost its blocks
    /// (rebooted): the client sets them up again (from the TOC info). `None`: never.
    pub stall_timeout_us: Option<u64>,
}

impl LogClientConfig {
    /// The defaults for a period: FP16 floats, 100 ms reply timeout, 20 attempts, 4 TOC
    /// requests in flight, a stall after 20 periods (at least 1 s).
    pub fn new(period_ms: u16) -> Self {
        let period_ms = period_ms.max(1);
        Self {
            period_ms,
            float_fetch: FloatFetch::Fp16,
            reply_timeout_us: 100_000,
            max_attempts: 20,
            toc_window: 4,
            stall_timeout_us: Some((u64::from(period_ms) * 20_000).max(1_000_000)),
        }
    }
}

/// Why a client gave up.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LogClientError {
    /// A request went unanswered `attempts` times.
    #[error("no reply to {request} after {attempts} attempts")]
    NoReply {
        /// What was asked.
        request: &'static str,
        /// How many times.
        attempts: u32,
    },
    /// The drone refused a block command.
    #[error("log command {command:#04x} for block {block_id} refused with errno {errno}")]
    Refused {
        /// The command byte.
        command: u8,
        /// The block.
        block_id: u8,
        /// The errno.
        errno: u8,
    },
    /// None of the wanted variables is in the drone's TOC.
    #[error("none of the wanted variables is in the TOC")]
    NothingToLog,
    /// The wanted variables need more blocks or variables than the drone has.
    #[error("needs {blocks} blocks and {ops} variables, the drone has {max_blocks} and {max_ops}")]
    TooBig {
        /// Blocks needed.
        blocks: usize,
        /// Variables needed.
        ops: usize,
        /// Blocks the drone has.
        max_blocks: u8,
        /// Variables the drone has.
        max_ops: u8,
    },
}

/// Where a client is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LogClientState {
    /// Asking for the TOC info (count and CRC).
    TocInfo,
    /// Downloading the TOC: `received` of `count` items.
    DownloadingToc {
        /// Items received.
        received: u16,
        /// Items in the TOC.
        count: u16,
    },
    /// Resetting, creating and starting blocks: `done` of `total` commands answered.
    Creating {
        /// Commands answered.
        done: usize,
        /// Commands in all.
        total: usize,
    },
    /// Every block is started; data is decoded into [`LogClient::latest`].
    Streaming,
    /// Gave up; [`LogClient::restart`] starts over.
    Failed(LogClientError),
}

/// Counters of what the client saw and did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LogClientStats {
    /// Log-port packets that did not decode, or data that did not match its block's layout.
    pub malformed: u64,
    /// Packets of other ports (not the log client's business).
    pub ignored: u64,
    /// Well-formed log packets that answered nothing asked (late duplicates, other blocks).
    pub unexpected: u64,
    /// Requests sent again after a timeout (or a refusal a retry explains).
    pub retries: u64,
    /// Log data packets decoded.
    pub data_packets: u64,
    /// Set-ups started again because the data stopped.
    pub restarts: u64,
    /// Times the TOC came from the cache instead of a download.
    pub toc_cache_hits: u64,
}

/// A request in flight: when it was last sent and how often.
#[derive(Debug, Clone, Copy)]
struct Sent {
    at_us: u64,
    attempts: u32,
}

/// One planned block variable.
#[derive(Debug, Clone, Copy)]
struct BlockVar {
    wanted: usize,
    toc_id: u16,
    fetch: LogType,
    field: Option<Field>,
}

#[derive(Debug, Clone)]
struct Block {
    id: u8,
    vars: Vec<BlockVar>,
    types: Vec<LogType>,
    started: bool,
    /// Data packets in a row that did not match the layout.
    bad_in_a_row: u8,
}

/// Mismatching data packets in a row that make a block be built again.
const BAD_DATA_REBUILD: u8 = 3;

/// One set-up command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step {
    Reset,
    /// Create block `b` (index into the plan) with its variables `from..to`.
    Create(usize, usize, usize),
    Append(usize, usize, usize),
    Start(usize),
}

#[derive(Debug)]
enum Phase {
    Info {
        sent: Option<Sent>,
    },
    Toc {
        crc: u32,
        count: u16,
        max_blocks: u8,
        max_ops: u8,
        items: Vec<Option<TocVariable>>,
        received: u16,
        next_id: u16,
        in_flight: Vec<(u16, Sent)>,
    },
    Setup {
        step: usize,
        /// Streaming once `step` reaches this.
        until: usize,
        /// The block whose build is being redone: delete it first.
        delete: Option<usize>,
        sent: Option<Sent>,
        /// Blocks rebuilt in this set-up.
        rebuilds: u32,
    },
    Streaming {
        last_data_us: u64,
    },
    Failed(LogClientError),
}

/// The ground-station side of the log service for one drone, sans IO: call
/// [`LogClient::poll_uplink`] for the next packet to send, feed every packet the drone sends
/// to [`LogClient::on_downlink`], and read [`LogClient::latest`]. Time is passed in [µs] on
/// any monotonic clock.
///
/// It asks for the TOC info, downloads the TOC item by item (up to
/// [`LogClientConfig::toc_window`] in flight; skipped when the CRC is in the [`TocCache`]),
/// resets the drone's blocks, packs the wanted variables into as few 26-byte blocks as fit
/// (the components of a vector together), creates them (CREATE_BLOCK_V2, APPEND_BLOCK_V2
/// past 9 variables) and starts them (START_BLOCK_V2). Every request is repeated after
/// [`LogClientConfig::reply_timeout_us`] without its reply. Creating and appending are not
/// idempotent: a repeated create answered `EEXIST` (or append answered `E2BIG`) means the
/// first was done; a block whose data keeps not matching its layout (an append done twice)
/// is deleted and built again.
#[derive(Debug)]
pub struct LogClient {
    config: LogClientConfig,
    wanted: Vec<String>,
    phase: Phase,
    known: TocCache,
    toc: Option<Arc<LogToc>>,
    /// The TOC name used for each wanted entry (`None`: missing).
    resolved: Vec<Option<String>>,
    missing: Vec<String>,
    blocks: Vec<Block>,
    steps: Vec<Step>,
    /// Blocks to build again (their data did not match).
    dirty: Vec<usize>,
    values: Vec<Option<LogValue>>,
    partial: Partial,
    latest: Option<Telemetry>,
    /// Last raw 24-bit timestamp and the unwrapped high part.
    last_ts: Option<u32>,
    ts_high: u64,
    stats: LogClientStats,
}

const TS_WRAP: u64 = 1 << 24;

impl LogClient {
    /// A client for `wanted` variables (`group.name`, or `a|b` for "`a`, else `b`"; see
    /// [`super::TELEMETRY_VARIABLES`]) logged every `period_ms`, with the default
    /// [`LogClientConfig`].
    pub fn new(wanted: &[&str], period_ms: u16) -> Self {
        Self::with_config(wanted, LogClientConfig::new(period_ms))
    }

    /// A client with an explicit configuration.
    pub fn with_config(wanted: &[&str], config: LogClientConfig) -> Self {
        let config = LogClientConfig {
            period_ms: config.period_ms.max(1),
            max_attempts: config.max_attempts.max(1),
            toc_window: config.toc_window.max(1),
            ..config
        };
        Self {
            config,
            wanted: wanted.iter().map(|s| (*s).to_owned()).collect(),
            phase: Phase::Info { sent: None },
            known: TocCache::new(),
            toc: None,
            resolved: Vec::new(),
            missing: Vec::new(),
            blocks: Vec::new(),
            steps: Vec::new(),
            dirty: Vec::new(),
            values: vec![None; wanted.len()],
            partial: Partial::default(),
            latest: None,
            last_ts: None,
            ts_high: 0,
            stats: LogClientStats::default(),
        }
    }

    /// Uses the TOCs in `cache`: a drone announcing one of their CRCs (and its count) is not
    /// downloaded from.
    pub fn with_toc_cache(mut self, cache: &TocCache) -> Self {
        self.known = cache.clone();
        self
    }

    /// The configuration.
    pub fn config(&self) -> &LogClientConfig {
        &self.config
    }

    /// Where the client is.
    pub fn state(&self) -> LogClientState {
        match &self.phase {
            Phase::Info { .. } => LogClientState::TocInfo,
            Phase::Toc {
                received, count, ..
            } => LogClientState::DownloadingToc {
                received: *received,
                count: *count,
            },
            Phase::Setup { step, .. } => LogClientState::Creating {
                done: *step,
                total: self.steps.len(),
            },
            Phase::Streaming { .. } => LogClientState::Streaming,
            Phase::Failed(e) => LogClientState::Failed(e.clone()),
        }
    }

    /// The latest telemetry, once a log data packet arrived.
    pub fn latest(&self) -> Option<&Telemetry> {
        self.latest.as_ref()
    }

    /// The latest value of a wanted variable, by the name it was asked for or the TOC name
    /// it resolved to.
    pub fn value(&self, name: &str) -> Option<LogValue> {
        let i = self
            .wanted
            .iter()
            .zip(&self.resolved)
            .position(|(w, r)| w == name || r.as_deref() == Some(name))?;
        self.values.get(i).copied().flatten()
    }

    /// The wanted variables the drone's TOC lacks (as asked for), once the TOC is known.
    pub fn missing(&self) -> &[String] {
        &self.missing
    }

    /// The drone's TOC, once downloaded (or found in the cache): put it in a [`TocCache`] for
    /// the next connection.
    pub fn toc(&self) -> Option<&Arc<LogToc>> {
        self.toc.as_ref()
    }

    /// Number of log blocks planned (0 before the TOC is known).
    pub fn block_count(&self) -> usize {
        self.blocks.len()
    }

    /// Counters.
    pub fn stats(&self) -> LogClientStats {
        self.stats
    }

    /// Starts over from the TOC info (keeping the TOCs seen as a cache).
    pub fn restart(&mut self) {
        self.phase = Phase::Info { sent: None };
        // A rebooted drone's clock starts again.
        self.last_ts = None;
        self.ts_high = 0;
        self.dirty.clear();
        for b in &mut self.blocks {
            b.started = false;
        }
    }

    /// When the client next wants to be polled [µs] even without a downlink packet: the
    /// earliest retry deadline (or stall check). `None` when failed.
    pub fn next_deadline_us(&self) -> Option<u64> {
        let t = self.config.reply_timeout_us;
        match &self.phase {
            Phase::Info { sent } | Phase::Setup { sent, .. } => {
                Some(sent.map_or(0, |s| s.at_us.saturating_add(t)))
            }
            Phase::Toc {
                in_flight,
                next_id,
                count,
                ..
            } => {
                if in_flight.len() < self.config.toc_window && next_id < count {
                    return Some(0);
                }
                in_flight
                    .iter()
                    .map(|(_, s)| s.at_us.saturating_add(t))
                    .min()
            }
            Phase::Streaming { last_data_us } => self
                .config
                .stall_timeout_us
                .map(|s| last_data_us.saturating_add(s)),
            Phase::Failed(_) => None,
        }
    }

    /// The next packet to send at `now_us`, if any: a request, or a repeat of one whose reply
    /// did not come in time. Every packet returned is taken as sent.
    pub fn poll_uplink(&mut self, now_us: u64) -> Option<RawPacket> {
        let timeout = self.config.reply_timeout_us;
        let max = self.config.max_attempts;
        let expired = |s: &Sent| now_us.saturating_sub(s.at_us) >= timeout;
        match &mut self.phase {
            Phase::Failed(_) => None,
            Phase::Info { sent } => {
                if let Some(s) = sent {
                    if !expired(s) {
                        return None;
                    }
                    if s.attempts >= max {
                        let attempts = s.attempts;
                        return self.fail(LogClientError::NoReply {
                            request: "TOC info",
                            attempts,
                        });
                    }
                    self.stats.retries += 1;
                }
                let attempts = sent.map_or(0, |s| s.attempts) + 1;
                *sent = Some(Sent {
                    at_us: now_us,
                    attempts,
                });
                Some(Uplink::LogToc(TocRequest::GetInfo).encode())
            }
            Phase::Toc {
                in_flight,
                next_id,
                count,
                ..
            } => {
                if let Some((id, s)) = in_flight.iter_mut().find(|(_, s)| expired(s)) {
                    if s.attempts >= max {
                        let attempts = s.attempts;
                        return self.fail(LogClientError::NoReply {
                            request: "TOC item",
                            attempts,
                        });
                    }
                    s.attempts += 1;
                    s.at_us = now_us;
                    self.stats.retries += 1;
                    return Some(Uplink::LogToc(TocRequest::GetItem { id: *id }).encode());
                }
                if in_flight.len() < self.config.toc_window && *next_id < *count {
                    let id = *next_id;
                    *next_id += 1;
                    in_flight.push((
                        id,
                        Sent {
                            at_us: now_us,
                            attempts: 1,
                        },
                    ));
                    return Some(Uplink::LogToc(TocRequest::GetItem { id }).encode());
                }
                None
            }
            Phase::Setup {
                step, delete, sent, ..
            } => {
                let attempts = match sent {
                    Some(s) if !expired(s) => return None,
                    Some(s) if s.attempts >= max => {
                        let attempts = s.attempts;
                        return self.fail(LogClientError::NoReply {
                            request: "block command",
                            attempts,
                        });
                    }
                    Some(s) => {
                        self.stats.retries += 1;
                        s.attempts + 1
                    }
                    None => 1,
                };
                *sent = Some(Sent {
                    at_us: now_us,
                    attempts,
                });
                let (step, delete) = (*step, *delete);
                let command = match delete {
                    Some(b) => LogControl::DeleteBlock {
                        block_id: self.blocks.get(b).map_or(0, |b| b.id),
                    },
                    None => self.command(step)?,
                };
                Some(Uplink::LogControl(command).encode())
            }
            Phase::Streaming { last_data_us } => {
                if let Some(stall) = self.config.stall_timeout_us
                    && now_us.saturating_sub(*last_data_us) >= stall
                {
                    self.stats.restarts += 1;
                    self.restart();
                    return self.poll_uplink(now_us);
                }
                None
            }
        }
    }

    fn fail(&mut self, e: LogClientError) -> Option<RawPacket> {
        self.phase = Phase::Failed(e);
        None
    }

    /// The command of set-up step `i`.
    fn command(&self, i: usize) -> Option<LogControl> {
        let vars = |b: usize, from: usize, to: usize| -> Option<_> {
            let block = self.blocks.get(b)?;
            let mut v = BoundedVec::<LogVariable, LOG_MAX_VARS_PER_PACKET>::new();
            for var in block.vars.get(from..to)? {
                v.push(LogVariable::new(var.toc_id, var.fetch)).ok()?;
            }
            Some((block.id, v))
        };
        Some(match *self.steps.get(i)? {
            Step::Reset => LogControl::Reset,
            Step::Create(b, from, to) => {
                let (block_id, variables) = vars(b, from, to)?;
                LogControl::CreateBlock {
                    block_id,
                    variables,
                }
            }
            Step::Append(b, from, to) => {
                let (block_id, variables) = vars(b, from, to)?;
                LogControl::AppendBlock {
                    block_id,
                    variables,
                }
            }
            Step::Start(b) => LogControl::StartBlockMs {
                block_id: self.blocks.get(b)?.id,
                period_ms: self.config.period_ms,
            },
        })
    }

    /// A packet the drone sent, received at `now_us`. Packets of other ports are ignored;
    /// malformed or unexpected ones are counted ([`LogClient::stats`]) and change nothing.
    pub fn on_downlink(&mut self, packet: &RawPacket, now_us: u64) {
        match packet.header() {
            Ok(h) if h.port == Port::Log => {}
            Ok(_) => {
                self.stats.ignored += 1;
                return;
            }
            Err(_) => {
                self.stats.malformed += 1;
                return;
            }
        }
        match Downlink::decode(packet) {
            Ok(Downlink::LogToc(r)) => self.on_toc(r),
            Ok(Downlink::LogControl(r)) => self.on_control(r, now_us),
            Ok(Downlink::LogData(d)) => self.on_data(&d, now_us),
            Ok(_) => self.stats.unexpected += 1,
            Err(_) => self.stats.malformed += 1,
        }
    }

    fn on_toc(&mut self, reply: LogTocReply) {
        match (&mut self.phase, reply) {
            (
                Phase::Info { sent: Some(_) },
                LogTocReply::Info {
                    count,
                    crc,
                    max_blocks,
                    max_ops,
                },
            ) => {
                if let Some(toc) = self
                    .known
                    .get(crc)
                    .filter(|t| t.len() == usize::from(count))
                {
                    self.stats.toc_cache_hits += 1;
                    let toc = Arc::clone(toc);
                    self.toc_ready(toc, max_blocks, max_ops);
                } else {
                    self.phase = Phase::Toc {
                        crc,
                        count,
                        max_blocks,
                        max_ops,
                        items: vec![None; usize::from(count)],
                        received: 0,
                        next_id: 0,
                        in_flight: Vec::new(),
                    };
                    if count == 0 {
                        self.finish_toc();
                    }
                }
            }
            (
                Phase::Toc {
                    items,
                    received,
                    in_flight,
                    ..
                },
                LogTocReply::Item { id, entry },
            ) => {
                in_flight.retain(|(i, _)| *i != id);
                match items.get_mut(usize::from(id)) {
                    Some(slot @ None) => {
                        let name = format!(
                            "{}.{}",
                            String::from_utf8_lossy(entry.name().group()),
                            String::from_utf8_lossy(entry.name().name())
                        );
                        *slot = Some(TocVariable {
                            id,
                            name,
                            log_type: entry.log_type(),
                        });
                        *received += 1;
                        if usize::from(*received) == items.len() {
                            self.finish_toc();
                        }
                    }
                    _ => self.stats.unexpected += 1,
                }
            }
            _ => self.stats.unexpected += 1,
        }
    }

    fn finish_toc(&mut self) {
        let Phase::Toc {
            crc,
            max_blocks,
            max_ops,
            items,
            ..
        } = &mut self.phase
        else {
            return;
        };
        let (crc, max_blocks, max_ops) = (*crc, *max_blocks, *max_ops);
        let vars: Vec<TocVariable> = std::mem::take(items).into_iter().flatten().collect();
        let toc = Arc::new(LogToc::new(crc, vars));
        self.known.insert(Arc::clone(&toc));
        self.toc_ready(toc, max_blocks, max_ops);
    }

    /// The TOC is known: resolve the wanted names, plan the blocks, start the set-up.
    fn toc_ready(&mut self, toc: Arc<LogToc>, max_blocks: u8, max_ops: u8) {
        self.resolved.clear();
        self.missing.clear();
        let mut found = Vec::new();
        for (i, spec) in self.wanted.iter().enumerate() {
            let hit = spec.split('|').find_map(|n| toc.find(n.trim()));
            match hit {
                Some(v) => {
                    self.resolved.push(Some(v.name.clone()));
                    let fetch = match (self.config.float_fetch, v.log_type) {
                        (FloatFetch::Fp16, LogType::F32) => LogType::Fp16,
                        (_, t) => t,
                    };
                    found.push(BlockVar {
                        wanted: i,
                        toc_id: v.id,
                        fetch,
                        field: field_of(&v.name),
                    });
                }
                None => {
                    self.resolved.push(None);
                    self.missing.push(spec.clone());
                }
            }
        }
        self.toc = Some(toc);
        if found.is_empty() {
            self.phase = Phase::Failed(LogClientError::NothingToLog);
            return;
        }
        self.blocks = pack(&found);
        if self.blocks.len() > usize::from(max_blocks) || found.len() > usize::from(max_ops) {
            self.phase = Phase::Failed(LogClientError::TooBig {
                blocks: self.blocks.len(),
                ops: found.len(),
                max_blocks,
                max_ops,
            });
            return;
        }
        self.steps = vec![Step::Reset];
        for (b, block) in self.blocks.iter().enumerate() {
            let n = block.vars.len();
            for from in (0..n).step_by(LOG_MAX_VARS_PER_PACKET) {
                let to = (from + LOG_MAX_VARS_PER_PACKET).min(n);
                self.steps.push(if from == 0 {
                    Step::Create(b, from, to)
                } else {
                    Step::Append(b, from, to)
                });
            }
            self.steps.push(Step::Start(b));
        }
        self.dirty.clear();
        self.phase = Phase::Setup {
            step: 0,
            until: self.steps.len(),
            delete: None,
            sent: None,
            rebuilds: 0,
        };
    }

    /// The first set-up step of block `b` (its create).
    fn first_step(&self, b: usize) -> usize {
        self.steps
            .iter()
            .position(|s| matches!(s, Step::Create(c, ..) if *c == b))
            .unwrap_or(0)
    }

    /// After a set-up: rebuild the next block whose data did not match, else stream.
    fn setup_done(&mut self, now_us: u64) {
        match self.dirty.pop() {
            Some(b) => {
                if let Some(block) = self.blocks.get_mut(b) {
                    block.started = false;
                }
                let until = self
                    .steps
                    .iter()
                    .position(|s| *s == Step::Start(b))
                    .map_or(self.steps.len(), |i| i + 1);
                self.phase = Phase::Setup {
                    step: self.first_step(b),
                    until,
                    delete: Some(b),
                    sent: None,
                    rebuilds: 0,
                };
            }
            None => {
                self.phase = Phase::Streaming {
                    last_data_us: now_us,
                }
            }
        }
    }

    fn on_control(&mut self, r: LogControlReply, now_us: u64) {
        let Phase::Setup {
            step,
            until,
            delete,
            sent: Some(sent),
            rebuilds,
        } = &mut self.phase
        else {
            self.stats.unexpected += 1;
            return;
        };
        let block_id = |b: usize| self.blocks.get(b).map_or(0, |b| b.id);
        let refused = LogClientError::Refused {
            command: r.command,
            block_id: r.block_id,
            errno: r.errno,
        };
        // The delete before a rebuild.
        if let Some(b) = *delete {
            if r.command != 0x02 || r.block_id != block_id(b) {
                self.stats.unexpected += 1;
            } else if r.errno == 0 || r.errno == ENOENT {
                *delete = None;
                self.clear_sent();
            } else {
                self.phase = Phase::Failed(refused);
            }
            return;
        }
        let Some(&current) = self.steps.get(*step) else {
            self.stats.unexpected += 1;
            return;
        };
        let (command, expected_block) = match current {
            Step::Reset => (0x05, None),
            Step::Create(b, ..) => (0x06, Some(b)),
            Step::Append(b, ..) => (0x07, Some(b)),
            Step::Start(b) => (0x08, Some(b)),
        };
        if r.command != command || expected_block.is_some_and(|b| block_id(b) != r.block_id) {
            self.stats.unexpected += 1;
            return;
        }
        let repeated = sent.attempts > 1;
        let advance = match (current, r.errno) {
            (_, 0) => true,
            // A repeat whose first send was done (its reply lost): the block is as asked.
            (Step::Create(..), EEXIST) | (Step::Append(..), E2BIG) if repeated => true,
            // Someone else's block, or ours is gone: build it again.
            (Step::Create(b, ..), EEXIST) | (Step::Start(b), ENOENT) => {
                *rebuilds += 1;
                if *rebuilds > self.config.max_attempts {
                    self.phase = Phase::Failed(refused);
                    return;
                }
                self.stats.retries += 1;
                *delete = Some(b);
                let first = self.first_step(b);
                if let Phase::Setup { step, .. } = &mut self.phase {
                    *step = first;
                }
                self.clear_sent();
                return;
            }
            _ => {
                self.phase = Phase::Failed(refused);
                return;
            }
        };
        if advance {
            if let Step::Start(b) = current
                && let Some(block) = self.blocks.get_mut(b)
            {
                block.started = true;
                block.bad_in_a_row = 0;
            }
            *step += 1;
            let done = *step >= *until;
            self.clear_sent();
            if done {
                self.setup_done(now_us);
            }
        }
    }

    fn clear_sent(&mut self) {
        if let Phase::Setup { sent, .. } = &mut self.phase {
            *sent = None;
        }
    }

    fn on_data(&mut self, d: &LogData, now_us: u64) {
        let Some(b) = self
            .blocks
            .iter()
            .position(|b| b.id == d.block_id && b.started)
        else {
            self.stats.unexpected += 1;
            return;
        };
        let mut out = [LogValue::U8(0); LOG_MAX_VALUE_BYTES];
        let Some(block) = self.blocks.get_mut(b) else {
            return;
        };
        if LogValue::decode_block(&block.types, &d.values, &mut out).is_err() {
            self.stats.malformed += 1;
            // Several in a row: the drone's block is not what we asked (a repeated append
            // that was done twice): build it again.
            block.bad_in_a_row = block.bad_in_a_row.saturating_add(1);
            if block.bad_in_a_row >= BAD_DATA_REBUILD {
                block.started = false;
                if !self.dirty.contains(&b) {
                    self.dirty.push(b);
                }
                if matches!(self.phase, Phase::Streaming { .. }) {
                    self.setup_done(now_us);
                }
            }
            return;
        }
        block.bad_in_a_row = 0;
        let Some(block) = self.blocks.get(b) else {
            return;
        };
        for (var, value) in block.vars.iter().zip(out.iter()) {
            if let Some(slot) = self.values.get_mut(var.wanted) {
                *slot = Some(*value);
            }
            if let Some(f) = var.field {
                self.partial.set(f, value);
            }
        }
        // Unwrap the 24-bit timestamp (the drone sends in time order).
        let raw = d.timestamp_ms & 0x00FF_FFFF;
        if let Some(last) = self.last_ts
            && raw < last
            && u64::from(last - raw) > TS_WRAP / 2
        {
            self.ts_high += TS_WRAP;
        }
        self.last_ts = Some(raw);
        let ts = self.ts_high + u64::from(raw);
        self.latest = Some(self.partial.build(ts));
        self.stats.data_packets += 1;
        if let Phase::Streaming { last_data_us } = &mut self.phase {
            *last_data_us = now_us;
        }
    }
}

/// Packs variables into blocks of at most 26 value bytes: first fit, in the order asked for,
/// with the components of a vector (same [`Field::group_key`]) kept in one block.
fn pack(vars: &[BlockVar]) -> Vec<Block> {
    // Units: a vector's components, else single variables, in order of first appearance.
    let mut units: Vec<Vec<BlockVar>> = Vec::new();
    let mut unit_of_key: HashMap<u8, usize> = HashMap::new();
    for v in vars {
        match v.field.and_then(Field::group_key) {
            Some(k) => match unit_of_key.get(&k) {
                Some(&u) => {
                    if let Some(unit) = units.get_mut(u) {
                        unit.push(*v);
                    }
                }
                None => {
                    unit_of_key.insert(k, units.len());
                    units.push(vec![*v]);
                }
            },
            None => units.push(vec![*v]),
        }
    }
    // A unit too large for one block (not one of ours) is split into single variables.
    let units: Vec<Vec<BlockVar>> = units
        .into_iter()
        .flat_map(|u| {
            if bytes(&u) > LOG_MAX_VALUE_BYTES {
                u.into_iter().map(|v| vec![v]).collect()
            } else {
                vec![u]
            }
        })
        .collect();
    let mut blocks: Vec<Block> = Vec::new();
    for unit in units {
        let size = bytes(&unit);
        let i = match blocks
            .iter()
            .position(|b| bytes(&b.vars) + size <= LOG_MAX_VALUE_BYTES)
        {
            Some(i) => i,
            None => {
                blocks.push(Block {
                    id: blocks.len() as u8,
                    vars: Vec::new(),
                    types: Vec::new(),
                    started: false,
                    bad_in_a_row: 0,
                });
                blocks.len() - 1
            }
        };
        if let Some(b) = blocks.get_mut(i) {
            b.types.extend(unit.iter().map(|v| v.fetch));
            b.vars.extend(unit);
        }
    }
    blocks
}

fn bytes(vars: &[BlockVar]) -> usize {
    vars.iter().map(|v| v.fetch.size()).sum()
}
