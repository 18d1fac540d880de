//! The estimator: what the flight code knows about the drone's own motion, built from the
//! sensors at 500 Hz. Sanitises the IMU, power and mocap samples, low-passes the gyro, runs the
//! AHRS (corrected by any new mocap pose), keeps the last pose and its age, and averages the
//! force observer's inputs (world-frame specific force and modelled thrust) over one position
//! period.

use crate::GRAVITY_M_S2;
use crate::ahrs::{Ahrs, AhrsGains};
use crate::filters::LowPass;
use crate::math::{Quat, Vec3};
use crate::types::{PowerSample, TickInput};

/// BMI088 gyro range ±2000 °/s [rad/s].
const GYRO_RANGE_RAD_S: f32 = 34.9;
/// BMI088 accelerometer range ±24 g [m/s²].
const ACCEL_RANGE_M_S2: f32 = 24.0 * GRAVITY_M_S2;

/// The force observer's inputs averaged over one position period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MeanInputs {
    /// Mean world-frame specific force [m/s²].
    pub specific_force_world_m_s2: Vec3,
    /// Mean world-frame modelled thrust [N].
    pub thrust_world_n: Vec3,
}

/// Sensor state of one drone.
#[derive(Clone, Debug)]
pub(crate) struct Estimator {
    gyro_lpf: LowPass,
    /// The attitude estimate.
    pub ahrs: Ahrs,
    /// Low-passed body rate [rad/s].
    pub gyro_filtered: Vec3,
    /// Last accepted mocap position [m] (mocap frame).
    pub pose_position_m: Vec3,
    /// Ticks since the last accepted pose (`u32::MAX` before the first).
    pub pose_age_ticks: u32,
    /// A pose was ever accepted.
    pub has_pose: bool,
    /// Battery voltage, lightly filtered [V].
    pub battery_v: f32,
    /// Last finite-or-not current sample, checked at 100 Hz by the supervisor [A].
    pub last_current_a: f32,
    sum_specific_force_world: Vec3,
    sum_thrust_world_n: Vec3,
    sum_count: u32,
    /// Mean world-frame specific force over the last position period [m/s²].
    pub mean_specific_force_world: Vec3,
    /// Beyond the paper (`pos.outlierGate`): a pose further than this from the last accepted one
    /// extrapolated with [`Estimator::gate_velocity_m_s`] is dropped as an outlier, as if lost
    /// [m] (0: every pose accepted).
    pub outlier_gate_m: f32,
    /// Velocity the gate extrapolates with (the position filter's rate, set at 100 Hz) [m/s].
    pub gate_velocity_m_s: Vec3,
    /// Poses dropped by the gate in a row; after [`GATE_MAX_REJECTS`] the next is accepted
    /// whatever it says (the drone really is elsewhere, or the gate lost track).
    gate_rejects: u32,
    /// Where the gate's prediction starts [m]: the last accepted pose, or the inertial
    /// predictor's position (see [`Estimator::set_gate_anchor`]).
    gate_anchor_m: Vec3,
    /// Ticks since [`Estimator::gate_anchor_m`] was set.
    gate_anchor_ticks: u32,
    /// Beyond the paper (`pos.gapInertial`): position and velocity dead-reckoned from the
    /// accelerometer between poses.
    pub inertial: InertialPredictor,
}

/// Beyond the paper (`pos.gapInertial`): a third-order complementary filter of position,
/// velocity and accelerometer bias, run at the position rate in the mocap frame. It integrates
/// the accelerometer (rotated by the AHRS, gravity removed, its learnt bias subtracted) and is
/// pulled towards each accepted pose; its error dynamics are `(s + ω)³` with `ω` the
/// bandwidth. Through a mocap dropout it goes on integrating the accelerometer alone, which
/// is what an inertial navigation filter (PX4's EKF2, the Crazyflie's Kalman filter) does
/// between position fixes. Between poses the measurement filter is fed the last pose carried
/// forward with this velocity and the accelerometer ([`InertialPredictor::carried_pose_m`]),
/// which follows the drone's real acceleration, instead of a constant-velocity extrapolation
/// with the Λ filter's lagging rate (which, mid-step, under-estimates the speed by `3a/Λ`:
/// 0.6 m/s at 5.7 m/s²).
/// The bias state absorbs the accelerometer offset, the AHRS tilt error and a mocap frame
/// tilted against gravity (all slow), so the prediction does not drift while hovering.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InertialPredictor {
    /// Predicted position [m] (mocap frame, in the time base of the pose stream).
    pub position_m: Vec3,
    /// Predicted velocity [m/s].
    pub velocity_m_s: Vec3,
    /// Learnt bias of the world-frame acceleration from the accelerometer [m/s²].
    pub accel_bias_m_s2: Vec3,
    /// The last accepted pose carried forward to now with the predicted motion [m]: what the
    /// measurement filter is fed between poses. Anchored at each pose (not the filter's own
    /// position, whose accelerometer noise would then reach the filter at every other update of
    /// a 250 Hz pose stream).
    pub carried_pose_m: Vec3,
    /// Started from a pose.
    pub initialised: bool,
}

