//! Vicon Tracker "UDP Object Stream" (the vendor's published protocol description): the packet
//! parser and the receiver task, and the encoder `swarmdeck sim --mocap-out` publishes with
//! (`docs/mocap-stream.md`).
//!
//! Packet (little-endian): `u32 FrameNumber; u8 ItemsInBlock;` then per item `u8 ItemID;
//! u16 ItemDataSize;` and `ItemDataSize` bytes. An object item (`ItemID` 0) has at least 72
//! bytes: `char ItemName[24]` (NUL-padded), `f64 TransX, TransY, TransZ` [mm],
//! `f64 RotX, RotY, RotZ` [rad]. Items of other ids are skipped by their size.
//!
//! Orientation: the three angles are taken as rotations about the **fixed (world) axes X, then
//! Y, then Z** ("static XYZ", the roll–pitch–yaw convention of ROS `quaternion_from_euler`):
//! `R = Rz(RotZ) · Ry(RotY) · Rx(RotX)`, equivalently intrinsic z-y′-x″. This convention is
//! unverified against a real Tracker (no hardware here): check one pose against Tracker's
//! display before flying.

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::time::Instant;

use tokio::net::UdpSocket;

use super::reader::Reader;
use super::{MocapBody, MocapError, MocapFrame, MocapParseError, Publisher, ViconConfig};

/// Tracker's default UDP port for the object stream.
pub const DEFAULT_PORT: u16 = 51001;
/// The item id of an object.
pub const ITEM_OBJECT: u8 = 0;
/// The data size of an object item [bytes]: name (24) + 6 × f64.
pub const OBJECT_DATA_BYTES: usize = 72;
/// The length of the NUL-padded object name [bytes].
pub const NAME_BYTES: usize = 24;

/// One object of a Vicon packet, as sent (units converted by [`ViconObject::to_body`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ViconObject {
    /// The object's name.
    pub name: String,
    /// Translation [mm].
    pub translation_mm: [f64; 3],
    /// Rotation angles about X, Y, Z [rad] (see the module docs for the convention).
    pub rotation_xyz_rad: [f64; 3],
}

impl ViconObject {
    /// The body in metres with a quaternion. Tracker sends an untracked object as all zeros
    /// (position and angles), which is reported with `tracked: false`.
    pub fn to_body(&self) -> MocapBody {
        let position_m = self.translation_mm.map(|mm| (mm / 1000.0) as f32);
        let all_zero = self
            .translation_mm
            .iter()
            .chain(&self.rotation_xyz_rad)
            .all(|&v| v == 0.0);
        let [rx, ry, rz] = self.rotation_xyz_rad;
        let quat = euler_xyz_to_quat_xyzw(rx, ry, rz).map(|v| v as f32);
        MocapBody::new(self.name.clone(), position_m, Some(quat), !all_zero)
    }
}

/// A parsed Vicon packet.
#[derive(Debug, Clone, PartialEq)]
pub struct ViconPacket {
    /// The Tracker frame number.
    pub frame_number: u32,
    /// The object items, in the order sent.
    pub objects: Vec<ViconObject>,
}

/// The quaternion `[x, y, z, w]` of the rotation `Rz(rz) · Ry(ry) · Rx(rx)` (rotations about
/// the fixed X, then Y, then Z axes) [rad].
pub fn euler_xyz_to_quat_xyzw(rx: f64, ry: f64, rz: f64) -> [f64; 4] {
    let (sr, cr) = (rx / 2.0).sin_cos();
    let (sp, cp) = (ry / 2.0).sin_cos();
    let (sy, cy) = (rz / 2.0).sin_cos();
    [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]
}

/// The static-XYZ angles `[rx, ry, rz]` [rad] of the unit quaternion `[x, y, z, w]`: the
/// inverse of [`euler_xyz_to_quat_xyzw`] (`ry` within ±π/2; at ±π/2 exactly, the gimbal lock,
/// `rx` is 0 and `rz` carries the rest). A non-unit quaternion is normalised first.
pub fn quat_xyzw_to_euler_xyz([x, y, z, w]: [f64; 4]) -> [f64; 3] {
    let n = (x * x + y * y + z * z + w * w).sqrt();
    let (x, y, z, w) = if n > 0.0 && n.is_finite() {
        (x / n, y / n, z / n, w / n)
    } else {
        (0.0, 0.0, 0.0, 1.0)
    };
    // R = Rz·Ry·Rx: R20 = −sin ry, R21 = cos ry sin rx, R22 = cos ry cos rx,
    // R10 = cos ry sin rz, R00 = cos ry cos rz.
    let r20 = 2.0 * (x * z - w * y);
    let r21 = 2.0 * (y * z + w * x);
    let r22 = 1.0 - 2.0 * (x * x + y * y);
    // atan2 rather than asin: accurate near ±π/2 too.
    let ry = (-r20).atan2(r21.hypot(r22));
    if r21.hypot(r22) < 1e-9 {
        // Gimbal lock: only rz ∓ rx is defined; rx = 0. R01 = sin(rx)sin(ry)cos(rz) −
        // cos(rx)sin(rz) = −sin rz, R11 = cos rz there.
        let r01 = 2.0 * (x * y - w * z);
        let r11 = 1.0 - 2.0 * (x * x + z * z);
        return [0.0, ry, (-r01).atan2(r11)];
    }
    let rx = r21.atan2(r22);
    let rz = (2.0 * (x * y + w * z)).atan2(1.0 - 2.0 * (y * y + z * z));
    [rx, ry, rz]
}

