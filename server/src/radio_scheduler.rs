//! The radio scheduler: for one radio, what to transmit next.
//!
//! Pure logic, time passed in (`now_us`, microseconds on any monotonic clock), no I/O: the
//! caller asks [`RadioScheduler::next`] for a [`Transmission`], puts it on its link, and
//! reports the outcome with [`RadioScheduler::complete`]. One transmission is in flight at a
//! time (the Crazyradio is stop-and-wait).
//!
//! Traffic, by class:
//! - **poses**: the newest mocap pose per drone, packed into broadcast packets
//!   ([`Localization::ExtPositionPacked`], 4 per packet, or [`Localization::ExtPosePacked`],
//!   2 per packet). A drone's pose is sent at most once; a newer one replaces an unsent one
//!   (never queued), and one older than [`SchedulerConfig::pose_max_age_us`] is dropped.
//!   Drones are picked least-recently-sent first, so a swarm larger than the airtime allows
//!   degrades evenly (every drone's rate drops) instead of starving some.
//! - **commands**: per drone, a FIFO of unicast packets that must arrive (retried when not
//!   acked, up to [`SchedulerConfig::command_max_attempts`]), and one streamed setpoint slot
//!   where the newest replaces the old.
//! - **telemetry**: null-packet polls (the drone's packets ride in acks) at
//!   [`SchedulerConfig::telemetry_poll_hz`] per drone, sooner while a drone has more to say.
//!   Any acked unicast counts as a poll.
//!
//! Arbitration: each class has a reserved share of the airtime (commands, telemetry, and
//! poses the rest), kept as a token bucket (refilled at the share, holding at most 10 ms of
//! it, or one packet). A class with work and tokens for its next packet goes first, in the
//! order commands, poses, telemetry, and pays with its tokens. When no class with work has
//! tokens, the radio is not left idle: any class with work goes, in the same order, free of
//! charge, except that a telemetry poll waits when it would make a pending pose miss its
//! deadline (the drone's next mocap sample, from its sample interval). So telemetry gets its
//! share and no more while poses need the radio, and everything it can get when they do not.
//!
//! Airtime: every transmission costs its modelled airtime ([`Airtime`]) divided by
//! [`SchedulerConfig::budget_fraction`]; the scheduler issues nothing until the radio's
//! modelled time is free, so it never plans more than the radio can carry.

use std::collections::{HashMap, VecDeque};

use swarmdeck_protocol::localization::{Localization, PackedPose, PackedPosition};
use swarmdeck_protocol::{BoundedVec, RawPacket, Uplink, compress_quat};

use crate::link::{Delivery, RadioAddress, null_packet};

/// How poses are packed into broadcasts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseEncoding {
    /// Position only, 4 drones per packet (port 6 channel 2).
    PackedPosition,
    /// Position and attitude, 2 drones per packet (port 6 channel 1 type 9). Drones whose pose
    /// has no attitude go in position packets.
    PackedPose,
}

impl PoseEncoding {
    /// Drones per packet.
    pub fn per_packet(self) -> usize {
        match self {
            Self::PackedPosition => 4,
            Self::PackedPose => 2,
        }
    }
}

/// Modelled airtime of one transmission, including USB transfers and ack turnaround [µs].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Airtime {
    /// An acked unicast packet (setpoint or command).
    pub unicast_us: u32,
    /// A null-packet poll.
    pub poll_us: u32,
    /// A broadcast packet (no ack).
    pub broadcast_us: u32,
    /// Each retransmission of an unacked unicast.
    pub retry_us: u32,
}

impl Default for Airtime {
    /// ≈ 1,000 packets/s per Crazyradio at 2 Mbit/s for every kind of packet (the figure
    /// usually quoted; it is set by the two USB transfers, not the air), and 500 µs (ARD for a
    /// 32-byte ack) per retry.
    fn default() -> Self {
        Self {
            unicast_us: 1000,
            poll_us: 1000,
            broadcast_us: 1000,
            retry_us: 500,
        }
    }
}

/// Scheduler settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SchedulerConfig {
    /// How poses are packed.
    pub pose_encoding: PoseEncoding,
    /// Airtime model.
    pub airtime: Airtime,
    /// Fraction of the radio's time the scheduler may fill, (0, 1].
    pub budget_fraction: f64,
    /// Share of the airtime reserved for commands and setpoints when they have work, [0, 1].
    pub command_share: f64,
    /// Share reserved for telemetry polls, [0, 1]; poses get the rest.
    pub telemetry_share: f64,
    /// Polls per drone per second when nothing else is sent to it [Hz]; 0 = no polling.
    pub telemetry_poll_hz: f64,
    /// Poses older than this are dropped instead of sent [µs].
    pub pose_max_age_us: u64,
    /// Attempts (each with the radio's own retries) before a command is dropped.
    pub command_max_attempts: u8,
    /// Most commands queued per drone.
    pub command_queue_len: usize,
}

impl Default for SchedulerConfig {
    fn default() -> Self {
        Self {
            pose_encoding: PoseEncoding::PackedPosition,
            airtime: Airtime::default(),
            budget_fraction: 1.0,
            command_share: 0.2,
            telemetry_share: 0.1,
            telemetry_poll_hz: 10.0,
            // The firmware levels out after 200 ms without poses; a pose this old is useless.
            pose_max_age_us: 50_000,
            command_max_attempts: 10,
            command_queue_len: 32,
        }
    }
}

