//! The firmware entry point: one [`Firmware`] per drone, ticked at 500 Hz, wiring the
//! estimator, the setpoint sources and the supervisor to the control loops.
//!
//! Each tick: the [`Estimator`] senses (sanitise, low-pass the gyro, AHRS, pose age, force
//! observer averages), and on every fifth tick the 100 Hz position loop runs (force observer,
//! the [`Supervisor`]'s watchdogs, detection and state machine, the [`Setpoints`], the force
//! law); then attitude control, allocation and the thrust → PWM map.

use crate::ahrs::AhrsGains;
use crate::allocation::{Allocation, Allocator};
use crate::attitude::{AttitudeController, AttitudeGains, TorqueLead};
use crate::detect::{CollisionDetector, CollisionGains, landing_detected};
use crate::estimator::Estimator;
use crate::filters::ThirdOrderFilter;
use crate::math::{Quat, Vec3, finite_or, wrap_pi};
use crate::motor::pwm_commands;
use crate::params::{ParamError, Params};
use crate::position::{PositionController, PositionGains, desired_attitude};
use crate::setpoints::{Setpoints, Source};
use crate::state_machine::Trigger;
use crate::supervisor::{StreamAlarm, StreamWatch, Supervisor};
use crate::types::*;

/// Rate of [`Firmware::tick`] (IMU, AHRS, attitude control) [Hz].
pub const ATTITUDE_HZ: u32 = 500;
/// The position loop runs every `POSITION_DIVIDER`-th tick.
pub const POSITION_DIVIDER: u32 = 5;
/// Rate of the position loop [Hz].
pub const POSITION_HZ: u32 = ATTITUDE_HZ / POSITION_DIVIDER;

const DT_ATT_S: f32 = 1.0 / ATTITUDE_HZ as f32;
const DT_POS_S: f32 = 1.0 / POSITION_HZ as f32;
/// Commands may not place a setpoint further than this from the origin [m].
const POSITION_LIMIT_M: f32 = 1000.0;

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

/// Seconds to 500 Hz ticks (negative or non-finite: 0).
pub(crate) fn secs_to_ticks(secs: f32) -> u32 {
    (finite_or(secs, 0.0).max(0.0) * ATTITUDE_HZ as f32) as u32
}

