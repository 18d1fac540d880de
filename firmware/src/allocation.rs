//! Control allocation (paper eq. 13–16): collective thrust and body torques → per-motor thrust,
//! with a precomputed inverse of the constant allocation matrix and a documented desaturation.
//!
//! Motors sit in an X at distance `L` from the centre: M1 front-right (+x, −y), M2 back-right,
//! M3 back-left, M4 front-left. With `Q_i = k T_i`:
//! ```text
//! τx = (−T1 − T2 + T3 + T4) L cos(π/4)
//! τy = (−T1 + T2 + T3 − T4) L sin(π/4)
//! τz = k (−T1 + T2 − T3 + T4)
//! T  =   T1 + T2 + T3 + T4
//! ```
//!
//! **Desaturation** (the paper leaves it open). Each motor is limited to `[0, T_max]`. Priority,
//! highest first: roll/pitch torque, collective thrust, yaw torque. That is:
//! 1. clamp the collective thrust to `[0, 4 T_max]`;
//! 2. if the roll/pitch part does not fit around `T/4`, shift the collective (up or down) just
//!    enough that it does; if its spread is wider than `T_max`, scale roll/pitch down until it
//!    fits (attitude authority is what keeps the drone upright; a brief thrust error is
//!    recovered by the position loop);
//! 3. add as much of the yaw part as still fits (yaw is the weakest and least urgent axis).

use crate::math::Vec3;

/// Allocation matrix and its precomputed inverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocator {
    /// `[T, τx, τy, τz] = B · [T1, T2, T3, T4]`.
    pub b: [[f32; 4]; 4],
    /// `B⁻¹`, computed once at construction.
    pub b_inv: [[f32; 4]; 4],
    /// Per-motor thrust limit `T_max` [N].
    pub thrust_max_n: f32,
}

/// The result of one allocation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Allocation {
    /// Per-motor thrust [N], each within `[0, T_max]`.
    pub motor_thrust_n: [f32; 4],
    /// Collective thrust actually allocated [N].
    pub thrust_n: f32,
    /// Torque actually allocated [N·m].
    pub torque_nm: Vec3,
    /// `true` when any limit changed the demand.
    pub saturated: bool,
}

impl Allocator {
    /// Builds `B` for arm length `arm_m` [m], torque-per-thrust `k_m` [m] and motor limit
    /// `thrust_max_n` [N], and inverts it.
    pub fn new(arm_m: f32, k_m: f32, thrust_max_n: f32) -> Self {
        let c = arm_m * core::f32::consts::FRAC_1_SQRT_2;
        let b = [
            [1.0, 1.0, 1.0, 1.0],
            [-c, -c, c, c],
            [-c, c, c, -c],
            [-k_m, k_m, -k_m, k_m],
        ];
        // Closed-form inverse: the columns of B are orthogonal with the row weights below.
        let (q, ic, ik) = (0.25, 0.25 / c, 0.25 / k_m);
        let b_inv = [
            [q, -ic, -ic, -ik],
            [q, -ic, ic, ik],
            [q, ic, ic, -ik],
            [q, ic, -ic, ik],
        ];
        Self {
            b,
            b_inv,
            thrust_max_n,
        }
    }

    /// `B · u`: `[T, τx, τy, τz]` from per-motor thrust.
    pub fn forward(&self, motor_thrust_n: [f32; 4]) -> (f32, Vec3) {
        let r = |row: &[f32; 4]| {
            row.iter()
                .zip(motor_thrust_n)
                .map(|(a, t)| a * t)
                .sum::<f32>()
        };
        (
            r(&self.b[0]),
            Vec3::new(r(&self.b[1]), r(&self.b[2]), r(&self.b[3])),
        )
    }

