//! Swarmdeck's simulator: a deterministic (seeded), fixed-step world of N Crazyflie-class
//! quadrotors, each running its own [`swarmdeck_firmware::Firmware`] in the loop.
//!
//! Time is passed in, never read. Physics runs at a fixed rate (default 1 kHz); the
//! firmware is ticked at 500 Hz and the mocap sampled at 250 Hz from inside the step.
//!
//! Conventions (ARCHITECTURE.md, "The flight code"): world z up, gravity along −z; body x forward,
//! y left, z up; quaternions `[w, x, y, z]`, Hamilton, `world_from_body` rotates body vectors into
//! the world; motors M1 front-right (+x, −y), M2 back-right, M3 back-left, M4 front-left.
//! All maths uses the firmware's `f32` [`Vec3`](swarmdeck_firmware::math::Vec3) and
//! [`Quat`](swarmdeck_firmware::math::Quat).
//!
//! # Model
//! - **Step rate.** 1 kHz by default (2, 4, … kHz allowed, any multiple of 500 Hz): two physics
//!   steps per firmware tick, so the held PWM is integrated at twice the control rate; the
//!   stiffest modes are the contact springs (`ω_n·dt` = 0.15 for 150 rad/s, rocking on the feet
//!   ≈ 0.23), far inside the stability limit of semi-implicit Euler; the motor lag (15–65 ms) and
//!   the attitude loop (≈ 8–20 rad/s) are resolved with errors well under 1 %.
//! - **Plant truth.** Each drone draws its own mass, inertia (× Förster's diagonal), motor
//!   time constants up and down, per-motor thrust scale, torque per thrust, centre-of-mass
//!   offset and arm length from [`PlantConfig`] on its own RNG stream; the defaults span the
//!   published Crazyflie 2.x figures (`docs/simulated-plant.md`), the controller keeps its nominal
//!   values. [`World::plant_truth`] returns the draw; [`PlantConfig::nominal`] is the controller's
//!   own model.
//! - **Rigid body.** `m p̈ = −m g e3 + R (T e3) + f`, `J ω̇ = (J ω) × ω + τ + d`, semi-implicit
//!   Euler for ω, v, p and an exact exponential-map step of the attitude; thrust torques about
//!   the true centre of mass (motor positions `L·cos 45°` minus the offset).
//! - **Motors.** Asymmetric first-order lag (τ_up speeding up, τ_down slowing down) of the
//!   effective PWM `pwm·V_bat/3.7` (∝ rotor speed), Förster's thrust and speed fits times the
//!   drone's thrust scale, yaw torque `k·T`.
//! - **Ground effect.** Cheeseman–Bennett `1/(1 − (R/4z)²)` per rotor over the floor or a box top,
//!   held at `z = R/2`, computed only below 0.3 m.
//! - **Downwash.** The wake of a drone above as a spreading Gaussian jet carrying its thrust as
//!   momentum flux, fitted to the Neural-Swarm measurements (Shi et al. 2020); force and torque on
//!   each rotor disc of the drone below, from a vertical-column neighbour query at each 10 ms
//!   refresh, held until the next.
//! - **Wind.** Mean wind plus first-order Dryden gusts per drone (MIL-HDBK-1797 length scales),
//!   updated at the 10 ms refresh from the drone's own stream.
//! - **Drag.** Rotor-induced drag of gym-pybullet-drones (`F = −k ⊙ v_rel,body · Σω`, coefficients
//!   from Förster 2015) on the air velocity relative to the drone.
//! - **Battery.** 1S LiPo: open-circuit curve of the stock firmware, internal resistance, constant
//!   power load `∝ T^1.5` calibrated to 2.1 A at a 0.033 kg hover.
//! - **Sensors** (`docs/simulated-sensors.md`, defaults from the BMI088 datasheet and published
//!   mocap latencies in [`constants`]). IMU at each tick: constant bias plus a gyro bias random
//!   walk, white noise at the BMI088's filter bandwidth, accelerometer vibration at each
//!   rotor's frequency (amplitude `∝ ω²`, sampled at 500 Hz so it aliases), BMI088 ranges, a
//!   delay in whole ticks; the accelerometer reads the specific force of the latest step.
//!   Power sensor. Mocap at 250 Hz: noise, occlusion bursts (start rate, geometric length),
//!   single-frame outliers, latency with jitter (frames never overtake), an exact frame tilt;
//!   then the pose radio ([`LinkConfig`]: broadcast loss and latency), for both [`MocapLink`]s.
//!   [`link_model`]: the lossy delay line they use.
//! - **Contacts.** Spring-dampers at 4 feet (and 4 top points when upside down) against the floor
//!   and axis-aligned boxes (face of least penetration), friction damper capped at `μN`;
//!   drone–drone spheres found by a sort-and-sweep broad phase.
//! - **Threads.** The broad phase (every 10 ms) groups drones that may touch into islands; each
//!   island steps on one thread with per-step pair forces, all other drones independently, each
//!   with its own RNG stream: results are bit-identical for any thread count.
//! - **Radio.** [`radio::SimRadio`]: one Crazyradio's ESB medium (airtime, loss per direction,
//!   retries, ack payloads as the only downlink, unacknowledged broadcast) over drones that
//!   are reachable only through CRTP bytes ([`radio::RadioEndpoint`]).
//! - **CRTP.** Each drone's firmware sits inside its CRTP services
//!   ([`swarmdeck_firmware::crtp::CrtpDrone`]): [`World::crtp_receive`] and
//!   [`World::crtp_pop_downlink`] carry packet bytes in and out. With [`MocapLink::Crtp`] the
//!   simulated mocap plays the ground station and sends each pose as an ext-pose packet;
//!   the default, [`MocapLink::Direct`], hands poses to the firmware directly.

pub mod battery;
pub mod bench;
mod broadphase;
pub mod c_abi;
pub mod config;
pub mod constants;
mod drone;
pub mod flight_computer;
mod lanes;
pub mod link_model;
pub mod motor;
mod noise;
pub mod radio;
pub mod robustness;
pub mod scenario;
mod sensors;
mod world;
pub mod world_file;

pub use config::{
    BatteryConfig, BoxObstacle, ConfigError, Draw, DroneSpawn, EnvConfig, ImuConfig, LinkConfig,
    MassModel, MocapConfig, PlantConfig, WorldConfig, hover_rotor_speed_rad_s, rest_height_m,
};
pub use flight_computer::FlightComputer;
pub use world::{CrtpReceiveError, GroundTruth, MocapLink, PlantTruth, Push, World};
