//! The paper's four experiments (plus hover), flown headless with default sensor noise,
//! latency and a mass spread, against the thresholds of the flight-core issue.

use swarmdeck_sim::scenario::{Controller, ScenarioConfig, ScenarioName};
use swarmdeck_tests::{describe, run_seeds};

const SEEDS: [u64; 10] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10];

#[test]
fn hover_full_stays_within_one_centimetre() {
    let reports = run_seeds(ScenarioName::Hover, Controller::Full, &SEEDS, 4);
    for r in &reports {
        assert!(
            r.rmse_m <= 0.01,
            "hover RMSE above 1 cm:\n{}",
            describe(&reports)
        );
        assert!(
            r.events.iter().any(|e| e.kind == "landing_detected"),
            "hover ends landed"
        );
    }
}

/// Seeds whose step overshoots more than 10 %, known failures of the target (BENCHMARKS.md):
/// none. Seed 7's first drone used to overshoot by 18 %: a 172 ms mocap dropout while it
/// accelerated into a step, through which the pose was extrapolated with the measurement
/// filter's lagging rate (`sim/tests/step_dropout.rs`); the inertial predictor
/// (`pos.gapInertial`) fixed it. The test fails if this list is wrong in either direction.
const STEP_OVERSHOOT_KNOWN_FAILURES: [u64; 0] = [];

#[test]
fn step_full_beats_the_paper_without_overshoot() {
    let reports = run_seeds(ScenarioName::Step, Controller::Full, &SEEDS, 2);
    let mut over = Vec::new();
    for r in &reports {
        assert!(
            r.rmse_m < 0.263,
            "step RMSE not below the paper's 0.263 m:\n{}",
            describe(&reports)
        );
        let overshoot = r.max_overshoot_ratio.expect("step reports overshoot");
        if overshoot > 0.10 {
            over.push(r.seed);
        }
    }
    assert_eq!(
        over,
        STEP_OVERSHOOT_KNOWN_FAILURES,
        "seeds with overshoot above 10 % of the 1 m step:\n{}",
        describe(&reports)
    );
}

#[test]
fn manual_full_tracks_within_five_centimetres() {
    let reports = run_seeds(ScenarioName::Manual, Controller::Full, &SEEDS, 2);
    for r in &reports {
        assert!(
            r.rmse_m <= 0.05,
            "manual RMSE above 5 cm:\n{}",
            describe(&reports)
        );
    }
}

#[test]
fn landing_on_a_box_is_detected_within_200_ms_and_stops_the_motors() {
    let reports = run_seeds(ScenarioName::Landing, Controller::Full, &SEEDS, 4);
    for r in &reports {
        let (contact, detected) = (r.contact_t_s, r.detected_t_s);
        let (Some(c), Some(d)) = (contact, detected) else {
            panic!(
                "a landing was not detected (or never touched the box):\n{}",
                describe(&reports)
            );
        };
        assert!(
            d >= c - 1e-9,
            "detected before contact:\n{}",
            describe(&reports)
        );
        assert!(
            d - c <= 0.2,
            "detected more than 0.2 s after contact:\n{}",
            describe(&reports)
        );
        assert_eq!(
            r.motors_stopped,
            Some(true),
            "motors still running:\n{}",
            describe(&reports)
        );
    }
}

#[test]
fn pushes_are_detected_and_quiet_hover_raises_no_event() {
    let reports = run_seeds(ScenarioName::Collision, Controller::Full, &SEEDS, 2);
    for r in &reports {
        let (pushes, detected) = (r.pushes.unwrap_or(0), r.detected.unwrap_or(0));
        assert!(pushes >= 16, "{}", describe(&reports));
        assert!(
            detected as f64 >= 0.95 * pushes as f64,
            "too few pushes detected:\n{}",
            describe(&reports)
        );
        assert_eq!(
            r.false_detections,
            0,
            "false detections:\n{}",
            describe(&reports)
        );
        let returned = r
            .events
            .iter()
            .filter(|e| e.kind == "collision_reaction_done")
            .count();
        assert!(
            returned >= detected,
            "every reaction ends and the drone returns:\n{}",
            describe(&reports)
        );
    }
}

#[test]
fn tilted_mocap_frame_offsets_the_paper_law_and_not_the_full_one() {
    let tilted = |controller| {
        swarmdeck_tests::fly(
            ScenarioName::Hover,
            &ScenarioConfig {
                seed: 7,
                drones: 4,
                mocap_tilt_deg: 2.0,
                controller,
                ..ScenarioConfig::default()
            },
        )
    };
    let paper = tilted(Controller::Paper);
    let full = tilted(Controller::Full);
    let both = describe(&[paper.clone(), full.clone()]);
    assert!(
        paper.offset_xy_m >= 0.1,
        "the paper's law shows its x/y offset:\n{both}"
    );
    assert!(
        full.rmse_m <= 0.015,
        "the integral term removes it:\n{both}"
    );
}

