//! High-level commander, port 8 channel 0 (Bitcraze's CRTP documentation). Yaw in radians; a group mask of
//! 0 addresses every drone, otherwise a drone obeys when `mask & hlCommander.groupmask != 0`.

use crate::error::DecodeError;
use crate::header::Port;
use crate::wire::{Reader, Writer};

/// Take-off or land to an absolute height in a given time (commands 7 and 8, 15 bytes).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TakeoffLand {
    /// Groups addressed (0 = all).
    pub group_mask: u8,
    /// Target height, absolute [m].
    pub height_m: f32,
    /// Target yaw [rad] (ignored when `use_current_yaw`).
    pub yaw_rad: f32,
    /// Keep the current yaw.
    pub use_current_yaw: bool,
    /// Time to get there [s].
    pub duration_s: f32,
}

/// Take-off or land at a given speed (commands 9 and 10, 16 bytes).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TakeoffLandVelocity {
    /// Groups addressed (0 = all).
    pub group_mask: u8,
    /// Target height [m].
    pub height_m: f32,
    /// `height_m` is relative to the current height.
    pub height_is_relative: bool,
    /// Target yaw [rad] (ignored when `use_current_yaw`).
    pub yaw_rad: f32,
    /// Keep the current yaw.
    pub use_current_yaw: bool,
    /// Vertical speed [m/s].
    pub velocity_m_s: f32,
}

/// Go to a position (command 12, `GO_TO_2`, 24 bytes; command 4 is the same without `linear`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GoTo {
    /// Groups addressed (0 = all).
    pub group_mask: u8,
    /// The goal is relative to the current position.
    pub relative: bool,
    /// Linear interpolation instead of the smooth 7th-order polynomial (GO_TO_2 only; must be
    /// false for [`HighLevel::GoToV1`], which has no such byte).
    pub linear: bool,
    /// Goal position [m].
    pub pos_m: [f32; 3],
    /// Goal yaw [rad].
    pub yaw_rad: f32,
    /// Time to get there [s].
    pub duration_s: f32,
}

/// Start a trajectory defined earlier (command 13 `START_TRAJECTORY_2`, 10 bytes; command 5
/// has one `relative` byte for both `relative_position` and `relative_yaw`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StartTrajectory {
    /// Groups addressed (0 = all).
    pub group_mask: u8,
    /// The trajectory is relative to the current position.
    pub relative_position: bool,
    /// The trajectory's yaw is relative to the current yaw (START_TRAJECTORY_2 only; for
    /// [`HighLevel::StartTrajectoryV1`] it must equal `relative_position`).
    pub relative_yaw: bool,
    /// Fly it backwards.
    pub reversed: bool,
    /// Which trajectory (0..31).
    pub trajectory_id: u8,
    /// Time scale: 1 = nominal, > 1 slower.
    pub time_scale: f32,
}

/// Where a trajectory's pieces are and how they are encoded (command 6, 9 bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DefineTrajectory {
    /// Which trajectory (0..31).
    pub trajectory_id: u8,
    /// Storage location: 1 = trajectory memory (0 = invalid).
    pub location: u8,
    /// Piece format: 0 = POLY4D (132-byte pieces), 1 = POLY4D_COMPRESSED.
    pub trajectory_type: u8,
    /// Offset of the first piece in trajectory memory [bytes].
    pub offset: u32,
    /// Number of pieces.
    pub n_pieces: u8,
}

/// A spiral (command 11, 24 bytes).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Spiral {
    /// Groups addressed (0 = all).
    pub group_mask: u8,
    /// Fly sideways.
    pub sideways: bool,
    /// Clockwise.
    pub clockwise: bool,
    /// Angle swept [rad].
    pub phi_rad: f32,
    /// Start radius [m].
    pub r0_m: f32,
    /// End radius [m].
    pub rf_m: f32,
    /// Height change [m].
    pub dz_m: f32,
    /// Duration [s].
    pub duration_s: f32,
}

