//! Each sensor key of `ImuConfig`, `MocapConfig` and `LinkConfig` changes what it should:
//! bias walk, vibration, IMU delay, mocap jitter, dropout bursts, outliers, radio loss and
//! latency. Motors are driven by hand (`set_motor_override`), so the firmware's reaction to the
//! sensors does not matter.

use swarmdeck_firmware::math::Vec3;
use swarmdeck_sim::constants::*;
use swarmdeck_sim::motor::rotor_speed_rad_s;
use swarmdeck_sim::{
    DroneSpawn, ImuConfig, LinkConfig, MocapConfig, MocapLink, World, WorldConfig,
    hover_rotor_speed_rad_s,
};

mod common;
use common::{gt, overrides, world};

fn grid(n: usize) -> Vec<DroneSpawn> {
    (0..n)
        .map(|i| DroneSpawn::on_ground((i % 32) as f32, (i / 32) as f32))
        .collect()
}

fn imu_world(imu: ImuConfig) -> WorldConfig {
    WorldConfig {
        imu,
        ..WorldConfig::ideal()
    }
}

fn std_dev(xs: &[f64]) -> f64 {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt()
}

#[test]
fn the_gyro_bias_walks_with_sigma_walk_times_root_t() {
    let walk = 0.01f32;
    let n = 400;
    let mut w = world(
        imu_world(ImuConfig {
            gyro_bias_walk_rad_s2: walk,
            ..ImuConfig::ideal()
        }),
        &grid(n),
    );
    overrides(&mut w, [0; 4]);
    let check = |w: &mut World, t_s: f64| {
        w.run_for(t_s - w.time_s());
        let mut xs = Vec::new();
        for i in 0..n {
            let g = w.last_tick_input(i).expect("ticked").imu.gyro_rad_s;
            xs.extend([g.x, g.y, g.z].map(f64::from));
        }
        let expected = f64::from(walk) * t_s.sqrt();
        let got = std_dev(&xs);
        assert!(
            (got / expected - 1.0).abs() < 0.08,
            "σ {got} vs {expected} at {t_s} s"
        );
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        assert!(mean.abs() < 0.15 * expected, "mean {mean}");
    };
    check(&mut w, 1.0);
    check(&mut w, 4.0);
    // Without a walk the bias stays put.
    let mut still = world(imu_world(ImuConfig::ideal()), &grid(4));
    overrides(&mut still, [0; 4]);
    still.run_for(2.0);
    let g = still.last_tick_input(3).expect("ticked").imu.gyro_rad_s;
    assert!(g.norm() < 1e-6, "{g:?}");
}

/// Amplitude of the samples `xs` (taken at 500 Hz) at frequency `f_hz`, by a DFT.
fn amplitude_at(xs: &[f64], f_hz: f64) -> f64 {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let (mut re, mut im) = (0.0, 0.0);
    for (k, x) in xs.iter().enumerate() {
        let ph = core::f64::consts::TAU * f_hz * k as f64 / 500.0;
        re += (x - mean) * ph.cos();
        im += (x - mean) * ph.sin();
    }
    2.0 * (re * re + im * im).sqrt() / n
}

