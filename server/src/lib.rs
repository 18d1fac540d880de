//! The mission server's library: links to drones and the radio scheduler. The `swarmdeck`
//! binary (`main.rs`) builds on it.
//!
//! - [`link`]: the [`link::Link`] interface and its transports (simulated radio, CRTP over UDP,
//!   Crazyradio over USB), and link URIs.
//! - [`radio_scheduler`]: per radio, what to transmit next: packed pose broadcasts, setpoints,
//!   commands and telemetry polls within the airtime budget, with per-drone link metrics.

pub mod link;
pub mod radio_scheduler;
