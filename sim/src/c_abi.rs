//! A simulated drone flown through the C ABI of the stock Crazyflie firmware's app layer
//! (`docs/crazyflie-app.md`, "The host side"): the app crate (`swarmdeck-crazyflie-app`, built
//! as an rlib) is called exactly as the stock stabilizer loop calls an out-of-tree estimator and
//! controller, with what the stock firmware around them would do written here from its
//! documented behaviour, independently of the app's own conversions:
//!
//! - the loop at 1 kHz, two steps per 500 Hz simulator tick, `stabilizerStep` counting from 1:
//!   `estimatorOutOfTree`, the high-level commander at 100 Hz, the commander's priorities,
//!   `controllerOutOfTree`, then the power distribution;
//! - `sensorData_t` in the stock units (gyro [deg/s], accelerometer [g]);
//! - poses handed to the estimator queue as the localization service does (`estimatorEnqueue`);
//! - the commander: streamed setpoints (full-state, position) at the CRTP priority, which stop
//!   the high-level planner; notify-setpoint-stop relaxes the priority (the stopped planner then
//!   gives the null setpoint); high-level take-off, land and go-to as rest-to-rest 7th-order
//!   polynomials over their duration, a land ending in the null setpoint; a stream silent for
//!   2 s gives the null setpoint (the stock watchdog's shutdown; its 0.5 s level-out is not
//!   modelled); the supervisor's emergency stop locks on the null setpoint;
//! - `controlModeForce` through the stock battery compensation (the 2.1+ propellers' thrust
//!   polynomial in motor voltage, the supply voltage low-passed with 0.01 per step from 4.2 V)
//!   and the cap into PWM.
//!
//! The stock ABI has one app per process: one [`CAbiFlightComputer`] at a time
//! ([`CAbiFlightComputer::new`] refuses a second).

use std::sync::atomic::{AtomicBool, Ordering};

use swarmdeck_crazyflie_app::abi::{
    Axis3f, CONTROL_MODE_FORCE, CONTROL_MODE_FORCE_TORQUE, Control, MODE_ABS, MODE_VELOCITY,
    Measurement, PoseMeasurement, Quaternion, SensorData, Setpoint, State,
};
use swarmdeck_crazyflie_app::ffi;
use swarmdeck_firmware::{Command, Event, FlightState, MotorOutput, TickInput, Vec3, YawSetpoint};
use swarmdeck_protocol::Uplink;
use swarmdeck_protocol::commander::MetaCommand;
use swarmdeck_protocol::commander::Setpoint as WireSetpoint;
use swarmdeck_protocol::decompress_quat;
use swarmdeck_protocol::high_level::HighLevel;
use swarmdeck_protocol::supervisor::SupervisorCommand;

use crate::flight_computer::FlightComputer;
use crate::{ConfigError, World};

/// The stock firmware's g [m/s²].
const STOCK_G: f32 = 9.81;
/// Stock `THRUST_MAX` per motor [N] (Crazyflie 2.1, 2.1+ propellers, battery compensated).
const THRUST_MAX_N: f32 = 0.12;
/// Stock `THRUST_MIN` per motor [N] (same platform).
const THRUST_MIN_N: f32 = 0.012_817_579;
/// Stock thrust polynomial in motor voltage, `F = c0 + c1 v + c2 v² + c3 v³` [N] (2.1+ props).
const VMOTOR2THRUST: [f32; 4] = [-0.024_765_38, 0.065_237_94, -0.026_792_505, 0.006_776_789];
/// Stock `ARM_LENGTH` [m] and `THRUST2TORQUE` [m] (force-torque mode only).
const ARM_LENGTH_M: f32 = 0.046;
const THRUST2TORQUE_M: f32 = 0.006_992_895;
/// Stock commander watchdog shutdown [s].
const STREAM_SHUTDOWN_S: f64 = 2.0;

static CLAIMED: AtomicBool = AtomicBool::new(false);

