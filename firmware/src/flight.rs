//! The firmware entry point: one [`Firmware`] per drone, ticked at 500 Hz.
//!
//! Each tick: sanitise the sensors, low-pass the gyro, run the AHRS (corrected by any new
//! mocap pose), and on every fifth tick the 100 Hz position loop (force observer, detection,
//! state machine, setpoint sources, force law); then attitude control, allocation and the
//! thrust → PWM map.

use crate::GRAVITY_M_S2;
use crate::ahrs::{Ahrs, AhrsGains};
use crate::allocation::{Allocation, Allocator};
use crate::attitude::{AttitudeController, AttitudeGains};
use crate::detect::{CollisionDetector, CollisionGains, landing_detected};
use crate::filters::{LowPass, ThirdOrderFilter};
use crate::math::{Quat, Vec3, finite_or, wrap_pi};
use crate::motor::pwm_commands;
use crate::params::{ParamError, Params};
use crate::position::{PositionController, PositionGains, desired_attitude};
use crate::state_machine::{Trigger, next_state};
use crate::types::*;

/// Rate of [`Firmware::tick`] (IMU, AHRS, attitude control) [Hz].
pub const ATTITUDE_HZ: u32 = 500;
/// The position loop runs every `POSITION_DIVIDER`-th tick.
pub const POSITION_DIVIDER: u32 = 5;
/// Rate of the position loop [Hz].
pub const POSITION_HZ: u32 = ATTITUDE_HZ / POSITION_DIVIDER;

const DT_ATT_S: f32 = 1.0 / ATTITUDE_HZ as f32;
const DT_POS_S: f32 = 1.0 / POSITION_HZ as f32;
/// BMI088 gyro range ±2000 °/s [rad/s].
const GYRO_RANGE_RAD_S: f32 = 34.9;
/// BMI088 accelerometer range ±24 g [m/s²].
const ACCEL_RANGE_M_S2: f32 = 24.0 * GRAVITY_M_S2;
/// Commands may not place a setpoint further than this from the origin [m].
const POSITION_LIMIT_M: f32 = 1000.0;
/// Pending events kept when nobody drains them (oldest dropped first).
const EVENT_CAPACITY: usize = 16;
/// Take-off is complete when the estimate is this close to the target height [m].
const TAKEOFF_TOLERANCE_M: f32 = 0.05;
/// Manual thrust at zero for this long means the pilot put the drone down [s].
const MANUAL_ZERO_S: f32 = 0.5;
/// Gain of the failsafe descent's climb-rate loop [1/s].
const FAILSAFE_RATE_GAIN: f32 = 2.0;
/// The landing ramp stops this far below where it started [m].
const LAND_RAMP_DEPTH_M: f32 = 3.0;

/// Where the position loop's setpoint comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Source {
    /// Hold a point.
    Hold { position_m: Vec3 },
    /// Climb from the ground to `target_m`.
    Takeoff { position_m: Vec3, target_m: Vec3 },
    /// Straight move at the go-to speed.
    GoTo { position_m: Vec3, target_m: Vec3 },
    /// Descend at the landing speed until the ramp depth.
    Land { position_m: Vec3, floor_z_m: f32 },
    /// A streamed setpoint.
    Stream(Setpoint),
    /// Manual attitude and thrust.
    Manual(ManualInput),
}

impl Source {
    fn position_m(&self) -> Option<Vec3> {
        match *self {
            Self::Hold { position_m }
            | Self::Takeoff { position_m, .. }
            | Self::GoTo { position_m, .. }
            | Self::Land { position_m, .. } => Some(position_m),
            Self::Stream(sp) => Some(sp.position_m),
            Self::Manual(_) => None,
        }
    }
}

/// Gains derived from [`Params`], rebuilt when a parameter changes.
#[derive(Clone, Copy, Debug)]
struct Derived {
    allocator: Allocator,
    attitude: AttitudeGains,
    position: PositionGains,
    ahrs: AhrsGains,
    collision: CollisionGains,
    marker_from_body: Quat,
    /// `1 − exp(−dt/τ_motor)`, or 1 without a motor model.
    motor_lag_factor: f32,
    /// `q_bm` is the identity (skip the product).
    marker_is_body: bool,
}

