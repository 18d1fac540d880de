//! Log service, port 5 (Bitcraze's CRTP documentation): TOC (channel 0), block control (channel 1), data
//! (channel 2). Limits of the stock firmware: 16 blocks, 128 variables, 26 value bytes per
//! block.

use crate::bounded::BoundedVec;
use crate::error::{CapacityError, DecodeError};
use crate::header::Port;
use crate::values::{LogType, TocName};
use crate::wire::{Reader, Writer};

/// Most value bytes in one log data packet.
pub const LOG_MAX_VALUE_BYTES: usize = 26;

/// A TOC request, channel 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum TocRequest {
    /// `GET_ITEM_V2 [0x02, id u16]`.
    GetItem {
        /// The variable id.
        id: u16,
    },
    /// `GET_INFO_V2 [0x03]`.
    GetInfo,
}

impl TocRequest {
    pub(crate) fn decode(port: Port, payload: &[u8]) -> Result<Self, DecodeError> {
        match payload.first() {
            Some(0x02) => {
                let mut r = Reader::exact(payload, 3)?;
                r.u8()?;
                Ok(Self::GetItem { id: r.u16()? })
            }
            Some(0x03) => Reader::exact(payload, 1).map(|_| Self::GetInfo),
            Some(&ty) => Err(DecodeError::UnknownType {
                port,
                channel: 0,
                ty,
            }),
            None => Err(DecodeError::WrongLength {
                expected: 1,
                got: 0,
            }),
        }
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        match self {
            Self::GetItem { id } => w.u8(0x02).u16(*id),
            Self::GetInfo => w.u8(0x03),
        };
    }
}

/// One log TOC entry: type, flags and name. Fits a GET_ITEM_V2 reply by construction
/// (name with its NULs at most 26 bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LogTocEntry {
    log_type: LogType,
    flags: u8,
    name: TocName,
}

impl LogTocEntry {
    /// An entry; `flags` are the high-nibble bits (`LOG_FLAG_*`), low bits are dropped.
    pub fn new(log_type: LogType, flags: u8, name: TocName) -> Result<Self, CapacityError> {
        if name.wire_bytes().len() > 26 {
            return Err(CapacityError);
        }
        Ok(Self {
            log_type,
            flags: flags & 0xF0,
            name,
        })
    }
    /// The variable's type.
    pub fn log_type(&self) -> LogType {
        self.log_type
    }
    /// The flag bits (high nibble of the type byte).
    pub fn flags(&self) -> u8 {
        self.flags
    }
    /// The type byte as sent: `flags | type`.
    pub fn type_byte(&self) -> u8 {
        self.flags | self.log_type.code()
    }
    /// Group and name.
    pub fn name(&self) -> &TocName {
        &self.name
    }
}

/// A TOC reply, channel 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum LogTocReply {
    /// `[0x02, id u16, type, group\0, name\0]`.
    Item {
        /// The variable id.
        id: u16,
        /// The entry.
        entry: LogTocEntry,
    },
    /// `[0x02]`: the requested id is past the end of the TOC.
    NoItem,
    /// `[0x03, count u16, crc u32, max_blocks, max_ops]`.
    Info {
        /// Number of variables.
        count: u16,
        /// TOC CRC (a cache key; see [`crate::TocCrc`]).
        crc: u32,
        /// Most blocks (16 in the stock firmware).
        max_blocks: u8,
        /// Most variables over all blocks (128).
        max_ops: u8,
    },
}

