//! The packets by direction: [`Uplink`] (ground station → drone) and [`Downlink`] (drone →
//! ground station), each decoded from and encoded to a [`RawPacket`].
//!
//! Decoding is strict so that it is the exact inverse of encoding: every payload that
//! decodes re-encodes to the same bytes (lengths must match the layout exactly, booleans
//! must be 0 or 1, reserved bits 0). The header's link bits are the link layer's business:
//! decoding ignores them and encoding sets [`LINK_BITS_DEFAULT`] (`0b11`, as the stock
//! Python client does).

use crate::bounded::BoundedVec;
use crate::commander::{MetaCommand, Rpyt, Setpoint};
use crate::error::DecodeError;
use crate::header::{Header, LINK_BITS_DEFAULT, MAX_PAYLOAD, Port, RawPacket};
use crate::high_level::{HighLevel, HighLevelReply};
use crate::localization::Localization;
use crate::log::{LogControl, LogControlReply, LogData, LogTocReply, TocRequest};
use crate::param::{ParamMiscReply, ParamMiscRequest, ParamReadReply, ParamTocReply, ParamWrite};
use crate::supervisor::{
    PlatformCommand, SupervisorCommand, SupervisorCommandReply, SupervisorQuery,
    SupervisorQueryReply, VersionReply, VersionRequest,
};
use crate::wire::{Reader, Writer};

/// Up to 30 opaque payload bytes.
pub type Payload = BoundedVec<u8, MAX_PAYLOAD>;

/// A packet from the ground station to a drone.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Uplink {
    /// Port 3: legacy roll/pitch/yaw-rate/thrust setpoint.
    Rpyt(Rpyt),
    /// Port 7 channel 0: generic setpoint.
    Setpoint(Setpoint),
    /// Port 7 channel 1: meta command (notify-setpoints-stop).
    Meta(MetaCommand),
    /// Port 6: external position/pose, packed poses and positions.
    Localization(Localization),
    /// Port 8: high-level commander.
    HighLevel(HighLevel),
    /// Port 9 channel 0: supervisor state query.
    SupervisorQuery(SupervisorQuery),
    /// Port 9 channel 1: supervisor command.
    Supervisor(SupervisorCommand),
    /// Port 13 channel 0: platform command.
    Platform(PlatformCommand),
    /// Port 13 channel 1: version request.
    Version(VersionRequest),
    /// Port 13 channel 2: app channel, opaque bytes for an on-board app.
    AppChannel(Payload),
    /// Port 5 channel 0: log TOC request.
    LogToc(TocRequest),
    /// Port 5 channel 1: log block control.
    LogControl(LogControl),
    /// Port 2 channel 0: param TOC request.
    ParamToc(TocRequest),
    /// Port 2 channel 1: read a parameter, `[id u16]`.
    ParamRead {
        /// The parameter id.
        id: u16,
    },
    /// Port 2 channel 2: write a parameter.
    ParamWrite(ParamWrite),
    /// Port 2 channel 3: set by name.
    ParamMisc(ParamMiscRequest),
    /// Port 15 channel 0: echo request (the drone sends the payload back).
    LinkEcho(Payload),
    /// Port 15 channel 1: source request (the drone answers with a fixed text).
    LinkSource(Payload),
    /// Port 15 channel 2: sink (dropped by the drone).
    LinkSink(Payload),
    /// Port 15 channel 3: null. Empty = the one-byte `0xFF` poll; with bytes, an out-of-band
    /// command for the radio chip (e.g. safelink `[0x05, 0x01]`).
    Null(Payload),
}

/// A packet from a drone to the ground station.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Downlink {
    /// Port 0: console text (raw bytes, not NUL-terminated, may split lines anywhere).
    Console(Payload),
    /// Port 5 channel 0: log TOC reply.
    LogToc(LogTocReply),
    /// Port 5 channel 1: answer to a block control command.
    LogControl(LogControlReply),
    /// Port 5 channel 2: log data.
    LogData(LogData),
    /// Port 2 channel 0: param TOC reply.
    ParamToc(ParamTocReply),
    /// Port 2 channel 1: value read.
    ParamRead(ParamReadReply),
    /// Port 2 channel 2: echo of a write.
    ParamWrite(ParamWrite),
    /// Port 2 channel 3: set-by-name result or value update.
    ParamMisc(ParamMiscReply),
    /// Port 8: answer to a high-level command.
    HighLevel(HighLevelReply),
    /// Port 9 channel 0: answer to a state query.
    SupervisorQuery(SupervisorQueryReply),
    /// Port 9 channel 1: answer to a supervisor command.
    Supervisor(SupervisorCommandReply),
    /// Port 13 channel 1: version answer.
    Version(VersionReply),
    /// Port 13 channel 2: app channel bytes.
    AppChannel(Payload),
    /// Port 15 channel 0: echo answer.
    LinkEcho(Payload),
    /// Port 15 channel 1: source answer.
    LinkSource(Payload),
    /// Port 15 channel 3: null/empty ack (optionally `[0x01, rssi]` etc. from the radio chip).
    Null(Payload),
}

