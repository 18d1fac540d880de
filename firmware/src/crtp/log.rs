//! The log service (port 5): a static table of variables read from [`Telemetry`], and up to
//! 16 blocks that send them at a period.
//!
//! Each variable has a storage type (in the TOC) and is sent as the type the client asked for
//! (the low nibble of the request's type byte), converted as the stock firmware does: integers
//! are truncated to the narrower width (C casts), floats go to integers by a saturating cast
//! (NaN → 0; the stock's C cast is undefined there), to `FP16` by IEEE rounding.

use swarmdeck_protocol::log::{LOG_MAX_VALUE_BYTES, LogTocEntry, LogVariable};
use swarmdeck_protocol::{LogType, TocCrc, TocName, f32_to_f16_bits};

use crate::types::Telemetry;

/// Most log blocks at once (`LOG_MAX_BLOCKS`).
pub const LOG_MAX_BLOCKS: usize = 16;
/// Most variables over all blocks (`LOG_MAX_OPS`).
pub const LOG_MAX_OPS: usize = 128;
/// Most variables in one block (each takes at least one of the 26 value bytes).
const BLOCK_MAX_VARS: usize = LOG_MAX_VALUE_BYTES;

/// Errno codes the log service answers with (newlib values, as the stock firmware).
pub(crate) mod errno {
    pub(crate) const ENOENT: u8 = 2;
    pub(crate) const E2BIG: u8 = 7;
    pub(crate) const ENOMEM: u8 = 12;
    pub(crate) const EEXIST: u8 = 17;
    pub(crate) const EINVAL: u8 = 22;
}

/// What a log variable reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Var {
    X,
    Y,
    Z,
    Vx,
    Vy,
    Vz,
    Roll,
    Pitch,
    Yaw,
    Qx,
    Qy,
    Qz,
    Qw,
    Vbat,
    VbatMv,
    PmState,
    Current,
    SupervisorInfo,
    MotorPwm(u8),
    Fex,
    Fey,
    Fez,
    Spx,
    Spy,
    Spz,
    Pdx,
    Pdy,
    Pdz,
    State,
    MotorThrust(u8),
    Thrust,
    Mass,
    PoseAge,
    /// `stabilizer.thrust`: the collective command in the stock's motor units.
    StockThrust,
    DesiredRoll,
    DesiredPitch,
    DesiredYaw,
    /// Desired body rate about axis 0, 1, 2 (x, y, z).
    DesiredRate(u8),
    /// Filtered gyro about axis 0, 1, 2.
    Gyro(u8),
    /// Desired position along axis 0, 1 (body-yaw frame) or 2 (world z).
    TargetPosition(u8),
    /// Desired velocity along axis 0, 1 (body-yaw frame) or 2 (world z).
    TargetVelocity(u8),
    /// Bit `n` of the supervisor bitfield as 0/1.
    SupervisorBit(u8),
}

/// One row of the log TOC.
#[derive(Clone, Copy, Debug)]
pub struct LogTocDef {
    /// The group (before the dot in `group.name`).
    pub group: &'static str,
    /// The name within the group.
    pub name: &'static str,
    /// The storage type.
    pub ty: LogType,
    /// The unit of the value as sent (`"-"` for a pure number, a bitfield or a code).
    pub unit: &'static str,
    /// One line: what it is.
    pub doc: &'static str,
    pub(crate) var: Var,
}

const fn v(
    group: &'static str,
    name: &'static str,
    ty: LogType,
    unit: &'static str,
    var: Var,
    doc: &'static str,
) -> LogTocDef {
    LogTocDef {
        group,
        name,
        ty,
        unit,
        doc,
        var,
    }
}

use LogType::{F32, I8, U8, U16};