impl ViconObject {
    /// The object of `body` (metres and a quaternion) as Tracker sends it: millimetres and
    /// static-XYZ angles; an untracked body (or one without orientation, when untracked) is
    /// all zeros, as Tracker sends it. The inverse of [`ViconObject::to_body`].
    pub fn from_body(body: &MocapBody) -> Self {
        if !body.tracked {
            return Self {
                name: body.name.clone(),
                translation_mm: [0.0; 3],
                rotation_xyz_rad: [0.0; 3],
            };
        }
        let q = body
            .quat_xyzw
            .map_or([0.0, 0.0, 0.0, 1.0], |q| q.map(f64::from));
        Self {
            name: body.name.clone(),
            translation_mm: body.position_m.map(|m| f64::from(m) * 1000.0),
            rotation_xyz_rad: quat_xyzw_to_euler_xyz(q),
        }
    }
}

/// Why a packet cannot be encoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ViconEncodeError {
    /// More objects than the one-byte item count holds.
    #[error("{0} objects: a Vicon packet holds at most 255")]
    TooManyObjects(usize),
    /// A name longer than the 24-byte field (with no room for its NUL) or with a NUL in it.
    #[error("object name {0:?}: at most 23 bytes and no NUL")]
    BadName(String),
}

/// Encodes one UDP datagram of the object stream: the inverse of [`parse_packet`] (see the
/// module docs for the layout). Names are NUL-padded to 24 bytes.
pub fn encode_packet(packet: &ViconPacket) -> Result<Vec<u8>, ViconEncodeError> {
    let count = u8::try_from(packet.objects.len())
        .map_err(|_| ViconEncodeError::TooManyObjects(packet.objects.len()))?;
    let mut out = Vec::with_capacity(5 + packet.objects.len() * (3 + OBJECT_DATA_BYTES));
    out.extend_from_slice(&packet.frame_number.to_le_bytes());
    out.push(count);
    for o in &packet.objects {
        let name = o.name.as_bytes();
        if name.len() >= NAME_BYTES || name.contains(&0) {
            return Err(ViconEncodeError::BadName(o.name.clone()));
        }
        out.push(ITEM_OBJECT);
        out.extend_from_slice(&(OBJECT_DATA_BYTES as u16).to_le_bytes());
        let mut field = [0u8; NAME_BYTES];
        field[..name.len()].copy_from_slice(name);
        out.extend_from_slice(&field);
        for v in o.translation_mm.iter().chain(&o.rotation_xyz_rad) {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    Ok(out)
}

/// Parses one UDP datagram of the object stream.
pub fn parse_packet(bytes: &[u8]) -> Result<ViconPacket, MocapParseError> {
    let mut r = Reader::new(bytes);
    let frame_number = r.u32("frame number")?;
    let items = r.u8("item count")?;
    let mut objects = Vec::with_capacity(usize::from(items));
    for _ in 0..items {
        let id = r.u8("item id")?;
        let size_offset = r.pos();
        let size = usize::from(r.u16("item data size")?);
        let mut item = Reader::new(r.take(size, "item data")?);
        if id != ITEM_OBJECT {
            continue;
        }
        if size < OBJECT_DATA_BYTES {
            return Err(MocapParseError::BadCount {
                what: "object item data size (72 expected)",
                offset: size_offset,
                value: size as i64,
            });
        }
        let name = item.take(NAME_BYTES, "object name")?;
        let len = name.iter().position(|&b| b == 0).unwrap_or(NAME_BYTES);
        let name = String::from_utf8_lossy(&name[..len]).into_owned();
        let mut values = [0.0; 6];
        for v in &mut values {
            *v = item.f64("object pose")?;
        }
        objects.push(ViconObject {
            name,
            translation_mm: [values[0], values[1], values[2]],
            rotation_xyz_rad: [values[3], values[4], values[5]],
        });
    }
    Ok(ViconPacket {
        frame_number,
        objects,
    })
}

/// Converts a packet to a [`MocapFrame`].
pub(crate) fn to_mocap_frame(packet: &ViconPacket, received_at: Instant) -> MocapFrame {
    MocapFrame {
        seq: u64::from(packet.frame_number),
        received_at,
        bodies: packet.objects.iter().map(ViconObject::to_body).collect(),
    }
}

/// Binds the receiving socket: `addr` is a local address, or a multicast group to join.
pub(crate) async fn bind(config: &ViconConfig) -> Result<UdpSocket, MocapError> {
    match config.addr {
        IpAddr::V4(group) if group.is_multicast() => {
            super::bind_multicast(group, config.port, None)
        }
        addr => UdpSocket::bind(SocketAddr::new(addr, config.port))
            .await
            .map_err(|e| MocapError::io(format!("bind Vicon UDP port {addr}:{}", config.port), e)),
    }
}

/// The unspecified IPv4 address, the default of `vicon-udp://:PORT`.
pub(crate) const ANY: IpAddr = IpAddr::V4(Ipv4Addr::UNSPECIFIED);

/// Receives packets until the handle is dropped.
pub(crate) async fn run(socket: UdpSocket, publisher: Publisher) {
    let mut buf = vec![0u8; 65_536];
    loop {
        match socket.recv_from(&mut buf).await {
            Ok((n, _)) => {
                let received_at = Instant::now();
                match parse_packet(&buf[..n]) {
                    Ok(packet) => publisher.publish(to_mocap_frame(&packet, received_at)),
                    Err(_) => publisher.malformed(),
                }
            }
            Err(e) => {
                publisher
                    .socket_error(format!("Vicon UDP socket: {e}"))
                    .await
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 4], b: [f64; 4]) -> bool {
        // q and −q are the same rotation.
        let d1: f64 = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum();
        let d2: f64 = a.iter().zip(&b).map(|(x, y)| (x + y).abs()).sum();
        d1.min(d2) < 1e-9
    }

    #[test]
    fn single_axis_rotations_match_axis_angle() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let q = std::f64::consts::FRAC_PI_2;
        assert!(close(euler_xyz_to_quat_xyzw(q, 0.0, 0.0), [h, 0.0, 0.0, h]));
        assert!(close(euler_xyz_to_quat_xyzw(0.0, q, 0.0), [0.0, h, 0.0, h]));
        assert!(close(euler_xyz_to_quat_xyzw(0.0, 0.0, q), [0.0, 0.0, h, h]));
    }

    #[test]
    fn combined_rotation_is_z_after_y_after_x() {
        // Hamilton product a ⊗ b, xyzw.
        fn mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
            let [ax, ay, az, aw] = a;
            let [bx, by, bz, bw] = b;
            [
                aw * bx + ax * bw + ay * bz - az * by,
                aw * by - ax * bz + ay * bw + az * bx,
                aw * bz + ax * by - ay * bx + az * bw,
                aw * bw - ax * bx - ay * by - az * bz,
            ]
        }
        let (rx, ry, rz) = (0.3, -0.7, 2.1);
        let qx = euler_xyz_to_quat_xyzw(rx, 0.0, 0.0);
        let qy = euler_xyz_to_quat_xyzw(0.0, ry, 0.0);
        let qz = euler_xyz_to_quat_xyzw(0.0, 0.0, rz);
        let expected = mul(qz, mul(qy, qx));
        assert!(close(euler_xyz_to_quat_xyzw(rx, ry, rz), expected));
    }

    #[test]
    fn non_object_items_are_skipped_and_short_objects_rejected() {
        let mut p = 7u32.to_le_bytes().to_vec();
        p.push(1);
        p.push(5); // not an object
        p.extend_from_slice(&3u16.to_le_bytes());
        p.extend_from_slice(&[1, 2, 3]);
        let packet = parse_packet(&p).unwrap();
        assert_eq!(packet.frame_number, 7);
        assert!(packet.objects.is_empty());

        let mut p = 7u32.to_le_bytes().to_vec();
        p.push(1);
        p.push(ITEM_OBJECT);
        p.extend_from_slice(&10u16.to_le_bytes());
        p.extend_from_slice(&[0; 10]);
        assert!(matches!(
            parse_packet(&p),
            Err(MocapParseError::BadCount { .. })
        ));
    }

    #[test]
    fn angles_of_a_quaternion_invert_the_quaternion_of_angles() {
        let mut cases = vec![
            (0.0, 0.0, 0.0),
            (0.3, -0.7, 2.1),
            (-3.0, 1.2, -3.1),
            (1.0, 1.55, 0.5),
        ];
        // A deterministic spread over the whole range (ry within ±π/2).
        for k in 0..200 {
            let t = f64::from(k);
            cases.push((
                (t * 0.731).sin() * 3.1,
                (t * 0.377).cos() * 1.55,
                (t * 1.913).sin() * 3.1,
            ));
        }
        for (rx, ry, rz) in cases {
            let q = euler_xyz_to_quat_xyzw(rx, ry, rz);
            let [ax, ay, az] = quat_xyzw_to_euler_xyz(q);
            assert!(
                (ax - rx).abs() < 1e-6 && (ay - ry).abs() < 1e-6 && (az - rz).abs() < 1e-6,
                "({rx}, {ry}, {rz}) -> {q:?} -> ({ax}, {ay}, {az})"
            );
        }
        // Gimbal lock: another triple, the same rotation.
        let q = euler_xyz_to_quat_xyzw(0.4, std::f64::consts::FRAC_PI_2, 1.0);
        let [ax, ay, az] = quat_xyzw_to_euler_xyz(q);
        let back = euler_xyz_to_quat_xyzw(ax, ay, az);
        let d: f64 = back.iter().zip(&q).map(|(a, b)| (a - b).abs()).sum();
        assert!(d < 1e-7, "{ax} {ay} {az}: {back:?} vs {q:?}");
        // −q and a scaled q are the same rotation.
        let q = euler_xyz_to_quat_xyzw(0.3, -0.7, 2.1);
        let neg = quat_xyzw_to_euler_xyz(q.map(|v| -2.0 * v));
        assert!(close(euler_xyz_to_quat_xyzw(neg[0], neg[1], neg[2]), q));
    }

    #[test]
    fn encoded_packets_parse_back_to_the_same_bodies() {
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let bodies = [
            MocapBody::new(
                "cf0".into(),
                [0.5, -1.25, 0.75],
                Some([0.0, 0.0, h, h]),
                true,
            ),
            MocapBody::new(
                "cf1".into(),
                [2.0, 0.0, 0.02],
                Some([0.1, -0.2, 0.3, 0.927]),
                true,
            ),
            MocapBody::new("cf2".into(), [9.0, 9.0, 9.0], None, false),
        ];
        let packet = ViconPacket {
            frame_number: 123_456,
            objects: bodies.iter().map(ViconObject::from_body).collect(),
        };
        let bytes = encode_packet(&packet).unwrap();
        assert_eq!(bytes.len(), 5 + 3 * 75);
        let parsed = parse_packet(&bytes).unwrap();
        assert_eq!(parsed, packet);
        for (body, obj) in bodies.iter().zip(&parsed.objects) {
            let back = obj.to_body();
            assert_eq!(back.name, body.name);
            assert_eq!(back.tracked, body.tracked);
            if !body.tracked {
                continue;
            }
            for (a, b) in back.position_m.iter().zip(&body.position_m) {
                assert!((a - b).abs() < 1e-6, "{back:?} vs {body:?}");
            }
            let n = body
                .quat_xyzw
                .unwrap()
                .iter()
                .map(|v| v * v)
                .sum::<f32>()
                .sqrt();
            let want = body.quat_xyzw.unwrap().map(|v| f64::from(v / n));
            let got = back.quat_xyzw.unwrap().map(f64::from);
            let d1: f64 = got.iter().zip(&want).map(|(x, y)| (x - y).abs()).sum();
            let d2: f64 = got.iter().zip(&want).map(|(x, y)| (x + y).abs()).sum();
            assert!(d1.min(d2) < 1e-5, "{got:?} vs {want:?}");
        }
        // What cannot be sent is refused, not truncated.
        let long = ViconPacket {
            frame_number: 0,
            objects: vec![ViconObject::from_body(&bodies[0]); 256],
        };
        assert_eq!(
            encode_packet(&long),
            Err(ViconEncodeError::TooManyObjects(256))
        );
        let mut named = ViconObject::from_body(&bodies[0]);
        named.name = "x".repeat(24);
        let bad = ViconPacket {
            frame_number: 0,
            objects: vec![named],
        };
        assert!(matches!(
            encode_packet(&bad),
            Err(ViconEncodeError::BadName(_))
        ));
    }

    #[test]
    fn all_zero_object_is_untracked() {
        let obj = ViconObject {
            name: "cf1".into(),
            translation_mm: [0.0; 3],
            rotation_xyz_rad: [0.0; 3],
        };
        assert!(!obj.to_body().tracked);
    }
}
