//! Supervisor (port 9, as documented publicly: the supervisor port) and platform (port 13, the CRTP port list) services.

use crate::bounded::BoundedVec;
use crate::error::DecodeError;
use crate::header::Port;
use crate::wire::{Reader, Writer};

/// A state query, port 9 channel 0: one byte, `0x01..=0x0C`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[repr(u8)]
pub enum SupervisorQuery {
    /// 0x01.
    CanBeArmed = 0x01,
    /// 0x02.
    IsArmed = 0x02,
    /// 0x03.
    IsAutoArmed = 0x03,
    /// 0x04.
    CanFly = 0x04,
    /// 0x05.
    IsFlying = 0x05,
    /// 0x06.
    IsTumbled = 0x06,
    /// 0x07.
    IsLocked = 0x07,
    /// 0x08.
    IsCrashed = 0x08,
    /// 0x09.
    HlControlActive = 0x09,
    /// 0x0A.
    HlTrajectoryFinished = 0x0A,
    /// 0x0B.
    HlControlDisabled = 0x0B,
    /// 0x0C: all of the above as a bitfield (bit n−1 = query n).
    Bitfield = 0x0C,
}

impl SupervisorQuery {
    /// The query for a command byte.
    pub fn from_code(code: u8) -> Option<Self> {
        use SupervisorQuery::*;
        const ALL: [SupervisorQuery; 12] = [
            CanBeArmed,
            IsArmed,
            IsAutoArmed,
            CanFly,
            IsFlying,
            IsTumbled,
            IsLocked,
            IsCrashed,
            HlControlActive,
            HlTrajectoryFinished,
            HlControlDisabled,
            Bitfield,
        ];
        ALL.get(usize::from(code).wrapping_sub(1)).copied()
    }

    /// The command byte.
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// The answer to a [`SupervisorQuery`]: `[query | 0x80, bool]`, or `[0x8C, u16]` for the
/// bitfield.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SupervisorQueryReply {
    /// A yes/no answer to one of the queries 0x01..=0x0B.
    Flag {
        /// The query answered (never [`SupervisorQuery::Bitfield`]).
        query: SupervisorQuery,
        /// The answer.
        value: bool,
    },
    /// The answer to [`SupervisorQuery::Bitfield`]: bit n−1 = query n.
    Bitfield(u16),
}

/// A supervisor command, port 9 channel 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SupervisorCommand {
    /// `[0x01, arm]`: arm (true) or disarm.
    Arm(bool),
    /// `[0x02]`: recover from a crash.
    Recover,
    /// `[0x03]`: emergency stop, latched until reboot; no reply.
    EmergencyStop,
    /// `[0x04]`: emergency-stop watchdog keep-alive; once sent, repeat within 1 s.
    EmergencyStopWatchdog,
}

/// The answer to [`SupervisorCommand::Arm`] (`[0x81, success, is_armed]`) or
/// [`SupervisorCommand::Recover`] (`[0x82, success, is_recovered]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SupervisorCommandReply {
    /// Answer to an arming request.
    Arm {
        /// The request was accepted.
        success: bool,
        /// The drone is armed now.
        is_armed: bool,
    },
    /// Answer to a recovery request.
    Recover {
        /// The request was accepted.
        success: bool,
        /// The drone has recovered.
        is_recovered: bool,
    },
}

fn first(payload: &[u8], expected: usize) -> Result<(u8, &[u8]), DecodeError> {
    payload
        .split_first()
        .map(|(&c, b)| (c, b))
        .ok_or(DecodeError::WrongLength { expected, got: 0 })
}

impl SupervisorQuery {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let (code, body) = first(payload, 1)?;
        let q = Self::from_code(code).ok_or(DecodeError::UnknownType {
            port: Port::Supervisor,
            channel: 0,
            ty: code,
        })?;
        Reader::exact(body, 0)?;
        Ok(q)
    }
}

impl SupervisorQueryReply {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let (code, body) = first(payload, 2)?;
        let unknown = DecodeError::UnknownType {
            port: Port::Supervisor,
            channel: 0,
            ty: code,
        };
        if code & 0x80 == 0 {
            return Err(unknown);
        }
        match SupervisorQuery::from_code(code & 0x7F).ok_or(unknown)? {
            SupervisorQuery::Bitfield => Ok(Self::Bitfield(Reader::exact(body, 2)?.u16()?)),
            query => Ok(Self::Flag {
                query,
                value: Reader::exact(body, 1)?.bool("supervisor flag")?,
            }),
        }
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        match self {
            Self::Flag { query, value } => {
                w.u8(query.code() | 0x80).bool(*value);
            }
            Self::Bitfield(bits) => {
                w.u8(0x8C).u16(*bits);
            }
        }
    }
}

