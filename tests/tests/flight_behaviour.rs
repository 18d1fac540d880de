//! The flight state machine and its safety behaviours, flown in the simulator: setpoint
//! watchdog, onboard go-to, emergency stop in the air, manual flight with the thrust lock.

use swarmdeck_firmware::{Command, EventKind, FlightState, ManualInput, Params, Setpoint, Vec3};
use swarmdeck_sim::{DroneSpawn, World, WorldConfig};

fn airborne(height_m: f32) -> World {
    let mut w = World::new(
        WorldConfig {
            seed: 5,
            ..WorldConfig::default()
        },
        &[DroneSpawn::on_ground(0.0, 0.0).with_params(Params::full())],
    )
    .expect("valid world");
    w.run_for(0.5);
    w.command(0, Command::Takeoff { height_m })
        .expect("take-off accepted");
    w.run_for(4.0);
    assert_eq!(state(&w), FlightState::Flying);
    w
}

fn state(w: &World) -> FlightState {
    w.firmware(0).expect("drone 0").state()
}

fn events(w: &mut World) -> Vec<(f64, EventKind)> {
    w.drain_events()
        .into_iter()
        .map(|(t, _, e)| (t, e.kind))
        .collect()
}

#[test]
fn setpoint_watchdog_holds_then_lands() {
    let mut w = airborne(0.8);
    let target = Vec3::new(0.5, 0.0, 0.8);
    for _ in 0..150 {
        w.command(0, Command::Setpoint(Setpoint::position(target, 0.0)))
            .unwrap();
        w.run_for(0.02);
    }
    let _ = events(&mut w);
    let stopped = w.time_s();
    w.run_for(1.0);
    let e = events(&mut w);
    let hold = e
        .iter()
        .find(|(_, k)| *k == EventKind::SetpointTimeoutHold)
        .expect("hold event");
    assert!(
        (hold.0 - stopped - 0.5).abs() < 0.03,
        "warned after 500 ms: {e:?}"
    );
    let p = w.ground_truth(0).unwrap().position_m;
    assert!(
        (p - target).norm() < 0.05,
        "holding where it was sent: {p:?}"
    );
    w.run_for(1.5);
    let e = events(&mut w);
    let land = e
        .iter()
        .find(|(_, k)| *k == EventKind::SetpointTimeoutLand)
        .expect("land event");
    assert!(
        (land.0 - stopped - 2.0).abs() < 0.03,
        "lands after 2 s: {e:?}"
    );
    w.run_for(5.0);
    assert_eq!(state(&w), FlightState::Landed);
    let t = w.ground_truth(0).unwrap();
    assert!(
        t.floor_contact && t.motor_pwm == [0; 4],
        "on the floor, motors off"
    );
}

#[test]
fn goto_flies_there_without_a_stream() {
    let mut w = airborne(0.6);
    let target = Vec3::new(1.0, -0.5, 1.0);
    w.command(
        0,
        Command::GoTo {
            position_m: target,
            yaw_rad: 0.5,
        },
    )
    .unwrap();
    w.run_for(5.0);
    let t = w.ground_truth(0).unwrap();
    assert!((t.position_m - target).norm() < 0.03, "{:?}", t.position_m);
    let yaw = t.world_from_body.to_euler_zyx().2;
    assert!((yaw - 0.5).abs() < 0.05, "yaw {yaw}");
    assert_eq!(
        state(&w),
        FlightState::Flying,
        "no watchdog for onboard moves"
    );
}

#[test]
fn emergency_stop_in_the_air_drops_the_drone() {
    let mut w = airborne(0.6);
    w.command(0, Command::EmergencyStop).unwrap();
    w.run_for(0.002);
    assert_eq!(w.ground_truth(0).unwrap().motor_pwm, [0; 4]);
    w.run_for(2.0);
    let t = w.ground_truth(0).unwrap();
    assert!(t.floor_contact && t.position_m.z < 0.05);
    assert_eq!(state(&w), FlightState::EmergencyStop);
    assert!(
        w.command(0, Command::Takeoff { height_m: 0.5 }).is_err(),
        "latched until reset"
    );
}

#[test]
fn manual_flight_needs_a_zero_thrust_packet_first() {
    let mut w = World::new(
        WorldConfig::default(),
        &[DroneSpawn::on_ground(0.0, 0.0).with_params(Params::full())],
    )
    .unwrap();
    w.run_for(0.5);
    let hover = ManualInput {
        roll_deg: 0.0,
        pitch_deg: 0.0,
        yaw_rate_deg_s: 0.0,
        thrust: 40_000,
    };
    for _ in 0..25 {
        w.command(0, Command::Manual(hover)).unwrap();
        w.run_for(0.02);
    }
    assert!(
        w.ground_truth(0).unwrap().position_m.z < 0.02,
        "thrust lock holds it down"
    );
    w.command(0, Command::Manual(ManualInput { thrust: 0, ..hover }))
        .unwrap();
    for _ in 0..50 {
        w.command(0, Command::Manual(hover)).unwrap();
        w.run_for(0.02);
    }
    assert!(
        w.ground_truth(0).unwrap().position_m.z > 0.1,
        "unlocked: it climbs"
    );
    // Pilot lets go of the sticks: the watchdog takes over and holds position.
    w.run_for(1.0);
    assert!(
        events(&mut w)
            .iter()
            .any(|(_, k)| *k == EventKind::SetpointTimeoutHold)
    );
}

