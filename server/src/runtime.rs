//! The mission runtime: one task that owns the simulated swarm (or the real links, `real.rs`),
//! the radio scheduler and the swarm manager, and runs them in fixed control periods.
//!
//! Each period (1 / [`RuntimeConfig::control_hz`] of flight time):
//! 1. what each drone reports becomes the manager's [`Observed`] input;
//! 2. the manager's actions become CRTP packets for the radio scheduler: queued commands
//!    (arm, take-off, land, stop, notify-setpoint-stop, recover) and streamed full-state
//!    setpoints;
//! 3. the scheduler's transmissions go out on the link until the period's end. On the `sim`
//!    link the far end is a [`CellRadio`] per simulated radio (16 drones each): the simulated
//!    drones, reached only through CRTP bytes on the simulated radio, all in one world that is
//!    stepped to the earliest radio clock before each exchange (see `SimBackend`);
//! 4. at [`RuntimeConfig::telemetry_hz`] a telemetry frame is published to the WebSocket
//!    clients (serialised once, shared), to the snapshot `GET /drones` reads, and to the
//!    recorder.
//!
//! Time: in [`Pace::RealTime`] the periods are paced to the wall clock (times a scale); in
//! [`Pace::Lockstep`] flight time only moves when asked ([`Request::Step`]): scripts and
//! tests get the same run for the same inputs, as fast as the machine goes.
//!
//! Telemetry of simulated drones is read from their flight code in-process (state, estimate,
//! setpoint, force estimate, battery sensor); link quality and link loss come from the radio
//! exchanges. Poses reach the simulated drones from the simulator's own mocap model, as
//! ext-pose CRTP packets.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use swarmdeck_firmware::{FlightState, Params, Quat};
use swarmdeck_protocol::commander::{FullState, MetaCommand, Setpoint as WireSetpoint};
use swarmdeck_protocol::console::{
    Aabb, ApiError, Command, CommandReply, DroneState, ErrorCode, Event, EventKind, FlightStatus,
    ReplayControl, ReplayStatus, Scene, ServerMessage, Severity, TelemetryFrame,
};
use swarmdeck_protocol::high_level::{HighLevel, TakeoffLand};
use swarmdeck_protocol::supervisor::SupervisorCommand;
use swarmdeck_protocol::{Downlink, RawPacket, Uplink};
use swarmdeck_sim::radio::{LinkConditions, RadioAddress as SimAddress, RadioConfig};
use swarmdeck_sim::{DroneSpawn, MocapLink, World, WorldConfig};
use tokio::sync::{broadcast, mpsc, oneshot, watch};

use crate::link::sim::{SimChannel, SimLink};
use crate::link::sim_world::{CellRadio, address, step_world_to};
use crate::link::{DataRate, Delivery, Link, RadioAddress};
use crate::radio_scheduler::{RadioScheduler, SchedulerConfig, Target};
use crate::real::RealBackend;
use crate::record::{Recording, ReplayItem, Replayer};
use crate::swarm::{Action, Observed, SwarmConfig, SwarmManager};

/// How flight time relates to the wall clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// Paced to the wall clock, times `scale` (1 = real time).
    RealTime {
        /// Flight seconds per wall second.
        scale: f64,
    },
    /// Flight time moves only on [`Request::Step`].
    Lockstep,
}

/// Settings of the runtime.
#[derive(Debug, Clone)]
pub struct RuntimeConfig {
    /// Simulated drones.
    pub drones: usize,
    /// Simulator seed.
    pub seed: u64,
    /// Grid spacing of the drones on the floor [m].
    pub spacing_m: f32,
    /// The manager's settings (geofence and all).
    pub swarm: SwarmConfig,
    /// Obstacles of the scene.
    pub obstacles: Vec<Aabb>,
    /// Pacing.
    pub pace: Pace,
    /// Control periods per second [Hz] (setpoint streaming rate).
    pub control_hz: f64,
    /// Telemetry frames per second [Hz].
    pub telemetry_hz: f64,
    /// A drone whose radio has not acknowledged anything for this long is "link lost" [s].
    pub link_timeout_s: f64,
    /// Events kept for new clients.
    pub event_history: usize,
    /// The simulated world (plant truth, sensors, air, radio): `swarmdeck --world FILE` and
    /// `--set`. Each simulated radio's world takes its own seed from [`Self::seed`].
    pub world: WorldConfig,
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        Self {
            drones: 8,
            seed: 1,
            spacing_m: 0.6,
            swarm: SwarmConfig::default(),
            obstacles: Vec::new(),
            pace: Pace::RealTime { scale: 1.0 },
            control_hz: 50.0,
            telemetry_hz: 30.0,
            link_timeout_s: 0.5,
            event_history: 200,
            world: WorldConfig::default(),
        }
    }
}

/// One log line per swarm event (`RUST_LOG=info` shows them all; warnings and errors, such as
/// link or mocap loss, show at the default level).
fn log_event(event: &Event) {
    let drone = event.drone.map_or(-1, i64::from);
    // `?` formats the kind only when the line is written.
    match event.severity {
        Severity::Info => {
            tracing::info!(t_s = event.t_s, drone, kind = ?event.kind, "{}", event.message)
        }
        Severity::Warning => {
            tracing::warn!(t_s = event.t_s, drone, kind = ?event.kind, "{}", event.message)
        }
        Severity::Error => {
            tracing::error!(t_s = event.t_s, drone, kind = ?event.kind, "{}", event.message)
        }
    }
}

/// Most simulated drones one runtime runs.
pub const MAX_SIM_DRONES: usize = 2000;

/// Room kept between the spawn grid and a geofence grown to hold it
/// ([`RuntimeConfig::fit_geofence_to_spawns`]) [m].
pub const SPAWN_GEOFENCE_MARGIN_M: f32 = 1.0;