/// A deliberate mistake in this harness's stock-side conversions, to show that the scenario
/// comparison catches one (`sim/tests/c_abi.rs`); [`UnitMistake::None`] in normal use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum UnitMistake {
    /// The stock units, as the stock firmware passes them.
    #[default]
    None,
    /// The gyro handed over in [rad/s] instead of [deg/s].
    GyroRadPerSecond,
    /// The accelerometer handed over in [m/s²] instead of [g].
    AccelMetresPerSecondSquared,
}

/// A rest-to-rest trajectory of the stock planner: position and yaw along the 7th-order
/// polynomial with zero velocity, acceleration and jerk at both ends.
#[derive(Clone, Copy, Debug)]
struct Trajectory {
    from_m: Vec3,
    to_m: Vec3,
    from_yaw_rad: f32,
    to_yaw_rad: f32,
    t0_s: f64,
    duration_s: f64,
}

impl Trajectory {
    /// `(position, velocity, acceleration, yaw)` at time `t` (held at the end).
    fn eval(&self, t: f64) -> (Vec3, Vec3, Vec3, f32) {
        let d = self.duration_s.max(1e-3);
        let s = ((t - self.t0_s) / d).clamp(0.0, 1.0);
        let p = s * s * s * s * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s)));
        let v = s * s * s * (140.0 + s * (-420.0 + s * (420.0 - 140.0 * s))) / d;
        let a = s * s * (420.0 + s * (-1680.0 + s * (2100.0 - 840.0 * s))) / (d * d);
        let delta = self.to_m - self.from_m;
        let mut dyaw = self.to_yaw_rad - self.from_yaw_rad;
        dyaw = (dyaw + core::f32::consts::PI).rem_euclid(2.0 * core::f32::consts::PI)
            - core::f32::consts::PI;
        (
            self.from_m + delta * p as f32,
            delta * v as f32,
            delta * a as f32,
            self.from_yaw_rad + dyaw * p as f32,
        )
    }

    fn finished(&self, t: f64) -> bool {
        t >= self.t0_s + self.duration_s
    }
}

/// The stock high-level planner's states.
#[derive(Clone, Copy, Debug)]
enum Planner {
    Disabled,
    Stopped,
    Flying(Trajectory),
    Landing(Trajectory),
}

/// The stock commander as the loop sees it.
#[derive(Debug)]
struct StockCommander {
    planner: Planner,
    /// The planner's start state when it is not flying (the estimate it was last told).
    hl_pos_m: Vec3,
    hl_yaw_rad: f32,
    /// The current setpoint and its priority (0 disable, 1 high level, 2 CRTP).
    setpoint: Setpoint,
    priority: u8,
    stream_at_s: f64,
    locked: bool,
}

fn abs_mode() -> swarmdeck_crazyflie_app::abi::SetpointMode {
    swarmdeck_crazyflie_app::abi::SetpointMode {
        x: MODE_ABS,
        y: MODE_ABS,
        z: MODE_ABS,
        ..Default::default()
    }
}

impl StockCommander {
    fn new() -> Self {
        Self {
            planner: Planner::Disabled,
            hl_pos_m: Vec3::ZERO,
            hl_yaw_rad: 0.0,
            setpoint: Setpoint::default(),
            priority: 0,
            stream_at_s: 0.0,
            locked: false,
        }
    }

    fn tell_state(&mut self, state: &State) {
        self.hl_pos_m = Vec3::new(state.position.x, state.position.y, state.position.z);
        self.hl_yaw_rad = state.attitude.yaw.to_radians();
    }

    /// A setpoint at `priority`, taken if not lower than the current one.
    fn set(&mut self, sp: Setpoint, priority: u8, t: f64) {
        if priority >= self.priority {
            self.setpoint = sp;
            self.priority = priority;
            if priority > 1 {
                self.stream_at_s = t;
                // A streamed setpoint stops the planner.
                self.planner = Planner::Stopped;
            }
        }
    }