impl Derived {
    fn new(p: &Params) -> Self {
        Self {
            allocator: Allocator::new(p.arm_m, p.torque_per_thrust_m, p.motor_thrust_max_n),
            attitude: AttitudeGains {
                inertia: Vec3::new(p.inertia_xx, p.inertia_yy, p.inertia_zz),
                kp: Vec3::new(p.att_kp_xy, p.att_kp_xy, p.att_kp_z),
                kd: Vec3::new(p.att_kd_xy, p.att_kd_xy, p.att_kd_z),
                alpha: p.att_prefilter_alpha,
                critically_damped: p.att_prefilter_mode >= 0.5,
                do_gain: p.att_do_gain,
                do_limit_nm: p.att_do_limit_nm,
                ff_accel: p.att_ff_accel,
            },
            position: PositionGains {
                mass_kg: p.mass_kg,
                kp: Vec3::new(p.pos_kp_xy, p.pos_kp_xy, p.pos_kp_z),
                kd: Vec3::new(p.pos_kd_xy, p.pos_kd_xy, p.pos_kd_z),
                ki: Vec3::new(p.pos_ki_xy, p.pos_ki_xy, p.pos_ki_z),
                i_limit_m_s: p.pos_i_limit_m_s,
                fdo: Vec3::new(p.pos_fdo_xy, p.pos_fdo_xy, p.pos_fdo_z),
                f_limit_xy_n: p.pos_f_limit_xy_n,
                f_limit_z_n: p.pos_f_limit_z_n,
                fe_limit_n: p.pos_fe_limit_n,
                meas_lead: p.pos_meas_lead,
                pose_latency_s: p.mocap_latency_s,
            },
            ahrs: AhrsGains {
                kp_acc: p.ahrs_kp_acc,
                kp_mocap: p.ahrs_kp_mocap,
                ki: p.ahrs_ki,
                mocap_delay_updates: (p.mocap_latency_s * ATTITUDE_HZ as f32 + 0.5) as usize,
            },
            collision: CollisionGains {
                lpf_gain: p.collision_lpf_gain,
                hpf_time_s: p.collision_hpf_s,
                textbook_hpf: p.collision_hpf_mode >= 0.5,
            },
            motor_lag_factor: if p.motor_tau_s > 0.0 {
                1.0 - libm::expf(-DT_ATT_S / p.motor_tau_s)
            } else {
                1.0
            },
            marker_from_body: Quat::new(p.calib_qbm_w, p.calib_qbm_x, p.calib_qbm_y, p.calib_qbm_z)
                .normalize_or_identity(),
            marker_is_body: Quat::new(p.calib_qbm_w, p.calib_qbm_x, p.calib_qbm_y, p.calib_qbm_z)
                .normalize_or_identity()
                == Quat::IDENTITY,
        }
    }
}

fn secs_to_ticks(secs: f32) -> u32 {
    (finite_or(secs, 0.0).max(0.0) * ATTITUDE_HZ as f32) as u32
}

/// One drone's flight code.
#[derive(Clone, Debug)]
pub struct Firmware {
    params: Params,
    derived: Derived,
    state: FlightState,
    tick: u32,
    ticks_in_state: u32,
    // Estimation.
    gyro_lpf: LowPass,
    ahrs: Ahrs,
    gyro_filtered: Vec3,
    pose_position_m: Vec3,
    pose_age_ticks: u32,
    has_pose: bool,
    battery_v: f32,
    current_a: f32,
    low_battery_steps: u32,
    last_current_a: f32,
    battery_low_reported: bool,
    // Force observer inputs accumulated over one position period.
    sum_specific_force_world: Vec3,
    sum_thrust_world_n: Vec3,
    sum_count: u32,
    // Control.
    attitude: AttitudeController,
    position: PositionController,
    collision: CollisionDetector,
    allocation: Allocation,
    /// Modelled motor thrust (first-order lag of the command) [N].
    motor_model_n: [f32; 4],
    /// Collective thrust of the modelled motors [N].
    modelled_thrust_n: f32,
    attitude_desired: Quat,
    thrust_n: f32,
    torque_nm: Vec3,
    // Setpoints and state-machine bookkeeping.
    source: Source,
    /// Heading the attitude loop is given (slewed towards the target) [rad].
    yaw_rad: f32,
    /// Heading last commanded [rad].
    yaw_target_rad: f32,
    collision_offset_m: Vec3,
    collision_ticks_left: u32,
    collision_rearm_ticks: u32,
    stream_age_ticks: u32,
    stream_watch: StreamWatch,
    manual_unlocked: bool,
    manual_zero_ticks: u32,
    /// Dead-reckoned climb rate during the failsafe descent [m/s].
    failsafe_vz_m_s: f32,
    /// Mean world-frame specific force over the last position period [m/s²].
    mean_specific_force_world: Vec3,
    // Outputs.
    motors: MotorOutput,
    /// The raw setpoint of the last position step (after the collision offset) [m].
    setpoint_raw_m: Vec3,
    events: [Option<Event>; EVENT_CAPACITY],
    event_head: usize,
    event_len: usize,
}

/// The setpoint watchdog's phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum StreamWatch {
    /// Not watching (onboard moves need no stream).
    Off,
    /// Setpoints are streaming.
    Streaming,
    /// The warning time passed: holding position, landing at the shutdown time.
    Holding,
}

