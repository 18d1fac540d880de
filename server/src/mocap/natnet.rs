//! OptiTrack NatNet over UDP (the vendor's published protocol description): the datagram parsers and the client task.
//!
//! Implemented from the documented byte layout (little-endian; a 4-byte header `u16 messageId,
//! u16 nBytes`, then `nBytes` of payload). NatNet 3.x and 4.x are supported; from 4.1 on each
//! frame section and each model-definition dataset carries its size in bytes, which is used to
//! skip what is not parsed.
//!
//! The client:
//! 1. sends `NAT_CONNECT` to the command port and waits for `NAT_SERVERINFO`, which gives the
//!    NatNet version (unless the URI forces one with `version=`); it retries every
//!    [`RETRY_INTERVAL`],
//! 2. once the version is known, sends `NAT_REQUEST_MODELDEF` and maps rigid-body ids to names
//!    from `NAT_MODELDEF`; the request is repeated (at most once per [`RETRY_INTERVAL`]) while
//!    no model definition has arrived or a frame names a rigid-body id it does not list,
//! 3. takes `NAT_FRAMEOFDATA` from the data socket (multicast or unicast) and from the command
//!    socket (a unicast server may answer there).
//!
//! Frames that arrive before the version is known are dropped (they cannot be parsed). A rigid
//! body whose id has no name yet is reported as `<natnet id N>`, a name that the default
//! [`BodyMap`](super::BodyMap) rule never maps (it does not end in a digit).
//!
//! Positions are in metres in Motive's streaming frame: set Motive's "Up axis" to Z so that
//! world z is up (Motive's default is Y-up; no axis conversion is done here).

use std::collections::HashMap;
use std::fmt;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::str::FromStr;
use std::time::{Duration, Instant};

use tokio::net::UdpSocket;

use super::reader::Reader;
use super::{MocapBody, MocapError, MocapFrame, MocapParseError, NatNetConfig, Publisher};

/// The default command port (requests and responses).
pub const DEFAULT_COMMAND_PORT: u16 = 1510;
/// The default data port (frames).
pub const DEFAULT_DATA_PORT: u16 = 1511;
/// Motive's default multicast group for frames.
pub const DEFAULT_MULTICAST_GROUP: Ipv4Addr = Ipv4Addr::new(239, 255, 42, 99);
/// How often an unanswered `NAT_CONNECT` or model-definition request is repeated.
pub const RETRY_INTERVAL: Duration = Duration::from_millis(500);

/// Message id `NAT_CONNECT` (client → server).
pub const NAT_CONNECT: u16 = 0;
/// Message id `NAT_SERVERINFO` (server → client, the answer to `NAT_CONNECT`).
pub const NAT_SERVERINFO: u16 = 1;
/// Message id `NAT_REQUEST`.
pub const NAT_REQUEST: u16 = 2;
/// Message id `NAT_RESPONSE`.
pub const NAT_RESPONSE: u16 = 3;
/// Message id `NAT_REQUEST_MODELDEF` (client → server).
pub const NAT_REQUEST_MODELDEF: u16 = 4;
/// Message id `NAT_MODELDEF` (server → client).
pub const NAT_MODELDEF: u16 = 5;
/// Message id `NAT_REQUEST_FRAMEOFDATA`.
pub const NAT_REQUEST_FRAMEOFDATA: u16 = 6;
/// Message id `NAT_FRAMEOFDATA` (server → client, one frame).
pub const NAT_FRAMEOFDATA: u16 = 7;
/// Message id `NAT_MESSAGESTRING`.
pub const NAT_MESSAGESTRING: u16 = 8;
/// Message id `NAT_DISCONNECT`.
pub const NAT_DISCONNECT: u16 = 9;
/// Message id `NAT_KEEPALIVE`.
pub const NAT_KEEPALIVE: u16 = 10;
/// Message id `NAT_UNRECOGNIZED_REQUEST`.
pub const NAT_UNRECOGNIZED_REQUEST: u16 = 100;

