//! The world: N drones, each with its firmware in the loop, stepped at a fixed physics rate.
//!
//! Time is the integer step counter; nothing reads the clock. Drones step independently, each
//! with its own RNG stream, except groups ("islands") that the broad phase finds could touch
//! before the next broad-phase refresh (every 5 firmware ticks): those step together, on one
//! thread, with per-step pair forces. So threads meet once per refresh (100 Hz), and the result
//! does not depend on the thread count.

use crate::broadphase::{BroadPhase, Islands};
use crate::config::{ConfigError, DroneSpawn, FIRMWARE_HZ, WorldConfig, check};
use crate::constants::{
    DOWNWASH_MAX_DZ_M, DOWNWASH_MIN_DZ_M, DOWNWASH_REACH_M, DOWNWASH_SPREAD, DOWNWASH_WIDTH0_M,
    DRONE_RADIUS_M, ROTOR_RADIUS_M,
};
use crate::drone::{Drone, Env, NO_ISLAND, PushProfile, StepPlan, pair_force, run_solo};
use crate::flight_computer::FlightComputer;
use rayon::prelude::*;
use swarmdeck_firmware::crtp::{CrtpDrone, CrtpError};
use swarmdeck_firmware::math::{Quat, Vec3};
use swarmdeck_firmware::{Command, CommandError, Event, Firmware, MocapPose, TickInput};
use swarmdeck_protocol::RawPacket;

/// The drone–drone broad phase (and so the islands) is refreshed every this many firmware ticks
/// (every 10 ms at 500 Hz); threads meet only then.
const BROADPHASE_TICKS: u64 = 5;
/// Most worker threads [`World::set_threads`] starts.
const MAX_THREADS: usize = 256;
/// Slack added to each drone's grown sphere at a broad-phase refresh [m].
const BROADPHASE_SLACK_M: f32 = 0.02;

/// A scheduled push on one drone: force `force_n` at the centre of mass with a half-sine profile
/// `force_n · sin(π (t − start_s) / duration_s)` for `t ∈ [start_s, start_s + duration_s)`.
/// Its impulse is `force_n · duration_s · 2/π`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Push {
    /// Drone index.
    pub drone: usize,
    /// Start [s] of simulated time.
    pub start_s: f64,
    /// Duration [s].
    pub duration_s: f64,
    /// Peak force [N], world frame.
    pub force_n: Vec3,
    /// Where the force acts, relative to the centre of mass [m], body frame; `None` is the
    /// centre of mass (no torque). Off the centre the push also applies the torque `r × F`.
    pub point_body_m: Option<Vec3>,
}

/// The true state of one drone (what a perfect observer sees), after the latest physics step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundTruth {
    /// Centre of mass [m], world frame.
    pub position_m: Vec3,
    /// Velocity [m/s], world frame.
    pub velocity_m_s: Vec3,
    /// Attitude: rotates body vectors into the world frame.
    pub world_from_body: Quat,
    /// Body angular rate [rad/s], body frame.
    pub body_rate_rad_s: Vec3,
    /// Thrust of motors M1..M4 [N].
    pub motor_thrust_n: [f32; 4],
    /// PWM the motors are being driven with (firmware output or override).
    pub motor_pwm: [u16; 4],
    /// A foot touched the floor in the latest step.
    pub floor_contact: bool,
    /// The lowest-index box a foot touched in the latest step.
    pub box_contact: Option<usize>,
    /// Touching another drone in the latest step.
    pub drone_contact: bool,
    /// Sum of the feet's normal forces (floor and boxes) [N].
    pub contact_normal_force_n: f32,
    /// Total surface contact force (floor and boxes, normal and friction) [N], world frame.
    pub contact_force_n: Vec3,
    /// Time of the first physics step in which a foot touched any box [s].
    pub first_box_contact_s: Option<f64>,
    /// Battery terminal voltage under load [V].
    pub battery_v: f32,
    /// Battery current [A].
    pub current_a: f32,
    /// State of charge, 0..=1.
    pub state_of_charge: f32,
    /// Mass [kg].
    pub mass_kg: f32,
}

/// The physical truth drawn for one drone from [`crate::PlantConfig`] (the controller never sees
/// it; it flies on its own nominal `swarmdeck_firmware::Params`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantTruth {
    /// Mass [kg].
    pub mass_kg: f32,
    /// Inertia diagonal `(Jxx, Jyy, Jzz)` about the centre of mass [kg·m²], body frame.
    pub inertia_kg_m2: Vec3,
    /// Motor time constant while a rotor speeds up [s].
    pub motor_tau_up_s: f32,
    /// Motor time constant while a rotor slows down [s].
    pub motor_tau_down_s: f32,
    /// Thrust of motors M1..M4 as a multiple of Förster's fit [-].
    pub thrust_scale: [f32; 4],
    /// Rotor drag torque per thrust [m].
    pub torque_per_thrust_m: f32,
    /// Centre of mass relative to the geometric centre [m], body frame.
    pub com_offset_m: Vec3,
    /// Centre-to-motor distance L [m].
    pub arm_length_m: f32,
}

