//! `swarmdeck sim --crtp-udp BASEPORT`: the simulated swarm, paced to wall-clock time, with
//! drone `i` answering CRTP over UDP on `127.0.0.1:(BASEPORT + i)`, so that the stock Python
//! client connects to it with `udp://127.0.0.1:BASEPORT`.
//!
//! The simulator also plays the motion-capture system: the drones get their poses as CRTP
//! ext-pose packets ([`swarmdeck_sim::MocapLink::Crtp`]), after the simulated mocap's latency,
//! noise and dropouts, as a ground station would send them.
//!
//! With `--mocap-out vicon-udp://HOST:PORT` the simulator plays a motion-capture system
//! instead, for an outside ground station (the mission server in real mode,
//! `swarmdeck --link udp://… --mocap vicon-udp://:PORT`): the drones get no poses from the
//! simulator ([`swarmdeck_sim::MocapLink::External`]), only from CRTP packets sent to them,
//! and every mocap frame, when it arrives (after the world's mocap latency, jitter, noise,
//! outliers and dropouts: the `mocap.*` keys of the world file; no pose radio), is sent as a
//! Vicon Tracker UDP object-stream packet to `HOST:PORT`, the drones named `cf0`, `cf1`, …
//! (`docs/mocap-stream.md`).
//!
//! # The UDP side, as cflib 0.1.34's UDP driver expects it
//! Read from its driver and checked against it (`server/tests/cflib_interop.rs`):
//! - One CRTP packet (header byte, 0..=30 payload bytes) per datagram, both ways; no framing,
//!   no connect message, no acknowledgements.
//! - The client never polls: after its first packet it only sends when it has something to
//!   say, and it takes every datagram that comes in as a downlink packet (an empty datagram
//!   is skipped). So each drone's downlink (replies, log data, console text) is sent to the
//!   address its latest datagram came from as soon as it is queued: replies right after the
//!   request, log data after each step of the world.
//! - cflib's scan (`scan_interfaces`) sends one null packet (`0xFF`) to each of the ports
//!   19850..=19859 and counts a port whose socket answers anything within 0.1 s. A null packet
//!   is answered with one datagram: the drone's next downlink packet, or a null packet
//!   (`0xFF`, which cflib ignores) when there is none.
//! - A datagram that is not a CRTP packet (empty, over 31 bytes, unknown port or layout) is
//!   counted and dropped; it never ends the run.
//!
//! # Time
//! The world never reads the clock: this loop reads it and, about every millisecond, steps
//! the world up to the wall time since the start. A lag over [`MAX_LAG_S`] (the process was
//! stopped, the machine overloaded) is dropped instead of being caught up, and counted.

use std::collections::BTreeMap;
use std::future::Future;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::Arc;
use std::time::{Duration, Instant};

use swarmdeck_firmware::Params;
use swarmdeck_firmware::crtp::CrtpError;
use swarmdeck_protocol::RawPacket;
use swarmdeck_sim::{CrtpReceiveError, DroneSpawn, MocapLink, World, WorldConfig};
use tokio::net::UdpSocket;
use tokio::sync::mpsc;

use crate::link::{is_null_header, null_packet};
use crate::mocap::vicon::{self, ViconObject, ViconPacket};
use crate::mocap::{MocapBody, MocapUri};