impl LogTocReply {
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
                let log_type = LogType::from_code(type_byte & 0x0F)
                    .ok_or(DecodeError::InvalidValue { field: "log type" })?;
                let name = TocName::read(&mut r)?;
                r.end()?;
                let entry = LogTocEntry::new(log_type, type_byte, name)
                    .map_err(|_| DecodeError::TrailingBytes)?;
                Ok(Self::Item { id, entry })
            }
            0x03 => {
                let mut r = Reader::exact(body, 8)?;
                Ok(Self::Info {
                    count: r.u16()?,
                    crc: r.u32()?,
                    max_blocks: r.u8()?,
                    max_ops: r.u8()?,
                })
            }
            ty => Err(DecodeError::UnknownType {
                port: Port::Log,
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
            Self::Info {
                count,
                crc,
                max_blocks,
                max_ops,
            } => {
                w.u8(0x03)
                    .u16(*count)
                    .u32(*crc)
                    .u8(*max_blocks)
                    .u8(*max_ops);
            }
        }
    }
}

/// One variable of a log block: `[storage << 4 | fetch, id u16]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LogVariable {
    /// High nibble of the type byte (0..=15): the storage type. The firmware takes the
    /// storage type of a TOC variable from its TOC and ignores this; the Python client sends
    /// the fetch type here too.
    pub storage: u8,
    /// Low nibble: the type the value is sent as (the firmware converts).
    pub fetch_as: LogType,
    /// TOC id (0xFFFF, raw memory addressing, is not supported).
    pub id: u16,
}

impl LogVariable {
    /// A TOC variable sent as `fetch_as`, with the storage nibble set as the Python client
    /// does (equal to the fetch type).
    pub fn new(id: u16, fetch_as: LogType) -> Self {
        Self {
            storage: fetch_as.code(),
            fetch_as,
            id,
        }
    }
}

/// Most variables in one CREATE/APPEND_BLOCK_V2 packet.
pub const LOG_MAX_VARS_PER_PACKET: usize = 9;

/// Block control, channel 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum LogControl {
    /// `[0x02, block]`.
    DeleteBlock {
        /// Block id.
        block_id: u8,
    },
    /// `[0x03, block, period]`: start with a period in units of 10 ms (what the Python client
    /// sends).
    StartBlock {
        /// Block id.
        block_id: u8,
        /// Period [10 ms].
        period_10ms: u8,
    },
    /// `[0x04, block]`.
    StopBlock {
        /// Block id.
        block_id: u8,
    },
    /// `[0x05]`: delete every block.
    Reset,
    /// `[0x06, block, (type, id u16)…]`: create a block with up to 9 variables.
    CreateBlock {
        /// Block id.
        block_id: u8,
        /// Its variables.
        variables: BoundedVec<LogVariable, LOG_MAX_VARS_PER_PACKET>,
    },
    /// `[0x07, block, (type, id u16)…]`: add variables to a block.
    AppendBlock {
        /// Block id.
        block_id: u8,
        /// The variables to add.
        variables: BoundedVec<LogVariable, LOG_MAX_VARS_PER_PACKET>,
    },
    /// `[0x08, block, period u16]`: start with a period in milliseconds.
    StartBlockMs {
        /// Block id.
        block_id: u8,
        /// Period [ms].
        period_ms: u16,
    },
}

