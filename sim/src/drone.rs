//! One simulated drone: rigid body, motors, battery, IMU, mocap, surface contacts, pushes, and
//! its firmware in the loop. Everything per drone lives in one struct (array of structs), so a
//! thread steps a drone for a whole firmware tick with its state hot in cache.
//!
//! Order inside one physics step `s` (time `s·dt`): mocap sample (if a mocap frame falls on `s`),
//! firmware tick (if `s` is a tick: sensors read the state at `s·dt`, the PWM is held until the
//! next tick), then forces from the state at `s·dt` and integration to `(s+1)·dt`.

use crate::battery::Battery;
use crate::config::{DroneSpawn, WorldConfig};
use crate::constants::*;
use crate::flight_computer::FlightComputerSlot;
use crate::lanes::{M4, R4, blend};
use crate::motor::body_torque_arm_nm;
use crate::noise::{Ziggurat, normals6};
use crate::sensors::{ImuState, MocapState, SensorEnv};
use crate::world::PlantTruth;
use crate::{BoxObstacle, MassModel};
use rand::Rng;
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use swarmdeck_firmware::crtp::CrtpDrone;
use swarmdeck_firmware::math::{Quat, Vec3};
use swarmdeck_firmware::{Event, MocapPose, PowerSample, TickInput};
use swarmdeck_protocol::Uplink;
use swarmdeck_protocol::localization::Localization;

/// Everything the drones share, read-only during a step: precomputed constants of the config.
#[derive(Clone, Debug)]
pub(crate) struct Env {
    pub dt_s: f32,
    pub tick_s: f32,
    pub power_coeff: f32,
    pub r_int_ohm: f32,
    pub electronics_a: f32,
    pub inv_capacity_as: f32,
    pub voltage_noise: f32,
    pub current_noise: f32,
    /// IMU, mocap and pose-radio constants.
    pub sensors: SensorEnv,
    pub mocap_from_world: Quat,
    pub mocap_tilted: bool,
    pub aero_drag: bool,
    pub wind_force_n: Vec3,
    pub boxes: Vec<BoxObstacle>,
    pub zig: Ziggurat,
    /// Mocap poses reach the firmware as CRTP ext-pose packets (bytes through
    /// [`CrtpDrone::receive`]) instead of directly.
    pub mocap_over_crtp: bool,
    /// Mocap poses are published to an outside ground station ([`crate::MocapLink::External`]):
    /// they wait in each drone's queue for [`crate::World::pop_mocap_frame`], the drone gets
    /// poses only from CRTP packets sent to it, and there is no pose radio.
    pub mocap_external: bool,
    /// Physics steps per mocap frame (frame number = step / this).
    pub mocap_div: u64,
    // --- plant and aerodynamics (issue 9) ---
    /// Cheeseman–Bennett ground effect on.
    pub ground_effect: bool,
}

impl Env {
    pub fn new(c: &WorldConfig) -> Self {
        let dt = 1.0 / c.physics_hz as f32;
        let axis = c.mocap.tilt_axis.try_normalize().unwrap_or(Vec3::X);
        Self {
            dt_s: dt,
            tick_s: 1.0 / crate::config::FIRMWARE_HZ as f32,
            power_coeff: crate::motor::power_coefficient(
                0.033,
                c.battery.hover_current_a,
                c.battery.electronics_current_a,
            ),
            r_int_ohm: c.battery.internal_resistance_ohm,
            electronics_a: c.battery.electronics_current_a,
            inv_capacity_as: 1.0 / (c.battery.capacity_mah * 3.6),
            voltage_noise: c.battery.voltage_noise_v,
            current_noise: c.battery.current_noise_a,
            sensors: SensorEnv::new(c),
            mocap_from_world: Quat::from_axis_angle(axis, c.mocap.tilt_deg.to_radians()),
            mocap_tilted: c.mocap.tilt_deg != 0.0,
            aero_drag: c.env.rotor_drag,
            wind_force_n: c.env.extra_force_n,
            boxes: c.boxes.clone(),
            zig: Ziggurat::new(),
            mocap_over_crtp: false,
            mocap_external: false,
            mocap_div: u64::from((c.physics_hz / c.mocap.rate_hz.max(1)).max(1)),
            ground_effect: c.env.ground_effect,
        }
    }
}

/// What to do in the next `len` physics steps starting at `s0`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StepPlan {
    pub s0: u64,
    pub len: u32,
    /// Bit `k` set: a firmware tick falls on step `s0 + k`.
    pub tick_mask: u64,
    /// Bit `k` set: a mocap frame is sampled at step `s0 + k`.
    pub mocap_mask: u64,
}

/// A scheduled push, in steps.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PushProfile {
    pub start_step: u64,
    pub end_step: u64,
    pub rad_per_step: f32,
    pub force_n: Vec3,
    /// Application point relative to the centre of mass [m], body frame (zero: no torque).
    pub point_body_m: Vec3,
}

/// Feet then top points.
const CONTACT_POINTS_ALL: [Vec3; 8] = [
    FOOT_POINTS_BODY_M[0],
    FOOT_POINTS_BODY_M[1],
    FOOT_POINTS_BODY_M[2],
    FOOT_POINTS_BODY_M[3],
    TOP_POINTS_BODY_M[0],
    TOP_POINTS_BODY_M[1],
    TOP_POINTS_BODY_M[2],
    TOP_POINTS_BODY_M[3],
];

