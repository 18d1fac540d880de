//! CRTP on the drone: the services a stock Crazyflie answers, mapped onto this firmware.
//!
//! [`CrtpDrone`] wraps a [`Firmware`]: packets from the radio go into
//! [`CrtpDrone::receive`], the board calls [`CrtpDrone::tick`] at 500 Hz, and
//! [`CrtpDrone::pop_downlink`] hands out what to send back (replies, log data, console text).
//! Implemented from Bitcraze's published CRTP byte layouts and the
//! `swarmdeck-protocol` crate, never from the stock firmware's code.
//!
//! # Clock
//! The drone's clock is the number of [`CrtpDrone::tick`] calls × 2 ms: log timestamps, block
//! periods, the streamed-setpoint priority and the supervisor's emergency-stop watchdog all
//! count it. Tick the firmware through [`CrtpDrone::tick`] only.
//!
//! # Errors
//! Every malformed packet (wrong length, unknown port, type or command, a bool that is not
//! 0/1, NaN or out-of-range numbers) is refused with a [`CrtpError`] and changes nothing on
//! the drone. Some refusals still queue the answer a stock Crazyflie sends (a high-level
//! commander reply with its errno, a log control reply, a param read of an unknown id, a
//! SET_BY_NAME result, an echo of the stored value after a refused param write).
//!
//! # Services and their mapping
//! | port | service | here |
//! |---|---|---|
//! | 15 | link: echo, source, sink, null | echo answered; source answers `"Bitcraze Crazyflie"` (cflib's probe); sink and null dropped (null/poll packets are the link layer's) |
//! | 13 | platform version | protocol version [`PROTOCOL_VERSION`], firmware [`FIRMWARE_VERSION`], device [`DEVICE_TYPE`]; platform commands: arming/recovery as the supervisor (legacy path, no reply), user notification ignored, continuous wave refused |
//! | 5 | log | TOC ([`LOG_TOC`]: stock names in the stock's units, and `swarmdeck.*`; `docs/crtp-variables.md`), 16 blocks of ≤ 26 value bytes, START (×10 ms) and START_V2 (ms) |
//! | 2 | param | TOC ([`crate::PARAM_TABLE`] then [`EXTRA_PARAMS`]: stock ones, deck flags), read, write, SET_BY_NAME |
//! | 4 | memory | "0 memories" (no trajectory memory); other requests refused |
//! | 3 | legacy RPYT | manual flight: roll, `−pitch`, `−yaw rate` (the stock's inversions), thrust < 1000 → 0, clamped at 60000 |
//! | 7 | generic setpoints | position, velocity world (1/8), hover (5/10), full state, manual (angles), stop; z-distance, alt-hold, CPPM and rate-mode manual refused (no such mode in this control law); notify-setpoint-stop hands control back to onboard moves |
//! | 6 | localization | ext position, ext pose, packed poses/positions for [`CrtpDrone::radio_id`]; fed as `TickInput::pose` on the next tick |
//! | 8 | high-level commander | take-off, land, go-to (V1 and V2 forms), stop, group mask; trajectories and spirals refused (`ENOEXEC`); every command answered with the 4-byte reply |
//! | 9 | supervisor | state queries and bitfield, arm/disarm, recover, emergency stop and its watchdog |
//!
//! # Commander priority
//! As in the stock firmware, a streamed setpoint (ports 3 and 7) takes priority over the
//! high-level commander until a notify-setpoint-stop, or until the setpoint watchdog's warning
//! time (`sm.wdtWarn`, 0.5 s) passes without one (the firmware then holds position itself).
//! A high-level command (other than stop) during that time is refused with `EBUSY`.
//!
//! # High-level commands on this control law
//! Take-off goes to the commanded *absolute* height (relative with TAKEOFF_WITH_VELOCITY's
//! flag) at `sm.takeoffSpeed`, keeping the current yaw; the duration or velocity of the
//! command is not used. Land descends at `sm.landSpeed` until the landing is *detected* and
//! stops the motors there (the target height and duration are not used). Go-to flies a
//! straight line at `sm.gotoSpeed` (duration and `linear` not used; `relative` adds the goal to
//! the current setpoint and yaw). Stop (and the stop setpoint, and disarming in flight) cut the
//! motors and leave the drone idle: the firmware records it as an emergency stop followed by a
//! reset.

mod log;
mod log_vars;
mod param;
mod queue;

pub use log::{LOG_MAX_BLOCKS, LOG_MAX_OPS, LOG_TOC, LogTocDef};
pub use param::{EXTRA_PARAMS, ExtraParam};
pub use queue::DOWNLINK_CAPACITY;

use swarmdeck_protocol::commander::{MetaCommand, Setpoint as WireSetpoint};
use swarmdeck_protocol::high_level::{HighLevel, HighLevelReply};
use swarmdeck_protocol::localization::Localization;
use swarmdeck_protocol::log::{LogControl, LogControlReply, LogData, LogTocReply, TocRequest};
use swarmdeck_protocol::param::{
    ParamMiscReply, ParamMiscRequest, ParamReadReply, ParamTocReply, ParamWrite,
};
use swarmdeck_protocol::supervisor::{
    PlatformCommand, SupervisorCommand, SupervisorCommandReply, SupervisorQuery,
    SupervisorQueryReply, VersionReply, VersionRequest,
};
use swarmdeck_protocol::{
    BoundedVec, DecodeError, Downlink, Header, MAX_PAYLOAD, ParamValue, Port, RawPacket, Uplink,
    decompress_quat,
};

use crate::flight::{ATTITUDE_HZ, Firmware};
use crate::math::{Quat, Vec3};
use crate::params::{ParamError, Params};
use crate::types::*;
use queue::{DownlinkQueue, Kind};