/// How the simulated motion-capture system's poses reach the drones.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MocapLink {
    /// Handed to each firmware's tick directly (headless runs, scenarios; the default).
    #[default]
    Direct,
    /// Sent as a ground station would: each pose, when it arrives (after the mocap's latency,
    /// noise and dropouts), is encoded as a CRTP ext-pose packet (localization port, position
    /// and quaternion as floats) and its bytes are handed to the drone's CRTP side, which feeds
    /// the firmware on its next tick.
    Crtp,
    /// Published to an outside ground station, as a motion-capture system's stream: each pose,
    /// when it arrives (after the mocap's latency, jitter, noise, outliers and dropouts; no
    /// pose radio), waits for [`World::pop_mocap_frame`]. The jitter is drawn per frame, the
    /// same for every drone, as a system that processes a frame as a whole has it. The drones get poses only from CRTP
    /// packets someone sends them (`swarmdeck sim --mocap-out` and the mission server in real
    /// mode).
    External,
}

/// Why [`World::crtp_receive`] refused a packet.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum CrtpReceiveError {
    /// No drone with this index.
    #[error("no drone {0}")]
    NoSuchDrone(usize),
    /// The drone's CRTP side refused the packet (malformed, or a refused command); nothing
    /// changed on the drone.
    #[error("packet refused: {0:?}")]
    Refused(CrtpError),
}

/// The simulated world.
pub struct World {
    config: WorldConfig,
    env: Env,
    drones: Vec<Drone>,
    step: u64,
    fw_div: u32,
    mocap_div: u32,
    broad: BroadPhase,
    islands: Islands,
    pool: Option<rayon::ThreadPool>,
    threads: usize,
    /// Downwash neighbour query: `(cell x, cell y, drone)` sorted, reused every refresh.
    columns: Vec<(i32, i32, u32)>,
    /// Position and total thrust of the drone at each place of `columns`.
    column_state: Vec<(Vec3, f32)>,
    /// Downwash sum of the drone at each place of `columns`.
    column_out: Vec<DownwashSum>,
    /// Position and total thrust of each drone at the latest refresh, by drone index.
    aero_snap: Vec<(Vec3, f32)>,
    /// Drone `i` had downwash set at the latest refresh.
    had_downwash: Vec<bool>,
}

impl core::fmt::Debug for World {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("World")
            .field("drones", &self.drones.len())
            .field("step", &self.step)
            .field("physics_hz", &self.config.physics_hz)
            .field("threads", &self.threads)
            .finish()
    }
}

impl World {
    /// Builds a world from a validated `config` with one drone per spawn.
    pub fn new(config: WorldConfig, spawns: &[DroneSpawn]) -> Result<Self, ConfigError> {
        config.validate()?;
        for s in spawns {
            s.validate()?;
        }
        let mut drones: Vec<Drone> = spawns
            .iter()
            .enumerate()
            .map(|(i, s)| Drone::new(&config, s, i))
            .collect();
        let env = Env::new(&config);
        for d in &mut drones {
            d.update_gust(
                &env.zig,
                config.env.wind_m_s,
                config.env.gust_m_s,
                0.0,
                true,
            );
        }
        Ok(Self {
            env,
            fw_div: config.physics_hz / FIRMWARE_HZ,
            mocap_div: config.physics_hz / config.mocap.rate_hz,
            config,
            drones,
            step: 0,
            broad: BroadPhase::default(),
            islands: Islands::default(),
            pool: None,
            threads: 1,
            columns: Vec::new(),
            column_state: Vec::new(),
            column_out: Vec::new(),
            aero_snap: Vec::new(),
            had_downwash: Vec::new(),
        })
    }

    /// The physical truth drawn for drone `i`.
    pub fn plant_truth(&self, i: usize) -> Option<PlantTruth> {
        self.drones.get(i).map(|d| d.plant)
    }

    /// The downwash of the drones above on drone `i`, held since the latest 10 ms refresh:
    /// force [N] (world frame) and torque about its centre of mass [N·m] (body frame).
    pub fn downwash(&self, i: usize) -> Option<(Vec3, Vec3)> {
        self.drones
            .get(i)
            .map(|d| (d.downwash_force_w, d.downwash_torque_b))
    }