/// Not in any island.
pub(crate) const NO_ISLAND: u32 = u32::MAX;

/// One drone.
#[derive(Clone, Debug)]
pub(crate) struct Drone {
    pub pos: Vec3,
    pub vel: Vec3,
    pub world_from_body: Quat,
    pub omega: Vec3,
    /// Lagged effective PWM per motor (∝ rotor speed).
    pub motor_state: [f32; 4],
    pub thrust_n: [f32; 4],
    /// PWM held since the last firmware tick.
    pub pwm: [u16; 4],
    /// Effective PWM target per motor, `pwm·V_bat/3.7`, set at each tick.
    motor_target: [f32; 4],
    thrust_gain: [f32; 4],
    pub mass_kg: f32,
    inv_mass: f32,
    k_foot: f32,
    c_foot: f32,
    pub battery: Battery,
    thrust_total_n: f32,
    /// Sum of all non-gravity forces except thrust in the last step [N], world frame.
    f_other_w: Vec3,
    pub floor_contact: bool,
    pub box_contact: Option<u16>,
    pub drone_contact: bool,
    pub contact_normal_n: f32,
    pub contact_force_w: Vec3,
    pub first_box_contact_step: Option<u64>,
    near_box: bool,
    pub pushes: Vec<PushProfile>,
    rng: Xoshiro256PlusPlus,
    body_from_marker: Quat,
    marker_is_body: bool,
    /// IMU biases, rotor phases, delay line.
    imu: ImuState,
    /// Mocap frames in flight and the occlusion burst.
    mocap: MocapState,
    /// The firmware and its CRTP services.
    pub crtp: CrtpDrone,
    /// Mocap poses refused by the firmware's CRTP side (mocap over CRTP only).
    pub mocap_refused: u32,
    pub motor_override: Option<[u16; 4]>,
    /// A second flight computer that flies this drone instead of its own firmware's output.
    pub flight_computer: FlightComputerSlot,
    /// Every mocap frame of this drone is lost (a test hook: covered markers).
    pub mocap_occluded: bool,
    pub last_input: TickInput,
    pub events: Vec<(u64, Event)>,
    pub island: u32,
    // --- plant truth and aerodynamics (issue 9) ---
    /// This drone's drawn physical truth.
    pub plant: PlantTruth,
    inertia: Vec3,
    inv_inertia: Vec3,
    /// Motor lag factors `exp(−dt/τ)` speeding up and slowing down.
    keep_up: f32,
    keep_down: f32,
    /// Roll/pitch torque arm `L·cos 45°` [m].
    torque_arm_m: f32,
    /// Rotor discs relative to the centre of mass, body frame [m], M1..M4.
    rotor_b: [Vec3; 4],
    /// Contacts are checked below this height of the centre of mass [m].
    contact_reach_m: f32,
    /// Height of the surface under the drone [m] (floor or a box top), refreshed every 10 ms.
    pub ground_z_m: f32,
    /// Gust velocity [m/s], world frame (Dryden state).
    pub gust_m_s: Vec3,
    /// Air velocity at the drone, mean wind plus gust [m/s], world frame, held between refreshes.
    pub air_w: Vec3,
    /// Downwash of the drones above [N], world frame, held between refreshes.
    pub downwash_force_w: Vec3,
    /// Torque of that downwash about the centre of mass [N·m], body frame.
    pub downwash_torque_b: Vec3,
    /// RNG stream of the gusts (apart from the sensors' stream: gusts on or off do not change
    /// the sensor noise).
    pub aero_rng: Xoshiro256PlusPlus,
}

/// Steps every island-free drone of `drones` through the plan, one drone at a time (its state
/// stays in cache for the whole plan). Interleaving two drones step by step was measured: no gain.
pub(crate) fn run_solo(drones: &mut [Drone], env: &Env, plan: &StepPlan) {
    for d in drones.iter_mut().filter(|d| d.island == NO_ISLAND) {
        d.run(env, plan);
    }
}

/// The RNG stream of drone `index` under `seed`: independent of thread count and of the other
/// drones (SplitMix-style mixing of both, then Xoshiro's own SplitMix seeding).
pub(crate) fn drone_rng(seed: u64, index: usize) -> Xoshiro256PlusPlus {
    let mut z = seed
        ^ (index as u64)
            .wrapping_add(1)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    Xoshiro256PlusPlus::seed_from_u64(z ^ (z >> 31))
}

/// One value of `d` for this drone.
fn draw(rng: &mut Xoshiro256PlusPlus, d: crate::Draw) -> f32 {
    match d {
        crate::Draw::Fixed(v) => v,
        crate::Draw::Uniform { min, max } if max > min => rng.random_range(min..=max),
        crate::Draw::Uniform { min, .. } => min,
    }
}

/// Stream salts: each drone's plant draws and gusts come from their own streams.
const PLANT_STREAM: u64 = 0x504C_414E_545F_5452; // "PLANT_TR"
const AERO_STREAM: u64 = 0x4145_524F_5F47_5553; // "AERO_GUS"