/// The CRTP protocol version this drone reports (platform port, version channel).
///
/// 12 is the newest the stock Python client (cflib 0.1.34) knows: with it cflib sends the
/// non-legacy setpoint ids 8/9/10 (> 8), GO_TO_2 (≥ 8), START_TRAJECTORY_2 (≥ 10), the V2
/// param misc commands (≥ 11), and arms, queries and emergency-stops through the supervisor
/// port (≥ 12) instead of the deprecated platform/localization paths. Every one of those is
/// decoded here.
pub const PROTOCOL_VERSION: u8 = 12;
/// The firmware version string (version channel, command 1).
pub const FIRMWARE_VERSION: &str = concat!("swarmdeck-", env!("CARGO_PKG_VERSION"));
/// The device type string (version channel, command 2): a Crazyflie 2.1 (brushed) class drone.
pub const DEVICE_TYPE: &str = "CF21";
/// What the link's source channel answers; cflib checks the first 18 bytes.
pub const LINK_SOURCE_TEXT: &[u8] = b"Bitcraze Crazyflie";
/// The supervisor's emergency-stop watchdog: once armed by a keep-alive, another must come
/// within this time [ms] or the motors are cut (stock `DEFAULT_EMERGENCY_STOP_WATCHDOG_TIMEOUT`).
pub const EMERGENCY_STOP_WATCHDOG_MS: u32 = 1000;

const TICK_MS: u32 = 1000 / ATTITUDE_HZ;
/// Longest step a velocity setpoint's position reference is integrated over [s].
const VELOCITY_MAX_DT_S: f32 = 0.1;
/// Stock legacy thrust limits (`crtp_commander_rpyt.c`): below → 0, above → clamped.
const MIN_THRUST: u16 = 1000;
const MAX_THRUST: u16 = 60000;
/// Go-to finished when the setpoint ramp is this close to its goal [m].
const GOAL_REACHED_M: f32 = 1e-3;

/// Errno codes in replies (newlib values, as the stock firmware uses).
mod errno {
    pub(super) const EPERM: u8 = 1;
    pub(super) const ENOENT: u8 = 2;
    pub(super) const ENOEXEC: u8 = 8;
    pub(super) const EAGAIN: u8 = 11;
    pub(super) const EACCES: u8 = 13;
    pub(super) const EBUSY: u8 = 16;
    pub(super) const EINVAL: u8 = 22;
    pub(super) const ERANGE: u8 = 34;
}

/// Why a packet was refused. Nothing on the drone changed (see the module doc for the
/// answers some refusals still queue).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CrtpError {
    /// Not a packet of a known layout.
    Decode(DecodeError),
    /// The firmware refused the command the packet maps to.
    Command(CommandError),
    /// A parameter write or read was refused (the stored value is echoed for writes).
    Param(ParamError),
    /// A write to a read-only parameter (no answer, as the stock).
    ReadOnly,
    /// A well-formed packet for something this drone does not do (see the module doc).
    Unsupported,
    /// The drone is disarmed: no motor-starting command is taken.
    NotArmed,
    /// A high-level command while streamed setpoints hold priority.
    Busy,
    /// A log control command refused with this errno (also in the reply).
    Log {
        /// The errno of the reply.
        errno: u8,
    },
    /// A NaN, infinite or out-of-range number (a pose, a height).
    InvalidValue,
}

impl CrtpError {
    /// The errno a high-level commander reply carries for this refusal.
    fn errno(self) -> u8 {
        match self {
            Self::Command(CommandError::NotFinite | CommandError::OutOfRange)
            | Self::InvalidValue
            | Self::Decode(_) => errno::EINVAL,
            Self::Command(CommandError::NotAllowedInState(_)) | Self::NotArmed => errno::EPERM,
            Self::Command(CommandError::NoPose) => errno::EAGAIN,
            Self::Busy => errno::EBUSY,
            Self::Unsupported => errno::ENOEXEC,
            Self::Param(_) | Self::ReadOnly => errno::EACCES,
            Self::Log { errno } => errno,
        }
    }
}

impl From<CommandError> for CrtpError {
    fn from(e: CommandError) -> Self {
        Self::Command(e)
    }
}

/// What the last high-level command was doing, for the supervisor's "trajectory finished".
#[derive(Clone, Copy, Debug, PartialEq)]
enum HlGoal {
    None,
    Takeoff,
    GoTo(Vec3),
    Land,
}

/// One drone answering CRTP: the firmware, its log blocks, the pose waiting for the next
/// tick and the downlink queue.
#[derive(Clone, Debug)]
pub struct CrtpDrone {
    fw: Firmware,
    radio_id: u8,
    ticks: u32,
    pending_pose: Option<MocapPose>,
    /// The position of the last pose handed to the firmware (its `pose_position_m`).
    last_pose_m: Option<Vec3>,
    blocks: log::Blocks,
    queue: DownlinkQueue,
    group_mask: u8,
    /// `commander.enHighLevel` as last written (a no-op kept for clients that write it).
    en_high_level: u8,
    armed: bool,
    /// Tick of the last streamed setpoint taken (priority over the high-level commander).
    stream_tick: Option<u32>,
    /// Position reference integrated from velocity setpoints, and the tick it was made.
    velocity_ref: Option<(Vec3, u32)>,
    estop_watchdog: Option<u32>,
    hl_goal: HlGoal,
    log_crc: u32,
    param_crc: u32,
}