/// Where the simulated drones stand at start, `(x, y)` [m]: a square grid centred on the
/// origin, `spacing_m` apart, row by row.
pub fn spawn_grid_m(drones: usize, spacing_m: f32) -> Vec<[f32; 2]> {
    let cols = (drones as f64).sqrt().ceil() as usize;
    let rows = drones.div_ceil(cols.max(1));
    (0..drones)
        .map(|i| {
            let (r, c) = (i / cols, i % cols);
            [
                (c as f32 - (cols as f32 - 1.0) / 2.0) * spacing_m,
                (r as f32 - (rows as f32 - 1.0) / 2.0) * spacing_m,
            ]
        })
        .collect()
}

impl RuntimeConfig {
    /// Widens the geofence in x and y, where needed, so that the spawn grid of the simulated
    /// drones lies inside it with [`SPAWN_GEOFENCE_MARGIN_M`] to spare: what the CLI does when
    /// no geofence is configured, so that the default scene flies every drone it spawns. A
    /// geofence that already holds the grid is kept as it is.
    pub fn fit_geofence_to_spawns(&mut self) {
        let g = &mut self.swarm.geofence;
        for [x, y] in spawn_grid_m(self.drones, self.spacing_m) {
            for (k, v) in [(0, x), (1, y)] {
                g.min_m[k] = g.min_m[k].min(v - SPAWN_GEOFENCE_MARGIN_M);
                g.max_m[k] = g.max_m[k].max(v + SPAWN_GEOFENCE_MARGIN_M);
            }
        }
    }
}

/// Why the runtime could not start.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// A setting out of range.
    #[error("{0}")]
    Config(String),
    /// The simulator refused its configuration.
    #[error("simulator: {0}")]
    Sim(String),
}

/// Fault injection into the simulator (sim link only), for tests and drills.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct SimFault {
    /// The drone.
    pub drone: u32,
    /// Take the drone out of radio range (`true`) or back (`false`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_lost: Option<bool>,
    /// Hide the drone from the mocap (`true`) or show it again.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mocap_lost: Option<bool>,
    /// Battery voltage offset, to drill low-battery behaviour [V] (negative: lower).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub battery_offset_v: Option<f32>,
}

/// What the API asks of the runtime.
#[derive(Debug)]
pub enum Request {
    /// A command for a selection (all when `None`).
    Command {
        /// The selection.
        drones: Option<Vec<u32>>,
        /// The command.
        command: Command,
        /// The answer.
        reply: oneshot::Sender<Result<CommandReply, ApiError>>,
    },
    /// Lockstep only: run `seconds` of flight time, answer the flight time reached [s].
    Step {
        /// How long [s].
        seconds: f64,
        /// The answer.
        reply: oneshot::Sender<Result<f64, ApiError>>,
    },
    /// Replay controls (replay mode only).
    Replay {
        /// What to do.
        control: ReplayControl,
        /// The new replay state.
        reply: oneshot::Sender<Result<ReplayStatus, ApiError>>,
    },
    /// Simulator truth, for tests that check outcomes in the world itself.
    Truth {
        /// The answer.
        reply: oneshot::Sender<Vec<Truth>>,
    },
    /// Inject a fault into the simulator.
    Fault {
        /// The fault.
        fault: SimFault,
        /// The answer.
        reply: oneshot::Sender<Result<(), ApiError>>,
    },
}

/// One simulated drone as the simulator knows it (not as it reports itself).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// Flight time [s].
    pub t_s: f64,
    /// Position (world) [m].
    pub position_m: [f32; 3],
    /// Velocity (world) [m/s].
    pub velocity_m_s: [f32; 3],
    /// Any motor driven.
    pub motors_on: bool,
    /// Touching another drone in the latest physics step.
    pub drone_contact: bool,
}

/// The state the API reads without asking the runtime.
#[derive(Debug, Clone, Default)]
pub struct Snapshot {
    /// Flight time [s].
    pub t_s: f64,
    /// Every drone.
    pub drones: Vec<DroneState>,
    /// Drones not ready to take off (no pose or no link), as the swarm manager last saw them
    /// (what `GET /health` reports: once it is empty, a take-off is not refused for that).
    pub not_ready: Vec<u32>,
}

/// What the runtime shares with the API.
#[derive(Debug, Clone)]
pub struct Hub {
    /// Requests to the runtime.
    pub requests: mpsc::Sender<Request>,
    /// The latest snapshot.
    pub snapshot: watch::Receiver<Arc<Snapshot>>,
    /// Telemetry frames, serialised as [`ServerMessage::Telemetry`] JSON (slow receivers lose
    /// old frames: the channel keeps only the newest few).
    pub telemetry: broadcast::Sender<Arc<str>>,
    /// Events, serialised as [`ServerMessage::Event`] JSON.
    pub events: broadcast::Sender<Arc<str>>,
    /// The last events, for new clients.
    pub recent_events: Arc<Mutex<VecDeque<Event>>>,
    /// The static scene.
    pub scene: Scene,
    /// The pacing.
    pub pace: Pace,
    /// The replay state, when the server replays a recording instead of flying.
    pub replay: Arc<Mutex<Option<ReplayStatus>>>,
    /// Link and mocap statistics, updated every second (`GET /api/v1/stats`).
    pub stats: Arc<Mutex<serde_json::Value>>,
}

/// Telemetry frames buffered per WebSocket client before old ones are dropped.
pub const TELEMETRY_BUFFER: usize = 4;
/// Events buffered per client.
pub const EVENT_BUFFER: usize = 1024;

impl Hub {
    /// Sends a command and waits for its answer.
    pub async fn command(
        &self,
        drones: Option<Vec<u32>>,
        command: Command,
    ) -> Result<CommandReply, ApiError> {
        let (tx, rx) = oneshot::channel();
        self.requests
            .send(Request::Command {
                drones,
                command,
                reply: tx,
            })
            .await
            .map_err(|_| stopped())?;
        rx.await.map_err(|_| stopped())?
    }