/// Draws drone `index`'s physical truth from `config.plant` on its own RNG stream (independent of
/// thread count, of the other drones and of the sensor configuration).
pub(crate) fn draw_plant(config: &WorldConfig, index: usize) -> PlantTruth {
    let mut rng = drone_rng(config.seed ^ PLANT_STREAM, index);
    let p = &config.plant;
    let mass_kg = match p.mass {
        MassModel::Fixed(kg) => kg,
        MassModel::Uniform { min_kg, max_kg } => {
            if max_kg > min_kg {
                rng.random_range(min_kg..=max_kg)
            } else {
                min_kg
            }
        }
    };
    let thrust_scale = p.thrust_scale.map(|d| draw(&mut rng, d));
    let inertia_scale = draw(&mut rng, p.inertia_scale);
    let motor_tau_up_s = draw(&mut rng, p.motor_tau_up_s);
    let motor_tau_down_s = draw(&mut rng, p.motor_tau_down_s);
    let torque_per_thrust_m = draw(&mut rng, p.torque_per_thrust_m);
    let [cx, cy, cz] = p.com_offset_m.map(|d| draw(&mut rng, d));
    let arm_length_m = draw(&mut rng, p.arm_length_m);
    PlantTruth {
        mass_kg,
        inertia_kg_m2: INERTIA_KG_M2 * inertia_scale,
        motor_tau_up_s,
        motor_tau_down_s,
        thrust_scale,
        torque_per_thrust_m,
        com_offset_m: Vec3::new(cx, cy, cz),
        arm_length_m,
    }
}

/// Two noise scalars, σ `s1` and `s2` (no draw when both are 0).
#[inline]
fn normals2(rng: &mut Xoshiro256PlusPlus, zig: &Ziggurat, s1: f32, s2: f32) -> (f32, f32) {
    if s1 > 0.0 || s2 > 0.0 {
        let (a, b) = zig.pair(rng);
        (a * s1, b * s2)
    } else {
        (0.0, 0.0)
    }
}

/// `q ⊗ exp([0, ω·dt/2])`: the exact rotation of `Quat::integrate_body_rate`, computed more
/// cheaply on the hot path (constant reciprocals instead of divisions, and a Newton step for the
/// renormalisation instead of a square root and a division: exact to f32 rounding because the
/// product of two unit quaternions is unit to rounding). Large steps use the firmware's routine.
#[inline(always)]
pub(crate) fn integrate_attitude(q: Quat, omega_rad_s: Vec3, dt_s: f32) -> Quat {
    let half = omega_rad_s * (0.5 * dt_s);
    let a2 = half.norm_squared();
    if a2 >= 1e-2 || a2.is_nan() {
        return q.integrate_body_rate(omega_rad_s, dt_s);
    }
    // cos(a) and sin(a)/a by Taylor series; below a² = 1e-4 the fourth-order terms are under
    // 5e-10, far below f32 rounding, and are left out (a shorter dependency chain).
    let (c, s) = if a2 < 1e-4 {
        (1.0 - 0.5 * a2, 1.0 - a2 * (1.0 / 6.0))
    } else {
        (
            1.0 - a2 * (0.5 - a2 * (1.0 / 24.0)),
            1.0 - a2 * (1.0 / 6.0 - a2 * (1.0 / 120.0)),
        )
    };
    let p = q * Quat::new(c, half.x * s, half.y * s, half.z * s);
    let n2 = p.norm_squared();
    if (n2 - 1.0).abs() < 1e-3 {
        p * (1.5 - 0.5 * n2)
    } else {
        p.normalize_or_identity()
    }
}

/// Components below 1e-12 set to zero. A drone at rest on its feet has rates and speeds that
/// decay exponentially towards zero, and with them its attitude's tilt components; left alone
/// they reach the subnormal range, where x86 float arithmetic is many times slower (measured: a
/// resting drone cost twice a flying one). 1e-12 m/s, rad/s or rad is far below anything physical.
#[inline]
fn flush_tiny(v: Vec3) -> Vec3 {
    let f = |x: f32| if x.abs() < 1e-12 { 0.0 } else { x };
    Vec3::new(f(v.x), f(v.y), f(v.z))
}

/// `v` scaled down to norm `limit` if longer (the square root only when it is).
#[inline]
fn guard_norm(v: Vec3, limit: f32) -> Vec3 {
    if v.norm_squared() > limit * limit {
        v.clamp_norm(limit)
    } else {
        v
    }
}