impl CrtpDrone {
    /// A drone with `params`, idle, auto-armed, group mask 0. `radio_id` is the last byte of
    /// its radio address: packed poses and positions with this id are its own.
    pub fn new(params: Params, radio_id: u8) -> Self {
        Self {
            fw: Firmware::new(params),
            radio_id,
            ticks: 0,
            pending_pose: None,
            last_pose_m: None,
            blocks: log::Blocks::new(),
            queue: DownlinkQueue::new(),
            group_mask: 0,
            en_high_level: 1,
            armed: true,
            stream_tick: None,
            velocity_ref: None,
            estop_watchdog: None,
            hl_goal: HlGoal::None,
            log_crc: log::toc_crc(),
            param_crc: param::toc_crc(),
        }
    }

    /// The firmware.
    pub fn firmware(&self) -> &Firmware {
        &self.fw
    }

    /// The firmware, to command or tune it directly (tick it through [`CrtpDrone::tick`]).
    pub fn firmware_mut(&mut self) -> &mut Firmware {
        &mut self.fw
    }

    /// The last byte of the radio address.
    pub fn radio_id(&self) -> u8 {
        self.radio_id
    }

    /// Changes the id packed poses are matched against.
    pub fn set_radio_id(&mut self, radio_id: u8) {
        self.radio_id = radio_id;
    }

    /// The high-level commander's group mask (param `hlCommander.groupmask`).
    pub fn group_mask(&self) -> u8 {
        self.group_mask
    }

    /// Armed (the default: auto-armed, as a brushed Crazyflie 2.1).
    pub fn is_armed(&self) -> bool {
        self.armed
    }

    /// The drone's clock [ms]: ticks × 2 ms.
    pub fn clock_ms(&self) -> u32 {
        self.ticks.wrapping_mul(TICK_MS)
    }

    /// The pose received by radio since the previous tick: what the next [`CrtpDrone::tick`]
    /// hands to the firmware.
    pub fn pending_pose(&self) -> Option<MocapPose> {
        self.pending_pose
    }

    /// Packets waiting in the downlink queue.
    pub fn downlink_len(&self) -> usize {
        self.queue.len()
    }

    /// Replies and console packets dropped because the downlink queue was full.
    pub fn dropped_replies(&self) -> u32 {
        self.queue.dropped_replies()
    }

    /// Log data packets dropped because the downlink queue was full.
    pub fn dropped_log_data(&self) -> u32 {
        self.queue.dropped_log_data()
    }

    /// The position the drone reports (`stateEstimate.x/y/z`) [m]: the flight code's estimate
    /// while the motors run, the latest mocap pose while they are off.
    pub fn reported_position_m(&self) -> Vec3 {
        self.position_estimate(&self.fw.telemetry())
    }

    /// The next packet to send down, oldest first.
    pub fn pop_downlink(&mut self) -> Option<RawPacket> {
        self.queue.pop()
    }

    /// Queues console text (port 0), split into 30-byte packets.
    pub fn console(&mut self, text: &[u8]) {
        for chunk in text.chunks(MAX_PAYLOAD) {
            if let Ok(p) = BoundedVec::from_slice(chunk) {
                self.reply(Downlink::Console(p));
            }
        }
    }

    /// The supervisor state bitfield (bit n−1 = query n; also log `supervisor.info`).
    pub fn supervisor_bits(&self) -> u16 {
        let t = self.fw.telemetry();
        self.supervisor_bits_of(&t)
    }

    /// One 500 Hz tick: IMU and power from the board; the pose is whatever arrived by radio
    /// since the previous tick. Then the emergency-stop watchdog and the log blocks due.
    pub fn tick(&mut self, imu: ImuSample, power: PowerSample) -> MotorOutput {
        self.tick_with_pose(imu, power, None)
    }

    /// [`CrtpDrone::tick`] with a pose that came another way than CRTP (a simulator's
    /// directly wired motion capture): `pose` is handed to the firmware on this tick; when it
    /// is `None`, the pose received by radio since the previous tick (if any) is. A radio pose
    /// pending alongside a direct one is dropped.
    pub fn tick_with_pose(
        &mut self,
        imu: ImuSample,
        power: PowerSample,
        pose: Option<MocapPose>,
    ) -> MotorOutput {
        self.ticks = self.ticks.wrapping_add(1);
        let radio = self.pending_pose.take();
        let pose = pose.or(radio);
        if let Some(p) = pose {
            self.last_pose_m = Some(p.position_m);
        }
        let out = self.fw.tick(&TickInput { imu, power, pose });
        if let Some(t) = self.estop_watchdog
            && self.ticks.wrapping_sub(t) * TICK_MS > EMERGENCY_STOP_WATCHDOG_MS
        {
            self.emergency_stop();
        }
        let now = self.clock_ms();
        if self.blocks.any_due(now) {
            let t = self.fw.telemetry();
            let p = self.fw.params();
            let ctx = log::Context {
                position_m: self.position_estimate(&t),
                supervisor_info: self.supervisor_bits_of(&t),
                low_battery: t.battery_v + t.current_a * p.battery_r_ohm < p.battery_low_v,
            };
            let queue = &mut self.queue;
            self.blocks.for_each_due(now, |b| {
                let mut values = [0u8; swarmdeck_protocol::log::LOG_MAX_VALUE_BYTES];
                let n = b.fill(&t, &ctx, &mut values);
                let data = LogData {
                    block_id: b.id,
                    timestamp_ms: now,
                    values: BoundedVec::from_slice(values.get(..n).unwrap_or(&[]))
                        .unwrap_or_default(),
                };
                queue.push(Downlink::LogData(data).encode(), Kind::LogData);
            });
        }
        out
    }