/// Model-definition dataset type of a marker set.
pub const DATASET_MARKER_SET: i32 = 0;
/// Model-definition dataset type of a rigid body.
pub const DATASET_RIGID_BODY: i32 = 1;
/// Model-definition dataset type of a skeleton.
pub const DATASET_SKELETON: i32 = 2;

/// Bytes per rigid body in a NatNet ≥ 3.0 frame: `i32 id; f32 x,y,z; f32 qx,qy,qz,qw;
/// f32 meanError; i16 params`.
pub const RIGID_BODY_BYTES: usize = 38;

/// A NatNet protocol version (`major.minor`; the build and revision numbers do not change the
/// layout and are ignored).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NatNetVersion {
    /// Major version (3 or 4 are supported).
    pub major: u8,
    /// Minor version.
    pub minor: u8,
}

impl NatNetVersion {
    /// NatNet 3.0.
    pub const V3_0: Self = Self::new(3, 0);
    /// NatNet 4.0.
    pub const V4_0: Self = Self::new(4, 0);
    /// NatNet 4.1: the first version with byte counts in frames and model definitions.
    pub const V4_1: Self = Self::new(4, 1);

    /// The version `major.minor`.
    pub const fn new(major: u8, minor: u8) -> Self {
        Self { major, minor }
    }

    /// Whether this version's layout is parsed here (3.x and later; versions above 4 are
    /// assumed to keep the 4.1 layout).
    pub fn is_supported(self) -> bool {
        self >= Self::V3_0
    }

    /// Whether frame sections and model-definition datasets carry byte counts (≥ 4.1).
    pub fn has_byte_counts(self) -> bool {
        self >= Self::V4_1
    }

    fn check(self) -> Result<(), MocapParseError> {
        if self.is_supported() {
            Ok(())
        } else {
            Err(MocapParseError::UnsupportedVersion(self))
        }
    }
}

impl fmt::Display for NatNetVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.major, self.minor)
    }
}

impl FromStr for NatNetVersion {
    type Err = String;

    /// Parses `4`, `4.1` or `4.1.0.0`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let mut parts = text.split('.');
        let mut number = |name: &str| -> Result<Option<u8>, String> {
            match parts.next() {
                None => Ok(None),
                Some(p) => p
                    .parse::<u8>()
                    .map(Some)
                    .map_err(|_| format!("bad {name} number {p:?} in NatNet version {text:?}")),
            }
        };
        let major = number("major")?.ok_or_else(|| "empty NatNet version".to_string())?;
        let minor = number("minor")?.unwrap_or(0);
        let _ = number("build")?;
        let _ = number("revision")?;
        if parts.next().is_some() {
            return Err(format!("NatNet version {text:?} has more than 4 parts"));
        }
        Ok(Self::new(major, minor))
    }
}

/// A message header: the message id and the payload.
///
/// Bytes after `nBytes` of payload are ignored; a payload shorter than `nBytes` is an error.
pub fn split_message(bytes: &[u8]) -> Result<(u16, &[u8]), MocapParseError> {
    let mut r = Reader::new(bytes);
    let id = r.u16("message id")?;
    let len = r.u16("message length")?;
    let payload = r.take(usize::from(len), "message payload")?;
    Ok((id, payload))
}

fn expect_message(bytes: &[u8], expected: u16) -> Result<&[u8], MocapParseError> {
    let (id, payload) = split_message(bytes)?;
    if id == expected {
        Ok(payload)
    } else {
        Err(MocapParseError::UnexpectedMessage { expected, got: id })
    }
}

/// One rigid body of a NatNet frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NatNetRigidBody {
    /// The streaming id (names come from the model definition).
    pub id: i32,
    /// Position [m], Motive's streaming frame.
    pub position_m: [f32; 3],
    /// Orientation, quaternion in `x, y, z, w` order as sent.
    pub quat_xyzw: [f32; 4],
    /// Mean marker error [m].
    pub mean_error_m: f32,
    /// The `params` bit 0: the body was tracked in this frame.
    pub tracking_valid: bool,
}