    /// Lockstep: runs `seconds` of flight time.
    pub async fn step(&self, seconds: f64) -> Result<f64, ApiError> {
        let (tx, rx) = oneshot::channel();
        self.requests
            .send(Request::Step { seconds, reply: tx })
            .await
            .map_err(|_| stopped())?;
        rx.await.map_err(|_| stopped())?
    }

    /// Simulator truth of every drone.
    pub async fn truth(&self) -> Result<Vec<Truth>, ApiError> {
        let (tx, rx) = oneshot::channel();
        self.requests
            .send(Request::Truth { reply: tx })
            .await
            .map_err(|_| stopped())?;
        rx.await.map_err(|_| stopped())
    }

    /// Replay controls.
    pub async fn replay(&self, control: ReplayControl) -> Result<ReplayStatus, ApiError> {
        let (tx, rx) = oneshot::channel();
        self.requests
            .send(Request::Replay { control, reply: tx })
            .await
            .map_err(|_| stopped())?;
        rx.await.map_err(|_| stopped())?
    }

    /// The replay state, if replaying.
    pub fn replay_status(&self) -> Option<ReplayStatus> {
        self.replay.lock().ok().and_then(|r| r.clone())
    }

    /// Injects a simulator fault.
    pub async fn fault(&self, fault: SimFault) -> Result<(), ApiError> {
        let (tx, rx) = oneshot::channel();
        self.requests
            .send(Request::Fault { fault, reply: tx })
            .await
            .map_err(|_| stopped())?;
        rx.await.map_err(|_| stopped())?
    }
}

fn stopped() -> ApiError {
    ApiError::new(ErrorCode::InvalidState, "the flight runtime has stopped")
}

/// Most simulated drones on one simulated radio. A larger swarm gets several radios (as a
/// real one would: one Crazyradio carries about 1000 packets/s), each with its own channel,
/// clock, link and scheduler; all the drones share one world, so drones of different radios
/// collide with (and feel) each other.
pub const DRONES_PER_RADIO: usize = 16;

/// The simulated swarm: one world with every drone, and one [`Cell`] per simulated radio.
///
/// Virtual time: each radio's exchanges are timed by its own medium, so the radios' clocks
/// drift apart by up to one exchange. The radios take turns, earliest clock first (ties by
/// radio index, so a seed gives the same run), and before each turn the world is stepped to
/// that clock: a radio's exchange starts with the world within half a physics step of the
/// exchange's start, the bytes it carried reach the flight code then, and no radio ever sees
/// drones from the future (the world never runs ahead of the earliest radio) or from more than
/// one physics step in the past.
struct SimBackend {
    /// Boxed: a world is large, and `Backend` holds either this or the real links.
    world: Box<World>,
    cells: Vec<Cell>,
}

impl SimBackend {
    fn new(config: &RuntimeConfig) -> Result<Self, RuntimeError> {
        let n = config.drones;
        let g = config.swarm.geofence;
        let grid = spawn_grid_m(n, config.spacing_m);
        if let Some((i, [x, y])) = grid
            .iter()
            .enumerate()
            .find(|(_, p)| !g.contains([p[0], p[1], g.min_m[2]]))
        {
            return Err(RuntimeError::Config(format!(
                "drone {i} would stand at ({x:.2}, {y:.2}) m, outside the geofence \
                 ({:.1}..{:.1}, {:.1}..{:.1}) m: widen the geofence or fly fewer drones",
                g.min_m[0], g.max_m[0], g.min_m[1], g.max_m[1]
            )));
        }
        let spawns: Vec<DroneSpawn> = grid
            .iter()
            .map(|&[x, y]| DroneSpawn::on_ground(x, y).with_params(Params::full()))
            .collect();
        // Drone i keeps the random properties, noise and radio id it had when each radio had
        // its own world (radio k's seeded `seed + k`, the drone its index on the radio).
        let streams: Vec<(u64, usize)> = (0..n)
            .map(|i| {
                let (k, j) = Self::split(i);
                (config.seed.wrapping_add(k as u64), j)
            })
            .collect();
        let world_config = WorldConfig {
            seed: config.seed,
            ..config.world.clone()
        };
        let mut world = World::with_drone_streams(world_config, &spawns, &streams)
            .map_err(|e| RuntimeError::Sim(e.to_string()))?;
        world.set_mocap_link(MocapLink::Crtp);
        let cells = (0..n.div_ceil(DRONES_PER_RADIO))
            .map(|k| {
                let first = k * DRONES_PER_RADIO;
                Cell::new(k, first, DRONES_PER_RADIO.min(n - first))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            world: Box::new(world),
            cells,
        })
    }

    fn split(i: usize) -> (usize, usize) {
        (i / DRONES_PER_RADIO, i % DRONES_PER_RADIO)
    }

    fn truth(&self, t_s: f64) -> Vec<Truth> {
        (0..self.world.drone_count())
            .filter_map(|i| self.world.ground_truth(i))
            .map(|g| Truth {
                t_s,
                position_m: g.position_m.to_array(),
                velocity_m_s: g.velocity_m_s.to_array(),
                motors_on: g.motor_pwm.iter().any(|&p| p > 0),
                drone_contact: g.drone_contact,
            })
            .collect()
    }

    /// Runs every radio, and the world with them, until flight time `end_us` [µs]; returns the
    /// downlink packets that came back (by drone index).
    async fn run_until(&mut self, end_us: u64, downlink: &mut Vec<(usize, RawPacket)>) {
        let mut turns: BinaryHeap<Reverse<(u64, usize)>> = self
            .cells
            .iter()
            .enumerate()
            .map(|(k, c)| Reverse((c.now_us(), k)))
            .filter(|&Reverse((now, _))| now < end_us)
            .collect();
        while let Some(Reverse((now, k))) = turns.pop() {
            step_world_to(&mut self.world, now);
            let cell = &mut self.cells[k];
            cell.link.radio_mut().refill(&mut self.world);
            cell.turn(end_us, downlink).await;
            cell.link.radio_mut().deliver(&mut self.world);
            let now = cell.now_us();
            if now < end_us {
                turns.push(Reverse((now, k)));
            }
        }
        step_world_to(&mut self.world, end_us);
    }