/// A drone on the floor with only motor M1 turning at `pwm` (too little to tip it), vibration
/// `v` per motor: its rotor speed [rad/s] and 500 accelerometer samples after settling.
fn one_motor_on_the_floor(v: f32, pwm: u16) -> (f64, Vec<Vec3>) {
    let mut w = world(
        imu_world(ImuConfig {
            vibration_m_s2: v,
            ..ImuConfig::ideal()
        }),
        &[DroneSpawn::on_ground(0.0, 0.0)],
    );
    overrides(&mut w, [pwm, 0, 0, 0]);
    w.run_for(0.6);
    let mut samples = Vec::new();
    let mut thrust = 0.0f64;
    for _ in 0..500 {
        w.run_steps(2);
        samples.push(w.last_tick_input(0).expect("ticked").imu.accel_m_s2);
        thrust += f64::from(gt(&w, 0).motor_thrust_n[0]);
    }
    // Rotor speed back from the mean thrust (nominal plant: thrust gain 1).
    let t = thrust / 500.0;
    let (a, b, c) = (
        f64::from(THRUST_FIT_A),
        f64::from(THRUST_FIT_B),
        f64::from(THRUST_FIT_C) - t,
    );
    let eff = (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
    (f64::from(rotor_speed_rad_s(eff as f32)), samples)
}

#[test]
fn vibration_shows_at_the_aliased_rotor_frequency_and_grows_with_thrust() {
    let v = 1.0f32;
    let w_hover = f64::from(hover_rotor_speed_rad_s());
    let mut amplitudes = Vec::new();
    for pwm in [20_000u16, 30_000] {
        let (omega, samples) = one_motor_on_the_floor(v, pwm);
        let expected = f64::from(v) * (omega / w_hover).powi(2);
        let f = omega / core::f64::consts::TAU;
        // Sampled at 500 Hz the rotor frequency folds into 0..250 Hz.
        let alias = (f - 500.0 * (f / 500.0).round()).abs();
        let z: Vec<f64> = samples.iter().map(|a| f64::from(a.z)).collect();
        let x: Vec<f64> = samples.iter().map(|a| f64::from(a.x)).collect();
        let at = amplitude_at(&z, alias);
        assert!(
            (at / expected - 1.0).abs() < 0.05,
            "pwm {pwm}: {at} m/s² at {alias:.1} Hz (rotor {f:.1} Hz), expected {expected}"
        );
        let off = amplitude_at(&z, (alias + 37.0) % 250.0);
        assert!(off < 0.1 * expected, "pwm {pwm}: {off} away from the alias");
        let at_x = amplitude_at(&x, alias);
        let share = f64::from(VIBRATION_XY_SHARE);
        assert!((at_x / (share * expected) - 1.0).abs() < 0.1, "x {at_x}");
        // The peaks of the samples reach the amplitude too (the phase sweeps).
        let (lo, hi) = z
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)));
        assert!(((hi - lo) / (2.0 * expected) - 1.0).abs() < 0.05);
        amplitudes.push((omega, at));
    }
    let [(w1, a1), (w2, a2)] = [amplitudes[0], amplitudes[1]];
    assert!(a2 > a1 * 1.2, "{a1} → {a2}");
    assert!(((a2 / a1) / (w2 / w1).powi(2) - 1.0).abs() < 0.05);
    // No vibration when it is off, or with the motors stopped.
    let (_, quiet) = one_motor_on_the_floor(0.0, 30_000);
    let spread = quiet.iter().map(|a| a.z).fold(0.0f32, f32::max)
        - quiet.iter().map(|a| a.z).fold(f32::MAX, f32::min);
    assert!(spread < 1e-3, "{spread}");
    let (_, stopped) = one_motor_on_the_floor(1.0, 0);
    assert!(stopped.iter().all(|a| (a.z - stopped[0].z).abs() < 1e-4));
}

/// Gyro and accelerometer samples of a drone spun up by motor M1 in the air, `ticks` ticks.
fn imu_trace(delay_s: f32, ticks: usize) -> Vec<(Vec3, Vec3)> {
    let mut w = world(
        imu_world(ImuConfig {
            delay_s,
            ..ImuConfig::ideal()
        }),
        &[DroneSpawn::at(Vec3::new(0.0, 0.0, 50.0))],
    );
    overrides(&mut w, [40_000, 0, 0, 0]);
    (0..ticks)
        .map(|_| {
            w.run_steps(2);
            let imu = w.last_tick_input(0).expect("ticked").imu;
            (imu.gyro_rad_s, imu.accel_m_s2)
        })
        .collect()
}

#[test]
fn the_imu_delay_shifts_the_samples_by_whole_ticks() {
    let base = imu_trace(0.0, 200);
    // The signal changes every tick, so a shift is visible.
    assert!(base.windows(2).skip(5).all(|p| p[0].0 != p[1].0));
    for (delay_s, ticks) in [(0.006f32, 3usize), (0.0029, 1), (0.0071, 4), (0.03, 15)] {
        let late = imu_trace(delay_s, 200);
        for k in ticks..200 {
            assert_eq!(late[k], base[k - ticks], "delay {delay_s} s, tick {k}");
        }
        // Before the delay has passed the sensor repeats its first reading.
        assert!(late[..ticks].iter().all(|s| *s == base[0]));
    }
    let too_long = WorldConfig {
        imu: ImuConfig {
            delay_s: 0.031,
            ..ImuConfig::ideal()
        },
        ..WorldConfig::ideal()
    };
    assert!(World::new(too_long, &[DroneSpawn::at(Vec3::Z)]).is_err());
}

