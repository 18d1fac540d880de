//! Localization, port 6 (Bitcraze's CRTP documentation): external position and pose from motion capture,
//! and the packed forms for broadcasting a whole swarm's poses.

use crate::bounded::BoundedVec;
use crate::error::DecodeError;
use crate::header::Port;
use crate::wire::{Reader, Writer};

/// One drone's pose in a packed broadcast (11 bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PackedPose {
    /// Last byte of the target drone's radio address.
    pub id: u8,
    /// Position [mm].
    pub pos_mm: [i16; 3],
    /// Attitude, compressed with [`crate::compress_quat`].
    pub quat: u32,
}

/// One drone's position in a packed broadcast (7 bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PackedPosition {
    /// Last byte of the target drone's radio address.
    pub id: u8,
    /// Position [mm].
    pub pos_mm: [i16; 3],
}

/// A localization packet (ground → drone).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Localization {
    /// Channel 0: external position, `f32 x, y, z` [m] (12 bytes).
    ExtPosition {
        /// Position in the world frame [m].
        pos_m: [f32; 3],
    },
    /// Channel 1 type 3: emergency stop (deprecated: the supervisor port has it now).
    EmergencyStop,
    /// Channel 1 type 4: emergency-stop watchdog keep-alive (deprecated, as above).
    EmergencyStopWatchdog,
    /// Channel 1 type 8: external pose, position [m] and quaternion `[x, y, z, w]` (29 bytes).
    ExtPose {
        /// Position in the world frame [m].
        pos_m: [f32; 3],
        /// Attitude `[qx, qy, qz, qw]`.
        quat_xyzw: [f32; 4],
    },
    /// Channel 1 type 9: up to 2 packed poses (for broadcast).
    ExtPosePacked(BoundedVec<PackedPose, 2>),
    /// Channel 2: up to 4 packed positions (for broadcast), no type byte.
    ExtPositionPacked(BoundedVec<PackedPosition, 4>),
}

impl Localization {
    /// The channel this packet goes on.
    pub fn channel(&self) -> u8 {
        match self {
            Self::ExtPosition { .. } => 0,
            Self::ExtPositionPacked(_) => 2,
            _ => 1,
        }
    }

    pub(crate) fn decode(channel: u8, payload: &[u8]) -> Result<Self, DecodeError> {
        match channel {
            0 => {
                let mut r = Reader::exact(payload, 12)?;
                Ok(Self::ExtPosition { pos_m: r.f32x3()? })
            }
            1 => {
                let (&ty, body) = payload.split_first().ok_or(DecodeError::WrongLength {
                    expected: 1,
                    got: 0,
                })?;
                match ty {
                    3 => Reader::exact(body, 0).map(|_| Self::EmergencyStop),
                    4 => Reader::exact(body, 0).map(|_| Self::EmergencyStopWatchdog),
                    8 => {
                        let mut r = Reader::exact(body, 28)?;
                        let pos_m = r.f32x3()?;
                        Ok(Self::ExtPose {
                            pos_m,
                            quat_xyzw: [r.f32()?, r.f32()?, r.f32()?, r.f32()?],
                        })
                    }
                    9 => {
                        if !body.len().is_multiple_of(11) || body.len() > 22 {
                            return Err(DecodeError::WrongLength {
                                expected: 22,
                                got: body.len(),
                            });
                        }
                        let mut r = Reader::new(body);
                        let mut items = BoundedVec::new();
                        while r.remaining() > 0 {
                            let item = PackedPose {
                                id: r.u8()?,
                                pos_mm: r.i16x3()?,
                                quat: r.u32()?,
                            };
                            items.push(item).map_err(|_| DecodeError::TrailingBytes)?;
                        }
                        Ok(Self::ExtPosePacked(items))
                    }
                    ty => Err(DecodeError::UnknownType {
                        port: Port::Localization,
                        channel: 1,
                        ty,
                    }),
                }
            }
            2 => {
                if !payload.len().is_multiple_of(7) || payload.len() > 28 {
                    return Err(DecodeError::WrongLength {
                        expected: 28,
                        got: payload.len(),
                    });
                }
                let mut r = Reader::new(payload);
                let mut items = BoundedVec::new();
                while r.remaining() > 0 {
                    let item = PackedPosition {
                        id: r.u8()?,
                        pos_mm: r.i16x3()?,
                    };
                    items.push(item).map_err(|_| DecodeError::TrailingBytes)?;
                }
                Ok(Self::ExtPositionPacked(items))
            }
            channel => Err(DecodeError::UnsupportedChannel {
                port: Port::Localization,
                channel,
            }),
        }
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        match self {
            Self::ExtPosition { pos_m } => {
                w.f32x3(*pos_m);
            }
            Self::EmergencyStop => {
                w.u8(3);
            }
            Self::EmergencyStopWatchdog => {
                w.u8(4);
            }
            Self::ExtPose { pos_m, quat_xyzw } => {
                w.u8(8).f32x3(*pos_m);
                for &q in quat_xyzw {
                    w.f32(q);
                }
            }
            Self::ExtPosePacked(items) => {
                w.u8(9);
                for p in items.iter() {
                    w.u8(p.id).i16x3(p.pos_mm).u32(p.quat);
                }
            }
            Self::ExtPositionPacked(items) => {
                for p in items.iter() {
                    w.u8(p.id).i16x3(p.pos_mm);
                }
            }
        }
    }
}
