//! The sensor models of one drone: the IMU (white noise, constant bias and bias random walk,
//! vibration at the rotor frequencies, delay) and the mocap pose stream (noise, occlusion
//! bursts, outliers, latency with jitter, then the radio's broadcast loss and latency).
//!
//! The models and their defaults are described in `docs/simulated-sensors.md`; the exact
//! per-frame mocap model in [`crate::MocapConfig`].

use crate::config::{
    IMU_HISTORY_TICKS, MOCAP_QUEUE_CAPACITY, WorldConfig, hover_rotor_speed_rad_s,
};
use crate::constants::{ACCEL_RANGE_M_S2, GYRO_RANGE_RAD_S, VIBRATION_XY_SHARE};
use crate::lanes::{M4, R4, blend};
use crate::link_model::{DelayLine, LinkModel, ceil_steps};
use crate::motor::rotor_speed_rad_s;
use crate::noise::{Ziggurat, normals6};
use rand::Rng;
use rand_core::RngCore;
use rand_xoshiro::Xoshiro256PlusPlus;
use swarmdeck_firmware::math::{Quat, Vec3};
use swarmdeck_firmware::{ImuSample, MocapPose};

/// Spin direction of motors M1..M4 about body z (+1: counter-clockwise seen from above). The
/// yaw torque `k(−T1 + T2 − T3 + T4)` is the rotors' drag reaction, so M1 and M3 spin
/// counter-clockwise.
const SPIN: [f32; 4] = [1.0, -1.0, 1.0, -1.0];

/// Above this rotor phase step change per tick [rad] the rotation is recomputed exactly
/// instead of by the series (a motor starting or stopping).
const SERIES_LIMIT_RAD: f32 = 0.25;

/// A phase step change `d` [rad] the series does not cover (NaN included).
#[inline(always)]
fn beyond_series(d: f32) -> bool {
    d.abs() >= SERIES_LIMIT_RAD || d.is_nan()
}

/// Chance `p` as a threshold on a uniform `u32` draw (`u < threshold` with chance `p`).
fn threshold(p: f32) -> u64 {
    let p = if p.is_finite() {
        p.clamp(0.0, 1.0)
    } else {
        0.0
    };
    (f64::from(p) * 4_294_967_296.0).round() as u64
}

/// Chance that a Poisson process of `rate_hz` fires in one frame of `1/frame_hz`.
fn per_frame(rate_hz: f32, frame_hz: f32) -> f32 {
    1.0 - libm::expf(-rate_hz / frame_hz)
}

/// Precomputed sensor constants of a world, shared by all drones.
#[derive(Clone, Debug)]
pub(crate) struct SensorEnv {
    gyro_noise: f32,
    accel_noise: f32,
    /// σ of one tick's gyro bias step [rad/s].
    bias_walk_step: f32,
    /// `vibration_m_s2 / ω_hover²` [m/s² per (rad/s)²].
    vibration_per_w2: f32,
    tick_s: f32,
    imu_delay_ticks: usize,
    pub mocap_pos_noise: f32,
    pub mocap_rot_noise: f32,
    /// Mocap and radio latency together [physics steps], fractional.
    latency_steps: f32,
    /// The mocap's own latency, without the pose radio [physics steps], fractional (for a
    /// stream published to an outside ground station, [`crate::MocapLink::External`]).
    mocap_latency_steps: f32,
    /// The world's seed, for the per-frame jitter of a published stream.
    seed: u64,
    /// Mocap jitter [physics steps].
    jitter_steps: f32,
    /// Per-frame chance (as a `u32` threshold) that a tracked frame starts a burst.
    burst_start: u64,
    /// Per-frame chance (as a `u32` threshold) that a burst goes on after a lost frame.
    burst_stay: u64,
    outlier: u64,
    outlier_m: f32,
    /// The radio's loss of pose broadcasts (its latency is in `latency_steps`).
    radio: LinkModel,
}

