//! Motion-capture inputs: rigid-body poses from OptiTrack NatNet, the Vicon Tracker UDP object
//! stream or a recorded file, mapped to drone ids.
//!
//! - [`MocapUri`] names a source (`natnet://HOST`, `vicon-udp://:PORT`, `replay:FILE`, `sim`;
//!   grammar and options in [`uri`]),
//! - [`start`] binds its sockets (or reads its file) and spawns a tokio task that parses
//!   datagrams, maps body names to drone ids with a [`BodyMap`] and publishes each frame,
//! - the returned [`MocapHandle`] gives the newest [`MappedFrame`], waits for the next one and
//!   reports [`MocapStats`] (rate, dropouts, malformed datagrams, unknown bodies, errors); it
//!   stops the task when dropped.
//!
//! The parsers are pure functions ([`natnet::parse_frame`], [`natnet::parse_modeldef`],
//! [`natnet::parse_server_info`], [`vicon::parse_packet`], [`replay::parse_replay`]) that return
//! errors on short or inconsistent input, never panic.
//!
//! Frames and units: positions in metres, world frame with z up (for NatNet, set Motive's
//! streaming up axis to Z; no axis conversion is applied), quaternions in `x, y, z, w` order
//! (Hamilton, body to world), angles in radians.

pub mod natnet;
mod reader;
pub mod replay;
pub mod stats;
pub mod uri;
pub mod vicon;

use std::collections::{BTreeMap, HashMap};
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use tokio::net::UdpSocket;
use tokio::sync::watch;

pub use natnet::NatNetVersion;
pub use stats::{MocapStats, StatsTracker};
pub use uri::{MocapUri, MocapUriError, NatNetConfig, ReplayConfig, ViconConfig};

/// One rigid body in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MocapBody {
    /// The name the motion-capture system gives it.
    pub name: String,
    /// Position [m], world frame (z up).
    pub position_m: [f32; 3],
    /// Orientation, unit quaternion `[x, y, z, w]` (body to world); `None` when the source
    /// gives none or an unusable one (not finite, or far from unit length).
    pub quat_xyzw: Option<[f32; 4]>,
    /// The source tracked the body in this frame (and its position is finite).
    pub tracked: bool,
}

impl MocapBody {
    /// A body, normalising the quaternion: one that is not finite or whose norm is outside
    /// 0.5..2 becomes `None`; a non-finite position clears `tracked`.
    pub fn new(
        name: String,
        position_m: [f32; 3],
        quat_xyzw: Option<[f32; 4]>,
        tracked: bool,
    ) -> Self {
        let quat_xyzw = quat_xyzw.and_then(|q| {
            let norm = q.iter().map(|v| v * v).sum::<f32>().sqrt();
            (norm.is_finite() && (0.5..2.0).contains(&norm)).then(|| q.map(|v| v / norm))
        });
        let tracked = tracked && position_m.iter().all(|v| v.is_finite());
        Self {
            name,
            position_m,
            quat_xyzw,
            tracked,
        }
    }
}

/// One frame from a source, bodies named.
#[derive(Debug, Clone, PartialEq)]
pub struct MocapFrame {
    /// The source's frame number (replay: the count of frames played).
    pub seq: u64,
    /// When the datagram was received (replay: when the frame was played).
    pub received_at: Instant,
    /// The bodies in the frame.
    pub bodies: Vec<MocapBody>,
}

/// A frame with its bodies keyed by drone id.
#[derive(Debug, Clone, PartialEq)]
pub struct MappedFrame {
    /// The source's frame number.
    pub seq: u64,
    /// When the frame was received.
    pub received_at: Instant,
    /// The bodies that map to a drone, by drone id. If two bodies map to the same id, the first
    /// in the frame is kept here and the other goes to `unmapped`.
    pub drones: BTreeMap<u32, MocapBody>,
    /// The bodies that map to no drone (or lost a duplicate id).
    pub unmapped: Vec<MocapBody>,
}

