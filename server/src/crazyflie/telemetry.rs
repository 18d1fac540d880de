//! What the server wants from a drone's log, typed: [`Telemetry`], and which log variable
//! fills which field.

use swarmdeck_firmware::{FlightState, Quat};
use swarmdeck_protocol::LogValue;

/// The log variables the server asks for by default. `a|b` means "`a`, or `b` where the TOC
/// lacks `a`" (`swarmdeck.spx` is this firmware's setpoint, `ctrltarget.x` the stock one).
/// `swarmdeck.*` variables are this firmware's own: stock Crazyflies lack them and the
/// matching [`Telemetry`] fields stay `None`; what stock firmware offers instead
/// (`docs/mocap-stream.md`, "Telemetry from stock firmware"): the state estimate, the
/// attitude as angles (`stabilizer.*` where `stateEstimate.roll` is missing), the controller
/// target, the battery, and the supervisor's bitfield for the flight state
/// ([`stock_flight_status`]). Stock firmware has no force estimate ([`LogProfile::Stock`]).
pub const TELEMETRY_VARIABLES: &[&str] = &[
    "stateEstimate.x",
    "stateEstimate.y",
    "stateEstimate.z",
    "stateEstimate.vx",
    "stateEstimate.vy",
    "stateEstimate.vz",
    "stateEstimate.qx",
    "stateEstimate.qy",
    "stateEstimate.qz",
    "stateEstimate.qw",
    "swarmdeck.spx|ctrltarget.x",
    "swarmdeck.spy|ctrltarget.y",
    "swarmdeck.spz|ctrltarget.z",
    "swarmdeck.fex",
    "swarmdeck.fey",
    "swarmdeck.fez",
    "swarmdeck.thrust",
    "pm.vbat",
    "pm.current",
    "swarmdeck.state",
    "swarmdeck.poseAge",
    "stateEstimate.roll|stabilizer.roll",
    "stateEstimate.pitch|stabilizer.pitch",
    "stateEstimate.yaw|stabilizer.yaw",
    "supervisor.info",
];

/// The `swarmdeck.*` variables whose presence makes a drone one of ours: the force estimate
/// and the flight state.
pub const SWARMDECK_VARIABLES: &[&str] = &[
    "swarmdeck.fex",
    "swarmdeck.fey",
    "swarmdeck.fez",
    "swarmdeck.state",
];

/// What a drone's log offers, from its TOC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogProfile {
    /// This firmware (the simulator's drones, our app on a Crazyflie): force estimate, flight
    /// state and detection events (collision reaction and landing as flight states).
    Swarmdeck,
    /// Stock Crazyflie firmware: no force estimate, the flight state only as the supervisor's
    /// bitfield, no collision detection.
    Stock,
}

impl LogProfile {
    /// The profile of a TOC: [`Self::Swarmdeck`] when it has every [`SWARMDECK_VARIABLES`].
    pub fn of_toc(toc: &super::LogToc) -> Self {
        if SWARMDECK_VARIABLES.iter().all(|v| toc.find(v).is_some()) {
            Self::Swarmdeck
        } else {
            Self::Stock
        }
    }
}

/// Bits of the stock supervisor's `supervisor.info` (bit `n − 1` answers supervisor query
/// `n`; `docs/mocap-stream.md`).
pub mod supervisor_bits {
    /// The drone may be armed.
    pub const CAN_BE_ARMED: u16 = 1 << 0;
    /// Armed.
    pub const IS_ARMED: u16 = 1 << 1;
    /// Ready to fly (armed, sensors and position fine).
    pub const CAN_FLY: u16 = 1 << 3;
    /// The motors are running: flying.
    pub const IS_FLYING: u16 = 1 << 4;
    /// Upside down or tilted far.
    pub const IS_TUMBLED: u16 = 1 << 5;
    /// Locked (emergency stop, or tumbled for long): needs a reboot or a crash recovery.
    pub const IS_LOCKED: u16 = 1 << 6;
    /// Crashed.
    pub const IS_CRASHED: u16 = 1 << 7;
}

/// A stock drone's flight status from its supervisor bits and what the server infers from its
/// own commands and the mocap (`inferred`): the bits say whether it flies or is locked, the
/// commands say whether it is taking off or landing.
pub fn stock_flight_status(
    bits: u16,
    inferred: swarmdeck_protocol::console::FlightStatus,
) -> swarmdeck_protocol::console::FlightStatus {
    use supervisor_bits::*;
    use swarmdeck_protocol::console::FlightStatus as S;
    if bits & (IS_LOCKED | IS_CRASHED) != 0 {
        return S::EmergencyStop;
    }
    if bits & IS_FLYING != 0 {
        match inferred {
            S::TakingOff | S::Landing | S::CollisionReaction | S::FailsafeDescent => inferred,
            _ => S::Flying,
        }
    } else {
        match inferred {
            // Before the motors spin up, and after an emergency stop, the commands know better.
            S::Idle | S::TakingOff | S::EmergencyStop => inferred,
            _ => S::Landed,
        }
    }
}