    fn stream(&mut self, sp: Setpoint, t: f64) {
        self.set(sp, 2, t);
    }

    /// Where a new high-level move starts: the planner's current goal when flying, else the
    /// state it was last told.
    fn start(&self, t: f64) -> (Vec3, f32) {
        match self.planner {
            Planner::Flying(tr) | Planner::Landing(tr) => {
                let (p, _, _, y) = tr.eval(t);
                (p, y)
            }
            _ => (self.hl_pos_m, self.hl_yaw_rad),
        }
    }

    fn takeoff(&mut self, height_m: f32, yaw_rad: Option<f32>, duration_s: f32, t: f64) {
        let (from, yaw) = (self.hl_pos_m, self.hl_yaw_rad);
        let to = Vec3::new(from.x, from.y, height_m);
        self.planner = Planner::Flying(Trajectory {
            from_m: from,
            to_m: to,
            from_yaw_rad: yaw,
            to_yaw_rad: yaw_rad.unwrap_or(yaw),
            t0_s: t,
            duration_s: f64::from(duration_s),
        });
    }

    fn land(&mut self, height_m: f32, yaw_rad: Option<f32>, duration_s: f32, t: f64) {
        let (from, yaw) = self.start(t);
        self.planner = Planner::Landing(Trajectory {
            from_m: from,
            to_m: Vec3::new(from.x, from.y, height_m),
            from_yaw_rad: yaw,
            to_yaw_rad: yaw_rad.unwrap_or(yaw),
            t0_s: t,
            duration_s: f64::from(duration_s),
        });
    }

    fn go_to(&mut self, to_m: Vec3, yaw_rad: f32, relative: bool, duration_s: f32, t: f64) {
        if matches!(self.planner, Planner::Disabled | Planner::Stopped) {
            return; // the stock go-to needs a flying planner
        }
        let (from, yaw) = self.start(t);
        let (to, to_yaw) = if relative {
            (from + to_m, yaw + yaw_rad)
        } else {
            (to_m, yaw_rad)
        };
        self.planner = Planner::Flying(Trajectory {
            from_m: from,
            to_m: to,
            from_yaw_rad: yaw,
            to_yaw_rad: to_yaw,
            t0_s: t,
            duration_s: f64::from(duration_s),
        });
    }

    fn relax(&mut self, state: &State) {
        self.tell_state(state);
        self.priority = 0;
    }

    /// The high-level commander's 100 Hz turn.
    fn high_level_step(&mut self, state: &State, t: f64) {
        let ev = match self.planner {
            Planner::Disabled => None,
            Planner::Stopped => {
                self.tell_state(state);
                self.set(Setpoint::default(), 1, t);
                return;
            }
            Planner::Flying(tr) => Some(tr.eval(t)),
            Planner::Landing(tr) => {
                if tr.finished(t) {
                    self.planner = Planner::Stopped;
                }
                Some(tr.eval(t))
            }
        };
        let Some((p, v, a, yaw)) = ev else {
            self.tell_state(state);
            return;
        };
        let mut sp = pva_setpoint(
            swarmdeck_crazyflie_app::abi::SetpointMode {
                yaw: MODE_ABS,
                ..abs_mode()
            },
            p,
            v,
            a,
        );
        sp.attitude.yaw = yaw.to_degrees();
        self.set(sp, 1, t);
    }

    /// `commanderGetSetpoint`, with the watchdog's shutdown and the supervisor's lock.
    fn get(&mut self, t: f64) -> Setpoint {
        if self.locked {
            return Setpoint::default();
        }
        if self.priority > 1 && t - self.stream_at_s > STREAM_SHUTDOWN_S {
            self.setpoint = Setpoint::default();
            self.priority = 0;
        }
        self.setpoint
    }
}

