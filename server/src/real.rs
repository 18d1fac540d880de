//! Real drones: links opened from URIs, each driven at wall-clock time by its own task with
//! its own [`RadioScheduler`], and a motion-capture source whose poses the scheduler packs into
//! broadcasts.
//!
//! - Drone `i` is the `i`-th `--link` URI: `radio://DONGLE/CHANNEL/RATE/ADDRESS` (URIs on the
//!   same dongle, channel and rate share one radio and one scheduler) or `udp://IP:PORT` (one
//!   drone per socket, as cflib's UDP driver).
//! - The mocap body named `cfI` (any name ending in `I`) is drone `I`.
//! - What the server knows of a drone comes from the mocap (position, heading, seen or not),
//!   the radio (link quality, acknowledgements) and the drone's log blocks, read by one
//!   [`LogClient`] per drone (flight state, velocity, attitude, setpoint, force estimate,
//!   thrust, battery voltage and current; what a drone's TOC lacks stays 0). A drone whose TOC
//!   lacks the `swarmdeck.*` variables runs stock firmware ([`LogProfile::Stock`]): its flight
//!   state comes from `supervisor.info` and the commands, and it reports `no_force_estimate`.
//!   Until its log
//!   client streams, the flight state is inferred from the commands sent and the mocap
//!   (take-off done at the commanded height, landed when resting on the floor).
//! - Latency: for every pose broadcast, the time from the mocap frame's arrival at the server
//!   to the moment the link takes the packet carrying it ([`LatencyStats`]).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use swarmdeck_protocol::RawPacket;
use swarmdeck_protocol::console::{ApiError, DroneState, ErrorCode, FlightStatus};
use tokio::sync::mpsc;

use crate::crazyflie::{
    LogClient, LogClientError, LogClientState, LogProfile, ReportedFlightState,
    TELEMETRY_VARIABLES, Telemetry, stock_flight_status,
};
use crate::link::{AnyLink, Delivery, Link, LinkError, LinkUri, RadioAddress};
use crate::mocap::MocapHandle;
use crate::radio_scheduler::{DroneMetrics, MocapPose, RadioScheduler, SchedulerConfig, Target};
use crate::swarm::{Action, Observed};

/// Period of the drones' log blocks [ms].
const TELEMETRY_PERIOD_MS: u16 = 100;

/// Telemetry whose newest log data is older than this is not used [µs] (a drone out of reach,
/// or its log client setting its blocks up again): 10 log periods.
const TELEMETRY_STALE_US: u64 = 10 * TELEMETRY_PERIOD_MS as u64 * 1000;

/// Latency samples kept for the percentiles.
const LATENCY_WINDOW: usize = 4096;

/// Mocap-to-radio latency: from a mocap frame's arrival to the link taking its packet [µs].
#[derive(Debug, Clone, Default)]
pub struct LatencyStats {
    samples_us: Vec<u64>,
    next: usize,
    /// Poses sent, in all.
    pub count: u64,
}

impl LatencyStats {
    fn push(&mut self, us: u64) {
        self.count += 1;
        if self.samples_us.len() < LATENCY_WINDOW {
            self.samples_us.push(us);
        } else {
            self.samples_us[self.next] = us;
            self.next = (self.next + 1) % LATENCY_WINDOW;
        }
    }

    /// The `p`-quantile (0..=1) of the last samples [µs].
    pub fn quantile_us(&self, p: f64) -> Option<u64> {
        if self.samples_us.is_empty() {
            return None;
        }
        let mut s = self.samples_us.clone();
        s.sort_unstable();
        Some(s[((s.len() - 1) as f64 * p.clamp(0.0, 1.0)).round() as usize])
    }
}

#[derive(Debug)]
enum ToLink {
    Pose(RadioAddress, MocapPose),
    Setpoint(RadioAddress, RawPacket),
    ClearSetpoint(RadioAddress),
    Command(RadioAddress, RawPacket),
}

#[derive(Debug, Default)]
struct Shared {
    metrics: HashMap<RadioAddress, DroneMetrics>,
    /// The newest telemetry the drone's log client decoded, and when its newest log data
    /// arrived [µs].
    telemetry: HashMap<RadioAddress, (Telemetry, u64)>,
    downlink: Vec<(RadioAddress, RawPacket)>,
    /// What each drone's log offers, once its TOC is known.
    profile: HashMap<RadioAddress, LogProfile>,
    /// When each drone's last downlink packet (anything, a null packet included) came [µs].
    heard_us: HashMap<RadioAddress, u64>,
    latency: LatencyStats,
    errors: u64,
    last_error: Option<String>,
}