impl MappedFrame {
    /// The body of drone `id`.
    pub fn drone(&self, id: u32) -> Option<&MocapBody> {
        self.drones.get(&id)
    }
}

/// Maps body names to drone ids.
///
/// An explicit entry wins; otherwise (unless turned off) a name that ends in decimal digits
/// maps to their value: `cf3` → 3, `crazyflie12` → 12, `cf07` → 7. Other names map to nothing.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BodyMap {
    explicit: HashMap<String, u32>,
    trailing_digits: bool,
}

impl Default for BodyMap {
    fn default() -> Self {
        Self::new()
    }
}

impl BodyMap {
    /// The default rule only.
    pub fn new() -> Self {
        Self {
            explicit: HashMap::new(),
            trailing_digits: true,
        }
    }

    /// The default rule, with these entries taking precedence.
    pub fn with_explicit(explicit: HashMap<String, u32>) -> Self {
        Self {
            explicit,
            trailing_digits: true,
        }
    }

    /// Adds or replaces an explicit entry.
    pub fn insert(&mut self, name: impl Into<String>, drone_id: u32) -> &mut Self {
        self.explicit.insert(name.into(), drone_id);
        self
    }

    /// Turns the trailing-digits rule on or off (on by default).
    pub fn set_trailing_digits(&mut self, on: bool) -> &mut Self {
        self.trailing_digits = on;
        self
    }

    /// The drone id for a body name (names are compared exactly).
    pub fn drone_id(&self, name: &str) -> Option<u32> {
        if let Some(&id) = self.explicit.get(name) {
            return Some(id);
        }
        if self.trailing_digits {
            trailing_number(name)
        } else {
            None
        }
    }

    /// Splits a frame into bodies with and without a drone id.
    pub fn map_frame(&self, frame: MocapFrame) -> MappedFrame {
        let mut drones = BTreeMap::new();
        let mut unmapped = Vec::new();
        for body in frame.bodies {
            match self.drone_id(&body.name) {
                Some(id) if !drones.contains_key(&id) => {
                    drones.insert(id, body);
                }
                _ => unmapped.push(body),
            }
        }
        MappedFrame {
            seq: frame.seq,
            received_at: frame.received_at,
            drones,
            unmapped,
        }
    }
}

/// The value of the decimal digits a name ends in (`cf12` → 12); `None` without trailing digits
/// or when they overflow `u32`.
pub fn trailing_number(name: &str) -> Option<u32> {
    let digits = name.len() - name.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    if digits == 0 {
        return None;
    }
    name[name.len() - digits..].parse().ok()
}

/// A datagram or file content that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MocapParseError {
    /// The input ends too early.
    #[error("truncated: {what} at byte {offset} needs {needed} bytes, {available} left")]
    Truncated {
        /// What was being read.
        what: &'static str,
        /// Where [bytes from the start of the message or section].
        offset: usize,
        /// Bytes needed.
        needed: usize,
        /// Bytes left.
        available: usize,
    },
    /// A count or size that is negative or larger than the rest of the input allows.
    #[error("bad {what} {value} at byte {offset}")]
    BadCount {
        /// What was being read.
        what: &'static str,
        /// Where.
        offset: usize,
        /// The value read.
        value: i64,
    },
    /// A string without its NUL terminator.
    #[error("{what} at byte {offset} has no terminating NUL")]
    Unterminated {
        /// What was being read.
        what: &'static str,
        /// Where it starts.
        offset: usize,
    },
    /// Another message than the parser reads.
    #[error("expected NatNet message id {expected}, got {got}")]
    UnexpectedMessage {
        /// The id the parser reads.
        expected: u16,
        /// The id in the header.
        got: u16,
    },
    /// A NatNet version whose layout is not parsed.
    #[error("NatNet {0} is not supported (3.0 or later is)")]
    UnsupportedVersion(NatNetVersion),
}

