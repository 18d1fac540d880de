//! The mission server's library. The `swarmdeck` binary (`main.rs`) builds on it.
//!
//! - [`serve`]: starts the server ([`serve::Server`]): the [`runtime`] task (simulated swarm,
//!   radio scheduler, [`swarm`] manager) and the [`api`] (REST, WebSocket, the console's files),
//!   behind [`request_guard`] (Host, Origin and content-type checks against other sites' pages).
//!
//! - [`link`]: the [`link::Link`] interface and its transports (simulated radio, CRTP over UDP,
//!   Crazyradio over USB), and link URIs.
//! - [`radio_scheduler`]: per radio, what to transmit next: packed pose broadcasts, setpoints,
//!   commands and telemetry polls within the airtime budget, with per-drone link metrics.
//! - [`sim_serve`]: the simulated swarm, paced to wall-clock time, each drone a CRTP/UDP
//!   endpoint the stock Python client connects to (`swarmdeck sim --crtp-udp`).

pub mod api;
pub mod crazyflie;
pub mod link;
pub mod mocap;
mod openapi;
pub mod radio_scheduler;
pub mod real;
pub mod record;
pub mod request_guard;
pub mod runtime;
pub mod serve;
pub mod sim_serve;
pub mod swarm;
pub mod web_assets;
