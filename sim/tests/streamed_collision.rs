//! The collision reaction in streamed flight: a push while the ground streams full-state
//! setpoints at 50 Hz (as the server does) is detected, and the reaction (back off 0.2 m along
//! the estimated direction, hold 3 s) runs to its end instead of being cancelled by the next
//! streamed setpoint; then the stream flies the drone again. An explicit ground command still
//! ends a reaction.

use swarmdeck_firmware::{Command, EventKind, FlightState, Params, Setpoint, Vec3};
use swarmdeck_sim::{DroneSpawn, Push, World, WorldConfig};

const TARGET_M: Vec3 = Vec3::new(0.0, 0.0, 0.8);

fn airborne() -> World {
    let mut w = World::new(
        WorldConfig {
            seed: 7,
            ..WorldConfig::default()
        },
        &[DroneSpawn::on_ground(0.0, 0.0).with_params(Params::full())],
    )
    .expect("valid world");
    w.run_for(0.5);
    w.command(0, Command::Takeoff { height_m: 0.8 })
        .expect("take-off accepted");
    w.run_for(4.0);
    assert_eq!(state(&w), FlightState::Flying);
    w
}

/// Events with their time [s].
type Events = Vec<(f64, EventKind)>;
/// The state and the true position [m] after each streamed setpoint.
type Trace = Vec<(FlightState, Vec3)>;

fn state(w: &World) -> FlightState {
    w.firmware(0).expect("drone 0").state()
}

/// Streams a hover setpoint at 50 Hz for `secs` [s]; returns the events and, for every
/// streamed setpoint, the state and the true position after it.
fn stream(w: &mut World, secs: f64) -> (Events, Trace) {
    let mut events = Vec::new();
    let mut trace = Vec::new();
    for _ in 0..(secs * 50.0).round() as usize {
        // Refused only when the state allows no setpoint; the test checks the states.
        let _ = w.command(0, Command::Setpoint(Setpoint::position(TARGET_M, 0.0)));
        w.run_for(0.02);
        events.extend(w.drain_events().into_iter().map(|(t, _, e)| (t, e.kind)));
        trace.push((state(w), w.ground_truth(0).expect("drone 0").position_m));
    }
    (events, trace)
}

fn push(w: &mut World) -> Vec3 {
    let force = Vec3::new(0.06, 0.0, 0.0);
    w.add_push(Push {
        drone: 0,
        start_s: w.time_s() + 0.1,
        duration_s: 0.25,
        force_n: force,
        point_body_m: None,
    })
    .expect("push");
    force
}

#[test]
fn a_push_in_streamed_flight_gets_the_full_reaction() {
    let mut w = airborne();
    let (before, _) = stream(&mut w, 2.0);
    assert!(
        !before
            .iter()
            .any(|(_, k)| matches!(k, EventKind::CollisionDetected { .. })),
        "no detection before the push: {before:?}"
    );
    let force = push(&mut w);
    let (events, trace) = stream(&mut w, 6.0);
    let (t_detect, direction) = events
        .iter()
        .find_map(|(t, k)| match k {
            EventKind::CollisionDetected { direction } => Some((*t, *direction)),
            _ => None,
        })
        .expect("the push is detected");
    assert!(
        direction.dot(force) > 0.0,
        "direction along the push: {direction:?}"
    );
    let t_done = events
        .iter()
        .find(|(_, k)| *k == EventKind::CollisionReactionDone)
        .map(|e| e.0)
        .expect("the reaction ends by itself");
    let held = t_done - t_detect;
    let hold_s = f64::from(Params::full().collision_hold_s);
    assert!(
        (held - hold_s).abs() < 0.05,
        "held {held} s, not cancelled by the stream"
    );
    // The ground sees the state (telemetry, the CRTP log's flight state) for the whole hold.
    let reacting = trace
        .iter()
        .filter(|(s, _)| *s == FlightState::CollisionReaction)
        .count();
    assert!(
        reacting as f64 >= (hold_s - 0.1) * 50.0,
        "{reacting} samples in the reaction"
    );
    // It backed off along the push, by about the offset, and held there.
    let offset = f64::from(Params::full().collision_offset_m) as f32;
    let mid = trace
        .iter()
        .filter(|(s, _)| *s == FlightState::CollisionReaction)
        .map(|(_, p)| *p)
        .nth(100)
        .expect("a sample 2 s into the reaction");
    let backed = (mid - TARGET_M).dot(direction);
    assert!(
        (backed - offset).abs() < 0.06,
        "backed off {backed} m of {offset} m"
    );
    // Afterwards the stream flies it back.
    let (state_end, p_end) = *trace.last().expect("samples");
    assert_eq!(state_end, FlightState::Flying);
    assert!(
        (p_end - TARGET_M).norm() < 0.05,
        "back at the streamed setpoint: {p_end:?}"
    );
}

#[test]
fn an_explicit_command_still_ends_the_reaction() {
    let mut w = airborne();
    stream(&mut w, 2.0);
    push(&mut w);
    for _ in 0..100 {
        let _ = w.command(0, Command::Setpoint(Setpoint::position(TARGET_M, 0.0)));
        w.run_for(0.02);
        if state(&w) == FlightState::CollisionReaction {
            break;
        }
    }
    assert_eq!(state(&w), FlightState::CollisionReaction);
    w.command(
        0,
        Command::GoTo {
            position_m: TARGET_M,
            yaw_rad: 0.0,
        },
    )
    .expect("go-to accepted");
    assert_eq!(
        state(&w),
        FlightState::Flying,
        "the go-to ends the reaction"
    );
}
