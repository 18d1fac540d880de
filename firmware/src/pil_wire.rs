//! The processor-in-the-loop channel: the binary frames the host simulator and the firmware
//! running on an emulated STM32F405 exchange (`docs/pil.md`). Written once, used by both ends
//! (the guest in `firmware/pil/`, the host in `pil/`).
//!
//! Every frame is a 4-byte header — [`MAGIC`], [`VERSION`], the frame kind, the payload length
//! (at most [`MAX_PAYLOAD`]) — and its payload, little-endian. `f32` values travel as their bit
//! patterns, so a NaN or a signed zero arrives exactly as it left: the point of the channel is
//! a bit-for-bit comparison of two builds of the same flight code.
//!
//! One tick in lock-step: the host sends what the drone received since the previous tick
//! ([`HostFrame::Command`], [`HostFrame::Crtp`]) and then [`HostFrame::Tick`]; the guest answers
//! every tick with one [`GuestFrame::TickReply`] (motor output, the tick's instruction count and
//! stack depth, the firmware's events). Before the first tick the host sends the parameter
//! table ([`HostFrame::Param`]) and [`HostFrame::Start`].

use crate::math::{Quat, Vec3};
use crate::types::{
    Command, Event, EventKind, ImuSample, ManualInput, MocapPose, MotorOutput, PowerSample,
    Setpoint, TickInput, YawSetpoint,
};

/// First byte of every frame.
pub const MAGIC: u8 = b'S';
/// Version of this frame format; a peer with another version is refused.
pub const VERSION: u8 = 1;
/// Header length [bytes]: magic, version, kind, payload length.
pub const HEADER_LEN: usize = 4;
/// Largest payload [bytes].
pub const MAX_PAYLOAD: usize = 255;
/// Largest frame [bytes].
pub const MAX_FRAME: usize = HEADER_LEN + MAX_PAYLOAD;
/// Largest CRTP packet carried (header byte and up to 30 payload bytes, with room to spare).
pub const CRTP_MAX: usize = 32;
/// Instructions in the guest's calibration loop (5,000 iterations of `subs` and `bne`).
pub const CALIBRATION_INSTRUCTIONS: u32 = 10_000;
/// Most events one tick reply carries; more wait for the next reply (they keep their tick).
pub const MAX_EVENTS_PER_REPLY: usize = 8;

/// Frame kinds, host to guest.
mod kind {
    pub const PARAM: u8 = 0x01;
    pub const START: u8 = 0x02;
    pub const COMMAND: u8 = 0x03;
    pub const CRTP: u8 = 0x04;
    pub const TICK: u8 = 0x05;
    pub const QUIT: u8 = 0x06;
    pub const READY: u8 = 0x81;
    pub const TICK_REPLY: u8 = 0x82;
    pub const START_FAILED: u8 = 0x83;
}

/// Why bytes are not a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WireError {
    /// The first byte is not [`MAGIC`] (the stream is out of step).
    BadMagic(u8),
    /// Another frame-format version.
    BadVersion(u8),
    /// A frame kind this end does not take.
    UnknownKind(u8),
    /// The payload is shorter or longer than its kind needs.
    BadLength {
        /// Frame kind.
        kind: u8,
        /// Payload length received [bytes].
        len: usize,
    },
    /// A field holds a value no encoder writes (an unknown command or event tag, a CRTP
    /// packet longer than [`CRTP_MAX`], more than [`MAX_EVENTS_PER_REPLY`] events).
    BadValue {
        /// Frame kind.
        kind: u8,
    },
    /// Fewer bytes than the header says.
    Truncated,
}

