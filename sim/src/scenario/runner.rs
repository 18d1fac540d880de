//! The scenario scripts and their scoring.
//!
//! Every drone flies the same script from its own spot on a grid 2 m apart. Errors are scored
//! in the mocap frame (what the position controller sees and what the paper plotted), at
//! 100 Hz, over each scenario's scored window, against the firmware's filtered desired
//! position `p_d` and against the raw commanded setpoint.

use super::radio_path::RadioPath;
use super::report::{ScenarioEvent, ScenarioReport, TraceSample};
use super::score::{self, Cause, CrashSample, ScoredEvent, ScoredKind, ScorerInput};
use super::stick::{StickIntegrator, Sticks, smooth_sticks};
use super::{CommandPath, ScenarioConfig, ScenarioName};
use crate::config::{BoxObstacle, ConfigError, DroneSpawn, WorldConfig};
use crate::world::{MocapLink, Push, World};
use std::time::Instant;
use swarmdeck_firmware::math::{Quat, Vec3};
use swarmdeck_firmware::{Command, EventKind, FlightState, Setpoint, YawSetpoint};
use swarmdeck_protocol::Uplink;
use swarmdeck_protocol::commander::{FullState, MetaCommand, Setpoint as WireSetpoint};
use swarmdeck_protocol::high_level::{GoTo, HighLevel, TakeoffLand};
use swarmdeck_protocol::supervisor::SupervisorCommand;

/// Grid spacing between drones [m].
const SPACING_M: f32 = 2.0;
/// Sampling rate of scores and traces [Hz].
const SAMPLE_HZ: u32 = 100;
/// Streamed setpoints are sent at this rate [Hz].
const STREAM_HZ: u32 = 50;
/// Hover and step height [m].
const HOVER_HEIGHT_M: f32 = 0.6;
/// Longest wait for a take-off to complete [s].
const TAKEOFF_TIMEOUT_S: f64 = 8.0;
/// Longest wait for a landing after the land command [s].
const LAND_TIMEOUT_S: f64 = 12.0;

/// Runs one scenario to the end and scores it. A configuration the simulator refuses (a
/// physics rate that is not a multiple of 500 Hz, a tilt out of range, no drones…) is an error,
/// and nothing runs.
pub fn run(name: ScenarioName, config: &ScenarioConfig) -> Result<ScenarioReport, ConfigError> {
    run_with(name, config, &mut |_| {})
}

/// [`run`], with `attach` called on the world once it is built and before the first step: the
/// place to attach a second flight computer to its drones ([`World::set_flight_computer`]:
/// the processor-in-the-loop guest, `docs/pil.md`, or the app through the C ABI,
/// [`crate::c_abi::CAbiFlightComputer::attach`]). The script, the scoring and the
/// report are those of [`run`]; the drones fly whatever their flight computers answer.
pub fn run_with(
    name: ScenarioName,
    config: &ScenarioConfig,
    attach: &mut dyn FnMut(&mut World),
) -> Result<ScenarioReport, ConfigError> {
    let started = Instant::now();
    let mut run = Run::new(name, config)?;
    attach(&mut run.world);
    match name {
        ScenarioName::Hover => hover(&mut run),
        ScenarioName::Step => step(&mut run),
        ScenarioName::Manual => manual(&mut run),
        ScenarioName::Landing => landing(&mut run),
        ScenarioName::Collision => collision(&mut run),
        ScenarioName::CollisionHard => collision_hard(&mut run),
        ScenarioName::Swarm => swarm(&mut run),
    }
    let mut report = run.finish(name, config);
    report.wall_s = started.elapsed().as_secs_f64();
    Ok(report)
}

/// Per-drone accumulators of squared errors.
#[derive(Clone, Copy, Debug, Default)]
struct Score {
    sum_axis: [f64; 3],
    sum_sq_axis: [f64; 3],
    sum_sq_raw: f64,
    count: u64,
    max_tilt_rad: f64,
}

/// Minimum separation between drone centres is tracked for runs of at most this many drones
/// (it is quadratic in the count).
const SEPARATION_MAX_DRONES: usize = 32;

struct Run {
    world: World,
    /// Tilt of the mocap frame the run flies with [deg].
    mocap_tilt_deg: f32,
    homes: Vec<Vec3>,
    mocap_from_world: Quat,
    scores: Vec<Score>,
    scoring: bool,
    window: [f64; 2],
    trace: Vec<TraceSample>,
    events: Vec<ScenarioEvent>,
    raw_events: Vec<(f64, usize, EventKind)>,
    steps_per_sample: u64,
    samples_per_stream: u32,
    sample_index: u64,
    report: ScenarioReport,
    /// The uplink of commands (`None`: handed to the firmware directly).
    radio: Option<RadioPath>,
    /// Pushes and contacts, for the false-detection matching.
    causes: Vec<Cause>,
    /// Start of each drone's current contact run (floor, box or drone) [s].
    contact_since: Vec<Option<f64>>,
    /// Land commands `(t [s], drone)`.
    land_commands: Vec<(f64, usize)>,
    /// First crash `(t [s], drone, reason)`.
    crash: Option<(f64, usize, String)>,
    /// Largest tilt the streamed setpoints need over the scored window [deg].
    required_tilt_deg: Option<f64>,
    /// Smallest distance between drone centres over the scored window [m].
    min_separation_m: Option<f64>,
    /// The state every drone should be in while scored (`None`: not checked).
    expected: Option<FlightState>,
}

