//! Helpers shared by the CRTP tests: encoding packets with the protocol crate, a drone at rest
//! with mocap poses, and draining the downlink.
#![allow(dead_code)]

use swarmdeck_firmware::crtp::CrtpDrone;
use swarmdeck_firmware::{ImuSample, Params, PowerSample, Vec3};
use swarmdeck_protocol::localization::Localization;
use swarmdeck_protocol::{Downlink, RawPacket, Uplink};

/// The drone's radio id in the tests.
pub const ID: u8 = 0xE7;

/// Wire bytes of a raw packet.
pub fn wire(p: &RawPacket) -> Vec<u8> {
    let (b, n) = p.to_bytes();
    b[..n].to_vec()
}

/// Wire bytes of an uplink packet as the protocol crate encodes it.
pub fn up(u: Uplink) -> Vec<u8> {
    wire(&u.encode())
}

/// Wire bytes of the downlink packet we expect.
pub fn down(d: Downlink) -> Vec<u8> {
    wire(&d.encode())
}

/// An IMU sample of a drone resting level.
pub fn at_rest() -> ImuSample {
    ImuSample {
        gyro_rad_s: Vec3::ZERO,
        accel_m_s2: Vec3::new(0.0, 0.0, 9.81),
    }
}

/// A fresh drone with the full controller.
pub fn drone() -> CrtpDrone {
    CrtpDrone::new(Params::full(), ID)
}

/// The ext-pose packet of a level pose at `p`.
pub fn pose_packet(p: [f32; 3]) -> Vec<u8> {
    up(Uplink::Localization(Localization::ExtPose {
        pos_m: p,
        quat_xyzw: [0.0, 0.0, 0.0, 1.0],
    }))
}

/// `n` ticks at rest, each with a mocap pose at `p` sent by radio first.
pub fn ticks_with_pose(d: &mut CrtpDrone, n: usize, p: [f32; 3]) {
    for _ in 0..n {
        d.receive(&pose_packet(p)).expect("pose");
        d.tick(at_rest(), PowerSample::default());
    }
}

/// `n` ticks at rest without poses.
pub fn ticks(d: &mut CrtpDrone, n: usize) {
    for _ in 0..n {
        d.tick(at_rest(), PowerSample::default());
    }
}

/// Everything in the downlink queue, as wire bytes.
pub fn drain(d: &mut CrtpDrone) -> Vec<Vec<u8>> {
    core::iter::from_fn(|| d.pop_downlink())
        .map(|p| wire(&p))
        .collect()
}

/// Sends `bytes` and returns the one reply.
pub fn ask(d: &mut CrtpDrone, bytes: &[u8]) -> Vec<u8> {
    drain(d);
    d.receive(bytes).expect("accepted");
    let mut r = drain(d);
    assert_eq!(r.len(), 1, "expected one reply, got {r:02x?}");
    r.remove(0)
}
