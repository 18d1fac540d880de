//! The CRTP header byte, the port list and the raw packet (as in Bitcraze's CRTP documentation).

use crate::error::DecodeError;

/// Most payload bytes after the header byte (`CRTP_MAX_DATA_SIZE`).
pub const MAX_PAYLOAD: usize = 30;

/// The header's link bits (3..2) as the stock Python client and crazyflie_cpp set them
/// (`0b11`). The radio's safelink overwrites them per packet (the Crazyradio's
/// safelink mode: alternating bits against duplicates).
pub const LINK_BITS_DEFAULT: u8 = 0b11;

/// A CRTP port: which service a packet is for (header bits 7..4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[repr(u8)]
pub enum Port {
    /// 0: console text from the Crazyflie.
    Console = 0,
    /// 2: parameters (0 TOC, 1 read, 2 write, 3 misc).
    Param = 2,
    /// 3: legacy roll/pitch/yaw-rate/thrust commander.
    Commander = 3,
    /// 4: memory access (not decoded by this crate yet).
    Memory = 4,
    /// 5: logging (0 TOC, 1 control, 2 data).
    Log = 5,
    /// 6: localization (0 ext position, 1 generic, 2 packed ext positions).
    Localization = 6,
    /// 7: generic setpoints (0 setpoints, 1 meta commands).
    GenericSetpoint = 7,
    /// 8: high-level commander.
    HighLevel = 8,
    /// 9: supervisor (0 state queries, 1 commands).
    Supervisor = 9,
    /// 13: platform (0 platform commands, 1 version commands, 2 app channel).
    Platform = 13,
    /// 14: client-side debug (never on the air).
    ClientDebug = 14,
    /// 15: link control (0 echo, 1 source, 2 sink, 3 null).
    Link = 15,
}

impl Port {
    /// The port for a 4-bit port number, if it has a service.
    pub fn from_number(n: u8) -> Result<Self, DecodeError> {
        Ok(match n {
            0 => Self::Console,
            2 => Self::Param,
            3 => Self::Commander,
            4 => Self::Memory,
            5 => Self::Log,
            6 => Self::Localization,
            7 => Self::GenericSetpoint,
            8 => Self::HighLevel,
            9 => Self::Supervisor,
            13 => Self::Platform,
            14 => Self::ClientDebug,
            15 => Self::Link,
            other => return Err(DecodeError::UnknownPort(other)),
        })
    }

    /// The 4-bit port number.
    pub fn number(self) -> u8 {
        self as u8
    }
}

/// A decoded header byte: `port << 4 | link << 2 | channel`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Header {
    /// The service.
    pub port: Port,
    /// The channel within the port, 0..=3 (higher bits are dropped on encode).
    pub channel: u8,
    /// The link/safelink bits 3..2, 0..=3 (higher bits are dropped on encode).
    pub link: u8,
}

impl Header {
    /// A header with the link bits cflib uses (`0b11`).
    pub fn new(port: Port, channel: u8) -> Self {
        Self {
            port,
            channel: channel & 0b11,
            link: LINK_BITS_DEFAULT,
        }
    }

    /// Parses a header byte; fails only for a port number without a service.
    pub fn from_byte(byte: u8) -> Result<Self, DecodeError> {
        Ok(Self {
            port: Port::from_number(byte >> 4)?,
            channel: byte & 0b11,
            link: (byte >> 2) & 0b11,
        })
    }

    /// The header byte.
    pub fn to_byte(self) -> u8 {
        (self.port.number() << 4) | ((self.link & 0b11) << 2) | (self.channel & 0b11)
    }

    /// True for the null header (port 15, channel 3, any link bits): `(h & 0xF3) == 0xF3`.
    pub fn is_null(self) -> bool {
        self.port == Port::Link && self.channel == 3
    }
}

/// One CRTP packet as bytes: a header byte and up to 30 payload bytes. This is what a link
/// carries (a radio packet, a UDP datagram); the typed packets encode to and decode from it.
#[derive(Clone, Copy)]
pub struct RawPacket {
    header: u8,
    data: [u8; MAX_PAYLOAD],
    len: u8,
}

impl RawPacket {
    /// A packet from its header byte and payload; fails if the payload is over 30 bytes.
    pub fn new(header: u8, payload: &[u8]) -> Result<Self, DecodeError> {
        let mut data = [0; MAX_PAYLOAD];
        let dst = data.get_mut(..payload.len()).ok_or(DecodeError::TooLong {
            len: payload.len() + 1,
        })?;
        dst.copy_from_slice(payload);
        Ok(Self::from_parts(header, data, payload.len()))
    }

    /// A packet from the bytes on the wire: header byte then payload, 1..=31 bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, DecodeError> {
        let (&header, payload) = bytes.split_first().ok_or(DecodeError::Empty)?;
        Self::new(header, payload).map_err(|_| DecodeError::TooLong { len: bytes.len() })
    }

    pub(crate) fn from_parts(header: u8, data: [u8; MAX_PAYLOAD], len: usize) -> Self {
        Self {
            header,
            data,
            len: len.min(MAX_PAYLOAD) as u8,
        }
    }

    /// The header byte as sent.
    pub fn header_byte(&self) -> u8 {
        self.header
    }

    /// The parsed header (fails only for a port number without a service).
    pub fn header(&self) -> Result<Header, DecodeError> {
        Header::from_byte(self.header)
    }

    /// This packet with the link bits (3..2 of the header) replaced by `link & 0b11`.
    pub fn with_link_bits(mut self, link: u8) -> Self {
        self.header = (self.header & 0xF3) | ((link & 0b11) << 2);
        self
    }

    /// The payload.
    pub fn payload(&self) -> &[u8] {
        self.data.get(..usize::from(self.len)).unwrap_or(&[])
    }

    /// The bytes on the wire (header then payload), 1..=31 of them, in a fixed buffer.
    pub fn to_bytes(&self) -> ([u8; MAX_PAYLOAD + 1], usize) {
        let mut out = [0; MAX_PAYLOAD + 1];
        out[0] = self.header;
        let payload = self.payload();
        if let Some(dst) = out.get_mut(1..=payload.len()) {
            dst.copy_from_slice(payload);
        }
        (out, payload.len() + 1)
    }

    /// Writes the wire bytes into `out` and returns how many were written (0 when `out` is
    /// too small for this packet).
    pub fn encode_into(&self, out: &mut [u8]) -> usize {
        let (bytes, len) = self.to_bytes();
        match (out.get_mut(..len), bytes.get(..len)) {
            (Some(dst), Some(src)) => {
                dst.copy_from_slice(src);
                len
            }
            _ => 0,
        }
    }

    /// The wire bytes as a `Vec`.
    #[cfg(any(test, feature = "std"))]
    pub fn to_vec(&self) -> std::vec::Vec<u8> {
        let (bytes, len) = self.to_bytes();
        bytes.get(..len).unwrap_or(&[]).to_vec()
    }
}

impl PartialEq for RawPacket {
    fn eq(&self, other: &Self) -> bool {
        self.header == other.header && self.payload() == other.payload()
    }
}

impl Eq for RawPacket {}

impl core::fmt::Debug for RawPacket {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "RawPacket({:#04x}:", self.header)?;
        for b in self.payload() {
            write!(f, " {b:02x}")?;
        }
        write!(f, ")")
    }
}