    /// Drone `i`'s air velocity (mean wind plus its gust) [m/s], world frame, held since the
    /// latest 10 ms refresh.
    pub fn air_velocity(&self, i: usize) -> Option<Vec3> {
        self.drones.get(i).map(|d| d.air_w)
    }

    /// Builds a world like [`World::new`], but drone `i` is the drone that index `streams[i].1`
    /// of a world seeded `streams[i].0` would be: its random properties (mass, motor and IMU
    /// biases), its noise stream and its radio id (packed poses; the index's low byte) come from
    /// there. So a swarm that was spread over several worlds keeps each drone's behaviour when
    /// gathered into one. `streams` must be as long as `spawns`.
    pub fn with_drone_streams(
        config: WorldConfig,
        spawns: &[DroneSpawn],
        streams: &[(u64, usize)],
    ) -> Result<Self, ConfigError> {
        if streams.len() != spawns.len() {
            return Err(ConfigError::Value {
                field: "streams.len",
                value: streams.len() as f64,
            });
        }
        let mut world = Self::new(config, spawns)?;
        let mut c = world.config.clone();
        for ((d, s), &(seed, index)) in world.drones.iter_mut().zip(spawns).zip(streams) {
            c.seed = seed;
            *d = Drone::new(&c, s, index);
        }
        Ok(world)
    }

    /// The configuration the world was built with.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// Number of drones.
    pub fn drone_count(&self) -> usize {
        self.drones.len()
    }

    /// Physics steps taken so far.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Simulated time [s]: step count / physics rate.
    pub fn time_s(&self) -> f64 {
        self.step as f64 / f64::from(self.config.physics_hz)
    }

    /// Physics step length [s].
    pub fn dt_s(&self) -> f64 {
        1.0 / f64::from(self.config.physics_hz)
    }

    /// Sets the number of worker threads: 1 steps serially on the caller's thread, 0 uses all
    /// cores (at most 256). Results are bit-identical for every setting. If a pool cannot be
    /// built the world stays serial. Returns the thread count in force.
    pub fn set_threads(&mut self, threads: usize) -> usize {
        let t = if threads == 0 {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        } else {
            threads.min(MAX_THREADS)
        };
        if t <= 1 {
            self.pool = None;
            self.threads = 1;
        } else {
            match rayon::ThreadPoolBuilder::new().num_threads(t).build() {
                Ok(pool) => {
                    self.pool = Some(pool);
                    self.threads = t;
                }
                Err(_) => {
                    self.pool = None;
                    self.threads = 1;
                }
            }
        }
        self.threads
    }

    /// The thread count in force.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Forwards a command to drone `drone`'s firmware (`OutOfRange` for an unknown drone).
    /// An attached [`FlightComputer`] is told of the command once the firmware accepted it.
    pub fn command(&mut self, drone: usize, command: Command) -> Result<(), CommandError> {
        let d = self.drones.get_mut(drone).ok_or(CommandError::OutOfRange)?;
        d.crtp.firmware_mut().command(command)?;
        if let Some(fc) = d.flight_computer.get_mut() {
            fc.command(&command);
        }
        Ok(())
    }

    /// Attaches a second flight computer to drone `drone` (`None` detaches it): from the next
    /// firmware tick on, its output drives the motors while the drone's own firmware keeps
    /// running beside it as the reference ([`crate::flight_computer`]). Returns the one it
    /// replaces.
    pub fn set_flight_computer(
        &mut self,
        drone: usize,
        computer: Option<Box<dyn FlightComputer>>,
    ) -> Result<Option<Box<dyn FlightComputer>>, ConfigError> {
        let d = self
            .drones
            .get_mut(drone)
            .ok_or(ConfigError::NoSuchDrone(drone))?;
        Ok(d.flight_computer.replace(computer))
    }

    /// Drone `i`'s flight state as the flight code that flies it reports it: an attached
    /// [`FlightComputer`]'s when it reports one, else the drone's own firmware's.
    pub fn flight_state(&self, i: usize) -> Option<swarmdeck_firmware::FlightState> {
        let d = self.drones.get(i)?;
        d.flight_computer
            .flight_state()
            .or_else(|| Some(d.crtp.firmware().state()))
    }

    /// Drone `i`'s firmware.
    pub fn firmware(&self, i: usize) -> Option<&Firmware> {
        self.drones.get(i).map(|d| d.crtp.firmware())
    }

    /// Drone `i`'s firmware, mutable (to set parameters from host code).
    pub fn firmware_mut(&mut self, i: usize) -> Option<&mut Firmware> {
        self.drones.get_mut(i).map(|d| d.crtp.firmware_mut())
    }