/// What the host sends the guest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HostFrame {
    /// One entry of the parameter table, by index in `PARAM_TABLE`, before [`HostFrame::Start`].
    Param {
        /// Index in [`crate::PARAM_TABLE`].
        index: u16,
        /// Value in the parameter's unit.
        value: f32,
    },
    /// Builds the drone with the parameters received so far.
    Start {
        /// Last byte of the drone's radio address (packed poses are matched against it).
        radio_id: u8,
    },
    /// A command the host's firmware accepted.
    Command(Command),
    /// An uplink CRTP packet (header byte and payload) the host's CRTP side accepted.
    Crtp {
        /// Bytes used in `bytes`.
        len: u8,
        /// The packet, zero-padded.
        bytes: [u8; CRTP_MAX],
    },
    /// One 500 Hz tick.
    Tick(TickInput),
    /// The run is over: the guest exits.
    Quit,
}

/// The guest's answer to one tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TickReply {
    /// Motor output of the tick.
    pub motors: MotorOutput,
    /// Instructions the tick took on the guest (its TIM2 under `-icount shift=0`).
    pub instructions: u32,
    /// Deepest stack the tick used below its caller's frame [bytes] (stack painting).
    pub stack_bytes: u32,
    /// Commands and CRTP packets the guest refused since the previous reply (the host forwards
    /// only what its own firmware accepted, so anything but 0 is a divergence).
    pub refused: u16,
    /// Events the firmware raised, oldest first.
    pub events: [Option<Event>; MAX_EVENTS_PER_REPLY],
}

/// What the guest sends the host.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GuestFrame {
    /// The guest has opened its channel and waits for the parameter table.
    Ready {
        /// The guest's [`VERSION`].
        version: u8,
        /// Size of the painted stack window [bytes]: the most a tick's depth can read.
        stack_window_bytes: u32,
        /// What the instruction counter read over a loop of exactly
        /// [`CALIBRATION_INSTRUCTIONS`] instructions (the check that it counts instructions).
        calibration: u32,
    },
    /// Answer to [`HostFrame::Start`] when a parameter was refused (nothing was started).
    StartFailed {
        /// Index of the refused parameter.
        index: u16,
    },
    /// Answer to one [`HostFrame::Tick`].
    TickReply(TickReply),
}

/// Writes fields into a frame buffer.
struct Writer<'a> {
    buf: &'a mut [u8; MAX_FRAME],
    pos: usize,
}

impl<'a> Writer<'a> {
    fn new(buf: &'a mut [u8; MAX_FRAME], kind: u8) -> Self {
        buf[0] = MAGIC;
        buf[1] = VERSION;
        buf[2] = kind;
        Self {
            buf,
            pos: HEADER_LEN,
        }
    }
    fn bytes(&mut self, b: &[u8]) {
        // Every encoder writes well under MAX_PAYLOAD (the tests check the largest).
        let end = (self.pos + b.len()).min(MAX_FRAME);
        let n = end - self.pos;
        self.buf[self.pos..end].copy_from_slice(&b[..n]);
        self.pos = end;
    }
    fn u8(&mut self, v: u8) {
        self.bytes(&[v]);
    }
    fn u16(&mut self, v: u16) {
        self.bytes(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }
    fn vec3(&mut self, v: Vec3) {
        self.f32(v.x);
        self.f32(v.y);
        self.f32(v.z);
    }
    fn finish(self) -> usize {
        self.buf[3] = (self.pos - HEADER_LEN) as u8;
        self.pos
    }
}

/// Reads fields from a payload; every read past the end is an error.
struct Reader<'a> {
    buf: &'a [u8],
    kind: u8,
}

impl<'a> Reader<'a> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], WireError> {
        let (head, rest) = self.buf.split_at_checked(N).ok_or(WireError::BadLength {
            kind: self.kind,
            len: self.buf.len(),
        })?;
        self.buf = rest;
        let mut out = [0u8; N];
        out.copy_from_slice(head);
        Ok(out)
    }
    fn u8(&mut self) -> Result<u8, WireError> {
        Ok(self.take::<1>()?[0])
    }
    fn u16(&mut self) -> Result<u16, WireError> {
        Ok(u16::from_le_bytes(self.take()?))
    }
    fn u32(&mut self) -> Result<u32, WireError> {
        Ok(u32::from_le_bytes(self.take()?))
    }
    fn f32(&mut self) -> Result<f32, WireError> {
        Ok(f32::from_bits(self.u32()?))
    }
    fn vec3(&mut self) -> Result<Vec3, WireError> {
        Ok(Vec3::new(self.f32()?, self.f32()?, self.f32()?))
    }
    fn bad(&self) -> WireError {
        WireError::BadValue { kind: self.kind }
    }
    /// The payload must be used up exactly.
    fn end(self, len: usize) -> Result<(), WireError> {
        if self.buf.is_empty() {
            Ok(())
        } else {
            Err(WireError::BadLength {
                kind: self.kind,
                len,
            })
        }
    }
}