/// The CRTP packets a ground station sends for `command` (as the server's `encode_action`):
/// take-off is arm then a high-level take-off, land the high-level land, go-to the high-level
/// go-to, a setpoint a full-state setpoint (heading as a yaw quaternion), stop-streaming the
/// notify-setpoint-stop. `None`: no packet form here (sent directly).
fn encode_command(command: &Command) -> Option<Vec<Vec<u8>>> {
    let hl = |height_m: f32| TakeoffLand {
        group_mask: 0,
        height_m,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s: 2.0,
    };
    let packets = match *command {
        Command::Takeoff { height_m } => vec![
            Uplink::Supervisor(SupervisorCommand::Arm(true)),
            Uplink::HighLevel(HighLevel::Takeoff(hl(height_m))),
        ],
        Command::Land => vec![Uplink::HighLevel(HighLevel::Land(hl(0.0)))],
        Command::GoTo {
            position_m,
            yaw_rad,
        } => vec![Uplink::HighLevel(HighLevel::GoTo(GoTo {
            group_mask: 0,
            relative: false,
            linear: false,
            pos_m: position_m.to_array(),
            yaw_rad,
            duration_s: 2.0,
        }))],
        Command::StopStreaming => vec![Uplink::Meta(MetaCommand::NotifySetpointsStop {
            remain_valid_ms: 0,
        })],
        Command::Setpoint(p) => {
            let YawSetpoint::Angle(yaw) = p.yaw else {
                return None;
            };
            let half = yaw * 0.5;
            let quat = [0.0, 0.0, half.sin(), half.cos()];
            let fs = FullState::from_si(
                p.position_m.to_array(),
                p.velocity_m_s.to_array(),
                p.acceleration_m_s2.to_array(),
                quat,
                [0.0; 3],
            );
            vec![Uplink::Setpoint(WireSetpoint::FullState(fs))]
        }
        _ => return None,
    };
    Some(
        packets
            .iter()
            .map(|u| {
                let (bytes, len) = u.encode().to_bytes();
                bytes.get(..len).unwrap_or_default().to_vec()
            })
            .collect(),
    )
}

impl Run {
    fn new(name: ScenarioName, config: &ScenarioConfig) -> Result<Self, ConfigError> {
        if config.drones == 0 || config.drones > 10_000 {
            return Err(ConfigError::Value {
                field: "scenario.drones",
                value: config.drones as f64,
            });
        }
        let n = config.drones;
        let side = (n as f32).sqrt().ceil() as usize;
        let homes: Vec<Vec3> = if name == ScenarioName::Swarm {
            swarm_homes()
        } else {
            (0..n)
                .map(|i| {
                    Vec3::new(
                        (i % side) as f32 * SPACING_M,
                        (i / side) as f32 * SPACING_M,
                        0.0,
                    )
                })
                .collect()
        };
        let n = homes.len();
        let mut wc = WorldConfig {
            seed: config.seed,
            physics_hz: config.physics_hz,
            ..config.world.clone()
        };
        if config.mocap_tilt_deg != 0.0 {
            wc.mocap.tilt_deg = config.mocap_tilt_deg;
        }
        let params = config.params.unwrap_or_else(|| config.controller.params());
        let spawns: Vec<DroneSpawn> = homes
            .iter()
            .map(|h| {
                // The landing scenario starts beside its box.
                let start = if name == ScenarioName::Landing {
                    *h - Vec3::X
                } else {
                    *h
                };
                DroneSpawn::on_ground(start.x, start.y).with_params(params)
            })
            .collect();
        if name == ScenarioName::Landing {
            wc.boxes = homes
                .iter()
                .map(|h| BoxObstacle::on_floor(h.x, h.y, Vec3::new(0.6, 0.6, 0.5)))
                .collect();
        }
        let mocap_tilt_deg = wc.mocap.tilt_deg;
        let axis = wc.mocap.tilt_axis.try_normalize().unwrap_or(Vec3::X);
        let mocap_from_world = Quat::from_axis_angle(axis, wc.mocap.tilt_deg.to_radians());
        let physics_hz = wc.physics_hz;
        let radio = (config.command_path == CommandPath::Radio).then(|| {
            RadioPath::new(
                f64::from(wc.radio.latency_s),
                f64::from(wc.radio.loss),
                config.seed,
            )
        });
        let mut world = World::new(wc, &spawns)?;
        if radio.is_some() {
            world.set_mocap_link(MocapLink::Crtp);
        }
        let steps_per_sample = u64::from((physics_hz / SAMPLE_HZ).max(1));
        Ok(Self {
            world,
            mocap_tilt_deg,
            scores: vec![Score::default(); homes.len()],
            homes,
            mocap_from_world,
            scoring: false,
            window: [0.0, 0.0],
            trace: Vec::new(),
            events: Vec::new(),
            raw_events: Vec::new(),
            steps_per_sample,
            samples_per_stream: SAMPLE_HZ / STREAM_HZ,
            sample_index: 0,
            report: ScenarioReport::default(),
            radio,
            causes: Vec::new(),
            contact_since: vec![None; n],
            land_commands: Vec::new(),
            crash: None,
            required_tilt_deg: None,
            min_separation_m: None,
            expected: None,
        })
    }