    /// A packet from the radio (uplink): header byte then payload. Malformed or refused → a
    /// typed error and nothing changes on the drone.
    pub fn receive(&mut self, bytes: &[u8]) -> Result<(), CrtpError> {
        let raw = RawPacket::from_bytes(bytes).map_err(CrtpError::Decode)?;
        let header = raw.header().map_err(CrtpError::Decode)?;
        let payload = raw.payload();
        match (header.port, header.channel, payload.first()) {
            (Port::Memory, ch, _) => return self.memory(ch, payload),
            (Port::HighLevel, 0, Some(1 | 2)) => return self.high_level_v1(payload),
            _ => {}
        }
        let uplink = match Uplink::decode(&raw) {
            Ok(u) => u,
            Err(e) => {
                if let (Port::HighLevel, 0, DecodeError::UnknownType { ty, .. }) =
                    (header.port, header.channel, e)
                {
                    // The stock answers every command, unknown ones with ENOEXEC.
                    self.hl_reply(ty, payload, errno::ENOEXEC);
                }
                return Err(CrtpError::Decode(e));
            }
        };
        match uplink {
            Uplink::Rpyt(r) => self.manual(ManualInput {
                roll_deg: r.roll_deg,
                pitch_deg: -r.pitch_deg,
                yaw_rate_deg_s: -r.yaw_rate_deg_s,
                thrust: legacy_thrust(r.thrust),
            }),
            Uplink::Setpoint(s) => self.setpoint(s),
            Uplink::Meta(MetaCommand::NotifySetpointsStop { .. }) => {
                self.fw.command(Command::StopStreaming)?;
                self.stream_tick = None;
                self.velocity_ref = None;
                Ok(())
            }
            Uplink::Localization(l) => self.localization(l),
            Uplink::HighLevel(h) => {
                let command = h.command();
                let result = self.high_level(h);
                let errno = result.err().map_or(0, CrtpError::errno);
                self.hl_reply(command, payload, errno);
                result
            }
            Uplink::SupervisorQuery(q) => {
                let bits = self.supervisor_bits();
                let reply = match q {
                    SupervisorQuery::Bitfield => SupervisorQueryReply::Bitfield(bits),
                    q => SupervisorQueryReply::Flag {
                        query: q,
                        value: bits & (1 << (q.code() - 1)) != 0,
                    },
                };
                self.reply(Downlink::SupervisorQuery(reply));
                Ok(())
            }
            Uplink::Supervisor(c) => self.supervisor(c),
            Uplink::Platform(c) => match c {
                PlatformCommand::RequestArming(arm) => {
                    self.arm(arm);
                    Ok(())
                }
                PlatformCommand::RequestCrashRecovery => {
                    self.recover();
                    Ok(())
                }
                // No LEDs or buzzer to notify with.
                PlatformCommand::UserNotification(_) => Ok(()),
                PlatformCommand::SetContinuousWave(false) => Ok(()),
                PlatformCommand::SetContinuousWave(true) => Err(CrtpError::Unsupported),
            },
            Uplink::Version(v) => {
                let text = |s: &str| BoundedVec::from_slice(s.as_bytes()).unwrap_or_default();
                let reply = match v {
                    VersionRequest::ProtocolVersion => {
                        VersionReply::ProtocolVersion(PROTOCOL_VERSION)
                    }
                    VersionRequest::FirmwareVersion => {
                        VersionReply::FirmwareVersion(text(FIRMWARE_VERSION))
                    }
                    VersionRequest::DeviceType => VersionReply::DeviceType(text(DEVICE_TYPE)),
                };
                self.reply(Downlink::Version(reply));
                Ok(())
            }
            // No onboard app.
            Uplink::AppChannel(_) => Err(CrtpError::Unsupported),
            Uplink::LogToc(r) => {
                let reply = match r {
                    TocRequest::GetInfo => LogTocReply::Info {
                        count: LOG_TOC.len() as u16,
                        crc: self.log_crc,
                        max_blocks: LOG_MAX_BLOCKS as u8,
                        max_ops: LOG_MAX_OPS as u8,
                    },
                    TocRequest::GetItem { id } => match log::toc_entry(id) {
                        Some(entry) => LogTocReply::Item { id, entry },
                        None => LogTocReply::NoItem,
                    },
                };
                self.reply(Downlink::LogToc(reply));
                Ok(())
            }
            Uplink::LogControl(c) => self.log_control(c),
            Uplink::ParamToc(r) => {
                let reply = match r {
                    TocRequest::GetInfo => ParamTocReply::Info {
                        count: param::count() as u16,
                        crc: self.param_crc,
                    },
                    TocRequest::GetItem { id } => match param::toc_entry(id) {
                        Some(entry) => ParamTocReply::Item { id, entry },
                        None => ParamTocReply::NoItem,
                    },
                };
                self.reply(Downlink::ParamToc(reply));
                Ok(())
            }
            Uplink::ParamRead { id } => self.param_read(id),
            Uplink::ParamWrite(w) => self.param_write(w),
            Uplink::ParamMisc(ParamMiscRequest::SetByName(s)) => {
                let result = self.set_by_name(s.name().group(), s.name().name(), s.value());
                let errno = match result {
                    Ok(()) => 0,
                    Err(CrtpError::Param(ParamError::Unknown)) => errno::ENOENT,
                    Err(CrtpError::ReadOnly) => errno::EACCES,
                    Err(CrtpError::Param(ParamError::OutOfRange)) => errno::ERANGE,
                    Err(_) => errno::EINVAL,
                };
                self.reply(Downlink::ParamMisc(ParamMiscReply::SetByName {
                    name: *s.name(),
                    errno,
                }));
                result
            }
            Uplink::LinkEcho(p) => {
                self.reply(Downlink::LinkEcho(p));
                Ok(())
            }
            Uplink::LinkSource(_) => {
                let mut text = [0u8; MAX_PAYLOAD];
                if let Some(dst) = text.get_mut(..LINK_SOURCE_TEXT.len()) {
                    dst.copy_from_slice(LINK_SOURCE_TEXT);
                }
                let p = BoundedVec::from_slice(&text).unwrap_or_default();
                self.reply(Downlink::LinkSource(p));
                Ok(())
            }
            Uplink::LinkSink(_) | Uplink::Null(_) => Ok(()),
        }
    }

