//! Position control at 100 Hz (paper eq. 17–27): third-order setpoint and measurement
//! filters, PD(+I) force law, external-force observer, force limits, and the desired attitude
//! from the force and the heading.

use crate::GRAVITY_M_S2;
use crate::filters::ThirdOrderFilter;
use crate::math::{Quat, Vec3};

/// Gains and limits of one position update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionGains {
    /// Nominal mass [kg].
    pub mass_kg: f32,
    /// `K_p` diagonal [1/s²].
    pub kp: Vec3,
    /// `K_d` diagonal [1/s].
    pub kd: Vec3,
    /// Integral gain diagonal [1/s³] (zero: the paper's law).
    pub ki: Vec3,
    /// Clamp on each integral component [m·s].
    pub i_limit_m_s: f32,
    /// Force-observer gain `K_DO,p` diagonal [1/s].
    pub fdo: Vec3,
    /// `|f_x|, |f_y|` limit [N].
    pub f_limit_xy_n: f32,
    /// Upper `f_z` limit [N].
    pub f_limit_z_n: f32,
    /// Largest `|f̂_e|` component used for compensation [N].
    pub fe_limit_n: f32,
    /// Weight of the measurement filter's lag compensation (0 = paper, 1 = full).
    pub meas_lead: f32,
    /// Pose latency compensated by extrapolating with the filtered velocity [s].
    pub pose_latency_s: f32,
}

/// The position controller's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionController {
    /// Setpoint filter (Λ = 5 by default): `p_d, ṗ_d, p̈_d`.
    pub setpoint: ThirdOrderFilter,
    /// Measurement filter (Λ = 30 by default): `p̂_b, ṗ̂_b`.
    pub measurement: ThirdOrderFilter,
    /// External-force estimate `f̂_e` [N].
    pub f_hat: Vec3,
    /// Raw external force of the last update `f_e` [N].
    pub f_e: Vec3,
    /// Position-error integral [m·s].
    pub integral: Vec3,
    /// Commanded force after compensation and limits [N].
    pub force: Vec3,
    /// Effective mass used by the force law and the observer [kg]: the nominal mass, or its
    /// online estimate (see [`PositionController::adapt_mass`]).
    pub mass_kg: f32,
}

impl PositionController {
    /// A controller whose filters run with `setpoint_lambda` and `measurement_lambda` [rad/s]
    /// at `dt_s` [s].
    pub fn new(setpoint_lambda: f32, measurement_lambda: f32, dt_s: f32) -> Self {
        Self {
            setpoint: ThirdOrderFilter::new(setpoint_lambda, dt_s),
            measurement: ThirdOrderFilter::new(measurement_lambda, dt_s),
            f_hat: Vec3::ZERO,
            f_e: Vec3::ZERO,
            integral: Vec3::ZERO,
            force: Vec3::ZERO,
            mass_kg: 0.0,
        }
    }

    /// Restarts everything at rest at `position_m` [m] (motor start) with the nominal
    /// `mass_kg` [kg].
    pub fn reset(&mut self, position_m: Vec3, mass_kg: f32) {
        self.mass_kg = mass_kg;
        self.setpoint.reset(position_m);
        self.measurement.reset(position_m);
        self.f_hat = Vec3::ZERO;
        self.f_e = Vec3::ZERO;
        self.integral = Vec3::ZERO;
        self.force = Vec3::ZERO;
    }

    /// Updates the external-force observer from the mean world-frame specific force
    /// `specific_force_world` [m/s²] and mean world-frame thrust vector `thrust_world_n` [N]
    /// over the last period: `f_e = m R a^b − R [0, 0, T]`, `f̂̇_e = K (f_e − f̂_e)`.
    pub fn observe_force(
        &mut self,
        specific_force_world: Vec3,
        thrust_world_n: Vec3,
        gains: &PositionGains,
        dt_s: f32,
    ) {
        let f_e = specific_force_world * self.mass() - thrust_world_n;
        if !f_e.is_finite() {
            return;
        }
        self.f_e = f_e;
        // `1 − e^{−K dt}` by its (1,1) Padé approximant `x / (1 + x/2)`: within 0.2 % for
        // K dt ≤ 0.15, and no `expf` in the loop.
        let pade = |k: f32| {
            let x = (k * dt_s).max(0.0);
            x / (1.0 + 0.5 * x)
        };
        let k = Vec3::new(pade(gains.fdo.x), pade(gains.fdo.y), pade(gains.fdo.z));
        self.f_hat += (f_e - self.f_hat).mul_elem(k);
    }

