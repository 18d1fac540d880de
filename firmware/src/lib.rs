//! Swarmdeck's onboard flight code for a Crazyflie-class nano quadrotor.
//!
//! `#![no_std]`, no allocation, no clock, no `unsafe`: the board (or the simulator) calls
//! [`Firmware::tick`] at 500 Hz with the IMU sample, the power sample and any mocap pose that
//! arrived, and gets four motor PWM values back. Commands arrive through
//! [`Firmware::command`]. Every input is checked: garbage (NaN, huge values) is rejected or
//! contained and never panics.
//!
//! Loops (see `ARCHITECTURE.md`, "The flight code", for the law and the decisions taken):
//! - 500 Hz: gyro low-pass, Mahony AHRS corrected by the mocap orientation, quaternion PD
//!   attitude control with a second-order pre-filter and a torque disturbance observer,
//!   control allocation with desaturation, thrust → PWM with battery compensation.
//! - 100 Hz: third-order setpoint and measurement filters, position control with the
//!   external-force observer, landing and collision detection, the flight state machine.
#![cfg_attr(not(any(test, feature = "std")), no_std)]

pub mod ahrs;
pub mod allocation;
pub mod attitude;
pub mod crtp;
pub mod detect;
mod estimator;
pub mod filters;
mod flight;
pub mod math;
pub mod motor;
pub mod params;
pub mod pil_wire;
pub mod position;
mod setpoints;
pub mod state_machine;
mod supervisor;
pub mod types;

pub use flight::{ATTITUDE_HZ, Firmware, POSITION_DIVIDER, POSITION_HZ};
pub use math::{Quat, Vec3};
pub use params::{PARAM_TABLE, ParamError, ParamInfo, Params};
pub use types::*;

/// Standard gravity [m/s²].
pub const GRAVITY_M_S2: f32 = 9.81;