/// The part of a `NAT_FRAMEOFDATA` that is parsed: the frame number and the rigid bodies.
#[derive(Debug, Clone, PartialEq)]
pub struct NatNetFrame {
    /// The server's frame number.
    pub frame_number: i32,
    /// The rigid bodies, in the order sent.
    pub rigid_bodies: Vec<NatNetRigidBody>,
}

/// Parses a whole `NAT_FRAMEOFDATA` datagram (header included) of the given NatNet version, up
/// to and including the rigid bodies; the sections after them are not read.
pub fn parse_frame(bytes: &[u8], version: NatNetVersion) -> Result<NatNetFrame, MocapParseError> {
    version.check()?;
    let payload = expect_message(bytes, NAT_FRAMEOFDATA)?;
    let mut r = Reader::new(payload);
    let frame_number = r.i32("frame number")?;
    let sized = version.has_byte_counts();

    // Marker sets: name\0, i32 n, n × 12 bytes.
    let marker_sets = r.count("marker set count", r.remaining())?;
    if sized {
        let size = r.count("marker set byte count", r.remaining())?;
        r.skip(size, "marker sets")?;
    } else {
        for _ in 0..marker_sets {
            r.cstr("marker set name")?;
            let n = r.count("marker count", r.remaining() / 12)?;
            r.skip(n * 12, "marker positions")?;
        }
    }

    // Other (unlabelled) markers: n × 12 bytes.
    let others = r.count("other marker count", r.remaining() / 12)?;
    if sized {
        let size = r.count("other marker byte count", r.remaining())?;
        r.skip(size, "other markers")?;
    } else {
        r.skip(others * 12, "other markers")?;
    }

    // Rigid bodies: 38 bytes each.
    let n = r.count("rigid body count", r.remaining() / RIGID_BODY_BYTES)?;
    let mut bodies_reader = if sized {
        let size = r.count("rigid body byte count", r.remaining())?;
        Reader::new(r.take(size, "rigid bodies")?)
    } else {
        r
    };
    let mut rigid_bodies = Vec::with_capacity(n);
    for _ in 0..n {
        rigid_bodies.push(parse_rigid_body(&mut bodies_reader)?);
    }
    Ok(NatNetFrame {
        frame_number,
        rigid_bodies,
    })
}

fn parse_rigid_body(r: &mut Reader<'_>) -> Result<NatNetRigidBody, MocapParseError> {
    let id = r.i32("rigid body id")?;
    let mut position_m = [0.0; 3];
    for p in &mut position_m {
        *p = r.f32("rigid body position")?;
    }
    let mut quat_xyzw = [0.0; 4];
    for q in &mut quat_xyzw {
        *q = r.f32("rigid body orientation")?;
    }
    let mean_error_m = r.f32("rigid body mean error")?;
    let params = r.i16("rigid body params")?;
    Ok(NatNetRigidBody {
        id,
        position_m,
        quat_xyzw,
        mean_error_m,
        tracking_valid: params & 0x01 != 0,
    })
}

/// A rigid-body description from `NAT_MODELDEF`.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBodyDef {
    /// The name given in Motive.
    pub name: String,
    /// The streaming id that frames carry.
    pub id: i32,
    /// The parent's id (−1: none).
    pub parent_id: i32,
    /// Offset from the parent [m].
    pub offset_m: [f32; 3],
}

/// The rigid bodies of a `NAT_MODELDEF`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelDef {
    /// The rigid-body descriptions (not those inside skeletons).
    pub rigid_bodies: Vec<RigidBodyDef>,
    /// False when parsing stopped early at a dataset type that a version before 4.1 gives no
    /// size for (force plates, devices, cameras: Motive sends them after the rigid bodies); the
    /// rigid bodies before it are complete.
    pub complete: bool,
}

impl ModelDef {
    /// The map from streaming id to name.
    pub fn names(&self) -> HashMap<i32, String> {
        self.rigid_bodies
            .iter()
            .map(|rb| (rb.id, rb.name.clone()))
            .collect()
    }
}