impl Drone {
    pub fn new(config: &WorldConfig, spawn: &DroneSpawn, index: usize) -> Self {
        let mut rng = drone_rng(config.seed, index);
        let plant = draw_plant(config, index);
        let (mass_kg, thrust_gain) = (plant.mass_kg, plant.thrust_scale);
        // Sensor draws (constant IMU biases, rotor phases) on the drone's main stream.
        let imu = ImuState::new(config, &mut rng);
        let wn = CONTACT_OMEGA_N_RAD_S;
        let b = &config.battery;
        Self {
            pos: spawn.position_m,
            vel: Vec3::ZERO,
            world_from_body: Quat::from_yaw(spawn.yaw_rad),
            omega: Vec3::ZERO,
            motor_state: [0.0; 4],
            thrust_n: [0.0; 4],
            pwm: [0; 4],
            motor_target: [0.0; 4],
            thrust_gain,
            mass_kg,
            inv_mass: 1.0 / mass_kg,
            k_foot: mass_kg * wn * wn / 4.0,
            c_foot: CONTACT_DAMPING_RATIO * 2.0 * mass_kg * wn / 4.0,
            battery: Battery::new(
                b.initial_soc,
                b.electronics_current_a,
                b.internal_resistance_ohm,
            ),
            thrust_total_n: 0.0,
            // Starts in equilibrium if spawned at rest on a surface: the first IMU sample reads +g.
            f_other_w: if spawn.position_m.z <= FOOT_DEPTH_M {
                Vec3::Z * (mass_kg * GRAVITY_M_S2)
            } else {
                Vec3::ZERO
            },
            floor_contact: false,
            box_contact: None,
            drone_contact: false,
            contact_normal_n: 0.0,
            contact_force_w: Vec3::ZERO,
            first_box_contact_step: None,
            near_box: !config.boxes.is_empty(),
            pushes: Vec::new(),
            rng,
            body_from_marker: spawn.body_from_marker.normalize_or_identity(),
            marker_is_body: spawn.body_from_marker.normalize_or_identity() == Quat::IDENTITY,
            imu,
            mocap: MocapState::new(),
            // The radio id (packed poses) is the index's low byte.
            crtp: CrtpDrone::new(spawn.params, index as u8),
            mocap_refused: 0,
            motor_override: None,
            flight_computer: FlightComputerSlot::default(),
            mocap_occluded: false,
            last_input: TickInput::default(),
            events: Vec::new(),
            island: NO_ISLAND,
            plant,
            inertia: plant.inertia_kg_m2,
            inv_inertia: Vec3::new(
                1.0 / plant.inertia_kg_m2.x,
                1.0 / plant.inertia_kg_m2.y,
                1.0 / plant.inertia_kg_m2.z,
            ),
            keep_up: libm::expf(-1.0 / (config.physics_hz as f32 * plant.motor_tau_up_s)),
            keep_down: libm::expf(-1.0 / (config.physics_hz as f32 * plant.motor_tau_down_s)),
            torque_arm_m: plant.arm_length_m * core::f32::consts::FRAC_1_SQRT_2,
            rotor_b: rotor_positions_b(&plant),
            contact_reach_m: FOOT_REACH_M + 1e-3 + plant.com_offset_m.norm(),
            ground_z_m: 0.0,
            gust_m_s: Vec3::ZERO,
            air_w: config.env.wind_m_s,
            downwash_force_w: Vec3::ZERO,
            downwash_torque_b: Vec3::ZERO,
            aero_rng: drone_rng(config.seed ^ AERO_STREAM, index),
        }
    }

    /// Total thrust of the latest step [N].
    pub fn thrust_total_n(&self) -> f32 {
        self.thrust_total_n
    }

    /// Rotor disc centres relative to the centre of mass, body frame [m], M1..M4.
    pub fn rotor_positions_b(&self) -> &[Vec3; 4] {
        &self.rotor_b
    }

    /// One Dryden gust step of `dt_s` [s] (first-order shaping filter per axis, exact
    /// discretisation; correlation time `L/V` with `V` the airspeed, at least
    /// [`GUST_MIN_AIRSPEED_M_S`]), then the held air velocity `mean + gust`. `start`: draw the
    /// gust from its stationary distribution instead.
    pub fn update_gust(
        &mut self,
        zig: &Ziggurat,
        mean_w: Vec3,
        sigma: f32,
        dt_s: f32,
        start: bool,
    ) {
        if sigma <= 0.0 {
            self.gust_m_s = Vec3::ZERO;
            self.air_w = mean_w;
            return;
        }
        let (a, b) = zig.pair(&mut self.aero_rng);
        let (c, _) = zig.pair(&mut self.aero_rng);
        let n = Vec3::new(a, b, c);
        if start {
            self.gust_m_s = n * sigma;
        } else {
            let v = (mean_w - self.vel).norm().max(GUST_MIN_AIRSPEED_M_S);
            let kxy = libm::expf(-dt_s * v / GUST_LENGTH_XY_M);
            let kz = libm::expf(-dt_s * v / GUST_LENGTH_Z_M);
            let sxy = sigma * libm::sqrtf(1.0 - kxy * kxy);
            let sz = sigma * libm::sqrtf(1.0 - kz * kz);
            let g = self.gust_m_s;
            self.gust_m_s = Vec3::new(
                g.x * kxy + n.x * sxy,
                g.y * kxy + n.y * sxy,
                g.z * kz + n.z * sz,
            );
        }
        self.air_w = mean_w + self.gust_m_s;
    }

    /// Steps this (island-free) drone through a whole plan.
    #[inline]
    pub fn run(&mut self, env: &Env, plan: &StepPlan) {
        self.drone_contact = false;
        for k in 0..plan.len {
            self.step_once(env, plan, k, Vec3::ZERO);
        }
    }

    /// Physics step `plan.s0 + k`, with an extra force `ext_w` [N] (drone–drone contact).
    #[inline]
    pub fn step_once(&mut self, env: &Env, plan: &StepPlan, k: u32, ext_w: Vec3) {
        let step = plan.s0 + u64::from(k);
        if (plan.mocap_mask >> k) & 1 == 1 {
            self.mocap_sample(env, step);
        }
        if (plan.tick_mask >> k) & 1 == 1 {
            self.firmware_tick(env, step);
        }
        self.physics_step(env, step, ext_w);
    }

    /// The oldest mocap frame published to the outside that has arrived by `step`
    /// ([`crate::MocapLink::External`]), with its frame number.
    pub fn pop_external_mocap(&mut self, step: u64) -> Option<(MocapPose, u32)> {
        self.mocap.pop_due(step)
    }