/// Why a source could not start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum MocapError {
    /// A socket or file operation failed.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The NatNet host has no IPv4 address.
    #[error("NatNet host {0:?} resolves to no IPv4 address")]
    Resolve(String),
    /// The replay file does not parse (line 0: the file as a whole).
    #[error("replay file {}: line {line}: {message}", path.display())]
    Replay {
        /// The file.
        path: PathBuf,
        /// The line number, from 1 (0: the whole file).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Settings that cannot work together.
    #[error("{0}")]
    Config(String),
    /// `sim` has no source to start: the runtime takes poses from the simulator.
    #[error("`sim` motion capture comes from the simulator: there is no source to start")]
    Sim,
    /// The source's task has ended (a replay without `loop=1` reached its end).
    #[error("the motion-capture source has ended")]
    Ended,
}

impl MocapError {
    fn io(context: impl Into<String>, source: std::io::Error) -> Self {
        Self::Io {
            context: context.into(),
            source,
        }
    }
}

/// A pause after a socket error, so that a persistent error does not spin the task.
const ERROR_BACKOFF: Duration = Duration::from_millis(50);

/// What a source task publishes through: the frame channel, the stats and the body map.
pub(crate) struct Publisher {
    tx: watch::Sender<Option<Arc<MappedFrame>>>,
    stats: Arc<Mutex<StatsTracker>>,
    map: BodyMap,
}

fn lock(stats: &Mutex<StatsTracker>) -> MutexGuard<'_, StatsTracker> {
    // The tracker has no invariant a panic elsewhere could break: keep using it.
    stats.lock().unwrap_or_else(|e| e.into_inner())
}

impl Publisher {
    fn publish(&self, frame: MocapFrame) {
        let mapped = self.map.map_frame(frame);
        {
            let mut stats = lock(&self.stats);
            stats.on_frame(mapped.seq, mapped.received_at);
            for body in &mapped.unmapped {
                if self.map.drone_id(&body.name).is_none()
                    && !body.name.starts_with(natnet::UNNAMED_PREFIX)
                {
                    stats.on_unknown_name(&body.name);
                }
            }
        }
        self.tx.send_replace(Some(Arc::new(mapped)));
    }

    fn malformed(&self) {
        lock(&self.stats).on_malformed();
    }

    async fn socket_error(&self, message: String) {
        lock(&self.stats).on_socket_error(message);
        tokio::time::sleep(ERROR_BACKOFF).await;
    }

    fn set_error(&self, message: String) {
        lock(&self.stats).set_error(message);
    }
}

/// A running source. Dropping it stops the task.
#[derive(Debug)]
pub struct MocapHandle {
    rx: watch::Receiver<Option<Arc<MappedFrame>>>,
    stats: Arc<Mutex<StatsTracker>>,
    task: tokio::task::JoinHandle<()>,
    local_data_addr: Option<SocketAddr>,
}

impl MocapHandle {
    /// The newest frame, if any has arrived.
    pub fn latest(&self) -> Option<Arc<MappedFrame>> {
        self.rx.borrow().clone()
    }

    /// Waits for a frame newer than the last one this handle returned from `next_frame` (the
    /// newest frame already waiting, if `next_frame` has not seen it). Intermediate frames are
    /// skipped when the caller is slower than the source. Errors with [`MocapError::Ended`]
    /// when the source has stopped.
    pub async fn next_frame(&mut self) -> Result<Arc<MappedFrame>, MocapError> {
        // A frame not yet seen (also after the source ended: the last frame is handed out).
        let mut unseen = self.rx.borrow_and_update().has_changed();
        loop {
            if unseen && let Some(frame) = self.rx.borrow_and_update().as_ref() {
                return Ok(Arc::clone(frame));
            }
            // `changed` marks the new value seen when it returns.
            self.rx.changed().await.map_err(|_| MocapError::Ended)?;
            unseen = true;
        }
    }