/// A setpoint of `mode` with position [m], velocity [m/s] and acceleration [m/s²] (world).
fn pva_setpoint(
    mode: swarmdeck_crazyflie_app::abi::SetpointMode,
    p: Vec3,
    v: Vec3,
    a: Vec3,
) -> Setpoint {
    let mut sp = Setpoint {
        mode,
        ..Setpoint::default()
    };
    (sp.position.x, sp.position.y, sp.position.z) = (p.x, p.y, p.z);
    (sp.velocity.x, sp.velocity.y, sp.velocity.z) = (v.x, v.y, v.z);
    (sp.acceleration.x, sp.acceleration.y, sp.acceleration.z) = (a.x, a.y, a.z);
    sp
}

/// A full-state setpoint as the stock generic-setpoint decoder makes it (in SI already: the
/// wire's mm, mm/s, mm/s² and mrad/s are undone by the protocol crate).
fn full_state_setpoint(p: Vec3, v: Vec3, a: Vec3, q_xyzw: [f32; 4], rate_rad_s: Vec3) -> Setpoint {
    let mut sp = pva_setpoint(
        swarmdeck_crazyflie_app::abi::SetpointMode {
            quat: MODE_ABS,
            ..abs_mode()
        },
        p,
        v,
        a,
    );
    sp.attitude_quaternion = Quaternion {
        x: q_xyzw[0],
        y: q_xyzw[1],
        z: q_xyzw[2],
        w: q_xyzw[3],
    };
    sp.attitude_rate.roll = rate_rad_s.x.to_degrees();
    sp.attitude_rate.pitch = rate_rad_s.y.to_degrees();
    sp.attitude_rate.yaw = rate_rad_s.z.to_degrees();
    sp
}

/// The drone flown through the C ABI.
#[derive(Debug)]
pub struct CAbiFlightComputer {
    step: u32,
    setpoint: Setpoint,
    sensors: SensorData,
    state: State,
    control: Control,
    commander: StockCommander,
    supply_v: f32,
    mistake: UnitMistake,
    battery_v: f32,
}

impl CAbiFlightComputer {
    /// A fresh stock firmware around a fresh app (`controllerOutOfTreeInit`,
    /// `estimatorOutOfTreeInit`); `None` if another one is alive in this process.
    pub fn new(mistake: UnitMistake) -> Option<Self> {
        if CLAIMED.swap(true, Ordering::AcqRel) {
            return None;
        }
        ffi::host::reset();
        ffi::estimatorOutOfTreeInit();
        ffi::controllerOutOfTreeInit();
        let ok = ffi::controllerOutOfTreeTest() && ffi::estimatorOutOfTreeTest();
        let fc = Self {
            step: 1,
            setpoint: Setpoint::default(),
            sensors: SensorData::default(),
            state: State::default(),
            control: Control::default(),
            commander: StockCommander::new(),
            supply_v: 4.2,
            mistake,
            battery_v: 3.9,
        };
        ok.then_some(fc)
    }

    /// Attaches a C-ABI flight computer (with `mistake` in its glue, [`UnitMistake::None`]
    /// for the real one) to drone 0 of `world`: the hook of
    /// [`crate::scenario::run_with`]. The stock ABI has one app per process, so only drone 0
    /// flies through it; the others keep their own firmware. Refused while another one is
    /// alive in this process.
    pub fn attach(world: &mut World, mistake: UnitMistake) -> Result<(), ConfigError> {
        let fc = Self::new(mistake).ok_or(ConfigError::FlightComputerBusy(
            "a C-ABI flight computer is already alive in this process (one app per process)",
        ))?;
        world.set_flight_computer(0, Some(Box::new(fc)))?;
        Ok(())
    }

    /// The app's `swarmdeck` log group as a ground station would read it: 18 floats (`fex`
    /// …), 4 counters, state and last event.
    /// The values stay after the flight computer is dropped (they are the app's statics).
    pub fn log() -> ([f32; 18], [u16; 4], [u8; 2]) {
        ffi::log_snapshot()
    }

    fn t(&self) -> f64 {
        f64::from(self.step) / 1000.0
    }

