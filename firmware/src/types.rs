//! What goes into and out of the flight code: sensor samples, commands, motor outputs,
//! telemetry and events. Plain data, no behaviour.

use crate::math::{Quat, Vec3};

/// One IMU sample, read at the 500 Hz tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuSample {
    /// Body angular rate [rad/s], body frame (x forward, y left, z up).
    pub gyro_rad_s: Vec3,
    /// Specific force [m/s²], body frame: reads `+g` along body z when resting level.
    pub accel_m_s2: Vec3,
}

/// Battery voltage and current from the onboard power-measurement module.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerSample {
    /// Battery terminal voltage under load [V].
    pub battery_v: f32,
    /// Current drawn from the battery [A].
    pub current_a: f32,
}

impl Default for PowerSample {
    fn default() -> Self {
        Self {
            battery_v: 3.9,
            current_a: 0.0,
        }
    }
}

/// A pose from the motion-capture system, as it arrives at the drone.
///
/// Position and orientation are in the mocap frame (which the firmware treats as its
/// inertial frame); the orientation is that of the marker body, which `q_bm`
/// (params `calib.qbm*`) maps onto the IMU body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MocapPose {
    /// Marker-body origin in the mocap frame [m].
    pub position_m: Vec3,
    /// Orientation of the marker body: rotates marker-frame vectors into the mocap frame.
    pub mocap_from_marker: Quat,
}

/// Everything the board (or the simulator) hands the firmware on one 500 Hz tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TickInput {
    /// The IMU sample of this tick.
    pub imu: ImuSample,
    /// The power sample of this tick.
    pub power: PowerSample,
    /// A mocap pose that arrived since the previous tick, if any.
    pub pose: Option<MocapPose>,
}

/// Motor outputs M1..M4 (M1 front-right, M2 back-right, M3 back-left, M4 front-left).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MotorOutput {
    /// PWM duty per motor, 0..=65535.
    pub pwm: [u16; 4],
}

/// How the yaw of a setpoint is given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum YawSetpoint {
    /// Absolute heading [rad].
    Angle(f32),
    /// Heading rate [rad/s], integrated onboard.
    Rate(f32),
}

/// A trajectory point streamed by the ground station (mocap frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Desired position [m].
    pub position_m: Vec3,
    /// Desired velocity [m/s] (feed-forward; zero when unknown).
    pub velocity_m_s: Vec3,
    /// Desired acceleration [m/s²] (feed-forward; zero when unknown).
    pub acceleration_m_s2: Vec3,
    /// Desired heading.
    pub yaw: YawSetpoint,
}

impl Setpoint {
    /// A position-only setpoint holding `yaw_rad`.
    pub fn position(position_m: Vec3, yaw_rad: f32) -> Self {
        Self {
            position_m,
            velocity_m_s: Vec3::ZERO,
            acceleration_m_s2: Vec3::ZERO,
            yaw: YawSetpoint::Angle(yaw_rad),
        }
    }
}

/// Manual (remote) attitude input, as the stock clients send it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ManualInput {
    /// Desired roll [deg] (right wing down positive, about body x).
    pub roll_deg: f32,
    /// Desired pitch [deg] (nose down positive, i.e. forward flight; about body −y).
    pub pitch_deg: f32,
    /// Desired yaw rate [deg/s] (counter-clockwise seen from above positive).
    pub yaw_rate_deg_s: f32,
    /// Collective thrust, 0..=65535 ↔ 0..`ctrl.thrustMax` [N].
    pub thrust: u16,
}

/// A command from the ground station (arrives through the radio on a real drone).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// Take off from where the drone stands to `height_m` [m] above it, then hover.
    Takeoff {
        /// Height above the take-off point [m].
        height_m: f32,
    },
    /// Land where the drone is: descend until the landing is detected, then stop the motors.
    Land,
    /// Fly to a point with a straight, onboard-generated move (high-level commander).
    GoTo {
        /// Target position [m].
        position_m: Vec3,
        /// Target heading [rad].
        yaw_rad: f32,
    },
    /// A streamed trajectory point; the setpoint watchdog expects these at ≥ 10 Hz.
    Setpoint(Setpoint),
    /// Hand control back from streamed setpoints to onboard moves: hover where the drone is.
    StopStreaming,
    /// Manual attitude and thrust input (streamed, watched like setpoints).
    Manual(ManualInput),
    /// Cut the motors now and latch until [`Command::Reset`].
    EmergencyStop,
    /// Leave the emergency-stop latch (only when the motors are off).
    Reset,
}

