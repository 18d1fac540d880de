//! Discrete filters used by the loops: a first-order low-pass and the paper's third-order
//! filter with characteristic polynomial `(s + Λ)³`, discretised exactly (zero-order hold).

use crate::math::Vec3;

/// First-order low-pass `y += a (x − y)` with `a = 1 − exp(−2π f_c dt)`, on a [`Vec3`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LowPass {
    a: f32,
    /// Current output.
    pub y: Vec3,
}

impl LowPass {
    /// A low-pass with cut-off `cutoff_hz` [Hz] updated every `dt_s` [s].
    pub fn new(cutoff_hz: f32, dt_s: f32) -> Self {
        Self {
            a: 1.0 - libm::expf(-2.0 * core::f32::consts::PI * cutoff_hz * dt_s),
            y: Vec3::ZERO,
        }
    }
    /// A low-pass `ẏ = k (x − y)` with gain `gain_per_s` [1/s], exact for a held input.
    pub fn from_gain(gain_per_s: f32, dt_s: f32) -> Self {
        Self {
            a: 1.0 - libm::expf(-gain_per_s * dt_s),
            y: Vec3::ZERO,
        }
    }
    /// Feeds one sample and returns the new output.
    #[inline]
    pub fn update(&mut self, x: Vec3) -> Vec3 {
        self.y += (x - self.y) * self.a;
        self.y
    }
    /// Sets the output without filtering.
    pub fn reset(&mut self, y: Vec3) {
        self.y = y;
    }
}

/// Third-order filter, per axis, with all three poles at `−Λ`:
/// `d/dt [p, ṗ, p̈] = [[0,1,0],[0,0,1],[−Λ³,−3Λ²,−3Λ]] [p, ṗ, p̈] + [0,0,Λ³] u`.
///
/// Discretised exactly for a zero-order-hold input: `x[k+1] = Φ x[k] + Γ u[k]`, with
/// `Φ = e^{Ah} = e^{−Λh} (I + N h + N² h²/2)` where `N = A + ΛI` is nilpotent
/// (`N³ = 0` by Cayley–Hamilton, since `(s + Λ)³` is A's characteristic polynomial), and
/// `Γ = (I − Φ) e₁` (the steady state of a constant input `u` is `[u, 0, 0]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThirdOrderFilter {
    lambda_rad_s: f32,
    phi: [[f32; 3]; 3],
    gamma: [f32; 3],
    /// Filtered value `p` (position) [same unit as the input].
    pub value: Vec3,
    /// First derivative `ṗ` [unit/s].
    pub rate: Vec3,
    /// Second derivative `p̈` [unit/s²].
    pub accel: Vec3,
}

