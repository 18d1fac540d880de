//! A mocap dropout in the middle of a 1 m step (issue 9's step overshoot): the mechanism and its
//! fix, on one drawn drone with the mocap forced dark while the drone accelerates.
//!
//! Seed 7's first drone of the `step` scenario overshot its last step by 18 %: a 172 ms dropout
//! began 0.2 s into the step, when the drone was at 1 m/s and accelerating at 4 m/s². The pose
//! was extrapolated with the measurement filter's rate, which lags the speed by `3a/Λ` while the
//! drone accelerates (0.3 m/s estimated against 1 m/s true), so the firmware believed it was
//! falling 20 cm behind `p_d`, kept accelerating to 2 m/s, and could not brake in time when the
//! poses came back. With the inertial predictor (`pos.gapInertial`) the filter is fed the
//! position dead-reckoned from the accelerometer through the gap instead.

mod common;

use common::hovering_drone;
use swarmdeck_firmware::math::Vec3;
use swarmdeck_firmware::{Command, FlightState, Params, Setpoint};
use swarmdeck_sim::WorldConfig;
use swarmdeck_sim::scenario::Controller;

/// How the measurement filter is fed through the gap.
#[derive(Clone, Copy, Debug)]
enum Gap {
    /// `pos.gapInertial` (the `full` preset).
    Inertial,
    /// The last pose extrapolated with the filter's rate (`pos.gapPredict` alone).
    Extrapolated,
}

/// Seed 7's first drawn drone (36.8 g, propellers at 0.88–1.01 of the thrust fit, 44 ms
/// motors), random dropouts off, takes off to 0.6 m and is commanded 1 m along x as a streamed
/// setpoint; the mocap is dark for `dark_s` [s] from 0.2 s after the step. Returns the largest
/// overshoot past the target along x [m] (simulator truth) over the 5 s after the step.
fn step_overshoot_m(gap: Gap, dark_s: f64) -> f64 {
    let mut wc = WorldConfig {
        seed: 7,
        ..WorldConfig::default()
    };
    wc.mocap.dropout_rate_hz = 0.0;
    let mut params: Params = Controller::Full.params();
    if let Gap::Extrapolated = gap {
        params.pos_gap_inertial = 0.0;
    }
    let mut w = hovering_drone(wc, params);
    let start = w.ground_truth(0).expect("drone 0").position_m;
    let target = Vec3::new(start.x + 1.0, start.y, 0.6);
    let steps_per_stream = (w.dt_s().recip() / 50.0).round() as u64;
    let t0 = w.time_s();
    let (dark_from, dark_to) = (0.2, 0.2 + dark_s);
    let (mut step, mut worst) = (0u64, f64::NEG_INFINITY);
    while w.time_s() - t0 < 5.0 {
        let t = w.time_s() - t0;
        if step.is_multiple_of(steps_per_stream) {
            let _ = w.command(0, Command::Setpoint(Setpoint::position(target, 0.0)));
        }
        w.set_mocap_occluded(0, (dark_from..dark_to).contains(&t))
            .expect("drone 0");
        w.step();
        step += 1;
        let x = w.ground_truth(0).expect("drone 0").position_m.x;
        worst = worst.max(f64::from(x - target.x));
    }
    assert_eq!(
        w.firmware(0).map(|f| f.state()),
        Some(FlightState::Flying),
        "{gap:?}: a {dark_s} s dropout is shorter than the pose timeout"
    );
    worst
}

#[test]
fn a_dropout_while_accelerating_into_a_step_does_not_make_it_overshoot() {
    let reference = step_overshoot_m(Gap::Inertial, 0.0);
    let inertial = step_overshoot_m(Gap::Inertial, 0.17);
    let extrapolated = step_overshoot_m(Gap::Extrapolated, 0.17);
    println!(
        "overshoot of a 1 m step: no dropout {reference:.3} m, 170 ms dropout: inertial \
         {inertial:.3} m, extrapolated {extrapolated:.3} m"
    );
    assert!(
        inertial < reference + 0.02 && inertial < 0.05,
        "inertial: {inertial:.3} m against {reference:.3} m without the dropout"
    );
    // The constant-velocity extrapolation still overshoots, so the test can fail.
    assert!(
        extrapolated > inertial + 0.05,
        "extrapolated {extrapolated:.3} m, inertial {inertial:.3} m"
    );
}
