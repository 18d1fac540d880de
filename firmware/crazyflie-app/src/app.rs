//! The app's state between calls of the stock stabilizer loop: our [`Firmware`] (the paper's
//! estimator, control law, observers and detection, unchanged), fed the way the stock loop
//! calls an out-of-tree controller and estimator, and the mapping of the stock commander's
//! setpoints onto the firmware's commands (`docs/crazyflie-app.md`, "Setpoints").
//!
//! Rates: the stock loop calls at 1 kHz with a step counter; the firmware ticks at 500 Hz on
//! even steps (its position loop, observers and detection run every fifth tick inside), and the
//! setpoint is read at 100 Hz (every tenth step), as the stock position controllers read it.
//! Between ticks the last output is handed back unchanged.

use swarmdeck_firmware::{
    Command, CommandError, EventKind, Firmware, FlightState, ManualInput, MocapPose, Params,
    PowerSample, Setpoint as FwSetpoint, TickInput, Vec3, YawSetpoint,
};

use crate::abi::{
    Control, MODE_ABS, MODE_DISABLE, MODE_VELOCITY, Measurement, SensorData, Setpoint, State,
};
use crate::units;

/// Steps of the stock loop per firmware tick (1 kHz / 500 Hz).
pub const STEPS_PER_TICK: u32 = 2;
/// Steps of the stock loop per setpoint read (1 kHz / 100 Hz).
pub const STEPS_PER_SETPOINT: u32 = 10;
const SETPOINT_DT_S: f32 = STEPS_PER_SETPOINT as f32 / 1000.0;
/// A descending position setpoint lower than this above the take-off height starts our
/// force-felt landing [m].
pub const LAND_ARM_HEIGHT_M: f32 = 0.15;
/// Setpoint climb rate below which a low setpoint counts as descending [m/s].
const DESCENT_RATE_M_S: f32 = -0.02;
/// Without an `estimatorOutOfTree` call for this many steps, the controller takes its poses
/// from the stock estimator's `state_t` instead.
const OWN_ESTIMATOR_TIMEOUT_STEPS: u32 = 20;

/// What the app reports through the `swarmdeck` log group (plain values; `ffi.rs` copies them
/// into the C-visible block).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Report {
    /// External-force estimate [N], world frame.
    pub force_estimate_n: Vec3,
    /// Raw position setpoint after the collision offset [m].
    pub setpoint_raw_m: Vec3,
    /// Filtered desired position [m].
    pub position_desired_m: Vec3,
    /// Per-motor thrust command [N].
    pub motor_thrust_n: [f32; 4],
    /// Collective thrust [N].
    pub thrust_n: f32,
    /// Effective mass [kg].
    pub mass_kg: f32,
    /// Direction of the last detected collision (world frame, unit).
    pub collision_direction: Vec3,
    /// Ticks since the last pose.
    pub pose_age_ticks: u16,
    /// Collisions detected since start.
    pub collisions: u16,
    /// Landings detected since start.
    pub landings: u16,
    /// Setpoints the firmware refused (no pose, out of range, not in this state).
    pub refused: u16,
    /// Flight state (`FlightState as u8`).
    pub state: u8,
    /// Code of the last event ([`EventKind::code`]; 0: none yet).
    pub last_event: u8,
}

/// How the app currently uses the commander's setpoints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Following the setpoints (or idle).
    Follow,
    /// Our landing is under way: low descending setpoints are not passed on.
    Landing,
    /// Our landing was detected: setpoints are not passed on until the commander sends a null
    /// setpoint (its own end of the landing, or a stop).
    Landed,
}

/// The controller and estimator between calls.
#[derive(Clone, Debug)]
pub struct App {
    fw: Firmware,
    /// The newest pose since the last firmware tick.
    pose: Option<MocapPose>,
    last_pose_m: Vec3,
    /// Maximum thrust of one motor of the platform [N] (`controlModeForce`'s 1.0).
    thrust_max_n: f32,
    output: Control,
    phase: Phase,
    ground_z_m: f32,
    motors_were_on: bool,
    /// The motors started under a setpoint that has not yet come to rest above the landing
    /// height (the commander's take-off): reported as taking off.
    climbing: bool,
    /// The commander's null setpoint ended a landing before our detection did: reported as
    /// landed until the motors start again.
    commander_landed: bool,
    /// Targets of the axes given as velocities [m].
    integrated_m: Option<Vec3>,
    yaw_hold_rad: f32,
    last_estimator_step: Option<u32>,
    report: Report,
    /// Ask the stock high-level commander to stop (set when our landing is detected).
    stop_request: bool,
    /// Events since the last [`App::take_event`], oldest first (a short ring).
    events: [Option<EventKind>; 8],
    events_head: usize,
}