/// Most drones one `swarmdeck sim` serves.
pub const MAX_DRONES: usize = 100;
/// Grid spacing of the drones [m].
pub const GRID_SPACING_M: f32 = 1.0;
/// The world is stepped to the wall time this often.
pub const PACE_PERIOD: Duration = Duration::from_millis(1);
/// A lag behind the wall clock larger than this is dropped, not caught up [s].
pub const MAX_LAG_S: f64 = 0.25;
/// Largest datagram read (one more than the longest CRTP packet, to spot longer ones).
const MAX_DATAGRAM: usize = 64;
/// Datagrams waiting between the sockets and the world.
const INBOX_CAPACITY: usize = 1024;

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
pub enum SimServeError {
    /// The drone count is outside 1..=[`MAX_DRONES`].
    #[error("--drones {0}: must be between 1 and {MAX_DRONES}")]
    Drones(usize),
    /// The ports `base..base + drones` do not all exist (or the base is 0).
    #[error("--crtp-udp {base}: ports {base}..={last} must lie within 1..=65535")]
    Ports {
        /// The base port asked for.
        base: u16,
        /// The last port the drones would need.
        last: u32,
    },
    /// A port could not be bound (in use, say).
    #[error("binding 127.0.0.1:{port} for drone {drone}")]
    Bind {
        /// The drone.
        drone: usize,
        /// The port.
        port: u16,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The world could not be built.
    #[error("building the world: {0}")]
    World(#[from] swarmdeck_sim::ConfigError),
    /// The socket for the mocap stream could not be bound.
    #[error("binding a UDP socket for --mocap-out")]
    MocapBind(#[source] std::io::Error),
}

/// Why a `--mocap-out` value was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MocapOutError {
    /// Not a motion-capture URI.
    #[error("{0}")]
    Uri(String),
    /// A source kind that is not published.
    #[error(
        "only vicon-udp://HOST:PORT is published (a NatNet server needs its command channel \
         and model descriptions, not done); got {0}"
    )]
    Unsupported(String),
    /// Port 0.
    #[error("{0}: the port must not be 0")]
    NoPort(String),
}

/// Where `swarmdeck sim` publishes its mocap stream: `vicon-udp://HOST:PORT` (a host of
/// `0.0.0.0` or none means `127.0.0.1`; the port defaults to Tracker's 51001; a multicast
/// group is fine).
pub fn parse_mocap_out(text: &str) -> Result<SocketAddr, MocapOutError> {
    let uri: MocapUri = text
        .parse()
        .map_err(|e: crate::mocap::MocapUriError| MocapOutError::Uri(e.to_string()))?;
    let MocapUri::ViconUdp(c) = uri else {
        return Err(MocapOutError::Unsupported(text.to_owned()));
    };
    if c.port == 0 {
        return Err(MocapOutError::NoPort(text.to_owned()));
    }
    let ip = if c.addr.is_unspecified() {
        IpAddr::V4(Ipv4Addr::LOCALHOST)
    } else {
        c.addr
    };
    Ok(SocketAddr::new(ip, c.port))
}

/// What to serve.
#[derive(Clone, Debug, PartialEq)]
pub struct SimServeConfig {
    /// Number of drones, 1..=[`MAX_DRONES`].
    pub drones: usize,
    /// Drone `i` listens on `127.0.0.1:(base_port + i)`.
    pub base_port: u16,
    /// The world's RNG seed.
    pub seed: u64,
    /// The world's models (`swarmdeck sim --world FILE --set ...`); its seed is replaced by
    /// [`Self::seed`].
    pub world: WorldConfig,
    /// Publish the mocap as a Vicon UDP stream to this address instead of sending the drones
    /// their poses ([`parse_mocap_out`]).
    pub mocap_out: Option<SocketAddr>,
}

impl SimServeConfig {
    /// Checks the drone count and the port range.
    pub fn validate(&self) -> Result<(), SimServeError> {
        if !(1..=MAX_DRONES).contains(&self.drones) {
            return Err(SimServeError::Drones(self.drones));
        }
        let last = u32::from(self.base_port) + self.drones as u32 - 1;
        if self.base_port == 0 || last > u32::from(u16::MAX) {
            return Err(SimServeError::Ports {
                base: self.base_port,
                last,
            });
        }
        Ok(())
    }

    /// Where drone `i` stands at the start: on the ground, on a square grid.
    pub fn spawn_xy(&self, i: usize) -> (f32, f32) {
        let side = (self.drones as f64).sqrt().ceil().max(1.0) as usize;
        (
            (i % side) as f32 * GRID_SPACING_M,
            (i / side) as f32 * GRID_SPACING_M,
        )
    }