impl Firmware {
    /// A firmware instance with the given parameters, idle on the ground.
    pub fn new(params: Params) -> Self {
        let derived = Derived::new(&params);
        Self {
            position: PositionController::new(
                params.pos_sp_lambda,
                params.pos_meas_lambda,
                DT_POS_S,
            ),
            gyro_lpf: LowPass::new(params.gyro_lpf_hz, DT_ATT_S),
            params,
            derived,
            state: FlightState::Idle,
            tick: 0,
            ticks_in_state: 0,
            ahrs: Ahrs::default(),
            gyro_filtered: Vec3::ZERO,
            pose_position_m: Vec3::ZERO,
            pose_age_ticks: u32::MAX,
            has_pose: false,
            battery_v: PowerSample::default().battery_v,
            current_a: 0.0,
            low_battery_steps: 0,
            last_current_a: 0.0,
            battery_low_reported: false,
            sum_specific_force_world: Vec3::ZERO,
            sum_thrust_world_n: Vec3::ZERO,
            sum_count: 0,
            attitude: AttitudeController::default(),
            collision: CollisionDetector::default(),
            allocation: Allocation::default(),
            motor_model_n: [0.0; 4],
            modelled_thrust_n: 0.0,
            attitude_desired: Quat::IDENTITY,
            thrust_n: 0.0,
            torque_nm: Vec3::ZERO,
            source: Source::Hold {
                position_m: Vec3::ZERO,
            },
            yaw_rad: 0.0,
            yaw_target_rad: 0.0,
            collision_offset_m: Vec3::ZERO,
            collision_ticks_left: 0,
            collision_rearm_ticks: 0,
            stream_age_ticks: 0,
            stream_watch: StreamWatch::Off,
            manual_unlocked: false,
            manual_zero_ticks: 0,
            failsafe_vz_m_s: 0.0,
            mean_specific_force_world: Vec3::ZERO,
            motors: MotorOutput::default(),
            setpoint_raw_m: Vec3::ZERO,
            events: [None; EVENT_CAPACITY],
            event_head: 0,
            event_len: 0,
        }
    }

    /// The parameters in force.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Sets one parameter by name (range-checked); filters keep their state.
    pub fn set_param(&mut self, name: &str, value: f32) -> Result<(), ParamError> {
        let mut p = self.params;
        p.set(name, value)?;
        self.apply_params(p);
        Ok(())
    }

    /// Sets one parameter by table index (range-checked).
    pub fn set_param_index(&mut self, index: usize, value: f32) -> Result<(), ParamError> {
        let mut p = self.params;
        p.set_index(index, value)?;
        self.apply_params(p);
        Ok(())
    }

    fn apply_params(&mut self, p: Params) {
        self.params = p;
        self.derived = Derived::new(&p);
        let keep = |old: &ThirdOrderFilter, lambda: f32| {
            let mut f = ThirdOrderFilter::new(lambda, DT_POS_S);
            (f.value, f.rate, f.accel) = (old.value, old.rate, old.accel);
            f
        };
        self.position.setpoint = keep(&self.position.setpoint, p.pos_sp_lambda);
        self.position.measurement = keep(&self.position.measurement, p.pos_meas_lambda);
        let y = self.gyro_lpf.y;
        self.gyro_lpf = LowPass::new(p.gyro_lpf_hz, DT_ATT_S);
        self.gyro_lpf.reset(y);
    }

    /// The current flight state.
    pub fn state(&self) -> FlightState {
        self.state
    }

    /// Takes the oldest pending event, if any.
    pub fn pop_event(&mut self) -> Option<Event> {
        if self.event_len == 0 {
            return None;
        }
        let e = self.events[self.event_head].take();
        self.event_head = (self.event_head + 1) % EVENT_CAPACITY;
        self.event_len -= 1;
        e
    }

    fn emit(&mut self, kind: EventKind) {
        if self.event_len == EVENT_CAPACITY {
            // Full: drop the oldest so the newest is kept.
            self.event_head = (self.event_head + 1) % EVENT_CAPACITY;
            self.event_len -= 1;
        }
        let slot = (self.event_head + self.event_len) % EVENT_CAPACITY;
        self.events[slot] = Some(Event {
            tick: self.tick,
            kind,
        });
        self.event_len += 1;
    }

    fn pose_fresh(&self) -> bool {
        self.has_pose && self.pose_age_ticks <= secs_to_ticks(self.params.pose_timeout_s)
    }

    fn current_yaw(&self) -> f32 {
        self.ahrs.world_from_body.to_euler_zyx().2
    }

    /// Moves the state machine; returns `false` (and changes nothing) if the table refuses.
    fn fire(&mut self, trigger: Trigger) -> bool {
        let Some(next) = next_state(self.state, trigger) else {
            return false;
        };
        let was_on = self.state.motors_enabled();
        if next.motors_enabled() && !was_on {
            self.start_motors();
        }
        if !next.motors_enabled() {
            self.motors = MotorOutput::default();
            self.stream_watch = StreamWatch::Off;
        }
        if next != self.state {
            self.ticks_in_state = 0;
        }
        self.state = next;
        true
    }