#[test]
fn calibration_quaternion_maps_a_rotated_marker_body() {
    // Markers mounted 20° off in yaw and 5° in roll: with q_bm set to match, the attitude
    // estimate is the body's and a commanded heading is flown; without it, both are off.
    let body_from_marker = swarmdeck_firmware::Quat::from_euler_zyx(0.087, 0.0, 0.349);
    let marker_from_body = body_from_marker.conjugate();
    let fly = |calibrated: bool| {
        let mut params = Params::full();
        if calibrated {
            params.calib_qbm_w = marker_from_body.w;
            params.calib_qbm_x = marker_from_body.x;
            params.calib_qbm_y = marker_from_body.y;
            params.calib_qbm_z = marker_from_body.z;
        }
        let spawn = DroneSpawn {
            body_from_marker,
            ..DroneSpawn::on_ground(0.0, 0.0).with_params(params)
        };
        let mut w = World::new(WorldConfig::default(), &[spawn]).unwrap();
        w.run_for(0.5);
        w.command(0, Command::Takeoff { height_m: 0.6 }).unwrap();
        w.run_for(4.0);
        w.command(
            0,
            Command::GoTo {
                position_m: Vec3::new(0.0, 0.0, 0.6),
                yaw_rad: 0.5,
            },
        )
        .unwrap();
        w.run_for(3.0);
        let truth = w.ground_truth(0).unwrap();
        let estimate = w.firmware(0).unwrap().telemetry().world_from_body;
        assert!(
            !events(&mut w)
                .iter()
                .any(|(_, k)| matches!(k, EventKind::CollisionDetected { .. })),
            "turning is not a collision"
        );
        (truth, estimate.angle_to(truth.world_from_body))
    };
    let (good, good_error) = fly(true);
    let (roll, pitch, yaw) = good.world_from_body.to_euler_zyx();
    assert!(good_error < 0.01, "estimate is the body's: {good_error}");
    assert!(
        roll.abs() < 0.02 && pitch.abs() < 0.02 && (yaw - 0.5).abs() < 0.02,
        "{roll} {pitch} {yaw}"
    );
    assert!(
        (good.position_m - Vec3::new(0.0, 0.0, 0.6)).norm() < 0.03,
        "{:?}",
        good.position_m
    );
    let (bad, bad_error) = fly(false);
    assert!(
        bad_error > 0.3,
        "uncalibrated estimate is the marker body's: {bad_error}"
    );
    assert!(
        (bad.world_from_body.to_euler_zyx().2 - 0.5).abs() > 0.3,
        "and the heading is off"
    );
}

#[test]
fn losing_the_poses_levels_out_and_lands_blind() {
    let mut w = airborne(1.0);
    let _ = events(&mut w);
    w.set_mocap_occluded(0, true).unwrap();
    w.run_for(0.5);
    let e = events(&mut w);
    assert!(e.iter().any(|(_, k)| *k == EventKind::PoseLost), "{e:?}");
    assert_eq!(state(&w), FlightState::FailsafeDescent);
    let tilt = w.ground_truth(0).unwrap().world_from_body.z_axis().z.acos();
    assert!(tilt < 0.1, "levelled: {tilt}");
    w.run_for(6.0);
    let e = events(&mut w);
    assert!(
        e.iter().any(|(_, k)| *k == EventKind::LandingDetected),
        "felt the ground: {e:?}"
    );
    let t = w.ground_truth(0).unwrap();
    assert!(t.floor_contact && t.motor_pwm == [0; 4]);
    assert!(
        t.position_m.x.hypot(t.position_m.y) < 0.5,
        "came down near where it was: {:?}",
        t.position_m
    );
}

#[test]
fn poses_back_during_the_blind_descent_land_under_position_control() {
    let mut w = airborne(1.0);
    w.set_mocap_occluded(0, true).unwrap();
    w.run_for(0.5);
    w.set_mocap_occluded(0, false).unwrap();
    w.run_for(0.2);
    let e = events(&mut w);
    assert!(
        e.iter().any(|(_, k)| *k == EventKind::PoseRecovered),
        "{e:?}"
    );
    assert_eq!(state(&w), FlightState::Landing);
    w.run_for(6.0);
    assert_eq!(state(&w), FlightState::Landed);
    let p = w.ground_truth(0).unwrap().position_m;
    assert!(p.x.hypot(p.y) < 0.1, "{p:?}");
}