    // --- helpers ---------------------------------------------------------------------------

    fn reply(&mut self, d: Downlink) {
        self.queue.push(d.encode(), Kind::Reply);
    }

    fn hl_reply(&mut self, command: u8, payload: &[u8], errno: u8) {
        let echo = [
            payload.get(1).copied().unwrap_or(0),
            payload.get(2).copied().unwrap_or(0),
        ];
        self.reply(Downlink::HighLevel(HighLevelReply {
            command,
            echo,
            errno,
        }));
    }

    fn secs_to_ticks(s: f32) -> u32 {
        (s.max(0.0) * ATTITUDE_HZ as f32) as u32
    }

    /// Streamed setpoints hold priority over the high-level commander.
    fn stream_holds_priority(&self) -> bool {
        let warn = Self::secs_to_ticks(self.fw.params().setpoint_warn_s);
        self.stream_tick
            .is_some_and(|t| self.ticks.wrapping_sub(t) < warn && self.fw.state().motors_enabled())
    }

    /// Where the drone is: the filtered estimate with the motors on; on the ground (where
    /// the position filter does not run) the last pose, as the firmware's take-off uses.
    fn position_estimate(&self, t: &Telemetry) -> Vec3 {
        if t.state.motors_enabled() {
            t.position_m
        } else {
            self.last_pose_m.unwrap_or(t.position_m)
        }
    }

    fn pose_fresh(&self, t: &Telemetry) -> bool {
        u32::from(t.pose_age_ticks) <= Self::secs_to_ticks(self.fw.params().pose_timeout_s)
    }

    fn supervisor_bits_of(&self, t: &Telemetry) -> u16 {
        let state = t.state;
        let locked = state == FlightState::EmergencyStop;
        let flying = state.motors_enabled();
        let hl_active = flying && !self.stream_holds_priority();
        let hl_finished = match self.hl_goal {
            HlGoal::None => true,
            HlGoal::Takeoff => state != FlightState::TakingOff,
            HlGoal::GoTo(p) => (t.setpoint_raw_m - p).norm() < GOAL_REACHED_M,
            HlGoal::Land => !flying,
        };
        // Tilt beyond 60°: the body z axis's world z component below cos 60°.
        let tumbled = t.world_from_body.z_axis().z < 0.5;
        let flags = [
            !locked,                                     // canBeArmed
            self.armed,                                  // isArmed
            true,                                        // isAutoArmed
            self.armed && !locked && self.pose_fresh(t), // canFly
            flying,                                      // isFlying
            tumbled,                                     // isTumbled
            locked,                                      // isLocked
            false,                                       // isCrashed (no crash detection)
            hl_active,                                   // hlControlActive
            hl_active && hl_finished,                    // hlTrajFinished
            !hl_active,                                  // hlControlDisabled
        ];
        flags
            .iter()
            .enumerate()
            .fold(0u16, |bits, (i, &f)| bits | (u16::from(f) << i))
    }

    /// Motors off and idle, without the emergency-stop latch (stop setpoint, HL stop,
    /// disarm in flight). Nothing happens when the motors are already off.
    fn stop_motors(&mut self) {
        if self.fw.state().motors_enabled() {
            let _ = self.fw.command(Command::EmergencyStop);
            let _ = self.fw.command(Command::Reset);
        }
        self.stream_tick = None;
        self.velocity_ref = None;
        self.hl_goal = HlGoal::None;
    }

    fn emergency_stop(&mut self) {
        let _ = self.fw.command(Command::EmergencyStop);
        self.estop_watchdog = None;
        self.stream_tick = None;
        self.velocity_ref = None;
        self.hl_goal = HlGoal::None;
    }

    /// Arms or disarms; returns whether the request was taken.
    fn arm(&mut self, arm: bool) -> bool {
        if arm {
            if self.fw.state() == FlightState::EmergencyStop {
                return false;
            }
            self.armed = true;
        } else {
            self.stop_motors();
            self.armed = false;
        }
        true
    }

    /// Leaves the emergency-stop latch (the stock needs a reboot; here the firmware's reset).
    fn recover(&mut self) -> bool {
        if self.fw.state() == FlightState::EmergencyStop {
            self.fw.command(Command::Reset).is_ok()
        } else {
            true
        }
    }

    fn supervisor(&mut self, c: SupervisorCommand) -> Result<(), CrtpError> {
        match c {
            SupervisorCommand::Arm(arm) => {
                let success = self.arm(arm);
                self.reply(Downlink::Supervisor(SupervisorCommandReply::Arm {
                    success,
                    is_armed: self.armed,
                }));
            }
            SupervisorCommand::Recover => {
                let success = self.recover();
                let is_recovered = self.fw.state() != FlightState::EmergencyStop;
                self.reply(Downlink::Supervisor(SupervisorCommandReply::Recover {
                    success,
                    is_recovered,
                }));
            }
            SupervisorCommand::EmergencyStop => self.emergency_stop(),
            SupervisorCommand::EmergencyStopWatchdog => self.estop_watchdog = Some(self.ticks),
        }
        Ok(())
    }

    // --- streamed setpoints -----------------------------------------------------------------

    /// A streamed command: refused when disarmed; takes priority over the HL commander.
    fn stream(&mut self, command: Command) -> Result<(), CrtpError> {
        if !self.armed {
            return Err(CrtpError::NotArmed);
        }
        self.fw.command(command)?;
        self.stream_tick = Some(self.ticks);
        self.hl_goal = HlGoal::None;
        Ok(())
    }