    /// Entry action of every motors-on state entered from a motors-off one.
    fn start_motors(&mut self) {
        let p = self.pose_position_m;
        self.position.reset(p, self.params.mass_kg);
        self.attitude.reset(
            self.ahrs.world_from_body,
            self.gyro_filtered,
            &self.derived.attitude,
        );
        self.collision.reset();
        self.collision_offset_m = Vec3::ZERO;
        self.collision_ticks_left = 0;
        self.collision_rearm_ticks = secs_to_ticks(self.params.collision_rearm_s);
        self.yaw_rad = self.current_yaw();
        self.yaw_target_rad = self.yaw_rad;
        self.sum_count = 0;
        self.sum_specific_force_world = Vec3::ZERO;
        self.sum_thrust_world_n = Vec3::ZERO;
    }

    /// The position the position loop currently aims at (raw, before the collision offset).
    fn current_target(&self) -> Vec3 {
        self.source
            .position_m()
            .unwrap_or(self.position.setpoint.value)
    }

    /// Applies a command from the ground station; on error nothing changes.
    pub fn command(&mut self, command: Command) -> Result<(), CommandError> {
        validate(&command)?;
        let refused = Err(CommandError::NotAllowedInState(self.state));
        match command {
            Command::Takeoff { height_m } => {
                if !self.pose_fresh() {
                    return Err(CommandError::NoPose);
                }
                let from = if self.state == FlightState::Landing {
                    self.position.setpoint.value
                } else {
                    self.pose_position_m
                };
                if !self.fire(Trigger::TakeoffCommand) {
                    return refused;
                }
                let ground = if self.state == FlightState::TakingOff && self.ticks_in_state == 0 {
                    self.pose_position_m
                } else {
                    from
                };
                self.source = Source::Takeoff {
                    position_m: from,
                    target_m: Vec3::new(ground.x, ground.y, ground.z + height_m),
                };
                self.stream_watch = StreamWatch::Off;
            }
            Command::Land => {
                let start = self.position.setpoint.value;
                if !self.fire(Trigger::LandCommand) {
                    return refused;
                }
                self.begin_landing(start);
            }
            Command::GoTo {
                position_m,
                yaw_rad,
            } => {
                if !self.pose_fresh() {
                    return Err(CommandError::NoPose);
                }
                let from = self.current_target();
                if !self.fire(Trigger::GoToCommand) {
                    return refused;
                }
                self.leave_collision_reaction();
                self.source = Source::GoTo {
                    position_m: from,
                    target_m: position_m,
                };
                self.yaw_target_rad = wrap_pi(yaw_rad);
                self.stream_watch = StreamWatch::Off;
            }
            Command::Setpoint(sp) => {
                if !self.pose_fresh() {
                    return Err(CommandError::NoPose);
                }
                if !self.fire(Trigger::StreamedSetpoint) {
                    return refused;
                }
                self.leave_collision_reaction();
                if let YawSetpoint::Angle(yaw) = sp.yaw {
                    self.yaw_target_rad = wrap_pi(yaw);
                }
                self.source = Source::Stream(sp);
                self.stream_age_ticks = 0;
                self.stream_watch = StreamWatch::Streaming;
            }
            Command::StopStreaming => {
                if matches!(self.source, Source::Stream(_) | Source::Manual(_)) {
                    self.source = Source::Hold {
                        position_m: self.position.setpoint.value,
                    };
                }
                self.stream_watch = StreamWatch::Off;
            }
            Command::Manual(input) => {
                let was_off = !self.state.motors_enabled();
                if !self.fire(Trigger::ManualInput) {
                    return refused;
                }
                if was_off {
                    // Thrust lock, as the stock firmware: spin only after a zero-thrust packet.
                    self.manual_unlocked = false;
                    self.yaw_rad = self.current_yaw();
                    self.yaw_target_rad = self.yaw_rad;
                }
                if input.thrust == 0 {
                    self.manual_unlocked = true;
                }
                self.leave_collision_reaction();
                self.source = Source::Manual(input);
                self.stream_age_ticks = 0;
                self.stream_watch = StreamWatch::Streaming;
            }
            Command::EmergencyStop => {
                self.fire(Trigger::EmergencyStopCommand);
                self.emit(EventKind::EmergencyStop);
            }
            Command::Reset => {
                if !self.fire(Trigger::ResetCommand) {
                    return refused;
                }
            }
        }
        Ok(())
    }

    fn begin_landing(&mut self, start_m: Vec3) {
        self.leave_collision_reaction();
        self.source = Source::Land {
            position_m: start_m,
            floor_z_m: start_m.z - LAND_RAMP_DEPTH_M,
        };
        self.stream_watch = StreamWatch::Off;
    }

