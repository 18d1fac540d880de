//! Landing and collision detection from the force estimate (paper eq. 28–31).
//!
//! - Landing: `‖f̂_e‖ > F_land` and `f̂_e,z > 0` (the drone rests on something that pushes up).
//! - Collision: a fast low-pass on the raw `f_e`, `ḟ_c,L = K_C,L (f_e − f_c,L)`, then a discrete
//!   high-pass `f_c,H[k+1] = a (f_c,H[k] + f_c,L[k] − f_c,L[k−1])`; `‖f_c,H‖ > F_coll` raises a
//!   collision with direction `c_d = f_c,H / ‖f_c,H‖`.
//!
//! **Decision on the high-pass coefficient.** The paper prints `a = dt / (dt + t_H)`; the
//! textbook first-order high-pass is `a = t_H / (t_H + dt)`. With the paper's form and any
//! `t_H ≫ dt`, `a ≈ dt/t_H` is tiny and the filter is a scaled differentiator that a gentle push
//! (0.05 N over 0.3 s) cannot lift above 0.015 N, so the paper's own detections imply either a
//! very short `t_H` or the textbook form. Both forms are one family (`t_H' = dt²/t_H` maps one to
//! the other); the default is the textbook form with `t_H = 0.5 s`, selectable by
//! `sm.collHpfMode`, and the collision scenario measures it.

use crate::math::Vec3;

/// `true` when the force estimate says the drone is supported from below.
#[inline]
pub fn landing_detected(f_hat_n: Vec3, threshold_n: f32) -> bool {
    f_hat_n.z > 0.0 && f_hat_n.norm() > threshold_n
}

/// The collision band-pass filter and threshold.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CollisionDetector {
    /// Low-passed raw external force `f_c,L` [N].
    pub low: Vec3,
    /// Previous `f_c,L` [N].
    low_prev: Vec3,
    /// High-passed `f_c,H` [N].
    pub high: Vec3,
    primed: bool,
}

/// Coefficients of the collision filters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollisionGains {
    /// Low-pass gain `K_C,L` [1/s].
    pub lpf_gain: f32,
    /// High-pass time constant `t_H` [s].
    pub hpf_time_s: f32,
    /// `true` for the textbook `a = t_H / (t_H + dt)`, `false` for the paper's `dt / (dt + t_H)`.
    pub textbook_hpf: bool,
}

impl CollisionDetector {
    /// Clears the filters; the next sample primes them (no step from zero).
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Feeds one raw force `f_e` [N] at period `dt_s` [s]; returns `f_c,H` [N].
    pub fn update(&mut self, f_e_n: Vec3, gains: &CollisionGains, dt_s: f32) -> Vec3 {
        if !f_e_n.is_finite() {
            return self.high;
        }
        if !self.primed {
            self.low = f_e_n;
            self.low_prev = f_e_n;
            self.high = Vec3::ZERO;
            self.primed = true;
            return self.high;
        }
        let a = if gains.textbook_hpf {
            gains.hpf_time_s / (gains.hpf_time_s + dt_s)
        } else {
            dt_s / (dt_s + gains.hpf_time_s)
        };
        self.low_prev = self.low;
        // `1 − e^{−K dt}` by its (1,1) Padé approximant (within 0.3 % for K dt ≤ 0.2).
        let x = (gains.lpf_gain * dt_s).max(0.0);
        self.low += (f_e_n - self.low) * (x / (1.0 + 0.5 * x));
        self.high = (self.high + self.low - self.low_prev) * a;
        self.high
    }

    /// The collision direction when `‖f_c,H‖` exceeds `threshold_n` [N].
    pub fn detect(&self, threshold_n: f32) -> Option<Vec3> {
        if self.high.norm() > threshold_n {
            self.high.try_normalize()
        } else {
            None
        }
    }
}