    fn manual(&mut self, input: ManualInput) -> Result<(), CrtpError> {
        self.stream(Command::Manual(input))?;
        self.velocity_ref = None;
        Ok(())
    }

    fn position_setpoint(&mut self, sp: Setpoint) -> Result<(), CrtpError> {
        self.stream(Command::Setpoint(sp))?;
        self.velocity_ref = None;
        Ok(())
    }

    /// Velocity setpoints: the position reference is integrated onboard from where the drone
    /// is (when a velocity stream starts) at each packet's arrival; `z_m` replaces its height.
    fn velocity(
        &mut self,
        v_world: Vec3,
        z_m: Option<f32>,
        yaw_rate_deg_s: f32,
    ) -> Result<(), CrtpError> {
        if !v_world.is_finite() || !yaw_rate_deg_s.is_finite() {
            return Err(CommandError::NotFinite.into());
        }
        let warn = Self::secs_to_ticks(self.fw.params().setpoint_warn_s);
        let (mut p, dt) = match self.velocity_ref {
            Some((p, tick))
                if self.stream_holds_priority() && self.ticks.wrapping_sub(tick) < warn =>
            {
                let dt = self.ticks.wrapping_sub(tick) as f32 / ATTITUDE_HZ as f32;
                (p, dt.min(VELOCITY_MAX_DT_S))
            }
            _ => {
                let t = self.fw.telemetry();
                (self.position_estimate(&t), 0.0)
            }
        };
        p += v_world * dt;
        if let Some(z) = z_m {
            p.z = z;
        }
        let sp = Setpoint {
            position_m: p,
            velocity_m_s: if z_m.is_some() {
                Vec3::new(v_world.x, v_world.y, 0.0)
            } else {
                v_world
            },
            acceleration_m_s2: Vec3::ZERO,
            yaw: YawSetpoint::Rate(yaw_rate_deg_s.to_radians()),
        };
        self.stream(Command::Setpoint(sp))?;
        self.velocity_ref = Some((p, self.ticks));
        Ok(())
    }

    fn setpoint(&mut self, s: WireSetpoint) -> Result<(), CrtpError> {
        match s {
            WireSetpoint::Stop => {
                self.stop_motors();
                Ok(())
            }
            WireSetpoint::Position(p) => self.position_setpoint(Setpoint::position(
                Vec3::from_array(p.pos_m),
                p.yaw_deg.to_radians(),
            )),
            // Legacy ids: the stock negates the yaw rate (and cflib sends it negated).
            WireSetpoint::VelocityWorldLegacy(v) => {
                self.velocity(Vec3::from_array(v.vel_m_s), None, -v.yaw_rate_deg_s)
            }
            WireSetpoint::VelocityWorld(v) => {
                self.velocity(Vec3::from_array(v.vel_m_s), None, v.yaw_rate_deg_s)
            }
            WireSetpoint::HoverLegacy(h) | WireSetpoint::Hover(h) => {
                let rate = if matches!(s, WireSetpoint::HoverLegacy(_)) {
                    -h.yaw_rate_deg_s
                } else {
                    h.yaw_rate_deg_s
                };
                if !h.z_m.is_finite() {
                    return Err(CommandError::NotFinite.into());
                }
                // Body-frame velocity turned by the current heading.
                let yaw = self.fw.telemetry().world_from_body.to_euler_zyx().2;
                let (s, c) = libm::sincosf(yaw);
                let v = Vec3::new(
                    c * h.vx_body_m_s - s * h.vy_body_m_s,
                    s * h.vx_body_m_s + c * h.vy_body_m_s,
                    0.0,
                );
                self.velocity(v, Some(h.z_m), rate)
            }
            WireSetpoint::FullState(f) => {
                let milli = |v: [i16; 3]| Vec3::from_array(v.map(|x| f32::from(x) / 1000.0));
                let [x, y, z, w] = decompress_quat(f.quat);
                let yaw = Quat::new(w, x, y, z).to_euler_zyx().2;
                // Body rates are not used: the attitude follows from the force law.
                self.position_setpoint(Setpoint {
                    position_m: milli(f.pos_mm),
                    velocity_m_s: milli(f.vel_mm_s),
                    acceleration_m_s2: milli(f.acc_mm_s2),
                    yaw: YawSetpoint::Angle(yaw),
                })
            }
            WireSetpoint::Manual(m) => {
                if m.rate {
                    return Err(CrtpError::Unsupported);
                }
                self.manual(ManualInput {
                    roll_deg: m.roll,
                    pitch_deg: -m.pitch,
                    yaw_rate_deg_s: m.yaw_rate_deg_s,
                    thrust: legacy_thrust(m.thrust),
                })
            }
            WireSetpoint::ZDistanceLegacy(_)
            | WireSetpoint::ZDistance(_)
            | WireSetpoint::AltHold(_)
            | WireSetpoint::Cppm(_) => Err(CrtpError::Unsupported),
        }
    }

    // --- localization ----------------------------------------------------------------------

    fn pose(&mut self, position_m: Vec3, q: Quat) -> Result<(), CrtpError> {
        if !position_m.is_finite() || position_m.norm() >= 1000.0 {
            return Err(CrtpError::InvalidValue);
        }
        if !q.is_finite() || q.norm_squared() < 1e-6 {
            return Err(CrtpError::InvalidValue);
        }
        self.pending_pose = Some(MocapPose {
            position_m,
            mocap_from_marker: q,
        });
        Ok(())
    }

    /// A position without orientation: the orientation handed on is the AHRS's own estimate
    /// (turned into the marker frame), so the mocap correction of the attitude is zero and the
    /// heading is held by the gyro alone.
    fn position_only(&mut self, position_m: Vec3) -> Result<(), CrtpError> {
        let p = self.fw.params();
        let marker_from_body =
            Quat::new(p.calib_qbm_w, p.calib_qbm_x, p.calib_qbm_y, p.calib_qbm_z)
                .normalize_or_identity();
        let q = self.fw.telemetry().world_from_body * marker_from_body.conjugate();
        self.pose(position_m, q)
    }