impl App {
    /// A fresh app with the `full` controller, its motors scaled to the platform's maximum
    /// thrust per motor `thrust_max_n` [N].
    pub fn new(thrust_max_n: f32) -> Self {
        let mut params = Params::full();
        // Our allocator saturates each motor where the stock power distribution would.
        let _ = params.set("model.thrustMax", thrust_max_n);
        Self {
            fw: Firmware::new(params),
            pose: None,
            last_pose_m: Vec3::ZERO,
            thrust_max_n,
            output: Control::force([0.0; 4]),
            phase: Phase::Follow,
            ground_z_m: 0.0,
            motors_were_on: false,
            climbing: false,
            commander_landed: false,
            integrated_m: None,
            yaw_hold_rad: 0.0,
            last_estimator_step: None,
            report: Report::default(),
            stop_request: false,
            events: [None; 8],
            events_head: 0,
        }
    }

    /// The firmware inside.
    pub fn firmware(&self) -> &Firmware {
        &self.fw
    }

    /// The firmware inside, mutable (parameters).
    pub fn firmware_mut(&mut self) -> &mut Firmware {
        &mut self.fw
    }

    /// What the log group reports.
    pub fn report(&self) -> &Report {
        &self.report
    }

    /// Takes the request to stop the high-level commander, if one is pending.
    pub fn take_stop_request(&mut self) -> bool {
        core::mem::take(&mut self.stop_request)
    }

    /// Takes the oldest event not yet taken (for the console).
    pub fn take_event(&mut self) -> Option<EventKind> {
        let n = self.events.len();
        for k in 0..n {
            let i = (self.events_head + k) % n;
            if let Some(e) = self.events[i].take() {
                return Some(e);
            }
        }
        None
    }

    fn push_event(&mut self, e: EventKind) {
        let n = self.events.len();
        self.events[self.events_head % n] = Some(e);
        self.events_head = (self.events_head + 1) % n;
    }

    /// `estimatorOutOfTree`: takes the measurements the stock firmware queued (the newest pose
    /// wins; a position-only measurement is paired with our own attitude estimate) and writes our
    /// estimate into `state`.
    pub fn estimator_step(
        &mut self,
        state: &mut State,
        step: u32,
        mut dequeue: impl FnMut() -> Option<Measurement>,
    ) {
        self.last_estimator_step = Some(step);
        // Bounded: the stock queue is short, and a flood must not stall the loop.
        for _ in 0..32 {
            let Some(m) = dequeue() else { break };
            if let Some(p) = m.as_pose().as_ref().and_then(units::pose_from_stock) {
                self.take_pose(p);
            } else if let Some(p) = m.as_position() {
                let position_m = Vec3::from_array(p);
                if position_m.is_finite() {
                    self.take_pose(MocapPose {
                        position_m,
                        mocap_from_marker: self.fw.telemetry().world_from_body,
                    });
                }
            }
        }
        self.fill_state(state);
    }

    fn take_pose(&mut self, p: MocapPose) {
        self.last_pose_m = p.position_m;
        self.pose = Some(p);
    }

    fn fill_state(&self, state: &mut State) {
        let t = self.fw.telemetry();
        let position = if t.state.motors_enabled() {
            t.position_m
        } else {
            self.last_pose_m
        };
        units::fill_state(&t, position, state);
        if !t.state.motors_enabled() {
            state.velocity = Default::default();
        }
    }

    fn own_estimator_active(&self, step: u32) -> bool {
        self.last_estimator_step
            .is_some_and(|s| step.wrapping_sub(s) <= OWN_ESTIMATOR_TIMEOUT_STEPS)
    }