    fn mocap_sample(&mut self, env: &Env, step: u64) {
        if self.mocap_occluded {
            return;
        }
        // Occlusion bursts (and, drawn with them, whether this frame is an outlier).
        let se = &env.sensors;
        let (occluded, outlier) = self.mocap.occluded_or_outlier(se, &mut self.rng);
        if occluded {
            return;
        }
        // Identity marker rotation and zero tilt are skipped: bit-identical (rotating by the
        // identity quaternion is exact) and cheaper.
        let world_from_marker = if self.marker_is_body {
            self.world_from_body
        } else {
            self.world_from_body * self.body_from_marker
        };
        let (mut position_m, mut mocap_from_marker) = if env.mocap_tilted {
            (
                env.mocap_from_world.rotate(self.pos),
                env.mocap_from_world * world_from_marker,
            )
        } else {
            (self.pos, world_from_marker)
        };
        let (dp, dtheta) = normals6(
            &mut self.rng,
            &env.zig,
            se.mocap_pos_noise,
            se.mocap_rot_noise,
        );
        position_m += dp;
        if se.mocap_rot_noise > 0.0 {
            mocap_from_marker = integrate_attitude(mocap_from_marker, dtheta, 1.0);
        }
        if outlier {
            position_m += MocapState::outlier_offset(se, &mut self.rng, &env.zig);
        }
        // The ground station broadcasts it: the radio may lose it, or delays it (or, published
        // to an outside ground station, it arrives there after the mocap's latency).
        self.mocap.send(
            se,
            &mut self.rng,
            step,
            (step / env.mocap_div) as u32,
            MocapPose {
                position_m,
                mocap_from_marker,
            },
            env.mocap_external,
        );
    }

    /// The ground station's part: one mocap pose as an ext-pose packet, in bytes, to the
    /// drone's CRTP side.
    #[inline(never)]
    fn send_pose_over_crtp(&mut self, pose: MocapPose) {
        let q = pose.mocap_from_marker;
        let packet = Uplink::Localization(Localization::ExtPose {
            pos_m: pose.position_m.to_array(),
            quat_xyzw: [q.x, q.y, q.z, q.w],
        })
        .encode();
        let (bytes, len) = packet.to_bytes();
        if self.crtp.receive(bytes.get(..len).unwrap_or(&[])).is_err() {
            self.mocap_refused = self.mocap_refused.saturating_add(1);
        }
    }

    fn firmware_tick(&mut self, env: &Env, step: u64) {
        let mut pose = None;
        // Published to the outside, frames wait for the caller instead.
        while !env.mocap_external
            && let Some((p, _)) = self.mocap.pop_due(step)
        {
            if env.mocap_over_crtp {
                self.send_pose_over_crtp(p);
            } else {
                pose = Some(p);
            }
        }
        let q = self.world_from_body;
        let specific_force =
            (Vec3::Z * self.thrust_total_n + q.inverse_rotate(self.f_other_w)) * self.inv_mass;
        let imu = self.imu.sample(
            &env.sensors,
            &mut self.rng,
            &env.zig,
            self.omega,
            specific_force,
            &self.motor_state,
        );
        let (v_noise, i_noise) = normals2(
            &mut self.rng,
            &env.zig,
            env.voltage_noise,
            env.current_noise,
        );
        let power = PowerSample {
            battery_v: self.battery.loaded_v + v_noise,
            current_a: self.battery.current_a + i_noise,
        };
        // Over CRTP the firmware gets what the CRTP side received since the previous tick
        // (the mocap's packets, and any a client sent).
        let fed = if env.mocap_over_crtp {
            self.crtp.pending_pose()
        } else {
            pose
        };
        let out = self.crtp.tick_with_pose(imu, power, pose);
        let input = TickInput {
            imu,
            power,
            pose: fed,
        };
        let fw = self.crtp.firmware_mut();
        let flown = match self.flight_computer.get_mut() {
            Some(fc) => {
                let flown = fc.tick(&input, &out);
                if fc.reports_events() {
                    // The drone's events are those of the code that flies it.
                    while fw.pop_event().is_some() {}
                    while let Some(e) = fc.pop_event() {
                        self.events.push((step, e));
                    }
                }
                flown
            }
            None => out,
        };
        while let Some(e) = fw.pop_event() {
            self.events.push((step, e));
        }
        self.pwm = self.motor_override.unwrap_or(flown.pwm);
        self.last_input = input;
        // The battery is updated at the tick rate (its voltage moves by mV over a tick), for the
        // whole coming tick, from the motor thrusts now: momentum-theory power `c·T^1.5` per motor.
        let t_pow: f32 = self.thrust_n.iter().map(|&t| t * t.sqrt()).sum();
        self.battery.refresh_ocv();
        self.battery.draw(
            env.power_coeff * t_pow,
            env.electronics_a,
            env.r_int_ohm,
            env.inv_capacity_as,
            env.tick_s,
        );
        // Effective PWM the motors head for until the next tick (the battery voltage is held
        // over the tick too).
        let v_scale = self.battery.loaded_v * (1.0 / PWM_REF_V);
        self.motor_target = self.pwm.map(|p| f32::from(p) * v_scale);
        if !env.boxes.is_empty() {
            let reach = FOOT_REACH_M + self.vel.norm() * env.tick_s + 0.01;
            let p = self.pos;
            self.near_box = env.boxes.iter().any(|b| {
                p.x > b.min_m.x - reach
                    && p.x < b.max_m.x + reach
                    && p.y > b.min_m.y - reach
                    && p.y < b.max_m.y + reach
                    && p.z > b.min_m.z - reach
                    && p.z < b.max_m.z + reach
            });
        }
        if !self.pushes.is_empty() {
            self.pushes.retain(|p| p.end_step > step);
        }
    }