/// Errors of the scheduler's inputs.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SchedulerError {
    /// A setting is out of range.
    #[error("invalid scheduler setting: {0}")]
    InvalidConfig(&'static str),
    /// Two drones on one radio would have the same id in packed poses (last address byte).
    #[error("drone {new} has the same pose id {id:#04x} as drone {existing} on this radio")]
    DuplicateId {
        /// The drone being added.
        new: RadioAddress,
        /// The drone already there.
        existing: RadioAddress,
        /// The shared last byte.
        id: u8,
    },
    /// No drone with this address on this radio.
    #[error("no drone {0} on this radio")]
    UnknownDrone(RadioAddress),
    /// The drone's command queue is full.
    #[error("command queue of drone {0} is full")]
    QueueFull(RadioAddress),
    /// A pose with a NaN or infinite component.
    #[error("pose of drone {0} is not finite")]
    BadPose(RadioAddress),
}

/// One mocap sample of one drone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapPose {
    /// Position in the world frame [m].
    pub pos_m: [f32; 3],
    /// Attitude `[x, y, z, w]`, if the mocap tracks it.
    pub quat_xyzw: Option<[f32; 4]>,
    /// When the sample was taken (same clock as `now_us`) [µs].
    pub captured_us: u64,
}

/// Who a transmission goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// Every drone on the channel, no ack.
    Broadcast,
    /// One drone, acked.
    Unicast(RadioAddress),
}

/// Why a transmission is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TrafficClass {
    /// Packed poses.
    Pose,
    /// A queued command or a streamed setpoint.
    Command,
    /// A telemetry poll.
    Telemetry,
}

const CLASSES: [TrafficClass; 3] = [
    TrafficClass::Command,
    TrafficClass::Pose,
    TrafficClass::Telemetry,
];

/// One packet to put on the link now.
#[derive(Debug, Clone, PartialEq)]
pub struct Transmission {
    /// Pass back to [`RadioScheduler::complete`].
    pub ticket: u64,
    /// Broadcast or unicast.
    pub target: Target,
    /// The packet.
    pub packet: RawPacket,
    /// Its class.
    pub class: TrafficClass,
    /// For pose broadcasts: which drones' poses it carries, and when each was captured [µs].
    pub poses: BoundedVec<(RadioAddress, u64), 4>,
    /// Modelled airtime of the first attempt [µs].
    pub airtime_us: u32,
}

/// Link metrics of one drone.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DroneMetrics {
    /// Unicast packets sent (each attempt given to the link).
    pub unicast_sent: u64,
    /// Of those, acknowledged.
    pub acked: u64,
    /// Of those, not acknowledged after the radio's retries.
    pub lost: u64,
    /// Radio retransmissions, summed.
    pub retries: u64,
    /// Downlink packets received in acks.
    pub downlink_packets: u64,
    /// Poses broadcast.
    pub poses_sent: u64,
    /// Poses replaced by a newer one before they were sent.
    pub poses_superseded: u64,
    /// Poses dropped as too old.
    pub poses_stale: u64,
    /// Commands dropped after every attempt failed.
    pub commands_dropped: u64,
    /// cflib's link quality: mean of `(10 − retries)·10` (0 for a lost packet) over the last
    /// 100 unicasts [%]; `None` before the first.
    pub link_quality_pct: Option<f64>,
    /// Age of the last pose broadcast when its packet finished [µs].
    pub pose_latency_last_us: Option<u64>,
    /// Moving average (α = 0.05) of that age [µs].
    pub pose_latency_avg_us: Option<f64>,
    /// Round trip of the last unicast (issue to completion) [µs].
    pub unicast_latency_last_us: Option<u64>,
    /// When the drone last acknowledged anything [µs].
    pub last_ack_us: Option<u64>,
}

/// Metrics of the radio.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RadioMetrics {
    /// Transmissions per class: poses, commands, telemetry.
    pub packets: [u64; 3],
    /// Modelled airtime per class [µs].
    pub airtime_us: [u64; 3],
}

fn class_index(class: TrafficClass) -> usize {
    match class {
        TrafficClass::Pose => 0,
        TrafficClass::Command => 1,
        TrafficClass::Telemetry => 2,
    }
}

#[derive(Debug, Clone)]
struct Pending {
    packet: RawPacket,
    attempts: u8,
}

#[derive(Debug)]
struct Drone {
    address: RadioAddress,
    pose: Option<MocapPose>,
    /// Moving average of the interval between this drone's mocap samples [µs].
    pose_period_us: Option<f64>,
    /// Capture time of the newest pose already sent (or dropped).
    pose_done_us: Option<u64>,
    /// Sequence number of the last pose packet that carried this drone (0 = never).
    last_pose_seq: u64,
    setpoint: Option<Pending>,
    commands: VecDeque<Pending>,
    next_poll_us: u64,
    more_downlink: bool,
    last_command_sent_us: u64,
    quality: VecDeque<u8>,
    metrics: DroneMetrics,
}

impl Drone {
    fn has_pose_work(&self) -> bool {
        match (self.pose, self.pose_done_us) {
            (Some(p), Some(done)) => p.captured_us > done,
            (Some(_), None) => true,
            (None, _) => false,
        }
    }

