//! Param service, port 2 (Bitcraze's CRTP documentation): TOC (channel 0), read (1), write (2), misc (3).
//! Values travel as raw little-endian bytes: their type comes from the TOC; use
//! [`crate::ParamValue::decode`] with it.

use crate::bounded::BoundedVec;
use crate::error::{CapacityError, DecodeError};
use crate::header::Port;
use crate::values::{ParamType, ParamValue, TocName};
use crate::wire::{Reader, Writer};

/// One param TOC entry: type, flags and name; fits a GET_ITEM_V2 reply by construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParamTocEntry {
    param_type: ParamType,
    flags: u8,
    name: TocName,
}

impl ParamTocEntry {
    /// An entry; `flags` are the high-nibble bits (`PARAM_FLAG_*`), low bits are dropped.
    pub fn new(param_type: ParamType, flags: u8, name: TocName) -> Result<Self, CapacityError> {
        if name.wire_bytes().len() > 26 {
            return Err(CapacityError);
        }
        Ok(Self {
            param_type,
            flags: flags & 0xF0,
            name,
        })
    }
    /// The parameter's type.
    pub fn param_type(&self) -> ParamType {
        self.param_type
    }
    /// The flag bits (high nibble of the type byte).
    pub fn flags(&self) -> u8 {
        self.flags
    }
    /// Read-only parameter (writes get no reply).
    pub fn is_read_only(&self) -> bool {
        self.flags & crate::values::PARAM_FLAG_READ_ONLY != 0
    }
    /// The type byte as sent: `flags | type`.
    pub fn type_byte(&self) -> u8 {
        self.flags | self.param_type.code()
    }
    /// Group and name.
    pub fn name(&self) -> &TocName {
        &self.name
    }
}

/// A param TOC reply, channel 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ParamTocReply {
    /// `[0x02, id u16, type, group\0, name\0]`.
    Item {
        /// The parameter id.
        id: u16,
        /// The entry.
        entry: ParamTocEntry,
    },
    /// `[0x02]`: the requested id is past the end of the TOC.
    NoItem,
    /// `[0x03, count u16, crc u32]`.
    Info {
        /// Number of parameters.
        count: u16,
        /// TOC CRC (a cache key; see [`crate::TocCrc`]).
        crc: u32,
    },
}

impl ParamTocReply {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let (&cmd, body) = payload.split_first().ok_or(DecodeError::WrongLength {
            expected: 1,
            got: 0,
        })?;
        let mut r = Reader::new(body);
        match cmd {
            0x02 if body.is_empty() => Ok(Self::NoItem),
            0x02 => {
                let id = r.u16()?;
                let type_byte = r.u8()?;
                let param_type =
                    ParamType::from_code(type_byte & 0x0F).ok_or(DecodeError::InvalidValue {
                        field: "param type",
                    })?;
                let name = TocName::read(&mut r)?;
                r.end()?;
                let entry = ParamTocEntry::new(param_type, type_byte, name)
                    .map_err(|_| DecodeError::TrailingBytes)?;
                Ok(Self::Item { id, entry })
            }
            0x03 => {
                let mut r = Reader::exact(body, 6)?;
                Ok(Self::Info {
                    count: r.u16()?,
                    crc: r.u32()?,
                })
            }
            ty => Err(DecodeError::UnknownType {
                port: Port::Param,
                channel: 0,
                ty,
            }),
        }
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        match self {
            Self::Item { id, entry } => {
                w.u8(0x02)
                    .u16(*id)
                    .u8(entry.type_byte())
                    .bytes(entry.name.wire_bytes());
            }
            Self::NoItem => {
                w.u8(0x02);
            }
            Self::Info { count, crc } => {
                w.u8(0x03).u16(*count).u32(*crc);
            }
        }
    }
}

/// The answer to a read, channel 1: `[id u16, status, value…]` (status 0 or `ENOENT`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParamReadReply {
    /// The parameter id.
    pub id: u16,
    /// 0 on success, else an errno (`ENOENT`: no such id).
    pub status: u8,
    /// The value's little-endian bytes (empty on error).
    pub value: BoundedVec<u8, 27>,
}

/// A write, channel 2, `[id u16, value…]`; the drone echoes it back with the value as stored
/// (no echo for read-only parameters).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParamWrite {
    /// The parameter id.
    pub id: u16,
    /// The value's little-endian bytes.
    pub value: BoundedVec<u8, 28>,
}