/// Largest accelerometer bias the inertial predictor may learn, per axis [m/s²] (a 10° error
/// between the AHRS and the mocap frame against gravity is 1.7 m/s²).
const INERTIAL_BIAS_LIMIT_M_S2: f32 = 2.0;

impl InertialPredictor {
    /// One update of `dt_s` [s] with bandwidth `bandwidth_rad_s` [rad/s]: integrate the mean
    /// world-frame specific force `specific_force_world_m_s2` [m/s²] of the period, then, when a
    /// pose was accepted during it, `pose = Some((position [m], age [s]))`, correct towards it
    /// (the pose brought forward over its age with the predicted velocity). Starts at the first
    /// pose, at rest. Non-finite inputs are skipped; a non-finite state restarts it.
    pub fn update(
        &mut self,
        specific_force_world_m_s2: Vec3,
        pose: Option<(Vec3, f32)>,
        bandwidth_rad_s: f32,
        dt_s: f32,
    ) {
        if !self.initialised {
            if let Some((p, _)) = pose.filter(|(p, _)| p.is_finite()) {
                *self = Self {
                    position_m: p,
                    carried_pose_m: p,
                    initialised: true,
                    ..Self::default()
                };
            }
            return;
        }
        let mut a = specific_force_world_m_s2 - Vec3::Z * GRAVITY_M_S2 - self.accel_bias_m_s2;
        if !a.is_finite() {
            a = Vec3::ZERO;
        }
        let moved = self.velocity_m_s * dt_s + a * (0.5 * dt_s * dt_s);
        self.position_m += moved;
        self.carried_pose_m += moved;
        self.velocity_m_s += a * dt_s;
        if let Some((y, age_s)) = pose
            && y.is_finite()
            && age_s.is_finite()
        {
            let w = bandwidth_rad_s.max(0.0);
            let e = y + self.velocity_m_s * age_s - self.position_m;
            self.position_m += e * (3.0 * w * dt_s);
            self.velocity_m_s += e * (3.0 * w * w * dt_s);
            self.accel_bias_m_s2 = (self.accel_bias_m_s2 - e * (w * w * w * dt_s))
                .clamp_abs(Vec3::splat(INERTIAL_BIAS_LIMIT_M_S2));
            self.carried_pose_m = y + self.velocity_m_s * age_s;
        }
        if !(self.position_m.is_finite()
            && self.carried_pose_m.is_finite()
            && self.velocity_m_s.is_finite()
            && self.accel_bias_m_s2.is_finite())
        {
            *self = Self::default();
        }
    }
}

/// Consecutive poses the outlier gate may drop before it accepts one anyway.
pub(crate) const GATE_MAX_REJECTS: u32 = 4;

impl Estimator {
    /// An estimator with no pose yet, the gyro low-pass at `gyro_lpf_hz` [Hz], run every
    /// `dt_s` [s].
    pub fn new(gyro_lpf_hz: f32, dt_s: f32) -> Self {
        Self {
            gyro_lpf: LowPass::new(gyro_lpf_hz, dt_s),
            ahrs: Ahrs::default(),
            gyro_filtered: Vec3::ZERO,
            pose_position_m: Vec3::ZERO,
            pose_age_ticks: u32::MAX,
            has_pose: false,
            battery_v: PowerSample::default().battery_v,
            last_current_a: 0.0,
            sum_specific_force_world: Vec3::ZERO,
            sum_thrust_world_n: Vec3::ZERO,
            sum_count: 0,
            mean_specific_force_world: Vec3::ZERO,
            outlier_gate_m: 0.0,
            gate_velocity_m_s: Vec3::ZERO,
            gate_rejects: 0,
            gate_anchor_m: Vec3::ZERO,
            gate_anchor_ticks: 0,
            inertial: InertialPredictor::default(),
        }
    }