    fn leave_collision_reaction(&mut self) {
        self.collision_offset_m = Vec3::ZERO;
        self.collision_ticks_left = 0;
    }

    /// One 500 Hz tick: sensors in, motor PWM out.
    pub fn tick(&mut self, input: &TickInput) -> MotorOutput {
        self.tick = self.tick.wrapping_add(1);
        self.ticks_in_state = self.ticks_in_state.saturating_add(1);
        let gyro = input
            .imu
            .gyro_rad_s
            .finite_or_zero()
            .clamp_abs(Vec3::splat(GYRO_RANGE_RAD_S));
        let accel_ok = input.imu.accel_m_s2.is_finite();
        let accel = input
            .imu
            .accel_m_s2
            .finite_or_zero()
            .clamp_abs(Vec3::splat(ACCEL_RANGE_M_S2));
        self.gyro_filtered = self.gyro_lpf.update(gyro);

        let mut pose_q = None;
        match input.pose {
            Some(pose)
                if pose.position_m.is_finite()
                    && pose.position_m.norm_squared() < POSITION_LIMIT_M * POSITION_LIMIT_M =>
            {
                let q = pose.mocap_from_marker;
                if q.is_finite() && q.norm_squared() > 1e-6 {
                    // The AHRS normalises it.
                    pose_q = Some(if self.derived.marker_is_body {
                        q
                    } else {
                        q * self.derived.marker_from_body
                    });
                    self.pose_position_m = pose.position_m;
                    self.pose_age_ticks = 0;
                    self.has_pose = true;
                } else {
                    self.pose_age_ticks = self.pose_age_ticks.saturating_add(1);
                }
            }
            _ => self.pose_age_ticks = self.pose_age_ticks.saturating_add(1),
        }
        self.ahrs.update(
            self.gyro_filtered,
            if accel_ok { accel } else { Vec3::ZERO },
            pose_q,
            &self.derived.ahrs,
            DT_ATT_S,
        );
        self.update_power(input.power);

        // Force-observer inputs, averaged over the position period (anti-aliasing).
        let q = self.ahrs.world_from_body;
        if accel_ok {
            self.sum_specific_force_world += q.rotate(accel);
            self.sum_thrust_world_n += q.z_axis() * self.modelled_thrust_n;
            self.sum_count += 1;
        }

        if self.tick.is_multiple_of(POSITION_DIVIDER) {
            self.position_step();
        }
        self.attitude_step();
        self.motors
    }

    /// Every tick: the battery voltage the PWM compensation uses (it sags with the current).
    fn update_power(&mut self, power: PowerSample) {
        if power.battery_v.is_finite() && (1.0..6.0).contains(&power.battery_v) {
            self.battery_v += (power.battery_v - self.battery_v) * 0.3;
        }
        self.last_current_a = power.current_a;
    }

    /// At 100 Hz: the current and the low-battery check on the sag-compensated voltage.
    fn check_battery(&mut self) {
        let current = self.last_current_a;
        if current.is_finite() && (-1.0..30.0).contains(&current) {
            self.current_a += (current - self.current_a) * 0.1;
        }
        let resting_v = self.battery_v + self.current_a * self.params.battery_r_ohm;
        if resting_v < self.params.battery_low_v {
            self.low_battery_steps = self.low_battery_steps.saturating_add(1);
        } else {
            self.low_battery_steps = 0;
        }
        // One second below the threshold.
        if self.low_battery_steps > POSITION_HZ && !self.battery_low_reported {
            self.battery_low_reported = true;
            self.emit(EventKind::BatteryLow);
        }
    }