/// The log TOC, in id order. Every group but `swarmdeck.*` carries a stock name with the
/// stock's type, unit and sign conventions (degrees, legacy pitch sign, PWM units: converted
/// in [`read`] only); `swarmdeck.*` are this firmware's own. `docs/crtp-variables.md` lists
/// them all (a test keeps it in step with this table).
pub const LOG_TOC: &[LogTocDef] = &[
    v(
        "stateEstimate",
        "x",
        F32,
        "m",
        Var::X,
        "Estimated position x (mocap frame): the position filter's in flight, the latest pose on the ground.",
    ),
    v(
        "stateEstimate",
        "y",
        F32,
        "m",
        Var::Y,
        "Estimated position y.",
    ),
    v(
        "stateEstimate",
        "z",
        F32,
        "m",
        Var::Z,
        "Estimated position z (up).",
    ),
    v(
        "stateEstimate",
        "vx",
        F32,
        "m/s",
        Var::Vx,
        "Estimated velocity x (mocap frame).",
    ),
    v(
        "stateEstimate",
        "vy",
        F32,
        "m/s",
        Var::Vy,
        "Estimated velocity y.",
    ),
    v(
        "stateEstimate",
        "vz",
        F32,
        "m/s",
        Var::Vz,
        "Estimated velocity z.",
    ),
    v(
        "stateEstimate",
        "roll",
        F32,
        "deg",
        Var::Roll,
        "AHRS roll, positive right side down.",
    ),
    v(
        "stateEstimate",
        "pitch",
        F32,
        "deg",
        Var::Pitch,
        "AHRS pitch, stock legacy sign: positive nose up.",
    ),
    v(
        "stateEstimate",
        "yaw",
        F32,
        "deg",
        Var::Yaw,
        "AHRS yaw, counter-clockwise seen from above.",
    ),
    v(
        "stateEstimate",
        "qx",
        F32,
        "-",
        Var::Qx,
        "AHRS attitude quaternion x (body to mocap frame).",
    ),
    v(
        "stateEstimate",
        "qy",
        F32,
        "-",
        Var::Qy,
        "AHRS attitude quaternion y.",
    ),
    v(
        "stateEstimate",
        "qz",
        F32,
        "-",
        Var::Qz,
        "AHRS attitude quaternion z.",
    ),
    v(
        "stateEstimate",
        "qw",
        F32,
        "-",
        Var::Qw,
        "AHRS attitude quaternion w.",
    ),
    v(
        "pm",
        "vbat",
        F32,
        "V",
        Var::Vbat,
        "Battery voltage (filtered).",
    ),
    v("pm", "vbatMV", U16, "mV", Var::VbatMv, "Battery voltage."),
    v(
        "pm",
        "state",
        I8,
        "-",
        Var::PmState,
        "Power state: 0 on battery, 3 low power (sag-compensated voltage below pm.lowV).",
    ),
    v(
        "pm",
        "current",
        F32,
        "A",
        Var::Current,
        "Battery current (filtered).",
    ),
    v(
        "supervisor",
        "info",
        U16,
        "-",
        Var::SupervisorInfo,
        "Supervisor bitfield, bit n-1 = query n: canBeArmed, isArmed, isAutoArmed, canFly, isFlying, isTumbled, isLocked, isCrashed, hlControlActive, hlTrajFinished, hlControlDisabled.",
    ),
    v(
        "motor",
        "m1",
        U16,
        "PWM",
        Var::MotorPwm(0),
        "Motor 1 (front right) PWM command, 0-65535.",
    ),
    v(
        "motor",
        "m2",
        U16,
        "PWM",
        Var::MotorPwm(1),
        "Motor 2 (back right) PWM command.",
    ),
    v(
        "motor",
        "m3",
        U16,
        "PWM",
        Var::MotorPwm(2),
        "Motor 3 (back left) PWM command.",
    ),
    v(
        "motor",
        "m4",
        U16,
        "PWM",
        Var::MotorPwm(3),
        "Motor 4 (front left) PWM command.",
    ),
    v(
        "swarmdeck",
        "fex",
        F32,
        "N",
        Var::Fex,
        "External-force estimate x (mocap frame).",
    ),
    v(
        "swarmdeck",
        "fey",
        F32,
        "N",
        Var::Fey,
        "External-force estimate y.",
    ),
    v(
        "swarmdeck",
        "fez",
        F32,
        "N",
        Var::Fez,
        "External-force estimate z.",
    ),
    v(
        "swarmdeck",
        "spx",
        F32,
        "m",
        Var::Spx,
        "Raw position setpoint x (after the collision offset).",
    ),
    v(
        "swarmdeck",
        "spy",
        F32,
        "m",
        Var::Spy,
        "Raw position setpoint y.",
    ),
    v(
        "swarmdeck",
        "spz",
        F32,
        "m",
        Var::Spz,
        "Raw position setpoint z.",
    ),
    v(
        "swarmdeck",
        "pdx",
        F32,
        "m",
        Var::Pdx,
        "Filtered desired position x.",
    ),
    v(
        "swarmdeck",
        "pdy",
        F32,
        "m",
        Var::Pdy,
        "Filtered desired position y.",
    ),
    v(
        "swarmdeck",
        "pdz",
        F32,
        "m",
        Var::Pdz,
        "Filtered desired position z.",
    ),
    v(
        "swarmdeck",
        "state",
        U8,
        "-",
        Var::State,
        "Flight state: 0 idle, 1 taking off, 2 flying, 3 landing, 4 landed, 5 collision reaction, 6 failsafe descent, 7 emergency stop.",
    ),
    v(
        "swarmdeck",
        "m1",
        F32,
        "N",
        Var::MotorThrust(0),
        "Motor 1 thrust command.",
    ),
    v(
        "swarmdeck",
        "m2",
        F32,
        "N",
        Var::MotorThrust(1),
        "Motor 2 thrust command.",
    ),
    v(
        "swarmdeck",
        "m3",
        F32,
        "N",
        Var::MotorThrust(2),
        "Motor 3 thrust command.",
    ),
    v(
        "swarmdeck",
        "m4",
        F32,
        "N",
        Var::MotorThrust(3),
        "Motor 4 thrust command.",
    ),
    v(
        "swarmdeck",
        "thrust",
        F32,
        "N",
        Var::Thrust,
        "Collective thrust after allocation.",
    ),
    v(
        "swarmdeck",
        "mass",
        F32,
        "kg",
        Var::Mass,
        "Effective mass the position loop uses.",
    ),
    v(
        "swarmdeck",
        "poseAge",
        U16,
        "2 ms ticks",
        Var::PoseAge,
        "Ticks since the last mocap pose (saturates).",
    ),
    v(
        "stabilizer",
        "roll",
        F32,
        "deg",
        Var::Roll,
        "Estimated roll (as stateEstimate.roll).",
    ),
    v(
        "stabilizer",
        "pitch",
        F32,
        "deg",
        Var::Pitch,
        "Estimated pitch, legacy sign (as stateEstimate.pitch).",
    ),
    v(
        "stabilizer",
        "yaw",
        F32,
        "deg",
        Var::Yaw,
        "Estimated yaw (as stateEstimate.yaw).",
    ),
    v(
        "stabilizer",
        "thrust",
        F32,
        "PWM",
        Var::StockThrust,
        "Collective thrust command in the stock's motor units (0-65535): the mean of the four motor PWM commands.",
    ),
    v(
        "controller",
        "roll",
        F32,
        "deg",
        Var::DesiredRoll,
        "Desired roll: the attitude the force law asks for.",
    ),
    v(
        "controller",
        "pitch",
        F32,
        "deg",
        Var::DesiredPitch,
        "Desired pitch, legacy sign (positive nose up).",
    ),
    v(
        "controller",
        "yaw",
        F32,
        "deg",
        Var::DesiredYaw,
        "Desired yaw.",
    ),
    v(
        "controller",
        "rollRate",
        F32,
        "deg/s",
        Var::DesiredRate(0),
        "Desired body roll rate: the attitude pre-filter's rate, which the attitude law tracks.",
    ),
    v(
        "controller",
        "pitchRate",
        F32,
        "deg/s",
        Var::DesiredRate(1),
        "Desired body pitch rate, legacy sign (positive nose up).",
    ),
    v(
        "controller",
        "yawRate",
        F32,
        "deg/s",
        Var::DesiredRate(2),
        "Desired body yaw rate.",
    ),
    v(
        "gyro",
        "x",
        F32,
        "deg/s",
        Var::Gyro(0),
        "Body rate about x (forward), after the gyro low-pass.",
    ),
    v(
        "gyro",
        "y",
        F32,
        "deg/s",
        Var::Gyro(1),
        "Body rate about y (left), after the gyro low-pass.",
    ),
    v(
        "gyro",
        "z",
        F32,
        "deg/s",
        Var::Gyro(2),
        "Body rate about z (up), after the gyro low-pass.",
    ),
    v(
        "posCtl",
        "targetX",
        F32,
        "m",
        Var::TargetPosition(0),
        "Desired position (the filtered setpoint) along the body-yaw x axis: world x, y turned by minus the estimated yaw.",
    ),
    v(
        "posCtl",
        "targetY",
        F32,
        "m",
        Var::TargetPosition(1),
        "Desired position along the body-yaw y axis.",
    ),
    v(
        "posCtl",
        "targetZ",
        F32,
        "m",
        Var::TargetPosition(2),
        "Desired height (world z).",
    ),
    v(
        "posCtl",
        "targetVX",
        F32,
        "m/s",
        Var::TargetVelocity(0),
        "Desired velocity of the filtered setpoint along the body-yaw x axis (the stock's also holds its position loop's correction; this law has no velocity loop).",
    ),
    v(
        "posCtl",
        "targetVY",
        F32,
        "m/s",
        Var::TargetVelocity(1),
        "Desired velocity along the body-yaw y axis.",
    ),
    v(
        "posCtl",
        "targetVZ",
        F32,
        "m/s",
        Var::TargetVelocity(2),
        "Desired vertical velocity (world z).",
    ),
    v(
        "sys",
        "canfly",
        U8,
        "-",
        Var::SupervisorBit(3),
        "1 when the drone can fly: armed, not locked, with a fresh pose (supervisor.info bit 3; deprecated in the stock, still read by cfclient).",
    ),
    v(
        "sys",
        "isFlying",
        U8,
        "-",
        Var::SupervisorBit(4),
        "1 while the motors run (supervisor.info bit 4).",
    ),
    v(
        "sys",
        "isTumbled",
        U8,
        "-",
        Var::SupervisorBit(5),
        "1 when tilted beyond 60 degrees (supervisor.info bit 5).",
    ),
];