    fn localization(&mut self, l: Localization) -> Result<(), CrtpError> {
        let mm = |v: [i16; 3]| Vec3::from_array(v.map(|x| f32::from(x) / 1000.0));
        match l {
            Localization::ExtPosition { pos_m } => self.position_only(Vec3::from_array(pos_m)),
            Localization::ExtPose { pos_m, quat_xyzw } => {
                let [x, y, z, w] = quat_xyzw;
                self.pose(Vec3::from_array(pos_m), Quat::new(w, x, y, z))
            }
            // Other drones' items are peers' poses: not used (no peer localization).
            Localization::ExtPosePacked(items) => {
                match items.iter().rev().find(|i| i.id == self.radio_id) {
                    Some(item) => {
                        let [x, y, z, w] = decompress_quat(item.quat);
                        self.pose(mm(item.pos_mm), Quat::new(w, x, y, z))
                    }
                    None => Ok(()),
                }
            }
            Localization::ExtPositionPacked(items) => {
                match items.iter().rev().find(|i| i.id == self.radio_id) {
                    Some(item) => self.position_only(mm(item.pos_mm)),
                    None => Ok(()),
                }
            }
            Localization::EmergencyStop => {
                self.emergency_stop();
                Ok(())
            }
            Localization::EmergencyStopWatchdog => {
                self.estop_watchdog = Some(self.ticks);
                Ok(())
            }
        }
    }

    // --- high-level commander --------------------------------------------------------------

    fn in_group(&self, mask: u8) -> bool {
        mask == 0 || mask & self.group_mask != 0
    }

    /// A high-level command that moves the drone.
    fn hl_command(&mut self, command: Command, goal: HlGoal) -> Result<(), CrtpError> {
        if !self.armed && matches!(command, Command::Takeoff { .. } | Command::GoTo { .. }) {
            return Err(CrtpError::NotArmed);
        }
        if self.stream_holds_priority() {
            return Err(CrtpError::Busy);
        }
        self.fw.command(command)?;
        self.stream_tick = None;
        self.velocity_ref = None;
        self.hl_goal = goal;
        Ok(())
    }

    fn takeoff(&mut self, height_m: f32, relative: bool) -> Result<(), CrtpError> {
        if !height_m.is_finite() {
            return Err(CommandError::NotFinite.into());
        }
        let above = if relative {
            height_m
        } else {
            let t = self.fw.telemetry();
            height_m - self.position_estimate(&t).z
        };
        self.hl_command(Command::Takeoff { height_m: above }, HlGoal::Takeoff)
    }

    fn high_level(&mut self, h: HighLevel) -> Result<(), CrtpError> {
        let group = match h {
            HighLevel::SetGroupMask { .. } => 0,
            HighLevel::Stop { group_mask } => group_mask,
            HighLevel::GoToV1(g) | HighLevel::GoTo(g) => g.group_mask,
            HighLevel::StartTrajectoryV1(s) | HighLevel::StartTrajectory(s) => s.group_mask,
            HighLevel::DefineTrajectory(_) => 0,
            HighLevel::Takeoff(t) | HighLevel::Land(t) => t.group_mask,
            HighLevel::TakeoffWithVelocity(t) | HighLevel::LandWithVelocity(t) => t.group_mask,
            HighLevel::Spiral(s) => s.group_mask,
        };
        if !self.in_group(group) {
            // Not addressed to this drone: answered with 0, as the stock.
            return Ok(());
        }
        match h {
            HighLevel::SetGroupMask { group_mask } => {
                self.group_mask = group_mask;
                Ok(())
            }
            HighLevel::Stop { .. } => {
                self.stop_motors();
                Ok(())
            }
            HighLevel::Takeoff(t) => self.takeoff(t.height_m, false),
            HighLevel::TakeoffWithVelocity(t) => self.takeoff(t.height_m, t.height_is_relative),
            HighLevel::Land(_) | HighLevel::LandWithVelocity(_) => {
                self.hl_command(Command::Land, HlGoal::Land)
            }
            HighLevel::GoToV1(g) | HighLevel::GoTo(g) => {
                let goal = Vec3::from_array(g.pos_m);
                if !goal.is_finite() || !g.yaw_rad.is_finite() {
                    return Err(CommandError::NotFinite.into());
                }
                let (position_m, yaw_rad) = if g.relative {
                    let t = self.fw.telemetry();
                    (
                        t.setpoint_raw_m + goal,
                        t.world_from_body.to_euler_zyx().2 + g.yaw_rad,
                    )
                } else {
                    (goal, g.yaw_rad)
                };
                self.hl_command(
                    Command::GoTo {
                        position_m,
                        yaw_rad,
                    },
                    HlGoal::GoTo(position_m),
                )
            }
            HighLevel::StartTrajectoryV1(_)
            | HighLevel::StartTrajectory(_)
            | HighLevel::DefineTrajectory(_)
            | HighLevel::Spiral(_) => Err(CrtpError::Unsupported),
        }
    }

    /// TAKEOFF (1) and LAND (2) of the old high-level commander, removed from the stock in
    /// 2023 and not decoded by the protocol crate: `[cmd, group u8, height f32, duration f32]`,
    /// height absolute.
    fn high_level_v1(&mut self, payload: &[u8]) -> Result<(), CrtpError> {
        let [cmd, group, h0, h1, h2, h3, _, _, _, _] = *payload else {
            return Err(CrtpError::Decode(DecodeError::WrongLength {
                expected: 10,
                got: payload.len(),
            }));
        };
        let height_m = f32::from_le_bytes([h0, h1, h2, h3]);
        let result = if !self.in_group(group) {
            Ok(())
        } else if cmd == 1 {
            self.takeoff(height_m, false)
        } else {
            self.hl_command(Command::Land, HlGoal::Land)
        };
        let errno = result.err().map_or(0, CrtpError::errno);
        self.hl_reply(cmd, payload, errno);
        result
    }