/// Which [`Telemetry`] field a log variable fills (vector components by index).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Field {
    Position(u8),
    Velocity(u8),
    /// x, y, z, w.
    Quat(u8),
    /// Stock roll, pitch (legacy sign), yaw [deg].
    RpyDeg(u8),
    Setpoint(u8),
    Force(u8),
    Thrust,
    BatteryV,
    CurrentA,
    FlightState,
    PoseAge,
    SupervisorInfo,
}

impl Field {
    /// Variables with the same group key belong together (a vector): the client keeps them
    /// in one log block so that they are sampled at the same instant.
    pub(crate) fn group_key(self) -> Option<u8> {
        Some(match self {
            Self::Position(_) => 0,
            Self::Velocity(_) => 1,
            Self::Quat(_) => 2,
            Self::RpyDeg(_) => 3,
            Self::Setpoint(_) => 4,
            Self::Force(_) => 5,
            _ => return None,
        })
    }
}

/// The field a TOC variable (`group.name`) fills, if the server knows it.
pub(crate) fn field_of(name: &str) -> Option<Field> {
    use Field::*;
    Some(match name {
        "stateEstimate.x" => Position(0),
        "stateEstimate.y" => Position(1),
        "stateEstimate.z" => Position(2),
        "stateEstimate.vx" => Velocity(0),
        "stateEstimate.vy" => Velocity(1),
        "stateEstimate.vz" => Velocity(2),
        "stateEstimate.qx" => Quat(0),
        "stateEstimate.qy" => Quat(1),
        "stateEstimate.qz" => Quat(2),
        "stateEstimate.qw" => Quat(3),
        "stateEstimate.roll" => RpyDeg(0),
        "stateEstimate.pitch" => RpyDeg(1),
        "stateEstimate.yaw" => RpyDeg(2),
        // Stock: the same state, logged by the stabilizer (degrees, legacy pitch sign).
        "stabilizer.roll" => RpyDeg(0),
        "stabilizer.pitch" => RpyDeg(1),
        "stabilizer.yaw" => RpyDeg(2),
        "swarmdeck.spx" | "ctrltarget.x" => Setpoint(0),
        "swarmdeck.spy" | "ctrltarget.y" => Setpoint(1),
        "swarmdeck.spz" | "ctrltarget.z" => Setpoint(2),
        "swarmdeck.fex" => Force(0),
        "swarmdeck.fey" => Force(1),
        "swarmdeck.fez" => Force(2),
        "swarmdeck.thrust" => Thrust,
        "pm.vbat" => BatteryV,
        "pm.current" => CurrentA,
        "swarmdeck.state" => FlightState,
        "swarmdeck.poseAge" => PoseAge,
        "supervisor.info" => SupervisorInfo,
        _ => return None,
    })
}

/// The flight state a drone logs (`swarmdeck.state`): this firmware's states, or the raw
/// code when it is not one of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReportedFlightState {
    /// A known state.
    Known(FlightState),
    /// A code this server does not know.
    Unknown(u8),
}

impl ReportedFlightState {
    /// The state for a logged code.
    pub fn from_code(code: u8) -> Self {
        use FlightState::*;
        Self::Known(match code {
            0 => Idle,
            1 => TakingOff,
            2 => Flying,
            3 => Landing,
            4 => Landed,
            5 => CollisionReaction,
            6 => FailsafeDescent,
            7 => EmergencyStop,
            c => return Self::Unknown(c),
        })
    }
}

/// The latest telemetry decoded from a drone's log blocks. A field is `None` until a value
/// arrived, and forever when the drone's TOC lacks its variables (see
/// [`super::LogClient::missing`]). Vectors are `Some` once every component arrived. Fields
/// from different log blocks may be up to one period apart.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Telemetry {
    /// Drone time of the newest log data packet [ms] (its 24-bit timestamp, unwrapped).
    pub timestamp_ms: u64,
    /// Position estimate `stateEstimate.{x,y,z}` [m].
    pub position_m: Option<[f32; 3]>,
    /// Velocity estimate `stateEstimate.{vx,vy,vz}` [m/s].
    pub velocity_m_s: Option<[f32; 3]>,
    /// Attitude `world_from_body` `stateEstimate.{qw,qx,qy,qz}`, as `[w, x, y, z]`.
    pub attitude_wxyz: Option<[f32; 4]>,
    /// Roll, pitch, yaw [rad] from `stateEstimate.{roll,pitch,yaw}` when logged, with the
    /// stock's inverted pitch undone (see [`Telemetry::roll_pitch_yaw_rad`] for a value from
    /// the quaternion).
    pub logged_roll_pitch_yaw_rad: Option<[f32; 3]>,
    /// Position setpoint `swarmdeck.sp{x,y,z}` or `ctrltarget.{x,y,z}` [m].
    pub setpoint_m: Option<[f32; 3]>,
    /// External-force estimate `swarmdeck.fe{x,y,z}` [N].
    pub force_estimate_n: Option<[f32; 3]>,
    /// Collective thrust command `swarmdeck.thrust` [N].
    pub thrust_n: Option<f32>,
    /// Battery voltage `pm.vbat` [V].
    pub battery_v: Option<f32>,
    /// Battery current `pm.current` [A].
    pub current_a: Option<f32>,
    /// Flight state `swarmdeck.state`.
    pub flight_state: Option<ReportedFlightState>,
    /// Ticks (2 ms) since the drone's last mocap pose, `swarmdeck.poseAge`.
    pub pose_age_ticks: Option<u16>,
    /// Supervisor bitfield `supervisor.info`.
    pub supervisor_info: Option<u16>,
}