/// Parses a whole `NAT_MODELDEF` datagram (header included).
///
/// Datasets: marker sets (type 0), rigid bodies (type 1) and skeletons (type 2) are parsed for
/// every version; from 4.1 the dataset sizes are used and unknown types are skipped. Before 4.1
/// a rigid-body description is `name\0, i32 id, i32 parentId, f32 offset[3], i32 nMarkers,
/// nMarkers × 12 bytes of offsets, nMarkers × i32 labels`, followed in 4.0 by `nMarkers` marker
/// names (NUL-terminated).
pub fn parse_modeldef(bytes: &[u8], version: NatNetVersion) -> Result<ModelDef, MocapParseError> {
    version.check()?;
    let payload = expect_message(bytes, NAT_MODELDEF)?;
    let mut r = Reader::new(payload);
    let datasets = r.count("dataset count", r.remaining() / 4)?;
    let mut def = ModelDef {
        rigid_bodies: Vec::new(),
        complete: true,
    };
    for _ in 0..datasets {
        let kind = r.i32("dataset type")?;
        if version.has_byte_counts() {
            let size = r.count("dataset byte count", r.remaining())?;
            let mut sub = Reader::new(r.take(size, "dataset")?);
            if kind == DATASET_RIGID_BODY {
                def.rigid_bodies.push(parse_rigid_body_def_head(&mut sub)?);
            }
            continue;
        }
        match kind {
            DATASET_MARKER_SET => {
                r.cstr("marker set name")?;
                let n = r.count("marker set marker count", r.remaining())?;
                for _ in 0..n {
                    r.cstr("marker name")?;
                }
            }
            DATASET_RIGID_BODY => def
                .rigid_bodies
                .push(parse_rigid_body_def(&mut r, version)?),
            DATASET_SKELETON => {
                r.cstr("skeleton name")?;
                r.i32("skeleton id")?;
                let n = r.count("skeleton rigid body count", r.remaining())?;
                for _ in 0..n {
                    parse_rigid_body_def(&mut r, version)?;
                }
            }
            _ => {
                def.complete = false;
                break;
            }
        }
    }
    Ok(def)
}

fn parse_rigid_body_def_head(r: &mut Reader<'_>) -> Result<RigidBodyDef, MocapParseError> {
    let name = r.cstr("rigid body name")?;
    let id = r.i32("rigid body id")?;
    let parent_id = r.i32("rigid body parent id")?;
    let mut offset_m = [0.0; 3];
    for o in &mut offset_m {
        *o = r.f32("rigid body offset")?;
    }
    Ok(RigidBodyDef {
        name,
        id,
        parent_id,
        offset_m,
    })
}

fn parse_rigid_body_def(
    r: &mut Reader<'_>,
    version: NatNetVersion,
) -> Result<RigidBodyDef, MocapParseError> {
    let def = parse_rigid_body_def_head(r)?;
    let markers = r.count("rigid body marker count", r.remaining() / 16)?;
    r.skip(markers * 12, "rigid body marker offsets")?;
    r.skip(markers * 4, "rigid body marker labels")?;
    if version.major >= 4 {
        for _ in 0..markers {
            r.cstr("rigid body marker name")?;
        }
    }
    Ok(def)
}

/// The parsed start of a `NAT_SERVERINFO`.
#[derive(Debug, Clone, PartialEq)]
pub struct ServerInfo {
    /// The application's name (`Motive`).
    pub app_name: String,
    /// The application's version (4 bytes).
    pub app_version: [u8; 4],
    /// The NatNet version that frames and model definitions use.
    pub natnet_version: NatNetVersion,
    /// The server's data port, when sent.
    pub data_port: Option<u16>,
    /// The multicast group, when the server says it streams multicast.
    pub multicast_group: Option<Ipv4Addr>,
}

