//! Links: how CRTP packets reach drones. One interface ([`Link`]) over three transports:
//!
//! - [`sim`]: the in-process simulated radio (deterministic; the medium itself comes from the
//!   simulator, through [`sim::SimMedium`]),
//! - [`udp`]: CRTP over UDP, one packet per datagram, the wire format of cflib's UDP driver,
//! - [`radio`]: a Crazyradio PA / 2.0 over USB, with safelink and the broadcast address.
//!
//! A link is a radio-like medium: a unicast packet goes to one drone address and may come back
//! acknowledged, with the drone's next downlink packet in the ack; a broadcast packet goes to
//! every drone on the channel and is never acknowledged. Links that carry downlink outside
//! acknowledgements (UDP) hand it out through [`Link::try_recv`].
//!
//! [`LinkUri`] parses the URIs (`radio://0/80/2M/E7E7E7E7E7`, `radiobroadcast://0/80/2M`,
//! `udp://127.0.0.1:19850`) and [`AnyLink::open`] opens one.

pub mod radio;
pub mod sim;
pub mod sim_world;
pub mod udp;
mod uri;

use std::fmt;
use std::future::Future;

use swarmdeck_protocol::RawPacket;

pub use uri::{
    DEFAULT_ADDRESS, DEFAULT_TIMEOUT_MS, DataRate, Dongle, LinkUri, MAX_CHANNEL, RadioUri,
};

/// A 5-byte radio (ESB) address, in the order of the URI's hex digits (the order sent to the
/// Crazyradio). The drone's id in packed broadcasts is the last byte.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct RadioAddress(pub [u8; 5]);

impl RadioAddress {
    /// The address every Crazyflie also listens on: `FF E7 E7 E7 E7` (as documented publicly: the Crazyradio safelink and broadcast address).
    pub const BROADCAST: Self = Self([0xFF, 0xE7, 0xE7, 0xE7, 0xE7]);

    /// Parses 1 to 10 hex digits, left-padded with zeros (as cflib and crazyflie-link do).
    pub fn from_hex(hex: &str) -> Option<Self> {
        if hex.is_empty() || hex.len() > 10 || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
            return None;
        }
        let value = u64::from_str_radix(hex, 16).ok()?;
        Some(Self::from_u64(value))
    }

    /// The address from its 40-bit value (`0xE7E7E7E7E7`); higher bits are dropped.
    pub fn from_u64(value: u64) -> Self {
        let b = value.to_be_bytes();
        Self([b[3], b[4], b[5], b[6], b[7]])
    }

    /// The id a drone answers to in packed pose broadcasts: the last address byte.
    pub fn id(self) -> u8 {
        self.0[4]
    }
}

impl fmt::Display for RadioAddress {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for b in self.0 {
            write!(f, "{b:02X}")?;
        }
        Ok(())
    }
}

impl fmt::Debug for RadioAddress {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "RadioAddress({self})")
    }
}

/// What became of a unicast packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// The drone acknowledged it. `downlink` is the CRTP packet that rode in the ack, if the ack
    /// carried one (an empty or null ack gives `None`; with safelink, repeats are dropped).
    Acked {
        /// Retransmissions before the ack (0 = first try).
        retries: u8,
        /// The drone's packet in the ack payload.
        downlink: Option<RawPacket>,
    },
    /// No acknowledgement after every retry: the drone may or may not have it.
    Lost {
        /// Retransmissions made.
        retries: u8,
    },
    /// Handed to a link without acknowledgements (UDP): its fate is unknown.
    Sent,
}