/// Why a command was refused. The firmware's state is unchanged when one is returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandError {
    /// A number was NaN or infinite.
    NotFinite,
    /// A value was outside its allowed range.
    OutOfRange,
    /// The command is not allowed in the current flight state.
    NotAllowedInState(FlightState),
    /// The command needs a mocap pose and none has arrived recently.
    NoPose,
}

/// The states of the flight state machine (see [`crate::state_machine`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum FlightState {
    /// On the ground, motors off, waiting for a take-off.
    #[default]
    Idle = 0,
    /// Climbing to the take-off height.
    TakingOff = 1,
    /// Airborne and tracking a setpoint.
    Flying = 2,
    /// Descending until the landing is detected.
    Landing = 3,
    /// Landing detected: motors off. A new take-off is allowed.
    Landed = 4,
    /// A collision was detected: holding an offset away from it for the reaction time.
    CollisionReaction = 5,
    /// Poses stopped arriving: levelled, descending blind until the ground is felt.
    FailsafeDescent = 6,
    /// Motors cut and latched until a reset.
    EmergencyStop = 7,
}

impl FlightState {
    /// `true` when the motors may spin in this state.
    pub fn motors_enabled(self) -> bool {
        matches!(
            self,
            Self::TakingOff
                | Self::Flying
                | Self::Landing
                | Self::CollisionReaction
                | Self::FailsafeDescent
        )
    }
    /// A short lower-case name for logs and the console.
    pub fn name(self) -> &'static str {
        match self {
            Self::Idle => "idle",
            Self::TakingOff => "taking_off",
            Self::Flying => "flying",
            Self::Landing => "landing",
            Self::Landed => "landed",
            Self::CollisionReaction => "collision_reaction",
            Self::FailsafeDescent => "failsafe_descent",
            Self::EmergencyStop => "emergency_stop",
        }
    }
}

/// Something the firmware noticed, with the tick it happened on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    /// 500 Hz tick counter when it happened.
    pub tick: u32,
    /// What happened.
    pub kind: EventKind,
}

/// The kinds of [`Event`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EventKind {
    /// Take-off height reached; now flying.
    TakeoffComplete,
    /// The force estimate says the drone rests on something: motors stopped.
    LandingDetected,
    /// The band-passed force says the drone was hit.
    CollisionDetected {
        /// Unit direction of the detected force in the mocap frame.
        direction: Vec3,
    },
    /// The collision reaction time ran out; back to the original setpoint.
    CollisionReactionDone,
    /// No streamed setpoint for the warning time: holding position.
    SetpointTimeoutHold,
    /// No streamed setpoint for the shutdown time: landing.
    SetpointTimeoutLand,
    /// Poses stopped arriving: failsafe descent.
    PoseLost,
    /// Poses arrive again.
    PoseRecovered,
    /// Emergency stop: motors cut.
    EmergencyStop,
    /// Battery voltage (sag-compensated) below the low threshold.
    BatteryLow,
    /// The blind descent ran out of time: motors cut.
    FailsafeCut,
}

impl EventKind {
    /// A one-byte code for wires and logs (the processor-in-the-loop frames, the Crazyflie
    /// app's `swarmdeck.lastEvt`): 1 to 11 in declaration order, never 0 ("none").
    pub fn code(&self) -> u8 {
        match self {
            Self::TakeoffComplete => 1,
            Self::LandingDetected => 2,
            Self::CollisionDetected { .. } => 3,
            Self::CollisionReactionDone => 4,
            Self::SetpointTimeoutHold => 5,
            Self::SetpointTimeoutLand => 6,
            Self::PoseLost => 7,
            Self::PoseRecovered => 8,
            Self::EmergencyStop => 9,
            Self::BatteryLow => 10,
            Self::FailsafeCut => 11,
        }
    }

