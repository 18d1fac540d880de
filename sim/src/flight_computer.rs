//! A second flight computer in the loop: something outside the simulator's own firmware build
//! that flies a simulated drone, such as the same firmware on an emulated STM32F405
//! (processor-in-the-loop) or the firmware reached through the C ABI of the stock Crazyflie
//! firmware's app layer.
//!
//! The simulator's own [`Firmware`](swarmdeck_firmware::Firmware) keeps running beside it as
//! the reference: it gets the same inputs, and its output is handed to the flight computer with
//! each tick so that a runner can compare the two tick by tick. The motors are driven by what the
//! flight computer returns (unless a motor override is set, which wins over both).

use swarmdeck_firmware::{Command, Event, FlightState, MotorOutput, TickInput};

/// A flight computer attached to one simulated drone ([`World::set_flight_computer`](crate::World::set_flight_computer)).
///
/// Calls arrive in simulation order: the commands and CRTP packets the drone receives between
/// two ticks, then the tick. Errors of the flight computer (a dead emulator, a broken pipe) are
/// its own to record: the simulation goes on with whatever [`tick`](Self::tick) returns.
pub trait FlightComputer: Send {
    /// A command that the drone's own firmware accepted through
    /// [`World::command`](crate::World::command) (refused commands are not forwarded).
    fn command(&mut self, command: &Command);

    /// One uplink CRTP packet (header byte and payload) that the drone's own CRTP side accepted
    /// through [`World::crtp_receive`](crate::World::crtp_receive). Mocap poses the simulator
    /// sends itself are not forwarded here: they arrive decoded in each tick's
    /// [`TickInput::pose`].
    fn crtp_receive(&mut self, bytes: &[u8]);

    /// One 500 Hz firmware tick: `input` is exactly what the simulator's own firmware got,
    /// `reference` what it answered. Returns the motor output to fly with.
    fn tick(&mut self, input: &TickInput, reference: &MotorOutput) -> MotorOutput;

    /// The flight state this flight computer is in, if it reports one (the scenarios check it
    /// instead of the reference firmware's: [`World::flight_state`](crate::World::flight_state)).
    fn flight_state(&self) -> Option<FlightState> {
        None
    }

    /// Whether this flight computer reports its own flight code's events through
    /// [`pop_event`](Self::pop_event). When it does, the drone's events (what
    /// [`World::drain_events`](crate::World::drain_events) and every scenario score count) are
    /// its events, and the reference firmware's are dropped; when it does not (a computer that
    /// only passes or checks motor output), they are the reference firmware's.
    fn reports_events(&self) -> bool {
        false
    }

    /// The oldest event of its flight code not yet taken, after [`tick`](Self::tick).
    fn pop_event(&mut self) -> Option<Event> {
        None
    }
}

/// The slot a drone keeps its flight computer in. It is used through `&mut` (no lock is
/// taken) except by `Debug` and [`Self::flight_state`], which only `try_lock` it; the mutex
/// makes the drone shareable between the world's threads while the trait asks only for `Send`. `Debug` says only whether one is attached, and a cloned drone
/// has none (a flight computer is a process or a handle, not state to copy).
#[derive(Default)]
pub(crate) struct FlightComputerSlot(std::sync::Mutex<Option<Box<dyn FlightComputer>>>);

impl FlightComputerSlot {
    /// The attached flight computer, if any.
    pub(crate) fn get_mut(&mut self) -> Option<&mut Box<dyn FlightComputer>> {
        self.0
            .get_mut()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .as_mut()
    }

    /// The attached flight computer's state, if one is attached, free and reports one.
    pub(crate) fn flight_state(&self) -> Option<FlightState> {
        self.0.try_lock().ok()?.as_ref()?.flight_state()
    }

    /// Attaches `computer` (or detaches with `None`), returning the one it replaces.
    pub(crate) fn replace(
        &mut self,
        computer: Option<Box<dyn FlightComputer>>,
    ) -> Option<Box<dyn FlightComputer>> {
        core::mem::replace(
            self.0
                .get_mut()
                .unwrap_or_else(std::sync::PoisonError::into_inner),
            computer,
        )
    }
}

impl Clone for FlightComputerSlot {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl core::fmt::Debug for FlightComputerSlot {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let attached = self.0.try_lock().map(|slot| slot.is_some()).unwrap_or(true);
        f.write_str(if attached {
            "FlightComputer(attached)"
        } else {
            "FlightComputer(none)"
        })
    }
}