impl ParamWrite {
    /// A write of a typed value.
    pub fn new(id: u16, value: ParamValue) -> Self {
        Self {
            id,
            value: BoundedVec::from_slice(&value.to_bytes()).unwrap_or_default(),
        }
    }

    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let mut r = Reader::new(payload);
        let id = r.u16().map_err(|_| DecodeError::WrongLength {
            expected: 2,
            got: payload.len(),
        })?;
        Ok(Self {
            id,
            value: r.rest_bounded()?,
        })
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        w.u16(self.id).bytes(&self.value);
    }
}

impl ParamReadReply {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let mut r = Reader::new(payload);
        let short = |_| DecodeError::WrongLength {
            expected: 3,
            got: payload.len(),
        };
        let id = r.u16().map_err(short)?;
        let status = r.u8().map_err(short)?;
        Ok(Self {
            id,
            status,
            value: r.rest_bounded()?,
        })
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        w.u16(self.id).u8(self.status).bytes(&self.value);
    }
}

/// `SET_BY_NAME`, channel 3: `[0x00, group\0, name\0, type, value…]`. Sets a parameter
/// without its id (useful on a broadcast, where ids may differ between firmwares).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SetByName {
    name: TocName,
    value: ParamValue,
}

impl SetByName {
    /// Fails if name and value do not fit one packet together.
    pub fn new(name: TocName, value: ParamValue) -> Result<Self, CapacityError> {
        if 2 + name.wire_bytes().len() + value.value_type().size() > crate::header::MAX_PAYLOAD {
            return Err(CapacityError);
        }
        Ok(Self { name, value })
    }
    /// Group and name.
    pub fn name(&self) -> &TocName {
        &self.name
    }
    /// The value (its type is sent too).
    pub fn value(&self) -> ParamValue {
        self.value
    }
}

/// A misc request, channel 3 (ground → drone).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ParamMiscRequest {
    /// `0x00`.
    SetByName(SetByName),
}

impl ParamMiscRequest {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let (&cmd, body) = payload.split_first().ok_or(DecodeError::WrongLength {
            expected: 1,
            got: 0,
        })?;
        match cmd {
            0x00 => {
                let mut r = Reader::new(body);
                let name = TocName::read(&mut r)?;
                let ty = r.u8()?;
                let ty = ParamType::from_code(ty).ok_or(DecodeError::InvalidValue {
                    field: "param type",
                })?;
                let value = ParamValue::decode(ty, r.rest())?;
                let set = SetByName::new(name, value).map_err(|_| DecodeError::TrailingBytes)?;
                Ok(Self::SetByName(set))
            }
            ty => Err(DecodeError::UnknownType {
                port: Port::Param,
                channel: 3,
                ty,
            }),
        }
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        match self {
            Self::SetByName(s) => {
                w.u8(0x00)
                    .bytes(s.name.wire_bytes())
                    .u8(s.value.value_type().code())
                    .bytes(&s.value.to_bytes());
            }
        }
    }
}

/// A misc reply, channel 3 (drone → ground).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ParamMiscReply {
    /// `[0x00, group\0, name\0, errno]`: result of a SET_BY_NAME.
    SetByName {
        /// The parameter's name.
        name: TocName,
        /// 0 on success (`ENOENT` unknown, `EACCES` read-only, `EINVAL` wrong type).
        errno: u8,
    },
    /// `[0x01, id u16, value…]`: a parameter changed on the drone.
    ValueUpdated {
        /// The parameter id.
        id: u16,
        /// The new value's bytes.
        value: BoundedVec<u8, 27>,
    },
}

impl ParamMiscReply {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let (&cmd, body) = payload.split_first().ok_or(DecodeError::WrongLength {
            expected: 1,
            got: 0,
        })?;
        let mut r = Reader::new(body);
        match cmd {
            0x00 => {
                let name = TocName::read(&mut r)?;
                let errno = r.u8()?;
                r.end()?;
                Ok(Self::SetByName { name, errno })
            }
            0x01 => {
                let id = r.u16()?;
                Ok(Self::ValueUpdated {
                    id,
                    value: r.rest_bounded()?,
                })
            }
            ty => Err(DecodeError::UnknownType {
                port: Port::Param,
                channel: 3,
                ty,
            }),
        }
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        match self {
            Self::SetByName { name, errno } => {
                w.u8(0x00).bytes(name.wire_bytes()).u8(*errno);
            }
            Self::ValueUpdated { id, value } => {
                w.u8(0x01).u16(*id).bytes(value);
            }
        }
    }
}