fn lock(m: &Mutex<Shared>) -> std::sync::MutexGuard<'_, Shared> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// One link and the task that drives it.
struct Worker {
    /// The link acknowledges packets (a radio); without acks (UDP) the link counts as up while
    /// the drone's packets keep coming (it answers every poll).
    acked: bool,
    /// When the link was opened [µs since the backend's start].
    opened_us: u64,
    tx: mpsc::Sender<ToLink>,
    shared: Arc<Mutex<Shared>>,
    task: tokio::task::JoinHandle<()>,
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.task.abort();
    }
}

fn us_since(start: Instant, t: Instant) -> u64 {
    t.saturating_duration_since(start).as_micros() as u64
}

async fn drive(
    mut link: AnyLink,
    mut scheduler: RadioScheduler,
    mut rx: mpsc::Receiver<ToLink>,
    shared: Arc<Mutex<Shared>>,
    start: Instant,
) {
    let addresses: Vec<RadioAddress> = scheduler.drones().collect();
    // One log client per drone: its requests ride as queued commands, its replies and log
    // data come back in acks (radio) or datagrams (UDP).
    let mut clients: Vec<LogClient> = addresses
        .iter()
        .map(|_| LogClient::new(TELEMETRY_VARIABLES, TELEMETRY_PERIOD_MS))
        .collect();
    let mut data_packets = vec![0u64; addresses.len()];
    let mut came_back = Vec::new();
    loop {
        let now = us_since(start, Instant::now());
        for (k, c) in clients.iter_mut().enumerate() {
            // A drone out of reach long enough makes its client give up: start again, so
            // that its telemetry comes back with the link (the TOC stays cached).
            if matches!(
                c.state(),
                LogClientState::Failed(LogClientError::NoReply { .. })
            ) {
                c.restart();
            }
            if let Some(p) = c.poll_uplink(now) {
                let _ = scheduler.queue_command(addresses[k], p);
            }
        }
        loop {
            match rx.try_recv() {
                Ok(m) => apply(&mut scheduler, m),
                Err(mpsc::error::TryRecvError::Empty) => break,
                Err(mpsc::error::TryRecvError::Disconnected) => return,
            }
        }
        let now = us_since(start, Instant::now());
        let Some(tx) = scheduler.next(now) else {
            let wait_us = scheduler
                .next_event_us(now)
                .map_or(5_000, |t| t.saturating_sub(now))
                .clamp(200, 5_000);
            tokio::select! {
                m = rx.recv() => match m {
                    Some(m) => apply(&mut scheduler, m),
                    None => return,
                },
                () = tokio::time::sleep(Duration::from_micros(wait_us)) => {}
            }
            continue;
        };
        let handed_us = us_since(start, Instant::now());
        let result: Result<Delivery, LinkError> = match tx.target {
            Target::Broadcast => link.broadcast(tx.packet).await.map(|()| Delivery::Sent),
            Target::Unicast(to) => link.send(to, tx.packet).await,
        };
        let done = us_since(start, Instant::now());
        let mut s = lock(&shared);
        for &(_, captured_us) in tx.poses.iter() {
            s.latency.push(handed_us.saturating_sub(captured_us));
        }
        let delivery = match result {
            Ok(d) => d,
            Err(e) => {
                s.errors += 1;
                s.last_error = Some(e.to_string());
                Delivery::Lost { retries: 0 }
            }
        };
        came_back.clear();
        if let Some(d) = scheduler.complete(tx.ticket, delivery, done) {
            came_back.push(d);
        }
        while let Ok(Some(d)) = link.try_recv() {
            came_back.push(d);
        }
        for (addr, packet) in came_back.drain(..) {
            // A link to one drone (UDP) does not know its address: whatever comes is its.
            let addr = match addresses.as_slice() {
                [only] => *only,
                _ => addr,
            };
            s.heard_us.insert(addr, done);
            if let Some(k) = addresses.iter().position(|&a| a == addr) {
                clients[k].on_downlink(&packet, done);
                if let Some(toc) = clients[k].toc() {
                    s.profile.insert(addr, LogProfile::of_toc(toc));
                }
                let n = clients[k].stats().data_packets;
                if n != data_packets[k]
                    && let Some(t) = clients[k].latest()
                {
                    data_packets[k] = n;
                    s.telemetry.insert(addr, (*t, done));
                }
            }
            s.downlink.push((addr, packet));
        }
        for &a in &addresses {
            if let Some(m) = scheduler.metrics(a) {
                s.metrics.insert(a, m.clone());
            }
        }
    }
}

