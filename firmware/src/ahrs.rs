//! Mahony AHRS at 500 Hz: integrates the low-passed gyro, corrected by the accelerometer's
//! gravity direction and by the mocap orientation, with an integral term that learns the gyro
//! bias.
//!
//! On a multirotor the accelerometer mostly measures thrust, not gravity, so its correction is
//! used only while the specific force is close to `g` in magnitude, with a small gain; the
//! mocap orientation is the main reference (it also removes yaw drift). When poses stop, the
//! gyro and the gated accelerometer keep roll and pitch usable for a failsafe descent.

use crate::GRAVITY_M_S2;
use crate::math::{Quat, Vec3};

/// Past estimates kept for latency compensation (at 500 Hz: 30 ms).
pub const HISTORY_LEN: usize = 16;

/// Updates without a mocap orientation after which the accelerometer correction is used.
pub const ACCEL_AFTER_UPDATES: u16 = 10;

/// Mahony filter state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ahrs {
    /// Attitude estimate: body → mocap (inertial) frame.
    pub world_from_body: Quat,
    /// Ring of the latest estimates, newest at `history_head`.
    history: [Quat; HISTORY_LEN],
    history_head: usize,
    /// Updates since the last mocap orientation (saturating).
    updates_since_mocap: u16,
    /// Integral correction (minus the gyro bias estimate) [rad/s].
    pub bias_correction_rad_s: Vec3,
    /// `true` once a mocap orientation or an accelerometer sample has set the attitude.
    pub initialised: bool,
}

impl Default for Ahrs {
    fn default() -> Self {
        Self {
            world_from_body: Quat::IDENTITY,
            history: [Quat::IDENTITY; HISTORY_LEN],
            history_head: 0,
            updates_since_mocap: u16::MAX,
            bias_correction_rad_s: Vec3::ZERO,
            initialised: false,
        }
    }
}

/// Gains of one update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AhrsGains {
    /// Proportional gain on the accelerometer error [1/s].
    pub kp_acc: f32,
    /// Proportional gain on the mocap orientation error [1/s].
    pub kp_mocap: f32,
    /// Integral gain on the gain-weighted error [1/s] (so the bias is learnt whatever the mix).
    pub ki: f32,
    /// Age of a mocap orientation when it arrives, in updates (0: compare with the current
    /// estimate, as the paper). With `n > 0` the measurement is compared with the estimate of
    /// `n` updates ago, so that a delayed pose does not drag the estimate back during fast
    /// rotations; the correction is then applied to the current estimate.
    pub mocap_delay_updates: usize,
}

/// Largest integral correction (gyro bias) the filter may learn [rad/s].
const BIAS_LIMIT_RAD_S: f32 = 0.2;

impl Ahrs {
    /// A filter already initialised at `world_from_body`.
    pub fn new_at(world_from_body: Quat) -> Self {
        let q = world_from_body.normalize_or_identity();
        Self {
            world_from_body: q,
            history: [q; HISTORY_LEN],
            initialised: true,
            ..Self::default()
        }
    }