    fn send(&mut self, i: usize, action: &Action) {
        let (k, j) = Self::split(i);
        if let Some(cell) = self.cells.get_mut(k) {
            cell.send(j, action);
        }
    }

    fn observe(&mut self, i: usize, link_timeout_us: u64) -> (Observed, DroneState) {
        let (k, j) = Self::split(i);
        let (o, mut s) = self.cells[k].observe(j, &self.world, link_timeout_us);
        s.id = i as u32;
        s.name = format!("cf{i}");
        (o, s)
    }

    fn fault(&mut self, f: &SimFault) -> Result<(), ApiError> {
        let (k, j) = Self::split(f.drone as usize);
        match self.cells.get_mut(k) {
            Some(cell) => cell.fault(
                &SimFault {
                    drone: j as u32,
                    ..*f
                },
                &mut self.world,
            ),
            None => Err(ApiError::new(
                ErrorCode::UnknownDrone,
                format!("no drone with id {}", f.drone),
            )),
        }
    }

    fn unknown_downlink(&mut self) {
        if let Some(c) = self.cells.first_mut() {
            c.unknown_downlink += 1;
        }
    }
}

/// Where the drones are.
enum Backend {
    /// The simulated swarm.
    Sim(SimBackend),
    /// Real drones over real links.
    Real(RealBackend),
}

/// One simulated radio and its drones (the world's drones `first..first + n`): the link, its
/// scheduler and the drones' addresses on it.
struct Cell {
    link: SimLink<CellRadio>,
    scheduler: RadioScheduler,
    addresses: Vec<RadioAddress>,
    /// World index of the radio's drone 0.
    first: usize,
    battery_offset_v: Vec<f32>,
    /// Downlink packets that were not understood (counted, dropped).
    unknown_downlink: u64,
}

impl Cell {
    /// Radio `k`, for the world's drones `first..first + n`.
    fn new(k: usize, first: usize, n: usize) -> Result<Self, RuntimeError> {
        let radio = CellRadio::new(first, n, RadioConfig::default())
            .map_err(|e| RuntimeError::Sim(e.to_string()))?;
        let link = SimLink::new(
            radio,
            SimChannel {
                channel: (80 + 2 * k % 45) as u8,
                rate: DataRate::Mbps2,
            },
        );
        let mut scheduler = RadioScheduler::new(SchedulerConfig::default())
            .map_err(|e| RuntimeError::Config(e.to_string()))?;
        let addresses: Vec<RadioAddress> = (0..n).map(address).collect();
        for &a in &addresses {
            scheduler
                .add_drone(a)
                .map_err(|e| RuntimeError::Config(e.to_string()))?;
        }
        Ok(Self {
            link,
            scheduler,
            addresses,
            first,
            battery_offset_v: vec![0.0; n],
            unknown_downlink: 0,
        })
    }

    fn now_us(&self) -> u64 {
        self.link.radio().now_us()
    }

    /// One turn of the radio, before flight time `end_us` [µs]: its scheduler's next
    /// transmission, or, with nothing due, idle until the scheduler's next event (at most
    /// `end_us`). The downlink packets that came back go to `downlink` (by world index).
    async fn turn(&mut self, end_us: u64, downlink: &mut Vec<(usize, RawPacket)>) {
        let now = self.now_us();
        let Some(tx) = self.scheduler.next(now) else {
            let next = self
                .scheduler
                .next_event_us(now)
                .unwrap_or(end_us)
                .clamp(now + 1, end_us.max(now + 1));
            self.link.radio_mut().idle_to(next);
            return;
        };
        let delivery = match tx.target {
            Target::Broadcast => match self.link.broadcast(tx.packet).await {
                Ok(()) => Delivery::Sent,
                Err(_) => Delivery::Lost { retries: 0 },
            },
            Target::Unicast(to) => match self.link.send(to, tx.packet).await {
                Ok(d) => d,
                Err(_) => Delivery::Lost { retries: 0 },
            },
        };
        let done = self.now_us();
        if let Some((addr, packet)) = self.scheduler.complete(tx.ticket, delivery, done)
            && let Some(j) = self.addresses.iter().position(|&a| a == addr)
        {
            downlink.push((self.first + j, packet));
        }
    }

    fn send(&mut self, i: usize, action: &Action) {
        let Some(&addr) = self.addresses.get(i) else {
            return;
        };
        let packets = encode_action(action);
        if action.is_streamed() {
            // A streamed setpoint replaces the previous one; nothing to queue.
            if let Some(p) = packets.into_iter().next() {
                let _ = self.scheduler.set_setpoint(addr, p);
            }
            return;
        }
        if matches!(
            action,
            Action::EmergencyStop | Action::StopStreaming | Action::Land
        ) {
            // A newer order makes the undelivered setpoint moot.
            let _ = self.scheduler.clear_setpoint(addr);
        }
        for p in packets {
            // A full queue means the link is gone; the drone's watchdogs take over.
            let _ = self.scheduler.queue_command(addr, p);
        }
    }