impl SensorEnv {
    pub fn new(c: &WorldConfig) -> Self {
        let tick_s = 1.0 / crate::config::FIRMWARE_HZ as f32;
        let steps_per_s = c.physics_hz as f32;
        let frame_hz = c.mocap.rate_hz as f32;
        let w_hover = hover_rotor_speed_rad_s();
        let mean_frames = (c.mocap.dropout_mean_s * frame_hz).max(1.0);
        let radio = LinkModel::new(&c.radio, steps_per_s);
        Self {
            gyro_noise: c.imu.gyro_noise_rad_s,
            accel_noise: c.imu.accel_noise_m_s2,
            bias_walk_step: c.imu.gyro_bias_walk_rad_s2 * tick_s.sqrt(),
            vibration_per_w2: c.imu.vibration_m_s2 / (w_hover * w_hover),
            tick_s,
            imu_delay_ticks: ((c.imu.delay_s / tick_s).round().max(0.0) as usize)
                .min(IMU_HISTORY_TICKS - 1),
            mocap_pos_noise: c.mocap.position_noise_m,
            mocap_rot_noise: c.mocap.orientation_noise_rad,
            latency_steps: c.mocap.latency_s * steps_per_s + radio.latency_steps(),
            mocap_latency_steps: c.mocap.latency_s * steps_per_s,
            seed: c.seed,
            jitter_steps: c.mocap.jitter_s * steps_per_s,
            burst_start: threshold(per_frame(c.mocap.dropout_rate_hz, frame_hz)),
            burst_stay: threshold(1.0 - 1.0 / mean_frames),
            outlier: threshold(per_frame(c.mocap.outlier_rate_hz, frame_hz)),
            outlier_m: c.mocap.outlier_m,
            radio,
        }
    }
}

/// `v` with NaN as 0 and each component clamped to `±limit` (the sensor's range).
#[inline]
fn clamp3(v: Vec3, limit: f32) -> Vec3 {
    v.finite_or_zero().clamp_abs(Vec3::splat(limit))
}

/// Unit complex numbers `(re, im)`, lane by lane, renormalised by one Newton step (they are
/// unit to rounding).
#[inline(always)]
fn renorm4(re: R4, im: R4) -> (R4, R4) {
    let k = R4::splat(1.5) - (re * re + im * im) * 0.5;
    (re * k, im * k)
}

/// `exp(i·x)` exactly.
fn cis(x: f32) -> [f32; 2] {
    let (s, c) = libm::sincosf(x);
    [c, s]
}

/// One drone's IMU state.
#[derive(Clone, Debug)]
pub(crate) struct ImuState {
    gyro_bias: Vec3,
    accel_bias: Vec3,
    /// Rotor phase of each motor as a unit complex number `cos φ + i sin φ`, real and imaginary
    /// parts of M1..M4 in separate arrays (so the four rotors are computed side by side).
    phase_re: [f32; 4],
    phase_im: [f32; 4],
    /// Each rotor's phase step over one tick, `exp(i·ω·tick)`, for the speed `turn_speed`.
    turn_re: [f32; 4],
    turn_im: [f32; 4],
    turn_speed_rad_s: [f32; 4],
    /// The latest samples, one per tick (a ring; used only with a delay).
    history: [ImuSample; IMU_HISTORY_TICKS],
    head: u8,
    primed: bool,
}

impl ImuState {
    /// Draws the constant biases (uniform in `±max`, as before the bias walk existed) and the
    /// rotors' initial phases from `rng`.
    pub fn new(c: &WorldConfig, rng: &mut Xoshiro256PlusPlus) -> Self {
        let sym = |rng: &mut Xoshiro256PlusPlus, h: f32| {
            if h > 0.0 {
                rng.random_range(-h..=h)
            } else {
                0.0
            }
        };
        let gb = c.imu.gyro_bias_max_rad_s;
        let gyro_bias = Vec3::new(sym(rng, gb), sym(rng, gb), sym(rng, gb));
        let ab = c.imu.accel_bias_max_m_s2;
        let accel_bias = Vec3::new(sym(rng, ab), sym(rng, ab), sym(rng, ab));
        Self::with_biases(gyro_bias, accel_bias, rng)
    }

