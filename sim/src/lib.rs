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

pub mod battery;
pub mod bench;
mod broadphase;
pub mod config;
pub mod constants;
mod drone;
pub mod motor;
mod noise;
pub mod scenario;
mod world;

pub use config::{
    BatteryConfig, BoxObstacle, ConfigError, DroneSpawn, ImuConfig, MassModel, MocapConfig,
    MotorConfig, WorldConfig, rest_height_m,
};
pub use world::{GroundTruth, Push, World};