    /// The kind of [`code`](Self::code) `code` (`None` for 0 and unknown codes); a collision
    /// gets `direction`, which the code does not carry.
    pub fn from_code(code: u8, direction: Vec3) -> Option<Self> {
        Some(match code {
            1 => Self::TakeoffComplete,
            2 => Self::LandingDetected,
            3 => Self::CollisionDetected { direction },
            4 => Self::CollisionReactionDone,
            5 => Self::SetpointTimeoutHold,
            6 => Self::SetpointTimeoutLand,
            7 => Self::PoseLost,
            8 => Self::PoseRecovered,
            9 => Self::EmergencyStop,
            10 => Self::BatteryLow,
            11 => Self::FailsafeCut,
            _ => return None,
        })
    }

    /// A short lower-case name for logs and JSON.
    pub fn name(&self) -> &'static str {
        match self {
            Self::TakeoffComplete => "takeoff_complete",
            Self::LandingDetected => "landing_detected",
            Self::CollisionDetected { .. } => "collision_detected",
            Self::CollisionReactionDone => "collision_reaction_done",
            Self::SetpointTimeoutHold => "setpoint_timeout_hold",
            Self::SetpointTimeoutLand => "setpoint_timeout_land",
            Self::PoseLost => "pose_lost",
            Self::PoseRecovered => "pose_recovered",
            Self::EmergencyStop => "emergency_stop",
            Self::BatteryLow => "battery_low",
            Self::FailsafeCut => "failsafe_cut",
        }
    }
}

/// A snapshot of the firmware's internals, updated every tick (what a log block would carry).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Telemetry {
    /// 500 Hz tick counter.
    pub tick: u32,
    /// Current flight state.
    pub state: FlightState,
    /// Filtered position estimate `p̂_b` [m] (mocap frame).
    pub position_m: Vec3,
    /// Filtered velocity estimate `ṗ̂_b` [m/s].
    pub velocity_m_s: Vec3,
    /// AHRS attitude estimate (body → mocap frame).
    pub world_from_body: Quat,
    /// Filtered body rate [rad/s].
    pub gyro_filtered_rad_s: Vec3,
    /// The raw setpoint the position controller was given (after the collision offset) [m].
    pub setpoint_raw_m: Vec3,
    /// Desired position `p_d` after the Λ = 5 setpoint filter [m].
    pub position_desired_m: Vec3,
    /// Desired velocity `ṗ_d` [m/s].
    pub velocity_desired_m_s: Vec3,
    /// Desired acceleration `p̈_d` [m/s²].
    pub acceleration_desired_m_s2: Vec3,
    /// External-force estimate `f̂_e` [N] (mocap frame).
    pub force_estimate_n: Vec3,
    /// Band-passed raw external force used for collision detection `f_c,H` [N].
    pub collision_force_n: Vec3,
    /// Commanded force `f` after limits [N].
    pub force_command_n: Vec3,
    /// Desired attitude `q_di`.
    pub attitude_desired: Quat,
    /// Pre-filtered desired attitude `q_df`.
    pub attitude_filtered: Quat,
    /// Desired body rate: the pre-filter's rate `ω_df` the attitude law tracks [rad/s].
    pub rate_desired_rad_s: Vec3,
    /// Collective thrust command [N].
    pub thrust_n: f32,
    /// Commanded body torque [N·m].
    pub torque_nm: Vec3,
    /// Torque-disturbance estimate `d̂` [N·m].
    pub torque_disturbance_nm: Vec3,
    /// Per-motor thrust after allocation and saturation [N].
    pub motor_thrust_n: [f32; 4],
    /// Per-motor PWM.
    pub motor_pwm: [u16; 4],
    /// Battery voltage [V].
    pub battery_v: f32,
    /// Battery current [A].
    pub current_a: f32,
    /// Ticks since the last mocap pose arrived (saturates).
    pub pose_age_ticks: u16,
    /// Position-integral state [m·s] (full controller only).
    pub position_integral_m_s: Vec3,
    /// Effective mass the position loop uses [kg] (nominal, or its estimate).
    pub mass_estimate_kg: f32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn event_codes_round_trip_and_zero_is_none() {
        let d = Vec3::new(0.0, 1.0, 0.0);
        let mut seen = [false; 12];
        for code in 0..=255u8 {
            if let Some(kind) = EventKind::from_code(code, d) {
                assert_eq!(kind.code(), code);
                seen[usize::from(code)] = true;
            }
        }
        assert!(!seen[0]);
        assert!(seen[1..].iter().all(|&s| s), "{seen:?}");
        assert_eq!(
            EventKind::from_code(3, d),
            Some(EventKind::CollisionDetected { direction: d })
        );
    }
}
