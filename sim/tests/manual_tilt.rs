//! Tilt in manual (streamed stick) flight around mocap dropouts: the peak tilt of the `manual`
//! scenario over seeds, the scenario margins table without the server build, and an
//! instrumented replica of the manual script that says whether the peak tilt follows the end
//! of a mocap dropout.
//!
//! The printing tests are ignored (run them with
//! `cargo test --release -p swarmdeck-sim --test manual_tilt -- --ignored --nocapture`); the
//! regression test at the end runs by default.

mod common;

use common::hovering_drone;
use swarmdeck_firmware::math::Vec3;
use swarmdeck_firmware::{Command, FlightState};
use swarmdeck_sim::scenario::{
    Controller, ScenarioConfig, ScenarioName, ScenarioReport, StickIntegrator, smooth_sticks,
};
use swarmdeck_sim::{World, WorldConfig};

fn fly(name: ScenarioName, seed: u64, drones: usize, controller: Controller) -> ScenarioReport {
    swarmdeck_sim::scenario::run(
        name,
        &ScenarioConfig {
            seed,
            drones,
            controller,
            ..ScenarioConfig::default()
        },
    )
    .expect("valid scenario config")
}

/// Tilt of the body z axis from the world z axis [deg].
fn tilt_deg(w: &World) -> f32 {
    let z = w.ground_truth(0).expect("drone 0").world_from_body.z_axis();
    z.z.clamp(-1.0, 1.0).acos().to_degrees()
}

/// What the instrumented replica saw.
#[derive(Debug)]
struct Peak {
    /// Peak tilt during the streamed part [deg].
    tilt_deg: f32,
    /// When it happened [s].
    t_s: f64,
    /// Time since the end of the last mocap dropout (a pose older than 2 ticks) [s].
    since_dropout_end_s: f64,
    /// Length of that dropout [s].
    dropout_len_s: f64,
}

/// The manual script (take-off to 0.6 m, 2 s, 30 s of sticks at 50 Hz) on one drone, watching
/// the firmware's pose age each physics step.
fn instrumented_manual(seed: u64, dropouts: bool) -> Peak {
    let mut wc = WorldConfig {
        seed,
        ..WorldConfig::default()
    };
    if !dropouts {
        wc.mocap.dropout_rate_hz = 0.0;
    }
    let params = Controller::Full.params();
    let mut w = hovering_drone(wc, params);
    let mut stick = StickIntegrator::new(Vec3::new(0.0, 0.0, 1.0), 0.0);
    stick.bounds_m.0.z = 0.3;
    let t0 = w.time_s();
    let mut peak = Peak {
        tilt_deg: 0.0,
        t_s: 0.0,
        since_dropout_end_s: f64::INFINITY,
        dropout_len_s: 0.0,
    };
    let (mut gap_start, mut last_end, mut last_len) = (None::<f64>, f64::NEG_INFINITY, 0.0);
    let steps_per_stream = (w.dt_s().recip() / 50.0).round() as u64;
    let mut step = 0u64;
    while w.time_s() - t0 < 30.0 {
        if step.is_multiple_of(steps_per_stream) {
            let sp = stick.update(smooth_sticks(w.time_s() - t0), 0.02);
            let _ = w.command(0, Command::Setpoint(sp));
        }
        w.step();
        step += 1;
        let t = w.time_s();
        let age = w.firmware(0).map_or(0, |f| f.telemetry().pose_age_ticks);
        match (age > 2, gap_start) {
            (true, None) => gap_start = Some(t),
            (false, Some(s)) => {
                last_end = t;
                last_len = t - s;
                gap_start = None;
            }
            _ => {}
        }
        let tilt = tilt_deg(&w);
        if tilt > peak.tilt_deg {
            peak = Peak {
                tilt_deg: tilt,
                t_s: t - t0,
                since_dropout_end_s: t - last_end,
                dropout_len_s: last_len,
            };
        }
    }
    peak
}

#[test]
#[ignore = "prints figures; run explicitly"]
fn print_manual_max_tilt() {
    for drones in [1usize, 4] {
        let tilts: Vec<f64> = (11..=30)
            .map(|seed| fly(ScenarioName::Manual, seed, drones, Controller::Full).max_tilt_deg)
            .collect();
        let max = tilts.iter().cloned().fold(0.0, f64::max);
        let mean = tilts.iter().sum::<f64>() / tilts.len() as f64;
        println!("manual full, {drones} drone(s), seeds 11–30: max tilt [deg] {tilts:.1?}");
        println!("  mean {mean:.2}, worst {max:.2}");
    }
}