    fn sensors_from(&self, input: &TickInput) -> SensorData {
        let g = input.imu.gyro_rad_s;
        let a = input.imu.accel_m_s2;
        let gyro = match self.mistake {
            UnitMistake::GyroRadPerSecond => Axis3f {
                x: g.x,
                y: g.y,
                z: g.z,
            },
            _ => Axis3f {
                x: g.x.to_degrees(),
                y: g.y.to_degrees(),
                z: g.z.to_degrees(),
            },
        };
        let acc = match self.mistake {
            UnitMistake::AccelMetresPerSecondSquared => Axis3f {
                x: a.x,
                y: a.y,
                z: a.z,
            },
            _ => Axis3f {
                x: a.x / STOCK_G,
                y: a.y / STOCK_G,
                z: a.z / STOCK_G,
            },
        };
        SensorData {
            acc,
            gyro,
            interrupt_timestamp: u64::from(self.step) * 1000,
            ..SensorData::default()
        }
    }

    /// The stock power distribution, battery compensation and cap.
    fn motor_pwm(&mut self) -> [u16; 4] {
        self.supply_v += 0.01 * (self.battery_v - self.supply_v);
        let f = self.control.floats();
        let uncapped: [f32; 4] = match self.control.control_mode {
            CONTROL_MODE_FORCE => f.map(|x| x.clamp(0.0, 1.0) * 65535.0),
            CONTROL_MODE_FORCE_TORQUE => {
                let arm = core::f32::consts::FRAC_1_SQRT_2 * ARM_LENGTH_M;
                let (t, r, p, y) = (
                    0.25 * f[0],
                    0.25 / arm * f[1],
                    0.25 / arm * f[2],
                    0.25 * f[3] / THRUST2TORQUE_M,
                );
                [t - r - p - y, t - r + p + y, t + r + p - y, t + r - p + y]
                    .map(|m| m.max(0.0) / THRUST_MAX_N * 65535.0)
            }
            _ => [0.0; 4], // legacy mode: not ours
        };
        let [c0, c1, c2, c3] = VMOTOR2THRUST;
        let compensated = uncapped.map(|u| {
            if self.supply_v < 2.0 {
                return 0.0;
            }
            let thrust = u / 65535.0 * THRUST_MAX_N;
            if thrust < THRUST_MIN_N {
                return 0.0;
            }
            // Invert the cubic for the motor voltage (it is increasing over the range).
            let (mut lo, mut hi) = (0.0f32, 6.0f32);
            for _ in 0..40 {
                let v = 0.5 * (lo + hi);
                if c0 + v * (c1 + v * (c2 + v * c3)) < thrust {
                    lo = v;
                } else {
                    hi = v;
                }
            }
            65535.0 * 0.5 * (lo + hi) / self.supply_v
        });
        let highest = compensated.iter().fold(0.0f32, |m, &x| m.max(x));
        let reduction = (highest - 65535.0).max(0.0);
        compensated.map(|x| (x - reduction).clamp(0.0, 65535.0) as u16)
    }
}

impl Drop for CAbiFlightComputer {
    fn drop(&mut self) {
        CLAIMED.store(false, Ordering::Release);
    }
}

