//! Physics, sensor and determinism tests of the world, with hand-set motor commands
//! (`set_motor_override`) so that they hold whatever the firmware does.

use swarmdeck_firmware::math::{Quat, Vec3};
use swarmdeck_sim::constants::*;
use swarmdeck_sim::motor::{lag_step, thrust_from_pwm_n};
use swarmdeck_sim::{
    BoxObstacle, DroneSpawn, GroundTruth, MassModel, MocapConfig, Push, World, WorldConfig,
    rest_height_m,
};

mod common;
use common::{gt, overrides, world};

/// PWM at which one motor gives `thrust_n` at battery voltage `v`.
fn pwm_for_thrust(thrust_n: f32, v: f32) -> u16 {
    let (a, b, c) = (THRUST_FIT_A, THRUST_FIT_B, THRUST_FIT_C - thrust_n);
    let eff = (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
    (eff * PWM_REF_V / v).round() as u16
}

/// A noiseless drone hovering open loop at `z` (symmetric, so it stays level), with the PWM
/// re-trimmed once to the loaded battery voltage.
fn hovering_world(z: f32, aero_drag: bool) -> World {
    let mut config = WorldConfig::ideal();
    config.env.rotor_drag = aero_drag;
    let mut w = world(config, &[DroneSpawn::at(Vec3::new(0.0, 0.0, z))]);
    let t = 0.033 * GRAVITY_M_S2 / 4.0;
    overrides(&mut w, [pwm_for_thrust(t, 3.95); 4]);
    w.run_for(0.2);
    let v = gt(&w, 0).battery_v;
    overrides(&mut w, [pwm_for_thrust(t, v); 4]);
    w
}

#[test]
fn motor_lag_is_first_order_with_the_configured_time_constant() {
    let keep = (-0.001f32 / MOTOR_TIME_CONSTANT_S).exp();
    let mut s = 0.0;
    for _ in 0..30 {
        s = lag_step(s, 40_000.0, keep);
    }
    assert!((s / 40_000.0 - (1.0 - (-1.0f32).exp())).abs() < 1e-3);
    // In the world: thrust after τ follows the fit at 63 % of the effective PWM (within the
    // battery sag during the spin-up, which moves the effective target by ≈ 1 %).
    let mut w = world(
        WorldConfig::ideal(),
        &[DroneSpawn::at(Vec3::new(0.0, 0.0, 5.0))],
    );
    overrides(&mut w, [40_000; 4]);
    w.run_steps(30);
    let g = gt(&w, 0);
    let expected = thrust_from_pwm_n(0.632 * 40_000.0 * g.battery_v / PWM_REF_V);
    assert!(
        (g.motor_thrust_n[0] / expected - 1.0).abs() < 0.025,
        "{} vs {expected}",
        g.motor_thrust_n[0]
    );
    // Long after: the fit at the full effective PWM; back to exactly zero when cut.
    w.run_for(0.5);
    let g = gt(&w, 0);
    let expected = thrust_from_pwm_n(40_000.0 * g.battery_v / PWM_REF_V);
    assert!((g.motor_thrust_n[0] / expected - 1.0).abs() < 2e-3);
    overrides(&mut w, [0; 4]);
    w.run_for(1.0);
    assert_eq!(gt(&w, 0).motor_thrust_n, [0.0; 4]);
}

#[test]
fn free_fall_accelerates_at_g_and_the_accelerometer_reads_zero() {
    let mut w = world(
        WorldConfig::ideal(),
        &[DroneSpawn::at(Vec3::new(0.0, 0.0, 10.0))],
    );
    overrides(&mut w, [0; 4]);
    w.run_for(1.0);
    let g = gt(&w, 0);
    assert!(
        (g.velocity_m_s.z + GRAVITY_M_S2).abs() < 1e-3,
        "{:?}",
        g.velocity_m_s
    );
    // Semi-implicit Euler: z = z0 − g·dt²·n(n+1)/2.
    assert!((g.position_m.z - (10.0 - 0.5 * GRAVITY_M_S2 * 1.001)).abs() < 1e-3);
    let imu = w.last_tick_input(0).expect("ticked").imu;
    assert!(imu.accel_m_s2.norm() < 1e-5, "{:?}", imu.accel_m_s2);
    assert!(imu.gyro_rad_s.norm() < 1e-6);
}

#[test]
fn resting_on_the_ground_reads_plus_g_and_stays_put() {
    let mut config = WorldConfig::ideal();
    config.plant.mass = MassModel::Uniform {
        min_kg: 0.029,
        max_kg: 0.039,
    };
    let mut w = world(
        config,
        &[
            DroneSpawn::on_ground(0.3, -0.2),
            DroneSpawn::on_ground(2.0, 1.0),
        ],
    );
    overrides(&mut w, [0; 4]);
    let start = [gt(&w, 0).position_m, gt(&w, 1).position_m];
    let mut max_jitter = 0.0f32;
    for _ in 0..100 {
        w.run_for(0.1);
        for (i, s) in start.iter().enumerate() {
            max_jitter = max_jitter.max((gt(&w, i).position_m - *s).norm());
        }
    }
    assert!(max_jitter < 2e-5, "moved {max_jitter} m");
    for i in 0..2 {
        let g = gt(&w, i);
        assert!(g.floor_contact);
        assert!(g.velocity_m_s.norm() < 1e-5);
        assert!((g.contact_normal_force_n - g.mass_kg * GRAVITY_M_S2).abs() < 1e-4);
        assert!(
            (g.position_m.z - rest_height_m()).abs() < 2e-5,
            "z {}",
            g.position_m.z
        );
    }
    let a = w.last_tick_input(0).expect("ticked").imu.accel_m_s2;
    assert!(
        (a.z - GRAVITY_M_S2).abs() < 1e-3 && a.x.abs() < 1e-5 && a.y.abs() < 1e-5,
        "{a:?}"
    );
}

#[test]
fn resting_drone_with_default_noise_reads_g_on_average() {
    let mut w = world(WorldConfig::default(), &[DroneSpawn::on_ground(0.0, 0.0)]);
    overrides(&mut w, [0; 4]);
    let n = 5000;
    let mut samples = Vec::new();
    for _ in 0..n {
        w.run_steps(2);
        samples.push(w.last_tick_input(0).expect("ticked").imu.accel_m_s2);
    }
    let mean = samples.iter().fold(Vec3::ZERO, |a, &b| a + b) / n as f32;
    assert!((mean.z - GRAVITY_M_S2).abs() < 0.06, "{mean:?}");
    assert!(mean.x.abs() < 0.06 && mean.y.abs() < 0.06);
    let var_x = samples.iter().map(|a| (a.x - mean.x).powi(2)).sum::<f32>() / n as f32;
    // Motors off: no vibration, only the BMI088's white noise.
    assert!(
        (var_x.sqrt() / ACCEL_NOISE_M_S2 - 1.0).abs() < 0.05,
        "σ {}",
        var_x.sqrt()
    );
}

#[test]
fn hover_thrust_balances_weight() {
    let mut w = hovering_world(1.0, false);
    w.run_for(0.2);
    // The spin-up from rest left some vertical speed; without drag it must now stay.
    let v0 = gt(&w, 0).velocity_m_s.z;
    w.run_for(1.0);
    let g = gt(&w, 0);
    let total: f32 = g.motor_thrust_n.iter().sum();
    assert!(
        (total / (g.mass_kg * GRAVITY_M_S2) - 1.0).abs() < 3e-3,
        "thrust {total}"
    );
    assert!(
        (g.velocity_m_s.z - v0).abs() < 0.02,
        "vz {v0} → {}",
        g.velocity_m_s.z
    );
    assert!(g.world_from_body.angle_to(Quat::IDENTITY) < 1e-4);
    let a = w.last_tick_input(0).expect("ticked").imu.accel_m_s2;
    assert!((a.z - total / g.mass_kg).abs() < 1e-2, "{a:?}");
}

#[test]
fn an_off_centre_push_turns_the_drone_and_a_centred_one_does_not() {
    // A 0.1 N push along +y for 50 ms, at the centre of mass and 30 mm ahead of it (+x body):
    // r × F = +z, so the drone yaws counter-clockwise; the centred push leaves it level.
    let turn = |point_body_m| {
        let mut w = hovering_world(1.0, false);
        let t0 = w.time_s();
        w.add_push(Push {
            drone: 0,
            start_s: t0 + 0.01,
            duration_s: 0.05,
            force_n: Vec3::new(0.0, 0.1, 0.0),
            point_body_m,
        })
        .expect("valid push");
        w.run_for(0.08);
        gt(&w, 0).body_rate_rad_s
    };
    let centred = turn(None);
    let off = turn(Some(Vec3::new(0.03, 0.0, 0.0)));
    assert!(centred.norm() < 1e-3, "{centred:?}");
    assert!(off.z > 0.1, "{off:?}");
    let mut w = hovering_world(1.0, false);
    let bad = Push {
        drone: 0,
        start_s: 0.0,
        duration_s: 0.1,
        force_n: Vec3::X,
        point_body_m: Some(Vec3::new(f32::NAN, 0.0, 0.0)),
    };
    assert!(w.add_push(bad).is_err());
}

#[test]
fn rotor_drag_decelerates_a_hovering_drone() {
    let mut w = hovering_world(1.0, true);
    let t0 = w.time_s();
    w.add_push(Push {
        drone: 0,
        start_s: t0 + 0.05,
        duration_s: 0.1,
        force_n: Vec3::new(0.05, 0.0, 0.0),
        point_body_m: None,
    })
    .expect("valid push");
    w.run_for(0.2);
    let g = gt(&w, 0);
    let v1 = g.velocity_m_s.x;
    // Σω from the speed fit at the effective PWM.
    let pwm_eff = f32::from(g.motor_pwm[0]) * g.battery_v / PWM_REF_V;
    let speed_sum = 4.0 * (SPEED_FIT_A * pwm_eff + SPEED_FIT_B);
    w.run_for(2.0);
    let v2 = gt(&w, 0).velocity_m_s.x;
    let expected = (-DRAG_COEFF_XY * speed_sum / g.mass_kg * 2.0).exp();
    assert!(v1 > 0.05 && v2 < v1, "{v1} → {v2}");
    assert!(
        (v2 / v1 - expected).abs() < 0.02,
        "ratio {} vs {expected}",
        v2 / v1
    );
}

#[test]
fn a_box_supports_a_drone_on_its_top_and_reports_the_first_contact() {
    let mut config = WorldConfig::ideal();
    config
        .boxes
        .push(BoxObstacle::on_floor(0.0, 0.0, Vec3::new(0.6, 0.6, 0.5)));
    let mut w = world(config, &[DroneSpawn::at(Vec3::new(0.1, 0.0, 0.8))]);
    overrides(&mut w, [0; 4]);
    w.run_for(3.0);
    let g = gt(&w, 0);
    assert_eq!(g.box_contact, Some(0));
    assert!(!g.floor_contact);
    assert!(
        (g.position_m.z - (0.5 + rest_height_m())).abs() < 1e-4,
        "z {}",
        g.position_m.z
    );
    assert!((g.contact_normal_force_n - g.mass_kg * GRAVITY_M_S2).abs() < 1e-3);
    let t_fall = f64::from((2.0 * (0.8 - FOOT_DEPTH_M - 0.5) / GRAVITY_M_S2).sqrt());
    let t = g.first_box_contact_s.expect("touched");
    assert!((t - t_fall).abs() < 0.003, "first contact {t} vs {t_fall}");
}

#[test]
fn a_box_side_stops_a_drone() {
    let mut config = WorldConfig::ideal();
    config
        .boxes
        .push(BoxObstacle::on_floor(1.0, 0.0, Vec3::new(0.4, 0.4, 0.3)));
    let mut w = world(config, &[DroneSpawn::at(Vec3::new(0.0, 0.0, 0.2))]);
    overrides(&mut w, [0; 4]);
    // Thrown towards the box's −x face.
    w.add_push(Push {
        drone: 0,
        start_s: 0.0,
        duration_s: 0.05,
        force_n: Vec3::new(2.0, 0.0, 0.0),
        point_body_m: None,
    })
    .expect("valid push");
    w.run_for(2.0);
    let g = gt(&w, 0);
    assert!(g.position_m.x < 0.8, "went through: {:?}", g.position_m);
    assert!(g.position_m.is_finite() && g.position_m.z > 0.0);
}

#[test]
fn drone_contact_pushes_overlapping_drones_apart() {
    let spawns = [
        DroneSpawn::at(Vec3::new(0.0, 0.0, 5.0)),
        DroneSpawn::at(Vec3::new(0.06, 0.0, 5.0)),
    ];
    let mut w = world(WorldConfig::ideal(), &spawns);
    overrides(&mut w, [0; 4]);
    w.step();
    assert!(gt(&w, 0).drone_contact && gt(&w, 1).drone_contact);
    w.run_for(0.3);
    let (a, b) = (gt(&w, 0), gt(&w, 1));
    let d = (b.position_m - a.position_m).norm();
    assert!(d > 2.0 * DRONE_RADIUS_M, "distance {d}");
    assert!(!a.drone_contact);
    // Equal masses: equal and opposite velocities along x.
    assert!(a.velocity_m_s.x < -0.1 && (a.velocity_m_s.x + b.velocity_m_s.x).abs() < 1e-5);
}

#[test]
fn a_push_gives_its_half_sine_impulse() {
    let mut w = world(
        WorldConfig::ideal(),
        &[DroneSpawn::at(Vec3::new(0.0, 0.0, 10.0))],
    );
    overrides(&mut w, [0; 4]);
    let f = Vec3::new(0.0, 0.1, 0.05);
    w.add_push(Push {
        drone: 0,
        start_s: 0.1,
        duration_s: 0.2,
        force_n: f,
        point_body_m: None,
    })
    .expect("valid push");
    w.run_for(0.5);
    let g = gt(&w, 0);
    let impulse = f * (0.2 * 2.0 / core::f32::consts::PI);
    let dv = g.velocity_m_s + Vec3::Z * (GRAVITY_M_S2 * 0.5);
    assert!((g.mass_kg * dv.y / impulse.y - 1.0).abs() < 2e-3, "{dv:?}");
    assert!((g.mass_kg * dv.z / impulse.z - 1.0).abs() < 5e-3, "{dv:?}");
    assert!(
        w.add_push(Push {
            drone: 5,
            start_s: 0.0,
            duration_s: 0.1,
            force_n: f,
            point_body_m: None,
        })
        .is_err()
    );
    assert!(
        w.add_push(Push {
            drone: 0,
            start_s: f64::NAN,
            duration_s: 0.1,
            force_n: f,
            point_body_m: None,
        })
        .is_err()
    );
    assert!(
        w.add_push(Push {
            drone: 0,
            start_s: 0.0,
            duration_s: 0.0,
            force_n: f,
            point_body_m: None,
        })
        .is_err()
    );
}

#[test]
fn mocap_arrives_at_250_hz_with_the_configured_latency() {
    let mut config = WorldConfig::ideal();
    config.mocap = MocapConfig {
        latency_s: 0.008,
        ..MocapConfig::ideal(250)
    };
    let mut w = world(config, &[DroneSpawn::at(Vec3::new(0.0, 0.0, 10.0))]);
    overrides(&mut w, [0; 4]);
    let mut truth = Vec::new();
    let mut count = 0;
    for s in 0..1000u64 {
        truth.push(gt(&w, 0).position_m);
        w.step();
        if s.is_multiple_of(2) {
            let pose = w.last_tick_input(0).expect("ticked").pose;
            if s >= 8 && s.is_multiple_of(4) {
                let pose = pose.unwrap_or_else(|| panic!("pose missing at step {s}"));
                assert_eq!(pose.position_m, truth[(s - 8) as usize], "step {s}");
                count += 1;
            } else {
                assert!(pose.is_none(), "unexpected pose at step {s}");
            }
        }
    }
    // Frames sampled at steps 0, 4, …, 988 arrive 8 steps later.
    assert_eq!(count, 248);
}

#[test]
fn mocap_dropouts_come_in_bursts_at_the_configured_rate_and_length() {
    let mut config = WorldConfig::ideal();
    config.mocap = MocapConfig {
        dropout_rate_hz: 2.5,
        dropout_mean_s: 0.012,
        ..MocapConfig::ideal(250)
    };
    let spawns: Vec<DroneSpawn> = (0..20)
        .map(|i| DroneSpawn::on_ground(i as f32, 0.0))
        .collect();
    let mut w = world(config, &spawns);
    overrides(&mut w, [0; 4]);
    let (mut tracked, mut lost, mut bursts) = (0u32, 0u32, 0u32);
    let mut in_burst = [false; 20];
    for _ in 0..15_000 {
        // Latency 0: the frame sampled at step 4k arrives on the tick at 4k.
        w.run_steps(1);
        for (i, b) in in_burst.iter_mut().enumerate() {
            let got = w.last_tick_input(i).expect("ticked").pose.is_some();
            if got {
                tracked += 1;
            } else {
                lost += 1;
                if !*b {
                    bursts += 1;
                }
            }
            *b = !got;
        }
        w.run_steps(3);
    }
    // Bursts start at 2.5 per second of tracked time and last 3 frames (12 ms) on average:
    // a loss share of 2.5·0.012 / (1 + 2.5·0.012) ≈ 2.9 %.
    let rate = f64::from(bursts) / (f64::from(tracked) / 250.0);
    assert!((rate / 2.5 - 1.0).abs() < 0.1, "{rate} bursts/s");
    let loss = f64::from(lost) / f64::from(lost + tracked);
    let expected = 0.03 / 1.03;
    assert!(
        (loss / expected - 1.0).abs() < 0.12,
        "loss {loss} vs {expected}"
    );
    let mean_len = f64::from(lost) / f64::from(bursts);
    assert!(
        (mean_len / 3.0 - 1.0).abs() < 0.1,
        "mean dropout {mean_len} frames"
    );
}

#[test]
fn mocap_tilt_is_exact() {
    let tilt_deg = 2.0f32;
    for axis in [Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)] {
        let mut config = WorldConfig::ideal();
        config.mocap = MocapConfig {
            tilt_deg,
            tilt_axis: axis,
            ..MocapConfig::ideal(500)
        };
        let mut w = world(config, &[DroneSpawn::at(Vec3::new(0.0, 0.0, 1.0))]);
        overrides(&mut w, [0; 4]);
        let p = gt(&w, 0).position_m;
        let q = gt(&w, 0).world_from_body;
        w.step();
        let pose = w.last_tick_input(0).expect("ticked").pose.expect("pose");
        let tilt =
            Quat::from_axis_angle(axis.try_normalize().expect("axis"), tilt_deg.to_radians());
        assert_eq!(pose.position_m, tilt.rotate(p));
        assert_eq!(pose.mocap_from_marker, tilt * q);
        if axis == Vec3::X {
            let th = f64::from(tilt_deg).to_radians();
            assert!((f64::from(pose.position_m.y) + th.sin()).abs() < 1e-6);
            assert!((f64::from(pose.position_m.z) - th.cos()).abs() < 1e-6);
        }
    }
}