/// Checks a header: returns the frame kind and the payload length.
pub fn parse_header(header: &[u8; HEADER_LEN]) -> Result<(u8, usize), WireError> {
    if header[0] != MAGIC {
        return Err(WireError::BadMagic(header[0]));
    }
    if header[1] != VERSION {
        return Err(WireError::BadVersion(header[1]));
    }
    Ok((header[2], usize::from(header[3])))
}

/// Splits one whole frame off the front of `bytes`: its kind, payload and total length.
fn split_frame(bytes: &[u8]) -> Result<(u8, &[u8], usize), WireError> {
    let header: &[u8; HEADER_LEN] = bytes.first_chunk().ok_or(WireError::Truncated)?;
    let (kind, len) = parse_header(header)?;
    let payload = bytes
        .get(HEADER_LEN..HEADER_LEN + len)
        .ok_or(WireError::Truncated)?;
    Ok((kind, payload, HEADER_LEN + len))
}

fn encode_command(w: &mut Writer<'_>, c: &Command) {
    match *c {
        Command::Takeoff { height_m } => {
            w.u8(1);
            w.f32(height_m);
        }
        Command::Land => w.u8(2),
        Command::GoTo {
            position_m,
            yaw_rad,
        } => {
            w.u8(3);
            w.vec3(position_m);
            w.f32(yaw_rad);
        }
        Command::Setpoint(s) => {
            w.u8(4);
            w.vec3(s.position_m);
            w.vec3(s.velocity_m_s);
            w.vec3(s.acceleration_m_s2);
            match s.yaw {
                YawSetpoint::Angle(a) => {
                    w.u8(0);
                    w.f32(a);
                }
                YawSetpoint::Rate(r) => {
                    w.u8(1);
                    w.f32(r);
                }
            }
        }
        Command::StopStreaming => w.u8(5),
        Command::Manual(m) => {
            w.u8(6);
            w.f32(m.roll_deg);
            w.f32(m.pitch_deg);
            w.f32(m.yaw_rate_deg_s);
            w.u16(m.thrust);
        }
        Command::EmergencyStop => w.u8(7),
        Command::Reset => w.u8(8),
    }
}

fn decode_command(r: &mut Reader<'_>) -> Result<Command, WireError> {
    Ok(match r.u8()? {
        1 => Command::Takeoff { height_m: r.f32()? },
        2 => Command::Land,
        3 => Command::GoTo {
            position_m: r.vec3()?,
            yaw_rad: r.f32()?,
        },
        4 => {
            let position_m = r.vec3()?;
            let velocity_m_s = r.vec3()?;
            let acceleration_m_s2 = r.vec3()?;
            let yaw = match r.u8()? {
                0 => YawSetpoint::Angle(r.f32()?),
                1 => YawSetpoint::Rate(r.f32()?),
                _ => return Err(r.bad()),
            };
            Command::Setpoint(Setpoint {
                position_m,
                velocity_m_s,
                acceleration_m_s2,
                yaw,
            })
        }
        5 => Command::StopStreaming,
        6 => Command::Manual(ManualInput {
            roll_deg: r.f32()?,
            pitch_deg: r.f32()?,
            yaw_rate_deg_s: r.f32()?,
            thrust: r.u16()?,
        }),
        7 => Command::EmergencyStop,
        8 => Command::Reset,
        _ => return Err(r.bad()),
    })
}

