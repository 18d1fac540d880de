//! The scenario scripts and their scoring.
//!
//! Every drone flies the same script from its own spot on a grid 2 m apart. Errors are scored
//! in the mocap frame (what the position controller sees and what the paper plotted), at
//! 100 Hz, over each scenario's scored window, against the firmware's filtered desired
//! position `p_d` and against the raw commanded setpoint.

use super::report::{ScenarioEvent, ScenarioReport, TraceSample};
use super::stick::{StickIntegrator, Sticks};
use super::{ScenarioConfig, ScenarioName};
use crate::config::{BoxObstacle, ConfigError, DroneSpawn, WorldConfig};
use crate::world::{Push, World};
use std::time::Instant;
use swarmdeck_firmware::math::{Quat, Vec3};
use swarmdeck_firmware::{Command, EventKind, FlightState, Setpoint};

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
    let started = Instant::now();
    let mut run = Run::new(name, config)?;
    match name {
        ScenarioName::Hover => hover(&mut run),
        ScenarioName::Step => step(&mut run),
        ScenarioName::Manual => manual(&mut run),
        ScenarioName::Landing => landing(&mut run),
        ScenarioName::Collision => collision(&mut run),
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
        let homes: Vec<Vec3> = (0..n)
            .map(|i| {
                Vec3::new(
                    (i % side) as f32 * SPACING_M,
                    (i / side) as f32 * SPACING_M,
                    0.0,
                )
            })
            .collect();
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
        let world = World::new(wc, &spawns)?;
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

    fn command_all(&mut self, mut command: impl FnMut(&Self, usize) -> Command) {
        for i in 0..self.drones() {
            let c = command(self, i);
            // A refused command is recorded as an event; scenarios never panic on it.
            if let Err(e) = self.world.command(i, c) {
                let t = self.t();
                self.events.push(ScenarioEvent {
                    t_s: t,
                    drone: i,
                    kind: format!("command_refused:{e:?}"),
                });
            }
        }
    }

    fn start_scoring(&mut self) {
        self.scoring = true;
        self.window[0] = self.t();
    }

    fn stop_scoring(&mut self) {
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
                        let _ = self.world.command(i, c);
                    }
                }
            }
            self.world.run_steps(self.steps_per_sample);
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

    fn all_in(&self, state: FlightState) -> bool {
        (0..self.drones()).all(|i| self.world.firmware(i).is_some_and(|f| f.state() == state))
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
        let mut r = std::mem::take(&mut self.report);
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

/// The scripted stick profile: smooth, reaching full deflection (1.5 m/s) on each axis.
fn stick_profile(t: f64) -> Sticks {
    let tau = core::f64::consts::TAU;
    let forward = (tau * t / 10.0).sin();
    let left = (tau * t / 7.5).sin() * (tau * t / 30.0).sin().abs().sqrt();
    let up = 0.3 * (tau * t / 12.0).sin();
    Sticks {
        forward: forward as f32,
        left: left as f32,
        up: up as f32,
        yaw_left: 0.0,
    }
}

/// Manual: the stick profile drives the setpoint through [`StickIntegrator`] for 30 s.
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
    run.start_scoring();
    run.advance(
        30.0,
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
    const DETECT_WINDOW_S: f64 = 0.6;
    run.takeoff(HOVER_HEIGHT_M);
    run.wait(3.0);
    let first = run.t() + 1.0;
    let mut pushes = Vec::new();
    for i in 0..run.drones() {
        for k in 0..PUSHES {
            let angle = k as f32 * core::f32::consts::TAU * 3.0 / 8.0;
            let push = Push {
                drone: i,
                start_s: first + k as f64 * PERIOD_S,
                duration_s: 0.25,
                force_n: Vec3::new(angle.cos(), angle.sin(), 0.0) * 0.06,
            };
            if run.world.add_push(push).is_ok() {
                pushes.push(push);
            }
        }
    }
    run.start_scoring();
    run.wait(PUSHES as f64 * PERIOD_S + 1.0);
    run.stop_scoring();
    let detections: Vec<(f64, usize)> = run
        .raw_events
        .iter()
        .filter(|(_, _, k)| matches!(k, EventKind::CollisionDetected { .. }))
        .map(|&(t, d, _)| (t, d))
        .collect();
    let mut matched = vec![false; detections.len()];
    let mut detected = 0;
    for p in &pushes {
        if let Some(j) = detections.iter().enumerate().position(|(j, &(t, d))| {
            !matched[j] && d == p.drone && t >= p.start_s && t <= p.start_s + DETECT_WINDOW_S
        }) {
            matched[j] = true;
            detected += 1;
        }
    }
    run.report.pushes = Some(pushes.len());
    run.report.detected = Some(detected);
    run.report.false_detections = Some(matched.iter().filter(|m| !**m).count());
    run.land();
}