#[test]
fn battery_sags_under_load_and_drains() {
    let mut w = hovering_world(2.0, true);
    let g0 = gt(&w, 0);
    assert!(
        g0.battery_v < 4.2 - 1.9 * BATTERY_R_INT_OHM,
        "V {}",
        g0.battery_v
    );
    assert!((g0.current_a - 2.1).abs() < 0.25, "I {}", g0.current_a);
    let power = w.last_tick_input(0).expect("ticked").power;
    assert!((power.battery_v - g0.battery_v).abs() < 0.01);
    w.run_for(10.0);
    let g1 = gt(&w, 0);
    let drained = g0.state_of_charge - g1.state_of_charge;
    let expected = 0.5 * (g0.current_a + g1.current_a) * 10.0 / (BATTERY_CAPACITY_MAH * 3.6);
    assert!(
        (drained / expected - 1.0).abs() < 0.02,
        "drained {drained} vs {expected}"
    );
    assert!(g1.battery_v < g0.battery_v);
    // Motors off: the voltage recovers to the open-circuit value less the electronics' drop.
    overrides(&mut w, [0; 4]);
    w.run_for(1.0);
    let g2 = gt(&w, 0);
    assert!(
        g2.battery_v > g1.battery_v + 0.2 && (g2.current_a - ELECTRONICS_CURRENT_A).abs() < 1e-4
    );
}