    /// The 100 Hz loop.
    fn position_step(&mut self) {
        self.check_battery();
        let p = self.params;
        let gains = self.derived.position;
        if self.sum_count > 0 {
            let n = self.sum_count as f32;
            if self.state.motors_enabled() {
                let mut gains = gains;
                let landing = matches!(
                    self.state,
                    FlightState::Landing | FlightState::FailsafeDescent
                );
                if landing && p.land_fdo_z > 0.0 {
                    gains.fdo.z = p.land_fdo_z;
                }
                self.position.observe_force(
                    self.sum_specific_force_world / n,
                    self.sum_thrust_world_n / n,
                    &gains,
                    DT_POS_S,
                );
            }
            self.mean_specific_force_world = self.sum_specific_force_world / n;
            self.sum_specific_force_world = Vec3::ZERO;
            self.sum_thrust_world_n = Vec3::ZERO;
            self.sum_count = 0;
        }
        if !self.state.motors_enabled() {
            self.thrust_n = 0.0;
            return;
        }
        let f_e = self.position.f_e;
        // The band-passed force stays in `self.collision` for detection below.
        self.collision
            .update(f_e, &self.derived.collision, DT_POS_S);

        // Poses.
        let manual = matches!(self.source, Source::Manual(_));
        let pose_timeout = secs_to_ticks(p.pose_timeout_s);
        if self.state == FlightState::FailsafeDescent {
            if self.pose_age_ticks == 0 || (self.has_pose && self.pose_age_ticks < POSITION_DIVIDER)
            {
                let here = self.pose_position_m;
                if self.fire(Trigger::PoseRecovered) {
                    self.emit(EventKind::PoseRecovered);
                    self.position.measurement.reset(here);
                    self.position.setpoint.reset(here);
                    self.begin_landing(here);
                }
            }
        } else if !manual && self.pose_age_ticks > pose_timeout && self.fire(Trigger::PoseLost) {
            self.emit(EventKind::PoseLost);
            // Dead-reckon the climb rate from here on, starting from the filter's last one.
            self.failsafe_vz_m_s = self.position.measurement.rate.z;
        }

        // Setpoint watchdog (streamed setpoints and manual input).
        if self.stream_watch != StreamWatch::Off {
            self.stream_age_ticks = self.stream_age_ticks.saturating_add(POSITION_DIVIDER);
            if self.stream_watch == StreamWatch::Streaming
                && self.stream_age_ticks >= secs_to_ticks(p.setpoint_warn_s)
            {
                self.stream_watch = StreamWatch::Holding;
                let hold = if manual {
                    self.pose_position_m
                } else {
                    self.position.setpoint.value
                };
                self.source = Source::Hold { position_m: hold };
                if manual {
                    self.position.setpoint.reset(hold);
                }
                self.emit(EventKind::SetpointTimeoutHold);
            } else if self.stream_watch == StreamWatch::Holding
                && self.stream_age_ticks >= secs_to_ticks(p.setpoint_land_s)
            {
                let start = self.position.setpoint.value;
                if self.fire(Trigger::SetpointTimeout) {
                    self.emit(EventKind::SetpointTimeoutLand);
                    self.begin_landing(start);
                }
            }
        }

        match self.state {
            FlightState::FailsafeDescent => self.failsafe_step(),
            _ if matches!(self.source, Source::Manual(_)) => self.manual_step(),
            _ => self.tracking_step(),
        }
    }

    /// Poses lost: level, and descend at the landing speed with the climb rate dead-reckoned
    /// from the accelerometer (`v̇_z = (R a)_z − g`), until the force estimate feels the ground.
    /// On the ground the dead-reckoned rate stops at zero, so the loop keeps lowering the thrust
    /// and the supporting force (hence `f̂_e,z`) grows until the landing is detected.
    fn failsafe_step(&mut self) {
        let p = self.params;
        self.failsafe_vz_m_s += (self.mean_specific_force_world.z - GRAVITY_M_S2) * DT_POS_S;
        self.failsafe_vz_m_s = finite_or(self.failsafe_vz_m_s, 0.0).clamp(-5.0, 5.0);
        let m = self.position.mass_kg;
        let accel = FAILSAFE_RATE_GAIN * (-p.land_speed_m_s - self.failsafe_vz_m_s);
        let thrust = m * (GRAVITY_M_S2 + accel) - self.position.f_hat.z;
        self.attitude_desired = Quat::from_yaw(self.yaw_rad);
        self.thrust_n = finite_or(thrust, 0.0).clamp(0.0, p.pos_f_limit_z_n);
        self.position.force = Vec3::Z * self.thrust_n;
        if landing_detected(self.position.f_hat, p.land_force_n)
            && self.fire(Trigger::LandingDetected)
        {
            self.emit(EventKind::LandingDetected);
        } else if self.ticks_in_state > secs_to_ticks(p.failsafe_cut_s)
            && self.fire(Trigger::FailsafeTimeout)
        {
            self.emit(EventKind::FailsafeCut);
        }
    }

    fn manual_step(&mut self) {
        let Source::Manual(input) = self.source else {
            return;
        };
        let deg = core::f32::consts::PI / 180.0;
        self.yaw_rad = wrap_pi(self.yaw_rad + input.yaw_rate_deg_s * deg * DT_POS_S);
        self.yaw_target_rad = self.yaw_rad;
        let q = Quat::from_euler_zyx(input.roll_deg * deg, input.pitch_deg * deg, self.yaw_rad);
        self.attitude_desired = q;
        let thrust = if self.manual_unlocked {
            f32::from(input.thrust) / 65535.0
        } else {
            0.0
        };
        self.thrust_n = thrust * 4.0 * self.params.motor_thrust_max_n;
        self.position.force = q.z_axis() * self.thrust_n;
        if input.thrust == 0 {
            self.manual_zero_ticks = self.manual_zero_ticks.saturating_add(POSITION_DIVIDER);
            if self.manual_zero_ticks >= secs_to_ticks(MANUAL_ZERO_S) {
                self.manual_zero_ticks = 0;
                self.fire(Trigger::ManualThrustZero);
            }
        } else {
            self.manual_zero_ticks = 0;
        }
    }