    /// Whether the outlier gate drops a pose at `position_m` [m] taken `dt_s` [s] per tick.
    fn gate_rejects_pose(&mut self, position_m: Vec3, dt_s: f32) -> bool {
        if self.outlier_gate_m <= 0.0 || !self.has_pose || self.pose_age_ticks > 100 {
            self.gate_rejects = 0;
            return false;
        }
        let v = self.gate_velocity_m_s.finite_or_zero();
        let predicted = self.gate_anchor_m + v * (self.gate_anchor_ticks as f32 * dt_s);
        let off = (position_m - predicted).norm();
        if off > self.outlier_gate_m && self.gate_rejects < GATE_MAX_REJECTS {
            self.gate_rejects += 1;
            true
        } else {
            self.gate_rejects = 0;
            false
        }
    }

    /// Moves the outlier gate's prediction start to `position_m` [m], now: the gate then
    /// predicts `position_m` plus [`Estimator::gate_velocity_m_s`] times the ticks since. Each
    /// accepted pose sets it back to that pose.
    pub fn set_gate_anchor(&mut self, position_m: Vec3) {
        if position_m.is_finite() {
            self.gate_anchor_m = position_m;
            self.gate_anchor_ticks = 0;
        }
    }

    /// Rebuilds the gyro low-pass at a new cut-off [Hz], keeping its output.
    pub fn set_gyro_lpf(&mut self, gyro_lpf_hz: f32, dt_s: f32) {
        let y = self.gyro_lpf.y;
        self.gyro_lpf = LowPass::new(gyro_lpf_hz, dt_s);
        self.gyro_lpf.reset(y);
    }

    /// One 500 Hz tick of sensing: sanitise, filter, accept a pose, update the AHRS and the
    /// battery voltage, and add this tick to the force observer's averages (`modelled_thrust_n`
    /// is the collective thrust of the modelled motors [N]). `position_limit_m` bounds an
    /// acceptable pose [m]; `marker_from_body` is `q_bm` (`None` when it is the identity).
    pub fn sense(
        &mut self,
        input: &TickInput,
        gains: &AhrsGains,
        marker_from_body: Option<Quat>,
        position_limit_m: f32,
        modelled_thrust_n: f32,
        dt_s: f32,
    ) {
        let gyro = input
            .imu
            .gyro_rad_s
            .finite_or_zero()
            .clamp_abs(Vec3::splat(GYRO_RANGE_RAD_S));
        let accel_ok = input.imu.accel_m_s2.is_finite();
        let accel = input
            .imu
            .accel_m_s2
            .finite_or_zero()
            .clamp_abs(Vec3::splat(ACCEL_RANGE_M_S2));
        self.gyro_filtered = self.gyro_lpf.update(gyro);

        let mut pose_q = None;
        match input.pose {
            Some(pose)
                if pose.position_m.is_finite()
                    && pose.position_m.norm_squared() < position_limit_m * position_limit_m
                    && !self.gate_rejects_pose(pose.position_m, dt_s) =>
            {
                let q = pose.mocap_from_marker;
                if q.is_finite() && q.norm_squared() > 1e-6 {
                    // The AHRS normalises it.
                    pose_q = Some(match marker_from_body {
                        None => q,
                        Some(m) => q * m,
                    });
                    self.pose_position_m = pose.position_m;
                    self.pose_age_ticks = 0;
                    self.has_pose = true;
                    self.gate_anchor_m = pose.position_m;
                    self.gate_anchor_ticks = 0;
                } else {
                    self.age_one_tick();
                }
            }
            _ => self.age_one_tick(),
        }
        self.ahrs.update(
            self.gyro_filtered,
            if accel_ok { accel } else { Vec3::ZERO },
            pose_q,
            gains,
            dt_s,
        );
        self.update_power(input.power);

        // Force-observer inputs, averaged over the position period (anti-aliasing).
        let q = self.ahrs.world_from_body;
        if accel_ok {
            self.sum_specific_force_world += q.rotate(accel);
            self.sum_thrust_world_n += q.z_axis() * modelled_thrust_n;
            self.sum_count += 1;
        }
    }

