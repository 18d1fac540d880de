//! Vicon Tracker "UDP Object Stream" (the vendor's published protocol description): the packet parser and the receiver task.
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
    fn all_zero_object_is_untracked() {
        let obj = ViconObject {
            name: "cf1".into(),
            translation_mm: [0.0; 3],
            rotation_xyz_rad: [0.0; 3],
        };
        assert!(!obj.to_body().tracked);
    }
}