fn trajectory(config: &WorldConfig, threads: usize, n: usize) -> Vec<GroundTruth> {
    // A crowded, varied world: drones overlapping in pairs and triples, a box, pushes, a tilt.
    let spawns: Vec<DroneSpawn> = (0..n)
        .map(|i| {
            let x = (i / 3) as f32 * 0.5 + (i % 3) as f32 * 0.07;
            DroneSpawn::at(Vec3::new(
                x,
                (i % 5) as f32 * 0.3,
                0.3 + (i % 4) as f32 * 0.2,
            ))
        })
        .collect();
    let mut w = world(config.clone(), &spawns);
    w.set_threads(threads);
    for i in 0..n {
        let pwm = 30_000 + (i as u16 % 7) * 2_000;
        w.set_motor_override(i, Some([pwm, pwm + 500, pwm, pwm + 300]))
            .expect("drone");
        let push = Push {
            drone: i,
            start_s: 0.1 + i as f64 * 0.01,
            duration_s: 0.1,
            force_n: Vec3::X * 0.05,
            point_body_m: None,
        };
        w.add_push(push).expect("push");
    }
    w.run_for(0.4);
    for i in 0..n {
        w.set_motor_override(i, Some([0; 4])).expect("drone");
    }
    w.run_for(0.4);
    (0..n).map(|i| gt(&w, i)).collect()
}