    /// Drone `i`'s CRTP side (the services a Crazyflie answers, around its firmware). Its
    /// radio id (for packed poses) is the low byte of `i`.
    pub fn crtp(&self, i: usize) -> Option<&CrtpDrone> {
        self.drones.get(i).map(|d| &d.crtp)
    }

    /// Drone `i`'s CRTP side, mutable. Tick it only by stepping the world.
    pub fn crtp_mut(&mut self, i: usize) -> Option<&mut CrtpDrone> {
        self.drones.get_mut(i).map(|d| &mut d.crtp)
    }

    /// How mocap poses reach the drones.
    pub fn mocap_link(&self) -> MocapLink {
        if self.env.mocap_external {
            MocapLink::External
        } else if self.env.mocap_over_crtp {
            MocapLink::Crtp
        } else {
            MocapLink::Direct
        }
    }

    /// Sets how mocap poses reach the drones, from the next firmware tick on. Poses already
    /// sampled and in flight are delivered the new way.
    pub fn set_mocap_link(&mut self, link: MocapLink) {
        self.env.mocap_over_crtp = matches!(link, MocapLink::Crtp | MocapLink::External);
        self.env.mocap_external = link == MocapLink::External;
    }

    /// With [`MocapLink::External`]: drone `drone`'s oldest mocap frame that has arrived by
    /// now (the current step), removed, with its frame number (the step it was sampled at
    /// divided by the physics steps per frame; occluded frames are missing, so a gap in the
    /// numbers is a dropout). `None` when none is due, for no such drone, or with another link.
    pub fn pop_mocap_frame(&mut self, drone: usize) -> Option<(MocapPose, u32)> {
        if !self.env.mocap_external {
            return None;
        }
        let step = self.step_count();
        self.drones.get_mut(drone)?.pop_external_mocap(step)
    }

    /// Mocap poses drone `drone`'s CRTP side refused ([`MocapLink::Crtp`] only; a pose 1 km
    /// or more from the origin, say).
    pub fn mocap_refused(&self, drone: usize) -> Option<u32> {
        self.drones.get(drone).map(|d| d.mocap_refused)
    }

    /// One uplink CRTP packet (header byte and payload, as on the wire) for drone `drone`,
    /// as if it arrived by radio now. Malformed or refused → an error, and nothing changes on
    /// the drone (some refusals still queue the answer a Crazyflie sends).
    pub fn crtp_receive(&mut self, drone: usize, bytes: &[u8]) -> Result<(), CrtpReceiveError> {
        let d = self
            .drones
            .get_mut(drone)
            .ok_or(CrtpReceiveError::NoSuchDrone(drone))?;
        d.crtp.receive(bytes).map_err(CrtpReceiveError::Refused)?;
        if let Some(fc) = d.flight_computer.get_mut() {
            fc.crtp_receive(bytes);
        }
        Ok(())
    }

    /// The next downlink CRTP packet drone `drone` has queued (replies, log data, console
    /// text), oldest first; `None` when there is none or no such drone.
    pub fn crtp_pop_downlink(&mut self, drone: usize) -> Option<RawPacket> {
        self.drones.get_mut(drone)?.crtp.pop_downlink()
    }

    /// The input drone `i`'s firmware got on its latest tick (diagnostics, tests).
    pub fn last_tick_input(&self, i: usize) -> Option<&TickInput> {
        self.drones.get(i).map(|d| &d.last_input)
    }

    /// Drone `i`'s true state.
    pub fn ground_truth(&self, i: usize) -> Option<GroundTruth> {
        let hz = f64::from(self.config.physics_hz);
        self.drones.get(i).map(|d| GroundTruth {
            position_m: d.pos,
            velocity_m_s: d.vel,
            world_from_body: d.world_from_body,
            body_rate_rad_s: d.omega,
            motor_thrust_n: d.thrust_n,
            motor_pwm: d.pwm,
            floor_contact: d.floor_contact,
            box_contact: d.box_contact.map(usize::from),
            drone_contact: d.drone_contact,
            contact_normal_force_n: d.contact_normal_n,
            contact_force_n: d.contact_force_w,
            first_box_contact_s: d.first_box_contact_step.map(|s| s as f64 / hz),
            battery_v: d.battery.loaded_v,
            current_a: d.battery.current_a,
            state_of_charge: d.battery.soc,
            mass_kg: d.mass_kg,
        })
    }

