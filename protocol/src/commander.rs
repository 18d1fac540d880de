//! Streamed setpoints: the legacy RPYT commander (port 3) and the generic setpoints and meta
//! commands (port 7), as Bitcraze's CRTP documentation lays them out; byte vectors cross-checked against
//! cflib 0.1.34 in `tests/cflib_interop.rs`.
//!
//! Every field holds the value **as sent on the wire**. Sign conventions to know:
//! * RPYT: the stock Python client sends `-pitch` (its API takes pitch nose-up positive, the
//!   wire carries the "legacy CF2" inverted pitch), and the firmware negates the yaw rate
//!   ("legacy rate input is inverted"). [`Rpyt::from_client`] does the client's conversion.
//! * Generic types 1, 2, 5 (legacy velocity-world, z-distance, hover): the firmware negates the
//!   yaw rate; types 8, 9, 10 carry the same layout without the negation. The Python client
//!   sends `-yawrate` with the legacy ids (protocol version ≤ 8).
//! * Manual (type 11): the Python client sends `-pitch` too.
//!
//! Floats are kept as raw `f32` (NaN and infinities included): validating them is the
//! receiver's business.

use crate::bounded::BoundedVec;
use crate::error::DecodeError;
use crate::header::Port;
use crate::wire::{Reader, Writer};

/// Legacy setpoint, port 3 channel 0: 14 bytes `f32 roll, f32 pitch, f32 yaw, u16 thrust`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Rpyt {
    /// Roll [deg] (or [deg/s] when `flightmode.stabModeRoll = 0`).
    pub roll_deg: f32,
    /// Pitch as on the wire [deg]: the *negated* pitch of the Python client's API.
    pub pitch_deg: f32,
    /// Yaw rate as on the wire [deg/s]; the firmware uses `-yaw_rate_deg_s`.
    pub yaw_rate_deg_s: f32,
    /// Thrust, 0..=65535 (firmware: below 1000 → 0, clamped at 60000; thrust lock until a 0).
    pub thrust: u16,
}

impl Rpyt {
    /// The packet the Python client's `send_setpoint(roll, pitch, yawrate, thrust)` sends.
    pub fn from_client(roll_deg: f32, pitch_deg: f32, yaw_rate_deg_s: f32, thrust: u16) -> Self {
        Self {
            roll_deg,
            pitch_deg: -pitch_deg,
            yaw_rate_deg_s,
            thrust,
        }
    }

    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let mut r = Reader::exact(payload, 14)?;
        Ok(Self {
            roll_deg: r.f32()?,
            pitch_deg: r.f32()?,
            yaw_rate_deg_s: r.f32()?,
            thrust: r.u16()?,
        })
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        w.f32(self.roll_deg)
            .f32(self.pitch_deg)
            .f32(self.yaw_rate_deg_s)
            .u16(self.thrust);
    }
}

/// Velocity in the world frame with a yaw rate (generic types 1 and 8).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct VelocityWorld {
    /// Velocity `[vx, vy, vz]` in the world frame [m/s].
    pub vel_m_s: [f32; 3],
    /// Yaw rate [deg/s] (negated by the firmware for type 1).
    pub yaw_rate_deg_s: f32,
}

/// Roll, pitch, yaw rate and height (generic types 2 and 9).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ZDistance {
    /// Roll [deg].
    pub roll_deg: f32,
    /// Pitch [deg].
    pub pitch_deg: f32,
    /// Yaw rate [deg/s] (negated by the firmware for type 2).
    pub yaw_rate_deg_s: f32,
    /// Height above ground [m].
    pub z_m: f32,
}

/// Body-frame horizontal velocity, yaw rate and height (generic types 5 and 10).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Hover {
    /// Forward velocity in the body frame [m/s].
    pub vx_body_m_s: f32,
    /// Leftward velocity in the body frame [m/s].
    pub vy_body_m_s: f32,
    /// Yaw rate [deg/s] (negated by the firmware for type 5).
    pub yaw_rate_deg_s: f32,
    /// Height above ground [m].
    pub z_m: f32,
}