/// Parses a whole `NAT_SERVERINFO` datagram: `char szName[256]; u8 Version[4];
/// u8 NatNetVersion[4]`, then optionally `u64 HighResClockFrequency; u16 DataPort;
/// bool IsMulticast; u8 MulticastGroupAddress[4]`.
pub fn parse_server_info(bytes: &[u8]) -> Result<ServerInfo, MocapParseError> {
    let payload = expect_message(bytes, NAT_SERVERINFO)?;
    let mut r = Reader::new(payload);
    let name = r.take(256, "server name")?;
    let name_len = name.iter().position(|&b| b == 0).unwrap_or(name.len());
    let app_name = String::from_utf8_lossy(&name[..name_len]).into_owned();
    let mut app_version = [0; 4];
    app_version.copy_from_slice(r.take(4, "application version")?);
    let nn = r.take(4, "NatNet version")?;
    let natnet_version = NatNetVersion::new(nn[0], nn[1]);
    let mut data_port = None;
    let mut multicast_group = None;
    if r.remaining() >= 8 + 2 + 1 + 4 {
        r.skip(8, "clock frequency")?;
        data_port = Some(r.u16("data port")?);
        let multicast = r.u8("multicast flag")? != 0;
        let a = r.take(4, "multicast group")?;
        if multicast {
            multicast_group = Some(Ipv4Addr::new(a[0], a[1], a[2], a[3]));
        }
    }
    Ok(ServerInfo {
        app_name,
        app_version,
        natnet_version,
        data_port,
        multicast_group,
    })
}

/// A request with an empty payload (`NAT_CONNECT`, `NAT_REQUEST_MODELDEF`, `NAT_KEEPALIVE`).
pub fn encode_request(message_id: u16) -> [u8; 4] {
    let id = message_id.to_le_bytes();
    [id[0], id[1], 0, 0]
}

/// How the name of a rigid body without a model-definition entry starts (`<natnet id 3>`).
pub const UNNAMED_PREFIX: &str = "<natnet id ";

/// The name a rigid body without a model-definition entry is reported under. Such names are
/// not counted as unknown bodies (the names are still to come).
pub fn unnamed_body(id: i32) -> String {
    format!("{UNNAMED_PREFIX}{id}>")
}

/// Converts a parsed frame to a [`MocapFrame`], naming bodies from `names`. Returns the frame
/// and whether some id had no name.
pub(crate) fn to_mocap_frame(
    frame: &NatNetFrame,
    names: &HashMap<i32, String>,
    received_at: Instant,
) -> (MocapFrame, bool) {
    let mut missing = false;
    let bodies = frame
        .rigid_bodies
        .iter()
        .map(|rb| {
            let name = names.get(&rb.id).cloned().unwrap_or_else(|| {
                missing = true;
                unnamed_body(rb.id)
            });
            MocapBody::new(name, rb.position_m, Some(rb.quat_xyzw), rb.tracking_valid)
        })
        .collect();
    (
        MocapFrame {
            // Frame numbers are non-negative; a negative one is taken as its bit pattern.
            seq: u64::from(frame.frame_number as u32),
            received_at,
            bodies,
        },
        missing,
    )
}

/// The sockets of a NatNet client, bound before the task starts so that errors reach `start`.
pub(crate) struct NatNetSockets {
    command: UdpSocket,
    data: UdpSocket,
    server: SocketAddr,
}

impl NatNetSockets {
    /// The local address frames are received on.
    pub(crate) fn data_addr(&self) -> Option<SocketAddr> {
        self.data.local_addr().ok()
    }
}

/// Resolves the server and binds the command and data sockets.
pub(crate) async fn bind(config: &NatNetConfig) -> Result<NatNetSockets, MocapError> {
    let server = tokio::net::lookup_host((config.host.as_str(), config.command_port))
        .await
        .map_err(|e| MocapError::io(format!("resolve NatNet host {:?}", config.host), e))?
        .find(|a| a.is_ipv4())
        .ok_or_else(|| MocapError::Resolve(config.host.clone()))?;
    let local_ip = config.local.unwrap_or(IpAddr::V4(Ipv4Addr::UNSPECIFIED));
    let command = UdpSocket::bind((local_ip, 0))
        .await
        .map_err(|e| MocapError::io("bind the NatNet command socket", e))?;
    let data = match config.multicast {
        Some(group) => super::bind_multicast(group, config.data_port, config.local)?,
        None => UdpSocket::bind((local_ip, config.data_port))
            .await
            .map_err(|e| {
                MocapError::io(format!("bind NatNet data port {}", config.data_port), e)
            })?,
    };
    Ok(NatNetSockets {
        command,
        data,
        server,
    })
}