    /// One update with the filtered gyro `gyro_rad_s` [rad/s], the specific force `accel_m_s2`
    /// [m/s²] and, when one arrived, the measured `world_from_body` from mocap; `dt_s` [s].
    pub fn update(
        &mut self,
        gyro_rad_s: Vec3,
        accel_m_s2: Vec3,
        mocap: Option<Quat>,
        gains: &AhrsGains,
        dt_s: f32,
    ) {
        let mocap = mocap.and_then(|q| {
            if q.is_finite() && q.norm_squared() > 1e-6 {
                Some(q.renormalize())
            } else {
                None
            }
        });
        self.updates_since_mocap = if mocap.is_some() {
            0
        } else {
            self.updates_since_mocap.saturating_add(1)
        };
        if !self.initialised {
            if let Some(q) = mocap {
                self.world_from_body = q;
                self.history = [q; HISTORY_LEN];
                self.initialised = true;
            } else if let Some(up) = accel_m_s2.try_normalize() {
                // Level from the accelerometer, yaw zero: turn body `up` onto world z.
                // q = [1 + up·e3, up × e3] rotates `up` onto e3.
                self.world_from_body = Quat::new(1.0 + up.z, up.y, -up.x, 0.0)
                    .try_normalize()
                    .unwrap_or(Quat::IDENTITY);
                self.initialised = true;
            }
        }
        // A non-finite gyro makes a non-finite step, which resets to the identity below.
        let gyro = gyro_rad_s;
        let mut error = Vec3::ZERO;
        // Gate on |a| within 10 % of g, compared squared (no square root outside the gate).
        let a2 = accel_m_s2.norm_squared();
        let (lo, hi) = (
            0.81 * GRAVITY_M_S2 * GRAVITY_M_S2,
            1.21 * GRAVITY_M_S2 * GRAVITY_M_S2,
        );
        // While mocap orientations arrive they dominate the accelerometer (which on a multirotor
        // mostly reads the thrust direction): its correction is used only once poses are late.
        let mocap_stale = self.updates_since_mocap > ACCEL_AFTER_UPDATES;
        if mocap_stale && a2 > lo && a2 < hi {
            let up_measured = accel_m_s2 / libm::sqrtf(a2);
            // World z in the body frame: the third row of the rotation matrix.
            let Quat { w, x, y, z } = self.world_from_body;
            let up_predicted = Vec3::new(
                2.0 * (x * z - w * y),
                2.0 * (y * z + w * x),
                1.0 - 2.0 * (x * x + y * y),
            );
            let e = up_measured.cross(up_predicted);
            error += e * gains.kp_acc;
        }
        if let Some(q_meas) = mocap {
            // Body-frame rotation from the estimate (as it was when the pose was taken) to the
            // measurement, as a rotation vector.
            let delay = gains.mocap_delay_updates.min(HISTORY_LEN - 1);
            let then = if delay == 0 {
                self.world_from_body
            } else {
                // `history[head]` is the estimate of the previous update, `delay − 1` updates
                // younger than the pose's sample time.
                self.history[(self.history_head + HISTORY_LEN + 1 - delay) % HISTORY_LEN]
            };
            let d = (then.conjugate() * q_meas).canonical();
            let e = d.vector() * 2.0;
            error += e * gains.kp_mocap;
        }
        self.bias_correction_rad_s = (self.bias_correction_rad_s + error * (gains.ki * dt_s))
            .clamp_abs(Vec3::splat(BIAS_LIMIT_RAD_S));
        let omega = gyro + self.bias_correction_rad_s + error;
        let q = self.world_from_body.integrate_body_rate(omega, dt_s);
        self.world_from_body = if q.is_finite() { q } else { Quat::IDENTITY };
        self.history_head = (self.history_head + 1) % HISTORY_LEN;
        self.history[self.history_head] = self.world_from_body;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAINS: AhrsGains = AhrsGains {
        kp_acc: 0.2,
        kp_mocap: 8.0,
        ki: 1.0,
        mocap_delay_updates: 0,
    };

    #[test]
    fn initialises_level_from_a_tilted_accelerometer() {
        let truth = Quat::from_euler_zyx(0.2, -0.1, 0.0);
        let accel = truth.inverse_rotate(Vec3::Z * GRAVITY_M_S2);
        let mut a = Ahrs::default();
        a.update(Vec3::ZERO, accel, None, &GAINS, 0.002);
        let (r, p, _) = a.world_from_body.to_euler_zyx();
        assert!((r - 0.2).abs() < 1e-3 && (p + 0.1).abs() < 1e-3, "{r} {p}");
    }

    #[test]
    fn converges_to_mocap_and_learns_gyro_bias() {
        let truth = Quat::from_euler_zyx(0.1, 0.05, 1.0);
        let bias = Vec3::new(0.02, -0.015, 0.01);
        let mut a = Ahrs {
            initialised: true,
            ..Ahrs::default()
        };
        for _ in 0..15_000 {
            a.update(
                bias,
                truth.inverse_rotate(Vec3::Z * GRAVITY_M_S2),
                Some(truth),
                &GAINS,
                0.002,
            );
        }
        assert!(a.world_from_body.angle_to(truth) < 1e-3);
        assert!(
            (a.bias_correction_rad_s + bias).norm() < 2e-3,
            "{:?}",
            a.bias_correction_rad_s
        );
    }

    #[test]
    fn delay_compensation_keeps_the_estimate_during_a_fast_turn() {
        // Spin at 10 rad/s about x; poses arrive 4 updates (8 ms) late.
        let rate = Vec3::new(10.0, 0.0, 0.0);
        let run = |delay: usize| {
            let gains = AhrsGains {
                mocap_delay_updates: delay,
                ..GAINS
            };
            let mut a = Ahrs::default();
            let mut truth = Quat::IDENTITY;
            let mut past = [Quat::IDENTITY; 5];
            let mut worst = 0.0f32;
            for k in 0..100 {
                truth = truth.integrate_body_rate(rate, 0.002);
                past.rotate_right(1);
                past[0] = truth;
                let pose = if k % 2 == 0 { Some(past[4]) } else { None };
                a.update(rate, Vec3::ZERO, pose, &gains, 0.002);
                worst = worst.max(a.world_from_body.angle_to(truth));
            }
            worst
        };
        let (plain, compensated) = (run(0), run(4));
        assert!(compensated < 0.2 * plain, "{compensated} vs {plain}");
        assert!(compensated < 2e-3);
    }

    #[test]
    fn garbage_inputs_keep_a_unit_quaternion() {
        let mut a = Ahrs::default();
        for v in [f32::NAN, f32::INFINITY, 1e30, -1e30] {
            a.update(
                Vec3::splat(v),
                Vec3::splat(v),
                Some(Quat::new(v, v, 0.0, 0.0)),
                &GAINS,
                0.002,
            );
            assert!(a.world_from_body.is_finite());
            assert!((a.world_from_body.norm_squared() - 1.0).abs() < 1e-4);
        }
    }
}
