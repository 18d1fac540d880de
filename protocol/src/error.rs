//! Why a byte string is not a packet this crate knows.

use core::fmt;

use crate::header::Port;

/// Why decoding failed. Decoding never panics: every byte string either decodes or yields one
/// of these. Lengths count payload bytes (after the header byte) unless said otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeError {
    /// No bytes at all (a CRTP packet has at least its header byte).
    Empty,
    /// More than 31 bytes (header + 30 payload bytes); `len` counts the header byte too.
    TooLong {
        /// Length of the rejected byte string.
        len: usize,
    },
    /// A port number (header bits 7..4) with no service: 1, 10, 11 or 12.
    UnknownPort(u8),
    /// A known port, but a channel this crate does not decode in this direction.
    UnsupportedChannel {
        /// The port.
        port: Port,
        /// The channel (0..=3).
        channel: u8,
    },
    /// The command or type byte at the start of the payload is not one this crate decodes.
    UnknownType {
        /// The port.
        port: Port,
        /// The channel (0..=3).
        channel: u8,
        /// The command/type byte.
        ty: u8,
    },
    /// The payload of a fixed-size packet has the wrong length.
    WrongLength {
        /// Payload length the layout needs.
        expected: usize,
        /// Payload length received.
        got: usize,
    },
    /// A variable-length payload ended in the middle of a field (e.g. a name without its NUL).
    Truncated,
    /// Bytes left over after the last field of a variable-length payload.
    TrailingBytes,
    /// A field holds a value its type does not allow (a bool that is neither 0 nor 1, an
    /// unknown log/param type code, reserved bits set, ...).
    InvalidValue {
        /// Which field.
        field: &'static str,
    },
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Empty => write!(f, "empty packet"),
            Self::TooLong { len } => write!(f, "packet of {len} bytes, at most 31 allowed"),
            Self::UnknownPort(p) => write!(f, "unknown CRTP port {p}"),
            Self::UnsupportedChannel { port, channel } => {
                write!(f, "channel {channel} of port {port:?} is not supported")
            }
            Self::UnknownType { port, channel, ty } => {
                write!(
                    f,
                    "unknown type/command {ty:#04x} on port {port:?} channel {channel}"
                )
            }
            Self::WrongLength { expected, got } => {
                write!(f, "payload of {got} bytes, the layout needs {expected}")
            }
            Self::Truncated => write!(f, "payload ends inside a field"),
            Self::TrailingBytes => write!(f, "bytes after the last field"),
            Self::InvalidValue { field } => write!(f, "invalid value in field `{field}`"),
        }
    }
}

#[cfg(any(test, feature = "std"))]
impl std::error::Error for DecodeError {}

/// A value does not fit the packet it would go into (a name too long for a TOC reply, more
/// items than a packet carries).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CapacityError;

impl fmt::Display for CapacityError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "does not fit in one CRTP packet")
    }
}

#[cfg(any(test, feature = "std"))]
impl std::error::Error for CapacityError {}