#[test]
#[ignore = "prints figures; run explicitly"]
fn print_peak_tilt_against_dropouts() {
    for seed in 11..=20 {
        let with = instrumented_manual(seed, true);
        let without = instrumented_manual(seed, false);
        println!(
            "seed {seed}: with dropouts peak {:.1}° at {:.2} s, {:.3} s after a {:.3} s dropout; \
             without dropouts peak {:.1}°",
            with.tilt_deg, with.t_s, with.since_dropout_end_s, with.dropout_len_s, without.tilt_deg
        );
    }
}

/// The manual stick profile on one drone (seed 1, no random dropouts), with the mocap forced
/// dark for `occlude_s` [s] from 2.5 s into the sticks (full forward stick: the fastest streamed
/// motion); returns the peak tilt [deg] from the start of that dropout to 0.5 s after its end.
fn forced_dropout_peak_deg(gap_predict: bool, gap_inertial: bool, occlude_s: f64) -> f32 {
    let mut wc = WorldConfig {
        seed: 1,
        ..WorldConfig::default()
    };
    wc.mocap.dropout_rate_hz = 0.0;
    let mut params = Controller::Full.params();
    params.pos_gap_predict = if gap_predict { 1.0 } else { 0.0 };
    if !gap_inertial {
        params.pos_gap_inertial = 0.0;
    }
    let mut w = hovering_drone(wc, params);
    let mut stick = StickIntegrator::new(Vec3::new(0.0, 0.0, 1.0), 0.0);
    stick.bounds_m.0.z = 0.3;
    let t0 = w.time_s();
    let (start, end) = (2.5, 2.5 + occlude_s);
    let steps_per_stream = (w.dt_s().recip() / 50.0).round() as u64;
    let (mut step, mut peak) = (0u64, 0.0f32);
    while w.time_s() - t0 < end + 0.5 {
        let t = w.time_s() - t0;
        if step.is_multiple_of(steps_per_stream) {
            let sp = stick.update(smooth_sticks(t), 0.02);
            let _ = w.command(0, Command::Setpoint(sp));
        }
        w.set_mocap_occluded(0, occlude_s > 0.0 && (start..end).contains(&t))
            .expect("drone 0");
        w.step();
        step += 1;
        if t >= start {
            peak = peak.max(tilt_deg(&w));
        }
    }
    assert_eq!(
        w.firmware(0).map(|f| f.state()),
        Some(FlightState::Flying),
        "an 80 ms dropout is shorter than the pose timeout"
    );
    peak
}

/// An 80 ms mocap dropout during the fastest streamed motion: with the held pose (the paper)
/// the measurement filter's input stalls and then jumps, and the lag compensation turns the
/// jump into a tilt spike; with the pose extrapolated through the gap (`pos.gapPredict`) the
/// peak stays near the same flight's without a dropout, and so it does with the position
/// dead-reckoned from the accelerometer (`pos.gapInertial`, the `full` preset).
#[test]
fn mocap_dropouts_in_manual_flight_give_no_tilt_spike() {
    let reference = forced_dropout_peak_deg(true, true, 0.0);
    let inertial = forced_dropout_peak_deg(true, true, 0.08);
    let predicted = forced_dropout_peak_deg(true, false, 0.08);
    let held = forced_dropout_peak_deg(false, false, 0.08);
    println!(
        "peak tilt: no dropout {reference:.1}°, inertial {inertial:.1}°, extrapolated \
         {predicted:.1}°, held {held:.1}°"
    );
    assert!(
        inertial < reference + 3.0,
        "inertial prediction: {inertial:.1}° against {reference:.1}° without the dropout"
    );
    assert!(
        predicted < reference + 3.0,
        "extrapolated pose: {predicted:.1}° against {reference:.1}° without the dropout"
    );
    // The paper's held pose still spikes, so the test can fail.
    assert!(
        held > predicted + 5.0,
        "held pose: {held:.1}°, extrapolated {predicted:.1}°, reference {reference:.1}°"
    );
}