fn apply(scheduler: &mut RadioScheduler, m: ToLink) {
    // Errors here are unknown drones or bad poses, already checked by the backend.
    let _ = match m {
        ToLink::Pose(a, p) => scheduler.update_pose(a, p),
        ToLink::Setpoint(a, p) => scheduler.set_setpoint(a, p),
        ToLink::ClearSetpoint(a) => scheduler.clear_setpoint(a),
        ToLink::Command(a, p) => scheduler.queue_command(a, p),
    };
}

/// What the server infers of a real drone's flight state.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Inferred {
    status: FlightStatus,
    target_z_m: f32,
    since_s: f64,
}

/// A drone's newest mocap pose: position [m], heading [rad], arrival of its frame.
type Pose = ([f32; 3], f32, Instant);

/// One radio (dongle, channel, rate) or UDP peer, its drones, and the URI to open it.
type LinkGroup = (Option<(String, u8, String)>, Vec<RadioAddress>, LinkUri);

/// Messages queued per link task.
const LINK_QUEUE: usize = 4096;

/// Real drones over real links.
pub struct RealBackend {
    workers: Vec<Worker>,
    /// Per drone: its worker and address.
    drones: Vec<(usize, RadioAddress)>,
    mocap: MocapHandle,
    /// The newest pose of each drone, kept by the forwarding task: position [m], heading
    /// [rad], when its frame arrived.
    poses: Arc<Mutex<Vec<Option<Pose>>>>,
    forwarder: tokio::task::JoinHandle<()>,
    inferred: Vec<Inferred>,
    start: Instant,
    /// Link timeout [µs].
    link_timeout_us: u64,
}

impl Drop for RealBackend {
    fn drop(&mut self) {
        self.forwarder.abort();
    }
}

/// Forwards every mocap frame, as it arrives, to the link tasks (not once per control period:
/// that would add up to a period of latency and skip frames).
async fn forward_mocap(
    mut frames: tokio::sync::watch::Receiver<Option<Arc<crate::mocap::MappedFrame>>>,
    links: Vec<mpsc::Sender<ToLink>>,
    drones: Vec<(usize, RadioAddress)>,
    poses: Arc<Mutex<Vec<Option<Pose>>>>,
    start: Instant,
) {
    while frames.changed().await.is_ok() {
        let Some(frame) = frames.borrow_and_update().clone() else {
            continue;
        };
        let captured_us = us_since(start, frame.received_at);
        for (&id, body) in &frame.drones {
            let i = id as usize;
            let Some(&(w, address)) = drones.get(i) else {
                continue;
            };
            if !body.tracked || !body.position_m.iter().all(|v| v.is_finite()) {
                continue;
            }
            let yaw = body.quat_xyzw.map_or(0.0, |[x, y, z, w]| {
                (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
            });
            if let Ok(mut p) = poses.lock() {
                p[i] = Some((body.position_m, yaw, frame.received_at));
            }
            let pose = MocapPose {
                pos_m: body.position_m,
                quat_xyzw: body.quat_xyzw,
                captured_us,
            };
            let _ = links[w].try_send(ToLink::Pose(address, pose));
        }
    }
}

impl std::fmt::Debug for RealBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RealBackend")
            .field("links", &self.workers.len())
            .field("drones", &self.drones.len())
            .finish()
    }
}

/// A pose older than this is "mocap lost" [s].
const MOCAP_TIMEOUT_S: f64 = 0.2;

