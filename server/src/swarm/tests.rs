use super::*;

fn flying(x: f32, y: f32) -> Observed {
    Observed {
        position_m: [x, y, 0.5],
        yaw_rad: 0.0,
        status: FlightStatus::Flying,
        battery_v: 4.0,
        mocap_ok: true,
        link_ok: true,
    }
}

fn swarm_of(obs: &[Observed]) -> SwarmManager {
    let ids: Vec<u32> = (1..=obs.len() as u32).collect();
    let mut m = SwarmManager::new(SwarmConfig::default(), &ids);
    m.update(0.0, 0.01, obs);
    m
}

#[test]
fn a_waypoint_outside_the_geofence_is_refused_and_changes_nothing() {
    let obs = [flying(0.0, 0.0), flying(1.0, 0.0)];
    let mut m = swarm_of(&obs);
    let before = (m.view(0), m.view(1));
    let err = m
        .command(
            0.1,
            None,
            &Command::Waypoints {
                waypoints: vec![[0.0, 0.0, 1.0], [9.0, 0.0, 1.0]],
                speed_m_s: None,
            },
        )
        .unwrap_err();
    assert_eq!(err.code, ErrorCode::OutsideGeofence);
    assert!(err.message.contains("outside the geofence"), "{err}");
    assert_eq!((m.view(0), m.view(1)), before);
    assert!(m.update(0.2, 0.01, &obs).is_empty(), "nothing streamed");
}

#[test]
fn a_formation_move_keeps_the_offsets() {
    let obs = [flying(0.0, 0.0), flying(1.0, 0.0), flying(0.0, 1.0)];
    let mut m = swarm_of(&obs);
    m.command(
        0.0,
        None,
        &Command::Goto {
            position_m: [1.0, 1.0, 1.0],
            yaw_rad: None,
            speed_m_s: Some(1.0),
        },
    )
    .unwrap();
    let mut last = vec![None; 3];
    for k in 1..=600 {
        for (i, a) in m.update(f64::from(k) * 0.01, 0.01, &obs) {
            last[i] = Some(a);
        }
    }
    let c = [1.0 / 3.0, 1.0 / 3.0];
    let ends: Vec<[f32; 3]> = (0..3).map(|i| m.view(i).unwrap().1).collect();
    for (i, o) in obs.iter().enumerate() {
        for k in 0..2 {
            let want = 1.0 + o.position_m[k] - c[k];
            assert!((ends[i][k] - want).abs() < 1e-4, "drone {i}: {:?}", ends[i]);
        }
        assert!((ends[i][2] - 1.0).abs() < 1e-4);
    }
    assert!(
        last.iter().all(|a| *a == Some(Action::StopStreaming)),
        "{last:?}"
    );
}

#[test]
fn goto_needs_a_flying_drone_and_a_known_id() {
    let mut obs = [flying(0.0, 0.0)];
    obs[0].status = FlightStatus::Idle;
    let mut m = swarm_of(&obs);
    let goto = Command::Goto {
        position_m: [0.0, 0.0, 1.0],
        yaw_rad: None,
        speed_m_s: None,
    };
    assert_eq!(
        m.command(0.0, None, &goto).unwrap_err().code,
        ErrorCode::InvalidState
    );
    assert_eq!(
        m.command(0.0, Some(&[7]), &goto).unwrap_err().code,
        ErrorCode::UnknownDrone
    );
}

#[test]
fn manual_input_moves_the_setpoint_at_the_top_speed_and_the_dead_man_stops_it() {
    let obs = [flying(0.0, 0.0)];
    let mut m = swarm_of(&obs);
    m.command(
        0.0,
        None,
        &Command::Manual {
            axes: [1.0, 0.0, 0.0],
            yaw: 0.0,
        },
    )
    .unwrap();
    // The drone keeps up with the setpoint in this test (observed = setpoint).
    let mut o = obs;
    let mut t = 0.0;
    for _ in 0..40 {
        t += 0.01;
        m.update(t, 0.01, &o);
        o[0].position_m = m.view(0).unwrap().1;
    }
    let x = m.view(0).unwrap().1[0];
    assert!((x - 0.4 * 1.5).abs() < 0.02, "x = {x}");
    // No more input: after the dead-man time the setpoint stops.
    for _ in 0..200 {
        t += 0.01;
        m.update(t, 0.01, &o);
        o[0].position_m = m.view(0).unwrap().1;
    }
    let x_held = m.view(0).unwrap().1[0];
    assert!(
        x_held < 0.5 * 1.5 + 0.05,
        "moved on after the dead man: {x_held}"
    );
    assert!(
        m.drain_events()
            .iter()
            .any(|e| e.kind == EventKind::DeadMan)
    );
}

#[test]
fn the_manual_setpoint_does_not_run_away_from_a_stuck_drone() {
    let obs = [flying(0.0, 0.0)];
    let mut m = swarm_of(&obs);
    let mut t = 0.0;
    for _ in 0..300 {
        t += 0.01;
        m.command(
            t,
            None,
            &Command::Manual {
                axes: [1.0, 0.0, 0.0],
                yaw: 0.0,
            },
        )
        .unwrap();
        m.update(t, 0.01, &obs);
    }
    let x = m.view(0).unwrap().1[0];
    assert!(x <= 0.5 + 1e-4, "leash broken: {x}");
}

#[test]
fn a_drone_leaving_the_geofence_is_landed_and_reported() {
    let mut obs = [flying(0.0, 0.0)];
    let mut m = swarm_of(&obs);
    obs[0].position_m = [3.5, 0.0, 0.5];
    let acts = m.update(0.1, 0.01, &obs);
    assert!(acts.contains(&(0, Action::Land)), "{acts:?}");
    let ev = m.drain_events();
    assert!(
        ev.iter().any(|e| e.kind == EventKind::GeofenceBreach),
        "{ev:?}"
    );
}

#[test]
fn low_battery_returns_home_and_lands() {
    let mut obs = [flying(1.0, 1.0)];
    let mut m = swarm_of(&obs);
    obs[0].battery_v = 3.0;
    let mut t = 0.0;
    let mut landed = false;
    for _ in 0..1000 {
        t += 0.01;
        if m.update(t, 0.01, &obs).contains(&(0, Action::Land)) {
            landed = true;
            break;
        }
    }
    assert!(landed);
    assert!(
        m.drain_events()
            .iter()
            .any(|e| e.kind == EventKind::LowBattery)
    );
}

#[test]
fn close_pairs_raise_one_warning_per_interval() {
    let obs = [flying(0.0, 0.0), flying(0.1, 0.0)];
    let mut m = swarm_of(&obs);
    for k in 0..100 {
        m.update(f64::from(k) * 0.01, 0.01, &obs);
    }
    let n = m
        .drain_events()
        .iter()
        .filter(|e| e.kind == EventKind::SeparationWarning)
        .count();
    assert_eq!(n, 1);
}

#[test]
fn takeoff_is_refused_when_emergency_stopped() {
    let mut obs = [flying(0.0, 0.0)];
    obs[0].status = FlightStatus::EmergencyStop;
    let mut m = swarm_of(&obs);
    let e = m
        .command(0.0, None, &Command::Takeoff { height_m: None })
        .unwrap_err();
    assert_eq!(e.code, ErrorCode::InvalidState);
}
