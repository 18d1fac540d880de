//! CRTP, the Crazyflie's packet protocol, as plain types and pure functions.
//!
//! A CRTP packet is one header byte (`port << 4 | link << 2 | channel`) and up to 30 payload
//! bytes, little-endian and packed ([`RawPacket`], [`Header`]). The typed packets are split by
//! direction: [`Uplink`] (ground station → drone: setpoints, poses, high-level commands,
//! supervisor, platform, log/param requests, link) and [`Downlink`] (drone → ground: console,
//! log/param replies and data, command answers). Both have `decode(&RawPacket)` and
//! `encode() -> RawPacket`; decoding never panics, rejects what it cannot parse with a
//! [`DecodeError`] and is the exact inverse of encoding.
//!
//! Byte layouts follow Bitcraze's published CRTP documentation (ports, channels, packet
//! layouts), cross-checked against the
//! bytes the stock Python client (cflib 0.1.34) sends (`tests/cflib_interop.rs`). Fields hold
//! wire values (units in their names); conventions that differ from the client's API
//! (negated pitch, fixed-point millimetres) are documented on the types.
//!
//! Also here: quaternion compression as the firmware does it ([`compress_quat`]), the TOC
//! CRC ([`crc32`], [`TocCrc`]) and typed log/param values ([`LogValue`], [`ParamValue`]).
//!
//! `no_std`, no allocation. Features: `std` (`std::error::Error` impls, `RawPacket::to_vec`),
//! `serde` (Serialize/Deserialize on the packet types), `console` (the [`console`] messages
//! between server and browser; needs std).
#![cfg_attr(not(any(test, feature = "std")), no_std)]

mod bounded;
pub mod commander;
#[cfg(feature = "console")]
pub mod console;
mod crc;
mod error;
mod header;
pub mod high_level;
pub mod localization;
pub mod log;
mod packet;
pub mod param;
mod quat;
pub mod supervisor;
mod values;
mod wire;

pub use bounded::BoundedVec;
pub use crc::{Crc32, TocCrc, crc32};
pub use error::{CapacityError, DecodeError};
pub use header::{Header, LINK_BITS_DEFAULT, MAX_PAYLOAD, Port, RawPacket};
pub use packet::{Downlink, Payload, Uplink};
pub use quat::{compress_quat, decompress_quat};
pub use values::{
    LOG_FLAG_BY_FUNCTION, LOG_FLAG_CORE, LOG_FLAG_GROUP, LogType, LogValue, PARAM_FLAG_CORE,
    PARAM_FLAG_EXTENDED, PARAM_FLAG_READ_ONLY, ParamType, ParamValue, TocName, f16_bits_to_f32,
    f32_to_f16_bits,
};