impl RealBackend {
    /// Opens every link (a missing dongle is an error) and starts its task.
    pub async fn open(
        uris: &[LinkUri],
        mocap: MocapHandle,
        link_timeout_s: f64,
    ) -> Result<Self, LinkError> {
        let start = Instant::now();
        let mut groups: Vec<LinkGroup> = Vec::new();
        let mut drones = Vec::with_capacity(uris.len());
        for uri in uris {
            let (key, address) = match uri {
                LinkUri::Radio(r) => (
                    Some((
                        format!("{:?}", r.dongle),
                        r.channel,
                        format!("{:?}", r.rate),
                    )),
                    r.address,
                ),
                // Each UDP peer is its own drone; the address only names it.
                LinkUri::Udp(_) => (
                    None,
                    RadioAddress::from_u64(0xE7E7E7E700 | drones.len() as u64),
                ),
            };
            let k = match groups.iter().position(|g| key.is_some() && g.0 == key) {
                Some(k) => k,
                None => {
                    groups.push((key, Vec::new(), uri.clone()));
                    groups.len() - 1
                }
            };
            groups[k].1.push(address);
            drones.push((k, address));
        }
        let mut workers = Vec::with_capacity(groups.len());
        for (_, addresses, uri) in groups {
            let acked = !matches!(uri, LinkUri::Udp(_));
            let opened_us = us_since(start, Instant::now());
            let link = AnyLink::open(&uri).await?;
            let mut scheduler = RadioScheduler::new(SchedulerConfig::default())
                .map_err(|e| LinkError::InvalidSetting(e.to_string()))?;
            for a in addresses {
                scheduler
                    .add_drone(a)
                    .map_err(|e| LinkError::InvalidSetting(format!("{uri}: {e}")))?;
            }
            let (tx, rx) = mpsc::channel(LINK_QUEUE);
            let shared = Arc::new(Mutex::new(Shared::default()));
            let task = tokio::spawn(drive(link, scheduler, rx, shared.clone(), start));
            workers.push(Worker {
                acked,
                opened_us,
                tx,
                shared,
                task,
            });
        }
        let n = drones.len();
        let poses = Arc::new(Mutex::new(vec![None; n]));
        let forwarder = tokio::spawn(forward_mocap(
            mocap.subscribe(),
            workers.iter().map(|w| w.tx.clone()).collect(),
            drones.clone(),
            poses.clone(),
            start,
        ));
        Ok(Self {
            workers,
            drones,
            mocap,
            poses,
            forwarder,
            inferred: vec![
                Inferred {
                    status: FlightStatus::Idle,
                    target_z_m: 0.0,
                    since_s: 0.0,
                };
                n
            ],
            start,
            link_timeout_us: (link_timeout_s * 1e6) as u64,
        })
    }

    /// Number of drones.
    pub fn drone_count(&self) -> usize {
        self.drones.len()
    }

    /// Mocap-to-radio latency, over every link.
    pub fn latency(&self) -> LatencyStats {
        let mut all = LatencyStats::default();
        for w in &self.workers {
            let s = lock(&w.shared);
            all.count += s.latency.count;
            all.samples_us.extend_from_slice(&s.latency.samples_us);
        }
        all
    }

    /// The mocap source's statistics.
    pub fn mocap_stats(&self) -> crate::mocap::MocapStats {
        self.mocap.stats()
    }

    /// Link errors so far, and the last one.
    pub fn link_errors(&self) -> (u64, Option<String>) {
        let mut n = 0;
        let mut last = None;
        for w in &self.workers {
            let s = lock(&w.shared);
            n += s.errors;
            if s.last_error.is_some() {
                last.clone_from(&s.last_error);
            }
        }
        (n, last)
    }

    /// The downlink packets that came back since the last call.
    pub fn sync(&mut self, downlink: &mut Vec<(usize, RawPacket)>) {
        for w in &self.workers {
            let mut s = lock(&w.shared);
            for (addr, p) in s.downlink.drain(..) {
                if let Some(i) = self
                    .drones
                    .iter()
                    .position(|&(k, a)| a == addr && std::ptr::eq(&self.workers[k], w))
                {
                    downlink.push((i, p));
                }
            }
        }
    }

    /// Sends an action's packets to drone `i`.
    pub fn send(
        &mut self,
        i: usize,
        t_s: f64,
        action: &Action,
        packets: Vec<RawPacket>,
        streamed: bool,
    ) {
        let Some(&(w, address)) = self.drones.get(i) else {
            return;
        };
        let tx = &self.workers[w].tx;
        if streamed {
            if let Some(p) = packets.into_iter().next() {
                let _ = tx.try_send(ToLink::Setpoint(address, p));
            }
            return;
        }
        if matches!(
            action,
            Action::EmergencyStop | Action::StopStreaming | Action::Land
        ) {
            let _ = tx.try_send(ToLink::ClearSetpoint(address));
        }
        for p in packets {
            let _ = tx.try_send(ToLink::Command(address, p));
        }
        let inf = &mut self.inferred[i];
        match action {
            Action::Takeoff { height_m } => {
                *inf = Inferred {
                    status: FlightStatus::TakingOff,
                    target_z_m: *height_m,
                    since_s: t_s,
                };
            }
            Action::Land => {
                inf.status = FlightStatus::Landing;
                inf.since_s = t_s;
            }
            Action::EmergencyStop => inf.status = FlightStatus::EmergencyStop,
            Action::Reset => inf.status = FlightStatus::Idle,
            Action::StopStreaming | Action::Setpoint(_) => {}
        }
    }