impl Telemetry {
    /// Z-Y-X roll, pitch, yaw [rad]: from the quaternion when logged, else the logged angles.
    pub fn roll_pitch_yaw_rad(&self) -> Option<[f32; 3]> {
        match self.attitude_wxyz {
            Some([w, x, y, z]) => {
                let (r, p, y) = Quat { w, x, y, z }.to_euler_zyx();
                Some([r, p, y])
            }
            None => self.logged_roll_pitch_yaw_rad,
        }
    }

    /// The attitude `[w, x, y, z]`: the logged quaternion, else one made from the logged
    /// angles (a stock drone logs `stateEstimate.roll/pitch/yaw` or `stabilizer.*` only).
    pub fn attitude_or_angles_wxyz(&self) -> Option<[f32; 4]> {
        self.attitude_wxyz.or_else(|| {
            self.logged_roll_pitch_yaw_rad.map(|[r, p, y]| {
                let q = Quat::from_euler_zyx(r, p, y);
                [q.w, q.x, q.y, q.z]
            })
        })
    }
}

/// The components received so far.
#[derive(Debug, Clone, Default)]
pub(crate) struct Partial {
    position: [Option<f32>; 3],
    velocity: [Option<f32>; 3],
    quat_xyzw: [Option<f32>; 4],
    rpy_deg: [Option<f32>; 3],
    setpoint: [Option<f32>; 3],
    force: [Option<f32>; 3],
    thrust: Option<f32>,
    battery_v: Option<f32>,
    current_a: Option<f32>,
    state: Option<u8>,
    pose_age: Option<u16>,
    supervisor: Option<u16>,
}

fn put<const N: usize>(a: &mut [Option<f32>; N], i: u8, v: f32) {
    if let Some(slot) = a.get_mut(usize::from(i)) {
        *slot = Some(v);
    }
}

fn all<const N: usize>(a: &[Option<f32>; N]) -> Option<[f32; N]> {
    let mut out = [0.0; N];
    for (o, v) in out.iter_mut().zip(a) {
        *o = (*v)?;
    }
    Some(out)
}

/// An integer log value as `T`, saturating (floats truncate, NaN → 0).
fn int<T: TryFrom<i64> + Default>(v: &LogValue) -> T {
    let x = v.to_f64();
    let i = if x.is_nan() { 0 } else { x as i64 };
    T::try_from(i).unwrap_or_default()
}

impl Partial {
    pub(crate) fn set(&mut self, field: Field, value: &LogValue) {
        let f = value.to_f64() as f32;
        match field {
            Field::Position(i) => put(&mut self.position, i, f),
            Field::Velocity(i) => put(&mut self.velocity, i, f),
            Field::Quat(i) => put(&mut self.quat_xyzw, i, f),
            Field::RpyDeg(i) => put(&mut self.rpy_deg, i, f),
            Field::Setpoint(i) => put(&mut self.setpoint, i, f),
            Field::Force(i) => put(&mut self.force, i, f),
            Field::Thrust => self.thrust = Some(f),
            Field::BatteryV => self.battery_v = Some(f),
            Field::CurrentA => self.current_a = Some(f),
            Field::FlightState => self.state = Some(int(value)),
            Field::PoseAge => self.pose_age = Some(int(value)),
            Field::SupervisorInfo => self.supervisor = Some(int(value)),
        }
    }

    pub(crate) fn build(&self, timestamp_ms: u64) -> Telemetry {
        Telemetry {
            timestamp_ms,
            position_m: all(&self.position),
            velocity_m_s: all(&self.velocity),
            attitude_wxyz: all(&self.quat_xyzw).map(|[x, y, z, w]| [w, x, y, z]),
            logged_roll_pitch_yaw_rad: all(&self.rpy_deg)
                .map(|[r, p, y]| [r.to_radians(), -p.to_radians(), y.to_radians()]),
            setpoint_m: all(&self.setpoint),
            force_estimate_n: all(&self.force),
            thrust_n: self.thrust,
            battery_v: self.battery_v,
            current_a: self.current_a,
            flight_state: self.state.map(ReportedFlightState::from_code),
            pose_age_ticks: self.pose_age,
            supervisor_info: self.supervisor,
        }
    }
}