impl HostFrame {
    /// A CRTP frame for `packet`; `None` when it is longer than [`CRTP_MAX`].
    pub fn crtp(packet: &[u8]) -> Option<Self> {
        let mut bytes = [0u8; CRTP_MAX];
        bytes.get_mut(..packet.len())?.copy_from_slice(packet);
        Some(Self::Crtp {
            len: packet.len() as u8,
            bytes,
        })
    }

    /// Encodes the frame into `buf`; returns its length.
    pub fn encode(&self, buf: &mut [u8; MAX_FRAME]) -> usize {
        match self {
            Self::Param { index, value } => {
                let mut w = Writer::new(buf, kind::PARAM);
                w.u16(*index);
                w.f32(*value);
                w.finish()
            }
            Self::Start { radio_id } => {
                let mut w = Writer::new(buf, kind::START);
                w.u8(*radio_id);
                w.finish()
            }
            Self::Command(c) => {
                let mut w = Writer::new(buf, kind::COMMAND);
                encode_command(&mut w, c);
                w.finish()
            }
            Self::Crtp { len, bytes } => {
                let mut w = Writer::new(buf, kind::CRTP);
                let n = usize::from(*len).min(CRTP_MAX);
                w.bytes(&bytes[..n]);
                w.finish()
            }
            Self::Tick(t) => {
                let mut w = Writer::new(buf, kind::TICK);
                w.vec3(t.imu.gyro_rad_s);
                w.vec3(t.imu.accel_m_s2);
                w.f32(t.power.battery_v);
                w.f32(t.power.current_a);
                match &t.pose {
                    None => w.u8(0),
                    Some(p) => {
                        w.u8(1);
                        w.vec3(p.position_m);
                        let q = p.mocap_from_marker;
                        w.f32(q.w);
                        w.f32(q.x);
                        w.f32(q.y);
                        w.f32(q.z);
                    }
                }
                w.finish()
            }
            Self::Quit => Writer::new(buf, kind::QUIT).finish(),
        }
    }

    /// Decodes a frame of `kind` with `payload` (after [`parse_header`]).
    pub fn decode(kind: u8, payload: &[u8]) -> Result<Self, WireError> {
        let mut r = Reader { buf: payload, kind };
        let frame = match kind {
            kind::PARAM => Self::Param {
                index: r.u16()?,
                value: r.f32()?,
            },
            kind::START => Self::Start { radio_id: r.u8()? },
            kind::COMMAND => Self::Command(decode_command(&mut r)?),
            kind::CRTP => {
                let packet = core::mem::take(&mut r.buf);
                if packet.is_empty() {
                    return Err(WireError::BadValue { kind });
                }
                Self::crtp(packet).ok_or(WireError::BadValue { kind })?
            }
            kind::TICK => {
                let imu = ImuSample {
                    gyro_rad_s: r.vec3()?,
                    accel_m_s2: r.vec3()?,
                };
                let power = PowerSample {
                    battery_v: r.f32()?,
                    current_a: r.f32()?,
                };
                let pose = match r.u8()? {
                    0 => None,
                    1 => Some(MocapPose {
                        position_m: r.vec3()?,
                        mocap_from_marker: Quat {
                            w: r.f32()?,
                            x: r.f32()?,
                            y: r.f32()?,
                            z: r.f32()?,
                        },
                    }),
                    _ => return Err(r.bad()),
                };
                Self::Tick(TickInput { imu, power, pose })
            }
            kind::QUIT => Self::Quit,
            other => return Err(WireError::UnknownKind(other)),
        };
        r.end(payload.len())?;
        Ok(frame)
    }

    /// Decodes the frame at the front of `bytes`; returns it and the bytes it used.
    pub fn decode_from(bytes: &[u8]) -> Result<(Self, usize), WireError> {
        let (kind, payload, used) = split_frame(bytes)?;
        Ok((Self::decode(kind, payload)?, used))
    }
}