    /// Test and bench hook: drive drone `drone`'s motors with fixed PWM instead of its firmware's
    /// output (`None` hands them back). The firmware keeps ticking; its output is ignored.
    /// Applied from the next firmware tick.
    pub fn set_motor_override(
        &mut self,
        drone: usize,
        pwm: Option<[u16; 4]>,
    ) -> Result<(), ConfigError> {
        self.drones
            .get_mut(drone)
            .ok_or(ConfigError::NoSuchDrone(drone))?
            .motor_override = pwm;
        Ok(())
    }

    /// Hides drone `drone` from the motion-capture system (`true`: every frame is lost, as when
    /// its markers are covered) or shows it again. Frames already in flight are still delivered.
    pub fn set_mocap_occluded(&mut self, drone: usize, occluded: bool) -> Result<(), ConfigError> {
        self.drones
            .get_mut(drone)
            .ok_or(ConfigError::NoSuchDrone(drone))?
            .mocap_occluded = occluded;
        Ok(())
    }

    /// Sets the constant wind force on every drone [N], world frame.
    pub fn set_wind(&mut self, force_n: Vec3) -> Result<(), ConfigError> {
        for c in force_n.to_array() {
            check("wind_force_n", c, -100.0, 100.0)?;
        }
        self.config.env.extra_force_n = force_n;
        self.env.wind_force_n = force_n;
        Ok(())
    }

    /// Schedules a push. A push starting in the past is clipped to what remains of it.
    pub fn add_push(&mut self, push: Push) -> Result<(), ConfigError> {
        let bad = |field, value: f64| ConfigError::Value { field, value };
        if !(push.start_s.is_finite() && push.start_s >= 0.0 && push.start_s < 1e7) {
            return Err(bad("push.start_s", push.start_s));
        }
        if !(push.duration_s.is_finite() && push.duration_s > 0.0 && push.duration_s < 1e5) {
            return Err(bad("push.duration_s", push.duration_s));
        }
        for c in push.force_n.to_array() {
            check("push.force_n", c, -1e3, 1e3)?;
        }
        for c in push.point_body_m.unwrap_or(Vec3::ZERO).to_array() {
            check("push.point_body_m", c, -1.0, 1.0)?;
        }
        let hz = f64::from(self.config.physics_hz);
        let start_step = (push.start_s * hz).round() as u64;
        let len = ((push.duration_s * hz).round() as u64).max(1);
        let d = self
            .drones
            .get_mut(push.drone)
            .ok_or(ConfigError::NoSuchDrone(push.drone))?;
        d.pushes.push(PushProfile {
            start_step,
            end_step: start_step + len,
            rad_per_step: core::f32::consts::PI / len as f32,
            force_n: push.force_n,
            point_body_m: push.point_body_m.unwrap_or(Vec3::ZERO),
        });
        Ok(())
    }

    /// Takes every firmware event so far as `(time [s], drone, event)`, in time order (ties by
    /// drone index, then in the order the firmware gave them).
    pub fn drain_events(&mut self) -> Vec<(f64, usize, Event)> {
        let hz = f64::from(self.config.physics_hz);
        let mut all: Vec<(u64, usize, usize, Event)> = Vec::new();
        for (i, d) in self.drones.iter_mut().enumerate() {
            for (seq, (step, e)) in d.events.drain(..).enumerate() {
                all.push((step, i, seq, e));
            }
        }
        all.sort_by_key(|&(s, i, seq, _)| (s, i, seq));
        all.into_iter()
            .map(|(s, i, _, e)| (s as f64 / hz, i, e))
            .collect()
    }

    /// One physics step.
    pub fn step(&mut self) {
        self.run_steps(1);
    }

    /// `n` physics steps.
    pub fn run_steps(&mut self, n: u64) {
        let mut left = n;
        // Between two broad-phase refreshes nothing couples drones outside their islands, so
        // one parallel pass covers the whole window (up to 64 steps: the step-plan masks).
        let window = u64::from(self.fw_div) * BROADPHASE_TICKS;
        while left > 0 {
            let phase = self.step % window;
            if phase == 0 {
                self.update_islands();
                self.update_aero();
            }
            let len = left.min(window - phase).min(64);
            self.run_segment(len as u32);
            self.step += len;
            left -= len;
        }
    }

    /// Runs for `secs` [s] of simulated time (rounded to whole steps; nothing for a negative or
    /// non-finite duration).
    pub fn run_for(&mut self, secs: f64) {
        if secs.is_finite() && secs > 0.0 {
            let n = (secs * f64::from(self.config.physics_hz)).round();
            self.run_steps(n.min(1e15) as u64);
        }
    }