/// Flags in the log TOC type byte: none. The stock Python client (cflib 0.1.34) looks the
/// whole byte up as a type code, so a `LOG_CORE` (0x20) bit would make it fail the TOC download.
const TOC_FLAGS: u8 = 0;

/// The TOC entry of variable `id` as the protocol crate types it.
pub(crate) fn toc_entry(id: u16) -> Option<LogTocEntry> {
    let d = LOG_TOC.get(usize::from(id))?;
    let name = TocName::new(d.group, d.name).ok()?;
    LogTocEntry::new(d.ty, TOC_FLAGS, name).ok()
}

/// The CRC of the log TOC.
pub(crate) fn toc_crc() -> u32 {
    LOG_TOC
        .iter()
        .fold(TocCrc::new(), |c, d| {
            c.entry(
                TOC_FLAGS | d.ty.code(),
                d.group.as_bytes(),
                d.name.as_bytes(),
            )
        })
        .finish()
}

/// A value as stored (before conversion to the fetch type).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Stored {
    Float(f32),
    Int(i64),
}

/// What the variables read besides the telemetry snapshot.
pub(crate) struct Context {
    /// The position estimate: the filtered one in flight, the last pose on the ground (the
    /// position filter only runs with the motors on).
    pub(crate) position_m: crate::math::Vec3,
    pub(crate) supervisor_info: u16,
    pub(crate) low_battery: bool,
}