    #[inline]
    fn physics_step(&mut self, env: &Env, step: u64, ext_w: Vec3) {
        let dt = env.dt_s;
        let q = self.world_from_body;
        // Motors: lag of the effective PWM, thrust and rotor speed from Förster's fits
        // (`lag_step`, `thrust_from_pwm_n`, `rotor_speed_rad_s` lane by lane, as 4-wide vectors
        // with blends instead of branches); the speed sum runs M1..M4 from zero.
        let (state, target) = (R4(self.motor_state), R4(self.motor_target));
        // Asymmetric lag: τ_up while the rotor speeds up, τ_down while it slows.
        let speeding_up = M4::from_fn(|i| target.0[i] > state.0[i]);
        let keep = blend(
            speeding_up,
            R4::splat(self.keep_up),
            R4::splat(self.keep_down),
        );
        let s = target + (state - target) * keep;
        let stopped = M4::from_fn(|i| target.0[i] <= 0.0) & M4::from_fn(|i| s.0[i] < 1.0);
        let s = blend(stopped, R4::splat(0.0), s);
        self.motor_state = s.0;
        let running = M4::from_fn(|i| s.0[i] > 0.0);
        let fit = (s * THRUST_FIT_A + R4::splat(THRUST_FIT_B)) * s + R4::splat(THRUST_FIT_C);
        let mut thrust = (R4(self.thrust_gain) * blend(running, fit, R4::splat(0.0))).0;
        let speed = blend(
            running,
            s * SPEED_FIT_A + R4::splat(SPEED_FIT_B),
            R4::splat(0.0),
        )
        .0;
        let speed_sum = 0.0 + speed[0] + speed[1] + speed[2] + speed[3];
        // Ground effect: only near a surface (the refresh keeps the surface height).
        if env.ground_effect && self.pos.z - self.ground_z_m < GROUND_EFFECT_MAX_HEIGHT_M {
            self.ground_effect(q, &mut thrust);
        }
        self.thrust_n = thrust;
        let thrust_total = thrust[0] + thrust[1] + thrust[2] + thrust[3];
        let c = self.plant.com_offset_m;
        let [tx, ty, tz] = body_torque_arm_nm(
            &thrust,
            self.torque_arm_m,
            self.plant.torque_per_thrust_m,
            (c.x, c.y),
        );
        let mut torque_b = Vec3::new(tx, ty, tz) + self.downwash_torque_b;

        // Non-gravity forces other than thrust [N], world frame.
        let mut f_other = env.wind_force_n + ext_w + self.downwash_force_w;
        // Body z axis in the world (thrust direction).
        let z_body = q.z_axis();
        if env.aero_drag && speed_sum > 0.0 {
            // gym-pybullet-drones rotor drag, in body axes: F_b = −Σω · diag(k_xy, k_xy, k_z) v_b.
            // In the world frame that matrix is `k_xy·I + (k_z − k_xy)·z zᵀ` with z the body z
            // axis: the same force without rotating v in and F out.
            // Air velocity relative to the drone: the wind acts through the rotor drag.
            let v = self.vel - self.air_w;
            let f = v * DRAG_COEFF_XY + z_body * ((DRAG_COEFF_Z - DRAG_COEFF_XY) * z_body.dot(v));
            f_other += f * (-speed_sum);
        }
        if !self.pushes.is_empty() {
            for p in &self.pushes {
                if step >= p.start_step && step < p.end_step {
                    let phase = (step - p.start_step) as f32 * p.rad_per_step;
                    let f = p.force_n * libm::sinf(phase);
                    f_other += f;
                    if p.point_body_m != Vec3::ZERO {
                        torque_b += p.point_body_m.cross(q.inverse_rotate(f));
                    }
                }
            }
        }
        self.floor_contact = false;
        self.box_contact = None;
        self.contact_normal_n = 0.0;
        self.contact_force_w = Vec3::ZERO;
        if self.pos.z < self.contact_reach_m || self.near_box {
            let (f, tau_w) = self.surface_contacts(env, step);
            self.contact_force_w = f;
            f_other += f;
            torque_b += q.inverse_rotate(tau_w);
        }

        // Rotation: J ω̇ = (J ω) × ω + τ, semi-implicit; exact quaternion step with the new ω.
        let jw = self.omega.mul_elem(self.inertia);
        let omega_dot = (jw.cross(self.omega) + torque_b).mul_elem(self.inv_inertia);
        let omega = flush_tiny(guard_norm(
            self.omega + omega_dot * dt,
            BODY_RATE_GUARD_RAD_S,
        ));
        let q_next = integrate_attitude(q, omega, dt);
        let f = |x: f32| if x.abs() < 1e-12 { 0.0 } else { x };
        let q_next = Quat::new(q_next.w, f(q_next.x), f(q_next.y), f(q_next.z));

        // Translation: m p̈ = −m g e3 + R (T e3) + f, semi-implicit Euler.
        let acc = (z_body * thrust_total + f_other) * self.inv_mass - Vec3::Z * GRAVITY_M_S2;
        let vel = flush_tiny(guard_norm(self.vel + acc * dt, SPEED_GUARD_M_S));
        let pos = self.pos + vel * dt;
        // One test for all: a sum of finite numbers is finite (or overflows, which is garbage
        // too); on anything else every vector is cleaned (the attitude already is).
        let check = omega.x + omega.y + omega.z + vel.x + vel.y + vel.z;
        let check = check + pos.x + pos.y + pos.z + f_other.x + f_other.y + f_other.z;
        if check.is_finite() {
            (self.omega, self.vel, self.pos, self.f_other_w) = (omega, vel, pos, f_other);
        } else {
            self.omega = omega.finite_or_zero();
            self.vel = vel.finite_or_zero();
            self.pos = pos.finite_or_zero();
            self.f_other_w = f_other.finite_or_zero();
        }
        self.world_from_body = q_next;
        self.thrust_total_n = thrust_total;
    }

