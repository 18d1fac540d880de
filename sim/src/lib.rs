//! Swarmdeck's simulator: a deterministic (seeded), fixed-step world of N Crazyflie-class
//! quadrotors, each running its own [`swarmdeck_firmware::Firmware`] in the loop.
//!
//! Time is passed in, never read. Physics runs at a fixed rate (default 1 kHz); the
//! firmware is ticked at 500 Hz and the mocap sampled at 250 Hz from inside the step.
//!
//! Conventions (`shared/docs/control-law.md`): world z up, gravity along −z; body x forward,
//! y left, z up; quaternions `[w, x, y, z]`, Hamilton, `world_from_body` rotates body vectors into
//! the world; motors M1 front-right (+x, −y), M2 back-right, M3 back-left, M4 front-left.
//! All maths uses the firmware's `f32` [`Vec3`](swarmdeck_firmware::math::Vec3) and
//! [`Quat`](swarmdeck_firmware::math::Quat).
//!
//! # Model
//! - **Step rate.** 1 kHz by default (2, 4, … kHz allowed, any multiple of 500 Hz): two physics
//!   steps per firmware tick, so the held PWM is integrated at twice the control rate; the
//!   stiffest modes are the contact springs (`ω_n·dt` = 0.15 for 150 rad/s, rocking on the feet
//!   ≈ 0.23), far inside the stability limit of semi-implicit Euler; the motor lag (30 ms) and
//!   the attitude loop (≈ 8–20 rad/s) are resolved with errors well under 1 %.
//! - **Rigid body.** `m p̈ = −m g e3 + R (T e3) + f`, `J ω̇ = (J ω) × ω + τ + d`, semi-implicit
//!   Euler for ω, v, p and an exact exponential-map step of the attitude.
//! - **Motors.** First-order lag of the effective PWM `pwm·V_bat/3.7` (∝ rotor speed), Förster's
//!   thrust and speed fits, ±3 % gain spread, yaw torque `k·T`.
//! - **Drag.** Rotor-induced drag of gym-pybullet-drones (`F = −k ⊙ v_body · Σω`, coefficients
//!   from Förster 2015).
//! - **Battery.** 1S LiPo: open-circuit curve of the stock firmware, internal resistance, constant
//!   power load `∝ T^1.5` calibrated to 2.1 A at a 0.033 kg hover.
//! - **Sensors.** IMU at each tick (bias, white noise, BMI088 ranges; the accelerometer reads the
//!   specific force of the latest step), power sensor, mocap at 250 Hz with noise, latency
//!   queue, Gilbert–Elliott dropouts and an exact frame tilt.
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
pub mod config;
pub mod constants;
mod drone;
pub mod motor;
mod noise;
pub mod radio;
pub mod scenario;
mod world;
pub mod world_file;

pub use config::{
    BatteryConfig, BoxObstacle, ConfigError, Draw, DroneSpawn, EnvConfig, ImuConfig, LinkConfig,
    MassModel, MocapConfig, PlantConfig, WorldConfig, rest_height_m,
};
pub use world::{CrtpReceiveError, GroundTruth, MocapLink, Push, World};