/// The one place where the flight code's values become the stock's units, frames and signs:
/// radians → degrees, the stock's legacy pitch sign (positive nose up, so the pitch angle and
/// the pitch rate are negated), world → body-yaw frame for `posCtl.*`, newtons → the stock's
/// PWM thrust units, supervisor bits → 0/1.
fn read(var: Var, t: &Telemetry, ctx: &Context) -> Stored {
    use Stored::{Float, Int};
    let deg = |rad: f32| rad * (180.0 / core::f32::consts::PI);
    let q = t.world_from_body;
    let euler = || q.to_euler_zyx();
    let axis = |v: crate::math::Vec3, i: u8| match i {
        0 => v.x,
        1 => v.y,
        _ => v.z,
    };
    // World x, y turned into the frame of the estimated heading (z unchanged), as the stock's
    // position controller logs its targets.
    let body_yaw = |v: crate::math::Vec3, i: u8| {
        let (s, c) = libm::sincosf(euler().2);
        match i {
            0 => c * v.x + s * v.y,
            1 => -s * v.x + c * v.y,
            _ => v.z,
        }
    };
    match var {
        Var::X => Float(ctx.position_m.x),
        Var::Y => Float(ctx.position_m.y),
        Var::Z => Float(ctx.position_m.z),
        Var::Vx => Float(t.velocity_m_s.x),
        Var::Vy => Float(t.velocity_m_s.y),
        Var::Vz => Float(t.velocity_m_s.z),
        Var::Roll => Float(deg(euler().0)),
        // Stock: "legacy CF2 body coordinate system, where pitch is inverted".
        Var::Pitch => Float(-deg(euler().1)),
        Var::Yaw => Float(deg(euler().2)),
        Var::Qx => Float(q.x),
        Var::Qy => Float(q.y),
        Var::Qz => Float(q.z),
        Var::Qw => Float(q.w),
        Var::Vbat => Float(t.battery_v),
        Var::VbatMv => Float(t.battery_v * 1000.0),
        Var::PmState => Int(if ctx.low_battery { 3 } else { 0 }),
        Var::Current => Float(t.current_a),
        Var::SupervisorInfo => Int(i64::from(ctx.supervisor_info)),
        Var::SupervisorBit(n) => Int(i64::from(
            ctx.supervisor_info.checked_shr(u32::from(n)).unwrap_or(0) & 1,
        )),
        Var::MotorPwm(i) => Int(t
            .motor_pwm
            .get(usize::from(i))
            .copied()
            .map_or(0, i64::from)),
        Var::StockThrust => {
            let sum: f32 = t.motor_pwm.iter().map(|&p| f32::from(p)).sum();
            Float(sum / t.motor_pwm.len() as f32)
        }
        Var::DesiredRoll => Float(deg(t.attitude_desired.to_euler_zyx().0)),
        Var::DesiredPitch => Float(-deg(t.attitude_desired.to_euler_zyx().1)),
        Var::DesiredYaw => Float(deg(t.attitude_desired.to_euler_zyx().2)),
        Var::DesiredRate(1) => Float(-deg(t.rate_desired_rad_s.y)),
        Var::DesiredRate(i) => Float(deg(axis(t.rate_desired_rad_s, i))),
        Var::Gyro(i) => Float(deg(axis(t.gyro_filtered_rad_s, i))),
        Var::TargetPosition(i) => Float(body_yaw(t.position_desired_m, i)),
        Var::TargetVelocity(i) => Float(body_yaw(t.velocity_desired_m_s, i)),
        Var::Fex => Float(t.force_estimate_n.x),
        Var::Fey => Float(t.force_estimate_n.y),
        Var::Fez => Float(t.force_estimate_n.z),
        Var::Spx => Float(t.setpoint_raw_m.x),
        Var::Spy => Float(t.setpoint_raw_m.y),
        Var::Spz => Float(t.setpoint_raw_m.z),
        Var::Pdx => Float(t.position_desired_m.x),
        Var::Pdy => Float(t.position_desired_m.y),
        Var::Pdz => Float(t.position_desired_m.z),
        Var::State => Int(i64::from(t.state as u8)),
        Var::MotorThrust(i) => Float(t.motor_thrust_n.get(usize::from(i)).copied().unwrap_or(0.0)),
        Var::Thrust => Float(t.thrust_n),
        Var::Mass => Float(t.mass_estimate_kg),
        Var::PoseAge => Int(i64::from(t.pose_age_ticks)),
    }
}