/// Drops a drone from 1000 m with ideal sensors but `mocap` and `radio`, and returns for each
/// pose the firmware got: (sample step, arrival step), identified by the falling z.
fn pose_delays(
    mocap: MocapConfig,
    radio: LinkConfig,
    link: MocapLink,
    secs: f64,
) -> Vec<(u64, u64)> {
    let config = WorldConfig {
        mocap,
        radio,
        ..WorldConfig::ideal()
    };
    let mut w = world(config, &[DroneSpawn::at(Vec3::new(0.0, 0.0, 1000.0))]);
    w.set_mocap_link(link);
    overrides(&mut w, [0; 4]);
    let mut truth: Vec<f32> = Vec::new();
    let mut out = Vec::new();
    let steps = (secs * 1000.0) as u64;
    for s in 0..steps {
        truth.push(gt(&w, 0).position_m.z);
        w.step();
        if !s.is_multiple_of(2) || s < 200 {
            continue;
        }
        if let Some(p) = w.last_tick_input(0).expect("ticked").pose {
            let from = truth.len().saturating_sub(60);
            let k = truth[from..]
                .iter()
                .rposition(|&z| z == p.position_m.z)
                .map(|k| (from + k) as u64)
                .unwrap_or_else(|| panic!("pose at step {s} matches no recent truth"));
            out.push((k, s));
        }
    }
    out
}

#[test]
fn jitter_spreads_arrivals_within_latency_and_latency_plus_jitter_in_order() {
    let mocap = MocapConfig {
        latency_s: 0.004,
        jitter_s: 0.006,
        ..MocapConfig::ideal(250)
    };
    let got = pose_delays(mocap, LinkConfig::ideal(), MocapLink::Direct, 6.0);
    assert!(got.len() > 1000, "{}", got.len());
    let mut hist = [0u32; 16];
    for pair in got.windows(2) {
        assert!(pair[1].0 > pair[0].0, "frames overtook: {pair:?}");
    }
    for &(sampled, arrived) in &got {
        assert_eq!(sampled % 4, 0);
        let d = arrived - sampled;
        // Arrival: the first tick at or after sampled + 4 + U(0, 6) steps.
        assert!((4..=10).contains(&d), "delay {d} steps");
        hist[d as usize] += 1;
    }
    let n = got.len() as f64;
    for d in [6usize, 8, 10] {
        assert!(f64::from(hist[d]) / n > 0.15, "delays {hist:?}");
    }
    // Without jitter: exactly the latency.
    let fixed = MocapConfig {
        latency_s: 0.004,
        ..MocapConfig::ideal(250)
    };
    let got = pose_delays(fixed, LinkConfig::ideal(), MocapLink::Direct, 1.0);
    assert!(got.iter().all(|&(s, a)| a - s == 4));
}

#[test]
fn radio_loss_drops_its_share_of_poses_and_radio_latency_delays_the_rest() {
    let radio = LinkConfig {
        loss: 0.2,
        latency_s: 0.004,
    };
    for link in [MocapLink::Direct, MocapLink::Crtp] {
        let got = pose_delays(MocapConfig::ideal(250), radio, link, 10.0);
        // Frames sampled from step 200 on: 250 per second.
        let sent = (10_000 - 200) / 4;
        let share = got.len() as f64 / f64::from(sent);
        assert!((share - 0.8).abs() < 0.025, "{link:?}: {share} arrived");
        assert!(
            got.iter().all(|&(s, a)| a - s == 4),
            "{link:?}: radio latency not 4 steps"
        );
    }
    // Latency adds to the mocap's own.
    let mocap = MocapConfig {
        latency_s: 0.002,
        ..MocapConfig::ideal(250)
    };
    let radio = LinkConfig {
        loss: 0.0,
        latency_s: 0.0035,
    };
    let got = pose_delays(mocap, radio, MocapLink::Direct, 1.0);
    assert!(got.len() > 190);
    assert!(got.iter().all(|&(s, a)| a - s == 6), "{:?}", &got[..3]);
}