    fn has_command_work(&self) -> bool {
        !self.commands.is_empty() || self.setpoint.is_some()
    }
}

#[derive(Debug)]
struct InFlight {
    ticket: u64,
    class: TrafficClass,
    to: Option<usize>,
    is_setpoint: bool,
    issued_us: u64,
    poses: BoundedVec<(RadioAddress, u64), 4>,
}

/// The scheduler of one radio.
#[derive(Debug)]
pub struct RadioScheduler {
    config: SchedulerConfig,
    drones: Vec<Drone>,
    index: HashMap<RadioAddress, usize>,
    busy_until_us: u64,
    in_flight: Option<InFlight>,
    next_ticket: u64,
    /// Reserved airtime each class may still spend [µs], and when it was last refilled.
    tokens_us: [f64; 3],
    tokens_at_us: u64,
    command_cursor: usize,
    pose_seq: u64,
    metrics: RadioMetrics,
}

/// Most reserved airtime a class can save up, as time at its share [µs].
const TOKEN_WINDOW_US: f64 = 10_000.0;
/// Window of the link-quality average [packets].
const QUALITY_WINDOW: usize = 100;

impl RadioScheduler {
    /// A scheduler with no drones.
    pub fn new(config: SchedulerConfig) -> Result<Self, SchedulerError> {
        let c = &config;
        if !(c.budget_fraction > 0.0 && c.budget_fraction <= 1.0) {
            return Err(SchedulerError::InvalidConfig(
                "budget_fraction must be in (0, 1]",
            ));
        }
        if !(c.command_share >= 0.0
            && c.telemetry_share >= 0.0
            && c.command_share + c.telemetry_share <= 1.0)
        {
            return Err(SchedulerError::InvalidConfig(
                "command_share and telemetry_share must be ≥ 0 and sum to ≤ 1",
            ));
        }
        if !(c.telemetry_poll_hz >= 0.0 && c.telemetry_poll_hz.is_finite()) {
            return Err(SchedulerError::InvalidConfig(
                "telemetry_poll_hz must be ≥ 0",
            ));
        }
        if c.command_max_attempts == 0 {
            return Err(SchedulerError::InvalidConfig(
                "command_max_attempts must be ≥ 1",
            ));
        }
        Ok(Self {
            config,
            drones: Vec::new(),
            index: HashMap::new(),
            busy_until_us: 0,
            in_flight: None,
            next_ticket: 0,
            tokens_us: [0.0; 3],
            tokens_at_us: 0,
            command_cursor: 0,
            pose_seq: 0,
            metrics: RadioMetrics::default(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &SchedulerConfig {
        &self.config
    }

    /// Adds a drone. Its pose id is the last address byte, which must be unique on the radio.
    pub fn add_drone(&mut self, address: RadioAddress) -> Result<(), SchedulerError> {
        if self.index.contains_key(&address) {
            return Ok(());
        }
        if let Some(existing) = self.drones.iter().find(|d| d.address.id() == address.id()) {
            return Err(SchedulerError::DuplicateId {
                new: address,
                existing: existing.address,
                id: address.id(),
            });
        }
        self.index.insert(address, self.drones.len());
        self.drones.push(Drone {
            address,
            pose: None,
            pose_period_us: None,
            pose_done_us: None,
            last_pose_seq: 0,
            setpoint: None,
            commands: VecDeque::new(),
            next_poll_us: 0,
            more_downlink: false,
            last_command_sent_us: 0,
            quality: VecDeque::new(),
            metrics: DroneMetrics::default(),
        });
        Ok(())
    }

    /// Removes a drone (a transmission in flight to it completes without effect).
    pub fn remove_drone(&mut self, address: RadioAddress) -> Result<(), SchedulerError> {
        let i = self
            .index
            .remove(&address)
            .ok_or(SchedulerError::UnknownDrone(address))?;
        self.drones.swap_remove(i);
        if let Some(moved) = self.drones.get(i) {
            self.index.insert(moved.address, i);
        }
        if let Some(f) = &mut self.in_flight
            && let Some(to) = f.to
        {
            f.to = if to == i {
                None
            } else if to == self.drones.len() {
                Some(i)
            } else {
                Some(to)
            };
        }
        Ok(())
    }

    /// The drones, in no particular order.
    pub fn drones(&self) -> impl Iterator<Item = RadioAddress> + '_ {
        self.drones.iter().map(|d| d.address)
    }

    fn drone_mut(&mut self, address: RadioAddress) -> Result<&mut Drone, SchedulerError> {
        let i = *self
            .index
            .get(&address)
            .ok_or(SchedulerError::UnknownDrone(address))?;
        Ok(&mut self.drones[i])
    }

    /// A new mocap sample for a drone. Replaces an unsent older one; older samples than the
    /// newest known are ignored.
    pub fn update_pose(
        &mut self,
        address: RadioAddress,
        pose: MocapPose,
    ) -> Result<(), SchedulerError> {
        let finite = pose.pos_m.iter().all(|v| v.is_finite())
            && pose
                .quat_xyzw
                .is_none_or(|q| q.iter().all(|v| v.is_finite()));
        if !finite {
            return Err(SchedulerError::BadPose(address));
        }
        let drone = self.drone_mut(address)?;
        if let Some(old) = drone.pose {
            if pose.captured_us <= old.captured_us {
                return Ok(());
            }
            if drone.has_pose_work() {
                drone.metrics.poses_superseded += 1;
            }
            let dt = (pose.captured_us - old.captured_us) as f64;
            let avg = drone.pose_period_us.get_or_insert(dt);
            *avg += 0.2 * (dt - *avg);
        }
        drone.pose = Some(pose);
        Ok(())
    }

    /// Sets the streamed setpoint of a drone (replaces one not yet delivered).
    pub fn set_setpoint(
        &mut self,
        address: RadioAddress,
        packet: RawPacket,
    ) -> Result<(), SchedulerError> {
        self.drone_mut(address)?.setpoint = Some(Pending {
            packet,
            attempts: 0,
        });
        Ok(())
    }

    /// Drops the streamed setpoint not yet delivered, if any.
    pub fn clear_setpoint(&mut self, address: RadioAddress) -> Result<(), SchedulerError> {
        self.drone_mut(address)?.setpoint = None;
        Ok(())
    }

    /// Queues a command that must reach the drone (in order, retried).
    pub fn queue_command(
        &mut self,
        address: RadioAddress,
        packet: RawPacket,
    ) -> Result<(), SchedulerError> {
        let limit = self.config.command_queue_len;
        let drone = self.drone_mut(address)?;
        if drone.commands.len() >= limit {
            return Err(SchedulerError::QueueFull(address));
        }
        drone.commands.push_back(Pending {
            packet,
            attempts: 0,
        });
        Ok(())
    }

    /// Asks for a telemetry poll of the drone as soon as the telemetry share allows.
    pub fn request_poll(&mut self, address: RadioAddress) -> Result<(), SchedulerError> {
        self.drone_mut(address)?.more_downlink = true;
        Ok(())
    }

    /// Metrics of a drone.
    pub fn metrics(&self, address: RadioAddress) -> Option<&DroneMetrics> {
        self.index.get(&address).map(|&i| &self.drones[i].metrics)
    }

    /// Metrics of the radio.
    pub fn radio_metrics(&self) -> &RadioMetrics {
        &self.metrics
    }

    /// When [`Self::next`] may next have something, if it returned `None` at `now_us` and no
    /// input arrives before: the radio's modelled time frees up, or a poll falls due.
    pub fn next_event_us(&self, now_us: u64) -> Option<u64> {
        if self.in_flight.is_some() {
            return None;
        }
        if self.busy_until_us > now_us {
            return Some(self.busy_until_us);
        }
        if self.config.telemetry_poll_hz > 0.0 {
            self.drones.iter().map(|d| d.next_poll_us.max(now_us)).min()
        } else {
            None
        }
    }

    fn has_work(&self, class: TrafficClass, now_us: u64) -> bool {
        match class {
            TrafficClass::Pose => self.drones.iter().any(Drone::has_pose_work),
            TrafficClass::Command => self.drones.iter().any(Drone::has_command_work),
            TrafficClass::Telemetry => self.drones.iter().any(|d| self.poll_due(d, now_us)),
        }
    }

    fn poll_due(&self, d: &Drone, now_us: u64) -> bool {
        d.more_downlink || (self.config.telemetry_poll_hz > 0.0 && d.next_poll_us <= now_us)
    }

    fn share(&self, class: TrafficClass) -> f64 {
        match class {
            TrafficClass::Command => self.config.command_share,
            TrafficClass::Telemetry => self.config.telemetry_share,
            TrafficClass::Pose => 1.0 - self.config.command_share - self.config.telemetry_share,
        }
    }

    fn cost_us(&self, airtime_us: u32) -> f64 {
        f64::from(airtime_us) / self.config.budget_fraction
    }

    fn next_cost_us(&self, class: TrafficClass) -> f64 {
        let a = &self.config.airtime;
        self.cost_us(match class {
            TrafficClass::Pose => a.broadcast_us,
            TrafficClass::Command => a.unicast_us,
            TrafficClass::Telemetry => a.poll_us,
        })
    }

    fn refill_tokens(&mut self, now_us: u64) {
        let dt = now_us.saturating_sub(self.tokens_at_us) as f64;
        self.tokens_at_us = self.tokens_at_us.max(now_us);
        for class in CLASSES {
            let share = self.share(class);
            let cap = (share * TOKEN_WINDOW_US).max(self.next_cost_us(class));
            let t = &mut self.tokens_us[class_index(class)];
            *t = (*t + share * dt).min(cap);
        }
    }

    /// Accounts `airtime_us` of `class` starting at `from_us` (the issue time, or for retries
    /// the end of the first attempt: the radio's modelled time is extended, not restarted).
    fn charge(&mut self, class: TrafficClass, airtime_us: u32, from_us: u64) {
        let cost = self.cost_us(airtime_us);
        self.metrics.airtime_us[class_index(class)] += u64::from(airtime_us);
        self.busy_until_us = self.busy_until_us.max(from_us) + cost.ceil() as u64;
    }

    /// Drops poses that are too old to be worth sending.
    fn drop_stale(&mut self, now_us: u64) {
        let max_age = self.config.pose_max_age_us;
        for d in &mut self.drones {
            if d.has_pose_work()
                && let Some(p) = d.pose
                && now_us.saturating_sub(p.captured_us) > max_age
            {
                d.pose_done_us = Some(p.captured_us);
                d.metrics.poses_stale += 1;
            }
        }
    }

    /// What to transmit at `now_us`, or `None` when a transmission is in flight, the radio's
    /// modelled time is still taken, or there is nothing to send.
    pub fn next(&mut self, now_us: u64) -> Option<Transmission> {
        if self.in_flight.is_some() || now_us < self.busy_until_us {
            return None;
        }
        self.drop_stale(now_us);
        self.refill_tokens(now_us);
        let with_work: Vec<TrafficClass> = CLASSES
            .into_iter()
            .filter(|&c| self.has_work(c, now_us))
            .collect();
        let reserved = with_work
            .iter()
            .copied()
            .find(|&c| self.tokens_us[class_index(c)] >= self.next_cost_us(c) - 1e-6);
        let class = match reserved {
            Some(c) => {
                self.tokens_us[class_index(c)] -= self.next_cost_us(c);
                c
            }
            None => {
                let poses_urgent = self.poses_urgent(now_us);
                with_work
                    .iter()
                    .copied()
                    .find(|&c| !(poses_urgent && c == TrafficClass::Telemetry))?
            }
        };
        let tx = match class {
            TrafficClass::Pose => self.pose_packet(now_us),
            TrafficClass::Command => self.command_packet(now_us),
            TrafficClass::Telemetry => self.poll_packet(now_us),
        }?;
        self.metrics.packets[class_index(class)] += 1;
        self.charge(class, tx.airtime_us, now_us);
        Some(tx)
    }

    /// True when one poll now would make a pending pose miss its deadline: the moment the
    /// drone's next mocap sample is due and replaces it (from the drone's sample interval).
    fn poses_urgent(&self, now_us: u64) -> bool {
        let mut pending = 0usize;
        let mut deadline = f64::INFINITY;
        for d in &self.drones {
            if d.has_pose_work()
                && let (Some(p), Some(period)) = (d.pose, d.pose_period_us)
            {
                pending += 1;
                deadline = deadline.min(p.captured_us as f64 + period);
            }
        }
        if pending == 0 {
            return false;
        }
        let fraction = self.config.budget_fraction;
        let packets = pending.div_ceil(self.config.pose_encoding.per_packet()) as f64;
        let poses_us = packets * f64::from(self.config.airtime.broadcast_us) / fraction;
        let poll_us = f64::from(self.config.airtime.poll_us) / fraction;
        deadline - now_us as f64 - poses_us < poll_us
    }

    fn ticket(&mut self) -> u64 {
        self.next_ticket += 1;
        self.next_ticket
    }

    fn pose_packet(&mut self, now_us: u64) -> Option<Transmission> {
        let mut candidates: Vec<usize> = (0..self.drones.len())
            .filter(|&i| self.drones[i].has_pose_work())
            .collect();
        candidates.sort_by_key(|&i| (self.drones[i].last_pose_seq, i));
        self.pose_seq += 1;
        let seq = self.pose_seq;
        let first = *candidates.first()?;
        let with_attitude = |d: &Drone| d.pose.is_some_and(|p| p.quat_xyzw.is_some());
        let as_poses = self.config.pose_encoding == PoseEncoding::PackedPose
            && with_attitude(&self.drones[first]);
        let per_packet = if as_poses { 2 } else { 4 };
        let chosen: Vec<usize> = candidates
            .into_iter()
            .filter(|&i| !as_poses || with_attitude(&self.drones[i]))
            .take(per_packet)
            .collect();
        let mut poses = BoundedVec::new();
        let mut positions: BoundedVec<PackedPosition, 4> = BoundedVec::new();
        let mut attitudes: BoundedVec<PackedPose, 2> = BoundedVec::new();
        for &i in &chosen {
            let d = &mut self.drones[i];
            let pose = d.pose?;
            let id = d.address.id();
            let pos_mm = pose
                .pos_m
                .map(|v| (v * 1000.0).round().clamp(-32768.0, 32767.0) as i16);
            if as_poses {
                let quat = compress_quat(pose.quat_xyzw.unwrap_or([0.0, 0.0, 0.0, 1.0]));
                let _ = attitudes.push(PackedPose { id, pos_mm, quat });
            } else {
                let _ = positions.push(PackedPosition { id, pos_mm });
            }
            let _ = poses.push((d.address, pose.captured_us));
            d.pose_done_us = Some(pose.captured_us);
            d.last_pose_seq = seq;
        }
        let localization = if as_poses {
            Localization::ExtPosePacked(attitudes)
        } else {
            Localization::ExtPositionPacked(positions)
        };
        let ticket = self.ticket();
        self.in_flight = Some(InFlight {
            ticket,
            class: TrafficClass::Pose,
            to: None,
            is_setpoint: false,
            issued_us: now_us,
            poses,
        });
        Some(Transmission {
            ticket,
            target: Target::Broadcast,
            packet: Uplink::Localization(localization).encode(),
            class: TrafficClass::Pose,
            poses,
            airtime_us: self.config.airtime.broadcast_us,
        })
    }

    fn command_packet(&mut self, now_us: u64) -> Option<Transmission> {
        let n = self.drones.len();
        // Round robin over drones with work, starting after the last one served.
        let i = (0..n)
            .map(|k| (self.command_cursor + 1 + k) % n)
            .find(|&i| self.drones[i].has_command_work())?;
        self.command_cursor = i;
        let d = &mut self.drones[i];
        let (packet, is_setpoint) = match d.commands.front_mut() {
            Some(c) => {
                c.attempts += 1;
                (c.packet, false)
            }
            None => {
                let s = d.setpoint.as_mut()?;
                s.attempts += 1;
                (s.packet, true)
            }
        };
        d.last_command_sent_us = now_us;
        let to = d.address;
        Some(self.unicast(i, to, packet, TrafficClass::Command, is_setpoint, now_us))
    }

    fn poll_packet(&mut self, now_us: u64) -> Option<Transmission> {
        let i = (0..self.drones.len())
            .filter(|&i| self.poll_due(&self.drones[i], now_us))
            .min_by_key(|&i| {
                (
                    !self.drones[i].more_downlink,
                    self.drones[i].next_poll_us,
                    i,
                )
            })?;
        let d = &mut self.drones[i];
        d.more_downlink = false;
        let to = d.address;
        Some(self.unicast(i, to, null_packet(), TrafficClass::Telemetry, false, now_us))
    }

    fn unicast(
        &mut self,
        i: usize,
        to: RadioAddress,
        packet: RawPacket,
        class: TrafficClass,
        is_setpoint: bool,
        now_us: u64,
    ) -> Transmission {
        let poll_period = self.poll_period_us();
        let d = &mut self.drones[i];
        d.metrics.unicast_sent += 1;
        d.next_poll_us = now_us + poll_period;
        let ticket = self.ticket();
        self.in_flight = Some(InFlight {
            ticket,
            class,
            to: Some(i),
            is_setpoint,
            issued_us: now_us,
            poses: BoundedVec::new(),
        });
        Transmission {
            ticket,
            target: Target::Unicast(to),
            packet,
            class,
            poses: BoundedVec::new(),
            airtime_us: match class {
                TrafficClass::Telemetry => self.config.airtime.poll_us,
                _ => self.config.airtime.unicast_us,
            },
        }
    }

    fn poll_period_us(&self) -> u64 {
        if self.config.telemetry_poll_hz > 0.0 {
            (1e6 / self.config.telemetry_poll_hz) as u64
        } else {
            u64::MAX / 4
        }
    }

    /// Reports the outcome of transmission `ticket` at `now_us` (`Delivery::Sent` for a
    /// broadcast). Returns the downlink packet that came back in the ack, with its drone.
    /// A ticket that is not the one in flight is ignored.
    pub fn complete(
        &mut self,
        ticket: u64,
        delivery: Delivery,
        now_us: u64,
    ) -> Option<(RadioAddress, RawPacket)> {
        if self.in_flight.as_ref().map(|f| f.ticket) != Some(ticket) {
            return None;
        }
        let flight = self.in_flight.take()?;
        if flight.class == TrafficClass::Pose {
            for &(address, captured_us) in flight.poses.iter() {
                if let Some(&i) = self.index.get(&address) {
                    let m = &mut self.drones[i].metrics;
                    let age = now_us.saturating_sub(captured_us);
                    m.poses_sent += 1;
                    m.pose_latency_last_us = Some(age);
                    let avg = m.pose_latency_avg_us.get_or_insert(age as f64);
                    *avg += 0.05 * (age as f64 - *avg);
                }
            }
            return None;
        }
        let i = flight.to?;
        let (acked, retries, downlink) = match delivery {
            Delivery::Acked { retries, downlink } => (true, retries, downlink),
            Delivery::Lost { retries } => (false, retries, None),
            // A link without acks: count it as delivered, nothing to learn.
            Delivery::Sent => (true, 0, None),
        };
        if retries > 0 {
            let extra = u32::from(retries) * self.config.airtime.retry_us;
            self.charge(flight.class, extra, flight.issued_us);
        }
        let max_attempts = self.config.command_max_attempts;
        let d = &mut self.drones[i];
        let m = &mut d.metrics;
        m.retries += u64::from(retries);
        m.unicast_latency_last_us = Some(now_us.saturating_sub(flight.issued_us));
        let q = if acked {
            m.acked += 1;
            m.last_ack_us = Some(now_us);
            10u8.saturating_sub(retries) * 10
        } else {
            m.lost += 1;
            0
        };
        d.quality.push_back(q);
        if d.quality.len() > QUALITY_WINDOW {
            d.quality.pop_front();
        }
        let sum: u32 = d.quality.iter().map(|&q| u32::from(q)).sum();
        d.metrics.link_quality_pct = Some(f64::from(sum) / d.quality.len() as f64);
        if flight.class == TrafficClass::Command {
            if flight.is_setpoint {
                if acked
                    || d.setpoint
                        .as_ref()
                        .is_some_and(|s| s.attempts >= max_attempts)
                {
                    if !acked {
                        d.metrics.commands_dropped += 1;
                    }
                    d.setpoint = None;
                }
            } else if acked
                || d.commands
                    .front()
                    .is_some_and(|c| c.attempts >= max_attempts)
            {
                if !acked {
                    d.metrics.commands_dropped += 1;
                }
                d.commands.pop_front();
            }
        }
        let downlink = downlink?;
        d.metrics.downlink_packets += 1;
        // A drone that had something to say may have more: poll it again soon.
        d.more_downlink = true;
        Some((d.address, downlink))
    }
}

#[cfg(test)]
mod tests {
    use swarmdeck_protocol::decompress_quat;

    use super::*;

    fn addr(id: u8) -> RadioAddress {
        RadioAddress([0xE7, 0xE7, 0xE7, 0xE7, id])
    }

    fn pose(x: f32, captured_us: u64) -> MocapPose {
        MocapPose {
            pos_m: [x, -1.0, 0.5],
            quat_xyzw: Some([0.0, 0.0, 0.0, 1.0]),
            captured_us,
        }
    }

    fn poses_only(encoding: PoseEncoding) -> SchedulerConfig {
        SchedulerConfig {
            pose_encoding: encoding,
            telemetry_poll_hz: 0.0,
            ..SchedulerConfig::default()
        }
    }

    fn decode(tx: &Transmission) -> Localization {
        match Uplink::decode(&tx.packet) {
            Ok(Uplink::Localization(l)) => l,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn packs_four_positions_per_broadcast_in_millimetres() {
        let mut s = RadioScheduler::new(poses_only(PoseEncoding::PackedPosition)).unwrap();
        for id in 1..=6 {
            s.add_drone(addr(id)).unwrap();
            s.update_pose(addr(id), pose(f32::from(id) * 0.001 + 1.0, 100))
                .unwrap();
        }
        let tx = s.next(1000).unwrap();
        assert_eq!(tx.target, Target::Broadcast);
        assert_eq!(tx.packet.header_byte(), 0x6E);
        let Localization::ExtPositionPacked(items) = decode(&tx) else {
            panic!()
        };
        let ids: Vec<u8> = items.iter().map(|p| p.id).collect();
        assert_eq!(ids, vec![1, 2, 3, 4]);
        assert_eq!(items[0].pos_mm, [1001, -1000, 500]);
        // Busy for the modelled airtime.
        assert!(s.next(1500).is_none());
        s.complete(tx.ticket, Delivery::Sent, 2000);
        assert_eq!(s.metrics(addr(1)).unwrap().pose_latency_last_us, Some(1900));
        let tx = s.next(2000).unwrap();
        let Localization::ExtPositionPacked(items) = decode(&tx) else {
            panic!()
        };
        assert_eq!(items.len(), 2);
        s.complete(tx.ticket, Delivery::Sent, 3000);
        // Every pose sent once: nothing left.
        assert!(s.next(3000).is_none());
    }

    #[test]
    fn packs_two_poses_per_broadcast_with_compressed_attitude() {
        let mut s = RadioScheduler::new(poses_only(PoseEncoding::PackedPose)).unwrap();
        let q = [0.0, 0.0, 0.38268343, 0.9238795];
        for id in 1..=3 {
            s.add_drone(addr(id)).unwrap();
            let mut p = pose(0.25, 10);
            p.quat_xyzw = Some(q);
            s.update_pose(addr(id), p).unwrap();
        }
        let tx = s.next(0).unwrap();
        let Localization::ExtPosePacked(items) = decode(&tx) else {
            panic!()
        };
        assert_eq!(items.len(), 2);
        assert_eq!(items[1].id, 2);
        assert_eq!(items[1].pos_mm, [250, -1000, 500]);
        let back = decompress_quat(items[1].quat);
        assert!((back[2] - q[2]).abs() < 2e-3 && (back[3] - q[3]).abs() < 2e-3);
    }

    #[test]
    fn the_newest_pose_replaces_an_unsent_one_and_stale_poses_are_dropped() {
        let mut s = RadioScheduler::new(poses_only(PoseEncoding::PackedPosition)).unwrap();
        s.add_drone(addr(1)).unwrap();
        s.update_pose(addr(1), pose(1.0, 0)).unwrap();
        s.update_pose(addr(1), pose(2.0, 4000)).unwrap();
        // An older sample arriving late is ignored.
        s.update_pose(addr(1), pose(3.0, 2000)).unwrap();
        let tx = s.next(5000).unwrap();
        let Localization::ExtPositionPacked(items) = decode(&tx) else {
            panic!()
        };
        assert_eq!(items[0].pos_mm[0], 2000);
        s.complete(tx.ticket, Delivery::Sent, 6000);
        assert_eq!(s.metrics(addr(1)).unwrap().poses_superseded, 1);
        s.update_pose(addr(1), pose(4.0, 10_000)).unwrap();
        assert!(s.next(70_000).is_none());
        assert_eq!(s.metrics(addr(1)).unwrap().poses_stale, 1);
    }

    #[test]
    fn a_swarm_larger_than_the_airtime_is_served_round_robin() {
        let mut s = RadioScheduler::new(poses_only(PoseEncoding::PackedPosition)).unwrap();
        for id in 0..8 {
            s.add_drone(addr(id)).unwrap();
        }
        let mut counts = [0u32; 8];
        let mut now = 0;
        for frame in 0..100u64 {
            for id in 0..8 {
                s.update_pose(addr(id), pose(0.0, frame * 1000)).unwrap();
            }
            // One packet of airtime per frame: half the drones each time.
            if let Some(tx) = s.next(now) {
                for (a, _) in tx.poses.iter() {
                    counts[usize::from(a.id())] += 1;
                }
                s.complete(tx.ticket, Delivery::Sent, now + 1000);
            }
            now += 1000;
        }
        assert!(counts.iter().all(|&c| c == 50), "{counts:?}");
    }

    #[test]
    fn commands_are_retried_in_order_and_setpoints_are_replaced() {
        let mut s = RadioScheduler::new(SchedulerConfig {
            telemetry_poll_hz: 0.0,
            command_max_attempts: 2,
            ..SchedulerConfig::default()
        })
        .unwrap();
        s.add_drone(addr(1)).unwrap();
        let a = RawPacket::new(0x80, &[1]).unwrap();
        let b = RawPacket::new(0x80, &[2]).unwrap();
        s.queue_command(addr(1), a).unwrap();
        s.queue_command(addr(1), b).unwrap();
        s.set_setpoint(addr(1), RawPacket::new(0x70, &[9]).unwrap())
            .unwrap();
        s.set_setpoint(addr(1), RawPacket::new(0x70, &[10]).unwrap())
            .unwrap();
        let mut now = 0;
        let mut sent = Vec::new();
        for outcome in [
            Delivery::Lost { retries: 3 },
            Delivery::Acked {
                retries: 1,
                downlink: None,
            },
            Delivery::Lost { retries: 3 },
            Delivery::Lost { retries: 3 },
            Delivery::Acked {
                retries: 0,
                downlink: Some(RawPacket::new(0x00, b"ok").unwrap()),
            },
        ] {
            let tx = s.next(now).unwrap();
            assert_eq!(tx.target, Target::Unicast(addr(1)));
            sent.push(tx.packet.payload()[0]);
            now += 5000;
            let down = s.complete(tx.ticket, outcome, now);
            if sent.len() == 5 {
                assert_eq!(down, Some((addr(1), RawPacket::new(0x00, b"ok").unwrap())));
            }
        }
        // a lost then acked; b lost twice, dropped; then the newest setpoint only.
        assert_eq!(sent, vec![1, 1, 2, 2, 10]);
        let m = s.metrics(addr(1)).unwrap();
        assert_eq!((m.unicast_sent, m.acked, m.lost, m.retries), (5, 2, 3, 10));
        assert_eq!(m.commands_dropped, 1);
        assert_eq!(m.downlink_packets, 1);
        // cflib quality: (0 + 90 + 0 + 0 + 100) / 5.
        assert_eq!(m.link_quality_pct, Some(38.0));
        // The ack with data asks for another poll.
        let tx = s.next(now).unwrap();
        assert_eq!(tx.class, TrafficClass::Telemetry);
        assert_eq!(tx.packet.to_vec(), vec![0xFF]);
    }

    #[test]
    fn telemetry_gets_its_share_while_poses_saturate_the_radio() {
        let config = SchedulerConfig {
            telemetry_poll_hz: 100.0,
            ..SchedulerConfig::default()
        };
        let mut s = RadioScheduler::new(config).unwrap();
        for id in 0..60 {
            s.add_drone(addr(id)).unwrap();
        }
        let mut now = 0;
        let mut next_frame = 0;
        while now < 2_000_000 {
            while next_frame <= now {
                for id in 0..60 {
                    s.update_pose(addr(id), pose(0.0, next_frame)).unwrap();
                }
                next_frame += 4000;
            }
            match s.next(now) {
                Some(tx) => {
                    let outcome = match tx.target {
                        Target::Broadcast => Delivery::Sent,
                        Target::Unicast(_) => Delivery::Acked {
                            retries: 0,
                            downlink: None,
                        },
                    };
                    now += u64::from(tx.airtime_us);
                    s.complete(tx.ticket, outcome, now);
                }
                None => now = s.next_event_us(now).unwrap_or(next_frame).min(next_frame),
            }
        }
        let m = s.radio_metrics();
        let total: u64 = m.airtime_us.iter().sum();
        let telemetry = m.airtime_us[2] as f64 / total as f64;
        assert!(
            (0.09..0.12).contains(&telemetry),
            "telemetry share {telemetry}"
        );
        assert!(total as f64 > 0.99 * 2e6, "the radio idled: {total} µs");
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(
            RadioScheduler::new(SchedulerConfig {
                budget_fraction: 0.0,
                ..SchedulerConfig::default()
            })
            .is_err()
        );
        let mut s = RadioScheduler::new(SchedulerConfig::default()).unwrap();
        s.add_drone(addr(1)).unwrap();
        assert!(matches!(
            s.add_drone(RadioAddress([1, 2, 3, 4, 1])),
            Err(SchedulerError::DuplicateId { id: 1, .. })
        ));
        assert!(matches!(
            s.update_pose(addr(1), pose(f32::NAN, 0)),
            Err(SchedulerError::BadPose(_))
        ));
        assert!(matches!(
            s.update_pose(addr(2), pose(0.0, 0)),
            Err(SchedulerError::UnknownDrone(_))
        ));
        s.remove_drone(addr(1)).unwrap();
        assert!(s.drones().next().is_none());
    }
}