    fn drones(&self) -> usize {
        self.homes.len()
    }

    fn t(&self) -> f64 {
        self.world.time_s()
    }

    /// Home of drone `i` in the mocap frame, at height `z` [m] above the floor.
    fn home_in_mocap(&self, i: usize, z: f32) -> Vec3 {
        let h = self.homes[i];
        self.mocap_from_world.rotate(Vec3::new(h.x, h.y, z))
    }

    /// Sends `c` to drone `i`: through the radio path (CRTP bytes, delivered after the latency
    /// unless lost on every try) or directly. A refused command is recorded as an event;
    /// scenarios never panic on it.
    fn send(&mut self, i: usize, c: Command) {
        let t = self.t();
        if c == Command::Land {
            self.land_commands.push((t, i));
        }
        // Position-only setpoints (the step scenario's) command no acceleration: no figure.
        if self.scoring
            && let Command::Setpoint(p) = c
            && (p.velocity_m_s != Vec3::ZERO || p.acceleration_m_s2 != Vec3::ZERO)
        {
            let need = score::required_tilt_deg(p.acceleration_m_s2);
            self.required_tilt_deg = Some(self.required_tilt_deg.unwrap_or(0.0).max(need));
        }
        if let Some(radio) = &mut self.radio
            && let Some(packets) = encode_command(&c)
        {
            for bytes in packets {
                radio.send(t, i, bytes);
            }
            return;
        }
        if let Err(e) = self.world.command(i, c) {
            self.events.push(ScenarioEvent {
                t_s: t,
                drone: i,
                kind: format!("command_refused:{e:?}"),
            });
        }
    }

    /// Hands every packet due by now to its drone.
    fn deliver(&mut self) {
        let t = self.t();
        let Some(radio) = &mut self.radio else {
            return;
        };
        while let Some((i, bytes)) = radio.pop_due(t + 1e-9) {
            if let Err(e) = self.world.crtp_receive(i, &bytes) {
                self.events.push(ScenarioEvent {
                    t_s: t,
                    drone: i,
                    kind: format!("command_refused:{e:?}"),
                });
            }
        }
    }

    /// Runs `steps` physics steps, delivering radio packets at the step they arrive.
    fn run_steps(&mut self, steps: u64) {
        let hz = f64::from(self.world.config().physics_hz);
        let mut left = steps;
        while left > 0 {
            self.deliver();
            let k = match self.radio.as_ref().and_then(RadioPath::next_arrival_s) {
                Some(a) => (((a - self.t()) * hz).ceil().max(1.0) as u64).min(left),
                None => left,
            };
            self.world.run_steps(k);
            left -= k;
        }
        self.deliver();
    }

    fn command_all(&mut self, mut command: impl FnMut(&Self, usize) -> Command) {
        for i in 0..self.drones() {
            let c = command(self, i);
            self.send(i, c);
        }
    }

    fn start_scoring(&mut self) {
        self.scoring = true;
        self.window[0] = self.t();
    }

    fn stop_scoring(&mut self) {
        if let Some(state) = self.expected {
            self.check_state(state);
        }
        self.scoring = false;
        self.window[1] = self.t();
    }

    /// Advances `secs` [s], sampling at 100 Hz; `stream` is called at 50 Hz per drone and may
    /// return a setpoint to send. Stops early when `until` says so after a sample.
    fn advance(
        &mut self,
        secs: f64,
        mut stream: impl FnMut(&mut Self, usize, f64) -> Option<Command>,
        mut until: impl FnMut(&Self) -> bool,
    ) {
        let samples = (secs * f64::from(SAMPLE_HZ)).round() as u64;
        for _ in 0..samples {
            if self
                .sample_index
                .is_multiple_of(u64::from(self.samples_per_stream))
            {
                let t = self.t();
                for i in 0..self.drones() {
                    if let Some(c) = stream(self, i, t) {
                        self.send(i, c);
                    }
                }
            }
            self.run_steps(self.steps_per_sample);
            self.sample_index += 1;
            self.sample();
            if until(self) {
                break;
            }
        }
    }

    fn wait(&mut self, secs: f64) {
        self.advance(secs, |_, _, _| None, |_| false);
    }

    fn wait_until(&mut self, secs: f64, until: impl FnMut(&Self) -> bool) {
        self.advance(secs, |_, _, _| None, until);
    }

    /// Records a crash if a drone is not in `state` (the scenario expected it there).
    fn check_state(&mut self, state: FlightState) {
        let t = self.t();
        for i in 0..self.drones() {
            let now = self.world.flight_state(i);
            // A drone reacting to a collision is flying.
            let flying_alike =
                state == FlightState::Flying && now == Some(FlightState::CollisionReaction);
            if now != Some(state) && !flying_alike && self.crash.is_none() {
                self.crash = Some((t, i, format!("in state {now:?}, expected {state:?}")));
            }
        }
    }