/// Roll, pitch, yaw rate and climb rate (generic type 4).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AltHold {
    /// Roll (the firmware comment says rad, the field it fills is in deg; the stock firmware converts it as degrees).
    pub roll: f32,
    /// Pitch (same unit caveat as `roll`).
    pub pitch: f32,
    /// Yaw rate [deg/s].
    pub yaw_rate_deg_s: f32,
    /// Vertical velocity [m/s].
    pub vz_m_s: f32,
}

/// RC emulation (generic type 3): channel pulse widths [µs], 1000..2000 with 1500 centred.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Cppm {
    /// Roll channel [µs].
    pub roll_us: u16,
    /// Pitch channel [µs].
    pub pitch_us: u16,
    /// Yaw channel [µs].
    pub yaw_us: u16,
    /// Thrust channel [µs].
    pub thrust_us: u16,
    /// Up to 10 auxiliary channels [µs].
    pub aux_us: BoundedVec<u16, 10>,
}

/// Absolute position and yaw (generic type 7).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Position {
    /// Position `[x, y, z]` in the world frame [m].
    pub pos_m: [f32; 3],
    /// Absolute yaw [deg].
    pub yaw_deg: f32,
}

/// Full state (generic type 6), fixed-point as on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FullState {
    /// Position [mm].
    pub pos_mm: [i16; 3],
    /// Velocity [mm/s].
    pub vel_mm_s: [i16; 3],
    /// Acceleration [mm/s²].
    pub acc_mm_s2: [i16; 3],
    /// Attitude, compressed with [`crate::compress_quat`].
    pub quat: u32,
    /// Body rates roll, pitch, yaw [mrad/s] (the firmware reads milliradians; the Python client
    /// documents degrees but just multiplies its argument by 1000).
    pub rate_mrad_s: [i16; 3],
}

/// Rounds `value · scale` to an `i16`, saturating (NaN → 0): metres to millimetres etc.
pub fn to_fixed_i16(value: f32, scale: f32) -> i16 {
    // `as` saturates and maps NaN to 0.
    libm::roundf(value * scale) as i16
}

impl FullState {
    /// A full-state setpoint from SI values: position [m], velocity [m/s], acceleration
    /// [m/s²], attitude quaternion `[x, y, z, w]` (normalised), body rates [rad/s].
    /// Out-of-range values saturate at the `i16` limits (±32.767 m).
    pub fn from_si(
        pos_m: [f32; 3],
        vel_m_s: [f32; 3],
        acc_m_s2: [f32; 3],
        quat_xyzw: [f32; 4],
        rate_rad_s: [f32; 3],
    ) -> Self {
        let milli = |v: [f32; 3]| v.map(|x| to_fixed_i16(x, 1000.0));
        Self {
            pos_mm: milli(pos_m),
            vel_mm_s: milli(vel_m_s),
            acc_mm_s2: milli(acc_m_s2),
            quat: crate::compress_quat(quat_xyzw),
            rate_mrad_s: milli(rate_rad_s),
        }
    }
}

/// Manual control (generic type 11): attitude or rates, yaw rate, raw thrust.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Manual {
    /// Roll [deg], or [deg/s] when `rate`.
    pub roll: f32,
    /// Pitch as on the wire [deg] or [deg/s] (the Python client sends `-pitch`).
    pub pitch: f32,
    /// Yaw rate [deg/s].
    pub yaw_rate_deg_s: f32,
    /// Thrust 0..=65535 (the Python client maps 0..100 % to 10001..60000).
    pub thrust: u16,
    /// Roll and pitch are rates, not angles.
    pub rate: bool,
}

impl Manual {
    /// The packet the Python client's `send_setpoint_manual` sends.
    pub fn from_client(
        roll: f32,
        pitch: f32,
        yaw_rate_deg_s: f32,
        thrust_percent: f32,
        rate: bool,
    ) -> Self {
        let thrust = (10001.0 + 0.01 * thrust_percent * (60000.0 - 10001.0)) as u16;
        Self {
            roll,
            pitch: -pitch,
            yaw_rate_deg_s,
            thrust,
            rate,
        }
    }
}