    /// What the server knows of drone `i` at flight time `t_s`.
    pub fn observe(&mut self, i: usize, t_s: f64) -> (Observed, DroneState) {
        let (w, address) = self.drones[i];
        let (metrics, telemetry, heard_us, profile) = {
            let s = lock(&self.workers[w].shared);
            (
                s.metrics.get(&address).cloned().unwrap_or_default(),
                s.telemetry.get(&address).copied(),
                s.heard_us.get(&address).copied(),
                s.profile.get(&address).copied(),
            )
        };
        let now_us = us_since(self.start, Instant::now());
        // Old telemetry is no telemetry: a flight state from before a link loss is not the
        // drone's state now.
        let telemetry = telemetry
            .filter(|&(_, at)| now_us.saturating_sub(at) <= TELEMETRY_STALE_US)
            .map(|(t, _)| t);
        let worker = &self.workers[w];
        let link_ok = if worker.acked {
            metrics.unicast_sent == 0
                || metrics
                    .last_ack_us
                    .is_some_and(|t| now_us.saturating_sub(t) <= self.link_timeout_us)
        } else {
            // No acks: the drone answers every poll, so silence means the link is gone (a
            // drone that never answered is gone once the timeout has passed since opening).
            now_us.saturating_sub(heard_us.unwrap_or(worker.opened_us)) <= self.link_timeout_us
        };
        let pose = self
            .poses
            .lock()
            .ok()
            .and_then(|p| p.get(i).copied().flatten());
        let (position_m, yaw, mocap_ok) = match pose {
            Some((p, yaw, at)) => (p, yaw, at.elapsed().as_secs_f64() <= MOCAP_TIMEOUT_S),
            None => ([0.0; 3], 0.0, false),
        };
        let inf = &mut self.inferred[i];
        match inf.status {
            FlightStatus::TakingOff if (position_m[2] - inf.target_z_m).abs() < 0.05 => {
                inf.status = FlightStatus::Flying;
            }
            FlightStatus::Landing if position_m[2] < 0.05 && t_s - inf.since_s > 0.5 => {
                inf.status = FlightStatus::Landed;
            }
            _ => {}
        }
        // The drone's own state when its log client streams (this firmware's flight state, or
        // the stock supervisor's bits with the server's inference); else what it inferred.
        let t = telemetry.unwrap_or_default();
        let status = match (t.flight_state, t.supervisor_info) {
            (Some(ReportedFlightState::Known(s)), _) => crate::runtime::flight_status(s),
            (_, Some(bits)) => stock_flight_status(bits, inf.status),
            _ => inf.status,
        };
        let half = yaw * 0.5;
        let state = DroneState {
            id: i as u32,
            name: format!("cf{i}"),
            status: if link_ok {
                status
            } else {
                FlightStatus::Unreachable
            },
            position_m,
            velocity_m_s: t.velocity_m_s.unwrap_or_default(),
            // Logged attitude (quaternion, or a stock drone's angles), else the mocap's yaw.
            attitude_wxyz: t.attitude_or_angles_wxyz().unwrap_or([
                half.cos(),
                0.0,
                0.0,
                half.sin(),
            ]),
            setpoint_m: t.setpoint_m.unwrap_or_default(),
            force_n: t.force_estimate_n.unwrap_or_default(),
            thrust_n: t.thrust_n.unwrap_or_default(),
            battery_v: t.battery_v.unwrap_or_default(),
            current_a: t.current_a.unwrap_or_default(),
            link_quality_pct: metrics.link_quality_pct.map(|q| q as f32),
            mocap_ok,
            no_force_estimate: profile == Some(LogProfile::Stock),
            ..DroneState::default()
        };
        let observed = Observed {
            position_m,
            yaw_rad: yaw,
            status,
            battery_v: t.battery_v.unwrap_or_default(),
            mocap_ok,
            link_ok,
        };
        (observed, state)
    }

    /// Faults are for simulated drones.
    pub fn fault(&self) -> Result<(), ApiError> {
        Err(ApiError::new(
            ErrorCode::InvalidState,
            "faults can only be injected into simulated drones",
        ))
    }
}