    fn all_in(&self, state: FlightState) -> bool {
        (0..self.drones()).all(|i| self.world.flight_state(i) == Some(state))
    }

    fn sample(&mut self) {
        let t = self.t();
        for (t_s, drone, e) in self.world.drain_events() {
            self.events.push(ScenarioEvent {
                t_s,
                drone,
                kind: e.kind.name().to_string(),
            });
            self.raw_events.push((t_s, drone, e.kind));
        }
        for i in 0..self.drones() {
            let (Some(truth), Some(fw)) = (self.world.ground_truth(i), self.world.firmware(i))
            else {
                continue;
            };
            let tel = fw.telemetry();
            let p = self.mocap_from_world.rotate(truth.position_m);
            let z_axis = truth.world_from_body.z_axis();
            let contact = truth.floor_contact || truth.box_contact.is_some() || truth.drone_contact;
            match (contact, self.contact_since[i]) {
                (true, None) => self.contact_since[i] = Some(t),
                (false, Some(start)) => {
                    self.causes.push(Cause {
                        drone: i,
                        start_s: start,
                        end_s: t,
                        push_direction: None,
                    });
                    self.contact_since[i] = None;
                }
                _ => {}
            }
            // Crashes count over the whole run (take-off and the final landing too).
            if self.crash.is_none() {
                let what = if truth.drone_contact {
                    "drone"
                } else if truth.box_contact.is_some() {
                    "box"
                } else {
                    "floor"
                };
                let sample = CrashSample {
                    speed_m_s: truth.velocity_m_s.norm(),
                    tilt_deg: z_axis.z.clamp(-1.0, 1.0).acos().to_degrees(),
                    contact,
                    contact_what: what,
                };
                if let Some(reason) = score::crash_reason(&sample) {
                    self.crash = Some((t, i, reason));
                }
            }
            if self.scoring {
                let s = &mut self.scores[i];
                let e = p - tel.position_desired_m;
                s.sum_axis[0] += f64::from(e.x);
                s.sum_axis[1] += f64::from(e.y);
                s.sum_axis[2] += f64::from(e.z);
                s.sum_sq_axis[0] += f64::from(e.x * e.x);
                s.sum_sq_axis[1] += f64::from(e.y * e.y);
                s.sum_sq_axis[2] += f64::from(e.z * e.z);
                s.sum_sq_raw += f64::from((p - tel.setpoint_raw_m).norm_squared());
                s.count += 1;
                s.max_tilt_rad = s
                    .max_tilt_rad
                    .max(f64::from(z_axis.z.clamp(-1.0, 1.0)).acos());
            }
            if i == 0 {
                let (r, pi, y) = truth.world_from_body.to_euler_zyx();
                let deg = 180.0 / core::f32::consts::PI;
                self.trace.push(TraceSample {
                    t_s: t,
                    position_m: p.to_array(),
                    position_desired_m: tel.position_desired_m.to_array(),
                    setpoint_raw_m: tel.setpoint_raw_m.to_array(),
                    force_estimate_n: tel.force_estimate_n.to_array(),
                    collision_force_n: tel.collision_force_n.to_array(),
                    attitude_deg: [r * deg, pi * deg, y * deg],
                    thrust_n: tel.thrust_n,
                });
            }
        }
        self.track_separation();
    }

    /// Schedules `push` and records it as a cause (its direction in the mocap frame).
    fn add_push(&mut self, push: Push) {
        if self.world.add_push(push).is_ok() {
            self.report.pushes.get_or_insert(0);
            self.causes.push(Cause {
                drone: push.drone,
                start_s: push.start_s,
                end_s: push.start_s + push.duration_s,
                push_direction: Some(self.mocap_from_world.rotate(push.force_n)),
            });
        }
    }

    /// Updates the smallest separation between drone centres (simulator truth).
    fn track_separation(&mut self) {
        let n = self.drones();
        if !self.scoring || !(2..=SEPARATION_MAX_DRONES).contains(&n) {
            return;
        }
        let pos: Vec<Vec3> = (0..n)
            .filter_map(|i| self.world.ground_truth(i).map(|g| g.position_m))
            .collect();
        let mut min = self.min_separation_m.unwrap_or(f64::INFINITY);
        for a in 0..pos.len() {
            for b in a + 1..pos.len() {
                min = min.min(f64::from((pos[a] - pos[b]).norm()));
            }
        }
        self.min_separation_m = Some(min);
    }

    /// Takes off every drone to `height_m` and waits for all to finish (or the timeout).
    fn takeoff(&mut self, height_m: f32) {
        self.wait(0.5);
        self.command_all(|_, _| Command::Takeoff { height_m });
        self.wait_until(TAKEOFF_TIMEOUT_S, |r| r.all_in(FlightState::Flying));
    }

    fn land(&mut self) {
        self.command_all(|_, _| Command::Land);
        self.wait_until(LAND_TIMEOUT_S, |r| r.all_in(FlightState::Landed));
    }