    fn with_biases(gyro_bias: Vec3, accel_bias: Vec3, rng: &mut Xoshiro256PlusPlus) -> Self {
        let rotor_phase: [[f32; 2]; 4] =
            core::array::from_fn(|_| cis(rng.random_range(0.0..core::f32::consts::TAU)));
        Self {
            gyro_bias,
            accel_bias,
            phase_re: rotor_phase.map(|z| z[0]),
            phase_im: rotor_phase.map(|z| z[1]),
            turn_re: [1.0; 4],
            turn_im: [0.0; 4],
            turn_speed_rad_s: [0.0; 4],
            history: [ImuSample::default(); IMU_HISTORY_TICKS],
            head: 0,
            primed: false,
        }
    }

    /// Advances each rotor's phase by one tick at its present speed and returns the summed
    /// vibration [m/s²], body frame.
    ///
    /// The four rotors go side by side, without branches (selects instead), so the compiler
    /// can compute them as one 4-wide vector; per rotor the arithmetic is the scalar one, and
    /// the sum runs M1..M4 from zero as before.
    #[inline]
    fn vibration(&mut self, env: &SensorEnv, motor_state: &[f32; 4]) -> Vec3 {
        let w = R4(motor_state.map(rotor_speed_rad_s));
        let step = (w - R4(self.turn_speed_rad_s)) * env.tick_s;
        let far = step.0.iter().fold(false, |f, &d| f | beyond_series(d));
        // exp(i·d) by its series (error < d⁷/5040 < 1e-8 rad): no sin per tick.
        let d2 = step * step;
        let c = R4::splat(1.0) - d2 * (R4::splat(0.5) - d2 * (1.0 / 24.0));
        let s = step * (R4::splat(1.0) - d2 * (R4::splat(1.0 / 6.0) - d2 * (1.0 / 120.0)));
        let (turn_re, turn_im) = (R4(self.turn_re), R4(self.turn_im));
        let (re, im) = renorm4(turn_re * c - turn_im * s, turn_re * s + turn_im * c);
        // Only rotors whose speed changed take the new step: a blend by bit masks, so that the
        // series above stays one vector instead of a branch per rotor.
        let changed = M4::from_fn(|i| step.0[i] != 0.0);
        self.turn_re = blend(changed, re, R4(self.turn_re)).0;
        self.turn_im = blend(changed, im, R4(self.turn_im)).0;
        self.turn_speed_rad_s = blend(changed, w, R4(self.turn_speed_rad_s)).0;
        if far {
            self.turn_exactly(env, &w.0, &step.0);
        }
        let (pr, pi) = (R4(self.phase_re), R4(self.phase_im));
        let (tr, ti) = (R4(self.turn_re), R4(self.turn_im));
        let (re, im) = renorm4(pr * tr - pi * ti, pr * ti + pi * tr);
        self.phase_re = re.0;
        self.phase_im = im.0;
        let a = w * env.vibration_per_w2 * w;
        let axy = a * VIBRATION_XY_SHARE;
        let (x, y, z) = (axy * re, axy * R4(SPIN) * im, a * im);
        let sum = |v: R4| 0.0 + v.0[0] + v.0[1] + v.0[2] + v.0[3];
        Vec3::new(sum(x), sum(y), sum(z))
    }

    /// The rotors whose phase step changed by [`SERIES_LIMIT_RAD`] or more over the tick
    /// (`step`; a motor starting or stopping): their phase step recomputed exactly.
    #[cold]
    #[inline(never)]
    fn turn_exactly(&mut self, env: &SensorEnv, w: &[f32; 4], step: &[f32; 4]) {
        for (i, &d) in step.iter().enumerate() {
            if beyond_series(d) {
                [self.turn_re[i], self.turn_im[i]] = cis(w[i] * env.tick_s);
            }
        }
    }