#[test]
fn dropout_bursts_start_at_the_configured_rate_and_last_the_configured_time() {
    let (rate_hz, mean_s) = (2.0f32, 0.016f32);
    let mut config = WorldConfig::ideal();
    config.mocap = MocapConfig {
        dropout_rate_hz: rate_hz,
        dropout_mean_s: mean_s,
        ..MocapConfig::ideal(250)
    };
    let n = 20;
    let mut w = world(config, &grid(n));
    overrides(&mut w, [0; 4]);
    let (mut tracked, mut lost, mut bursts) = (0u32, 0u32, 0u32);
    let mut in_burst = vec![false; n];
    for _ in 0..25_000 {
        // Latency 0: the frame sampled at step 4k arrives on the tick at 4k.
        w.run_steps(1);
        for (i, b) in in_burst.iter_mut().enumerate() {
            let got = w.last_tick_input(i).expect("ticked").pose.is_some();
            if got {
                tracked += 1;
            } else {
                lost += 1;
                bursts += u32::from(!*b);
            }
            *b = !got;
        }
        w.run_steps(3);
    }
    let tracked_s = f64::from(tracked) / 250.0;
    let rate = f64::from(bursts) / tracked_s;
    assert!(
        (rate / f64::from(rate_hz) - 1.0).abs() < 0.08,
        "{rate} bursts/s"
    );
    let mean_len = f64::from(lost) / f64::from(bursts);
    assert!(
        (mean_len / f64::from(mean_s * 250.0) - 1.0).abs() < 0.06,
        "mean burst {mean_len} frames"
    );
}

#[test]
fn outliers_come_at_the_configured_rate_with_the_configured_size() {
    let (rate_hz, size_m) = (4.0f32, 0.05f32);
    let mut config = WorldConfig::ideal();
    config.mocap = MocapConfig {
        outlier_rate_hz: rate_hz,
        outlier_m: size_m,
        ..MocapConfig::ideal(250)
    };
    let n = 20;
    let mut w = world(config, &grid(n));
    overrides(&mut w, [0; 4]);
    let truth: Vec<Vec3> = (0..n).map(|i| gt(&w, i).position_m).collect();
    let (mut frames, mut outliers) = (0u32, 0u32);
    let mut dir_sum = Vec3::ZERO;
    let mut z2 = 0.0f64;
    for _ in 0..5_000 {
        w.run_steps(1);
        for (i, t) in truth.iter().enumerate() {
            let p = w
                .last_tick_input(i)
                .expect("ticked")
                .pose
                .expect("no dropouts");
            frames += 1;
            let e = p.position_m - *t;
            if e.norm() > 1e-4 {
                outliers += 1;
                assert!(
                    (e.norm() - size_m).abs() < 1e-4,
                    "outlier of {} m",
                    e.norm()
                );
                let u = e / e.norm();
                dir_sum += u;
                z2 += f64::from(u.z * u.z);
            }
        }
        w.run_steps(3);
    }
    assert_eq!(frames, 20 * 5_000);
    let secs = f64::from(frames) / 250.0;
    let rate = f64::from(outliers) / secs;
    assert!(
        (rate / f64::from(rate_hz) - 1.0).abs() < 0.1,
        "{rate} outliers/s"
    );
    let k = outliers as f32;
    assert!(
        (dir_sum / k).norm() < 0.1,
        "directions not uniform: {dir_sum:?}"
    );
    assert!((z2 / f64::from(outliers) - 1.0 / 3.0).abs() < 0.05);
}

