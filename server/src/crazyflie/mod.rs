//! The ground-station side of a Crazyflie's services over CRTP, sans IO: no sockets, no
//! clock. Packets go in and out as [`swarmdeck_protocol::RawPacket`]s and time is passed in,
//! so the radio scheduler (or a test) carries the packets.
//!
//! - [`LogClient`]: downloads the log TOC (or takes it from a [`TocCache`] by CRC), creates
//!   and starts log blocks for the wanted variables and decodes their data into
//!   [`Telemetry`]. [`TELEMETRY_VARIABLES`] are the variables the server wants.
//!
//! # Protocol (as documented publicly: the log service)
//! 1. `GET_INFO_V2` → count, CRC, max blocks and variables. A CRC in the cache (with the same
//!    count) skips step 2.
//! 2. `GET_ITEM_V2` for ids `0..count`, a few in flight (each answered with its id).
//! 3. `RESET`, then per block `CREATE_BLOCK_V2` (9 variables per packet, `APPEND_BLOCK_V2` for
//!    more) and `START_BLOCK_V2` with the period [ms]. Floats are asked as FP16 by default
//!    (the firmware converts to the fetch type of the request's low nibble), integers as the
//!    TOC's type. Variables are packed first-fit into blocks of ≤ 26 value bytes, keeping the
//!    components of a vector in one block.
//! 4. Log data `[block, timestamp u24, values…]` is decoded with the block's layout.
//!
//! Every request is repeated after a timeout without its reply (packets get lost). Creating
//! and appending are not idempotent: a repeated create answered `EEXIST` (a repeated append
//! answered `E2BIG`) means the first one was done; a block whose data keeps not matching its
//! layout (an append done twice) is deleted (`ENOENT` is fine) and built again. A drone whose
//! data stops (rebooted) gets its blocks set up again. Replies are matched by command and block id, so late duplicates are
//! counted and dropped. Packets of other ports are ignored; malformed log packets are counted
//! and never panic.

mod client;
mod telemetry;
mod toc;

#[cfg(test)]
mod tests;

pub use client::{
    FloatFetch, LogClient, LogClientConfig, LogClientError, LogClientState, LogClientStats,
};
pub use telemetry::{
    LogProfile, ReportedFlightState, SWARMDECK_VARIABLES, TELEMETRY_VARIABLES, Telemetry,
    stock_flight_status, supervisor_bits,
};
pub use toc::{LogToc, TocCache, TocVariable};