    /// Drone `i` of this radio as the manager and the clients see it, read from `world`.
    fn observe(&self, i: usize, world: &World, link_timeout_us: u64) -> (Observed, DroneState) {
        let now = self.now_us();
        let addr = self.addresses[i];
        let metrics = self.scheduler.metrics(addr).cloned().unwrap_or_default();
        let offset = self.battery_offset_v[i];
        let w = self.first + i;
        let (fw_t, state) = match world.firmware(w) {
            Some(fw) => (fw.telemetry(), fw.state()),
            None => (Default::default(), FlightState::Idle),
        };
        let power = world
            .last_tick_input(w)
            .map(|t| t.power)
            .unwrap_or_default();
        let position_m = world
            .crtp(w)
            .map(|c| c.reported_position_m().to_array())
            .unwrap_or_default();
        let link_ok = metrics
            .last_ack_us
            .is_some_and(|t| now.saturating_sub(t) <= link_timeout_us);
        let mocap_ok = fw_t.pose_age_ticks < 100;
        let q: Quat = fw_t.world_from_body;
        let yaw = q.to_euler_zyx().2;
        let status = if !link_ok && metrics.unicast_sent > 0 {
            FlightStatus::Unreachable
        } else {
            flight_status(state)
        };
        let battery_v = power.battery_v + offset;
        let observed = Observed {
            position_m,
            yaw_rad: yaw,
            status: flight_status(state),
            battery_v,
            mocap_ok,
            link_ok: link_ok || metrics.unicast_sent == 0,
        };
        let drone = DroneState {
            id: i as u32,
            name: format!("cf{i}"),
            status,
            activity: Default::default(),
            position_m,
            velocity_m_s: fw_t.velocity_m_s.to_array(),
            attitude_wxyz: [q.w, q.x, q.y, q.z],
            setpoint_m: fw_t.setpoint_raw_m.to_array(),
            force_n: fw_t.force_estimate_n.to_array(),
            thrust_n: fw_t.thrust_n,
            battery_v,
            current_a: power.current_a,
            link_quality_pct: metrics.link_quality_pct.map(|q| q as f32),
            mocap_ok,
            waypoint_index: None,
            no_force_estimate: false,
        };
        (observed, drone)
    }

    /// Injects `f` (its drone an index on this radio) into the radio and into `world`.
    fn fault(&mut self, f: &SimFault, world: &mut World) -> Result<(), ApiError> {
        let i = f.drone as usize;
        if i >= self.addresses.len() {
            return Err(ApiError::new(
                ErrorCode::UnknownDrone,
                format!("no drone with id {}", f.drone),
            ));
        }
        if let Some(v) = f.battery_offset_v
            && !(v.is_finite() && v.abs() <= 2.0)
        {
            return Err(ApiError::new(
                ErrorCode::InvalidValue,
                "battery_offset_v must be within ±2 V",
            ));
        }
        if let Some(lost) = f.link_lost {
            let addr = SimAddress::from_bytes(self.addresses[i].0);
            let cond = LinkConditions {
                in_range: !lost,
                ..LinkConditions::default()
            };
            self.link
                .radio_mut()
                .radio_mut()
                .set_link(addr, cond)
                .map_err(|e| ApiError::new(ErrorCode::InvalidState, e.to_string()))?;
        }
        if let Some(lost) = f.mocap_lost {
            world
                .set_mocap_occluded(self.first + i, lost)
                .map_err(|e| ApiError::new(ErrorCode::InvalidState, e.to_string()))?;
        }
        if let Some(v) = f.battery_offset_v {
            self.battery_offset_v[i] = v;
        }
        Ok(())
    }
}

/// The CRTP packets of an action, in order: take-off is arm then a high-level take-off to the
/// absolute height; land is the high-level land (the drone descends until it detects the
/// landing); emergency stop and reset are the supervisor's; a setpoint is a full-state setpoint
/// (heading as a yaw quaternion).
pub fn encode_action(action: &Action) -> Vec<RawPacket> {
    let hl = |height_m: f32| TakeoffLand {
        group_mask: 0,
        height_m,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s: 2.0,
    };
    let packets: Vec<Uplink> = match action {
        Action::Takeoff { height_m } => vec![
            Uplink::Supervisor(SupervisorCommand::Arm(true)),
            Uplink::HighLevel(HighLevel::Takeoff(hl(*height_m))),
        ],
        Action::Land => vec![Uplink::HighLevel(HighLevel::Land(hl(0.0)))],
        Action::EmergencyStop => vec![Uplink::Supervisor(SupervisorCommand::EmergencyStop)],
        Action::Reset => vec![Uplink::Supervisor(SupervisorCommand::Recover)],
        Action::StopStreaming => vec![Uplink::Meta(MetaCommand::NotifySetpointsStop {
            remain_valid_ms: 0,
        })],
        Action::Setpoint(p) => {
            let half = p.yaw_rad * 0.5;
            let quat = [0.0, 0.0, half.sin(), half.cos()];
            let fs = FullState::from_si(
                p.position_m,
                p.velocity_m_s,
                p.acceleration_m_s2,
                quat,
                [0.0; 3],
            );
            vec![Uplink::Setpoint(WireSetpoint::FullState(fs))]
        }
    };
    packets.iter().map(Uplink::encode).collect()
}

/// The console's name for a firmware state.
pub fn flight_status(state: FlightState) -> FlightStatus {
    match state {
        FlightState::Idle => FlightStatus::Idle,
        FlightState::TakingOff => FlightStatus::TakingOff,
        FlightState::Flying => FlightStatus::Flying,
        FlightState::Landing => FlightStatus::Landing,
        FlightState::Landed => FlightStatus::Landed,
        FlightState::CollisionReaction => FlightStatus::CollisionReaction,
        FlightState::FailsafeDescent => FlightStatus::FailsafeDescent,
        FlightState::EmergencyStop => FlightStatus::EmergencyStop,
    }
}

/// Something that wants every frame, command and event (the recorder).
pub trait Observer: Send {
    /// A telemetry frame.
    fn telemetry(&mut self, frame: &TelemetryFrame);
    /// An accepted command.
    fn command(&mut self, t_s: f64, drones: &[u32], command: &Command);
    /// An event.
    fn event(&mut self, event: &Event);
}