    /// `controllerOutOfTree`: one call of the stock loop (1 kHz).
    pub fn controller_step(
        &mut self,
        setpoint: &Setpoint,
        sensors: &SensorData,
        state: &State,
        step: u32,
    ) -> Control {
        if !step.is_multiple_of(STEPS_PER_TICK) {
            return self.output;
        }
        if !self.own_estimator_active(step) && step.is_multiple_of(STEPS_PER_SETPOINT) {
            // The stock estimator runs: its estimate stands in for the mocap pose.
            let position_m = Vec3::new(state.position.x, state.position.y, state.position.z);
            if position_m.is_finite()
                && let Some(q) = units::quat_from_stock(&state.attitude_quaternion)
            {
                self.take_pose(MocapPose {
                    position_m,
                    mocap_from_marker: q,
                });
            }
        }
        if step.is_multiple_of(STEPS_PER_SETPOINT) {
            self.follow(setpoint);
        }
        let input = TickInput {
            imu: units::imu_from_sensors(sensors),
            // The battery is the stock firmware's (its power distribution compensates the
            // voltage, its pm module warns); our firmware gets its nominal sample.
            power: PowerSample::default(),
            pose: self.pose.take(),
        };
        self.fw.tick(&input);
        let on = self.fw.state().motors_enabled();
        if on && !self.motors_were_on {
            self.ground_z_m = self.last_pose_m.z;
            self.climbing = true;
            self.commander_landed = false;
        }
        if self.fw.state() != FlightState::Flying {
            self.climbing = false;
        }
        self.motors_were_on = on;
        while let Some(e) = self.fw.pop_event() {
            self.note_event(e.kind);
        }
        let t = self.fw.telemetry();
        self.output = if on {
            units::control_from_motor_thrust(t.motor_thrust_n, self.thrust_max_n)
        } else {
            Control::force([0.0; 4])
        };
        let r = &mut self.report;
        r.force_estimate_n = t.force_estimate_n;
        r.setpoint_raw_m = t.setpoint_raw_m;
        r.position_desired_m = t.position_desired_m;
        r.motor_thrust_n = t.motor_thrust_n;
        r.thrust_n = t.thrust_n;
        r.mass_kg = t.mass_estimate_kg;
        r.pose_age_ticks = t.pose_age_ticks;
        r.state = if self.climbing {
            FlightState::TakingOff as u8
        } else if self.commander_landed && t.state == FlightState::Idle {
            FlightState::Landed as u8
        } else {
            t.state as u8
        };
        self.output
    }

    fn note_event(&mut self, kind: EventKind) {
        match kind {
            EventKind::CollisionDetected { direction } => {
                self.report.collisions = self.report.collisions.wrapping_add(1);
                self.report.collision_direction = direction;
            }
            EventKind::LandingDetected => {
                self.report.landings = self.report.landings.wrapping_add(1);
                if self.phase == Phase::Landing {
                    self.phase = Phase::Landed;
                    self.stop_request = true;
                }
            }
            _ => {}
        }
        self.report.last_event = kind.code();
        self.push_event(kind);
    }

    fn command(&mut self, c: Command) -> Result<(), CommandError> {
        let r = self.fw.command(c);
        if r.is_err() {
            self.report.refused = self.report.refused.wrapping_add(1);
        }
        r
    }