    /// The world this server runs: the default (noisy) models, the `full` controller, mocap
    /// over CRTP (or published, with [`Self::mocap_out`]).
    pub fn world(&self) -> Result<World, SimServeError> {
        self.validate()?;
        let spawns: Vec<DroneSpawn> = (0..self.drones)
            .map(|i| {
                let (x, y) = self.spawn_xy(i);
                DroneSpawn::on_ground(x, y).with_params(Params::full())
            })
            .collect();
        let config = WorldConfig {
            seed: self.seed,
            ..self.world.clone()
        };
        let mut world = World::new(config, &spawns)?;
        world.set_mocap_link(if self.mocap_out.is_some() {
            MocapLink::External
        } else {
            MocapLink::Crtp
        });
        Ok(world)
    }
}

/// Counters of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SimServeStats {
    /// Simulated time at the end [s × 1000].
    pub sim_time_ms: u64,
    /// Datagrams received.
    pub datagrams_in: u64,
    /// Datagrams sent.
    pub datagrams_out: u64,
    /// Null packets (probes) answered.
    pub null_probes: u64,
    /// Datagrams that were not CRTP packets (bad length, unknown port or layout), dropped.
    pub malformed: u64,
    /// Well-formed packets the drone refused (a command not allowed now, a bad value).
    pub refused: u64,
    /// Downlink packets that could not be sent (socket buffer full).
    pub send_failed: u64,
    /// Times the loop fell more than [`MAX_LAG_S`] behind and dropped the lag.
    pub lag_drops: u64,
    /// Mocap packets sent (`--mocap-out`).
    pub mocap_packets: u64,
    /// Mocap packets that could not be sent.
    pub mocap_send_failed: u64,
}

/// One datagram from a drone's socket.
struct Inbound {
    drone: usize,
    from: SocketAddr,
    bytes: Vec<u8>,
}

/// The world and one bound UDP socket per drone.
#[derive(Debug)]
pub struct SimServer {
    config: SimServeConfig,
    world: World,
    sockets: Vec<Arc<UdpSocket>>,
    peers: Vec<Option<SocketAddr>>,
    stats: SimServeStats,
    /// The mocap stream's socket and destination.
    mocap_out: Option<(UdpSocket, SocketAddr)>,
}

/// The name of drone `i`'s body in the published mocap stream (the mission server maps a name
/// ending in `i` to drone `i`).
pub fn body_name(i: usize) -> String {
    format!("cf{i}")
}