    /// No pose accepted this tick: the pose and the gate's anchor age by one tick.
    fn age_one_tick(&mut self) {
        self.pose_age_ticks = self.pose_age_ticks.saturating_add(1);
        self.gate_anchor_ticks = self.gate_anchor_ticks.saturating_add(1);
    }

    /// The battery voltage the PWM compensation uses (it sags with the current).
    fn update_power(&mut self, power: PowerSample) {
        if power.battery_v.is_finite() && (1.0..6.0).contains(&power.battery_v) {
            self.battery_v += (power.battery_v - self.battery_v) * 0.3;
        }
        self.last_current_a = power.current_a;
    }

    /// Ends the averaging period: the means since the last call (`None` when no tick had a
    /// usable accelerometer sample), and starts the next period.
    pub fn take_means(&mut self) -> Option<MeanInputs> {
        if self.sum_count == 0 {
            return None;
        }
        let n = self.sum_count as f32;
        let means = MeanInputs {
            specific_force_world_m_s2: self.sum_specific_force_world / n,
            thrust_world_n: self.sum_thrust_world_n / n,
        };
        self.mean_specific_force_world = means.specific_force_world_m_s2;
        self.clear_sums();
        Some(means)
    }

    /// Drops the partial averages (motors just started).
    pub fn clear_sums(&mut self) {
        self.sum_count = 0;
        self.sum_specific_force_world = Vec3::ZERO;
        self.sum_thrust_world_n = Vec3::ZERO;
    }

    /// What the position measurement filter is fed [m]: the last pose, or, with `predict`, that
    /// pose extrapolated over its age (at most `max_age_ticks` ticks of `dt_tick_s` [s]) with
    /// `velocity_m_s` [m/s], the filter's own velocity (its rate state). Through a mocap dropout the
    /// filter then follows the predicted motion instead of a stalled input, and when poses come
    /// back the innovation is the prediction error (millimetres), not the distance flown during
    /// the gap, which the lag compensation would amplify into a tilt spike.
    pub fn pose_input_m(
        &self,
        velocity_m_s: Vec3,
        predict: bool,
        max_age_ticks: u32,
        dt_tick_s: f32,
    ) -> Vec3 {
        let age = self.pose_age_ticks.min(max_age_ticks);
        if !predict || !self.has_pose || age == 0 || !velocity_m_s.is_finite() {
            return self.pose_position_m;
        }
        self.pose_position_m + velocity_m_s * (age as f32 * dt_tick_s)
    }

    /// A pose arrived within the last `timeout_ticks` ticks.
    pub fn pose_fresh(&self, timeout_ticks: u32) -> bool {
        self.has_pose && self.pose_age_ticks <= timeout_ticks
    }