/// Seeds on which the paper's law does not hover cleanly on the default (drawn) plant: seed 4's
/// drone has slow motors, and the paper's lightly damped attitude loop (no lead, no
/// lag-aware detection) oscillates to 38° with false collision detections; seed 9's drone
/// loses control after take-off (floor contact at 2 m/s). A finding, kept as a test so that it
/// is re-checked: the list must match exactly.
const PAPER_HOVER_KNOWN_FAILURES: [u64; 2] = [4, 9];

#[test]
fn the_papers_law_hovers_without_a_tilt() {
    let reports = run_seeds(ScenarioName::Hover, Controller::Paper, &SEEDS, 1);
    let failing: Vec<u64> = reports
        .iter()
        .filter(|r| !(r.rmse_m < 0.05 && r.max_tilt_deg < 10.0))
        .map(|r| r.seed)
        .collect();
    assert_eq!(
        failing,
        PAPER_HOVER_KNOWN_FAILURES,
        "{}",
        describe(&reports)
    );
}

#[test]
fn the_published_gains_limit_cycle_in_hover_and_lose_control_when_pushed() {
    // A finding, kept as a test so that it is re-checked: the gains exactly as printed, with the
    // literal pre-filter reading, hover in a ±0.1 m limit cycle (RMSE near the paper's own
    // 0.129 m) and lose control under any manoeuvre or push (see ARCHITECTURE.md). If a model
    // change makes them fly well, this fails and the docs must be updated.
    let published = |name| {
        swarmdeck_tests::fly(
            name,
            &ScenarioConfig {
                params: Some(swarmdeck_firmware::Params::published()),
                ..ScenarioConfig::default()
            },
        )
    };
    let paper = swarmdeck_tests::fly(
        ScenarioName::Hover,
        &ScenarioConfig {
            controller: Controller::Paper,
            ..ScenarioConfig::default()
        },
    );
    let hover = published(ScenarioName::Hover);
    let pushed = published(ScenarioName::Collision);
    let all = describe(&[paper.clone(), hover.clone(), pushed.clone()]);
    assert!(
        hover.rmse_m > 0.05 && hover.rmse_m > 3.0 * paper.rmse_m,
        "limit cycle:\n{all}"
    );
    assert!(
        pushed.max_tilt_deg > 45.0,
        "loses control when pushed:\n{all}"
    );
}

#[test]
fn same_seed_same_flight_other_seed_other_flight() {
    let run = |seed| {
        swarmdeck_tests::fly(
            ScenarioName::Hover,
            &ScenarioConfig {
                seed,
                drones: 2,
                ..ScenarioConfig::default()
            },
        )
    };
    let (a, b, c) = (run(11), run(11), run(12));
    assert_eq!(a.trace, b.trace);
    assert_eq!(a.rmse_m, b.rmse_m);
    assert_ne!(a.trace, c.trace);
}

#[test]
fn results_do_not_depend_on_the_physics_step_beyond_1_khz() {
    // Justifies the 1 kHz default: halving and quartering the step changes the scores by
    // far less than the thresholds they are held to.
    for name in [ScenarioName::Hover, ScenarioName::Step] {
        let at = |physics_hz| {
            swarmdeck_tests::fly(
                name,
                &ScenarioConfig {
                    seed: 3,
                    physics_hz,
                    ..ScenarioConfig::default()
                },
            )
        };
        let (r1, r4) = (at(1000), at(4000));
        let d = (r1.rmse_m - r4.rmse_m).abs();
        assert!(
            d < 0.003,
            "{name:?}: 1 kHz {:.4} vs 4 kHz {:.4}",
            r1.rmse_m,
            r4.rmse_m
        );
        if let (Some(o1), Some(o4)) = (r1.max_overshoot_m, r4.max_overshoot_m) {
            assert!((o1 - o4).abs() < 0.01, "{name:?} overshoot {o1} vs {o4}");
        }
    }
}

#[test]
fn a_refused_configuration_is_an_error_not_a_silent_default() {
    use swarmdeck_sim::scenario;
    for bad in [
        ScenarioConfig {
            physics_hz: 1234,
            ..ScenarioConfig::default()
        },
        ScenarioConfig {
            drones: 0,
            ..ScenarioConfig::default()
        },
        ScenarioConfig {
            mocap_tilt_deg: f32::NAN,
            ..ScenarioConfig::default()
        },
        ScenarioConfig {
            mocap_tilt_deg: 120.0,
            ..ScenarioConfig::default()
        },
    ] {
        assert!(scenario::run(ScenarioName::Hover, &bad).is_err(), "{bad:?}");
    }
}