/// Errors of links. Each says what to do about it in its message.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The URI does not follow the grammar in [`LinkUri`].
    #[error("bad link URI {uri:?}: {reason}")]
    BadUri {
        /// The URI as given.
        uri: String,
        /// What is wrong with it.
        reason: String,
    },
    /// No Crazyradio to open.
    #[error("no Crazyradio found{}: {reason}", dongle.as_ref().map(|d| format!(" (dongle {d})")).unwrap_or_default())]
    NoDongle {
        /// The dongle the URI asked for, if one was named.
        dongle: Option<Dongle>,
        /// Why: no USB subsystem, no device with the Crazyradio's VID:PID, not that index…
        reason: String,
    },
    /// The dongle is there but cannot be used (permissions, claimed by another program).
    #[error("cannot open the Crazyradio: {0}")]
    Access(String),
    /// The dongle's firmware is too old for what was asked.
    #[error("Crazyradio firmware {version} is too old: {needed}")]
    Firmware {
        /// The firmware version, `major.minor`.
        version: String,
        /// What needs a newer firmware.
        needed: &'static str,
    },
    /// A setting the dongle does not have (e.g. channel 126, 250K on a Crazyradio 2.0).
    #[error("invalid radio setting: {0}")]
    InvalidSetting(String),
    /// A USB transfer failed (unplugged, stalled, timed out).
    #[error("USB transfer failed: {0}")]
    Usb(#[from] radio::UsbError),
    /// A socket error of the UDP link.
    #[error("UDP link: {0}")]
    Io(#[from] std::io::Error),
    /// The link's worker has stopped (its device was lost or it panicked).
    #[error("the link is closed")]
    Closed,
    /// The link cannot do this (e.g. unicast on a broadcast-only radio link).
    #[error("not supported by this link: {0}")]
    Unsupported(&'static str),
}

/// The interface the rest of the server uses to reach drones. Implemented by [`sim::SimLink`],
/// [`udp::UdpLink`] and [`radio::RadioLink`]; [`AnyLink`] picks one at run time.
pub trait Link: Send {
    /// Sends one packet to the drone at `to` and reports what the drone's radio answered.
    fn send(
        &mut self,
        to: RadioAddress,
        packet: RawPacket,
    ) -> impl Future<Output = Result<Delivery, LinkError>> + Send;

    /// Sends one packet to every drone on the channel, without acknowledgement.
    fn broadcast(
        &mut self,
        packet: RawPacket,
    ) -> impl Future<Output = Result<(), LinkError>> + Send;

    /// Polls `to` for downlink: sends the one-byte null packet `0xFF`. On radio links this is
    /// the only way a drone can talk (its packets ride in acks).
    fn poll(
        &mut self,
        to: RadioAddress,
    ) -> impl Future<Output = Result<Delivery, LinkError>> + Send {
        self.send(to, null_packet())
    }

    /// A downlink packet that arrived outside acknowledgements (UDP), if one is waiting. Radio
    /// links always return `None`: their downlink comes in [`Delivery::Acked`].
    fn try_recv(&mut self) -> Result<Option<(RadioAddress, RawPacket)>, LinkError>;
}

/// The one-byte null packet `0xFF` (port 15, channel 3), used to poll for downlink.
pub fn null_packet() -> RawPacket {
    match RawPacket::new(0xFF, &[]) {
        Ok(p) => p,
        Err(_) => unreachable!("an empty payload always fits"),
    }
}

/// True for a null packet (`(header & 0xF3) == 0xF3`): an empty ack or a radio-chip message,
/// not CRTP data.
pub fn is_null_header(header: u8) -> bool {
    header & 0xF3 == 0xF3
}

/// One of the links, chosen at run time from a URI.
pub enum AnyLink {
    /// A Crazyradio.
    Radio(radio::RadioLink),
    /// CRTP over UDP.
    Udp(udp::UdpLink),
}

impl AnyLink {
    /// Opens the link a URI names. A missing dongle is [`LinkError::NoDongle`], never a panic.
    pub async fn open(uri: &LinkUri) -> Result<Self, LinkError> {
        match uri {
            LinkUri::Radio(r) => radio::RadioLink::open(r).await.map(Self::Radio),
            LinkUri::Udp(addr) => udp::UdpLink::connect(*addr).await.map(Self::Udp),
        }
    }

    /// What this link is, for a human: the device and its firmware, or the peer address.
    pub fn describe(&self) -> String {
        match self {
            Self::Radio(r) => r.describe(),
            Self::Udp(u) => u.describe(),
        }
    }
}

impl Link for AnyLink {
    async fn send(&mut self, to: RadioAddress, packet: RawPacket) -> Result<Delivery, LinkError> {
        match self {
            Self::Radio(l) => l.send(to, packet).await,
            Self::Udp(l) => l.send(to, packet).await,
        }
    }

    async fn broadcast(&mut self, packet: RawPacket) -> Result<(), LinkError> {
        match self {
            Self::Radio(l) => l.broadcast(packet).await,
            Self::Udp(l) => l.broadcast(packet).await,
        }
    }

    fn try_recv(&mut self) -> Result<Option<(RadioAddress, RawPacket)>, LinkError> {
        match self {
            Self::Radio(l) => l.try_recv(),
            Self::Udp(l) => l.try_recv(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_format_and_parse() {
        let a = RadioAddress::from_hex("E7E7E7E701").unwrap();
        assert_eq!(a.0, [0xE7, 0xE7, 0xE7, 0xE7, 0x01]);
        assert_eq!(a.id(), 1);
        assert_eq!(a.to_string(), "E7E7E7E701");
        assert_eq!(
            RadioAddress::from_u64(0xFFE7E7E7E7),
            RadioAddress::BROADCAST
        );
        assert_eq!(
            RadioAddress::from_hex("ab"),
            Some(RadioAddress([0, 0, 0, 0, 0xAB]))
        );
        assert_eq!(RadioAddress::from_hex(""), None);
        assert_eq!(RadioAddress::from_hex("+1"), None);
        assert_eq!(RadioAddress::from_hex("E7E7E7E7E7E"), None);
    }

    #[test]
    fn null_packet_is_one_ff_byte() {
        assert_eq!(null_packet().to_vec(), vec![0xFF]);
        assert!(is_null_header(0xF3) && is_null_header(0xFF) && is_null_header(0xF7));
        assert!(!is_null_header(0xF0) && !is_null_header(0x6E));
    }
}