/// Writes `value` (stored as `storage`) as `fetch` into `out`; returns the bytes written.
fn convert(value: Stored, storage: LogType, fetch: LogType, out: &mut [u8]) -> usize {
    // A float stored value read as an integer: the stock reads the float and casts.
    let as_int = |v: Stored| -> i64 {
        match v {
            Stored::Int(i) => i,
            // Saturating, NaN → 0.
            Stored::Float(f) => i64::from(f as i32),
        }
    };
    let as_float = |v: Stored| -> f32 {
        match v {
            Stored::Float(f) => f,
            Stored::Int(i) => i as f32,
        }
    };
    // Integer storage: the stored bytes are an integer of the storage width.
    let value = match (value, storage) {
        (Stored::Float(f), U8 | U16 | LogType::U32 | I8 | LogType::I16 | LogType::I32) => {
            Stored::Int(i64::from(f as i32))
        }
        (v, _) => v,
    };
    let mut buf = [0u8; 4];
    let bytes: &[u8] = match fetch {
        U8 => {
            buf[0] = as_int(value) as u8;
            &buf[..1]
        }
        I8 => {
            buf[0] = (as_int(value) as i8) as u8;
            &buf[..1]
        }
        U16 => {
            buf[..2].copy_from_slice(&(as_int(value) as u16).to_le_bytes());
            &buf[..2]
        }
        LogType::I16 => {
            buf[..2].copy_from_slice(&(as_int(value) as i16).to_le_bytes());
            &buf[..2]
        }
        LogType::U32 => {
            buf.copy_from_slice(&(as_int(value) as u32).to_le_bytes());
            &buf
        }
        LogType::I32 => {
            buf.copy_from_slice(&(as_int(value) as i32).to_le_bytes());
            &buf
        }
        F32 => {
            buf.copy_from_slice(&as_float(value).to_le_bytes());
            &buf
        }
        LogType::Fp16 => {
            buf[..2].copy_from_slice(&f32_to_f16_bits(as_float(value)).to_le_bytes());
            &buf[..2]
        }
    };
    match out.get_mut(..bytes.len()) {
        Some(dst) => {
            dst.copy_from_slice(bytes);
            bytes.len()
        }
        None => 0,
    }
}