/// One drone's flight code: the [`Estimator`], the [`Setpoints`] and the [`Supervisor`],
/// and the control loops they feed.
#[derive(Clone, Debug)]
pub struct Firmware {
    params: Params,
    derived: Derived,
    tick: u32,
    estimator: Estimator,
    setpoints: Setpoints,
    supervisor: Supervisor,
    // Control.
    attitude: AttitudeController,
    /// Motor-lag lead on the roll/pitch torque command (`att.leadTau`).
    torque_lead: TorqueLead,
    position: PositionController,
    collision: CollisionDetector,
    allocation: Allocation,
    /// Modelled motor thrust (first-order lag of the command) [N].
    motor_model_n: [f32; 4],
    /// Collective thrust of the modelled motors [N].
    modelled_thrust_n: f32,
    /// Modelled motor thrusts at the last position step [N] (for their rates).
    thrust_prev_n: [f32; 4],
    /// Modelled thrust rate, low-passed like the collision filter's input [N/s].
    thrust_rate_n_s: f32,
    attitude_desired: Quat,
    thrust_n: f32,
    torque_nm: Vec3,
    // Outputs.
    motors: MotorOutput,
    /// The raw setpoint of the last position step (after the collision offset) [m].
    setpoint_raw_m: Vec3,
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
            estimator: Estimator::new(params.gyro_lpf_hz, DT_ATT_S),
            params,
            derived,
            tick: 0,
            setpoints: Setpoints::default(),
            supervisor: Supervisor::default(),
            attitude: AttitudeController::default(),
            torque_lead: TorqueLead::default(),
            collision: CollisionDetector::default(),
            allocation: Allocation::default(),
            motor_model_n: [0.0; 4],
            modelled_thrust_n: 0.0,
            thrust_prev_n: [0.0; 4],
            thrust_rate_n_s: 0.0,
            attitude_desired: Quat::IDENTITY,
            thrust_n: 0.0,
            torque_nm: Vec3::ZERO,
            motors: MotorOutput::default(),
            setpoint_raw_m: Vec3::ZERO,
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
        self.estimator.set_gyro_lpf(p.gyro_lpf_hz, DT_ATT_S);
    }

    /// The current flight state.
    pub fn state(&self) -> FlightState {
        self.supervisor.state
    }

    /// Takes the oldest pending event, if any.
    pub fn pop_event(&mut self) -> Option<Event> {
        self.supervisor.events.pop()
    }

    fn emit(&mut self, kind: EventKind) {
        self.supervisor.events.push(self.tick, kind);
    }

    fn pose_fresh(&self) -> bool {
        self.estimator
            .pose_fresh(secs_to_ticks(self.params.pose_timeout_s))
    }

    /// Moves the state machine; returns `false` (and changes nothing) if the table refuses.
    fn fire(&mut self, trigger: Trigger) -> bool {
        let Some(start) = self.supervisor.transition(trigger) else {
            return false;
        };
        if start {
            self.start_motors();
        }
        if !self.supervisor.state.motors_enabled() {
            self.motors = MotorOutput::default();
        }
        true
    }

    /// Entry action of every motors-on state entered from a motors-off one.
    fn start_motors(&mut self) {
        let p = self.estimator.pose_position_m;
        self.position.reset(p, self.params.mass_kg);
        self.attitude.reset(
            self.estimator.ahrs.world_from_body,
            self.estimator.gyro_filtered,
            &self.derived.attitude,
        );
        self.torque_lead.reset(Vec3::ZERO);
        self.collision.reset();
        self.thrust_prev_n = [0.0; 4];
        self.thrust_rate_n_s = 0.0;
        self.supervisor
            .reset_collision(self.params.collision_rearm_s);
        self.setpoints.set_yaw(self.estimator.yaw_rad());
        self.estimator.clear_sums();
    }

    /// The position the position loop currently aims at (raw, before the collision offset).
    fn current_target(&self) -> Vec3 {
        self.setpoints.target_m(self.position.setpoint.value)
    }

    /// Applies a command from the ground station; on error nothing changes.
    pub fn command(&mut self, command: Command) -> Result<(), CommandError> {
        validate(&command)?;
        let refused = Err(CommandError::NotAllowedInState(self.supervisor.state));
        match command {
            Command::Takeoff { height_m } => {
                if !self.pose_fresh() {
                    return Err(CommandError::NoPose);
                }
                let from = if self.supervisor.state == FlightState::Landing {
                    self.position.setpoint.value
                } else {
                    self.estimator.pose_position_m
                };
                if !self.fire(Trigger::TakeoffCommand) {
                    return refused;
                }
                let ground = if self.supervisor.state == FlightState::TakingOff
                    && self.supervisor.ticks_in_state == 0
                {
                    self.estimator.pose_position_m
                } else {
                    from
                };
                self.setpoints.source = Source::Takeoff {
                    position_m: from,
                    target_m: Vec3::new(ground.x, ground.y, ground.z + height_m),
                };
                self.supervisor.stream_watch = StreamWatch::Off;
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
                self.supervisor.leave_collision_reaction();
                self.setpoints.source = Source::GoTo {
                    position_m: from,
                    target_m: position_m,
                };
                self.setpoints.yaw_target_rad = wrap_pi(yaw_rad);
                self.supervisor.stream_watch = StreamWatch::Off;
            }
            Command::Setpoint(sp) => {
                if !self.pose_fresh() {
                    return Err(CommandError::NoPose);
                }
                if !self.fire(Trigger::StreamedSetpoint) {
                    return refused;
                }
                // During a collision reaction the stream goes on under the back-off offset
                // (the table keeps the state): at 50 Hz it would otherwise end the reaction at
                // once. When the reaction ends the offset goes, through the setpoint filter.
                if self.supervisor.state != FlightState::CollisionReaction {
                    self.supervisor.leave_collision_reaction();
                }
                self.setpoints.stream(sp);
                self.supervisor.stream_fed();
            }
            Command::StopStreaming => {
                if matches!(self.setpoints.source, Source::Stream(_) | Source::Manual(_)) {
                    self.setpoints.source = Source::Hold {
                        position_m: self.position.setpoint.value,
                    };
                }
                self.supervisor.stream_watch = StreamWatch::Off;
            }
            Command::Manual(input) => {
                let was_off = !self.supervisor.state.motors_enabled();
                if !self.fire(Trigger::ManualInput) {
                    return refused;
                }
                if was_off {
                    // Thrust lock, as the stock firmware: spin only after a zero-thrust packet.
                    self.setpoints.manual_unlocked = false;
                    self.setpoints.set_yaw(self.estimator.yaw_rad());
                }
                if input.thrust == 0 {
                    self.setpoints.manual_unlocked = true;
                }
                self.supervisor.leave_collision_reaction();
                self.setpoints.source = Source::Manual(input);
                self.supervisor.stream_fed();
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
        self.supervisor.leave_collision_reaction();
        self.setpoints.land_from(start_m);
        self.supervisor.stream_watch = StreamWatch::Off;
    }

    /// One 500 Hz tick: sensors in, motor PWM out.
    pub fn tick(&mut self, input: &TickInput) -> MotorOutput {
        self.tick = self.tick.wrapping_add(1);
        self.supervisor.ticks_in_state = self.supervisor.ticks_in_state.saturating_add(1);
        self.estimator.sense(
            input,
            &self.derived.ahrs,
            (!self.derived.marker_is_body).then_some(self.derived.marker_from_body),
            POSITION_LIMIT_M,
            self.modelled_thrust_n,
            DT_ATT_S,
        );
        if self.tick.is_multiple_of(POSITION_DIVIDER) {
            self.position_step();
        }
        self.attitude_step();
        self.motors
    }

    /// The 100 Hz loop: supervisor, then the setpoint sources and the force law.
    fn position_step(&mut self) {
        if self.supervisor.check_battery(
            self.estimator.last_current_a,
            self.estimator.battery_v,
            &self.params,
        ) {
            self.emit(EventKind::BatteryLow);
        }
        let p = self.params;
        let gains = self.derived.position;
        if let Some(means) = self.estimator.take_means()
            && self.supervisor.state.motors_enabled()
        {
            let mut gains = gains;
            let landing = matches!(
                self.supervisor.state,
                FlightState::Landing | FlightState::FailsafeDescent
            );
            if landing && p.land_fdo_z > 0.0 {
                gains.fdo.z = p.land_fdo_z;
            }
            self.position.observe_force(
                means.specific_force_world_m_s2,
                means.thrust_world_n,
                &gains,
                DT_POS_S,
            );
            // The motors' thrust rates, through the collision filter's low-pass, bound what a
            // motor-lag error can fake along the thrust axis (`sm.collLagTau`): the collective's
            // own rate, and, as the motors speed up faster than they slow down, the differential.
            let mut rate = 0.0;
            for (prev, now) in self.thrust_prev_n.iter_mut().zip(self.motor_model_n) {
                rate += libm::fabsf(now - *prev) / DT_POS_S;
                *prev = now;
            }
            let x = (p.collision_lpf_gain * DT_POS_S).max(0.0);
            self.thrust_rate_n_s += (rate - self.thrust_rate_n_s) * (x / (1.0 + 0.5 * x));
            if !self.thrust_rate_n_s.is_finite() {
                self.thrust_rate_n_s = 0.0;
            }
        }
        if p.pos_gap_inertial > 0.0 {
            // Runs on the ground too: the accelerometer bias is learnt before take-off.
            let e = &mut self.estimator;
            let pose = (e.has_pose && e.pose_age_ticks < POSITION_DIVIDER)
                .then_some((e.pose_position_m, e.pose_age_ticks as f32 * DT_ATT_S));
            let specific_force = e.mean_specific_force_world;
            e.inertial
                .update(specific_force, pose, p.pos_gap_inertial, DT_POS_S);
        }
        if !self.supervisor.state.motors_enabled() {
            self.thrust_n = 0.0;
            self.estimator.outlier_gate_m = 0.0;
            return;
        }
        let f_e = self.position.f_e;
        // The band-passed force stays in `self.collision` for detection below.
        self.collision
            .update(f_e, &self.derived.collision, DT_POS_S);

        // Poses.
        let manual = self.setpoints.is_manual();
        let pose_timeout = secs_to_ticks(p.pose_timeout_s);
        let pose_age = self.estimator.pose_age_ticks;
        if self.supervisor.state == FlightState::FailsafeDescent {
            if pose_age == 0 || (self.estimator.has_pose && pose_age < POSITION_DIVIDER) {
                let here = self.estimator.pose_position_m;
                if self.fire(Trigger::PoseRecovered) {
                    self.emit(EventKind::PoseRecovered);
                    self.position.measurement.reset(here);
                    self.position.setpoint.reset(here);
                    self.begin_landing(here);
                }
            }
        } else if !manual && pose_age > pose_timeout && self.fire(Trigger::PoseLost) {
            self.emit(EventKind::PoseLost);
            // Dead-reckon the climb rate from here on, starting from the filter's last one.
            self.supervisor.failsafe_vz_m_s = self.position.measurement.rate.z;
        }

        // Setpoint watchdog (streamed setpoints and manual input).
        match self
            .supervisor
            .stream_step(p.setpoint_warn_s, p.setpoint_land_s)
        {
            StreamAlarm::None => {}
            StreamAlarm::Hold => {
                let hold = if manual {
                    self.estimator.pose_position_m
                } else {
                    // Without the collision offset, which the tracking step adds.
                    self.position.setpoint.value - self.supervisor.collision_offset_m
                };
                self.setpoints.source = Source::Hold { position_m: hold };
                if manual {
                    self.position.setpoint.reset(hold);
                }
                self.emit(EventKind::SetpointTimeoutHold);
            }
            StreamAlarm::Land => {
                let start = self.position.setpoint.value;
                if self.fire(Trigger::SetpointTimeout) {
                    self.emit(EventKind::SetpointTimeoutLand);
                    self.begin_landing(start);
                }
            }
        }

        self.estimator.outlier_gate_m = 0.0;
        match self.supervisor.state {
            FlightState::FailsafeDescent => self.failsafe_step(),
            _ if self.setpoints.is_manual() => self.manual_step(),
            _ => self.tracking_step(),
        }
    }

    /// Poses lost: level, and descend at the landing speed with the climb rate dead-reckoned
    /// from the accelerometer (`v̇_z = (R a)_z − g`), until the force estimate feels the ground.
    /// On the ground the dead-reckoned rate stops at zero, so the loop keeps lowering the thrust
    /// and the supporting force (hence `f̂_e,z`) grows until the landing is detected.
    fn failsafe_step(&mut self) {
        let p = self.params;
        self.thrust_n = self.supervisor.failsafe_thrust_n(
            self.estimator.mean_specific_force_world.z,
            self.position.mass_kg,
            self.position.f_hat.z,
            &p,
            DT_POS_S,
        );
        self.attitude_desired = Quat::from_yaw(self.setpoints.yaw_rad);
        self.position.force = Vec3::Z * self.thrust_n;
        if landing_detected(self.position.f_hat, p.land_force_n)
            && self.fire(Trigger::LandingDetected)
        {
            self.emit(EventKind::LandingDetected);
        } else if self.supervisor.ticks_in_state > secs_to_ticks(p.failsafe_cut_s)
            && self.fire(Trigger::FailsafeTimeout)
        {
            self.emit(EventKind::FailsafeCut);
        }
    }

    fn manual_step(&mut self) {
        let Some(out) = self
            .setpoints
            .manual_step(self.params.motor_thrust_max_n, DT_POS_S)
        else {
            return;
        };
        self.attitude_desired = out.attitude;
        self.thrust_n = out.thrust_n;
        self.position.force = out.attitude.z_axis() * self.thrust_n;
        if out.put_down {
            self.fire(Trigger::ManualThrustZero);
        }
    }

    /// Position tracking with the force law, for every state but the failsafe and manual.
    fn tracking_step(&mut self) {
        let p = self.params;
        let gains = self.derived.position;
        // Advance the onboard setpoint sources.
        let takeoff_reached =
            self.setpoints
                .advance(&p, self.position.measurement.value.z, DT_POS_S);
        if takeoff_reached
            && self.supervisor.state == FlightState::TakingOff
            && self.fire(Trigger::TakeoffReached)
        {
            self.emit(EventKind::TakeoffComplete);
            self.setpoints.takeoff_done();
            self.supervisor.collision_rearm_ticks = secs_to_ticks(p.collision_rearm_s);
        }

        // Collision reaction timer and detection.
        if self.supervisor.reaction_expired() && self.fire(Trigger::ReactionDone) {
            self.supervisor.reaction_done(p.collision_rearm_s);
            self.emit(EventKind::CollisionReactionDone);
        }
        let detected = if self.supervisor.detection_armed() {
            self.collision.detect_with_margins(
                p.collision_force_n,
                &[
                    (
                        self.estimator.ahrs.world_from_body.z_axis(),
                        p.collision_lag_s * self.thrust_rate_n_s,
                    ),
                    (Vec3::Z, p.collision_vertical_margin_n),
                ],
            )
        } else {
            None
        };
        if let Some(direction) = detected
            && self.fire(Trigger::CollisionDetected)
        {
            self.supervisor.begin_reaction(direction, &p);
            self.emit(EventKind::CollisionDetected { direction });
        }

        // The force law.
        let (target, lead) = self
            .setpoints
            .force_target_m(self.position.setpoint.value, p.pos_sp_lambda);
        let raw = target + self.supervisor.collision_offset_m;
        self.setpoint_raw_m = raw;
        let integrate = self.supervisor.state == FlightState::Flying;
        if integrate && p.pos_mass_adapt > 0.0 {
            self.position.adapt_mass(p.pos_mass_adapt, &gains, DT_POS_S);
        }
        // The outlier gate extrapolates with the filter's rate, which only tracking keeps fresh,
        // or, with the inertial predictor, from its position and velocity.
        self.estimator.outlier_gate_m = p.pos_outlier_gate_m;
        let inertial = p.pos_gap_inertial > 0.0 && self.estimator.inertial.initialised;
        let measured = if inertial {
            let predicted = self.estimator.inertial;
            self.estimator.gate_velocity_m_s = predicted.velocity_m_s;
            self.estimator.set_gate_anchor(predicted.carried_pose_m);
            // Between poses the filter follows the last pose carried forward with the
            // dead-reckoned motion; a pose of this tick goes in as it is.
            if self.estimator.pose_age_ticks == 0 {
                self.estimator.pose_position_m
            } else {
                predicted.carried_pose_m
            }
        } else {
            self.estimator.gate_velocity_m_s = self.position.measurement.rate;
            self.estimator.pose_input_m(
                self.position.measurement.rate,
                p.pos_gap_predict > 0.5,
                secs_to_ticks(p.pose_timeout_s),
                DT_ATT_S,
            )
        };
        let f = self
            .position
            .update(raw + lead, measured, integrate, &gains, DT_POS_S);
        // Heading changes are slewed: a step in yaw would saturate the weakest axis and
        // shake the thrust (which the collision filter would read as a hit).
        self.setpoints.slew_yaw(p.yaw_rate_max_rad_s * DT_POS_S);
        self.attitude_desired = desired_attitude(f, self.setpoints.yaw_rad);
        self.thrust_n = f.norm();

        // Landing detection.
        if self.supervisor.state == FlightState::Landing
            && self.supervisor.ticks_in_state > secs_to_ticks(p.land_min_descent_s)
            && landing_detected(self.position.f_hat, p.land_force_n)
            && self.fire(Trigger::LandingDetected)
        {
            self.emit(EventKind::LandingDetected);
        }
    }

    /// The 500 Hz attitude loop, allocation and PWM.
    fn attitude_step(&mut self) {
        if !self.supervisor.state.motors_enabled() {
            self.motors = MotorOutput::default();
            self.allocation = Allocation::default();
            self.torque_nm = Vec3::ZERO;
            self.motor_model_n = [0.0; 4];
            self.modelled_thrust_n = 0.0;
            return;
        }
        let g = &self.derived.attitude;
        let world_from_body = self.estimator.ahrs.world_from_body;
        let gyro = self.estimator.gyro_filtered;
        let tau = self
            .attitude
            .update(self.attitude_desired, world_from_body, gyro, g, DT_ATT_S);
        let tau = self.torque_lead.update(
            tau,
            self.params.att_lead_s,
            self.params.att_lead_filter_s,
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
        self.attitude.observe(torque, gyro, g, DT_ATT_S);
        self.torque_nm = tau;
        self.motors = MotorOutput {
            pwm: pwm_commands(
                self.allocation.motor_thrust_n,
                self.estimator.battery_v,
                self.params.pwm_ref_v,
            ),
        };
    }

    /// A snapshot of the internals, built on demand (the tick does not pay for it).
    pub fn telemetry(&self) -> Telemetry {
        Telemetry {
            tick: self.tick,
            state: self.supervisor.state,
            position_m: self.position.measurement.value,
            velocity_m_s: self.position.measurement.rate,
            world_from_body: self.estimator.ahrs.world_from_body,
            gyro_filtered_rad_s: self.estimator.gyro_filtered,
            setpoint_raw_m: if self.supervisor.state.motors_enabled() {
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
            rate_desired_rad_s: self.attitude.omega_df,
            thrust_n: self.allocation.thrust_n,
            torque_nm: self.torque_nm,
            torque_disturbance_nm: self.attitude.d_hat,
            motor_thrust_n: self.allocation.motor_thrust_n,
            motor_pwm: self.motors.pwm,
            battery_v: self.estimator.battery_v,
            current_a: self.supervisor.current_a,
            pose_age_ticks: self.estimator.pose_age_ticks.min(u32::from(u16::MAX)) as u16,
            position_integral_m_s: self.position.integral,
            mass_estimate_kg: self.position.mass_kg,
        }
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