impl SupervisorCommand {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let (code, body) = first(payload, 1)?;
        Ok(match code {
            0x01 => Self::Arm(Reader::exact(body, 1)?.bool("arm")?),
            0x02 => Reader::exact(body, 0).map(|_| Self::Recover)?,
            0x03 => Reader::exact(body, 0).map(|_| Self::EmergencyStop)?,
            0x04 => Reader::exact(body, 0).map(|_| Self::EmergencyStopWatchdog)?,
            ty => {
                return Err(DecodeError::UnknownType {
                    port: Port::Supervisor,
                    channel: 1,
                    ty,
                });
            }
        })
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        match self {
            Self::Arm(arm) => w.u8(0x01).bool(*arm),
            Self::Recover => w.u8(0x02),
            Self::EmergencyStop => w.u8(0x03),
            Self::EmergencyStopWatchdog => w.u8(0x04),
        };
    }
}

impl SupervisorCommandReply {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let (code, body) = first(payload, 3)?;
        let mut r = match code {
            0x81 | 0x82 => Reader::exact(body, 2)?,
            ty => {
                return Err(DecodeError::UnknownType {
                    port: Port::Supervisor,
                    channel: 1,
                    ty,
                });
            }
        };
        let success = r.bool("success")?;
        let state = r.bool("state")?;
        Ok(if code == 0x81 {
            Self::Arm {
                success,
                is_armed: state,
            }
        } else {
            Self::Recover {
                success,
                is_recovered: state,
            }
        })
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        match self {
            Self::Arm { success, is_armed } => w.u8(0x81).bool(*success).bool(*is_armed),
            Self::Recover {
                success,
                is_recovered,
            } => w.u8(0x82).bool(*success).bool(*is_recovered),
        };
    }
}

/// A platform command, port 13 channel 0 (what the Python client sends; for protocol < 12 it
/// also arms and recovers through here instead of the supervisor port).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum PlatformCommand {
    /// `[0x00, enable]`: radio continuous-wave test mode.
    SetContinuousWave(bool),
    /// `[0x01, arm]`: arming request (legacy path).
    RequestArming(bool),
    /// `[0x02]`: crash-recovery request (legacy path).
    RequestCrashRecovery,
    /// `[0x03, success]`: show the user a success/failure notification (LEDs/sound).
    UserNotification(bool),
}

impl PlatformCommand {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let (code, body) = first(payload, 1)?;
        Ok(match code {
            0x00 => Self::SetContinuousWave(Reader::exact(body, 1)?.bool("enable")?),
            0x01 => Self::RequestArming(Reader::exact(body, 1)?.bool("arm")?),
            0x02 => Reader::exact(body, 0).map(|_| Self::RequestCrashRecovery)?,
            0x03 => Self::UserNotification(Reader::exact(body, 1)?.bool("success")?),
            ty => {
                return Err(DecodeError::UnknownType {
                    port: Port::Platform,
                    channel: 0,
                    ty,
                });
            }
        })
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        match self {
            Self::SetContinuousWave(on) => w.u8(0x00).bool(*on),
            Self::RequestArming(arm) => w.u8(0x01).bool(*arm),
            Self::RequestCrashRecovery => w.u8(0x02),
            Self::UserNotification(ok) => w.u8(0x03).bool(*ok),
        };
    }
}

/// A version request, port 13 channel 1: one byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum VersionRequest {
    /// `[0x00]`: CRTP protocol version.
    ProtocolVersion,
    /// `[0x01]`: firmware version string.
    FirmwareVersion,
    /// `[0x02]`: device type string.
    DeviceType,
}

/// The answer to a [`VersionRequest`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum VersionReply {
    /// `[0x00, version]` (stock firmware 2024.10 → 8, 2025.09 → 10, 2026.04 → 12).
    ProtocolVersion(u8),
    /// `[0x01, text…]`: the firmware version, e.g. `2025.09`, without a NUL.
    FirmwareVersion(BoundedVec<u8, 29>),
    /// `[0x02, text…]`: the device type, e.g. `CF21`, without a NUL.
    DeviceType(BoundedVec<u8, 29>),
}

impl VersionRequest {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let (code, body) = first(payload, 1)?;
        let req = match code {
            0x00 => Self::ProtocolVersion,
            0x01 => Self::FirmwareVersion,
            0x02 => Self::DeviceType,
            ty => {
                return Err(DecodeError::UnknownType {
                    port: Port::Platform,
                    channel: 1,
                    ty,
                });
            }
        };
        Reader::exact(body, 0)?;
        Ok(req)
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        w.u8(*self as u8);
    }
}

impl VersionReply {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let (code, body) = first(payload, 2)?;
        let mut r = Reader::new(body);
        Ok(match code {
            0x00 => Self::ProtocolVersion(Reader::exact(body, 1)?.u8()?),
            0x01 => Self::FirmwareVersion(r.rest_bounded()?),
            0x02 => Self::DeviceType(r.rest_bounded()?),
            ty => {
                return Err(DecodeError::UnknownType {
                    port: Port::Platform,
                    channel: 1,
                    ty,
                });
            }
        })
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        match self {
            Self::ProtocolVersion(v) => w.u8(0x00).u8(*v),
            Self::FirmwareVersion(s) => w.u8(0x01).bytes(s),
            Self::DeviceType(s) => w.u8(0x02).bytes(s),
        };
    }
}