fn opaque(payload: &[u8]) -> Result<Payload, DecodeError> {
    Reader::new(payload).rest_bounded()
}

fn unsupported(header: Header) -> DecodeError {
    DecodeError::UnsupportedChannel {
        port: header.port,
        channel: header.channel,
    }
}

impl Uplink {
    /// Decodes a packet a ground station sent.
    pub fn decode(packet: &RawPacket) -> Result<Self, DecodeError> {
        let h = packet.header()?;
        let p = packet.payload();
        Ok(match (h.port, h.channel) {
            (Port::Commander, 0) => Self::Rpyt(Rpyt::decode(p)?),
            (Port::GenericSetpoint, 0) => Self::Setpoint(Setpoint::decode(p)?),
            (Port::GenericSetpoint, 1) => Self::Meta(MetaCommand::decode(p)?),
            (Port::Localization, ch) => Self::Localization(Localization::decode(ch, p)?),
            (Port::HighLevel, 0) => Self::HighLevel(HighLevel::decode(p)?),
            (Port::Supervisor, 0) => Self::SupervisorQuery(SupervisorQuery::decode(p)?),
            (Port::Supervisor, 1) => Self::Supervisor(SupervisorCommand::decode(p)?),
            (Port::Platform, 0) => Self::Platform(PlatformCommand::decode(p)?),
            (Port::Platform, 1) => Self::Version(VersionRequest::decode(p)?),
            (Port::Platform, 2) => Self::AppChannel(opaque(p)?),
            (Port::Log, 0) => Self::LogToc(TocRequest::decode(Port::Log, p)?),
            (Port::Log, 1) => Self::LogControl(LogControl::decode(p)?),
            (Port::Param, 0) => Self::ParamToc(TocRequest::decode(Port::Param, p)?),
            (Port::Param, 1) => Self::ParamRead {
                id: Reader::exact(p, 2)?.u16()?,
            },
            (Port::Param, 2) => Self::ParamWrite(ParamWrite::decode(p)?),
            (Port::Param, 3) => Self::ParamMisc(ParamMiscRequest::decode(p)?),
            (Port::Link, 0) => Self::LinkEcho(opaque(p)?),
            (Port::Link, 1) => Self::LinkSource(opaque(p)?),
            (Port::Link, 2) => Self::LinkSink(opaque(p)?),
            (Port::Link, _) => Self::Null(opaque(p)?),
            _ => return Err(unsupported(h)),
        })
    }

    /// Decodes the bytes on the wire (header byte then payload).
    pub fn decode_bytes(bytes: &[u8]) -> Result<Self, DecodeError> {
        Self::decode(&RawPacket::from_bytes(bytes)?)
    }

    /// The port and channel this packet goes to.
    pub fn header(&self) -> Header {
        let (port, channel) = match self {
            Self::Rpyt(_) => (Port::Commander, 0),
            Self::Setpoint(_) => (Port::GenericSetpoint, 0),
            Self::Meta(_) => (Port::GenericSetpoint, 1),
            Self::Localization(l) => (Port::Localization, l.channel()),
            Self::HighLevel(_) => (Port::HighLevel, 0),
            Self::SupervisorQuery(_) => (Port::Supervisor, 0),
            Self::Supervisor(_) => (Port::Supervisor, 1),
            Self::Platform(_) => (Port::Platform, 0),
            Self::Version(_) => (Port::Platform, 1),
            Self::AppChannel(_) => (Port::Platform, 2),
            Self::LogToc(_) => (Port::Log, 0),
            Self::LogControl(_) => (Port::Log, 1),
            Self::ParamToc(_) => (Port::Param, 0),
            Self::ParamRead { .. } => (Port::Param, 1),
            Self::ParamWrite(_) => (Port::Param, 2),
            Self::ParamMisc(_) => (Port::Param, 3),
            Self::LinkEcho(_) => (Port::Link, 0),
            Self::LinkSource(_) => (Port::Link, 1),
            Self::LinkSink(_) => (Port::Link, 2),
            Self::Null(_) => (Port::Link, 3),
        };
        Header {
            port,
            channel,
            link: LINK_BITS_DEFAULT,
        }
    }

