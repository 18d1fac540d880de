//! Quaternion PD attitude control (paper eq. 5–12) with a second-order pre-filter on the
//! desired attitude and an angular-acceleration torque disturbance observer.
//!
//! - Pre-filter: `q̃_f = q_di⁻¹ ⊗ q_df`, `q̇_df = ½ q_df ⊗ [0, ω_df]`, and either the literal
//!   reading `ω̇_df = α (−2 η̃_f ε̃_f − ω_df)` (linearised `θ̈ = −αθ − αθ̇`, poles ≈ −1 and −35
//!   rad/s for α = 36) or the critically damped reading `ω̇_df = −α² 2η̃_f ε̃_f − 2α ω_df`.
//! - Control law: `q̃ = q_df⁻¹ ⊗ q_bi = [η̃, ε̃]`,
//!   `τ = J (−K_d (ω − ω_df) − 2 η̃ K_p ε̃ + c_ff ω̇_df) − d̂`. The factor `η̃` turns the short way.
//! - Disturbance observer: `d = J ω̇ − (J ω) × ω − τ`, `d̂̇ = K_DO (d − d̂)`. Written without
//!   differentiating the gyro: with `z = d̂ − K_DO J ω`, `ż = K_DO (−(Jω) × ω − τ − d̂)`, which is
//!   the same filter (it is what "ω̇ from differentiated gyro" low-passed by `K_DO` computes) but
//!   does not amplify gyro noise by `1/dt` first.

use crate::math::{Quat, Vec3};

/// Gains and model of one attitude update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeGains {
    /// Inertia diagonal `[Jx, Jy, Jz]` [kg·m²].
    pub inertia: Vec3,
    /// `K_p` diagonal [1/s²].
    pub kp: Vec3,
    /// `K_d` diagonal [1/s].
    pub kd: Vec3,
    /// Pre-filter α [1/s].
    pub alpha: f32,
    /// `true` for the critically damped pre-filter reading.
    pub critically_damped: bool,
    /// Observer gain `K_DO,a` [1/s].
    pub do_gain: f32,
    /// Largest `|d̂|` component used [N·m].
    pub do_limit_nm: f32,
    /// Feed-forward weight of the pre-filter's angular acceleration.
    pub ff_accel: f32,
}

/// Attitude controller state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeController {
    /// Pre-filtered desired attitude `q_df`.
    pub q_df: Quat,
    /// Pre-filter rate `ω_df` [rad/s].
    pub omega_df: Vec3,
    /// Pre-filter angular acceleration `ω̇_df` [rad/s²].
    pub omega_dot_df: Vec3,
    /// Observer internal state `z` [N·m].
    z: Vec3,
    /// Disturbance estimate `d̂` [N·m].
    pub d_hat: Vec3,
}

impl Default for AttitudeController {
    fn default() -> Self {
        Self {
            q_df: Quat::IDENTITY,
            omega_df: Vec3::ZERO,
            omega_dot_df: Vec3::ZERO,
            z: Vec3::ZERO,
            d_hat: Vec3::ZERO,
        }
    }
}

/// `2 η ε` of a unit quaternion: the small-angle rotation vector, turning the short way.
#[inline]
pub fn error_vector(q: Quat) -> Vec3 {
    q.vector() * (2.0 * q.w)
}

impl AttitudeController {
    /// Restarts the pre-filter at `q_bi` and clears the observer (used at motor start).
    pub fn reset(&mut self, q_bi: Quat, omega_rad_s: Vec3, gains: &AttitudeGains) {
        *self = Self {
            q_df: q_bi,
            ..Self::default()
        };
        self.z = -(gains.inertia.mul_elem(omega_rad_s.finite_or_zero()) * gains.do_gain);
    }