/// The runtime: build it with [`Runtime::new`], take its [`Hub`], then `run` it in a task.
pub struct Runtime {
    config: RuntimeConfig,
    backend: Backend,
    manager: SwarmManager,
    requests: mpsc::Receiver<Request>,
    snapshot: watch::Sender<Arc<Snapshot>>,
    hub: Hub,
    observers: Vec<Box<dyn Observer>>,
    t_s: f64,
    next_telemetry_s: f64,
    seq: u64,
    observed: Vec<Observed>,
    states: Vec<DroneState>,
    /// Replaying a recording instead of flying.
    replayer: Option<Replayer>,
    /// When the replay state was last broadcast [s of flight time].
    replay_published_s: f64,
}

impl std::fmt::Debug for Runtime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Runtime")
            .field("drones", &self.config.drones)
            .field("t_s", &self.t_s)
            .finish()
    }
}

fn wall_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0)
}

impl Runtime {
    /// Builds the simulated swarm and the manager.
    pub fn new(config: RuntimeConfig) -> Result<Self, RuntimeError> {
        Self::build(config, None)
    }

    /// Flies real drones over `real`'s links (`config.drones` is taken from it). Needs
    /// [`Pace::RealTime`] at scale 1.
    pub fn with_real(mut config: RuntimeConfig, real: RealBackend) -> Result<Self, RuntimeError> {
        if config.pace != (Pace::RealTime { scale: 1.0 }) {
            return Err(RuntimeError::Config(
                "real drones fly in real time (no lockstep, no time scale)".to_owned(),
            ));
        }
        config.drones = real.drone_count();
        Self::build(config, Some(real))
    }

    fn build(config: RuntimeConfig, real: Option<RealBackend>) -> Result<Self, RuntimeError> {
        if config.drones == 0 || config.drones > MAX_SIM_DRONES {
            return Err(RuntimeError::Config(format!(
                "--drones {}: must be between 1 and {MAX_SIM_DRONES}",
                config.drones
            )));
        }
        for (name, hz) in [
            ("control", config.control_hz),
            ("telemetry", config.telemetry_hz),
        ] {
            if !(hz.is_finite() && (1.0..=500.0).contains(&hz)) {
                return Err(RuntimeError::Config(format!(
                    "{name} rate {hz} Hz: must be between 1 and 500 Hz"
                )));
            }
        }
        if let Pace::RealTime { scale } = config.pace
            && !(scale.is_finite() && scale > 0.0 && scale <= 100.0)
        {
            return Err(RuntimeError::Config(format!(
                "time scale {scale}: must be in (0, 100]"
            )));
        }
        let g = config.swarm.geofence;
        if !(0..3)
            .all(|k| g.min_m[k].is_finite() && g.max_m[k].is_finite() && g.min_m[k] < g.max_m[k])
        {
            return Err(RuntimeError::Config(format!(
                "geofence {g:?}: min must be below max"
            )));
        }
        let backend = match real {
            None => Backend::Sim(SimBackend::new(&config)?),
            Some(r) => Backend::Real(r),
        };
        let ids: Vec<u32> = (0..config.drones as u32).collect();
        let manager = SwarmManager::new(config.swarm.clone(), &ids);
        let (req_tx, req_rx) = mpsc::channel(256);
        let (snap_tx, snap_rx) = watch::channel(Arc::new(Snapshot::default()));
        let (tel_tx, _) = broadcast::channel(TELEMETRY_BUFFER);
        let (ev_tx, _) = broadcast::channel(EVENT_BUFFER);
        let scene = Scene {
            geofence: config.swarm.geofence,
            obstacles: config.obstacles.clone(),
            manual_speed_m_s: config.swarm.manual_speed_m_s,
        };
        let hub = Hub {
            requests: req_tx,
            snapshot: snap_rx,
            telemetry: tel_tx,
            events: ev_tx,
            recent_events: Arc::new(Mutex::new(VecDeque::new())),
            scene,
            pace: config.pace,
            replay: Arc::new(Mutex::new(None)),
            stats: Arc::new(Mutex::new(serde_json::Value::Null)),
        };
        let mut rt = Self {
            manager,
            backend,
            requests: req_rx,
            snapshot: snap_tx,
            hub,
            observers: Vec::new(),
            t_s: 0.0,
            next_telemetry_s: 0.0,
            seq: 0,
            observed: Vec::new(),
            states: Vec::new(),
            replayer: None,
            replay_published_s: f64::NEG_INFINITY,
            config,
        };
        rt.observe_all();
        rt.publish_snapshot();
        Ok(rt)
    }

    /// Replays `recording` instead of flying: the telemetry and events of the recording go to
    /// the clients at their recorded pace, with play, pause and seek; commands are refused. The
    /// replay starts playing. Needs [`Pace::RealTime`].
    pub fn with_replay(mut self, recording: Recording) -> Result<Self, RuntimeError> {
        if self.config.pace == Pace::Lockstep {
            return Err(RuntimeError::Config(
                "a replay runs in real time, not lock-stepped".to_owned(),
            ));
        }
        let mut replayer = Replayer::new(recording);
        replayer.play();
        self.states = replayer
            .recording()
            .telemetry
            .first()
            .map(|f| f.drones.clone())
            .unwrap_or_default();
        self.set_replay_status(replayer.status());
        self.replayer = Some(replayer);
        self.publish_snapshot();
        Ok(self)
    }

    fn set_replay_status(&mut self, status: ReplayStatus) {
        if let Ok(mut r) = self.hub.replay.lock() {
            *r = Some(status.clone());
        }
        if let Ok(json) = serde_json::to_string(&ServerMessage::Replay { status }) {
            let _ = self.hub.events.send(Arc::from(json));
        }
    }

