//! The world's CRTP side: drones reachable through packet bytes, and the simulated mocap
//! playing the ground station (`MocapLink::Crtp`).

use swarmdeck_firmware::math::{Quat, Vec3};
use swarmdeck_firmware::{Command, FlightState, Params, TickInput};
use swarmdeck_protocol::high_level::{HighLevel, TakeoffLand};
use swarmdeck_protocol::localization::Localization;
use swarmdeck_protocol::{Downlink, Uplink};
use swarmdeck_sim::{CrtpReceiveError, DroneSpawn, GroundTruth, MocapLink, World, WorldConfig};

fn spawns() -> Vec<DroneSpawn> {
    (0..3)
        .map(|i| DroneSpawn {
            body_from_marker: Quat::from_yaw(0.2 * i as f32),
            ..DroneSpawn::on_ground(i as f32, 0.0).with_params(Params::full())
        })
        .collect()
}

/// Three drones with the default (noisy, latent, dropping) mocap on a tilted frame take off
/// and hover; ground truth and tick inputs every 50 ms.
fn flight(link: MocapLink) -> Vec<(GroundTruth, TickInput)> {
    let mut config = WorldConfig::default();
    config.mocap.tilt_deg = 0.5;
    config.mocap.dropout_rate_hz = 2.5;
    let mut w = World::new(config, &spawns()).expect("valid world");
    w.set_mocap_link(link);
    assert_eq!(w.mocap_link(), link);
    w.run_for(0.1);
    for i in 0..3 {
        w.command(i, Command::Takeoff { height_m: 0.5 })
            .expect("take-off");
    }
    let mut out = Vec::new();
    for _ in 0..60 {
        w.run_for(0.05);
        for i in 0..3 {
            out.push((
                w.ground_truth(i).expect("drone"),
                *w.last_tick_input(i).expect("drone"),
            ));
        }
    }
    assert!(out.iter().any(|(_, input)| input.pose.is_none()));
    assert!(out.iter().any(|(_, input)| input.pose.is_some()));
    assert_eq!(w.mocap_refused(0), Some(0));
    out
}

#[test]
fn mocap_over_crtp_flies_bit_identically_to_direct_mocap() {
    // Ext-pose packets carry f32 position and quaternion exactly, and arrive on the same tick.
    let direct = flight(MocapLink::Direct);
    let crtp = flight(MocapLink::Crtp);
    assert_eq!(direct, crtp);
    let last = direct.last().expect("samples").0;
    assert!((last.position_m.z - 0.5).abs() < 0.1, "{last:?}");
}

fn send(w: &mut World, drone: usize, packet: Uplink) -> Result<(), CrtpReceiveError> {
    w.crtp_receive(drone, &packet.encode().to_vec())
}

fn downlink(w: &mut World, drone: usize) -> Vec<Downlink> {
    std::iter::from_fn(|| w.crtp_pop_downlink(drone))
        .map(|p| Downlink::decode(&p).expect("well-formed downlink"))
        .collect()
}

#[test]
fn a_drone_takes_off_and_lands_on_crtp_bytes_alone() {
    let mut w = World::new(WorldConfig::default(), &spawns()).expect("valid world");
    w.set_mocap_link(MocapLink::Crtp);
    w.run_for(0.2);
    let hl = |h| Uplink::HighLevel(h);
    let takeoff = TakeoffLand {
        group_mask: 0,
        height_m: 0.5,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s: 2.0,
    };
    send(&mut w, 1, hl(HighLevel::Takeoff(takeoff))).expect("take-off taken");
    let replies = downlink(&mut w, 1);
    assert!(
        matches!(&replies[..], [Downlink::HighLevel(r)] if r.command == 7 && r.errno == 0),
        "{replies:?}"
    );
    w.run_for(4.0);
    let z = |w: &World, i| w.ground_truth(i).expect("drone").position_m.z;
    assert!((z(&w, 1) - 0.5).abs() < 0.05, "z {}", z(&w, 1));
    assert!(z(&w, 0) < 0.05 && z(&w, 2) < 0.05);
    send(&mut w, 1, hl(HighLevel::Land(takeoff))).expect("landing taken");
    w.run_for(5.0);
    assert!(z(&w, 1) < 0.05, "z {}", z(&w, 1));
    let fw = w.firmware(1).expect("drone");
    assert!(!fw.state().motors_enabled(), "{:?}", fw.state());
    assert_eq!(w.firmware(0).expect("drone").state(), FlightState::Idle);
}

#[test]
fn bad_bytes_and_indices_are_errors_and_change_nothing() {
    let mut w = World::new(WorldConfig::ideal(), &spawns()).expect("valid world");
    w.set_mocap_link(MocapLink::Crtp);
    w.run_for(0.1);
    assert_eq!(
        w.crtp_receive(3, &[0xFF]),
        Err(CrtpReceiveError::NoSuchDrone(3))
    );
    assert!(w.crtp_pop_downlink(3).is_none());
    for bytes in [&[][..], &[0x6E, 8, 1], &[0x6E; 40], &[0x8C, 0x55, 1, 2, 3]] {
        assert!(
            matches!(w.crtp_receive(0, bytes), Err(CrtpReceiveError::Refused(_))),
            "{bytes:02x?}"
        );
    }
    // A NaN pose from a client is refused; a good one is fed on the next tick.
    let pose = |x: f32| {
        Uplink::Localization(Localization::ExtPose {
            pos_m: [x, 0.0, 0.0],
            quat_xyzw: [0.0, 0.0, 0.0, 1.0],
        })
    };
    assert!(send(&mut w, 0, pose(f32::NAN)).is_err());
    assert_eq!(w.crtp(0).expect("drone").pending_pose(), None);
    send(&mut w, 0, pose(0.25)).expect("pose taken");
    assert_eq!(
        w.crtp(0)
            .expect("drone")
            .pending_pose()
            .map(|p| p.position_m),
        Some(Vec3::new(0.25, 0.0, 0.0))
    );
    let _ = downlink(&mut w, 0);
    w.run_for(0.5);
    assert!(w.drain_events().is_empty());
    assert_eq!(w.firmware(0).expect("drone").state(), FlightState::Idle);
}