    /// One 500 Hz update: desired attitude `q_di`, estimate `q_bi`, filtered body rate
    /// `omega_rad_s` [rad/s]; returns the commanded torque [N·m] (before allocation).
    pub fn update(
        &mut self,
        q_di: Quat,
        q_bi: Quat,
        omega_rad_s: Vec3,
        gains: &AttitudeGains,
        dt_s: f32,
    ) -> Vec3 {
        // The firmware hands in unit quaternions (the AHRS and `desired_attitude` keep them
        // unit) and a sanitised gyro; garbage here still cannot escape: a non-finite torque is
        // zeroed below and the pre-filter state is re-seeded when it stops being finite.
        let omega = omega_rad_s;
        // Pre-filter.
        let e_f = error_vector(q_di.conjugate() * self.q_df);
        self.omega_dot_df = if gains.critically_damped {
            -(e_f * (gains.alpha * gains.alpha)) - self.omega_df * (2.0 * gains.alpha)
        } else {
            (-e_f - self.omega_df) * gains.alpha
        };
        self.omega_df = (self.omega_df + self.omega_dot_df * dt_s).clamp_abs(Vec3::splat(50.0));
        self.q_df = self.q_df.integrate_body_rate(self.omega_df, dt_s);
        // PD on the error to the filtered attitude.
        let e = error_vector(self.q_df.conjugate() * q_bi);
        let ang_acc = -(omega - self.omega_df).mul_elem(gains.kd) - e.mul_elem(gains.kp)
            + self.omega_dot_df * gains.ff_accel;
        let tau = gains.inertia.mul_elem(ang_acc) - self.d_hat;
        if !self.q_df.is_finite() || !self.omega_df.is_finite() {
            self.q_df = q_bi.normalize_or_identity();
            self.omega_df = Vec3::ZERO;
        }
        tau.finite_or_zero()
    }

    /// Feeds the observer with the torque the motors were actually asked for (after
    /// allocation and saturation) `applied_torque_nm` [N·m] and the body rate [rad/s].
    pub fn observe(
        &mut self,
        applied_torque_nm: Vec3,
        omega_rad_s: Vec3,
        gains: &AttitudeGains,
        dt_s: f32,
    ) {
        let omega = omega_rad_s;
        let j_omega = gains.inertia.mul_elem(omega);
        let k = gains.do_gain;
        let d_hat = self.z + j_omega * k;
        self.z += (-(j_omega.cross(omega)) - applied_torque_nm - d_hat) * (k * dt_s);
        if self.z.is_finite() {
            self.d_hat = (self.z + j_omega * k).clamp_abs(Vec3::splat(gains.do_limit_nm));
        } else {
            self.z = Vec3::ZERO;
            self.d_hat = Vec3::ZERO;
        }
    }
}

/// Beyond the paper: a first-order lead `(1 + τ_l s)/(1 + τ_f s)` on the roll and pitch torque
/// command, which cancels most of the motors' lag `1/(1 + τ s)` for any `τ` near `τ_l` and keeps
/// its high-frequency gain at `τ_l/τ_f`.
///
/// Written as `y = g x + (1 − g) u` with `g = τ_l/τ_f` and `u` the input low-passed by `τ_f`
/// (zero-order hold, exact). Yaw passes unchanged.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TorqueLead {
    /// Low-passed roll/pitch torque `u` [N·m].
    low: Vec3,
    /// `(dt_s, filter_s)` the factors below were computed for (both 0: none yet).
    cached_for: (f32, f32),
    /// `1 − exp(−dt/τ_f)` for `cached_for` (one `expf` per change of the inputs instead of
    /// per tick; the same value bit for bit).
    cached_a: f32,
}

impl TorqueLead {
    /// Restarts at `torque_nm` [N·m] (steady state: output = input).
    pub fn reset(&mut self, torque_nm: Vec3) {
        self.low = torque_nm.finite_or_zero();
    }