    /// The 100 Hz setpoint read: the stock commander's setpoint becomes one of our commands.
    fn follow(&mut self, sp: &Setpoint) {
        let m = sp.mode;
        let axes = [m.x, m.y, m.z];
        let all_off = axes.iter().all(|&a| a == MODE_DISABLE)
            && m.roll == MODE_DISABLE
            && m.pitch == MODE_DISABLE
            && m.yaw == MODE_DISABLE
            && m.quat == MODE_DISABLE;
        // (A NaN thrust counts as none.)
        let no_thrust = sp.thrust.is_nan() || sp.thrust <= 0.0;
        if all_off && no_thrust {
            // The null setpoint: the high-level commander stopped (or ended its landing), a
            // stop packet, the supervisor's lock, or no permission to fly: motors off.
            let state = self.fw.state();
            if state.motors_enabled() {
                let landing = self.phase == Phase::Landing || state == FlightState::Landing;
                // Motors off, not latched (the stock supervisor owns the latch); the stop is
                // the commander's, not an emergency of ours, so its event is not reported.
                let _ = self.fw.command(Command::EmergencyStop);
                let _ = self.fw.command(Command::Reset);
                while let Some(e) = self.fw.pop_event() {
                    if e.kind != EventKind::EmergencyStop {
                        self.note_event(e.kind);
                    }
                }
                self.commander_landed = landing;
            } else if state == FlightState::EmergencyStop {
                let _ = self.fw.command(Command::Reset);
            }
            self.phase = Phase::Follow;
            self.integrated_m = None;
            return;
        }
        if self.phase == Phase::Landed {
            return;
        }
        let tracked = axes.iter().all(|&a| a == MODE_ABS || a == MODE_VELOCITY);
        if tracked {
            self.follow_position(sp);
        } else if (m.roll == MODE_ABS || m.pitch == MODE_ABS) && m.z == MODE_DISABLE {
            self.phase = Phase::Follow;
            self.integrated_m = None;
            let input: ManualInput = units::manual_from_setpoint(sp);
            let _ = self.command(Command::Manual(input));
        } else {
            // Altitude-hold and rate modes have no place in a position law: hold position.
            self.report.refused = self.report.refused.wrapping_add(1);
            if self.fw.state().motors_enabled() {
                let _ = self.fw.command(Command::StopStreaming);
            }
        }
    }