    /// The sample the firmware reads at this tick: the true body rate `omega_rad_s` and
    /// specific force `specific_force_m_s2` [body frame] with bias, walk, noise and vibration,
    /// clamped to the BMI088 ranges, delayed by the configured ticks. `motor_state`: the
    /// motors' effective PWM (∝ rotor speed).
    #[inline]
    pub fn sample(
        &mut self,
        env: &SensorEnv,
        rng: &mut Xoshiro256PlusPlus,
        zig: &Ziggurat,
        omega_rad_s: Vec3,
        specific_force_m_s2: Vec3,
        motor_state: &[f32; 4],
    ) -> ImuSample {
        let (gyro_noise, accel_noise) = normals6(rng, zig, env.gyro_noise, env.accel_noise);
        if env.bias_walk_step > 0.0 {
            let (a, b) = zig.pair(rng);
            let (c, _) = zig.pair(rng);
            self.gyro_bias += Vec3::new(a, b, c) * env.bias_walk_step;
        }
        let mut accel = specific_force_m_s2 + self.accel_bias + accel_noise;
        if env.vibration_per_w2 > 0.0 {
            accel += self.vibration(env, motor_state);
        }
        let now = ImuSample {
            gyro_rad_s: clamp3(omega_rad_s + self.gyro_bias + gyro_noise, GYRO_RANGE_RAD_S),
            accel_m_s2: clamp3(accel, ACCEL_RANGE_M_S2),
        };
        let delay = env.imu_delay_ticks;
        if delay == 0 {
            return now;
        }
        if !self.primed {
            // Before the first tick the sensor has read the same for ever.
            self.history = [now; IMU_HISTORY_TICKS];
            self.primed = true;
        }
        let mask = IMU_HISTORY_TICKS - 1;
        let head = (usize::from(self.head) + 1) & mask;
        self.head = head as u8;
        self.history[head] = now;
        self.history[(head + IMU_HISTORY_TICKS - delay) & mask]
    }
}