    // --- memory ----------------------------------------------------------------------------

    /// Memory port: the drone has no memories (no trajectory memory, no decks); cflib asks for
    /// the count while connecting.
    fn memory(&mut self, channel: u8, payload: &[u8]) -> Result<(), CrtpError> {
        match (channel, payload) {
            (0, [0x01]) => {
                let header = Header::new(Port::Memory, 0).to_byte();
                if let Ok(p) = RawPacket::new(header, &[0x01, 0]) {
                    self.queue.push(p, Kind::Reply);
                }
                Ok(())
            }
            _ => Err(CrtpError::Unsupported),
        }
    }

    // --- log -------------------------------------------------------------------------------

    fn log_control(&mut self, c: LogControl) -> Result<(), CrtpError> {
        let now = self.clock_ms();
        let (block_id, result) = match c {
            LogControl::CreateBlock {
                block_id,
                variables,
            } => (block_id, self.blocks.create(block_id, &variables)),
            LogControl::AppendBlock {
                block_id,
                variables,
            } => (block_id, self.blocks.append(block_id, &variables)),
            LogControl::DeleteBlock { block_id } => (block_id, self.blocks.delete(block_id)),
            LogControl::StartBlock {
                block_id,
                period_10ms,
            } => (
                block_id,
                self.blocks
                    .start(block_id, u32::from(period_10ms) * 10, now),
            ),
            LogControl::StartBlockMs {
                block_id,
                period_ms,
            } => (
                block_id,
                self.blocks.start(block_id, u32::from(period_ms), now),
            ),
            LogControl::StopBlock { block_id } => (block_id, self.blocks.stop(block_id)),
            LogControl::Reset => {
                self.blocks.reset();
                (0, Ok(()))
            }
        };
        let errno = result.err().unwrap_or(0);
        self.reply(Downlink::LogControl(LogControlReply {
            command: c.command(),
            block_id,
            errno,
        }));
        result.map_err(|errno| CrtpError::Log { errno })
    }

    // --- param -----------------------------------------------------------------------------

    fn param_value(&self, e: &param::Entry) -> ([u8; 4], usize) {
        e.value_bytes(self.fw.params(), self.group_mask, self.en_high_level)
    }

    fn param_read(&mut self, id: u16) -> Result<(), CrtpError> {
        let Some(e) = param::entry(id) else {
            self.reply(Downlink::ParamRead(ParamReadReply {
                id,
                status: errno::ENOENT,
                value: BoundedVec::new(),
            }));
            return Err(CrtpError::Param(ParamError::Unknown));
        };
        let (bytes, n) = self.param_value(&e);
        self.reply(Downlink::ParamRead(ParamReadReply {
            id,
            status: 0,
            value: BoundedVec::from_slice(bytes.get(..n).unwrap_or(&[])).unwrap_or_default(),
        }));
        Ok(())
    }

    /// Stores `value` (already checked to be of the entry's type).
    fn param_store(&mut self, e: &param::Entry, value: ParamValue) -> Result<(), CrtpError> {
        if e.read_only() {
            return Err(CrtpError::ReadOnly);
        }
        match (*e, value) {
            (param::Entry::Law(i), ParamValue::F32(v)) => {
                self.fw.set_param_index(i, v).map_err(CrtpError::Param)
            }
            (param::Entry::Extra(x), ParamValue::U8(v)) if x.kind == param::Extra::GroupMask => {
                self.group_mask = v;
                Ok(())
            }
            (param::Entry::Extra(x), ParamValue::U8(v)) if x.kind == param::Extra::EnHighLevel => {
                self.en_high_level = v;
                Ok(())
            }
            _ => Err(CrtpError::ReadOnly),
        }
    }

    /// A write: echoed with the value as stored (the old one when refused: out of range, NaN).
    /// Writes to read-only or unknown parameters get no answer, as the stock.
    fn param_write(&mut self, w: ParamWrite) -> Result<(), CrtpError> {
        let e = param::entry(w.id).ok_or(CrtpError::Param(ParamError::Unknown))?;
        if e.read_only() {
            return Err(CrtpError::ReadOnly);
        }
        let value = ParamValue::decode(e.ty(), &w.value).map_err(CrtpError::Decode)?;
        let result = self.param_store(&e, value);
        let (bytes, n) = self.param_value(&e);
        self.reply(Downlink::ParamWrite(ParamWrite {
            id: w.id,
            value: BoundedVec::from_slice(bytes.get(..n).unwrap_or(&[])).unwrap_or_default(),
        }));
        result
    }

    fn set_by_name(
        &mut self,
        group: &[u8],
        name: &[u8],
        value: ParamValue,
    ) -> Result<(), CrtpError> {
        let id = param::find(group, name).ok_or(CrtpError::Param(ParamError::Unknown))?;
        let e = param::entry(id).ok_or(CrtpError::Param(ParamError::Unknown))?;
        if e.read_only() {
            return Err(CrtpError::ReadOnly);
        }
        if value.value_type() != e.ty() {
            return Err(CrtpError::InvalidValue);
        }
        self.param_store(&e, value)
    }
}

/// The stock legacy thrust handling: below 1000 → 0, above 60000 → 60000.
fn legacy_thrust(thrust: u16) -> u16 {
    if thrust < MIN_THRUST {
        0
    } else {
        thrust.min(MAX_THRUST)
    }
}