/// One variable in a block: its TOC id and the type it is sent as.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
struct Op {
    id: u16,
    fetch: LogType,
}

/// A log block: its variables and, when started, its period and next due time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Block {
    pub(crate) id: u8,
    ops: [Op; BLOCK_MAX_VARS],
    n_ops: u8,
    bytes: u8,
    /// Period [ms]; `None` while stopped.
    period_ms: Option<u32>,
    /// Drone time of the next data packet [ms].
    next_due_ms: u32,
}

impl Block {
    fn ops(&self) -> &[Op] {
        self.ops.get(..usize::from(self.n_ops)).unwrap_or(&[])
    }

    /// Writes the block's current values; returns how many bytes.
    pub(crate) fn fill(&self, t: &Telemetry, ctx: &Context, out: &mut [u8]) -> usize {
        let mut n = 0;
        for op in self.ops() {
            let Some(def) = LOG_TOC.get(usize::from(op.id)) else {
                continue;
            };
            let value = read(def.var, t, ctx);
            n += convert(value, def.ty, op.fetch, out.get_mut(n..).unwrap_or(&mut []));
        }
        n
    }
}

/// The 16 block slots.
#[derive(Clone, Debug)]
pub(crate) struct Blocks {
    slots: [Option<Block>; LOG_MAX_BLOCKS],
    /// Some block is started: kept by every change of a period, so that a tick with no block
    /// running reads one flag instead of all 16 slots (they span many cache lines, and the
    /// simulator ticks thousands of drones).
    any_started: bool,
}

impl Blocks {
    pub(crate) fn new() -> Self {
        Self {
            slots: [None; LOG_MAX_BLOCKS],
            any_started: false,
        }
    }

    fn refresh_started(&mut self) {
        self.any_started = self.slots.iter().flatten().any(|b| b.period_ms.is_some());
    }

    fn find(&self, id: u8) -> Option<usize> {
        self.slots
            .iter()
            .position(|s| s.is_some_and(|b| b.id == id))
    }

    fn total_ops(&self) -> usize {
        self.slots
            .iter()
            .flatten()
            .map(|b| usize::from(b.n_ops))
            .sum()
    }

    /// Checks `vars` could be added to `block` (given the ops used elsewhere); returns the
    /// new block or an errno. Changes nothing.
    fn with_vars(&self, mut block: Block, vars: &[LogVariable]) -> Result<Block, u8> {
        if self.total_ops() + vars.len() > LOG_MAX_OPS {
            return Err(errno::ENOMEM);
        }
        for var in vars {
            if usize::from(var.id) >= LOG_TOC.len() {
                return Err(errno::ENOENT);
            }
            let size = var.fetch_as.size();
            if usize::from(block.bytes) + size > LOG_MAX_VALUE_BYTES {
                return Err(errno::E2BIG);
            }
            let slot = block
                .ops
                .get_mut(usize::from(block.n_ops))
                .ok_or(errno::E2BIG)?;
            *slot = Op {
                id: var.id,
                fetch: var.fetch_as,
            };
            block.n_ops += 1;
            block.bytes += size as u8;
        }
        Ok(block)
    }

    pub(crate) fn create(&mut self, id: u8, vars: &[LogVariable]) -> Result<(), u8> {
        if self.find(id).is_some() {
            return Err(errno::EEXIST);
        }
        let free = self
            .slots
            .iter()
            .position(Option::is_none)
            .ok_or(errno::ENOMEM)?;
        let empty = Block {
            id,
            ops: [Op::default(); BLOCK_MAX_VARS],
            n_ops: 0,
            bytes: 0,
            period_ms: None,
            next_due_ms: 0,
        };
        let block = self.with_vars(empty, vars)?;
        if let Some(s) = self.slots.get_mut(free) {
            *s = Some(block);
        }
        Ok(())
    }