/// The client state: version, names, and when requests were last sent.
struct Client {
    version: Option<NatNetVersion>,
    names: HashMap<i32, String>,
    have_modeldef: bool,
    modeldef_wanted: bool,
    last_connect: Option<Instant>,
    last_modeldef_request: Option<Instant>,
}

/// Runs the NatNet client until the handle is dropped.
pub(crate) async fn run(sockets: NatNetSockets, config: NatNetConfig, publisher: Publisher) {
    let NatNetSockets {
        command,
        data,
        server,
    } = sockets;
    let mut client = Client {
        version: config.version,
        names: HashMap::new(),
        have_modeldef: false,
        modeldef_wanted: true,
        last_connect: None,
        last_modeldef_request: None,
    };
    let mut command_buf = vec![0u8; 65_536];
    let mut data_buf = vec![0u8; 65_536];
    let mut tick = tokio::time::interval(RETRY_INTERVAL / 5);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        // Requests first, so that the first tick sends NAT_CONNECT at once.
        client.send_requests(&command, server, &publisher).await;
        tokio::select! {
            received = command.recv_from(&mut command_buf) => match received {
                Ok((n, _)) => client.handle(&command_buf[..n], &publisher),
                Err(e) => publisher.socket_error(format!("NatNet command socket: {e}")).await,
            },
            received = data.recv_from(&mut data_buf) => match received {
                Ok((n, _)) => client.handle(&data_buf[..n], &publisher),
                Err(e) => publisher.socket_error(format!("NatNet data socket: {e}")).await,
            },
            _ = tick.tick() => {}
        }
    }
}

impl Client {
    async fn send_requests(
        &mut self,
        command: &UdpSocket,
        server: SocketAddr,
        publisher: &Publisher,
    ) {
        let now = Instant::now();
        let due = |last: Option<Instant>| last.is_none_or(|t| now - t >= RETRY_INTERVAL);
        // NAT_CONNECT until SERVERINFO gives the version (once if the URI forced it).
        let connect_needed = self.version.is_none() || self.last_connect.is_none();
        if connect_needed && due(self.last_connect) {
            self.last_connect = Some(now);
            if let Err(e) = command.send_to(&encode_request(NAT_CONNECT), server).await {
                publisher
                    .socket_error(format!("NatNet NAT_CONNECT to {server}: {e}"))
                    .await;
            }
        }
        if self.version.is_some() && self.modeldef_wanted && due(self.last_modeldef_request) {
            self.last_modeldef_request = Some(now);
            if let Err(e) = command
                .send_to(&encode_request(NAT_REQUEST_MODELDEF), server)
                .await
            {
                publisher
                    .socket_error(format!("NatNet NAT_REQUEST_MODELDEF to {server}: {e}"))
                    .await;
            }
        }
    }