/// A generic setpoint, port 7 channel 0: a type byte then the packed struct.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Setpoint {
    /// 0: motors off, controllers disabled.
    Stop,
    /// 1: velocity in the world frame, yaw rate negated by the firmware.
    VelocityWorldLegacy(VelocityWorld),
    /// 2: z distance, yaw rate negated by the firmware.
    ZDistanceLegacy(ZDistance),
    /// 3: RC emulation.
    Cppm(Cppm),
    /// 4: altitude hold.
    AltHold(AltHold),
    /// 5: hover, yaw rate negated by the firmware.
    HoverLegacy(Hover),
    /// 6: full state.
    FullState(FullState),
    /// 7: position.
    Position(Position),
    /// 8: velocity in the world frame.
    VelocityWorld(VelocityWorld),
    /// 9: z distance.
    ZDistance(ZDistance),
    /// 10: hover.
    Hover(Hover),
    /// 11: manual.
    Manual(Manual),
}

impl Setpoint {
    /// The type byte.
    pub fn type_id(&self) -> u8 {
        match self {
            Self::Stop => 0,
            Self::VelocityWorldLegacy(_) => 1,
            Self::ZDistanceLegacy(_) => 2,
            Self::Cppm(_) => 3,
            Self::AltHold(_) => 4,
            Self::HoverLegacy(_) => 5,
            Self::FullState(_) => 6,
            Self::Position(_) => 7,
            Self::VelocityWorld(_) => 8,
            Self::ZDistance(_) => 9,
            Self::Hover(_) => 10,
            Self::Manual(_) => 11,
        }
    }

    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        let (&ty, body) = payload.split_first().ok_or(DecodeError::WrongLength {
            expected: 1,
            got: 0,
        })?;
        let f4 = |body: &[u8]| -> Result<[f32; 4], DecodeError> {
            let mut r = Reader::exact(body, 16)?;
            Ok([r.f32()?, r.f32()?, r.f32()?, r.f32()?])
        };
        let vel = |b| {
            f4(b).map(|[x, y, z, r]| VelocityWorld {
                vel_m_s: [x, y, z],
                yaw_rate_deg_s: r,
            })
        };
        let zd = |b| {
            f4(b).map(|[a, b, c, d]| ZDistance {
                roll_deg: a,
                pitch_deg: b,
                yaw_rate_deg_s: c,
                z_m: d,
            })
        };
        let hover = |b| {
            f4(b).map(|[a, b, c, d]| Hover {
                vx_body_m_s: a,
                vy_body_m_s: b,
                yaw_rate_deg_s: c,
                z_m: d,
            })
        };
        Ok(match ty {
            0 => {
                Reader::exact(body, 0)?;
                Self::Stop
            }
            1 => Self::VelocityWorldLegacy(vel(body)?),
            2 => Self::ZDistanceLegacy(zd(body)?),
            3 => {
                let mut r = Reader::new(body);
                let hdr = r.u8().map_err(|_| DecodeError::WrongLength {
                    expected: 9,
                    got: body.len(),
                })?;
                if hdr & 0xF0 != 0 {
                    return Err(DecodeError::InvalidValue {
                        field: "cppm reserved bits",
                    });
                }
                let n = usize::from(hdr & 0x0F);
                if n > 10 {
                    return Err(DecodeError::InvalidValue {
                        field: "cppm aux channel count",
                    });
                }
                let mut r = Reader::exact(body, 9 + 2 * n)?;
                r.u8()?;
                let (roll_us, pitch_us, yaw_us, thrust_us) =
                    (r.u16()?, r.u16()?, r.u16()?, r.u16()?);
                let mut aux_us = BoundedVec::new();
                for _ in 0..n {
                    aux_us.push(r.u16()?).map_err(|_| DecodeError::Truncated)?;
                }
                Self::Cppm(Cppm {
                    roll_us,
                    pitch_us,
                    yaw_us,
                    thrust_us,
                    aux_us,
                })
            }
            4 => {
                let [roll, pitch, yaw_rate_deg_s, vz_m_s] = f4(body)?;
                Self::AltHold(AltHold {
                    roll,
                    pitch,
                    yaw_rate_deg_s,
                    vz_m_s,
                })
            }
            5 => Self::HoverLegacy(hover(body)?),
            6 => {
                let mut r = Reader::exact(body, 28)?;
                Self::FullState(FullState {
                    pos_mm: r.i16x3()?,
                    vel_mm_s: r.i16x3()?,
                    acc_mm_s2: r.i16x3()?,
                    quat: r.u32()?,
                    rate_mrad_s: r.i16x3()?,
                })
            }
            7 => {
                let [x, y, z, yaw_deg] = f4(body)?;
                Self::Position(Position {
                    pos_m: [x, y, z],
                    yaw_deg,
                })
            }
            8 => Self::VelocityWorld(vel(body)?),
            9 => Self::ZDistance(zd(body)?),
            10 => Self::Hover(hover(body)?),
            11 => {
                let mut r = Reader::exact(body, 15)?;
                Self::Manual(Manual {
                    roll: r.f32()?,
                    pitch: r.f32()?,
                    yaw_rate_deg_s: r.f32()?,
                    thrust: r.u16()?,
                    rate: r.bool("manual rate")?,
                })
            }
            ty => {
                return Err(DecodeError::UnknownType {
                    port: Port::GenericSetpoint,
                    channel: 0,
                    ty,
                });
            }
        })
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        w.u8(self.type_id());
        match self {
            Self::Stop => {}
            Self::VelocityWorldLegacy(v) | Self::VelocityWorld(v) => {
                w.f32x3(v.vel_m_s).f32(v.yaw_rate_deg_s);
            }
            Self::ZDistanceLegacy(v) | Self::ZDistance(v) => {
                w.f32(v.roll_deg)
                    .f32(v.pitch_deg)
                    .f32(v.yaw_rate_deg_s)
                    .f32(v.z_m);
            }
            Self::Cppm(c) => {
                w.u8(c.aux_us.len() as u8);
                w.u16(c.roll_us)
                    .u16(c.pitch_us)
                    .u16(c.yaw_us)
                    .u16(c.thrust_us);
                for &a in c.aux_us.iter() {
                    w.u16(a);
                }
            }
            Self::AltHold(v) => {
                w.f32(v.roll)
                    .f32(v.pitch)
                    .f32(v.yaw_rate_deg_s)
                    .f32(v.vz_m_s);
            }
            Self::HoverLegacy(v) | Self::Hover(v) => {
                w.f32(v.vx_body_m_s)
                    .f32(v.vy_body_m_s)
                    .f32(v.yaw_rate_deg_s)
                    .f32(v.z_m);
            }
            Self::FullState(s) => {
                w.i16x3(s.pos_mm)
                    .i16x3(s.vel_mm_s)
                    .i16x3(s.acc_mm_s2)
                    .u32(s.quat)
                    .i16x3(s.rate_mrad_s);
            }
            Self::Position(p) => {
                w.f32x3(p.pos_m).f32(p.yaw_deg);
            }
            Self::Manual(m) => {
                w.f32(m.roll)
                    .f32(m.pitch)
                    .f32(m.yaw_rate_deg_s)
                    .u16(m.thrust)
                    .bool(m.rate);
            }
        }
    }
}

/// A meta command, port 7 channel 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum MetaCommand {
    /// 0: hand control back to the high-level commander (`commanderRelaxPriority`); the
    /// argument is ignored by current firmware.
    NotifySetpointsStop {
        /// How long the last streamed setpoint stays valid [ms].
        remain_valid_ms: u32,
    },
}

impl MetaCommand {
    pub(crate) fn decode(payload: &[u8]) -> Result<Self, DecodeError> {
        match payload.first() {
            Some(0) => {
                let mut r = Reader::exact(payload, 5)?;
                r.u8()?;
                Ok(Self::NotifySetpointsStop {
                    remain_valid_ms: r.u32()?,
                })
            }
            Some(&ty) => Err(DecodeError::UnknownType {
                port: Port::GenericSetpoint,
                channel: 1,
                ty,
            }),
            None => Err(DecodeError::WrongLength {
                expected: 5,
                got: 0,
            }),
        }
    }

    pub(crate) fn encode(&self, w: &mut Writer) {
        match self {
            Self::NotifySetpointsStop { remain_valid_ms } => {
                w.u8(0).u32(*remain_valid_ms);
            }
        }
    }
}