    /// A receiver of the newest frame, for more consumers.
    pub fn subscribe(&self) -> watch::Receiver<Option<Arc<MappedFrame>>> {
        self.rx.clone()
    }

    /// The source's health now.
    pub fn stats(&self) -> MocapStats {
        lock(&self.stats).snapshot(Instant::now())
    }

    /// The body names seen that map to no drone.
    pub fn unknown_names(&self) -> Vec<String> {
        lock(&self.stats).unknown_names()
    }

    /// The local address frames arrive on (NatNet data socket, Vicon socket); `None` for replay.
    pub fn local_data_addr(&self) -> Option<SocketAddr> {
        self.local_data_addr
    }

    /// Whether the source's task has ended.
    pub fn is_finished(&self) -> bool {
        self.task.is_finished()
    }
}

impl Drop for MocapHandle {
    fn drop(&mut self) {
        self.task.abort();
    }
}

/// Starts a source: binds its sockets or reads its file (errors are returned here), then spawns
/// the task that receives and publishes frames. Must be called within a tokio runtime.
pub async fn start(uri: &MocapUri, map: BodyMap) -> Result<MocapHandle, MocapError> {
    let (tx, rx) = watch::channel(None);
    let stats = Arc::new(Mutex::new(StatsTracker::new()));
    let publisher = Publisher {
        tx,
        stats: Arc::clone(&stats),
        map,
    };
    let (task, local_data_addr) = match uri {
        MocapUri::NatNet(config) => {
            let sockets = natnet::bind(config).await?;
            let addr = sockets.data_addr();
            let task = tokio::spawn(natnet::run(sockets, config.clone(), publisher));
            (task, addr)
        }
        MocapUri::ViconUdp(config) => {
            let socket = vicon::bind(config).await?;
            let addr = socket.local_addr().ok();
            (tokio::spawn(vicon::run(socket, publisher)), addr)
        }
        MocapUri::Replay(config) => {
            let records = replay::load(&config.path).await?;
            (
                tokio::spawn(replay::run(records, config.clone(), publisher)),
                None,
            )
        }
        MocapUri::Sim => return Err(MocapError::Sim),
    };
    Ok(MocapHandle {
        rx,
        stats,
        task,
        local_data_addr,
    })
}