#[test]
fn the_defaults_are_the_documented_figures() {
    let i = ImuConfig::default();
    assert_eq!(i.gyro_noise_rad_s, GYRO_NOISE_RAD_S);
    assert_eq!(i.accel_noise_m_s2, ACCEL_NOISE_M_S2);
    assert_eq!(i.gyro_bias_walk_rad_s2, GYRO_BIAS_WALK_RAD_S2);
    assert_eq!(i.vibration_m_s2, VIBRATION_M_S2);
    assert_eq!(i.delay_s, IMU_DELAY_S);
    let m = MocapConfig::default();
    assert_eq!(m.latency_s, MOCAP_LATENCY_S);
    assert_eq!(m.jitter_s, MOCAP_JITTER_S);
    assert_eq!(m.dropout_rate_hz, MOCAP_DROPOUT_RATE_HZ);
    assert_eq!(m.dropout_mean_s, MOCAP_DROPOUT_MEAN_S);
    assert_eq!(m.outlier_rate_hz, MOCAP_OUTLIER_RATE_HZ);
    assert_eq!(m.outlier_m, MOCAP_OUTLIER_M);
    let r = LinkConfig::default();
    assert_eq!((r.loss, r.latency_s), (RADIO_LOSS, RADIO_LATENCY_S));
    assert!(World::new(WorldConfig::default(), &grid(2)).is_ok());
}

#[test]
fn an_external_mocap_stream_has_the_mocap_latency_and_jitter_but_no_pose_radio() {
    // Published to an outside ground station: the world's pose radio (lossy, slow) must not
    // apply, the mocap's own latency and jitter must, frames are numbered by their sampling
    // step, and the drone itself gets no pose unless someone sends it one.
    let config = WorldConfig {
        mocap: MocapConfig {
            latency_s: 0.004,
            jitter_s: 0.004,
            ..MocapConfig::ideal(250)
        },
        radio: LinkConfig {
            loss: 0.5,
            latency_s: 0.01,
        },
        ..WorldConfig::ideal()
    };
    let mut w = world(
        config,
        &[
            DroneSpawn::at(Vec3::new(0.0, 0.0, 1000.0)),
            DroneSpawn::at(Vec3::new(5.0, 0.0, 1000.0)),
        ],
    );
    w.set_mocap_link(MocapLink::External);
    assert_eq!(w.mocap_link(), MocapLink::External);
    overrides(&mut w, [0; 4]);
    let mut truth: Vec<f32> = Vec::new();
    let mut got = Vec::new();
    for _ in 0..4000u64 {
        truth.push(gt(&w, 0).position_m.z);
        w.step();
        let now = w.step_count();
        // A frame's jitter is the frame's, not the drone's: both drones' copies arrive together.
        let mut other = Vec::new();
        while let Some((_, frame)) = w.pop_mocap_frame(1) {
            other.push(frame);
        }
        let mut mine = Vec::new();
        while let Some((pose, frame)) = w.pop_mocap_frame(0) {
            mine.push(frame);
            // At first the falling z is the same for several steps: matched from 0.2 s on.
            let from = truth.len().saturating_sub(60);
            let sampled = truth[from..]
                .iter()
                .rposition(|&z| z == pose.position_m.z)
                .map(|k| (from + k) as u64)
                .expect("a pose matches the truth it was sampled from");
            if now > 200 {
                got.push((sampled, now, frame));
            }
        }
        assert_eq!(mine, other, "step {now}: frames of the two drones");
        assert!(
            w.last_tick_input(0).is_none_or(|t| t.pose.is_none()),
            "the drone got a pose nobody sent"
        );
    }
    // 250 Hz for 3.8 s, none lost (no radio), minus those still in flight.
    assert!(got.len() >= 945, "{} frames", got.len());
    let mut delays = [0u32; 16];
    for pair in got.windows(2) {
        assert_eq!(pair[1].2, pair[0].2 + 1, "frame numbers: {pair:?}");
        assert!(pair[1].1 >= pair[0].1, "frames overtook: {pair:?}");
    }
    for &(sampled, arrived, frame) in &got {
        assert_eq!(
            u64::from(frame) * 4,
            sampled,
            "frame number of step {sampled}"
        );
        // Popped after the step that ends at `arrived`: latency 4 steps + U(0, 4).
        let d = arrived - sampled;
        assert!((4..=9).contains(&d), "delay {d} steps");
        delays[d as usize] += 1;
    }
    assert!(
        delays[4..=9].iter().filter(|&&n| n > 50).count() >= 4,
        "jitter spreads the delays: {delays:?}"
    );
    // Other links have nothing to pop.
    w.set_mocap_link(MocapLink::Crtp);
    w.step();
    assert!(w.pop_mocap_frame(0).is_none());
}