fn crowded_config(seed: u64) -> WorldConfig {
    let mut c = WorldConfig {
        seed,
        ..WorldConfig::default()
    };
    c.boxes
        .push(BoxObstacle::on_floor(1.0, 0.5, Vec3::new(0.5, 0.5, 0.3)));
    c.mocap.tilt_deg = 1.0;
    c
}

#[test]
fn same_seed_same_trajectory_other_seed_differs() {
    let a = trajectory(&crowded_config(7), 1, 12);
    let b = trajectory(&crowded_config(7), 1, 12);
    let c = trajectory(&crowded_config(8), 1, 12);
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert!(a.iter().any(|g| g.floor_contact || g.box_contact.is_some()));
}

#[test]
fn parallel_stepping_is_bit_identical_to_serial() {
    let config = crowded_config(3);
    let serial = trajectory(&config, 1, 40);
    for threads in [2, 3, 0] {
        assert_eq!(
            trajectory(&config, threads, 40),
            serial,
            "threads {threads}"
        );
    }
}

#[test]
fn single_steps_equal_run_steps() {
    let spawns: Vec<DroneSpawn> = (0..6)
        .map(|i| DroneSpawn::at(Vec3::new(i as f32 * 0.08, 0.0, 0.5)))
        .collect();
    let mut a = world(crowded_config(5), &spawns);
    let mut b = world(crowded_config(5), &spawns);
    overrides(&mut a, [45_000; 4]);
    overrides(&mut b, [45_000; 4]);
    for _ in 0..333 {
        a.step();
    }
    b.run_steps(100);
    b.run_steps(233);
    for i in 0..6 {
        assert_eq!(gt(&a, i), gt(&b, i));
    }
    assert_eq!(a.time_s(), b.time_s());
}