    /// One update with lead `lead_s` [s] and filter `filter_s` [s] at `dt_s` [s]; `lead_s` = 0
    /// passes `torque_nm` [N·m] through.
    pub fn update(&mut self, torque_nm: Vec3, lead_s: f32, filter_s: f32, dt_s: f32) -> Vec3 {
        if lead_s <= 0.0 || filter_s <= 0.0 {
            self.low = torque_nm;
            return torque_nm;
        }
        if self.cached_for != (dt_s, filter_s) {
            self.cached_for = (dt_s, filter_s);
            self.cached_a = 1.0 - libm::expf(-dt_s / filter_s);
        }
        let a = self.cached_a;
        self.low += (torque_nm - self.low) * a;
        if !self.low.is_finite() {
            self.low = Vec3::ZERO;
        }
        let g = lead_s / filter_s;
        let y = torque_nm * g + self.low * (1.0 - g);
        Vec3::new(y.x, y.y, torque_nm.z).finite_or_zero()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::tests_support::unit_quaternions;

    #[test]
    fn torque_lead_cancels_a_matching_motor_lag() {
        // A step through the lead, then a first-order motor lag of τ = τ_l: the output follows
        // the lead's own filter (τ_f) instead of the slow motor.
        let (tau_l, tau_f, dt) = (0.05f32, 0.01f32, 0.002f32);
        let mut lead = TorqueLead::default();
        let (mut with, mut without) = (0.0f32, 0.0f32);
        let keep = libm::expf(-dt / tau_l);
        for _ in 0..25 {
            let y = lead.update(Vec3::new(1.0, 1.0, 1.0), tau_l, tau_f, dt);
            assert_eq!(y.z, 1.0, "yaw passes unchanged");
            with = y.x + (with - y.x) * keep;
            without = 1.0 + (without - 1.0) * keep;
        }
        // After 50 ms: the bare motor is at 63 %, the compensated one above 95 %.
        assert!(without < 0.65 && with > 0.95, "{without} {with}");
        // Off: a pass-through.
        let mut off = TorqueLead::default();
        assert_eq!(
            off.update(Vec3::splat(2.0), 0.0, tau_f, dt),
            Vec3::splat(2.0)
        );
    }

    fn gains(critically_damped: bool) -> AttitudeGains {
        AttitudeGains {
            inertia: Vec3::new(1.395e-5, 1.436e-5, 2.173e-5),
            kp: Vec3::splat(64.0),
            kd: Vec3::new(5.0, 5.0, 10.0),
            alpha: 36.0,
            critically_damped,
            do_gain: 6.0,
            do_limit_nm: 0.002,
            ff_accel: 0.0,
        }
    }

    /// Rigid body `J ω̇ = (Jω) × ω + τ + d` integrated at 2 kHz with the controller at 500 Hz.
    fn fly(
        start: Quat,
        goal: Quat,
        g: &AttitudeGains,
        disturbance: Vec3,
        secs: f32,
    ) -> (Quat, AttitudeController) {
        let mut c = AttitudeController::default();
        let (mut q, mut w) = (start, Vec3::ZERO);
        c.reset(q, w, g);
        let mut tau = Vec3::ZERO;
        for i in 0..(secs * 2000.0) as usize {
            if i % 4 == 0 {
                tau = c.update(goal, q, w, g, 0.002);
                c.observe(tau, w, g, 0.002);
            }
            let j = g.inertia;
            let wdot = Vec3::new(
                ((j.mul_elem(w)).cross(w).x + tau.x + disturbance.x) / j.x,
                ((j.mul_elem(w)).cross(w).y + tau.y + disturbance.y) / j.y,
                ((j.mul_elem(w)).cross(w).z + tau.z + disturbance.z) / j.z,
            );
            w += wdot * 0.0005;
            q = q.integrate_body_rate(w, 0.0005);
        }
        (q, c)
    }

    #[test]
    fn error_vector_turns_the_short_way() {
        let q = Quat::from_axis_angle(Vec3::X, 0.3);
        assert!(
            error_vector(q).x > 0.0 && error_vector(-q).x > 0.0,
            "q and −q give the same error"
        );
    }

    #[test]
    fn converges_from_many_start_attitudes_including_the_antipode() {
        let starts = unit_quaternions();
        for &critically_damped in &[false, true] {
            let g = gains(critically_damped);
            for (i, &start) in starts.iter().enumerate() {
                for &goal in starts.iter().step_by(3) {
                    // The literal reading's slow pole (≈ −1 rad/s) needs longer from near-half turns.
                    let secs = if critically_damped { 4.0 } else { 12.0 };
                    let (q, _) = fly(start, goal, &g, Vec3::ZERO, secs);
                    assert!(
                        q.angle_to(goal) < 0.02,
                        "start {i} cd {critically_damped}: {}",
                        q.angle_to(goal)
                    );
                }
                // The antipode of the goal is the same attitude: no motion needed.
                let (q, _) = fly(-start, start, &g, Vec3::ZERO, 1.0);
                assert!(q.angle_to(start) < 1e-3);
            }
        }
    }

    #[test]
    fn observer_learns_a_constant_torque_disturbance() {
        let g = gains(true);
        let d = Vec3::new(2e-5, -1e-5, 5e-6);
        let (q, c) = fly(Quat::IDENTITY, Quat::IDENTITY, &g, d, 4.0);
        assert!((c.d_hat - d).norm() < 2e-6, "d̂ {:?}", c.d_hat);
        assert!(
            q.angle_to(Quat::IDENTITY) < 5e-3,
            "held level under the disturbance"
        );
    }

    #[test]
    fn garbage_stays_finite() {
        let g = gains(false);
        let mut c = AttitudeController::default();
        for v in [f32::NAN, f32::INFINITY, -1e30] {
            let t = c.update(
                Quat::new(v, 0.0, v, 0.0),
                Quat::new(v, v, v, v),
                Vec3::splat(v),
                &g,
                0.002,
            );
            c.observe(Vec3::splat(v), Vec3::splat(v), &g, 0.002);
            assert!(t.is_finite() && c.d_hat.is_finite() && c.q_df.is_finite());
        }
    }
}