    /// One period of a replay: what the recording had in it.
    fn replay_period(&mut self, wall_dt_s: f64) {
        let Some(replayer) = self.replayer.as_mut() else {
            return;
        };
        let items = replayer.advance(wall_dt_s);
        let status = replayer.status();
        for item in items {
            match item {
                ReplayItem::Telemetry(frame) => {
                    self.t_s = frame.t_s;
                    self.states = frame.drones;
                    self.publish_telemetry();
                }
                ReplayItem::Event(event) => self.manager_event(event),
            }
        }
        // Every 0.25 s of replay, and once when it pauses (at its end, say).
        let moved = (status.position_s - self.replay_published_s).abs() >= 0.25;
        let unchanged = self.hub.replay_status().is_some_and(|s| s == status);
        if (moved || status.paused) && !unchanged {
            self.replay_published_s = status.position_s;
            self.set_replay_status(status);
        }
        self.publish_snapshot();
    }

    fn replay_control(&mut self, control: ReplayControl) -> Result<ReplayStatus, ApiError> {
        let Some(replayer) = self.replayer.as_mut() else {
            return Err(ApiError::new(
                ErrorCode::NotReplaying,
                "this server is flying, not replaying a recording (start it with --replay FILE)",
            ));
        };
        match control {
            ReplayControl::Play {} => replayer.play(),
            ReplayControl::Pause {} => replayer.pause(),
            ReplayControl::Seek { position_s } => replayer
                .seek(position_s)
                .map_err(|e| ApiError::new(ErrorCode::InvalidValue, e.to_string()))?,
        }
        let status = replayer.status();
        self.replay_published_s = status.position_s;
        self.set_replay_status(status.clone());
        // A seek shows its frame at once, even when paused.
        self.replay_period(0.0);
        Ok(status)
    }

    /// The handle the API uses.
    pub fn hub(&self) -> Hub {
        self.hub.clone()
    }

    /// Adds an observer (the recorder).
    pub fn add_observer(&mut self, observer: Box<dyn Observer>) {
        self.observers.push(observer);
    }

    /// Flight time [s].
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    fn period_s(&self) -> f64 {
        1.0 / self.config.control_hz
    }

    fn observe_all(&mut self) {
        let timeout_us = (self.config.link_timeout_s * 1e6) as u64;
        let n = self.config.drones;
        self.observed.clear();
        self.states.clear();
        for i in 0..n {
            let (o, mut s) = match &mut self.backend {
                Backend::Sim(b) => b.observe(i, timeout_us),
                Backend::Real(b) => b.observe(i, self.t_s),
            };
            if let Some((activity, setpoint, wp)) = self.manager.view(i) {
                s.activity = activity;
                if !matches!(activity, swarmdeck_protocol::console::Activity::Idle) {
                    s.setpoint_m = setpoint;
                }
                s.waypoint_index = wp;
            }
            self.observed.push(o);
            self.states.push(s);
        }
    }

    fn publish_snapshot(&mut self) {
        let snap = Snapshot {
            t_s: self.t_s,
            drones: self.states.clone(),
            not_ready: self.manager.not_ready(),
        };
        self.snapshot.send_replace(Arc::new(snap));
    }

    fn publish_events(&mut self) {
        for event in self.manager.drain_events() {
            self.manager_event(event);
        }
    }

    fn publish_stats(&mut self) {
        let drones: Vec<serde_json::Value> = self
            .states
            .iter()
            .map(|d| serde_json::json!({"id": d.id, "link_quality_pct": d.link_quality_pct, "mocap_ok": d.mocap_ok}))
            .collect();
        let stats = match &self.backend {
            Backend::Sim(b) => serde_json::json!({
                "t_s": self.t_s,
                "backend": "sim",
                "simulated_radios": b.cells.len(),
                "drones": drones,
            }),
            Backend::Real(b) => {
                let lat = b.latency();
                let m = b.mocap_stats();
                let (errors, last_error) = b.link_errors();
                let ms = |q: Option<u64>| q.map(|us| us as f64 / 1000.0);
                serde_json::json!({
                    "t_s": self.t_s,
                    "backend": "links",
                    "mocap_to_radio_ms": {
                        "p50": ms(lat.quantile_us(0.5)),
                        "p99": ms(lat.quantile_us(0.99)),
                        "max": ms(lat.quantile_us(1.0)),
                        "poses_sent": lat.count,
                    },
                    "mocap": {
                        "frames": m.frames, "rate_hz": m.rate_hz, "dropouts": m.dropouts,
                        "malformed": m.malformed, "unknown_bodies": m.unknown_bodies,
                        "last_frame_age_s": m.last_frame_age_s, "last_error": m.last_error,
                    },
                    "link_errors": errors,
                    "last_link_error": last_error,
                    "drones": drones,
                })
            }
        };
        if let Ok(mut s) = self.hub.stats.lock() {
            *s = stats;
        }
    }

    /// Runs one control period.
    pub async fn run_period(&mut self) {
        let dt = self.period_s();
        if self.replayer.is_some() {
            // Recorded time runs at the pace's scale, as flight time would.
            self.replay_period(dt);
            return;
        }
        let actions = self.manager.update(self.t_s, dt, &self.observed);
        for (i, a) in &actions {
            match &mut self.backend {
                Backend::Sim(b) => b.send(*i, a),
                Backend::Real(b) => b.send(*i, self.t_s, a, encode_action(a), a.is_streamed()),
            }
        }
        self.t_s += dt;
        let end_us = (self.t_s * 1e6).round() as u64;
        let mut downlink = Vec::new();
        match &mut self.backend {
            Backend::Sim(b) => b.run_until(end_us, &mut downlink).await,
            Backend::Real(b) => b.sync(&mut downlink),
        }
        for (i, packet) in downlink {
            self.downlink(i, &packet);
        }
        self.observe_all();
        if self.t_s + 1e-9 >= self.next_telemetry_s {
            self.next_telemetry_s += 1.0 / self.config.telemetry_hz;
            if self.next_telemetry_s < self.t_s {
                self.next_telemetry_s = self.t_s + 1.0 / self.config.telemetry_hz;
            }
            self.publish_telemetry();
        }
        self.publish_events();
        self.publish_snapshot();
        let whole = |t: f64| (t + 1e-9).floor();
        if whole(self.t_s) != whole(self.t_s - dt) {
            self.publish_stats();
        }
    }