    fn finish(mut self, name: ScenarioName, config: &ScenarioConfig) -> ScenarioReport {
        if self.scoring {
            self.stop_scoring();
        }
        // Every scenario ends landed.
        self.check_state(FlightState::Landed);
        let mut axis = [0.0f64; 3];
        let (mut raw, mut count, mut tilt) = (0.0f64, 0u64, 0.0f64);
        for s in &self.scores {
            for (a, v) in axis.iter_mut().zip(s.sum_sq_axis) {
                *a += v;
            }
            raw += s.sum_sq_raw;
            count += s.count;
            tilt = tilt.max(s.max_tilt_rad);
        }
        let n = count.max(1) as f64;
        let offsets: Vec<f64> = self
            .scores
            .iter()
            .filter(|s| s.count > 0)
            .map(|s| (s.sum_axis[0] / s.count as f64).hypot(s.sum_axis[1] / s.count as f64))
            .collect();
        let offset_xy_m = offsets.iter().sum::<f64>() / offsets.len().max(1) as f64;
        let t_end = self.t();
        for i in 0..self.drones() {
            if let Some(start) = self.contact_since[i].take() {
                self.causes.push(Cause {
                    drone: i,
                    start_s: start,
                    end_s: t_end,
                    push_direction: None,
                });
            }
        }
        let input = ScorerInput {
            events: self
                .raw_events
                .iter()
                .filter_map(|&(t_s, drone, k)| {
                    let kind = match k {
                        EventKind::CollisionDetected { direction } => {
                            ScoredKind::Collision { direction }
                        }
                        EventKind::LandingDetected => ScoredKind::Landing,
                        _ => return None,
                    };
                    Some(ScoredEvent { t_s, drone, kind })
                })
                .collect(),
            causes: self.causes.clone(),
            land_commands: self.land_commands.clone(),
            window_s: self.window,
        };
        let m = score::match_events(&input);
        let mut r = std::mem::take(&mut self.report);
        r.false_detections = m.false_detections;
        r.false_landings = m.false_landings;
        if r.pushes.is_some() {
            r.pushes = Some(m.pushes);
            r.detected = Some(m.detected);
            let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
            let max = |v: &[f64]| v.iter().cloned().reduce(f64::max);
            r.detection_delay_mean_s = mean(&m.delays_s);
            r.detection_delay_max_s = max(&m.delays_s);
            r.direction_error_mean_deg = mean(&m.direction_errors_deg);
            r.direction_error_max_deg = max(&m.direction_errors_deg);
        }
        if let Some((t, i, reason)) = self.crash.take() {
            r.crashed = true;
            r.crash_t_s = Some(t);
            r.crash_reason = Some(format!("drone {i} at {t:.2} s: {reason}"));
        }
        if let Some(radio) = &self.radio {
            r.radio_sent = radio.sent;
            r.radio_dropped = radio.dropped;
        }
        r.required_tilt_deg = self.required_tilt_deg;
        r.min_separation_m = self.min_separation_m;
        r.scenario = name.name().into();
        r.seed = config.seed;
        r.controller = config.controller.name().into();
        r.drones = self.drones();
        r.mocap_tilt_deg = self.mocap_tilt_deg;
        r.rmse_axis_m = axis.map(|a| (a / n).sqrt());
        r.rmse_m = ((axis[0] + axis[1] + axis[2]) / n).sqrt();
        r.rmse_raw_m = (raw / n).sqrt();
        r.offset_xy_m = offset_xy_m;
        r.max_tilt_deg = tilt.to_degrees();
        r.scored_window_s = self.window;
        r.events = self.events;
        r.trace = self.trace;
        r
    }
}

/// Hover: take off to 0.6 m, hold 20 s, land.
fn hover(run: &mut Run) {
    run.takeoff(HOVER_HEIGHT_M);
    // The first second after the take-off completes lets the force observer settle.
    run.wait(1.0);
    run.expected = Some(FlightState::Flying);
    run.start_scoring();
    run.wait(19.0);
    run.stop_scoring();
    run.land();
}

/// Four 1 m steps forming a square, 5 s each, at 0.6 m, as streamed position setpoints.
fn step(run: &mut Run) {
    run.takeoff(HOVER_HEIGHT_M);
    run.wait(2.0);
    let corners = [Vec3::ZERO, Vec3::X, Vec3::X + Vec3::Y, Vec3::Y, Vec3::ZERO];
    let mut max_overshoot = 0.0f64;
    run.expected = Some(FlightState::Flying);
    run.start_scoring();
    for k in 0..4 {
        let (from, to) = (corners[k], corners[k + 1]);
        let dir = to - from;
        let mut worst = 0.0f64;
        let mut stream = |r: &mut Run, i: usize, _t: f64| {
            let target = r.home_in_mocap(i, HOVER_HEIGHT_M) + r.mocap_from_world.rotate(to);
            Some(Command::Setpoint(Setpoint::position(target, 0.0)))
        };
        for _ in 0..(5 * SAMPLE_HZ) {
            run.advance(1.0 / f64::from(SAMPLE_HZ), &mut stream, |_| false);
            for i in 0..run.drones() {
                if let Some(truth) = run.world.ground_truth(i) {
                    let target = run.homes[i] + Vec3::Z * HOVER_HEIGHT_M + to;
                    let past = (truth.position_m - target).dot(dir);
                    worst = worst.max(f64::from(past));
                }
            }
        }
        max_overshoot = max_overshoot.max(worst);
    }
    run.stop_scoring();
    run.report.max_overshoot_m = Some(max_overshoot);
    run.report.max_overshoot_ratio = Some(max_overshoot / 1.0);
    run.command_all(|_, _| Command::StopStreaming);
    run.land();
}