    /// Position tracking with the force law, for every state but the failsafe and manual.
    fn tracking_step(&mut self) {
        let p = self.params;
        let gains = self.derived.position;
        // Advance the onboard setpoint sources.
        let mut takeoff_reached = false;
        match &mut self.source {
            Source::Takeoff {
                position_m,
                target_m,
            } => {
                *position_m = step_towards(*position_m, *target_m, p.takeoff_speed_m_s * DT_POS_S);
                let done = (*position_m - *target_m).norm() < 1e-6;
                takeoff_reached = done
                    && (self.position.measurement.value.z - target_m.z).abs() < TAKEOFF_TOLERANCE_M;
            }
            Source::GoTo {
                position_m,
                target_m,
            } => {
                *position_m = step_towards(*position_m, *target_m, p.goto_speed_m_s * DT_POS_S);
            }
            Source::Land {
                position_m,
                floor_z_m,
            } => {
                position_m.z = (position_m.z - p.land_speed_m_s * DT_POS_S).max(*floor_z_m);
            }
            Source::Hold { .. } | Source::Stream(_) | Source::Manual(_) => {}
        }
        if let Source::Stream(Setpoint {
            yaw: YawSetpoint::Rate(rate),
            ..
        }) = self.source
        {
            self.yaw_target_rad = wrap_pi(self.yaw_target_rad + rate * DT_POS_S);
        }
        if takeoff_reached
            && self.state == FlightState::TakingOff
            && self.fire(Trigger::TakeoffReached)
        {
            self.emit(EventKind::TakeoffComplete);
            if let Source::Takeoff { target_m, .. } = self.source {
                self.source = Source::Hold {
                    position_m: target_m,
                };
            }
            self.collision_rearm_ticks = secs_to_ticks(p.collision_rearm_s);
        }

        // Collision reaction timer and detection.
        if self.state == FlightState::CollisionReaction {
            self.collision_ticks_left = self.collision_ticks_left.saturating_sub(POSITION_DIVIDER);
            if self.collision_ticks_left == 0 && self.fire(Trigger::ReactionDone) {
                self.collision_offset_m = Vec3::ZERO;
                self.collision_rearm_ticks = secs_to_ticks(p.collision_rearm_s);
                self.emit(EventKind::CollisionReactionDone);
            }
        }
        self.collision_rearm_ticks = self.collision_rearm_ticks.saturating_sub(POSITION_DIVIDER);
        let detected = if self.state == FlightState::Flying && self.collision_rearm_ticks == 0 {
            self.collision.detect(p.collision_force_n)
        } else {
            None
        };
        if let Some(direction) = detected
            && self.fire(Trigger::CollisionDetected)
        {
            self.collision_offset_m = direction * p.collision_offset_m;
            self.collision_ticks_left = secs_to_ticks(p.collision_hold_s).max(1);
            self.emit(EventKind::CollisionDetected { direction });
        }

        // The force law.
        let (target, lead) = match self.source {
            Source::Stream(sp) => (
                sp.position_m,
                ThirdOrderFilter::lead_input(
                    sp.position_m,
                    sp.velocity_m_s,
                    sp.acceleration_m_s2,
                    p.pos_sp_lambda,
                ) - sp.position_m,
            ),
            _ => (self.current_target(), Vec3::ZERO),
        };
        let raw = target + self.collision_offset_m;
        self.setpoint_raw_m = raw;
        let integrate = self.state == FlightState::Flying;
        if integrate && p.pos_mass_adapt > 0.0 {
            self.position.adapt_mass(p.pos_mass_adapt, &gains, DT_POS_S);
        }
        let measured = self.pose_position_m;
        let f = self
            .position
            .update(raw + lead, measured, integrate, &gains, DT_POS_S);
        // Heading changes are slewed: a step in yaw would saturate the weakest axis and
        // shake the thrust (which the collision filter would read as a hit).
        let max_step = p.yaw_rate_max_rad_s * DT_POS_S;
        self.yaw_rad = wrap_pi(
            self.yaw_rad + wrap_pi(self.yaw_target_rad - self.yaw_rad).clamp(-max_step, max_step),
        );
        self.attitude_desired = desired_attitude(f, self.yaw_rad);
        self.thrust_n = f.norm();

        // Landing detection.
        if self.state == FlightState::Landing
            && self.ticks_in_state > secs_to_ticks(p.land_min_descent_s)
            && landing_detected(self.position.f_hat, p.land_force_n)
            && self.fire(Trigger::LandingDetected)
        {
            self.emit(EventKind::LandingDetected);
        }
    }

