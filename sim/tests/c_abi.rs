//! The drone flown through the C ABI of the stock firmware's app layer (`swarmdeck_sim::c_abi`:
//! the app crate called as the stock stabilizer loop calls it, with the stock commander, units
//! and power distribution around it) flies the hover and step scenarios as the native firmware
//! does, and a unit mistake in the glue (gyro in rad/s, accelerometer in m/s²) makes that
//! comparison fail.

use std::sync::Mutex;

use swarmdeck_firmware::FlightState;
use swarmdeck_protocol::Uplink;
use swarmdeck_protocol::high_level::{HighLevel, TakeoffLand};
use swarmdeck_sim::c_abi::{CAbiFlightComputer, UnitMistake};
use swarmdeck_sim::scenario::{ScenarioConfig, ScenarioName, ScenarioReport, run, run_with};
use swarmdeck_sim::{DroneSpawn, World, WorldConfig};

/// The stock ABI has one app per process: these tests take turns.
static SERIAL: Mutex<()> = Mutex::new(());

/// Largest distance between the native and the C-ABI drone's true positions over the scored
/// window [m]. Why not f32-close: the two flights differ where the stock firmware around the
/// app differs from our own, and only there (`docs/crazyflie-app.md`, "The host side"): the
/// stock thrust map (the 2.1+ propellers' polynomial with its battery compensation) against our
/// Förster map on a plant drawn around Förster's figures (≈ 15 % more thrust per command at
/// hover, taken up by the force observer and the mass estimate), the stock take-off (a 2 s
/// 7th-order polynomial, not our ramp), IMU samples held for two 1 kHz steps. Measured with
/// seed 1: see the assertion messages; a unit or frame mistake moves the drone by decimetres.
const TOLERANCE_M: f64 = 0.05;

fn config() -> ScenarioConfig {
    ScenarioConfig {
        seed: 1,
        ..ScenarioConfig::default()
    }
}

/// Flies `name` natively (`None`) or with drone 0 through the C ABI, with `mistake` in the glue.
fn fly(name: ScenarioName, c_abi: Option<UnitMistake>) -> ScenarioReport {
    match c_abi {
        None => run(name, &config()),
        Some(mistake) => run_with(name, &config(), &mut |world| {
            CAbiFlightComputer::attach(world, mistake).expect("the only C-ABI app of this test");
        }),
    }
    .expect("scenario runs")
}

/// The trace samples of a run's scored window.
fn window(r: &ScenarioReport) -> impl Iterator<Item = [f32; 3]> + '_ {
    let [t0, t1] = r.scored_window_s;
    r.trace
        .iter()
        .filter(move |s| s.t_s >= t0 && s.t_s <= t1)
        .map(|s| s.position_m)
}

/// Largest position difference over the scored windows, sample by sample from their starts
/// (the script runs the same from there; before, the two take-offs differ in length).
fn deviation(native: &ScenarioReport, other: &ScenarioReport) -> f64 {
    window(native)
        .zip(window(other))
        .map(|(a, b)| {
            let d: f32 = (0..3).map(|k| (a[k] - b[k]).powi(2)).sum();
            f64::from(d.sqrt())
        })
        .fold(0.0, f64::max)
}

#[test]
fn hover_and_step_through_the_c_abi_match_the_native_flight() {
    let _turn = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    for name in [ScenarioName::Hover, ScenarioName::Step] {
        let native = fly(name, None);
        let cabi = fly(name, Some(UnitMistake::None));
        // The app's log group after the flight: counters (collisions, landings, refused) and
        // state.
        let (_, counters, bytes) = CAbiFlightComputer::log();
        eprintln!(
            "{name:?}: app log counters {counters:?}, state {}",
            bytes[0]
        );
        assert_eq!(
            bytes[0],
            FlightState::Landed as u8,
            "{name:?}: the app reports landed"
        );
        assert_eq!(counters[1], 0, "{name:?}: no collision detected");
        assert!(
            !native.crashed,
            "{name:?} native: {:?}",
            native.crash_reason
        );
        assert!(!cabi.crashed, "{name:?} C ABI: {:?}", cabi.crash_reason);
        let d = deviation(&native, &cabi);
        eprintln!(
            "{name:?}: max |Δp| {d:.4} m, RMSE native {:.4} m, C ABI {:.4} m",
            native.rmse_m, cabi.rmse_m
        );
        assert!(
            d < TOLERANCE_M,
            "{name:?}: the C-ABI flight is {d:.3} m off the native one"
        );
    }
}

#[test]
fn unit_mistakes_in_the_glue_make_the_comparison_fail() {
    let _turn = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let native = fly(ScenarioName::Hover, None);
    for (mistake, what) in [
        (
            UnitMistake::AccelMetresPerSecondSquared,
            "an accelerometer 9.81× too large",
        ),
        (UnitMistake::GyroRadPerSecond, "a gyro 57× too small"),
    ] {
        let wrong = fly(ScenarioName::Hover, Some(mistake));
        let d = deviation(&native, &wrong);
        eprintln!(
            "{mistake:?}: max |Δp| {d:.3} m, crashed {} {:?}",
            wrong.crashed, wrong.crash_reason
        );
        assert!(
            wrong.crashed || d > TOLERANCE_M,
            "{what} went unnoticed ({d:.4} m)"
        );
    }
}

/// A slow high-level land (6 s from 0.6 m): our force-felt landing stops the motors before the
/// stock trajectory ends, and the app tells the high-level commander to stop.
#[test]
fn a_slow_stock_land_ends_in_our_force_felt_landing() {
    let _turn = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let spawns = [DroneSpawn::on_ground(0.0, 0.0)];
    let mut w = World::new(WorldConfig::default(), &spawns).expect("world");
    let fc = CAbiFlightComputer::new(UnitMistake::None).expect("the only one");
    w.set_flight_computer(0, Some(Box::new(fc)))
        .expect("drone 0");
    let hl = |h: HighLevel| {
        let (bytes, len) = Uplink::HighLevel(h).encode().to_bytes();
        bytes[..len].to_vec()
    };
    let tl = |height_m, duration_s| TakeoffLand {
        group_mask: 0,
        height_m,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s,
    };
    w.run_for(0.5);
    w.crtp_receive(0, &hl(HighLevel::Takeoff(tl(0.6, 2.0))))
        .expect("take-off packet");
    w.run_for(5.0);
    assert_eq!(w.flight_state(0), Some(FlightState::Flying));
    let z = w.ground_truth(0).expect("drone 0").position_m.z;
    assert!((z - 0.6).abs() < 0.05, "hovering at {z:.3} m");
    w.crtp_receive(0, &hl(HighLevel::Land(tl(0.0, 6.0))))
        .expect("land packet");
    // Before the stock trajectory ends (6 s), our detector has felt the ground.
    w.run_for(5.5);
    let (_, counters, bytes) = CAbiFlightComputer::log();
    assert_eq!(counters[2], 1, "one landing detected by force");
    assert_eq!(bytes[0], FlightState::Landed as u8);
    let truth = w.ground_truth(0).expect("drone 0");
    assert!(
        truth.floor_contact && truth.motor_pwm == [0; 4],
        "{truth:?}"
    );
}

#[test]
fn only_one_c_abi_drone_per_process() {
    let _turn = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let first = CAbiFlightComputer::new(UnitMistake::None).expect("the first one");
    assert!(CAbiFlightComputer::new(UnitMistake::None).is_none());
    drop(first);
    assert!(CAbiFlightComputer::new(UnitMistake::None).is_some());
}