impl FlightComputer for CAbiFlightComputer {
    fn command(&mut self, command: &Command) {
        let t = self.t();
        let c = &mut self.commander;
        match *command {
            Command::Takeoff { height_m } => {
                let z = c.hl_pos_m.z;
                c.takeoff(z + height_m, None, 2.0, t);
            }
            Command::Land => c.land(0.0, None, 2.0, t),
            Command::GoTo {
                position_m,
                yaw_rad,
            } => c.go_to(position_m, yaw_rad, false, 2.0, t),
            Command::Setpoint(sp) => {
                let yaw = match sp.yaw {
                    YawSetpoint::Angle(a) => a,
                    YawSetpoint::Rate(_) => 0.0,
                };
                let (s, co) = (0.5 * yaw).sin_cos();
                c.stream(
                    full_state_setpoint(
                        sp.position_m,
                        sp.velocity_m_s,
                        sp.acceleration_m_s2,
                        [0.0, 0.0, s, co],
                        Vec3::ZERO,
                    ),
                    t,
                );
            }
            Command::StopStreaming => c.relax(&self.state),
            Command::Manual(m) => {
                let mut sp = Setpoint::default();
                sp.mode.roll = MODE_ABS;
                sp.mode.pitch = MODE_ABS;
                sp.mode.yaw = MODE_VELOCITY;
                sp.attitude.roll = m.roll_deg;
                sp.attitude.pitch = -m.pitch_deg;
                sp.attitude_rate.yaw = m.yaw_rate_deg_s;
                sp.thrust = f32::from(m.thrust);
                c.stream(sp, t);
            }
            Command::EmergencyStop => c.locked = true,
            Command::Reset => c.locked = false,
        }
    }

    fn crtp_receive(&mut self, bytes: &[u8]) {
        let Ok(packet) = Uplink::decode_bytes(bytes) else {
            return;
        };
        let t = self.t();
        let c = &mut self.commander;
        match packet {
            Uplink::HighLevel(h) => match h {
                HighLevel::Takeoff(tl) => c.takeoff(
                    tl.height_m,
                    (!tl.use_current_yaw).then_some(tl.yaw_rad),
                    tl.duration_s,
                    t,
                ),
                HighLevel::Land(tl) => c.land(
                    tl.height_m,
                    (!tl.use_current_yaw).then_some(tl.yaw_rad),
                    tl.duration_s,
                    t,
                ),
                HighLevel::GoTo(g) | HighLevel::GoToV1(g) => c.go_to(
                    Vec3::from_array(g.pos_m),
                    g.yaw_rad,
                    g.relative,
                    g.duration_s,
                    t,
                ),
                HighLevel::Stop { .. } => c.planner = Planner::Stopped,
                _ => {}
            },
            Uplink::Setpoint(WireSetpoint::FullState(fs)) => {
                let mm = |v: [i16; 3]| {
                    Vec3::new(f32::from(v[0]), f32::from(v[1]), f32::from(v[2])) * 1e-3
                };
                c.stream(
                    full_state_setpoint(
                        mm(fs.pos_mm),
                        mm(fs.vel_mm_s),
                        mm(fs.acc_mm_s2),
                        decompress_quat(fs.quat),
                        mm(fs.rate_mrad_s),
                    ),
                    t,
                );
            }
            Uplink::Setpoint(WireSetpoint::Position(p)) => {
                let mut sp = Setpoint {
                    mode: swarmdeck_crazyflie_app::abi::SetpointMode {
                        yaw: MODE_ABS,
                        ..abs_mode()
                    },
                    ..Setpoint::default()
                };
                (sp.position.x, sp.position.y, sp.position.z) =
                    (p.pos_m[0], p.pos_m[1], p.pos_m[2]);
                sp.attitude.yaw = p.yaw_deg;
                c.stream(sp, t);
            }
            Uplink::Setpoint(WireSetpoint::Stop) => c.stream(Setpoint::default(), t),
            Uplink::Meta(MetaCommand::NotifySetpointsStop { .. }) => c.relax(&self.state),
            Uplink::Supervisor(SupervisorCommand::EmergencyStop) => c.locked = true,
            Uplink::Supervisor(SupervisorCommand::Recover) => c.locked = false,
            _ => {}
        }
    }

    /// The app's `swarmdeck.state`.
    fn flight_state(&self) -> Option<FlightState> {
        Some(match ffi::log_snapshot().2[0] {
            1 => FlightState::TakingOff,
            2 => FlightState::Flying,
            3 => FlightState::Landing,
            4 => FlightState::Landed,
            5 => FlightState::CollisionReaction,
            6 => FlightState::FailsafeDescent,
            7 => FlightState::EmergencyStop,
            _ => FlightState::Idle,
        })
    }