    /// Estimated heading [rad].
    pub fn yaw_rad(&self) -> f32 {
        self.ahrs.world_from_body.to_euler_zyx().2
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::{ImuSample, MocapPose};

    fn gains() -> AhrsGains {
        AhrsGains {
            kp_acc: 0.4,
            kp_mocap: 2.0,
            ki: 0.0,
            mocap_delay_updates: 0,
        }
    }

    fn resting(pose: Option<MocapPose>) -> TickInput {
        TickInput {
            imu: ImuSample {
                gyro_rad_s: Vec3::ZERO,
                accel_m_s2: Vec3::Z * GRAVITY_M_S2,
            },
            power: PowerSample::default(),
            pose,
        }
    }

    #[test]
    fn a_pose_is_accepted_and_then_ages() {
        let mut e = Estimator::new(80.0, 0.002);
        assert!(!e.pose_fresh(100));
        let pose = MocapPose {
            position_m: Vec3::new(1.0, 2.0, 0.5),
            mocap_from_marker: Quat::IDENTITY,
        };
        e.sense(&resting(Some(pose)), &gains(), None, 1000.0, 0.0, 0.002);
        assert_eq!(e.pose_position_m, pose.position_m);
        assert_eq!(e.pose_age_ticks, 0);
        for _ in 0..10 {
            e.sense(&resting(None), &gains(), None, 1000.0, 0.0, 0.002);
        }
        assert_eq!(e.pose_age_ticks, 10);
        assert!(e.pose_fresh(10));
        assert!(!e.pose_fresh(9));
    }

    #[test]
    fn a_stale_pose_is_extrapolated_with_the_velocity_when_asked() {
        let mut e = Estimator::new(80.0, 0.002);
        let v = Vec3::new(1.0, 0.0, 0.0);
        assert_eq!(
            e.pose_input_m(v, true, 100, 0.002),
            Vec3::ZERO,
            "no pose yet"
        );
        let pose = MocapPose {
            position_m: Vec3::new(1.0, 0.0, 0.5),
            mocap_from_marker: Quat::IDENTITY,
        };
        e.sense(&resting(Some(pose)), &gains(), None, 1000.0, 0.0, 0.002);
        assert_eq!(
            e.pose_input_m(v, true, 100, 0.002),
            pose.position_m,
            "fresh"
        );
        for _ in 0..20 {
            e.sense(&resting(None), &gains(), None, 1000.0, 0.0, 0.002);
        }
        let p = e.pose_input_m(v, true, 100, 0.002);
        assert!((p.x - 1.04).abs() < 1e-6, "{p:?}");
        assert_eq!(
            e.pose_input_m(v, false, 100, 0.002),
            pose.position_m,
            "held"
        );
        let capped = e.pose_input_m(v, true, 10, 0.002);
        assert!((capped.x - 1.02).abs() < 1e-6, "{capped:?}");
        let bad = e.pose_input_m(Vec3::splat(f32::NAN), true, 100, 0.002);
        assert_eq!(bad, pose.position_m);
    }

    #[test]
    fn bad_samples_are_refused_without_panicking() {
        let mut e = Estimator::new(80.0, 0.002);
        let mut input = resting(Some(MocapPose {
            position_m: Vec3::new(f32::NAN, 0.0, 0.0),
            mocap_from_marker: Quat::IDENTITY,
        }));
        input.imu.gyro_rad_s = Vec3::splat(f32::INFINITY);
        input.imu.accel_m_s2 = Vec3::splat(f32::NAN);
        input.power.battery_v = f32::NAN;
        e.sense(&input, &gains(), None, 1000.0, 0.0, 0.002);
        assert!(!e.has_pose);
        assert!(e.gyro_filtered.is_finite());
        assert!(e.ahrs.world_from_body.is_finite());
        assert_eq!(e.battery_v, PowerSample::default().battery_v);
        // No usable accelerometer sample: no averages.
        assert_eq!(e.take_means(), None);
        // A far pose is refused too.
        input.pose = Some(MocapPose {
            position_m: Vec3::new(2000.0, 0.0, 0.0),
            mocap_from_marker: Quat::IDENTITY,
        });
        e.sense(&input, &gains(), None, 1000.0, 0.0, 0.002);
        assert!(!e.has_pose);
    }

    #[test]
    fn the_force_inputs_are_averaged_over_the_period() {
        let mut e = Estimator::new(80.0, 0.002);
        for thrust in [0.2, 0.4] {
            e.sense(&resting(None), &gains(), None, 1000.0, thrust, 0.002);
        }
        let m = e.take_means().expect("two samples");
        assert!((m.thrust_world_n.z - 0.3).abs() < 1e-6, "{m:?}");
        assert!((m.specific_force_world_m_s2.z - GRAVITY_M_S2).abs() < 1e-4);
        assert_eq!(e.mean_specific_force_world, m.specific_force_world_m_s2);
        assert_eq!(e.take_means(), None, "the period restarts");
    }

    /// A drone accelerating along x at the shape of a 1 m step through the Λ = 5 setpoint
    /// filter (peak 5.8 m/s²), seen by an accelerometer with a 0.3 m/s² bias along x and
    /// poses at 100 Hz, except for 0.2 s from the peak acceleration on.
    #[test]
    fn the_inertial_predictor_follows_an_accelerating_drone_through_a_pose_gap() {
        let (dt, lambda) = (0.01f32, 5.0f32);
        // The step's closed form: p = 1 − e^{−Λt}(1 + Λt + (Λt)²/2), a = Λ³ e^{−Λt}(t − Λt²/2).
        let p_at = |t: f32| {
            let x = lambda * t;
            1.0 - libm::expf(-x) * (1.0 + x + 0.5 * x * x)
        };
        let a_at = |t: f32| {
            lambda * lambda * lambda * libm::expf(-lambda * t) * (t - 0.5 * lambda * t * t)
        };
        let bias = Vec3::new(0.3, 0.0, 0.0);
        let mut f = InertialPredictor::default();
        // At rest for 3 s: the bias is learnt.
        for _ in 0..300 {
            f.update(
                Vec3::Z * GRAVITY_M_S2 + bias,
                Some((Vec3::ZERO, 0.0)),
                10.0,
                dt,
            );
        }
        assert!((f.accel_bias_m_s2 - bias).norm() < 0.01, "{f:?}");
        let (gap_from, gap_to) = (0.12f32, 0.32f32);
        let mut constant_velocity = (Vec3::ZERO, Vec3::ZERO);
        let mut worst = 0.0f32;
        for k in 1..=100 {
            let t = k as f32 * dt;
            let a = Vec3::X * a_at(t - 0.5 * dt);
            let in_gap = (gap_from..gap_to).contains(&t);
            let pose = (!in_gap).then(|| (Vec3::X * p_at(t), 0.0));
            if in_gap && constant_velocity.1 == Vec3::ZERO {
                constant_velocity = (f.carried_pose_m, f.velocity_m_s);
            }
            f.update(Vec3::Z * GRAVITY_M_S2 + bias + a, pose, 10.0, dt);
            if in_gap {
                worst = worst.max((f.carried_pose_m.x - p_at(t)).abs());
            }
        }
        assert!(worst < 0.005, "dead-reckoned error {worst} m over the gap");
        // A constant-velocity extrapolation from the gap's start falls far behind.
        let (p0, v0) = constant_velocity;
        let cv = p0.x + v0.x * (gap_to - gap_from);
        assert!(p_at(gap_to) - cv > 0.1, "{cv} against {}", p_at(gap_to));
    }

    #[test]
    fn the_inertial_predictor_starts_at_a_pose_and_survives_garbage() {
        let mut f = InertialPredictor::default();
        f.update(Vec3::Z * GRAVITY_M_S2, None, 10.0, 0.01);
        assert!(!f.initialised, "no pose yet");
        let here = Vec3::new(1.0, 2.0, 0.5);
        f.update(Vec3::splat(f32::NAN), Some((here, 0.0)), 10.0, 0.01);
        assert!(f.initialised && f.carried_pose_m == here && f.velocity_m_s == Vec3::ZERO);
        for bad in [f32::NAN, f32::INFINITY, 1e30] {
            f.update(Vec3::splat(bad), Some((Vec3::splat(bad), bad)), 10.0, 0.01);
            f.update(Vec3::splat(bad), None, 10.0, 0.01);
            assert!(f.position_m.is_finite() && f.velocity_m_s.is_finite());
            assert!(f.carried_pose_m.is_finite());
            assert!(f.accel_bias_m_s2.norm() <= 2.0 * 3f32.sqrt());
        }
    }

    #[test]
    fn the_outlier_gate_predicts_from_its_anchor() {
        let mut e = Estimator::new(80.0, 0.002);
        e.outlier_gate_m = 0.02;
        let at = |x: f32| {
            resting(Some(MocapPose {
                position_m: Vec3::new(x, 0.0, 0.5),
                mocap_from_marker: Quat::IDENTITY,
            }))
        };
        e.sense(&at(0.0), &gains(), None, 1000.0, 0.0, 0.002);
        // The inertial predictor says the drone is 0.1 m further: a pose there is accepted,
        // one at the last pose is dropped.
        e.set_gate_anchor(Vec3::new(0.1, 0.0, 0.5));
        e.sense(&at(0.0), &gains(), None, 1000.0, 0.0, 0.002);
        assert_eq!(e.pose_age_ticks, 1, "dropped as an outlier");
        e.sense(&at(0.1), &gains(), None, 1000.0, 0.0, 0.002);
        assert_eq!((e.pose_age_ticks, e.pose_position_m.x), (0, 0.1));
        // The accepted pose is the anchor again, moved on with the gate's velocity: one tick
        // at 10 m/s puts it at 0.12 m, where a pose at 0.125 m fits (and would not without
        // the velocity).
        e.gate_velocity_m_s = Vec3::new(10.0, 0.0, 0.0);
        e.sense(&resting(None), &gains(), None, 1000.0, 0.0, 0.002);
        e.sense(&at(0.125), &gains(), None, 1000.0, 0.0, 0.002);
        assert_eq!(e.pose_age_ticks, 0, "accepted");
        e.gate_velocity_m_s = Vec3::ZERO;
        e.sense(&resting(None), &gains(), None, 1000.0, 0.0, 0.002);
        e.sense(&at(0.15), &gains(), None, 1000.0, 0.0, 0.002);
        assert_eq!(e.pose_age_ticks, 2, "0.025 m off a still anchor: dropped");
    }
}