impl ThirdOrderFilter {
    /// A filter with poles at `−lambda_rad_s` [rad/s], updated every `dt_s` [s].
    pub fn new(lambda_rad_s: f32, dt_s: f32) -> Self {
        let l = f64::from(lambda_rad_s);
        let h = f64::from(dt_s);
        let n = [
            [l, 1.0, 0.0],
            [0.0, l, 1.0],
            [-l * l * l, -3.0 * l * l, -2.0 * l],
        ];
        let mut n2 = [[0.0f64; 3]; 3];
        for (i, row) in n2.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = (0..3).map(|k| n[i][k] * n[k][j]).sum();
            }
        }
        let e = libm::exp(-l * h);
        let mut phi = [[0.0f32; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let id = if i == j { 1.0 } else { 0.0 };
                phi[i][j] = (e * (id + n[i][j] * h + n2[i][j] * h * h * 0.5)) as f32;
            }
        }
        let gamma = [1.0 - phi[0][0], -phi[1][0], -phi[2][0]];
        Self {
            lambda_rad_s,
            phi,
            gamma,
            value: Vec3::ZERO,
            rate: Vec3::ZERO,
            accel: Vec3::ZERO,
        }
    }

    /// The pole location Λ [rad/s].
    pub fn lambda_rad_s(&self) -> f32 {
        self.lambda_rad_s
    }

    /// Sets the state to rest at `value`.
    pub fn reset(&mut self, value: Vec3) {
        self.value = value;
        self.rate = Vec3::ZERO;
        self.accel = Vec3::ZERO;
    }

    /// Advances one step with the input `u` held over the step.
    #[inline]
    pub fn update(&mut self, u: Vec3) {
        let (p, v, a) = (self.value, self.rate, self.accel);
        let f = &self.phi;
        let g = &self.gamma;
        self.value = p * f[0][0] + v * f[0][1] + a * f[0][2] + u * g[0];
        self.rate = p * f[1][0] + v * f[1][1] + a * f[1][2] + u * g[1];
        self.accel = p * f[2][0] + v * f[2][1] + a * f[2][2] + u * g[2];
    }

    /// The input that makes the output follow a trajectory with the given velocity and
    /// acceleration without the filter's lag: `u = p + 3v/Λ + 3a/Λ²` (first terms of
    /// `(1 + s/Λ)³` applied to the trajectory).
    #[inline]
    pub fn lead_input(
        position: Vec3,
        velocity: Vec3,
        acceleration: Vec3,
        lambda_rad_s: f32,
    ) -> Vec3 {
        let l = lambda_rad_s.max(1e-3);
        position + velocity * (3.0 / l) + acceleration * (3.0 / (l * l))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Forward-Euler reference integration of the continuous filter with a tiny step.
    fn reference(lambda: f64, u: f64, t_end: f64) -> [f64; 3] {
        let mut x = [0.0f64; 3];
        let h = 1e-6;
        let steps = (t_end / h).round() as usize;
        for _ in 0..steps {
            let d = [
                x[1],
                x[2],
                lambda.powi(3) * (u - x[0]) - 3.0 * lambda * lambda * x[1] - 3.0 * lambda * x[2],
            ];
            for i in 0..3 {
                x[i] += d[i] * h;
            }
        }
        x
    }

    #[test]
    fn zoh_discretisation_matches_continuous_step_response() {
        for &(lambda, dt) in &[(5.0f32, 0.01f32), (30.0, 0.01), (30.0, 0.002)] {
            let mut f = ThirdOrderFilter::new(lambda, dt);
            let steps = (0.3 / dt).round() as usize;
            for _ in 0..steps {
                f.update(Vec3::X);
            }
            let r = reference(f64::from(lambda), 1.0, steps as f64 * f64::from(dt));
            assert!(
                (f64::from(f.value.x) - r[0]).abs() < 1e-4,
                "p {lambda} {dt}: {} vs {}",
                f.value.x,
                r[0]
            );
            assert!(
                (f64::from(f.rate.x) - r[1]).abs() < 1e-3 * (1.0 + r[1].abs()),
                "v {} vs {}",
                f.rate.x,
                r[1]
            );
            assert!(
                (f64::from(f.accel.x) - r[2]).abs() < 1e-2 * (1.0 + r[2].abs()),
                "a {} vs {}",
                f.accel.x,
                r[2]
            );
        }
    }

    #[test]
    fn step_response_settles_without_overshoot() {
        let mut f = ThirdOrderFilter::new(5.0, 0.01);
        let mut max = 0.0f32;
        for _ in 0..500 {
            f.update(Vec3::new(1.0, -2.0, 0.5));
            max = max.max(f.value.x);
        }
        assert!(
            max <= 1.0 + 1e-5,
            "a real triple pole does not overshoot: {max}"
        );
        assert!((f.value - Vec3::new(1.0, -2.0, 0.5)).norm() < 1e-4);
        assert!(f.rate.norm() < 1e-3 && f.accel.norm() < 1e-2);
    }

    #[test]
    fn lead_input_removes_ramp_lag() {
        let lambda = 5.0;
        let dt = 0.01;
        let v = Vec3::new(1.5, 0.0, 0.0);
        let (mut plain, mut lead) = (
            ThirdOrderFilter::new(lambda, dt),
            ThirdOrderFilter::new(lambda, dt),
        );
        let mut p = Vec3::ZERO;
        for _ in 0..400 {
            p += v * dt;
            plain.update(p);
            lead.update(ThirdOrderFilter::lead_input(p, v, Vec3::ZERO, lambda));
        }
        let lag_plain = (p - plain.value).x;
        assert!(
            (lag_plain - 3.0 * 1.5 / lambda).abs() < 0.02,
            "a ramp lags by 3v/Λ: {lag_plain}"
        );
        assert!(
            (p - lead.value).norm() < 0.02,
            "lead input removes it: {:?}",
            p - lead.value
        );
        assert!((lead.rate - v).norm() < 0.01);
    }

    #[test]
    fn low_pass_converges_to_input() {
        let mut f = LowPass::new(10.0, 0.002);
        for _ in 0..1000 {
            f.update(Vec3::splat(2.0));
        }
        assert!((f.y - Vec3::splat(2.0)).norm() < 1e-5);
    }
}
