//! Swarmdeck's simulator: a deterministic (seeded), fixed-step world of N Crazyflie-class
//! quadrotors, each running its own [`swarmdeck_firmware::Firmware`] in the loop.
//!
//! Time is passed in, never read. Physics runs at a fixed rate (default 1 kHz); the
//! firmware is ticked at 500 Hz and the mocap sampled at 250 Hz from inside the step.

pub mod scenario;