    /// The position and velocity the force law uses: the measurement filter's output, plus
    /// (when `meas_lead` > 0) its lag compensated. The filter `(s + Λ)³` lags a moving input;
    /// inverting it to first order, `p ≈ p̂ + 3ṗ̂/Λ + 3p̈̂/Λ²` and `ṗ ≈ ṗ̂ + 3p̈̂/Λ`, which the
    /// filter's own states give without differencing. The pose latency is extrapolated with the
    /// velocity the same way.
    pub fn estimate(&self, gains: &PositionGains) -> (Vec3, Vec3) {
        let me = &self.measurement;
        let k = gains.meas_lead * 3.0 / me.lambda_rad_s();
        let l = gains.pose_latency_s;
        let p = me.value + me.rate * (k + l) + me.accel * (k * k / 3.0);
        let v = me.rate + me.accel * (k + l);
        (p, v)
    }

    fn mass(&self) -> f32 {
        if self.mass_kg > 0.0 {
            self.mass_kg
        } else {
            0.033
        }
    }

    /// Beyond the paper: moves the vertical force estimate into an effective-mass estimate.
    ///
    /// A mass error (or a thrust-scale error: battery, propellers) is a force along the thrust,
    /// not a fixed force in the world: the paper's observer holds it as `f̂_e` while hovering, and
    /// when the drone tilts that force swings sideways through the observer and the collision
    /// filter, which reads it as a hit. Each call transfers `δ = k f̂_e,z dt` of vertical force
    /// from `f̂_e` into the mass (`m −= δ/g`, `f̂_e,z −= δ`), which leaves the commanded force
    /// `m g − f̂_e,z` unchanged at that instant, so the transfer causes no transient. The mass
    /// stays within `[m/2, 2m]` of the nominal `gains.mass_kg`. Called only in steady flight,
    /// with `rate_per_s` [1/s].
    pub fn adapt_mass(&mut self, rate_per_s: f32, gains: &PositionGains, dt_s: f32) {
        let m = self.mass();
        let target = (m - rate_per_s * dt_s * self.f_hat.z / GRAVITY_M_S2)
            .clamp(0.5 * gains.mass_kg, 2.0 * gains.mass_kg);
        let delta_n = (m - target) * GRAVITY_M_S2;
        if target.is_finite() && delta_n.is_finite() {
            self.mass_kg = target;
            self.f_hat.z -= delta_n;
        }
    }

    /// One 100 Hz update of the force law. `setpoint_input_m` feeds the setpoint filter,
    /// `measured_m` (latest pose, held between arrivals) the measurement filter;
    /// `integrate` enables the integral term. Returns the commanded force [N] (mocap frame).
    pub fn update(
        &mut self,
        setpoint_input_m: Vec3,
        measured_m: Vec3,
        integrate: bool,
        gains: &PositionGains,
        dt_s: f32,
    ) -> Vec3 {
        if setpoint_input_m.is_finite() {
            self.setpoint.update(setpoint_input_m);
        }
        if measured_m.is_finite() {
            self.measurement.update(measured_m);
        }
        let sp = &self.setpoint;
        let (p_hat, v_hat) = self.estimate(gains);
        let e_p = p_hat - sp.value;
        let e_v = v_hat - sp.rate;
        if integrate {
            self.integral = (self.integral + e_p * dt_s).clamp_abs(Vec3::splat(gains.i_limit_m_s));
            if !self.integral.is_finite() {
                self.integral = Vec3::ZERO;
            }
        }
        let acc = sp.accel
            - gains.kd.mul_elem(e_v)
            - gains.kp.mul_elem(e_p)
            - gains.ki.mul_elem(self.integral);
        let m = self.mass();
        let f_i = acc * m + Vec3::Z * (m * GRAVITY_M_S2);
        let f = f_i - self.f_hat.clamp_abs(Vec3::splat(gains.fe_limit_n));
        let limited = Vec3::new(
            f.x.clamp(-gains.f_limit_xy_n, gains.f_limit_xy_n),
            f.y.clamp(-gains.f_limit_xy_n, gains.f_limit_xy_n),
            f.z.clamp(0.0, gains.f_limit_z_n),
        );
        self.force = if limited.is_finite() {
            limited
        } else {
            Vec3::Z * (m * GRAVITY_M_S2)
        };
        self.force
    }
}