impl CollisionDetector {
    /// Beyond the paper: [`CollisionDetector::detect`] after discounting, along each unit axis
    /// of `margins`, up to its margin [N] of the band-passed force (see [`discount`]): along the
    /// thrust axis the part a thrust change can fake when the motors lag more or less than the
    /// observers' model; along world z, the downwash of a drone passing above. Across them, and
    /// beyond the margins along them, the force counts in full.
    pub fn detect_with_margins(&self, threshold_n: f32, margins: &[(Vec3, f32)]) -> Option<Vec3> {
        let mut f = self.high;
        for &(axis, margin_n) in margins {
            f = discount(f, axis, margin_n);
        }
        if f.norm() > threshold_n {
            f.try_normalize()
        } else {
            None
        }
    }
}

/// `force_n` [N] with up to `margin_n` [N] of its component along the unit `axis` removed
/// (unchanged for a non-positive margin or a non-finite axis).
pub fn discount(force_n: Vec3, axis: Vec3, margin_n: f32) -> Vec3 {
    if margin_n.is_nan() || margin_n <= 0.0 || !axis.is_finite() {
        return force_n;
    }
    let along = force_n.dot(axis);
    let kept = if along > 0.0 {
        (along - margin_n).max(0.0)
    } else {
        (along + margin_n).min(0.0)
    };
    force_n - axis * (along - kept)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXTBOOK: CollisionGains = CollisionGains {
        lpf_gain: 20.0,
        hpf_time_s: 0.5,
        textbook_hpf: true,
    };

    fn push_response(gains: &CollisionGains, bias: Vec3) -> (f32, Option<Vec3>) {
        let mut d = CollisionDetector::default();
        let mut peak = 0.0f32;
        let mut dir = None;
        for k in 0..300 {
            let t = k as f32 * 0.01;
            // A gentle 0.05 N half-sine push along −y lasting 0.3 s, starting at 1 s.
            let push = if (1.0..1.3).contains(&t) {
                0.05 * libm::sinf((t - 1.0) / 0.3 * core::f32::consts::PI)
            } else {
                0.0
            };
            d.update(bias + Vec3::new(0.0, -push, 0.0), gains, 0.01);
            peak = peak.max(d.high.norm());
            dir = dir.or(d.detect(0.015));
        }
        (peak, dir)
    }

    #[test]
    fn the_lag_margin_discounts_only_the_thrust_axis() {
        let d = CollisionDetector {
            high: Vec3::new(0.0, 0.0, 0.03),
            ..CollisionDetector::default()
        };
        assert!(d.detect(0.015).is_some());
        assert!(d.detect_with_margins(0.015, &[(Vec3::Z, 0.02)]).is_none());
        assert!(d.detect_with_margins(0.015, &[(Vec3::Z, 0.01)]).is_some());
        let side = CollisionDetector {
            high: Vec3::new(0.02, 0.0, 0.0),
            ..CollisionDetector::default()
        };
        assert!(
            side.detect_with_margins(0.015, &[(Vec3::Z, 0.05)])
                .is_some()
        );
    }

    #[test]
    fn gentle_push_is_detected_with_its_direction() {
        let (peak, dir) = push_response(&TEXTBOOK, Vec3::new(0.0, 0.0, -0.04));
        assert!(peak > 0.015, "{peak}");
        let dir = dir.expect("detected");
        assert!(dir.y < -0.99, "{dir:?}");
    }

    #[test]
    fn constant_force_is_not_a_collision() {
        let mut d = CollisionDetector::default();
        for _ in 0..1000 {
            d.update(Vec3::new(0.01, 0.02, -0.05), &TEXTBOOK, 0.01);
            assert!(d.detect(0.015).is_none());
        }
    }

    #[test]
    fn papers_literal_coefficient_with_long_time_constant_misses_gentle_pushes() {
        let paper = CollisionGains {
            textbook_hpf: false,
            ..TEXTBOOK
        };
        let (peak, dir) = push_response(&paper, Vec3::ZERO);
        assert!(dir.is_none() && peak < 0.015, "{peak}");
    }

    #[test]
    fn landing_needs_an_upward_force_over_the_threshold() {
        assert!(landing_detected(Vec3::new(0.0, 0.0, 0.2), 0.11));
        assert!(!landing_detected(Vec3::new(0.0, 0.0, -0.2), 0.11));
        assert!(!landing_detected(Vec3::new(0.05, 0.0, 0.05), 0.11));
        assert!(!landing_detected(Vec3::splat(f32::NAN), 0.11));
    }
}
