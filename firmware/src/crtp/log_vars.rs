//! The log service's variables (port 5): the TOC table in id order (stock names with the
//! stock's types, units and signs, and this firmware's own `swarmdeck.*`), their TOC entries and
//! CRC, and how each reads from a [`Telemetry`] snapshot — the one place where the flight
//! code's values become the stock's units. The blocks that send them are `log.rs`'s.

use swarmdeck_protocol::log::LogTocEntry;
use swarmdeck_protocol::{LogType, TocCrc, TocName};

use crate::types::Telemetry;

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
pub(super) enum Stored {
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
pub(super) fn read(var: Var, t: &Telemetry, ctx: &Context) -> Stored {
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