/// Desired attitude `q_di = q_f ⊗ q_Ψ` for force `force_n` [N] and heading `yaw_rad` [rad]:
/// `q_f = normalize([‖f‖ + f_z, −f_y, f_x, 0])` turns e3 onto `f`.
pub fn desired_attitude(force_n: Vec3, yaw_rad: f32) -> Quat {
    let n = force_n.norm();
    let q_f = Quat::new(n + force_n.z, -force_n.y, force_n.x, 0.0)
        .try_normalize()
        .unwrap_or(Quat::IDENTITY);
    q_f * Quat::from_yaw(yaw_rad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn desired_attitude_points_body_z_along_the_force() {
        for f in [
            Vec3::new(0.1, 0.0, 0.3),
            Vec3::new(-0.2, 0.3, 0.2),
            Vec3::new(0.0, 0.0, 0.3),
        ] {
            for yaw in [0.0f32, 1.0, -2.5] {
                let q = desired_attitude(f, yaw);
                assert!((q.z_axis() - f / f.norm()).norm() < 1e-5);
                // Heading: the body x axis projected on the floor points at the yaw.
                let x = q.rotate(Vec3::X);
                if f.x == 0.0 && f.y == 0.0 {
                    assert!((libm::atan2f(x.y, x.x) - yaw).abs() < 1e-4);
                }
            }
        }
        assert_eq!(desired_attitude(Vec3::ZERO, 0.0), Quat::IDENTITY);
    }

    #[test]
    fn force_limits_hold() {
        let g = PositionGains {
            mass_kg: 0.033,
            kp: Vec3::splat(3.0),
            kd: Vec3::splat(4.5),
            ki: Vec3::ZERO,
            i_limit_m_s: 0.5,
            fdo: Vec3::splat(2.5),
            f_limit_xy_n: 0.4,
            f_limit_z_n: 0.6,
            fe_limit_n: 0.3,
            meas_lead: 0.0,
            pose_latency_s: 0.0,
        };
        let mut c = PositionController::new(5.0, 30.0, 0.01);
        c.reset(Vec3::ZERO, 0.033);
        for target in [
            Vec3::new(100.0, -100.0, 100.0),
            Vec3::new(-100.0, 100.0, -100.0),
        ] {
            for _ in 0..200 {
                let f = c.update(target, Vec3::ZERO, true, &g, 0.01);
                assert!(f.x.abs() <= 0.4 && f.y.abs() <= 0.4 && (0.0..=0.6).contains(&f.z));
            }
        }
    }

    #[test]
    fn observer_recovers_a_mass_error_as_a_force() {
        let g = PositionGains {
            mass_kg: 0.033,
            kp: Vec3::splat(3.0),
            kd: Vec3::splat(4.5),
            ki: Vec3::ZERO,
            i_limit_m_s: 0.5,
            fdo: Vec3::new(2.5, 2.5, 3.0),
            f_limit_xy_n: 0.4,
            f_limit_z_n: 0.6,
            fe_limit_n: 0.3,
            meas_lead: 0.0,
            pose_latency_s: 0.0,
        };
        let mut c = PositionController::new(5.0, 30.0, 0.01);
        c.reset(Vec3::ZERO, 0.033);
        // Hovering a 0.037 kg drone: thrust = 0.037 g, specific force = g.
        let thrust = Vec3::Z * (0.037 * GRAVITY_M_S2);
        for _ in 0..500 {
            c.observe_force(Vec3::Z * GRAVITY_M_S2, thrust, &g, 0.01);
        }
        assert!(
            (c.f_hat.z + 0.004 * GRAVITY_M_S2).abs() < 1e-4,
            "{:?}",
            c.f_hat
        );
    }
}