    pub(crate) fn append(&mut self, id: u8, vars: &[LogVariable]) -> Result<(), u8> {
        let i = self.find(id).ok_or(errno::ENOENT)?;
        let Some(Some(block)) = self.slots.get(i).copied() else {
            return Err(errno::ENOENT);
        };
        let block = self.with_vars(block, vars)?;
        if let Some(s) = self.slots.get_mut(i) {
            *s = Some(block);
        }
        Ok(())
    }

    pub(crate) fn delete(&mut self, id: u8) -> Result<(), u8> {
        let i = self.find(id).ok_or(errno::ENOENT)?;
        if let Some(s) = self.slots.get_mut(i) {
            *s = None;
        }
        self.refresh_started();
        Ok(())
    }

    pub(crate) fn start(&mut self, id: u8, period_ms: u32, now_ms: u32) -> Result<(), u8> {
        if period_ms == 0 {
            return Err(errno::EINVAL);
        }
        let i = self.find(id).ok_or(errno::ENOENT)?;
        if let Some(Some(b)) = self.slots.get_mut(i) {
            b.period_ms = Some(period_ms);
            b.next_due_ms = now_ms.wrapping_add(period_ms);
        }
        self.refresh_started();
        Ok(())
    }

    pub(crate) fn stop(&mut self, id: u8) -> Result<(), u8> {
        let i = self.find(id).ok_or(errno::ENOENT)?;
        if let Some(Some(b)) = self.slots.get_mut(i) {
            b.period_ms = None;
        }
        self.refresh_started();
        Ok(())
    }

    pub(crate) fn reset(&mut self) {
        self.slots = [None; LOG_MAX_BLOCKS];
        self.any_started = false;
    }

    /// `true` when some started block is due at `now_ms`.
    pub(crate) fn any_due(&self, now_ms: u32) -> bool {
        self.any_started
            && self
                .slots
                .iter()
                .flatten()
                .any(|b| b.period_ms.is_some() && due(b.next_due_ms, now_ms))
    }

    /// Calls `emit` for each block due at `now_ms` and schedules its next packet (at most one
    /// packet per block per call: a period shorter than the tick sends once per tick).
    pub(crate) fn for_each_due(&mut self, now_ms: u32, mut emit: impl FnMut(&Block)) {
        for b in self.slots.iter_mut().flatten() {
            let Some(period) = b.period_ms else {
                continue;
            };
            if !due(b.next_due_ms, now_ms) {
                continue;
            }
            emit(b);
            b.next_due_ms = b.next_due_ms.wrapping_add(period);
            if due(b.next_due_ms, now_ms) {
                b.next_due_ms = now_ms.wrapping_add(period);
            }
        }
    }
}