    fn follow_position(&mut self, sp: &Setpoint) {
        let m = sp.mode;
        let t = self.fw.telemetry();
        let yaw_now = t.world_from_body.to_euler_zyx().2;
        let yaw = if m.quat == MODE_ABS {
            units::setpoint_quat_yaw_rad(sp).map_or(YawSetpoint::Angle(self.yaw_hold_rad), |y| {
                YawSetpoint::Angle(y)
            })
        } else if m.yaw == MODE_ABS {
            YawSetpoint::Angle(units::setpoint_yaw_rad(sp))
        } else if m.yaw == MODE_VELOCITY {
            YawSetpoint::Rate(units::setpoint_yaw_rate_rad_s(sp))
        } else {
            YawSetpoint::Angle(self.yaw_hold_rad)
        };
        if let YawSetpoint::Angle(a) = yaw {
            self.yaw_hold_rad = a;
        } else {
            self.yaw_hold_rad = yaw_now;
        }
        let velocity = units::setpoint_velocity_m_s(sp, yaw_now);
        let given = units::setpoint_position_m(sp);
        let start = if t.state.motors_enabled() {
            t.position_desired_m
        } else {
            self.last_pose_m
        };
        let mut integrated = self.integrated_m.unwrap_or(start);
        let mut position = given;
        for (k, mode) in [m.x, m.y, m.z].into_iter().enumerate() {
            let (p, v) = match k {
                0 => (&mut position.x, velocity.x),
                1 => (&mut position.y, velocity.y),
                _ => (&mut position.z, velocity.z),
            };
            let i = match k {
                0 => &mut integrated.x,
                1 => &mut integrated.y,
                _ => &mut integrated.z,
            };
            if mode == MODE_VELOCITY {
                *i += v * SETPOINT_DT_S;
                *p = *i;
            } else {
                *i = *p;
            }
        }
        self.integrated_m = Some(integrated);
        if self.climbing
            && velocity.norm() < 0.01
            && position.z > self.ground_z_m + LAND_ARM_HEIGHT_M
        {
            self.climbing = false;
        }
        let low = position.z < self.ground_z_m + LAND_ARM_HEIGHT_M;
        let descending = velocity.z < DESCENT_RATE_M_S;
        let state = self.fw.state();
        match self.phase {
            // Still going down (or NaN): our landing goes on.
            Phase::Landing if velocity.z.is_nan() || velocity.z <= -DESCENT_RATE_M_S => return,
            Phase::Follow
                if low
                    && descending
                    && matches!(state, FlightState::Flying | FlightState::TakingOff) =>
            {
                if self.command(Command::Land).is_ok() {
                    self.phase = Phase::Landing;
                }
                return;
            }
            _ => {}
        }
        // Climbing again out of our landing, or following.
        self.phase = Phase::Follow;
        let acceleration = units::setpoint_acceleration_m_s2(sp);
        let _ = self.command(Command::Setpoint(FwSetpoint {
            position_m: position,
            velocity_m_s: velocity,
            acceleration_m_s2: acceleration,
            yaw,
        }));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::abi::{Axis3f, PoseMeasurement, Quaternion};

    fn at_rest() -> SensorData {
        SensorData {
            acc: Axis3f {
                x: 0.0,
                y: 0.0,
                z: 1.0,
            },
            ..SensorData::default()
        }
    }

    fn hover_setpoint(z: f32, vz: f32) -> Setpoint {
        let mut sp = Setpoint::default();
        (sp.mode.x, sp.mode.y, sp.mode.z, sp.mode.yaw) = (MODE_ABS, MODE_ABS, MODE_ABS, MODE_ABS);
        sp.position.z = z;
        sp.velocity.z = vz;
        sp
    }

    /// Runs `steps` 1 kHz steps with a pose at the origin every 4 ms.
    fn run(app: &mut App, sp: &Setpoint, from: u32, steps: u32) -> (Control, u32) {
        let mut state = State::default();
        let mut out = Control::default();
        for step in from..from + steps {
            let pose = step.is_multiple_of(4).then(|| {
                Measurement::pose(&PoseMeasurement {
                    pos: [0.0, 0.0, 0.0],
                    quat: Quaternion {
                        w: 1.0,
                        ..Quaternion::default()
                    },
                    ..PoseMeasurement::default()
                })
            });
            let mut pose = pose.into_iter();
            app.estimator_step(&mut state, step, || pose.next());
            out = app.controller_step(sp, &at_rest(), &state, step);
        }
        (out, from + steps)
    }

    #[test]
    fn a_position_setpoint_spins_the_motors_and_the_null_setpoint_stops_them() {
        let mut app = App::new(0.12);
        let (out, step) = run(&mut app, &Setpoint::default(), 1, 100);
        assert_eq!(out.floats(), [0.0; 4]);
        assert_eq!(app.firmware().state(), FlightState::Idle);
        let (out, step) = run(&mut app, &hover_setpoint(0.5, 0.3), step, 100);
        assert_eq!(out.control_mode, crate::abi::CONTROL_MODE_FORCE);
        assert!(out.floats().iter().all(|&f| f > 0.1 && f <= 1.0), "{out:?}");
        assert_eq!(app.firmware().state(), FlightState::Flying);
        assert_eq!(app.report().state, FlightState::TakingOff as u8, "climbing");
        let (out, _) = run(&mut app, &Setpoint::default(), step, 20);
        assert_eq!(out.floats(), [0.0; 4]);
        assert_eq!(app.firmware().state(), FlightState::Idle);
        // The commander's stop is not reported as our emergency stop.
        assert_ne!(app.report().last_event, EventKind::EmergencyStop.code());
    }

    #[test]
    fn a_low_descending_setpoint_starts_our_landing() {
        let mut app = App::new(0.12);
        let (_, step) = run(&mut app, &hover_setpoint(0.5, 0.0), 1, 200);
        assert_eq!(app.firmware().state(), FlightState::Flying);
        let (_, step) = run(&mut app, &hover_setpoint(0.3, -0.3), step, 20);
        assert_eq!(app.firmware().state(), FlightState::Flying, "not low yet");
        let (_, _) = run(&mut app, &hover_setpoint(0.1, -0.3), step, 20);
        assert_eq!(app.firmware().state(), FlightState::Landing);
    }

    #[test]
    fn altitude_hold_setpoints_are_refused_and_counted() {
        let mut app = App::new(0.12);
        let mut sp = Setpoint::default();
        sp.mode.z = MODE_VELOCITY;
        sp.mode.roll = MODE_ABS;
        sp.mode.pitch = MODE_ABS;
        run(&mut app, &sp, 1, 100);
        assert_eq!(app.firmware().state(), FlightState::Idle);
        assert!(app.report().refused >= 9, "{:?}", app.report());
    }
}