    /// Spring-damper contacts of the feet (and, when tilted far, the top points) against the floor and every box: total force [N] and
    /// torque about the centre of mass [N·m], both world frame.
    fn surface_contacts(&mut self, env: &Env, step: u64) -> (Vec3, Vec3) {
        // Rotation matrix columns (body axes in the world) once, instead of a quaternion
        // rotation per point.
        let Quat { w, x, y, z } = self.world_from_body;
        let c0 = Vec3::new(
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y + w * z),
            2.0 * (x * z - w * y),
        );
        let c1 = Vec3::new(
            2.0 * (x * y - w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z + w * x),
        );
        let c2 = Vec3::new(
            2.0 * (x * z + w * y),
            2.0 * (y * z - w * x),
            1.0 - 2.0 * (x * x + y * y),
        );
        let omega_w = c0 * self.omega.x + c1 * self.omega.y + c2 * self.omega.z;
        // Contact points are fixed to the frame; their arms are taken about the true centre of
        // mass.
        let com = self.plant.com_offset_m;
        let com_w = c0 * com.x + c1 * com.y + c2 * com.z;
        let mut force = Vec3::ZERO;
        let mut torque = Vec3::ZERO;
        // Top points only when tilted past 70° (body z·world z < cos 70°).
        let points: &[Vec3] = if c2.z < 0.342 {
            &CONTACT_POINTS_ALL
        } else {
            &FOOT_POINTS_BODY_M
        };
        for &foot in points {
            let r = c0 * foot.x + c1 * foot.y + c2 * foot.z - com_w;
            let p = self.pos + r;
            if p.z < 0.0 {
                let v = self.vel + omega_w.cross(r);
                let f = self.foot_force(Vec3::Z, -p.z, v);
                force += f;
                torque += r.cross(f);
                self.floor_contact = true;
            }
            if self.near_box {
                for (bi, b) in env.boxes.iter().enumerate() {
                    if let Some((n, depth)) = box_penetration(p, b) {
                        let v = self.vel + omega_w.cross(r);
                        let f = self.foot_force(n, depth, v);
                        force += f;
                        torque += r.cross(f);
                        if self.box_contact.is_none() {
                            self.box_contact = Some(bi as u16);
                        }
                        if self.first_box_contact_step.is_none() {
                            self.first_box_contact_step = Some(step);
                        }
                    }
                }
            }
        }
        (force, torque)
    }

    /// Cheeseman–Bennett gain on each rotor's thrust from its height above the surface below
    /// (the floor or the box top the refresh found). Not for a drone tilted past 60°.
    #[inline(never)]
    fn ground_effect(&self, q: Quat, thrust: &mut [f32; 4]) {
        let Quat { w, x, y, z } = q;
        // Third row of the rotation matrix: world z of body vectors.
        let row = Vec3::new(
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        );
        if row.z < 0.5 {
            return;
        }
        let h = self.pos.z - self.ground_z_m;
        for (t, r) in thrust.iter_mut().zip(&self.rotor_b) {
            *t *= ground_effect_gain(h + row.dot(*r));
        }
    }

    /// Force on one foot [N]: normal spring-damper (never pulling), friction damper capped at `μN`.
    #[inline]
    fn foot_force(&mut self, n: Vec3, depth: f32, v: Vec3) -> Vec3 {
        let vn = v.dot(n);
        let f_n = (self.k_foot * depth - self.c_foot * vn).max(0.0);
        self.contact_normal_n += f_n;
        let vt = v - n * vn;
        let mut ft = vt * (-FRICTION_DAMPING_N_S_M);
        let cap = FRICTION_COEFFICIENT * f_n;
        let ft2 = ft.norm_squared();
        if ft2 > cap * cap {
            ft = if ft2 > 0.0 {
                ft * (cap / ft2.sqrt())
            } else {
                Vec3::ZERO
            };
        }
        n * f_n + ft
    }
}