/// `due_ms` has come at `now_ms` (wrap-safe over half the u32 range).
fn due(due_ms: u32, now_ms: u32) -> bool {
    now_ms.wrapping_sub(due_ms) < u32::MAX / 2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_toc_entry_fits_a_reply_and_names_are_unique() {
        for (i, d) in LOG_TOC.iter().enumerate() {
            assert!(toc_entry(i as u16).is_some(), "{}.{}", d.group, d.name);
            for e in &LOG_TOC[..i] {
                assert!(
                    !(e.group == d.group && e.name == d.name),
                    "duplicate {}.{}",
                    d.group,
                    d.name
                );
            }
        }
        assert!(toc_entry(LOG_TOC.len() as u16).is_none());
    }

    use crate::math::{Quat, Vec3};

    fn value(group: &str, name: &str, t: &Telemetry, ctx: &Context) -> f32 {
        let d = LOG_TOC
            .iter()
            .find(|d| d.group == group && d.name == name)
            .unwrap_or_else(|| panic!("{group}.{name} not in the TOC"));
        match read(d.var, t, ctx) {
            Stored::Float(f) => f,
            Stored::Int(i) => i as f32,
        }
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-3 * (1.0 + b.abs())
    }

    /// The stock names carry the stock's units and signs: degrees, deg/s, the legacy pitch
    /// sign (nose up positive), the body-yaw frame of `posCtl.*`, PWM thrust units.
    #[test]
    fn stock_variables_read_in_the_stock_units_and_signs() {
        let (roll, pitch, yaw) = (0.1f32, 0.2f32, 0.5f32);
        let t = Telemetry {
            world_from_body: Quat::from_euler_zyx(roll, pitch, yaw),
            attitude_desired: Quat::from_euler_zyx(-0.05, 0.15, -0.3),
            rate_desired_rad_s: Vec3::new(0.5, -0.25, 1.0),
            gyro_filtered_rad_s: Vec3::new(-1.0, 0.75, 0.1),
            position_desired_m: Vec3::new(1.0, 2.0, 0.5),
            velocity_desired_m_s: Vec3::new(-0.5, 0.25, 0.1),
            motor_pwm: [40000, 42000, 44000, 46000],
            ..Telemetry::default()
        };
        let ctx = Context {
            position_m: Vec3::ZERO,
            supervisor_info: 0b1_1000,
            low_battery: false,
        };
        let deg = |r: f32| r.to_degrees();
        let cases = [
            ("stabilizer", "roll", deg(roll)),
            ("stabilizer", "pitch", -deg(pitch)),
            ("stabilizer", "yaw", deg(yaw)),
            ("stateEstimate", "pitch", -deg(pitch)),
            ("stabilizer", "thrust", 43000.0),
            ("controller", "roll", deg(-0.05)),
            ("controller", "pitch", -deg(0.15)),
            ("controller", "yaw", deg(-0.3)),
            ("controller", "rollRate", deg(0.5)),
            ("controller", "pitchRate", deg(0.25)),
            ("controller", "yawRate", deg(1.0)),
            ("gyro", "x", deg(-1.0)),
            ("gyro", "y", deg(0.75)),
            ("gyro", "z", deg(0.1)),
            // World (1, 2) seen from a heading of 0.5 rad.
            ("posCtl", "targetX", 0.5f32.cos() + 2.0 * 0.5f32.sin()),
            ("posCtl", "targetY", -(0.5f32.sin()) + 2.0 * 0.5f32.cos()),
            ("posCtl", "targetZ", 0.5),
            (
                "posCtl",
                "targetVX",
                -0.5 * 0.5f32.cos() + 0.25 * 0.5f32.sin(),
            ),
            (
                "posCtl",
                "targetVY",
                0.5 * 0.5f32.sin() + 0.25 * 0.5f32.cos(),
            ),
            ("posCtl", "targetVZ", 0.1),
            ("sys", "canfly", 1.0),
            ("sys", "isFlying", 1.0),
            ("sys", "isTumbled", 0.0),
        ];
        for (group, name, want) in cases {
            let got = value(group, name, &t, &ctx);
            assert!(close(got, want), "{group}.{name}: {got}, want {want}");
        }
    }

    #[test]
    fn every_variable_has_a_unit_and_a_sentence() {
        for d in LOG_TOC {
            assert!(!d.unit.is_empty(), "{}.{} has no unit", d.group, d.name);
            assert!(d.doc.ends_with('.'), "{}.{}: {}", d.group, d.name, d.doc);
        }
    }

    #[test]
    fn conversions_follow_c_casts() {
        let mut out = [0u8; 4];
        assert_eq!(convert(Stored::Float(1.5), F32, U8, &mut out), 1);
        assert_eq!(out[0], 1);
        assert_eq!(convert(Stored::Int(300), U16, U8, &mut out), 1);
        assert_eq!(out[0], 44);
        assert_eq!(convert(Stored::Int(-1), I8, U16, &mut out), 2);
        assert_eq!(&out[..2], &[0xFF, 0xFF]);
        assert_eq!(convert(Stored::Float(1.0), F32, LogType::Fp16, &mut out), 2);
        assert_eq!(&out[..2], &0x3C00u16.to_le_bytes());
        assert_eq!(
            convert(Stored::Float(f32::NAN), F32, LogType::I32, &mut out),
            4
        );
        assert_eq!(out, [0; 4]);
        assert_eq!(convert(Stored::Int(7), U8, F32, &mut out), 4);
        assert_eq!(out, 7.0f32.to_le_bytes());
        // Too little room: nothing written.
        assert_eq!(convert(Stored::Int(7), U8, F32, &mut out[..2]), 0);
    }
}