/// Length of the smooth part of the manual profile [s].
const MANUAL_SMOOTH_S: f64 = 30.0;
/// The harsh part after it: `(duration [s], forward, left, yaw_left)` held each, switched as a
/// step (full-deflection snaps, full stops, a reversal, yaw while translating).
const MANUAL_SNAPS: [(f64, f32, f32, f32); 9] = [
    (2.0, 1.0, 0.0, 0.0),
    (2.0, 0.0, 0.0, 0.0),
    (2.0, 0.0, 1.0, 0.0),
    (2.0, 0.0, -1.0, 0.0),
    (2.0, 0.0, 0.0, 0.0),
    (3.0, -0.7, 0.0, 1.0),
    (2.0, 0.0, 0.0, 0.0),
    (2.0, 0.7, 0.7, -1.0),
    (2.0, 0.0, 0.0, 0.0),
];

/// The manual stick profile: [`smooth_sticks`] for 30 s, then [`MANUAL_SNAPS`].
fn stick_profile(t: f64) -> Sticks {
    if t < MANUAL_SMOOTH_S {
        return smooth_sticks(t);
    }
    let mut start = MANUAL_SMOOTH_S;
    for (len, forward, left, yaw_left) in MANUAL_SNAPS {
        if t < start + len {
            return Sticks {
                forward,
                left,
                up: 0.0,
                yaw_left,
            };
        }
        start += len;
    }
    Sticks::default()
}

/// Duration of the manual profile [s].
fn manual_duration_s() -> f64 {
    MANUAL_SMOOTH_S + MANUAL_SNAPS.iter().map(|s| s.0).sum::<f64>()
}

/// Manual: the stick profile drives the setpoint through [`StickIntegrator`]: 30 s smooth, then
/// 19 s of snaps, stops and yaw while translating.
fn manual(run: &mut Run) {
    run.takeoff(HOVER_HEIGHT_M);
    run.wait(2.0);
    let mut sticks: Vec<StickIntegrator> = (0..run.drones())
        .map(|i| {
            let mut s = StickIntegrator::new(run.home_in_mocap(i, 1.0), 0.0);
            s.bounds_m.0.z = 0.3;
            s
        })
        .collect();
    let dt = 1.0 / STREAM_HZ as f32;
    let t0 = run.t();
    run.expected = Some(FlightState::Flying);
    run.start_scoring();
    run.advance(
        manual_duration_s(),
        |_, i, t| {
            Some(Command::Setpoint(
                sticks[i].update(stick_profile(t - t0), dt),
            ))
        },
        |_| false,
    );
    run.stop_scoring();
    run.command_all(|_, _| Command::StopStreaming);
    run.wait(1.0);
    run.land();
}

/// Landing: take off beside a 0.5 m box, fly over it, land on it.
fn landing(run: &mut Run) {
    run.takeoff(1.0);
    run.command_all(|r, i| Command::GoTo {
        position_m: r.home_in_mocap(i, 1.0),
        yaw_rad: 0.0,
    });
    run.wait(4.0);
    let land_t = run.t();
    run.start_scoring();
    run.command_all(|_, _| Command::Land);
    run.wait_until(LAND_TIMEOUT_S, |r| r.all_in(FlightState::Landed));
    run.stop_scoring();
    run.wait(1.0);
    // First contact of every drone with its box, and its detection.
    let mut worst_contact = None::<f64>;
    let mut worst_delay = f64::NEG_INFINITY;
    let mut detected_t = None::<f64>;
    let mut stopped = true;
    for i in 0..run.drones() {
        let truth = run.world.ground_truth(i);
        let contact = truth
            .and_then(|t| t.first_box_contact_s)
            .filter(|&c| c >= land_t);
        let detection = run
            .raw_events
            .iter()
            .find(|(t, d, k)| *d == i && *t >= land_t && *k == EventKind::LandingDetected)
            .map(|e| e.0);
        stopped &= truth.is_some_and(|t| t.motor_pwm == [0; 4]);
        match (contact, detection) {
            (Some(c), Some(d)) => {
                if d - c > worst_delay {
                    worst_delay = d - c;
                    worst_contact = Some(c);
                    detected_t = Some(d);
                }
            }
            (c, _) => {
                // Undetected (or no contact at all): report it as the worst case.
                worst_delay = f64::INFINITY;
                worst_contact = c;
                detected_t = None;
            }
        }
    }
    run.report.contact_t_s = worst_contact;
    run.report.detected_t_s = detected_t;
    run.report.motors_stopped = Some(stopped);
}

