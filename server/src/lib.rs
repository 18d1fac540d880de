//! The mission server's library: links to drones and the radio scheduler. The `swarmdeck`
//! binary (`main.rs`) builds on it.
//!
//! - [`link`]: the [`link::Link`] interface and its transports (simulated radio, CRTP over UDP,
//!   Crazyradio over USB), and link URIs.
//! - [`radio_scheduler`]: per radio, what to transmit next: packed pose broadcasts, setpoints,
//!   commands and telemetry polls within the airtime budget, with per-drone link metrics.
//! - [`sim_serve`]: the simulated swarm, paced to wall-clock time, each drone a CRTP/UDP
//!   endpoint the stock Python client connects to (`swarmdeck sim --crtp-udp`).

pub mod link;
pub mod radio_scheduler;
pub mod record;
pub mod sim_serve;