impl GuestFrame {
    /// Encodes the frame into `buf`; returns its length.
    pub fn encode(&self, buf: &mut [u8; MAX_FRAME]) -> usize {
        match self {
            Self::Ready {
                version,
                stack_window_bytes,
                calibration,
            } => {
                let mut w = Writer::new(buf, kind::READY);
                w.u8(*version);
                w.u32(*stack_window_bytes);
                w.u32(*calibration);
                w.finish()
            }
            Self::StartFailed { index } => {
                let mut w = Writer::new(buf, kind::START_FAILED);
                w.u16(*index);
                w.finish()
            }
            Self::TickReply(t) => {
                let mut w = Writer::new(buf, kind::TICK_REPLY);
                for p in t.motors.pwm {
                    w.u16(p);
                }
                w.u32(t.instructions);
                w.u32(t.stack_bytes);
                w.u16(t.refused);
                let n = t.events.iter().flatten().count();
                w.u8(n as u8);
                for e in t.events.iter().flatten() {
                    w.u32(e.tick);
                    w.u8(e.kind.code());
                    let d = match e.kind {
                        EventKind::CollisionDetected { direction } => direction,
                        _ => Vec3::ZERO,
                    };
                    w.vec3(d);
                }
                w.finish()
            }
        }
    }

    /// Decodes a frame of `kind` with `payload` (after [`parse_header`]).
    pub fn decode(kind: u8, payload: &[u8]) -> Result<Self, WireError> {
        let mut r = Reader { buf: payload, kind };
        let frame = match kind {
            kind::READY => Self::Ready {
                version: r.u8()?,
                stack_window_bytes: r.u32()?,
                calibration: r.u32()?,
            },
            kind::START_FAILED => Self::StartFailed { index: r.u16()? },
            kind::TICK_REPLY => {
                let mut t = TickReply::default();
                for p in &mut t.motors.pwm {
                    *p = r.u16()?;
                }
                t.instructions = r.u32()?;
                t.stack_bytes = r.u32()?;
                t.refused = r.u16()?;
                let n = usize::from(r.u8()?);
                if n > MAX_EVENTS_PER_REPLY {
                    return Err(r.bad());
                }
                for slot in t.events.iter_mut().take(n) {
                    let tick = r.u32()?;
                    let code = r.u8()?;
                    let direction = r.vec3()?;
                    let kind = EventKind::from_code(code, direction).ok_or(r.bad())?;
                    *slot = Some(Event { tick, kind });
                }
                Self::TickReply(t)
            }
            other => return Err(WireError::UnknownKind(other)),
        };
        r.end(payload.len())?;
        Ok(frame)
    }