#[test]
fn garbage_motor_commands_never_produce_nan() {
    let mut config = WorldConfig::default();
    config
        .boxes
        .push(BoxObstacle::on_floor(0.0, 0.0, Vec3::new(1.0, 1.0, 0.4)));
    config.physics_hz = 2000;
    // Drones inside the box, on top of each other, on the floor.
    let spawns = [
        DroneSpawn::at(Vec3::new(0.0, 0.0, 0.2)),
        DroneSpawn::at(Vec3::new(0.0, 0.0, 0.2)),
        DroneSpawn::on_ground(2.0, 0.0),
        DroneSpawn::at(Vec3::new(2.0, 0.0, 0.05)),
    ];
    let mut w = world(config, &spawns);
    let mut x: u32 = 12345;
    for _ in 0..4000 {
        for i in 0..4 {
            let mut pwm = [0u16; 4];
            for p in &mut pwm {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                *p = if x.is_multiple_of(3) {
                    65535
                } else {
                    (x >> 16) as u16
                };
            }
            w.set_motor_override(i, Some(pwm)).expect("drone");
        }
        w.run_steps(5);
    }
    for i in 0..4 {
        let g = gt(&w, i);
        assert!(
            g.position_m.is_finite() && g.velocity_m_s.is_finite() && g.body_rate_rad_s.is_finite()
        );
        assert!(
            g.world_from_body.is_finite() && (g.world_from_body.norm_squared() - 1.0).abs() < 1e-4
        );
        assert!(g.battery_v.is_finite() && g.current_a.is_finite());
        let input = w.last_tick_input(i).expect("ticked");
        assert!(input.imu.accel_m_s2.is_finite() && input.imu.gyro_rad_s.is_finite());
    }
}