    /// The 500 Hz attitude loop, allocation and PWM.
    fn attitude_step(&mut self) {
        if !self.state.motors_enabled() {
            self.motors = MotorOutput::default();
            self.allocation = Allocation::default();
            self.torque_nm = Vec3::ZERO;
            self.motor_model_n = [0.0; 4];
            self.modelled_thrust_n = 0.0;
            return;
        }
        let g = &self.derived.attitude;
        let tau = self.attitude.update(
            self.attitude_desired,
            self.ahrs.world_from_body,
            self.gyro_filtered,
            g,
            DT_ATT_S,
        );
        self.allocation = self.derived.allocator.allocate(self.thrust_n, tau);
        // What the motors actually give lags what they are asked for; the observers compare
        // the measured motion with this modelled output (with `model.motorTau` = 0, the paper,
        // it is the command itself).
        let a = self.derived.motor_lag_factor;
        for (m, c) in self
            .motor_model_n
            .iter_mut()
            .zip(self.allocation.motor_thrust_n)
        {
            *m += (c - *m) * a;
        }
        let (thrust, torque) = self.derived.allocator.forward(self.motor_model_n);
        self.modelled_thrust_n = thrust;
        self.attitude
            .observe(torque, self.gyro_filtered, g, DT_ATT_S);
        self.torque_nm = tau;
        self.motors = MotorOutput {
            pwm: pwm_commands(
                self.allocation.motor_thrust_n,
                self.battery_v,
                self.params.pwm_ref_v,
            ),
        };
    }

    /// A snapshot of the internals, built on demand (the tick does not pay for it).
    pub fn telemetry(&self) -> Telemetry {
        Telemetry {
            tick: self.tick,
            state: self.state,
            position_m: self.position.measurement.value,
            velocity_m_s: self.position.measurement.rate,
            world_from_body: self.ahrs.world_from_body,
            gyro_filtered_rad_s: self.gyro_filtered,
            setpoint_raw_m: if self.state.motors_enabled() {
                self.setpoint_raw_m
            } else {
                self.position.setpoint.value
            },
            position_desired_m: self.position.setpoint.value,
            velocity_desired_m_s: self.position.setpoint.rate,
            acceleration_desired_m_s2: self.position.setpoint.accel,
            force_estimate_n: self.position.f_hat,
            collision_force_n: self.collision.high,
            force_command_n: self.position.force,
            attitude_desired: self.attitude_desired,
            attitude_filtered: self.attitude.q_df,
            thrust_n: self.allocation.thrust_n,
            torque_nm: self.torque_nm,
            torque_disturbance_nm: self.attitude.d_hat,
            motor_thrust_n: self.allocation.motor_thrust_n,
            motor_pwm: self.motors.pwm,
            battery_v: self.battery_v,
            current_a: self.current_a,
            pose_age_ticks: self.pose_age_ticks.min(u32::from(u16::MAX)) as u16,
            position_integral_m_s: self.position.integral,
            mass_estimate_kg: self.position.mass_kg,
        }
    }
}

/// Moves `from` towards `to` by at most `step` [m].
fn step_towards(from: Vec3, to: Vec3, step: f32) -> Vec3 {
    let d = to - from;
    let n = d.norm();
    if n <= step || n == 0.0 {
        to
    } else {
        from + d * (step / n)
    }
}

/// Rejects non-finite or out-of-range numbers in a command.
fn validate(command: &Command) -> Result<(), CommandError> {
    let finite_pos = |v: Vec3| {
        if !v.is_finite() {
            Err(CommandError::NotFinite)
        } else if v.norm() > POSITION_LIMIT_M {
            Err(CommandError::OutOfRange)
        } else {
            Ok(())
        }
    };
    let range = |v: f32, lo: f32, hi: f32| {
        if !v.is_finite() {
            Err(CommandError::NotFinite)
        } else if v < lo || v > hi {
            Err(CommandError::OutOfRange)
        } else {
            Ok(())
        }
    };
    match *command {
        Command::Takeoff { height_m } => range(height_m, 0.05, 5.0),
        Command::GoTo {
            position_m,
            yaw_rad,
        } => {
            finite_pos(position_m)?;
            range(yaw_rad, -100.0, 100.0)
        }
        Command::Setpoint(sp) => {
            finite_pos(sp.position_m)?;
            finite_pos(sp.velocity_m_s)?;
            finite_pos(sp.acceleration_m_s2)?;
            if sp.velocity_m_s.norm() > 20.0 || sp.acceleration_m_s2.norm() > 50.0 {
                return Err(CommandError::OutOfRange);
            }
            match sp.yaw {
                YawSetpoint::Angle(a) => range(a, -100.0, 100.0),
                YawSetpoint::Rate(r) => range(r, -20.0, 20.0),
            }
        }
        Command::Manual(m) => {
            range(m.roll_deg, -60.0, 60.0)?;
            range(m.pitch_deg, -60.0, 60.0)?;
            range(m.yaw_rate_deg_s, -720.0, 720.0)
        }
        Command::Land | Command::StopStreaming | Command::EmergencyStop | Command::Reset => Ok(()),
    }
}
