//! The firmware entry point: one [`Firmware`] per drone, ticked at 500 Hz.

use crate::params::Params;
use crate::types::*;

/// Rate of [`Firmware::tick`] (IMU, AHRS, attitude control) [Hz].
pub const ATTITUDE_HZ: u32 = 500;
/// The position loop runs every `POSITION_DIVIDER`-th tick.
pub const POSITION_DIVIDER: u32 = 5;
/// Rate of the position loop [Hz].
pub const POSITION_HZ: u32 = ATTITUDE_HZ / POSITION_DIVIDER;

/// One drone's flight code.
#[derive(Clone, Debug)]
pub struct Firmware {
    params: Params,
    telemetry: Telemetry,
}

impl Firmware {
    /// A firmware instance with the given parameters, idle on the ground.
    pub fn new(params: Params) -> Self {
        Self { params, telemetry: Telemetry::default() }
    }

    /// The parameters in force.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Applies a command from the ground station; on error nothing changes.
    pub fn command(&mut self, _command: Command) -> Result<(), CommandError> {
        Ok(())
    }

    /// One 500 Hz tick: sensors in, motor PWM out.
    pub fn tick(&mut self, _input: &TickInput) -> MotorOutput {
        MotorOutput::default()
    }

    /// The latest telemetry snapshot.
    pub fn telemetry(&self) -> &Telemetry {
        &self.telemetry
    }

    /// Takes the oldest pending event, if any.
    pub fn pop_event(&mut self) -> Option<Event> {
        None
    }
}