    /// Encodes the packet (link bits `0b11`).
    pub fn encode(&self) -> RawPacket {
        let mut w = Writer::new();
        match self {
            Self::Rpyt(v) => v.encode(&mut w),
            Self::Setpoint(v) => v.encode(&mut w),
            Self::Meta(v) => v.encode(&mut w),
            Self::Localization(v) => v.encode(&mut w),
            Self::HighLevel(v) => v.encode(&mut w),
            Self::SupervisorQuery(q) => {
                w.u8(q.code());
            }
            Self::Supervisor(v) => v.encode(&mut w),
            Self::Platform(v) => v.encode(&mut w),
            Self::Version(v) => v.encode(&mut w),
            Self::LogToc(v) | Self::ParamToc(v) => v.encode(&mut w),
            Self::LogControl(v) => v.encode(&mut w),
            Self::ParamRead { id } => {
                w.u16(*id);
            }
            Self::ParamWrite(v) => v.encode(&mut w),
            Self::ParamMisc(v) => v.encode(&mut w),
            Self::AppChannel(b)
            | Self::LinkEcho(b)
            | Self::LinkSource(b)
            | Self::LinkSink(b)
            | Self::Null(b) => {
                w.bytes(b);
            }
        }
        w.packet(self.header().to_byte())
    }
}

impl Downlink {
    /// Decodes a packet a drone sent.
    pub fn decode(packet: &RawPacket) -> Result<Self, DecodeError> {
        let h = packet.header()?;
        let p = packet.payload();
        Ok(match (h.port, h.channel) {
            (Port::Console, 0) => Self::Console(opaque(p)?),
            (Port::Log, 0) => Self::LogToc(LogTocReply::decode(p)?),
            (Port::Log, 1) => Self::LogControl(LogControlReply::decode(p)?),
            (Port::Log, 2) => Self::LogData(LogData::decode(p)?),
            (Port::Param, 0) => Self::ParamToc(ParamTocReply::decode(p)?),
            (Port::Param, 1) => Self::ParamRead(ParamReadReply::decode(p)?),
            (Port::Param, 2) => Self::ParamWrite(ParamWrite::decode(p)?),
            (Port::Param, 3) => Self::ParamMisc(ParamMiscReply::decode(p)?),
            (Port::HighLevel, 0) => Self::HighLevel(HighLevelReply::decode(p)?),
            (Port::Supervisor, 0) => Self::SupervisorQuery(SupervisorQueryReply::decode(p)?),
            (Port::Supervisor, 1) => Self::Supervisor(SupervisorCommandReply::decode(p)?),
            (Port::Platform, 1) => Self::Version(VersionReply::decode(p)?),
            (Port::Platform, 2) => Self::AppChannel(opaque(p)?),
            (Port::Link, 0) => Self::LinkEcho(opaque(p)?),
            (Port::Link, 1) => Self::LinkSource(opaque(p)?),
            (Port::Link, 3) => Self::Null(opaque(p)?),
            _ => return Err(unsupported(h)),
        })
    }

    /// Decodes the bytes on the wire (header byte then payload).
    pub fn decode_bytes(bytes: &[u8]) -> Result<Self, DecodeError> {
        Self::decode(&RawPacket::from_bytes(bytes)?)
    }

    /// The port and channel this packet comes from.
    pub fn header(&self) -> Header {
        let (port, channel) = match self {
            Self::Console(_) => (Port::Console, 0),
            Self::LogToc(_) => (Port::Log, 0),
            Self::LogControl(_) => (Port::Log, 1),
            Self::LogData(_) => (Port::Log, 2),
            Self::ParamToc(_) => (Port::Param, 0),
            Self::ParamRead(_) => (Port::Param, 1),
            Self::ParamWrite(_) => (Port::Param, 2),
            Self::ParamMisc(_) => (Port::Param, 3),
            Self::HighLevel(_) => (Port::HighLevel, 0),
            Self::SupervisorQuery(_) => (Port::Supervisor, 0),
            Self::Supervisor(_) => (Port::Supervisor, 1),
            Self::Version(_) => (Port::Platform, 1),
            Self::AppChannel(_) => (Port::Platform, 2),
            Self::LinkEcho(_) => (Port::Link, 0),
            Self::LinkSource(_) => (Port::Link, 1),
            Self::Null(_) => (Port::Link, 3),
        };
        Header {
            port,
            channel,
            link: LINK_BITS_DEFAULT,
        }
    }

    /// Encodes the packet (link bits `0b11`).
    pub fn encode(&self) -> RawPacket {
        let mut w = Writer::new();
        match self {
            Self::LogToc(v) => v.encode(&mut w),
            Self::LogControl(v) => v.encode(&mut w),
            Self::LogData(v) => v.encode(&mut w),
            Self::ParamToc(v) => v.encode(&mut w),
            Self::ParamRead(v) => v.encode(&mut w),
            Self::ParamWrite(v) => v.encode(&mut w),
            Self::ParamMisc(v) => v.encode(&mut w),
            Self::HighLevel(v) => v.encode(&mut w),
            Self::SupervisorQuery(v) => v.encode(&mut w),
            Self::Supervisor(v) => v.encode(&mut w),
            Self::Version(v) => v.encode(&mut w),
            Self::Console(b)
            | Self::AppChannel(b)
            | Self::LinkEcho(b)
            | Self::LinkSource(b)
            | Self::Null(b) => {
                w.bytes(b);
            }
        }
        w.packet(self.header().to_byte())
    }
}