#[test]
fn bad_configs_and_indices_are_errors_not_panics() {
    let ok = WorldConfig::default();
    for hz in [0, 750, 1250, 64_000] {
        assert!(
            World::new(
                WorldConfig {
                    physics_hz: hz,
                    ..ok.clone()
                },
                &[]
            )
            .is_err(),
            "{hz}"
        );
    }
    for hz in [1500, 2000, 4000] {
        assert!(
            World::new(
                WorldConfig {
                    physics_hz: hz,
                    ..ok.clone()
                },
                &[]
            )
            .is_ok(),
            "{hz}"
        );
    }
    let mut c = ok.clone();
    c.mocap.rate_hz = 300;
    assert!(World::new(c, &[]).is_err());
    let mut c = ok.clone();
    c.imu.gyro_noise_rad_s = f32::NAN;
    assert!(World::new(c, &[]).is_err());
    let mut c = ok.clone();
    c.mocap.tilt_axis = Vec3::Z;
    assert!(World::new(c, &[]).is_err());
    let mut c = ok.clone();
    c.mocap.latency_s = 0.5;
    assert!(World::new(c, &[]).is_err());
    let mut c = ok.clone();
    c.plant.mass = MassModel::Uniform {
        min_kg: 0.04,
        max_kg: 0.03,
    };
    assert!(World::new(c, &[]).is_err());
    let mut c = ok.clone();
    c.boxes.push(BoxObstacle {
        min_m: Vec3::ZERO,
        max_m: Vec3::new(1.0, -1.0, 1.0),
    });
    assert!(World::new(c, &[]).is_err());
    assert!(World::new(ok.clone(), &[DroneSpawn::at(Vec3::new(f32::NAN, 0.0, 0.0))]).is_err());
    let mut w = world(ok, &[DroneSpawn::on_ground(0.0, 0.0)]);
    assert!(w.command(3, swarmdeck_firmware::Command::Land).is_err());
    assert!(
        w.ground_truth(3).is_none() && w.firmware(3).is_none() && w.last_tick_input(3).is_none()
    );
    assert!(w.set_motor_override(3, None).is_err());
    assert!(w.set_wind(Vec3::new(f32::INFINITY, 0.0, 0.0)).is_err());
    w.run_for(f64::NAN);
    w.run_for(-1.0);
    assert_eq!(w.step_count(), 0);
    let mut empty = world(WorldConfig::default(), &[]);
    empty.set_threads(0);
    empty.run_for(0.1);
    assert!(empty.drain_events().is_empty());
}