/// A UDP socket on `port` (any local address, address reuse on so that other clients on this
/// host can listen too) that has joined `group` on the interface `local` (default: any).
fn bind_multicast(
    group: Ipv4Addr,
    port: u16,
    local: Option<IpAddr>,
) -> Result<UdpSocket, MocapError> {
    use socket2::{Domain, Protocol, Socket, Type};
    let interface = match local {
        None => Ipv4Addr::UNSPECIFIED,
        Some(IpAddr::V4(ip)) => ip,
        Some(IpAddr::V6(ip)) => {
            return Err(MocapError::Config(format!(
                "multicast needs an IPv4 local address, not {ip}"
            )));
        }
    };
    let context = format!("join multicast group {group} on port {port}");
    let socket = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))
        .map_err(|e| MocapError::io(context.clone(), e))?;
    socket
        .set_reuse_address(true)
        .and_then(|()| socket.bind(&SocketAddr::from((Ipv4Addr::UNSPECIFIED, port)).into()))
        .and_then(|()| socket.join_multicast_v4(&group, &interface))
        .and_then(|()| socket.set_nonblocking(true))
        .map_err(|e| MocapError::io(context.clone(), e))?;
    UdpSocket::from_std(socket.into()).map_err(|e| MocapError::io(context, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trailing_digits_rule() {
        assert_eq!(trailing_number("cf3"), Some(3));
        assert_eq!(trailing_number("crazyflie12"), Some(12));
        assert_eq!(trailing_number("cf07"), Some(7));
        assert_eq!(trailing_number("42"), Some(42));
        assert_eq!(trailing_number("wand"), None);
        assert_eq!(trailing_number("cf3a"), None);
        assert_eq!(trailing_number(""), None);
        assert_eq!(trailing_number("cf99999999999"), None);
        assert_eq!(trailing_number("ünï5"), Some(5));
    }

    #[test]
    fn explicit_map_overrides_the_rule() {
        let mut map = BodyMap::with_explicit(HashMap::from([("cf3".to_string(), 30)]));
        map.insert("wand", 99);
        assert_eq!(map.drone_id("cf3"), Some(30));
        assert_eq!(map.drone_id("cf4"), Some(4));
        assert_eq!(map.drone_id("wand"), Some(99));
        assert_eq!(map.drone_id("table"), None);
        map.set_trailing_digits(false);
        assert_eq!(map.drone_id("cf4"), None);
        assert_eq!(map.drone_id("cf3"), Some(30));
    }

    #[test]
    fn map_frame_splits_and_keeps_first_duplicate() {
        let body = |name: &str, x| MocapBody::new(name.into(), [x, 0.0, 0.0], None, true);
        let frame = MocapFrame {
            seq: 9,
            received_at: Instant::now(),
            bodies: vec![
                body("cf1", 1.0),
                body("table", 2.0),
                body("crazyflie1", 3.0),
            ],
        };
        let mapped = BodyMap::new().map_frame(frame);
        assert_eq!(mapped.seq, 9);
        assert_eq!(mapped.drones.len(), 1);
        assert_eq!(mapped.drone(1).map(|b| b.position_m[0]), Some(1.0));
        let names: Vec<&str> = mapped.unmapped.iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names, ["table", "crazyflie1"]);
    }

    #[test]
    fn body_quaternion_is_normalised_or_dropped() {
        let b = MocapBody::new("a".into(), [0.0; 3], Some([0.0, 0.0, 0.0, 1.1]), true);
        assert_eq!(b.quat_xyzw, Some([0.0, 0.0, 0.0, 1.0]));
        let b = MocapBody::new("a".into(), [0.0; 3], Some([0.0; 4]), true);
        assert_eq!(b.quat_xyzw, None);
        let b = MocapBody::new("a".into(), [f32::NAN, 0.0, 0.0], Some([f32::NAN; 4]), true);
        assert_eq!(b.quat_xyzw, None);
        assert!(!b.tracked);
    }

    #[test]
    fn parsers_never_panic_on_random_bytes() {
        // xorshift64*: deterministic and dependency-free.
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            state.wrapping_mul(0x2545_F491_4F6C_DD1D)
        };
        let versions = [
            NatNetVersion::V3_0,
            NatNetVersion::V4_0,
            NatNetVersion::V4_1,
            NatNetVersion::new(4, 2),
        ];
        for i in 0..20_000 {
            let len = (next() % 300) as usize;
            let mut bytes: Vec<u8> = (0..len).map(|_| next() as u8).collect();
            // Make some look like real messages so parsing gets past the header.
            if bytes.len() >= 4 && i % 2 == 0 {
                let id = [
                    natnet::NAT_FRAMEOFDATA,
                    natnet::NAT_MODELDEF,
                    natnet::NAT_SERVERINFO,
                ][i % 3];
                bytes[..2].copy_from_slice(&id.to_le_bytes());
                bytes[2..4].copy_from_slice(&((len - 4) as u16).to_le_bytes());
            }
            // Small counts, so that nested loops run.
            if i % 4 == 0 && bytes.len() > 4 {
                for chunk in bytes[4..].chunks_mut(4) {
                    if next() % 2 == 0 {
                        chunk.fill(0);
                        chunk[0] = (next() % 4) as u8;
                    }
                }
            }
            let v = versions[i % versions.len()];
            let _ = natnet::parse_frame(&bytes, v);
            let _ = natnet::parse_modeldef(&bytes, v);
            let _ = natnet::parse_server_info(&bytes);
            let _ = vicon::parse_packet(&bytes);
            let _ = replay::parse_line(&String::from_utf8_lossy(&bytes));
        }
    }
}