    fn update_islands(&mut self) {
        // Everything a drone can travel before the next refresh, plus slack for what it can gain
        // in speed meanwhile (BROADPHASE_SLACK_M over the interval: 2 m/s gained in 10 ms, far
        // more than thrust or a push gives).
        let interval_s = BROADPHASE_TICKS as f32 / FIRMWARE_HZ as f32;
        // One pass over the drones for the whole refresh: the spheres, and the position and
        // thrust of each drone for the downwash.
        self.aero_snap.clear();
        let snap = &mut self.aero_snap;
        self.broad.set_spheres(self.drones.iter().map(|d| {
            snap.push((d.pos, d.thrust_total_n()));
            (
                d.pos,
                DRONE_RADIUS_M + d.vel.norm() * interval_s + BROADPHASE_SLACK_M,
            )
        }));
        let old_count = self.islands.count();
        for i in 0..old_count {
            let range = self.islands.starts[i] as usize..self.islands.starts[i + 1] as usize;
            for &m in &self.islands.members[range] {
                self.drones[m as usize].island = NO_ISLAND;
            }
        }
        self.broad.compute(&mut self.islands);
        for i in 0..self.islands.count() {
            let range = self.islands.starts[i] as usize..self.islands.starts[i + 1] as usize;
            for &m in &self.islands.members[range] {
                self.drones[m as usize].island = i as u32;
            }
        }
    }

    /// At each broad-phase refresh: the surface under each drone (ground effect), the gusts, and
    /// the downwash, all held until the next refresh. Each drone's result depends only on the
    /// state at the refresh, so the thread count does not change it.
    fn update_aero(&mut self) {
        let dt_s = BROADPHASE_TICKS as f32 / FIRMWARE_HZ as f32;
        let boxes = &self.env.boxes;
        let env_c = &self.config.env;
        // Without boxes the surface is the floor (`ground_z_m` stays 0) and with still air
        // there is nothing to draw: no pass over the drones.
        if !boxes.is_empty() || env_c.gust_m_s > 0.0 {
            for d in &mut self.drones {
                // Highest floor or box top under the centre of mass and below it.
                let mut ground = 0.0f32;
                for b in boxes {
                    let p = d.pos;
                    let over =
                        p.x > b.min_m.x && p.x < b.max_m.x && p.y > b.min_m.y && p.y < b.max_m.y;
                    if over && b.max_m.z <= p.z && b.max_m.z > ground {
                        ground = b.max_m.z;
                    }
                }
                d.ground_z_m = ground;
                if env_c.gust_m_s > 0.0 {
                    d.update_gust(&self.env.zig, env_c.wind_m_s, env_c.gust_m_s, dt_s, false);
                }
            }
        }
        if env_c.downwash {
            self.update_downwash();
        }
    }

    /// Downwash of every drone on the drones below it (model: [`DOWNWASH_WIDTH0_M`]), from a
    /// vertical-column query on a horizontal grid of cell size [`DOWNWASH_REACH_M`].
    ///
    /// The drones are sorted by cell (kept from the previous refresh, so nearly sorted: an
    /// insertion sort), their positions and thrusts copied into a compact table in that order,
    /// and each drone's three neighbouring cell columns found by cursors that only move forward
    /// along the sorted table. Chunks of drones run on the pool; each drone's sum runs over its
    /// neighbours in the same order whatever the chunking, so the result is bit-identical for
    /// every thread count.
    fn update_downwash(&mut self) {
        let n = self.drones.len();
        if n < 2 {
            for d in &mut self.drones {
                d.downwash_force_w = Vec3::ZERO;
                d.downwash_torque_b = Vec3::ZERO;
            }
            return;
        }
        if self.columns.len() != n {
            self.columns.clear();
            self.columns.extend((0..n as u32).map(|i| (0, 0, i)));
        }
        // The positions and thrusts at this refresh, taken by `update_islands`.
        let snap = &self.aero_snap;
        for c in &mut self.columns {
            let (cx, cy) = downwash_cell(snap[c.2 as usize].0);
            (c.0, c.1) = (cx, cy);
        }
        if !insertion_sort_columns(&mut self.columns) {
            self.columns.sort_unstable();
        }
        self.column_state.clear();
        self.column_state
            .extend(self.columns.iter().map(|&(_, _, i)| snap[i as usize]));
        self.column_out.clear();
        self.column_out.resize(n, DownwashSum::default());
        let (columns, state, drones) = (&self.columns, &self.column_state, &self.drones);
        // The highest drone: one below it by less than the least height difference has nobody
        // above it (`top − z ≥ u − z` for every drone `u`, rounding included).
        let top_z = state.iter().fold(f32::NEG_INFINITY, |m, s| m.max(s.0.z));
        let run = |first: usize, out: &mut [DownwashSum]| {
            downwash_chunk(columns, state, drones, top_z, first, out);
        };
        match &self.pool {
            Some(pool) if n >= 2 * DOWNWASH_CHUNK => pool.install(|| {
                self.column_out
                    .par_chunks_mut(DOWNWASH_CHUNK)
                    .enumerate()
                    .for_each(|(c, out)| run(c * DOWNWASH_CHUNK, out));
            }),
            _ => run(0, &mut self.column_out),
        }
        // Written only where there is downwash now or was at the previous refresh (the others
        // hold zero already): no pass over the drones when nobody flies above anybody.
        self.had_downwash.resize(n, false);
        for (&(_, _, j), s) in self.columns.iter().zip(&self.column_out) {
            let had = &mut self.had_downwash[j as usize];
            if !(s.any || *had) {
                continue;
            }
            *had = s.any;
            let d = &mut self.drones[j as usize];
            if s.any {
                d.downwash_force_w = Vec3::new(0.0, 0.0, -s.force_n);
                d.downwash_torque_b = d.world_from_body.inverse_rotate(s.torque_w);
            } else {
                d.downwash_force_w = Vec3::ZERO;
                d.downwash_torque_b = Vec3::ZERO;
            }
        }
    }