/// A high-level commander command (ground → drone).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum HighLevel {
    /// 0: set the drone's group mask (removed from firmware after Dec 2024; use the param
    /// `hlCommander.groupmask`).
    SetGroupMask {
        /// The new mask.
        group_mask: u8,
    },
    /// 3: stop, motors off.
    Stop {
        /// Groups addressed (0 = all).
        group_mask: u8,
    },
    /// 4: go to (deprecated, protocol < 8); `linear` must be false.
    GoToV1(GoTo),
    /// 5: start trajectory (deprecated, protocol < 10); `relative_yaw` must equal
    /// `relative_position`.
    StartTrajectoryV1(StartTrajectory),
    /// 6: define a trajectory.
    DefineTrajectory(DefineTrajectory),
    /// 7: take off.
    Takeoff(TakeoffLand),
    /// 8: land.
    Land(TakeoffLand),
    /// 9: take off at a speed.
    TakeoffWithVelocity(TakeoffLandVelocity),
    /// 10: land at a speed.
    LandWithVelocity(TakeoffLandVelocity),
    /// 11: spiral.
    Spiral(Spiral),
    /// 12: go to.
    GoTo(GoTo),
    /// 13: start a trajectory.
    StartTrajectory(StartTrajectory),
}

impl HighLevel {
    /// The command byte.
    pub fn command(&self) -> u8 {
        match self {
            Self::SetGroupMask { .. } => 0,
            Self::Stop { .. } => 3,
            Self::GoToV1(_) => 4,
            Self::StartTrajectoryV1(_) => 5,
            Self::DefineTrajectory(_) => 6,
            Self::Takeoff(_) => 7,
            Self::Land(_) => 8,
            Self::TakeoffWithVelocity(_) => 9,
            Self::LandWithVelocity(_) => 10,
            Self::Spiral(_) => 11,
            Self::GoTo(_) => 12,
            Self::StartTrajectory(_) => 13,
        }
    }

    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let (&cmd, body) = payload.split_first().ok_or(DecodeError::WrongLength {
            expected: 1,
            got: 0,
        })?;
        let takeoff_land = |body| -> Result<TakeoffLand, DecodeError> {
            let mut r = Reader::exact(body, 14)?;
            Ok(TakeoffLand {
                group_mask: r.u8()?,
                height_m: r.f32()?,
                yaw_rad: r.f32()?,
                use_current_yaw: r.bool("use_current_yaw")?,
                duration_s: r.f32()?,
            })
        };
        let with_velocity = |body| -> Result<TakeoffLandVelocity, DecodeError> {
            let mut r = Reader::exact(body, 15)?;
            Ok(TakeoffLandVelocity {
                group_mask: r.u8()?,
                height_m: r.f32()?,
                height_is_relative: r.bool("height_is_relative")?,
                yaw_rad: r.f32()?,
                use_current_yaw: r.bool("use_current_yaw")?,
                velocity_m_s: r.f32()?,
            })
        };
        Ok(match cmd {
            0 | 3 => {
                let group_mask = Reader::exact(body, 1)?.u8()?;
                if cmd == 0 {
                    Self::SetGroupMask { group_mask }
                } else {
                    Self::Stop { group_mask }
                }
            }
            4 | 12 => {
                let mut r = Reader::exact(body, if cmd == 4 { 22 } else { 23 })?;
                let group_mask = r.u8()?;
                let relative = r.bool("relative")?;
                let linear = if cmd == 12 { r.bool("linear")? } else { false };
                let pos_m = r.f32x3()?;
                let g = GoTo {
                    group_mask,
                    relative,
                    linear,
                    pos_m,
                    yaw_rad: r.f32()?,
                    duration_s: r.f32()?,
                };
                if cmd == 4 {
                    Self::GoToV1(g)
                } else {
                    Self::GoTo(g)
                }
            }
            5 => {
                let mut r = Reader::exact(body, 8)?;
                let group_mask = r.u8()?;
                let relative = r.bool("relative")?;
                Self::StartTrajectoryV1(StartTrajectory {
                    group_mask,
                    relative_position: relative,
                    relative_yaw: relative,
                    reversed: r.bool("reversed")?,
                    trajectory_id: r.u8()?,
                    time_scale: r.f32()?,
                })
            }
            13 => {
                let mut r = Reader::exact(body, 9)?;
                Self::StartTrajectory(StartTrajectory {
                    group_mask: r.u8()?,
                    relative_position: r.bool("relative_position")?,
                    relative_yaw: r.bool("relative_yaw")?,
                    reversed: r.bool("reversed")?,
                    trajectory_id: r.u8()?,
                    time_scale: r.f32()?,
                })
            }
            6 => {
                let mut r = Reader::exact(body, 8)?;
                Self::DefineTrajectory(DefineTrajectory {
                    trajectory_id: r.u8()?,
                    location: r.u8()?,
                    trajectory_type: r.u8()?,
                    offset: r.u32()?,
                    n_pieces: r.u8()?,
                })
            }
            7 => Self::Takeoff(takeoff_land(body)?),
            8 => Self::Land(takeoff_land(body)?),
            9 => Self::TakeoffWithVelocity(with_velocity(body)?),
            10 => Self::LandWithVelocity(with_velocity(body)?),
            11 => {
                let mut r = Reader::exact(body, 23)?;
                Self::Spiral(Spiral {
                    group_mask: r.u8()?,
                    sideways: r.bool("sideways")?,
                    clockwise: r.bool("clockwise")?,
                    phi_rad: r.f32()?,
                    r0_m: r.f32()?,
                    rf_m: r.f32()?,
                    dz_m: r.f32()?,
                    duration_s: r.f32()?,
                })
            }
            ty => {
                return Err(DecodeError::UnknownType {
                    port: Port::HighLevel,
                    channel: 0,
                    ty,
                });
            }
        })
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        w.u8(self.command());
        match self {
            Self::SetGroupMask { group_mask } | Self::Stop { group_mask } => {
                w.u8(*group_mask);
            }
            Self::GoToV1(g) | Self::GoTo(g) => {
                w.u8(g.group_mask).bool(g.relative);
                if matches!(self, Self::GoTo(_)) {
                    w.bool(g.linear);
                }
                w.f32x3(g.pos_m).f32(g.yaw_rad).f32(g.duration_s);
            }
            Self::StartTrajectoryV1(s) => {
                w.u8(s.group_mask)
                    .bool(s.relative_position)
                    .bool(s.reversed)
                    .u8(s.trajectory_id)
                    .f32(s.time_scale);
            }
            Self::StartTrajectory(s) => {
                w.u8(s.group_mask)
                    .bool(s.relative_position)
                    .bool(s.relative_yaw)
                    .bool(s.reversed);
                w.u8(s.trajectory_id).f32(s.time_scale);
            }
            Self::DefineTrajectory(d) => {
                w.u8(d.trajectory_id)
                    .u8(d.location)
                    .u8(d.trajectory_type)
                    .u32(d.offset)
                    .u8(d.n_pieces);
            }
            Self::Takeoff(t) | Self::Land(t) => {
                w.u8(t.group_mask)
                    .f32(t.height_m)
                    .f32(t.yaw_rad)
                    .bool(t.use_current_yaw)
                    .f32(t.duration_s);
            }
            Self::TakeoffWithVelocity(t) | Self::LandWithVelocity(t) => {
                w.u8(t.group_mask)
                    .f32(t.height_m)
                    .bool(t.height_is_relative);
                w.f32(t.yaw_rad).bool(t.use_current_yaw).f32(t.velocity_m_s);
            }
            Self::Spiral(s) => {
                w.u8(s.group_mask).bool(s.sideways).bool(s.clockwise);
                w.f32(s.phi_rad)
                    .f32(s.r0_m)
                    .f32(s.rf_m)
                    .f32(s.dz_m)
                    .f32(s.duration_s);
            }
        }
    }
}

/// The high-level commander's answer to every command: `[command, first two payload bytes
/// echoed, errno]` (0 = ok, `ENOEXEC` = unknown command).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HighLevelReply {
    /// The command answered.
    pub command: u8,
    /// The command's first two payload bytes (e.g. the group mask).
    pub echo: [u8; 2],
    /// 0 on success, else an errno.
    pub errno: u8,
}

impl HighLevelReply {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let mut r = Reader::exact(payload, 4)?;
        Ok(Self {
            command: r.u8()?,
            echo: r.array()?,
            errno: r.u8()?,
        })
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        w.u8(self.command).bytes(&self.echo).u8(self.errno);
    }
}