/// A well-mixed 64-bit hash of a seed and a frame number (SplitMix64's finaliser).
fn frame_hash(seed: u64, frame: u32) -> u64 {
    let mut z = seed ^ u64::from(frame).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One drone's mocap pipeline state: frames in flight (each with the number of the frame it
/// was sampled in) and the occlusion burst.
#[derive(Clone, Debug)]
pub(crate) struct MocapState {
    queue: DelayLine<(MocapPose, u32), MOCAP_QUEUE_CAPACITY>,
    in_burst: bool,
}

impl MocapState {
    pub fn new() -> Self {
        Self {
            queue: DelayLine::new((
                MocapPose {
                    position_m: Vec3::ZERO,
                    mocap_from_marker: Quat::IDENTITY,
                },
                0,
            )),
            in_burst: false,
        }
    }

    /// Whether this frame is lost to an occlusion burst; also draws whether it is an outlier
    /// (returned second). One `u64` from `rng` when bursts or outliers are on.
    #[inline]
    pub fn occluded_or_outlier(
        &mut self,
        env: &SensorEnv,
        rng: &mut Xoshiro256PlusPlus,
    ) -> (bool, bool) {
        if !self.in_burst && env.burst_start == 0 && env.outlier == 0 {
            return (false, false);
        }
        let u = rng.next_u64();
        let (u_burst, u_outlier) = (u & 0xFFFF_FFFF, u >> 32);
        self.in_burst = if self.in_burst {
            u_burst < env.burst_stay
        } else {
            u_burst < env.burst_start
        };
        (self.in_burst, u_outlier < env.outlier)
    }

    /// The position error of an outlier: `outlier_m` in a uniformly random direction.
    #[cold]
    pub fn outlier_offset(env: &SensorEnv, rng: &mut Xoshiro256PlusPlus, zig: &Ziggurat) -> Vec3 {
        let (a, b) = zig.pair(rng);
        let (c, _) = zig.pair(rng);
        Vec3::new(a, b, c).try_normalize().unwrap_or(Vec3::Z) * env.outlier_m
    }

    /// Sends frame number `frame`, sampled at `step`, through the radio into the queue: lost
    /// with the radio's chance, otherwise due at `step + latency + U(0, jitter) + radio
    /// latency` (rounded up to a step), never before the frame before it. With `external`
    /// (the stream goes to an outside ground station, whose own radio carries it on) there is
    /// no pose radio: nothing is lost and only the mocap's latency and jitter apply.
    #[inline]
    pub fn send(
        &mut self,
        env: &SensorEnv,
        rng: &mut Xoshiro256PlusPlus,
        step: u64,
        frame: u32,
        pose: MocapPose,
        external: bool,
    ) {
        if !external && env.radio.lost(rng) {
            return;
        }
        let jitter = if env.jitter_steps <= 0.0 {
            0.0
        } else if external {
            // A motion-capture system processes a frame as a whole: its jitter is the same
            // for every body, drawn from the frame number and the seed (no shared state), so
            // each frame goes out in one packet.
            (frame_hash(env.seed, frame) >> 40) as f32 * (1.0 / 16_777_216.0) * env.jitter_steps
        } else {
            (rng.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0) * env.jitter_steps
        };
        let latency = if external {
            env.mocap_latency_steps
        } else {
            env.latency_steps
        };
        self.queue
            .push(step + ceil_steps(latency + jitter), (pose, frame));
    }

    /// The oldest frame due at or before `step`, removed, with its frame number.
    #[inline]
    pub fn pop_due(&mut self, step: u64) -> Option<(MocapPose, u32)> {
        self.queue.pop_due(step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constants::*;
    use rand_core::SeedableRng;

    #[test]
    fn default_noise_constants_follow_from_density_and_bandwidth() {
        let g = GYRO_NOISE_DENSITY_RAD_S_RTHZ * GYRO_BANDWIDTH_HZ.sqrt();
        assert!((g / GYRO_NOISE_RAD_S - 1.0).abs() < 0.005, "{g}");
        let a = ACCEL_NOISE_DENSITY_M_S2_RTHZ * ACCEL_BANDWIDTH_HZ.sqrt();
        assert!((a / ACCEL_NOISE_M_S2 - 1.0).abs() < 0.005, "{a}");
        let w = hover_rotor_speed_rad_s();
        assert!((2000.0..2200.0).contains(&w), "{w}");
    }

    #[test]
    fn the_rotor_phase_follows_the_exact_rotation_through_speed_changes() {
        let c = WorldConfig {
            imu: crate::ImuConfig {
                vibration_m_s2: 1.0,
                ..crate::ImuConfig::ideal()
            },
            ..WorldConfig::ideal()
        };
        let env = SensorEnv::new(&c);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut imu = ImuState::new(&c, &mut rng);
        let mut phase = f64::from(imu.phase_im[0].atan2(imu.phase_re[0]));
        // Ramp from 0 through hover speed and back, the way a motor lag moves.
        let mut s = 0.0f32;
        for k in 0..20_000 {
            let target = if k < 10_000 { 50_000.0 } else { 20_000.0 };
            s = target + (s - target) * 0.935;
            let _ = imu.vibration(&env, &[s; 4]);
            phase += f64::from(rotor_speed_rad_s(s)) * f64::from(env.tick_s);
        }
        let got = f64::from(imu.phase_im[0].atan2(imu.phase_re[0]));
        let err = (got - phase).rem_euclid(core::f64::consts::TAU);
        let err = err.min(core::f64::consts::TAU - err);
        assert!(err < 1e-2, "phase error {err} rad after 40 s");
    }
}