#[test]
fn wind_pushes_a_free_falling_drone() {
    let mut w = world(
        WorldConfig::ideal(),
        &[DroneSpawn::at(Vec3::new(0.0, 0.0, 10.0))],
    );
    overrides(&mut w, [0; 4]);
    w.set_wind(Vec3::new(0.033, 0.0, 0.0)).expect("valid");
    w.run_for(1.0);
    let g = gt(&w, 0);
    assert!(
        (g.velocity_m_s.x - 1.0).abs() < 1e-3,
        "{:?}",
        g.velocity_m_s
    );
    let a = w.last_tick_input(0).expect("ticked").imu.accel_m_s2;
    assert!((a.x - 1.0).abs() < 1e-4);
}

#[test]
fn firmware_in_the_loop_takes_off_and_events_carry_exact_times() {
    let spawns = [DroneSpawn::on_ground(0.0, 0.0).with_params(swarmdeck_firmware::Params::full())];
    let mut w = world(WorldConfig::ideal(), &spawns);
    w.run_for(0.1);
    w.command(0, swarmdeck_firmware::Command::Takeoff { height_m: 0.6 })
        .expect("take-off accepted");
    w.run_for(4.0);
    let g = gt(&w, 0);
    assert!((g.position_m.z - 0.6).abs() < 0.1, "z {}", g.position_m.z);
    let events = w.drain_events();
    let (t, drone, _) = events
        .iter()
        .find(|(_, _, e)| e.kind == swarmdeck_firmware::EventKind::TakeoffComplete)
        .expect("take-off completes");
    assert_eq!(*drone, 0);
    assert!(*t > 0.1 && *t < 4.1);
    // On a firmware tick (every 2 ms).
    assert!(((t * 500.0).round() - t * 500.0).abs() < 1e-6);
    assert!(w.drain_events().is_empty());
}