impl SimServer {
    /// Builds the world and binds `127.0.0.1:(base_port + i)` for each drone.
    pub async fn bind(config: SimServeConfig) -> Result<Self, SimServeError> {
        let world = config.world()?;
        let mut sockets = Vec::with_capacity(config.drones);
        for drone in 0..config.drones {
            let port = config.base_port + drone as u16;
            let socket = UdpSocket::bind((Ipv4Addr::LOCALHOST, port))
                .await
                .map_err(|source| SimServeError::Bind {
                    drone,
                    port,
                    source,
                })?;
            sockets.push(Arc::new(socket));
        }
        let mocap_out = match config.mocap_out {
            Some(dest) => {
                let local: SocketAddr = if dest.is_ipv4() {
                    (Ipv4Addr::UNSPECIFIED, 0).into()
                } else {
                    (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
                };
                let socket = UdpSocket::bind(local)
                    .await
                    .map_err(SimServeError::MocapBind)?;
                Some((socket, dest))
            }
            None => None,
        };
        let drones = config.drones;
        Ok(Self {
            config,
            world,
            peers: vec![None; drones],
            sockets,
            stats: SimServeStats::default(),
            mocap_out,
        })
    }

    /// The URI of each drone, as cflib takes it.
    pub fn uris(&self) -> Vec<String> {
        self.sockets
            .iter()
            .enumerate()
            .map(|(i, s)| match s.local_addr() {
                Ok(addr) => format!("udp://{addr}"),
                Err(_) => format!(
                    "udp://127.0.0.1:{}",
                    u32::from(self.config.base_port) + i as u32
                ),
            })
            .collect()
    }

    /// The world (for tests and reports).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Runs until `shutdown` completes, then returns the counters.
    pub async fn run(mut self, shutdown: impl Future<Output = ()>) -> SimServeStats {
        let (tx, mut inbox) = mpsc::channel::<Inbound>(INBOX_CAPACITY);
        let readers: Vec<_> = self
            .sockets
            .iter()
            .enumerate()
            .map(|(drone, socket)| tokio::spawn(read_socket(drone, Arc::clone(socket), tx.clone())))
            .collect();
        drop(tx);
        let physics_hz = f64::from(self.world.config().physics_hz);
        let mut start = Instant::now();
        let mut base_step = self.world.step_count();
        let mut pace = tokio::time::interval(PACE_PERIOD);
        pace.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        tokio::pin!(shutdown);
        loop {
            tokio::select! {
                () = &mut shutdown => break,
                msg = inbox.recv() => match msg {
                    Some(msg) => self.handle(msg),
                    None => break,
                },
                _ = pace.tick() => {
                    let elapsed = start.elapsed().as_secs_f64();
                    let target = base_step + (elapsed * physics_hz) as u64;
                    let now = self.world.step_count();
                    let behind = target.saturating_sub(now);
                    if behind as f64 > MAX_LAG_S * physics_hz {
                        // Drop the lag: carry on from here as if no time had passed.
                        self.stats.lag_drops += 1;
                        start = Instant::now();
                        base_step = now;
                    } else if behind > 0 {
                        self.world.run_steps(behind);
                    }
                    for drone in 0..self.sockets.len() {
                        self.flush(drone);
                    }
                    self.publish_mocap();
                }
            }
        }
        for r in readers {
            r.abort();
        }
        self.stats.sim_time_ms = (self.world.time_s() * 1000.0) as u64;
        self.stats
    }

    /// Sends the mocap frames that arrived by now (`--mocap-out`): one Vicon packet per frame
    /// number, with the drones whose frame it is (an occluded drone is left out of its frame).
    fn publish_mocap(&mut self) {
        let Some((socket, dest)) = &self.mocap_out else {
            return;
        };
        let mut frames: BTreeMap<u32, Vec<ViconObject>> = BTreeMap::new();
        for drone in 0..self.config.drones {
            while let Some((pose, frame)) = self.world.pop_mocap_frame(drone) {
                let q = pose.mocap_from_marker;
                let body = MocapBody::new(
                    body_name(drone),
                    pose.position_m.to_array(),
                    Some([q.x, q.y, q.z, q.w]),
                    true,
                );
                frames
                    .entry(frame)
                    .or_default()
                    .push(ViconObject::from_body(&body));
            }
        }
        for (frame_number, objects) in frames {
            let packet = ViconPacket {
                frame_number,
                objects,
            };
            // At most MAX_DRONES objects with short names: always encodable.
            let Ok(bytes) = vicon::encode_packet(&packet) else {
                self.stats.mocap_send_failed += 1;
                continue;
            };
            match socket.try_send_to(&bytes, *dest) {
                Ok(_) => self.stats.mocap_packets += 1,
                Err(_) => self.stats.mocap_send_failed += 1,
            }
        }
    }

    fn handle(&mut self, msg: Inbound) {
        self.stats.datagrams_in += 1;
        let Inbound { drone, from, bytes } = msg;
        if let Some(peer) = self.peers.get_mut(drone) {
            *peer = Some(from);
        }
        let Ok(packet) = RawPacket::from_bytes(&bytes) else {
            self.stats.malformed += 1;
            return;
        };
        if is_null_header(packet.header_byte()) {
            // A probe (cflib's scan) or a poll: one datagram back, whatever is next.
            self.stats.null_probes += 1;
            let reply = self
                .world
                .crtp_pop_downlink(drone)
                .unwrap_or_else(null_packet);
            self.send(drone, &reply);
            return;
        }
        match self.world.crtp_receive(drone, &bytes) {
            Ok(()) => {}
            Err(CrtpReceiveError::Refused(CrtpError::Decode(_))) => self.stats.malformed += 1,
            Err(_) => self.stats.refused += 1,
        }
        self.flush(drone);
    }

    /// Sends everything drone `drone` has queued to its peer (kept queued while it has none).
    fn flush(&mut self, drone: usize) {
        if self.peers.get(drone).copied().flatten().is_none() {
            return;
        }
        while let Some(packet) = self.world.crtp_pop_downlink(drone) {
            self.send(drone, &packet);
        }
    }

    fn send(&mut self, drone: usize, packet: &RawPacket) {
        let (Some(Some(peer)), Some(socket)) = (self.peers.get(drone), self.sockets.get(drone))
        else {
            return;
        };
        let (bytes, len) = packet.to_bytes();
        match socket.try_send_to(bytes.get(..len).unwrap_or(&[]), *peer) {
            Ok(_) => self.stats.datagrams_out += 1,
            Err(_) => self.stats.send_failed += 1,
        }
    }
}

/// Forwards each datagram of `socket` to the world's loop until the loop is gone.
async fn read_socket(drone: usize, socket: Arc<UdpSocket>, tx: mpsc::Sender<Inbound>) {
    let mut buf = [0u8; MAX_DATAGRAM];
    loop {
        match socket.recv_from(&mut buf).await {
            Ok((n, from)) => {
                let bytes = buf.get(..n).unwrap_or(&[]).to_vec();
                if tx.send(Inbound { drone, from, bytes }).await.is_err() {
                    return;
                }
            }
            // An ICMP "port unreachable" from a client that went away shows up here on some
            // systems: not fatal, keep listening.
            Err(_) => tokio::time::sleep(Duration::from_millis(1)).await,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmdeck_protocol::supervisor::VersionRequest;
    use swarmdeck_protocol::{Downlink, Uplink};

    fn config(drones: usize, base_port: u16) -> SimServeConfig {
        SimServeConfig {
            drones,
            base_port,
            seed: 1,
            world: WorldConfig::default(),
            mocap_out: None,
        }
    }

    #[test]
    fn mocap_out_takes_vicon_destinations_only() {
        assert_eq!(
            parse_mocap_out("vicon-udp://127.0.0.1:51002"),
            Ok("127.0.0.1:51002".parse().unwrap())
        );
        assert_eq!(
            parse_mocap_out("vicon-udp://:6000"),
            Ok("127.0.0.1:6000".parse().unwrap())
        );
        assert_eq!(
            parse_mocap_out("vicon-udp://239.0.0.7:6000"),
            Ok("239.0.0.7:6000".parse().unwrap())
        );
        for (bad, says) in [
            ("natnet://127.0.0.1", "only vicon-udp"),
            ("replay:x.jsonl", "only vicon-udp"),
            ("vicon-udp://127.0.0.1:0", "port"),
            ("tcp://x", ""),
        ] {
            let err = parse_mocap_out(bad).unwrap_err().to_string();
            assert!(err.contains(says), "{bad}: {err}");
        }
    }

    #[tokio::test]
    async fn mocap_out_streams_every_drone_as_vicon_packets() {
        let rx = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let probe = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        let port = probe.local_addr().unwrap().port();
        drop(probe);
        let mut c = config(3, port);
        c.mocap_out = Some(rx.local_addr().unwrap());
        let server = SimServer::bind(c.clone()).await.unwrap();
        assert_eq!(server.world().mocap_link(), MocapLink::External);
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let run = tokio::spawn(server.run(async {
            let _ = stop_rx.await;
        }));
        let mut buf = [0u8; 2048];
        let mut seen = [0usize; 3];
        let mut frames = Vec::new();
        while frames.len() < 200 {
            let n = tokio::time::timeout(Duration::from_secs(5), rx.recv(&mut buf))
                .await
                .expect("mocap packets keep coming")
                .unwrap();
            let packet = vicon::parse_packet(&buf[..n]).unwrap();
            frames.push(packet.frame_number);
            for o in &packet.objects {
                let i: usize = o.name.strip_prefix("cf").unwrap().parse().unwrap();
                let b = o.to_body();
                let (x, y) = c.spawn_xy(i);
                // Resting on the ground at the spawn point, within the noise (and an outlier).
                assert!(
                    (b.position_m[0] - x).abs() < 0.05 && (b.position_m[1] - y).abs() < 0.05,
                    "{b:?}"
                );
                assert!(b.position_m[2] < 0.1 && b.tracked, "{b:?}");
                seen[i] += 1;
            }
        }
        // 250 Hz frames, in order, every drone in most of them (dropouts are rare).
        assert!(frames.windows(2).all(|w| w[1] > w[0]), "{frames:?}");
        assert!(seen.iter().all(|&n| n > 150), "{seen:?}");
        let _ = stop_tx.send(());
        let stats = run.await.unwrap();
        assert!(
            stats.mocap_packets >= 200 && stats.mocap_send_failed == 0,
            "{stats:?}"
        );
    }

    #[test]
    fn drone_counts_and_port_ranges_are_checked() {
        assert!(config(1, 19850).validate().is_ok());
        assert!(config(100, 65436).validate().is_ok());
        for (n, port) in [(0, 19850), (101, 19850), (1, 0), (2, 65535), (100, 65437)] {
            let err = config(n, port).validate().unwrap_err();
            let text = err.to_string();
            assert!(
                text.contains("--drones") || text.contains("--crtp-udp"),
                "{text}"
            );
        }
        assert_eq!(config(5, 19850).spawn_xy(4), (1.0, 1.0));
        assert_eq!(config(5, 19850).spawn_xy(2), (2.0, 0.0));
    }

    async fn exchange(client: &UdpSocket, bytes: &[u8]) -> Vec<u8> {
        client.send(bytes).await.unwrap();
        let mut buf = [0u8; 64];
        let n = tokio::time::timeout(Duration::from_secs(5), client.recv(&mut buf))
            .await
            .unwrap()
            .unwrap();
        buf[..n].to_vec()
    }

    #[tokio::test]
    async fn answers_probes_requests_and_survives_junk() {
        // Port 0 is refused by the CLI; bind a free port range by asking the OS for one.
        let probe = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        let port = probe.local_addr().unwrap().port();
        drop(probe);
        let server = SimServer::bind(config(1, port)).await.unwrap();
        assert_eq!(server.uris(), vec![format!("udp://127.0.0.1:{port}")]);
        assert_eq!(server.world().mocap_link(), MocapLink::Crtp);
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let run = tokio::spawn(server.run(async {
            let _ = stop_rx.await;
        }));
        let client = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        client.connect(("127.0.0.1", port)).await.unwrap();
        // cflib's scan probe: any answer; here a null packet, nothing being queued.
        assert_eq!(exchange(&client, &[0xFF]).await, vec![0xFF]);
        // Junk first: nothing comes back, nothing breaks.
        for junk in [&[][..], &[0u8; 40], &[0x6E, 8, 1], &[0x8C]] {
            client.send(junk).await.unwrap();
        }
        let version = Uplink::Version(VersionRequest::ProtocolVersion)
            .encode()
            .to_vec();
        let reply = exchange(&client, &version).await;
        let reply = Downlink::decode_bytes(&reply).unwrap();
        assert!(matches!(reply, Downlink::Version(_)), "{reply:?}");
        let _ = stop_tx.send(());
        let stats = tokio::time::timeout(Duration::from_secs(5), run)
            .await
            .unwrap()
            .unwrap();
        assert_eq!(stats.null_probes, 1);
        assert_eq!(stats.malformed, 4);
        assert!(
            stats.datagrams_in >= 6 && stats.datagrams_out >= 2,
            "{stats:?}"
        );
    }
}