impl LogControl {
    /// The command byte.
    pub fn command(&self) -> u8 {
        match self {
            Self::DeleteBlock { .. } => 0x02,
            Self::StartBlock { .. } => 0x03,
            Self::StopBlock { .. } => 0x04,
            Self::Reset => 0x05,
            Self::CreateBlock { .. } => 0x06,
            Self::AppendBlock { .. } => 0x07,
            Self::StartBlockMs { .. } => 0x08,
        }
    }

    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let (&cmd, body) = payload.split_first().ok_or(DecodeError::WrongLength {
            expected: 1,
            got: 0,
        })?;
        let one = |body| Reader::exact(body, 1).and_then(|mut r| r.u8());
        Ok(match cmd {
            0x02 => Self::DeleteBlock {
                block_id: one(body)?,
            },
            0x03 => {
                let mut r = Reader::exact(body, 2)?;
                Self::StartBlock {
                    block_id: r.u8()?,
                    period_10ms: r.u8()?,
                }
            }
            0x04 => Self::StopBlock {
                block_id: one(body)?,
            },
            0x05 => Reader::exact(body, 0).map(|_| Self::Reset)?,
            0x06 | 0x07 => {
                let mut r = Reader::new(body);
                let block_id = r.u8()?;
                if !r.remaining().is_multiple_of(3) {
                    return Err(DecodeError::Truncated);
                }
                let mut variables = BoundedVec::new();
                while r.remaining() > 0 {
                    let ty = r.u8()?;
                    let fetch_as =
                        LogType::from_code(ty & 0x0F).ok_or(DecodeError::InvalidValue {
                            field: "log fetch type",
                        })?;
                    let id = r.u16()?;
                    if id == 0xFFFF {
                        return Err(DecodeError::InvalidValue {
                            field: "log variable id (raw memory)",
                        });
                    }
                    let v = LogVariable {
                        storage: ty >> 4,
                        fetch_as,
                        id,
                    };
                    variables.push(v).map_err(|_| DecodeError::TrailingBytes)?;
                }
                if cmd == 0x06 {
                    Self::CreateBlock {
                        block_id,
                        variables,
                    }
                } else {
                    Self::AppendBlock {
                        block_id,
                        variables,
                    }
                }
            }
            0x08 => {
                let mut r = Reader::exact(body, 3)?;
                Self::StartBlockMs {
                    block_id: r.u8()?,
                    period_ms: r.u16()?,
                }
            }
            ty => {
                return Err(DecodeError::UnknownType {
                    port: Port::Log,
                    channel: 1,
                    ty,
                });
            }
        })
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        w.u8(self.command());
        match self {
            Self::DeleteBlock { block_id } | Self::StopBlock { block_id } => {
                w.u8(*block_id);
            }
            Self::StartBlock {
                block_id,
                period_10ms,
            } => {
                w.u8(*block_id).u8(*period_10ms);
            }
            Self::Reset => {}
            Self::CreateBlock {
                block_id,
                variables,
            }
            | Self::AppendBlock {
                block_id,
                variables,
            } => {
                w.u8(*block_id);
                for v in variables.iter() {
                    w.u8(((v.storage & 0x0F) << 4) | v.fetch_as.code())
                        .u16(v.id);
                }
            }
            Self::StartBlockMs {
                block_id,
                period_ms,
            } => {
                w.u8(*block_id).u16(*period_ms);
            }
        }
    }
}

/// The answer to a [`LogControl`] command: `[command, block, errno]` (0 = ok; e.g. `ENOENT`
/// unknown block, `EEXIST` block exists, `ENOMEM` no room).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LogControlReply {
    /// The command answered.
    pub command: u8,
    /// The block id.
    pub block_id: u8,
    /// 0 on success, else an errno.
    pub errno: u8,
}

impl LogControlReply {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let mut r = Reader::exact(payload, 3)?;
        Ok(Self {
            command: r.u8()?,
            block_id: r.u8()?,
            errno: r.u8()?,
        })
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        w.u8(self.command).u8(self.block_id).u8(self.errno);
    }
}

/// A log data packet, channel 2: `[block, timestamp u24, values…]`. Decode the values with
/// [`crate::LogValue::decode_block`] and the block's variable types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LogData {
    /// Block id.
    pub block_id: u8,
    /// Drone time [ms], 24 bits (only the low 24 bits are sent; wraps after 4.66 h).
    pub timestamp_ms: u32,
    /// The block's values, packed in variable order.
    pub values: BoundedVec<u8, LOG_MAX_VALUE_BYTES>,
}

impl LogData {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let mut r = Reader::new(payload);
        let short = |_| DecodeError::WrongLength {
            expected: 4,
            got: payload.len(),
        };
        let block_id = r.u8().map_err(short)?;
        let timestamp_ms = r.u24().map_err(short)?;
        Ok(Self {
            block_id,
            timestamp_ms,
            values: r.rest_bounded()?,
        })
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        w.u8(self.block_id)
            .u24(self.timestamp_ms)
            .bytes(&self.values);
    }
}