#[test]
fn higher_physics_rates_rest_and_fall_alike() {
    for hz in [2000, 4000] {
        let config = WorldConfig {
            physics_hz: hz,
            ..WorldConfig::ideal()
        };
        let spawns = [
            DroneSpawn::on_ground(0.0, 0.0),
            DroneSpawn::at(Vec3::new(3.0, 0.0, 10.0)),
        ];
        let mut w = world(config, &spawns);
        overrides(&mut w, [0; 4]);
        w.run_for(1.0);
        assert_eq!(w.step_count(), u64::from(hz));
        let rest = gt(&w, 0);
        assert!(
            (rest.position_m.z - rest_height_m()).abs() < 2e-5,
            "{hz} Hz: z {}",
            rest.position_m.z
        );
        let a = w.last_tick_input(0).expect("ticked").imu.accel_m_s2;
        assert!((a.z - GRAVITY_M_S2).abs() < 1e-3, "{hz} Hz: {a:?}");
        let fall = gt(&w, 1);
        assert!((fall.velocity_m_s.z + GRAVITY_M_S2).abs() < 1e-3, "{hz} Hz");
    }
}

#[test]
fn mocap_reports_the_marker_frame() {
    let body_from_marker = Quat::from_yaw(0.3);
    let spawn = DroneSpawn {
        body_from_marker,
        ..DroneSpawn::at(Vec3::new(0.0, 0.0, 2.0))
    };
    let mut w = world(WorldConfig::ideal(), &[spawn]);
    overrides(&mut w, [0; 4]);
    let q = gt(&w, 0).world_from_body;
    w.step();
    let pose = w.last_tick_input(0).expect("ticked").pose.expect("pose");
    assert_eq!(pose.mocap_from_marker, q * body_from_marker);
}

#[test]
fn mocap_noise_has_the_configured_spread() {
    let mut config = WorldConfig::ideal();
    config.mocap = MocapConfig {
        position_noise_m: 0.0005,
        orientation_noise_rad: 0.1f32.to_radians(),
        ..MocapConfig::ideal(250)
    };
    let mut w = world(config, &[DroneSpawn::on_ground(0.0, 0.0)]);
    overrides(&mut w, [0; 4]);
    let truth = gt(&w, 0);
    let (mut dx2, mut ang2, mut n) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..4000 {
        w.run_steps(1);
        if let Some(p) = w.last_tick_input(0).expect("ticked").pose {
            dx2 += f64::from(p.position_m.x - truth.position_m.x).powi(2);
            ang2 += f64::from(p.mocap_from_marker.angle_to(truth.world_from_body)).powi(2);
            n += 1.0;
        }
        w.run_steps(3);
    }
    assert!(n > 3900.0);
    assert!(((dx2 / n).sqrt() / 0.0005 - 1.0).abs() < 0.05);
    // The angle of a 3-axis σ rotation vector has RMS √3·σ.
    let expected = 3f64.sqrt() * 0.1f64.to_radians();
    assert!(((ang2 / n).sqrt() / expected - 1.0).abs() < 0.05);
}