    /// Allocates collective thrust `thrust_n` [N] and body torque `torque_nm` [N·m] with the
    /// desaturation described in the module docs. Non-finite demands give zero thrust.
    pub fn allocate(&self, thrust_n: f32, torque_nm: Vec3) -> Allocation {
        let t_max = self.thrust_max_n;
        if !thrust_n.is_finite() || !torque_nm.is_finite() {
            return Allocation {
                saturated: true,
                ..Allocation::default()
            };
        }
        let bi = &self.b_inv;
        let col = |j: usize, s: f32| [bi[0][j] * s, bi[1][j] * s, bi[2][j] * s, bi[3][j] * s];
        let rp = add4(col(1, torque_nm.x), col(2, torque_nm.y));
        let yaw = col(3, torque_nm.z);

        // A demand that fits as it is is met exactly.
        let exact = add4(add4(rp, yaw), [thrust_n * 0.25; 4]);
        if exact.iter().all(|&m| (0.0..=t_max).contains(&m)) {
            let (thrust, torque) = self.forward(exact);
            return Allocation {
                motor_thrust_n: exact,
                thrust_n: thrust,
                torque_nm: torque,
                saturated: false,
            };
        }
        let mut saturated = false;
        let mut base = thrust_n * 0.25;
        if base < 0.0 || base > t_max {
            base = base.clamp(0.0, t_max);
            saturated = true;
        }
        // Roll/pitch around the base: shift the base, or scale roll/pitch if it cannot fit.
        let (rp_min, rp_max) = min_max(rp);
        let (lo, hi) = (-rp_min, t_max - rp_max);
        let mut rp_scale = 1.0;
        if lo <= hi {
            if base < lo || base > hi {
                base = base.clamp(lo, hi);
                saturated = true;
            }
        } else {
            // Spread wider than T_max: centre the base and scale roll/pitch down to fit.
            rp_scale = t_max / (rp_max - rp_min);
            base = 0.5 * t_max - 0.5 * (rp_max + rp_min) * rp_scale;
            saturated = true;
        }
        let mut u = [0.0f32; 4];
        for i in 0..4 {
            u[i] = base + rp[i] * rp_scale;
        }
        // Yaw: the largest fraction s ∈ [0, 1] with every motor still in [0, T_max].
        let mut s = 1.0f32;
        for i in 0..4 {
            if yaw[i] > 0.0 {
                s = s.min((t_max - u[i]).max(0.0) / yaw[i]);
            } else if yaw[i] < 0.0 {
                s = s.min(u[i].max(0.0) / -yaw[i]);
            }
        }
        if s < 1.0 {
            saturated = true;
        }
        for i in 0..4 {
            u[i] = (u[i] + yaw[i] * s).clamp(0.0, t_max);
        }
        let (thrust, torque) = self.forward(u);
        Allocation {
            motor_thrust_n: u,
            thrust_n: thrust,
            torque_nm: torque,
            saturated,
        }
    }
}

fn add4(a: [f32; 4], b: [f32; 4]) -> [f32; 4] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}

fn min_max(a: [f32; 4]) -> (f32, f32) {
    a.iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn alloc() -> Allocator {
        Allocator::new(0.046, 0.005964552, 0.15)
    }

    #[test]
    fn inverse_times_matrix_is_identity() {
        let a = alloc();
        for i in 0..4 {
            for j in 0..4 {
                let v: f32 = (0..4).map(|k| a.b[i][k] * a.b_inv[k][j]).sum();
                let id = if i == j { 1.0 } else { 0.0 };
                assert!((v - id).abs() < 1e-5, "B·B⁻¹[{i}][{j}] = {v}");
            }
        }
    }

    #[test]
    fn positive_roll_torque_speeds_up_the_left_motors() {
        let r = alloc().allocate(0.3, Vec3::new(1e-3, 0.0, 0.0));
        let [m1, m2, m3, m4] = r.motor_thrust_n;
        assert!(m3 > m2 && m4 > m1 && !r.saturated);
    }

    #[test]
    fn full_thrust_keeps_roll_pitch_by_lowering_collective() {
        let a = alloc();
        let tau = Vec3::new(1e-3, -1e-3, 0.0);
        let r = a.allocate(0.6, tau);
        assert!(r.saturated);
        assert!((r.torque_nm.x - tau.x).abs() < 1e-7 && (r.torque_nm.y - tau.y).abs() < 1e-7);
        assert!(r.thrust_n < 0.6);
    }

    #[test]
    fn yaw_is_given_up_first() {
        let a = alloc();
        let tau = Vec3::new(2e-3, 0.0, 5e-3);
        let r = a.allocate(0.32, tau);
        assert!(r.saturated);
        assert!(
            (r.torque_nm.x - tau.x).abs() < 1e-6,
            "roll kept: {:?}",
            r.torque_nm
        );
        assert!((r.thrust_n - 0.32).abs() < 1e-5, "collective kept");
        assert!(
            r.torque_nm.z < tau.z && r.torque_nm.z > 0.0,
            "yaw reduced, same sign"
        );
    }

    proptest! {
        #[test]
        fn outputs_always_within_limits(t in -1.0f32..2.0, x in -0.02f32..0.02, y in -0.02f32..0.02, z in -0.02f32..0.02) {
            let r = alloc().allocate(t, Vec3::new(x, y, z));
            for m in r.motor_thrust_n {
                prop_assert!((0.0..=0.15).contains(&m), "{m}");
            }
        }

        #[test]
        fn feasible_demands_are_met_exactly(m in proptest::array::uniform4(0.0f32..0.15)) {
            let a = alloc();
            let (t, tau) = a.forward(m);
            let r = a.allocate(t, tau);
            for (got, want) in r.motor_thrust_n.iter().zip(m) {
                prop_assert!((got - want).abs() < 1e-5);
            }
        }

        #[test]
        fn roll_pitch_sign_survives_saturation(t in 0.0f32..0.6, x in -0.02f32..0.02, y in -0.02f32..0.02) {
            let r = alloc().allocate(t, Vec3::new(x, y, 0.0));
            prop_assert!(r.torque_nm.x * x >= 0.0 && r.torque_nm.y * y >= 0.0);
        }
    }
}