    fn downlink(&mut self, i: usize, packet: &RawPacket) {
        match Downlink::decode(packet) {
            Ok(Downlink::HighLevel(reply)) if reply.errno != 0 => {
                let id = i as u32;
                let event = Event {
                    t_s: self.t_s,
                    drone: Some(id),
                    kind: EventKind::CommandRejected,
                    severity: Severity::Warning,
                    message: format!(
                        "drone {id} refused high-level command {} (errno {})",
                        reply.command, reply.errno
                    ),
                };
                self.manager_event(event);
            }
            Ok(_) => {}
            Err(_) => {
                if let Backend::Sim(b) = &mut self.backend {
                    b.unknown_downlink();
                }
            }
        }
    }

    /// Hands one event to the observers (the recorder), the live clients and the history new
    /// clients get (bounded by [`RuntimeConfig::event_history`] in every mode), and logs it.
    fn manager_event(&mut self, event: Event) {
        log_event(&event);
        for o in &mut self.observers {
            o.event(&event);
        }
        let msg = ServerMessage::Event {
            event: event.clone(),
        };
        if let Ok(json) = serde_json::to_string(&msg) {
            let _ = self.hub.events.send(Arc::from(json));
        }
        if let Ok(mut recent) = self.hub.recent_events.lock() {
            recent.push_back(event);
            while recent.len() > self.config.event_history {
                recent.pop_front();
            }
        }
    }

    fn publish_telemetry(&mut self) {
        let frame = TelemetryFrame {
            seq: self.seq,
            t_s: self.t_s,
            wall_us: wall_us(),
            drones: self.states.clone(),
        };
        self.seq += 1;
        for o in &mut self.observers {
            o.telemetry(&frame);
        }
        // Serialise only when someone listens.
        if self.hub.telemetry.receiver_count() > 0 {
            let msg = ServerMessage::Telemetry { frame };
            if let Ok(json) = serde_json::to_string(&msg) {
                let _ = self.hub.telemetry.send(Arc::from(json));
            }
        }
    }

    fn handle(
        &mut self,
        request: Request,
    ) -> Option<(f64, oneshot::Sender<Result<f64, ApiError>>)> {
        match request {
            Request::Command { reply, .. } if self.replayer.is_some() => {
                let _ = reply.send(Err(ApiError::new(
                    ErrorCode::InvalidState,
                    "replaying a recording: commands are not accepted",
                )));
                None
            }
            Request::Replay { control, reply } => {
                let _ = reply.send(self.replay_control(control));
                None
            }
            Request::Command {
                drones,
                command,
                reply,
            } => {
                let result = self.manager.command(self.t_s, drones.as_deref(), &command);
                if let Ok(r) = &result {
                    for o in &mut self.observers {
                        o.command(self.t_s, &r.drones, &command);
                    }
                }
                let _ = reply.send(result);
                self.publish_events();
                // `GET /drones` shows the new activity at once, also between lock-steps.
                self.observe_all();
                self.publish_snapshot();
                None
            }
            Request::Truth { reply } => {
                let truth = match &mut self.backend {
                    Backend::Sim(b) => b.truth(self.t_s),
                    Backend::Real(_) => Vec::new(),
                };
                let _ = reply.send(truth);
                None
            }
            Request::Fault { fault, reply } => {
                let _ = reply.send(match &mut self.backend {
                    Backend::Sim(b) => b.fault(&fault),
                    Backend::Real(b) => b.fault(),
                });
                None
            }
            Request::Step { seconds, reply } => {
                if self.config.pace != Pace::Lockstep {
                    let _ = reply.send(Err(ApiError::new(
                        ErrorCode::InvalidState,
                        "stepping needs a lock-stepped server (--pace lockstep)",
                    )));
                    return None;
                }
                if !(seconds.is_finite() && seconds > 0.0 && seconds <= 600.0) {
                    let _ = reply.send(Err(ApiError::new(
                        ErrorCode::InvalidValue,
                        "seconds must be in (0, 600]",
                    )));
                    return None;
                }
                Some((self.t_s + seconds, reply))
            }
        }
    }

    /// Runs until every [`Hub`] (and so every request sender) is gone or `shutdown` fires.
    pub async fn run(mut self, shutdown: impl std::future::Future<Output = ()>) {
        tokio::pin!(shutdown);
        match self.config.pace {
            Pace::RealTime { scale } => {
                let period = Duration::from_secs_f64(self.period_s() / scale);
                let mut ticker = tokio::time::interval(period);
                ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
                loop {
                    tokio::select! {
                        _ = &mut shutdown => break,
                        req = self.requests.recv() => match req {
                            Some(r) => {
                                if let Some((_, reply)) = self.handle(r) {
                                    let _ = reply.send(Err(ApiError::new(ErrorCode::InvalidState, "not lock-stepped")));
                                }
                            }
                            None => break,
                        },
                        _ = ticker.tick() => self.run_period().await,
                    }
                }
            }
            Pace::Lockstep => loop {
                tokio::select! {
                    _ = &mut shutdown => break,
                    req = self.requests.recv() => match req {
                        Some(r) => {
                            if let Some((until, reply)) = self.handle(r) {
                                let started = Instant::now();
                                while self.t_s + 1e-9 < until {
                                    self.run_period().await;
                                    // Let the API and the WebSocket writers run between periods.
                                    if started.elapsed() > Duration::from_millis(20) {
                                        tokio::task::yield_now().await;
                                    }
                                }
                                let _ = reply.send(Ok(self.t_s));
                            }
                        }
                        None => break,
                    },
                }
            },
        }
    }
}