/// Collision: hover while gentle pushes from eight directions hit each drone.
fn collision(run: &mut Run) {
    const PUSHES: usize = 8;
    const PERIOD_S: f64 = 7.0;
    run.takeoff(HOVER_HEIGHT_M);
    run.wait(3.0);
    let first = run.t() + 1.0;
    for i in 0..run.drones() {
        for k in 0..PUSHES {
            let angle = k as f32 * core::f32::consts::TAU * 3.0 / 8.0;
            let push = Push {
                drone: i,
                start_s: first + k as f64 * PERIOD_S,
                duration_s: 0.25,
                force_n: Vec3::new(angle.cos(), angle.sin(), 0.0) * 0.06,
                point_body_m: None,
            };
            run.add_push(push);
        }
    }
    run.expected = Some(FlightState::Flying);
    run.start_scoring();
    run.wait(PUSHES as f64 * PERIOD_S + 1.0);
    run.stop_scoring();
    run.land();
}

/// Collision-hard: short (20 ms) bumps of up to 0.3 N, vertical and off-centre pushes, a push
/// while streaming a moving setpoint and one just after the detector re-arms.
///
/// Sizes (peak force of the half-sine, duration): a nano-quad bumping a wall or another drone
/// meets a few tens of mN to about 0.3 N over 20–250 ms.
/// 1. 0.30 N, 20 ms, horizontal (+x): a sharp bump (impulse 3.8 mN·s, Δv ≈ 0.12 m/s).
/// 2. 0.10 N, 20 ms, horizontal (−y): a light tap (Δv ≈ 0.04 m/s).
/// 3. 0.20 N, 50 ms, straight down: something landing on top.
/// 4. 0.20 N, 50 ms, straight up: a bump from below.
/// 5. 0.15 N, 100 ms, horizontal (+y) at (+30, +30, +20) mm from the centre of mass: off-centre,
///    so it also yaws and tilts the drone.
/// 6. 0.15 N, 50 ms, horizontal (+y) while flying a 1.2 m line along x at up to 0.63 m/s.
/// 7. 0.08 N, 100 ms, horizontal (−x), 1.6 s after the reaction to push 6 ended (just after
///    the 1.5 s re-arm).
fn collision_hard(run: &mut Run) {
    const PERIOD_S: f64 = 6.0;
    run.takeoff(HOVER_HEIGHT_M);
    run.wait(3.0);
    run.expected = Some(FlightState::Flying);
    run.start_scoring();
    let fixed: [(Vec3, f64, Option<Vec3>); 5] = [
        (Vec3::new(0.30, 0.0, 0.0), 0.02, None),
        (Vec3::new(0.0, -0.10, 0.0), 0.02, None),
        (Vec3::new(0.0, 0.0, -0.20), 0.05, None),
        (Vec3::new(0.0, 0.0, 0.20), 0.05, None),
        (
            Vec3::new(0.0, 0.15, 0.0),
            0.10,
            Some(Vec3::new(0.03, 0.03, 0.02)),
        ),
    ];
    let first = run.t() + 1.0;
    for i in 0..run.drones() {
        for (k, &(force_n, duration_s, point_body_m)) in fixed.iter().enumerate() {
            run.add_push(Push {
                drone: i,
                start_s: first + k as f64 * PERIOD_S,
                duration_s,
                force_n,
                point_body_m,
            });
        }
    }
    run.wait(fixed.len() as f64 * PERIOD_S + 1.0);
    // 6: a push in the middle of a streamed 1.2 m move along x (smooth, 3 s).
    let t0 = run.t();
    const MOVE_S: f64 = 3.0;
    const MOVE_M: f32 = 1.2;
    for i in 0..run.drones() {
        run.add_push(Push {
            drone: i,
            start_s: t0 + 0.5 * MOVE_S,
            duration_s: 0.05,
            force_n: Vec3::new(0.0, 0.15, 0.0),
            point_body_m: None,
        });
    }
    let rot = run.mocap_from_world;
    run.advance(
        MOVE_S + 3.0,
        |r, i, t| {
            let s = ((t - t0) / MOVE_S).clamp(0.0, 1.0);
            let (p, v, a) = smooth_move(s, MOVE_S);
            let home = r.home_in_mocap(i, HOVER_HEIGHT_M);
            let dir = rot.rotate(Vec3::X * MOVE_M);
            Some(Command::Setpoint(Setpoint {
                position_m: home + dir * p,
                velocity_m_s: dir * v,
                acceleration_m_s2: dir * a,
                yaw: YawSetpoint::Angle(0.0),
            }))
        },
        |_| false,
    );
    run.command_all(|_, _| Command::StopStreaming);
    // 7: 1.6 s after each drone's last reaction ended (re-arm after 1.5 s).
    run.wait_until(4.0, |r| {
        (0..r.drones()).all(|i| r.world.flight_state(i) == Some(FlightState::Flying))
    });
    let now = run.t();
    for i in 0..run.drones() {
        let done = run
            .raw_events
            .iter()
            .rev()
            .find(|(_, d, k)| *d == i && *k == EventKind::CollisionReactionDone)
            .map_or(now, |e| e.0);
        run.add_push(Push {
            drone: i,
            start_s: (done + 1.6).max(now + 0.01),
            duration_s: 0.10,
            force_n: Vec3::new(-0.08, 0.0, 0.0),
            point_body_m: None,
        });
    }
    run.wait(5.0);
    run.stop_scoring();
    run.land();
}