#[test]
fn every_scenario_reports_failures_and_the_full_controller_does_not_crash() {
    for name in ScenarioName::ALL {
        let reports = run_seeds(name, Controller::Full, &SEEDS[..2], 2);
        for r in &reports {
            assert!(!r.crashed, "{name:?} crashed:\n{}", describe(&reports));
            assert!(
                r.false_landings <= r.false_detections,
                "{name:?}:\n{}",
                describe(&reports)
            );
            // The count agrees with the events: no more false ones than collision and landing
            // events in the scored window.
            let [w0, w1] = r.scored_window_s;
            let in_window = r
                .events
                .iter()
                .filter(|e| e.t_s >= w0 && e.t_s <= w1)
                .filter(|e| e.kind == "collision_detected" || e.kind == "landing_detected")
                .count();
            assert!(r.false_detections <= in_window, "{name:?}");
        }
    }
}

#[test]
fn collision_hard_is_detected_with_short_delay_and_a_good_direction() {
    let reports = run_seeds(
        ScenarioName::CollisionHard,
        Controller::Full,
        &SEEDS[..4],
        2,
    );
    for r in &reports {
        // Seven pushes per drone, all in the scored window.
        assert_eq!(r.pushes, Some(14), "{}", describe(&reports));
        assert!(
            r.detected.unwrap_or(0) >= 13,
            "too few hard pushes detected:\n{}",
            describe(&reports)
        );
        let (Some(mean), Some(max)) = (r.detection_delay_mean_s, r.detection_delay_max_s) else {
            panic!("no delay reported:\n{}", describe(&reports));
        };
        assert!(
            mean > 0.0 && mean <= max && max <= 0.1,
            "{}",
            describe(&reports)
        );
        let dir = r.direction_error_max_deg.unwrap_or(180.0);
        assert!(dir <= 30.0, "direction error:\n{}", describe(&reports));
        assert_eq!(r.false_detections, 0, "{}", describe(&reports));
    }
}

#[test]
fn the_gentle_collision_scenario_reports_delay_and_direction_too() {
    let reports = run_seeds(ScenarioName::Collision, Controller::Full, &SEEDS[..2], 1);
    for r in &reports {
        assert!(r.detection_delay_max_s.is_some_and(|d| d > 0.0 && d <= 0.6));
        assert!(r.direction_error_mean_deg.is_some_and(|d| d < 20.0));
    }
}

#[test]
fn manual_reports_the_tilt_its_profile_needs_next_to_the_tilt_flown() {
    let reports = run_seeds(ScenarioName::Manual, Controller::Full, &SEEDS[..2], 1);
    for r in &reports {
        // The stick integrator limits the setpoint acceleration to 4 m/s²: atan(4 / 9.81).
        let need = r.required_tilt_deg.expect("manual streams setpoints");
        assert!((need - 22.18).abs() < 0.5, "{}", describe(&reports));
        assert!(r.max_tilt_deg >= need * 0.8, "{}", describe(&reports));
    }
}

#[test]
fn the_swarm_crosses_without_touching() {
    let reports = run_seeds(ScenarioName::Swarm, Controller::Full, &SEEDS[..3], 1);
    for r in &reports {
        assert_eq!(r.drones, 8);
        // Drone 4 passes 0.4 m above drone 5 by design; nothing comes closer.
        let sep = r
            .min_separation_m
            .expect("multi-drone runs report the separation");
        assert!(sep > 0.3 && sep < 0.45, "{}", describe(&reports));
        assert!(!r.crashed, "{}", describe(&reports));
        assert!(r.rmse_m < 0.05, "{}", describe(&reports));
        assert_eq!(r.false_detections, 0, "{}", describe(&reports));
        let landed_7 = r
            .events
            .iter()
            .any(|e| e.drone == 7 && e.kind == "landing_detected");
        assert!(landed_7, "drone 7 lands under drone 6");
    }
}

#[test]
fn commands_cross_a_lossy_radio_and_the_direct_path_is_kept() {
    use swarmdeck_sim::scenario::CommandPath;
    let fly = |loss: f32, command_path| {
        let mut config = ScenarioConfig {
            seed: 5,
            command_path,
            ..ScenarioConfig::default()
        };
        config.world.radio.loss = loss;
        config.world.radio.latency_s = 0.004;
        swarmdeck_tests::fly(ScenarioName::Step, &config)
    };
    let lossy = fly(0.3, CommandPath::Radio);
    assert!(lossy.radio_sent > 1000, "{}", lossy.radio_sent);
    assert!(
        lossy.rmse_m < 0.263,
        "{}",
        describe(std::slice::from_ref(&lossy))
    );
    assert_eq!(fly(0.3, CommandPath::Radio).trace, lossy.trace);
    // Every try lost: nothing arrives, the drone never takes off, and that is a crash
    // ("not in the expected state").
    let dead = fly(1.0, CommandPath::Radio);
    assert_eq!(dead.radio_dropped, dead.radio_sent);
    assert!(dead.crashed, "{}", describe(std::slice::from_ref(&dead)));
    let direct = fly(0.0, CommandPath::Direct);
    assert_eq!(direct.radio_sent, 0);
    assert!(!direct.crashed && direct.rmse_m < 0.263);
}
