//! Motor and rotor model: PWM → rotor speed (first-order lag) → thrust, drag torque, electrical
//! power.
//!
//! The lag acts on the *effective* PWM `pwm·V_bat/3.7`, which is proportional to the rotor speed
//! minus an offset in Förster's linear speed fit, so it is a first-order lag of the rotor speed;
//! thrust then follows through the quadratic thrust fit (as a real rotor's does).

use crate::constants::*;

/// Förster's thrust per motor [N] at an effective PWM `pwm_eff` (0..≈65535); zero at 0.
#[inline]
pub fn thrust_from_pwm_n(pwm_eff: f32) -> f32 {
    // Computed, then selected: no branch on the hot path (the same value).
    let t = (THRUST_FIT_A * pwm_eff + THRUST_FIT_B) * pwm_eff + THRUST_FIT_C;
    if pwm_eff > 0.0 { t } else { 0.0 }
}

/// Förster's rotor speed [rad/s] at an effective PWM; zero (stopped) at 0.
#[inline]
pub fn rotor_speed_rad_s(pwm_eff: f32) -> f32 {
    let w = SPEED_FIT_A * pwm_eff + SPEED_FIT_B;
    if pwm_eff > 0.0 { w } else { 0.0 }
}

/// Effective PWM the motor sees: the duty scaled by the loaded battery voltage against the fit's
/// 3.7 V reference.
#[inline]
pub fn effective_pwm(pwm: u16, battery_v: f32) -> f32 {
    f32::from(pwm) * (battery_v * (1.0 / PWM_REF_V))
}

/// One step of the first-order lag `x ← u + (x − u)·keep`, `keep = exp(−dt/τ)`.
///
/// When the command is 0 and the state has decayed below one PWM count the motor is stopped
/// (state exactly 0), so a stopped motor gives exactly zero thrust.
#[inline]
pub fn lag_step(state: f32, target: f32, keep: f32) -> f32 {
    let s = target + (state - target) * keep;
    if target <= 0.0 && s < 1.0 { 0.0 } else { s }
}

/// Body torque `(τx, τy, τz)` [N·m] of motor thrusts M1..M4 (control-law.md allocation).
#[inline]
pub fn body_torque_nm(t: &[f32; 4]) -> [f32; 3] {
    [
        (-t[0] - t[1] + t[2] + t[3]) * TORQUE_ARM_M,
        (-t[0] + t[1] + t[2] - t[3]) * TORQUE_ARM_M,
        (-t[0] + t[1] - t[2] + t[3]) * TORQUE_PER_THRUST_M,
    ]
}

/// Body torque `(τx, τy, τz)` [N·m] of motor thrusts M1..M4 about the true centre of mass: motors
/// at `±arm_m` [m] along body x and y (`arm_m = L·cos 45°`), yaw torque `k·(−T1 + T2 − T3 + T4)`
/// with `k` [m], centre of mass offset `com_xy_m` [m] from the geometric centre (body x, y): each
/// thrust acts at its motor's position minus that offset.
#[inline]
pub fn body_torque_arm_nm(t: &[f32; 4], arm_m: f32, k_m: f32, com_xy_m: (f32, f32)) -> [f32; 3] {
    let total = t[0] + t[1] + t[2] + t[3];
    [
        (-t[0] - t[1] + t[2] + t[3]) * arm_m - com_xy_m.1 * total,
        (-t[0] + t[1] + t[2] - t[3]) * arm_m + com_xy_m.0 * total,
        (-t[0] + t[1] - t[2] + t[3]) * k_m,
    ]
}

/// Motor electrical power coefficient `c` in `P = c·T^1.5` [W/N^1.5], calibrated so that a
/// `mass_kg` hover at 3.7 V draws `hover_current_a` in total, `electronics_a` of it for the
/// electronics. Momentum theory gives ideal rotor power ∝ `T^1.5`.
pub fn power_coefficient(mass_kg: f32, hover_current_a: f32, electronics_a: f32) -> f32 {
    let t_hover = mass_kg * GRAVITY_M_S2 / 4.0;
    let p_motor = (hover_current_a - electronics_a) * PWM_REF_V / 4.0;
    p_motor / (t_hover * t_hover.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thrust_fit_matches_forster_at_known_pwms() {
        assert_eq!(thrust_from_pwm_n(0.0), 0.0);
        // F(65535) ≈ 0.160 N (Förster 2015's fit): 2.130295e-11·65535² + 1.032633e-6·65535 + 5.48456e-4.
        let full = 2.130295e-11f64 * 65535.0 * 65535.0 + 1.032633e-6 * 65535.0 + 5.484560e-4;
        assert!((f64::from(thrust_from_pwm_n(65535.0)) - full).abs() < 1e-6);
        assert!((thrust_from_pwm_n(65535.0) - 0.1597).abs() < 1e-3);
        let half = 2.130295e-11f64 * 32768.0 * 32768.0 + 1.032633e-6 * 32768.0 + 5.484560e-4;
        assert!((f64::from(thrust_from_pwm_n(32768.0)) - half).abs() < 1e-6);
        assert!((rotor_speed_rad_s(65535.0) - (0.04076521 * 65535.0 + 380.8359)).abs() < 0.01);
    }

    #[test]
    fn torques_follow_the_allocation_signs() {
        let [tx, ty, tz] = body_torque_nm(&[0.0, 0.0, 0.1, 0.1]);
        assert!(tx > 0.0 && ty.abs() < 1e-9 && tz.abs() < 1e-9);
        let [tx, ty, _] = body_torque_nm(&[0.0, 0.1, 0.1, 0.0]);
        assert!(ty > 0.0 && tx.abs() < 1e-9);
        let [_, _, tz] = body_torque_nm(&[0.0, 0.1, 0.0, 0.1]);
        assert!((tz - 0.2 * TORQUE_PER_THRUST_M).abs() < 1e-9);
    }

    #[test]
    fn torques_about_an_offset_centre_of_mass() {
        let t = [0.08; 4];
        let [tx, ty, tz] = body_torque_arm_nm(&t, 0.03, 0.006, (0.0, 0.0));
        assert!(tx.abs() < 1e-9 && ty.abs() < 1e-9 && tz.abs() < 1e-9);
        // CoM 1 mm forward: the thrusts act behind it and pitch the nose down (+τy).
        let [tx, ty, _] = body_torque_arm_nm(&t, 0.03, 0.006, (0.001, 0.0));
        assert!(tx.abs() < 1e-9 && (ty - 0.001 * 0.32).abs() < 1e-7);
        let [tx, ty, _] = body_torque_arm_nm(&t, 0.03, 0.006, (0.0, 0.001));
        assert!((tx + 0.001 * 0.32).abs() < 1e-7 && ty.abs() < 1e-9);
        assert_eq!(
            body_torque_arm_nm(
                &[0.1, 0.0, 0.05, 0.0],
                TORQUE_ARM_M,
                TORQUE_PER_THRUST_M,
                (0.0, 0.0)
            ),
            body_torque_nm(&[0.1, 0.0, 0.05, 0.0])
        );
    }

    #[test]
    fn hover_power_calibration() {
        let c = power_coefficient(0.033, 2.1, 0.1);
        let t = 0.033 * GRAVITY_M_S2 / 4.0;
        let current = 0.1 + 4.0 * c * t * t.sqrt() / 3.7;
        assert!((current - 2.1).abs() < 1e-4);
    }
}