    fn reports_events(&self) -> bool {
        true
    }

    fn pop_event(&mut self) -> Option<Event> {
        ffi::host::take_event().map(|kind| Event {
            // The app's firmware ticks at 500 Hz on every other 1 kHz step.
            tick: self.step / 2,
            kind,
        })
    }

    fn tick(&mut self, input: &TickInput, _reference: &MotorOutput) -> MotorOutput {
        self.battery_v = input.power.battery_v;
        self.sensors = self.sensors_from(input);
        if let Some(p) = input.pose {
            let q = p.mocap_from_marker;
            ffi::host::estimator_enqueue(Measurement::pose(&PoseMeasurement {
                pos: p.position_m.to_array(),
                quat: Quaternion {
                    x: q.x,
                    y: q.y,
                    z: q.z,
                    w: q.w,
                },
                std_dev_pos: 0.01,
                std_dev_quat: 4.5e-3,
            }));
        }
        let mut pwm = [0u16; 4];
        for _ in 0..2 {
            let t = self.t();
            ffi::estimatorOutOfTree(Some(&mut self.state), self.step);
            if self.step.is_multiple_of(10) {
                self.commander.high_level_step(&self.state, t);
            }
            self.setpoint = self.commander.get(t);
            ffi::controllerOutOfTree(
                Some(&mut self.control),
                Some(&self.setpoint),
                Some(&self.sensors),
                Some(&self.state),
                self.step,
            );
            if ffi::host::take_stop_request() {
                self.commander.planner = Planner::Stopped;
            }
            pwm = self.motor_pwm();
            self.step = self.step.wrapping_add(1);
        }
        MotorOutput { pwm }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_planner_polynomial_starts_and_ends_at_rest() {
        let tr = Trajectory {
            from_m: Vec3::ZERO,
            to_m: Vec3::new(0.0, 0.0, 1.0),
            from_yaw_rad: 0.0,
            to_yaw_rad: 1.0,
            t0_s: 10.0,
            duration_s: 2.0,
        };
        let (p0, v0, a0, y0) = tr.eval(10.0);
        let (p1, v1, a1, y1) = tr.eval(12.0);
        let (pm, vm, _, _) = tr.eval(11.0);
        assert_eq!((p0, v0, a0, y0), (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, 0.0));
        assert!((p1.z - 1.0).abs() < 1e-6 && v1.norm() < 1e-6 && a1.norm() < 1e-5);
        assert!((y1 - 1.0).abs() < 1e-6);
        // Symmetric: half way at half time, at the peak speed 35/16 · distance / duration.
        assert!((pm.z - 0.5).abs() < 1e-6);
        assert!((vm.z - 35.0 / 32.0).abs() < 1e-5, "{vm:?}");
        assert!(!tr.finished(11.9) && tr.finished(12.0));
    }

    #[test]
    fn the_power_distribution_inverts_the_stock_thrust_polynomial() {
        let mut fc = CAbiFlightComputer {
            step: 1,
            setpoint: Setpoint::default(),
            sensors: SensorData::default(),
            state: State::default(),
            control: Control::force([0.0, 0.5, 1.0, 0.05]),
            commander: StockCommander::new(),
            supply_v: 3.8,
            mistake: UnitMistake::None,
            battery_v: 3.8,
        };
        let pwm = fc.motor_pwm();
        assert_eq!(pwm[0], 0, "no force, no PWM");
        assert_eq!(pwm[3], 0, "below THRUST_MIN: off");
        let [c0, c1, c2, c3] = VMOTOR2THRUST;
        for (i, want) in [(1, 0.5 * THRUST_MAX_N), (2, THRUST_MAX_N)] {
            let v = f32::from(pwm[i]) / 65535.0 * 3.8;
            let thrust = c0 + v * (c1 + v * (c2 + v * c3));
            assert!(
                (thrust - want).abs() < 2e-4,
                "motor {i}: {thrust} N for {want} N"
            );
        }
    }
}