    fn handle(&mut self, bytes: &[u8], publisher: &Publisher) {
        let received_at = Instant::now();
        let id = match split_message(bytes) {
            Ok((id, _)) => id,
            Err(_) => return publisher.malformed(),
        };
        match id {
            NAT_SERVERINFO => match parse_server_info(bytes) {
                Ok(info) => {
                    if self.version.is_none() {
                        if info.natnet_version.is_supported() {
                            self.version = Some(info.natnet_version);
                            // Ask for names right away.
                            self.last_modeldef_request = None;
                        } else {
                            publisher.set_error(format!(
                                "the NatNet server ({} {}) speaks NatNet {}; 3.0 or later is needed",
                                info.app_name,
                                info.app_version.map(|b| b.to_string()).join("."),
                                info.natnet_version
                            ));
                        }
                    }
                }
                Err(_) => publisher.malformed(),
            },
            NAT_MODELDEF => {
                let Some(version) = self.version else { return };
                match parse_modeldef(bytes, version) {
                    Ok(def) => {
                        self.names = def.names();
                        self.have_modeldef = true;
                        self.modeldef_wanted = false;
                    }
                    Err(_) => publisher.malformed(),
                }
            }
            NAT_FRAMEOFDATA => {
                let Some(version) = self.version else { return };
                match parse_frame(bytes, version) {
                    Ok(frame) => {
                        let (frame, missing) = to_mocap_frame(&frame, &self.names, received_at);
                        if missing || !self.have_modeldef {
                            self.modeldef_wanted = true;
                        }
                        publisher.publish(frame);
                    }
                    Err(_) => publisher.malformed(),
                }
            }
            // Other messages (responses, message strings, keep-alives) are not needed.
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(id: u16, payload: &[u8]) -> Vec<u8> {
        let mut out = id.to_le_bytes().to_vec();
        out.extend_from_slice(&(payload.len() as u16).to_le_bytes());
        out.extend_from_slice(payload);
        out
    }

    #[test]
    fn version_parses_with_and_without_minor() {
        assert_eq!("4.1".parse::<NatNetVersion>(), Ok(NatNetVersion::V4_1));
        assert_eq!("3".parse::<NatNetVersion>(), Ok(NatNetVersion::V3_0));
        assert_eq!("4.1.0.0".parse::<NatNetVersion>(), Ok(NatNetVersion::V4_1));
        assert!("4.x".parse::<NatNetVersion>().is_err());
        assert!("".parse::<NatNetVersion>().is_err());
        assert!("1.2.3.4.5".parse::<NatNetVersion>().is_err());
    }

    #[test]
    fn empty_frame_has_no_bodies() {
        let mut p = Vec::new();
        p.extend_from_slice(&42i32.to_le_bytes());
        p.extend_from_slice(&[0; 12]); // 0 marker sets, 0 other markers, 0 rigid bodies
        let frame = parse_frame(&message(NAT_FRAMEOFDATA, &p), NatNetVersion::V3_0).unwrap();
        assert_eq!(frame.frame_number, 42);
        assert!(frame.rigid_bodies.is_empty());
    }

    #[test]
    fn wrong_message_and_old_version_are_errors() {
        let bytes = message(NAT_MODELDEF, &[0; 4]);
        assert_eq!(
            parse_frame(&bytes, NatNetVersion::V3_0),
            Err(MocapParseError::UnexpectedMessage {
                expected: NAT_FRAMEOFDATA,
                got: NAT_MODELDEF
            })
        );
        assert_eq!(
            parse_modeldef(&bytes, NatNetVersion::new(2, 9)),
            Err(MocapParseError::UnsupportedVersion(NatNetVersion::new(
                2, 9
            )))
        );
    }

    #[test]
    fn huge_counts_are_rejected_without_allocating() {
        let mut p = Vec::new();
        p.extend_from_slice(&1i32.to_le_bytes());
        p.extend_from_slice(&0i32.to_le_bytes());
        p.extend_from_slice(&0i32.to_le_bytes());
        p.extend_from_slice(&i32::MAX.to_le_bytes());
        let err = parse_frame(&message(NAT_FRAMEOFDATA, &p), NatNetVersion::V3_0).unwrap_err();
        assert!(matches!(err, MocapParseError::BadCount { .. }), "{err}");
    }

    #[test]
    fn payload_shorter_than_header_says_is_truncated() {
        let mut bytes = message(NAT_FRAMEOFDATA, &[0; 16]);
        bytes.truncate(10);
        let err = parse_frame(&bytes, NatNetVersion::V4_1).unwrap_err();
        assert!(matches!(err, MocapParseError::Truncated { .. }), "{err}");
    }
}