    fn run_segment(&mut self, len: u32) {
        let s0 = self.step;
        let (md, td) = (u64::from(self.mocap_div), u64::from(self.fw_div));
        let (mut mocap_mask, mut tick_mask) = (0u64, 0u64);
        for k in 0..len {
            let s = s0 + u64::from(k);
            mocap_mask |= u64::from(s.is_multiple_of(md)) << k;
            tick_mask |= u64::from(s.is_multiple_of(td)) << k;
        }
        let plan = StepPlan {
            s0,
            len,
            tick_mask,
            mocap_mask,
        };
        let env = &self.env;
        match &self.pool {
            Some(pool) if self.drones.len() > 1 => {
                // Small chunks (about 16 per thread) keep the threads finishing together.
                let chunk = self.drones.len().div_ceil(self.threads * 16).max(4);
                pool.install(|| {
                    self.drones
                        .par_chunks_mut(chunk)
                        .for_each(|c| run_solo(c, env, &plan))
                });
            }
            _ => run_solo(&mut self.drones, env, &plan),
        }
        let n_islands = self.islands.count();
        if n_islands == 0 {
            return;
        }
        let mut buckets: Vec<Vec<&mut Drone>> = (0..n_islands).map(|_| Vec::new()).collect();
        for d in self.drones.iter_mut() {
            if d.island != NO_ISLAND {
                buckets[d.island as usize].push(d);
            }
        }
        let islands = &self.islands;
        let run_island = |(i, members): (usize, &mut Vec<&mut Drone>)| {
            let pairs = &islands.pairs
                [islands.pair_starts[i] as usize..islands.pair_starts[i + 1] as usize];
            step_island(members, pairs, env, &plan);
        };
        match &self.pool {
            Some(pool) if n_islands > 1 => {
                pool.install(|| buckets.par_iter_mut().enumerate().for_each(run_island));
            }
            _ => buckets.iter_mut().enumerate().for_each(run_island),
        }
    }
}

/// Drones per parallel chunk of the downwash query.
const DOWNWASH_CHUNK: usize = 128;

/// The downwash on one drone, summed over the drones above it.
#[derive(Clone, Copy, Debug, Default)]
struct DownwashSum {
    /// Downward force [N].
    force_n: f32,
    /// Torque about its centre of mass [N·m], world frame.
    torque_w: Vec3,
    /// Some drone above contributed.
    any: bool,
}

/// The downwash query cell of a position.
#[inline]
fn downwash_cell(p: Vec3) -> (i32, i32) {
    let inv_cell = 1.0 / DOWNWASH_REACH_M;
    (
        (p.x * inv_cell).floor().clamp(-1e9, 1e9) as i32,
        (p.y * inv_cell).floor().clamp(-1e9, 1e9) as i32,
    )
}

/// Sorts nearly sorted `columns`; gives up (returning `false`, still a permutation) after about
/// 8 moves per element. Entries are unique (the drone index), so the order is the same whichever
/// sort produced it.
fn insertion_sort_columns(columns: &mut [(i32, i32, u32)]) -> bool {
    let limit = 8 * columns.len() + 64;
    let mut moves = 0;
    for i in 1..columns.len() {
        let x = columns[i];
        let mut j = i;
        while j > 0 && x < columns[j - 1] {
            columns[j] = columns[j - 1];
            j -= 1;
            moves += 1;
        }
        columns[j] = x;
        if moves > limit {
            return false;
        }
    }
    true
}