/// A smooth (cosine) move over `s ∈ [0, 1]` of a segment lasting `len_s` [s]: fraction of the
/// way, its rate [1/s] and its second derivative [1/s²].
fn smooth_move(s: f64, len_s: f64) -> (f32, f32, f32) {
    let pi = core::f64::consts::PI;
    let p = 0.5 * (1.0 - (pi * s).cos());
    let v = 0.5 * pi / len_s * (pi * s).sin();
    let a = 0.5 * (pi / len_s).powi(2) * (pi * s).cos();
    if s >= 1.0 {
        return (1.0, 0.0, 0.0);
    }
    (p as f32, v as f32, a as f32)
}

/// The swarm's spawn points on the floor (world frame) [m]: see [`swarm`].
fn swarm_homes() -> Vec<Vec3> {
    SWARM
        .iter()
        .map(|l| Vec3::new(l.0[0], l.0[1], 0.0))
        .collect()
}

/// The swarm: `(start x/y [m], height [m], goal x/y [m])` per drone.
/// - 0, 1: swap sides along x at 0.6 m, 0.6 m apart sideways (pass each other).
/// - 2, 3: swap sides along y at 1.2 m, crossing 0 and 1's paths 0.6 m above them.
/// - 4: crosses 0.4 m above drone 5, which hovers at 0.6 m.
/// - 6 hovers at 1.2 m; 7 flies in under it and lands there (0.6 m below it, then on the floor).
const SWARM: [([f32; 2], f32, [f32; 2]); 8] = [
    ([-1.5, 0.3], 0.6, [1.5, 0.3]),
    ([1.5, -0.3], 0.6, [-1.5, -0.3]),
    ([0.3, -1.5], 1.2, [0.3, 1.5]),
    ([-0.3, 1.5], 1.2, [-0.3, -1.5]),
    ([-1.5, 2.7], 1.0, [1.5, 2.7]),
    ([0.0, 2.7], 0.6, [0.0, 2.7]),
    ([0.0, -2.7], 1.2, [0.0, -2.7]),
    ([0.8, -2.7], 0.6, [0.0, -2.7]),
];

/// Swarm: 8 drones (whatever `drones` says) take off to their heights, cross over 6 s, hold,
/// then drone 7 lands under drone 6 while the others hover; scored from the start of the
/// crossing until drone 7 has landed.
fn swarm(run: &mut Run) {
    const CROSS_S: f64 = 6.0;
    const LANDER: usize = 7;
    run.wait(0.5);
    run.command_all(|_, i| Command::Takeoff {
        height_m: SWARM.get(i).map_or(HOVER_HEIGHT_M, |l| l.1),
    });
    run.wait_until(TAKEOFF_TIMEOUT_S, |r| r.all_in(FlightState::Flying));
    run.wait(2.0);
    let rot = run.mocap_from_world;
    let target = move |i: usize, s: f64| -> Setpoint {
        let Some(&(a, h, b)) = SWARM.get(i) else {
            return Setpoint::position(Vec3::ZERO, 0.0);
        };
        let (from, to) = (Vec3::new(a[0], a[1], h), Vec3::new(b[0], b[1], h));
        let (p, v, acc) = smooth_move(s, CROSS_S);
        let d = to - from;
        Setpoint {
            position_m: rot.rotate(from + d * p),
            velocity_m_s: rot.rotate(d * v),
            acceleration_m_s2: rot.rotate(d * acc),
            yaw: YawSetpoint::Angle(0.0),
        }
    };
    run.start_scoring();
    let t0 = run.t();
    run.advance(
        CROSS_S + 2.0,
        |_, i, t| Some(Command::Setpoint(target(i, (t - t0) / CROSS_S))),
        |_| false,
    );
    run.send(LANDER, Command::StopStreaming);
    run.send(LANDER, Command::Land);
    run.advance(
        LAND_TIMEOUT_S,
        |_, i, _| (i != LANDER).then(|| Command::Setpoint(target(i, 1.0))),
        |r| r.world.flight_state(LANDER) == Some(FlightState::Landed),
    );
    // The lander must be down, every other drone flying.
    let t = run.t();
    for i in 0..run.drones() {
        let want = if i == LANDER {
            FlightState::Landed
        } else {
            FlightState::Flying
        };
        let now = run.world.flight_state(i);
        if now != Some(want) && run.crash.is_none() {
            run.crash = Some((t, i, format!("in state {now:?}, expected {want:?}")));
        }
    }
    run.stop_scoring();
    for i in (0..run.drones()).filter(|&i| i != LANDER) {
        run.send(i, Command::StopStreaming);
        run.send(i, Command::Land);
    }
    run.wait_until(LAND_TIMEOUT_S, |r| r.all_in(FlightState::Landed));
}