/// Rotor disc centres relative to the true centre of mass, body frame [m], M1 front-right
/// (+x, −y), M2 back-right, M3 back-left, M4 front-left, at `L·cos 45°` along x and y.
fn rotor_positions_b(p: &PlantTruth) -> [Vec3; 4] {
    let a = p.arm_length_m * core::f32::consts::FRAC_1_SQRT_2;
    let c = p.com_offset_m;
    [(1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
        .map(|(sx, sy)| Vec3::new(sx * a - c.x, sy * a - c.y, ROTOR_HEIGHT_BODY_M - c.z))
}

/// If `p` is inside box `b`: the outward normal of the face of least penetration and the depth.
#[inline]
pub(crate) fn box_penetration(p: Vec3, b: &BoxObstacle) -> Option<(Vec3, f32)> {
    let inside = p.x > b.min_m.x
        && p.x < b.max_m.x
        && p.y > b.min_m.y
        && p.y < b.max_m.y
        && p.z > b.min_m.z
        && p.z < b.max_m.z;
    if !inside {
        return None;
    }
    let faces = [
        (b.max_m.z - p.z, Vec3::Z),
        (p.z - b.min_m.z, -Vec3::Z),
        (b.max_m.x - p.x, Vec3::X),
        (p.x - b.min_m.x, -Vec3::X),
        (b.max_m.y - p.y, Vec3::Y),
        (p.y - b.min_m.y, -Vec3::Y),
    ];
    let mut best = faces[0];
    for f in &faces[1..] {
        if f.0 < best.0 {
            best = *f;
        }
    }
    Some((best.1, best.0))
}

/// Spring-damper force on drone `b` from drone `a` [N] (the opposite acts on `a`): spheres of
/// radius [`DRONE_RADIUS_M`], never pulling.
#[inline]
pub(crate) fn pair_force(a: &Drone, b: &Drone) -> Option<Vec3> {
    let d = b.pos - a.pos;
    let dist2 = d.norm_squared();
    let reach = 2.0 * DRONE_RADIUS_M;
    if dist2 >= reach * reach {
        return None;
    }
    let dist = dist2.sqrt();
    let n = d.try_normalize().unwrap_or(Vec3::Z);
    let vn = (b.vel - a.vel).dot(n);
    let f =
        (DRONE_CONTACT_STIFFNESS_N_M * (reach - dist) - DRONE_CONTACT_DAMPING_N_S_M * vn).max(0.0);
    Some(n * f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn unit_quaternion() -> impl Strategy<Value = Quat> {
        (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)
            .prop_filter_map("non-degenerate", |(w, x, y, z)| {
                Quat::new(w, x, y, z).try_normalize()
            })
    }

    /// Standard deviation and autocorrelation at `lag` samples of a series.
    fn stats(x: &[f32], lag: usize) -> (f64, f64) {
        let n = x.len() as f64;
        let mean = x.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        let var = x
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / n;
        let cov = x
            .iter()
            .zip(&x[lag..])
            .map(|(&a, &b)| (f64::from(a) - mean) * (f64::from(b) - mean))
            .sum::<f64>()
            / (n - lag as f64);
        (var.sqrt(), cov / var)
    }

    #[test]
    fn gusts_have_the_dryden_variance_and_correlation_time() {
        let mut config = WorldConfig::default();
        let sigma = 0.5;
        let wind = Vec3::new(2.0, 0.0, 0.0);
        config.env.gust_m_s = sigma;
        let mut d = Drone::new(&config, &DroneSpawn::on_ground(0.0, 0.0), 0);
        let zig = Ziggurat::new();
        let dt = 0.01;
        d.update_gust(&zig, wind, sigma, dt, true);
        let (mut gx, mut gz) = (Vec::new(), Vec::new());
        for _ in 0..400_000 {
            d.update_gust(&zig, wind, sigma, dt, false);
            gx.push(d.gust_m_s.x);
            gz.push(d.gust_m_s.z);
            assert_eq!(d.air_w, wind + d.gust_m_s);
        }
        // At rest in a 2 m/s wind: correlation times L/V = 4 s (x, y) and 0.5 s (z); the
        // first-order Dryden autocorrelation at one correlation time is 1/e.
        let (sx, rx) = stats(&gx, (GUST_LENGTH_XY_M / 2.0 / dt) as usize);
        let (sz, rz) = stats(&gz, (GUST_LENGTH_Z_M / 2.0 / dt) as usize);
        let e1 = (-1.0f64).exp();
        assert!((sx / 0.5 - 1.0).abs() < 0.08, "σx {sx}");
        assert!((sz / 0.5 - 1.0).abs() < 0.03, "σz {sz}");
        assert!((rx - e1).abs() < 0.08, "ρx {rx}");
        assert!((rz - e1).abs() < 0.04, "ρz {rz}");
        // No gusts: the mean wind exactly.
        d.update_gust(&zig, wind, 0.0, dt, false);
        assert_eq!((d.gust_m_s, d.air_w), (Vec3::ZERO, wind));
    }

    proptest! {
        #[test]
        fn fast_integration_matches_the_firmware_routine(
            q in unit_quaternion(),
            w in (-40.0f32..40.0, -40.0f32..40.0, -40.0f32..40.0),
            dt in prop_oneof![Just(0.001f32), Just(0.00025f32), Just(0.01f32)],
        ) {
            let omega = Vec3::new(w.0, w.1, w.2);
            let a = integrate_attitude(q, omega, dt);
            let b = q.integrate_body_rate(omega, dt);
            prop_assert!((a.w - b.w).abs() < 1e-6 && (a.x - b.x).abs() < 1e-6);
            prop_assert!((a.y - b.y).abs() < 1e-6 && (a.z - b.z).abs() < 1e-6);
            prop_assert!((a.norm_squared() - 1.0).abs() < 1e-6);
        }

        #[test]
        fn repeated_fast_integration_stays_unit(q in unit_quaternion()) {
            let mut q = q;
            for _ in 0..5000 {
                q = integrate_attitude(q, Vec3::new(3.0, -2.0, 1.0), 0.001);
            }
            prop_assert!((q.norm_squared() - 1.0).abs() < 1e-5);
        }
    }
}