    /// Decodes the frame at the front of `bytes`; returns it and the bytes it used.
    pub fn decode_from(bytes: &[u8]) -> Result<(Self, usize), WireError> {
        let (kind, payload, used) = split_frame(bytes)?;
        Ok((Self::decode(kind, payload)?, used))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn host_round_trip(f: HostFrame) {
        let mut buf = [0u8; MAX_FRAME];
        let n = f.encode(&mut buf);
        assert!((HEADER_LEN..=MAX_FRAME).contains(&n));
        assert_eq!(usize::from(buf[3]), n - HEADER_LEN, "{f:?}");
        let (back, used) = HostFrame::decode_from(&buf[..n]).unwrap();
        assert_eq!(used, n);
        // Compare encodings: bit-exact (NaN != NaN under PartialEq).
        let mut again = [0u8; MAX_FRAME];
        assert_eq!(back.encode(&mut again), n);
        assert_eq!(buf[..n], again[..n], "{f:?}");
        if !format!("{f:?}").contains("NaN") {
            assert_eq!(back, f);
        }
    }

    fn guest_round_trip(f: GuestFrame) {
        let mut buf = [0u8; MAX_FRAME];
        let n = f.encode(&mut buf);
        let (back, used) = GuestFrame::decode_from(&buf[..n]).unwrap();
        assert_eq!(used, n);
        assert_eq!(back, f);
    }

    fn pose() -> MocapPose {
        MocapPose {
            position_m: Vec3::new(1.5, -2.25, 0.6),
            mocap_from_marker: Quat {
                w: 0.9,
                x: 0.1,
                y: -0.2,
                z: 0.3,
            },
        }
    }

    #[test]
    fn every_host_frame_round_trips() {
        let sp = Setpoint {
            position_m: Vec3::new(1.0, 2.0, 3.0),
            velocity_m_s: Vec3::new(-0.1, 0.2, -0.3),
            acceleration_m_s2: Vec3::new(4.0, -5.0, 6.0),
            yaw: YawSetpoint::Rate(-0.7),
        };
        let commands = [
            Command::Takeoff { height_m: 0.6 },
            Command::Land,
            Command::GoTo {
                position_m: Vec3::new(0.5, -0.5, 1.0),
                yaw_rad: 1.25,
            },
            Command::Setpoint(sp),
            Command::Setpoint(Setpoint::position(Vec3::new(1.0, 0.0, 0.6), -3.0)),
            Command::StopStreaming,
            Command::Manual(ManualInput {
                roll_deg: 5.0,
                pitch_deg: -3.5,
                yaw_rate_deg_s: 20.0,
                thrust: 40_000,
            }),
            Command::EmergencyStop,
            Command::Reset,
        ];
        for c in commands {
            host_round_trip(HostFrame::Command(c));
        }
        host_round_trip(HostFrame::Param {
            index: 77,
            value: -0.015,
        });
        host_round_trip(HostFrame::Start { radio_id: 0xE7 });
        host_round_trip(HostFrame::crtp(&[0x3C, 1, 2, 3]).unwrap());
        host_round_trip(HostFrame::crtp(&[0xAA; 31]).unwrap());
        host_round_trip(HostFrame::Quit);
        let imu = ImuSample {
            gyro_rad_s: Vec3::new(0.01, -0.02, 0.03),
            accel_m_s2: Vec3::new(0.1, 0.2, 9.81),
        };
        let power = PowerSample {
            battery_v: 3.95,
            current_a: 4.2,
        };
        host_round_trip(HostFrame::Tick(TickInput {
            imu,
            power,
            pose: None,
        }));
        host_round_trip(HostFrame::Tick(TickInput {
            imu,
            power,
            pose: Some(pose()),
        }));
    }

    #[test]
    fn floats_travel_as_their_bit_patterns() {
        let odd = [
            f32::NAN,
            f32::from_bits(0x7FC0_1234),
            -0.0,
            f32::MIN_POSITIVE / 4.0,
            f32::INFINITY,
        ];
        for v in odd {
            let f = HostFrame::Param { index: 3, value: v };
            let mut buf = [0u8; MAX_FRAME];
            let n = f.encode(&mut buf);
            let (HostFrame::Param { value, .. }, _) = HostFrame::decode_from(&buf[..n]).unwrap()
            else {
                panic!("not a param frame");
            };
            assert_eq!(value.to_bits(), v.to_bits());
        }
    }

    #[test]
    fn every_guest_frame_round_trips_with_a_full_event_list() {
        guest_round_trip(GuestFrame::Ready {
            version: VERSION,
            stack_window_bytes: 16 * 1024,
            calibration: CALIBRATION_INSTRUCTIONS + 3,
        });
        guest_round_trip(GuestFrame::StartFailed { index: 12 });
        guest_round_trip(GuestFrame::TickReply(TickReply::default()));
        let kinds = [
            EventKind::TakeoffComplete,
            EventKind::LandingDetected,
            EventKind::CollisionDetected {
                direction: Vec3::new(0.6, -0.8, 0.0),
            },
            EventKind::CollisionReactionDone,
            EventKind::SetpointTimeoutHold,
            EventKind::SetpointTimeoutLand,
            EventKind::PoseLost,
            EventKind::PoseRecovered,
            EventKind::EmergencyStop,
            EventKind::BatteryLow,
            EventKind::FailsafeCut,
        ];
        for chunk in kinds.chunks(MAX_EVENTS_PER_REPLY) {
            let mut t = TickReply {
                motors: MotorOutput {
                    pwm: [0, 1, 65_535, 40_000],
                },
                instructions: 123_456,
                stack_bytes: 2_048,
                refused: 1,
                events: [None; MAX_EVENTS_PER_REPLY],
            };
            for (i, (slot, k)) in t.events.iter_mut().zip(chunk).enumerate() {
                *slot = Some(Event {
                    tick: 1000 + i as u32,
                    kind: *k,
                });
            }
            guest_round_trip(GuestFrame::TickReply(t));
            // The largest reply fits the one-byte length.
            let mut buf = [0u8; MAX_FRAME];
            assert!(GuestFrame::TickReply(t).encode(&mut buf) <= MAX_FRAME);
        }
    }

    #[test]
    fn bad_frames_are_refused_not_misread() {
        let mut buf = [0u8; MAX_FRAME];
        let n = HostFrame::Command(Command::Takeoff { height_m: 0.6 }).encode(&mut buf);
        // Truncated at every length.
        for cut in 0..n {
            assert!(HostFrame::decode_from(&buf[..cut]).is_err(), "cut {cut}");
        }
        let mut bad = buf;
        bad[0] = b'X';
        assert_eq!(
            HostFrame::decode_from(&bad[..n]),
            Err(WireError::BadMagic(b'X'))
        );
        let mut bad = buf;
        bad[1] = VERSION + 1;
        assert_eq!(
            HostFrame::decode_from(&bad[..n]),
            Err(WireError::BadVersion(VERSION + 1))
        );
        let mut bad = buf;
        bad[2] = 0x7F;
        assert_eq!(
            HostFrame::decode_from(&bad[..n]),
            Err(WireError::UnknownKind(0x7F))
        );
        // An unknown command tag.
        let mut bad = buf;
        bad[HEADER_LEN] = 99;
        assert_eq!(
            HostFrame::decode_from(&bad[..n]),
            Err(WireError::BadValue { kind: 0x03 })
        );
        // A payload longer than the kind needs.
        let mut long = buf;
        long[3] += 1;
        assert!(matches!(
            HostFrame::decode_from(&long[..n + 1]),
            Err(WireError::BadLength { .. })
        ));
        // A CRTP payload longer than a packet, and an empty one.
        assert_eq!(
            HostFrame::decode(0x04, &[0u8; CRTP_MAX + 1]),
            Err(WireError::BadValue { kind: 0x04 })
        );
        assert_eq!(
            HostFrame::decode(0x04, &[]),
            Err(WireError::BadValue { kind: 0x04 })
        );
        // Guest frames are not host frames and vice versa.
        let n = GuestFrame::StartFailed { index: 1 }.encode(&mut buf);
        assert_eq!(
            HostFrame::decode_from(&buf[..n]),
            Err(WireError::UnknownKind(0x83))
        );
        // More events than a reply holds.
        let mut t = [0u8; MAX_FRAME];
        let n = GuestFrame::TickReply(TickReply::default()).encode(&mut t);
        t[n - 1] = (MAX_EVENTS_PER_REPLY + 1) as u8;
        assert_eq!(
            GuestFrame::decode_from(&t[..n]),
            Err(WireError::BadValue { kind: 0x82 })
        );
    }

    #[test]
    fn frames_follow_each_other_in_one_buffer() {
        let frames = [
            HostFrame::Command(Command::Land),
            HostFrame::crtp(&[0x10, 9]).unwrap(),
            HostFrame::Quit,
        ];
        let mut stream = [0u8; 3 * MAX_FRAME];
        let mut len = 0;
        for f in &frames {
            let mut buf = [0u8; MAX_FRAME];
            let n = f.encode(&mut buf);
            stream[len..len + n].copy_from_slice(&buf[..n]);
            len += n;
        }
        let mut at = 0;
        for f in &frames {
            let (back, used) = HostFrame::decode_from(&stream[at..len]).unwrap();
            assert_eq!(&back, f);
            at += used;
        }
        assert_eq!(at, len);
    }
}