/// Downwash sums of the drones at places `first..first + out.len()` of the sorted `columns`
/// (`state`: their positions and thrusts in the same order).
fn downwash_chunk(
    columns: &[(i32, i32, u32)],
    state: &[(Vec3, f32)],
    drones: &[Drone],
    top_z: f32,
    first: usize,
    out: &mut [DownwashSum],
) {
    let rotor_area = core::f32::consts::PI * ROTOR_RADIUS_M * ROTOR_RADIUS_M;
    // One cursor per neighbouring column x − 1, x, x + 1: the first place at or after
    // `(gx, cy − 1)`. All three only grow along the sorted table, so any earlier value is a valid
    // start for the walk.
    let mut cursor = [0usize; 3];
    let mut cursor_valid = false;
    for (k, sum) in out.iter_mut().enumerate() {
        let k = first + k;
        let (cx, cy, j) = columns[k];
        let pj = state[k].0;
        if top_z - pj.z < DOWNWASH_MIN_DZ_M {
            // Nobody high enough above: no sum. The cursors stay valid: they only move forward.
            *sum = DownwashSum::default();
            continue;
        }
        let mut rotors_w: Option<[Vec3; 4]> = None;
        let (mut force, mut torque_w) = (0.0f32, Vec3::ZERO);
        let mut any = false;
        let y_lo = cy.saturating_sub(1);
        let y_hi = cy.saturating_add(1);
        for (o, gx) in [cx.saturating_sub(1), cx, cx.saturating_add(1)]
            .into_iter()
            .enumerate()
        {
            let lo = if !cursor_valid {
                columns.partition_point(|&(x, y, _)| (x, y) < (gx, y_lo))
            } else {
                let mut lo = cursor[o];
                while lo < columns.len() && (columns[lo].0, columns[lo].1) < (gx, y_lo) {
                    lo += 1;
                }
                lo
            };
            cursor[o] = lo;
            for (&(x, y, _), &(pu, t)) in columns[lo..].iter().zip(&state[lo..]) {
                if x != gx || y > y_hi {
                    break;
                }
                let d = pu - pj;
                if !(DOWNWASH_MIN_DZ_M..=DOWNWASH_MAX_DZ_M).contains(&d.z) {
                    continue;
                }
                if t <= 0.0 {
                    continue;
                }
                let s = DOWNWASH_WIDTH0_M + DOWNWASH_SPREAD * d.z;
                let reach = 3.0 * s + 0.05;
                if d.x * d.x + d.y * d.y > reach * reach {
                    continue;
                }
                let rotors = rotors_w.get_or_insert_with(|| {
                    let lower = &drones[j as usize];
                    let q = lower.world_from_body;
                    lower.rotor_positions_b().map(|r| q.rotate(r))
                });
                let inv_s2 = 1.0 / (s * s);
                // Momentum flux through each rotor disc: T·A/(π s²)·exp(−r²/s²).
                let peak = t * rotor_area * inv_s2 * core::f32::consts::FRAC_1_PI;
                for r in rotors.iter() {
                    let dx = pj.x + r.x - pu.x;
                    let dy = pj.y + r.y - pu.y;
                    let f = peak * libm::expf(-(dx * dx + dy * dy) * inv_s2);
                    force += f;
                    // r × (0, 0, −f)
                    torque_w += Vec3::new(-r.y * f, r.x * f, 0.0);
                }
                any = true;
            }
        }
        cursor_valid = true;
        *sum = DownwashSum {
            force_n: force,
            torque_w,
            any,
        };
    }
}

/// Steps one island's drones together through the plan, with pair forces every physics step.
fn step_island(members: &mut [&mut Drone], pairs: &[(u32, u32)], env: &Env, plan: &StepPlan) {
    let mut forces = vec![Vec3::ZERO; members.len()];
    let mut touching = vec![false; members.len()];
    for k in 0..plan.len {
        forces.iter_mut().for_each(|f| *f = Vec3::ZERO);
        touching.iter_mut().for_each(|t| *t = false);
        for &(a, b) in pairs {
            let (a, b) = (a as usize, b as usize);
            if let Some(f) = pair_force(members[a], members[b]) {
                forces[b] += f;
                forces[a] -= f;
                touching[a] = true;
                touching[b] = true;
            }
        }
        for ((d, f), t) in members.iter_mut().zip(&forces).zip(&touching) {
            d.drone_contact = *t;
            d.step_once(env, plan, k, *f);
        }
    }
}
