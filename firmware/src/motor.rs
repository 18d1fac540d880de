//! Motor thrust → PWM with battery-voltage compensation.
//!
//! Thrust per motor follows Förster's bench fit (ETH BSc thesis 2015, as transcribed in the
//! reference notes): `F[N] = a·p² + b·p + c` with `p` the PWM (0..65535) at the fit's supply
//! voltage `V_ref` (param `model.pwmRefV`). The motor sees `V_bat · PWM / 65535`, so the PWM
//! that gives thrust `F` at battery voltage `V` is `p_ref(F) · V_ref / V` (the stock firmware's
//! `ENABLE_THRUST_BAT_COMPENSATED` idea).

/// Förster 2015 quadratic coefficient [N].
pub const FIT_A: f32 = 2.130295e-11;
/// Förster 2015 linear coefficient [N].
pub const FIT_B: f32 = 1.032633e-6;
/// Förster 2015 constant [N].
pub const FIT_C: f32 = 5.48456e-4;

/// Thrust [N] of one motor at PWM `pwm_at_ref` measured at the reference voltage.
#[inline]
pub fn thrust_from_pwm(pwm_at_ref: f32) -> f32 {
    if pwm_at_ref <= 0.0 {
        0.0
    } else {
        FIT_A * pwm_at_ref * pwm_at_ref + FIT_B * pwm_at_ref + FIT_C
    }
}

/// PWM (at the reference voltage) giving `thrust_n` [N], inverse of [`thrust_from_pwm`].
#[inline]
pub fn pwm_at_ref_from_thrust(thrust_n: f32) -> f32 {
    if thrust_n.is_nan() || thrust_n <= FIT_C {
        return 0.0;
    }
    let disc = FIT_B * FIT_B + 4.0 * FIT_A * (thrust_n - FIT_C);
    (libm::sqrtf(disc) - FIT_B) * (0.5 / FIT_A)
}

/// PWM command for `thrust_n` [N] at battery voltage `battery_v` [V], compensated to
/// `ref_v` [V]. Zero thrust (or garbage) gives zero PWM.
#[inline]
pub fn pwm_command(thrust_n: f32, battery_v: f32, ref_v: f32) -> u16 {
    pwm_commands([thrust_n; 4], battery_v, ref_v)[0]
}

/// [`pwm_command`] for the four motors at once (the compensation ratio is computed once).
#[inline]
pub fn pwm_commands(thrust_n: [f32; 4], battery_v: f32, ref_v: f32) -> [u16; 4] {
    let v = if battery_v.is_finite() {
        battery_v.clamp(2.5, 4.5)
    } else {
        ref_v
    };
    let ratio = ref_v / v;
    let one = |t: f32| {
        let p = pwm_at_ref_from_thrust(t) * ratio;
        // `as` saturates and maps NaN to 0.
        p as u16
    };
    [
        one(thrust_n[0]),
        one(thrust_n[1]),
        one(thrust_n[2]),
        one(thrust_n[3]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_round_trips() {
        for f in [0.01f32, 0.05, 0.081, 0.12, 0.15] {
            let p = pwm_at_ref_from_thrust(f);
            assert!((thrust_from_pwm(p) - f).abs() < 1e-6, "{f}");
        }
        assert!(
            (thrust_from_pwm(65535.0) - 0.160).abs() < 0.002,
            "full PWM ≈ 0.16 N"
        );
    }

    #[test]
    fn low_battery_needs_more_pwm() {
        assert!(pwm_command(0.08, 3.4, 3.7) > pwm_command(0.08, 4.1, 3.7));
        assert_eq!(pwm_command(0.0, 3.7, 3.7), 0);
        assert_eq!(pwm_command(f32::NAN, 3.7, 3.7), 0);
        assert_eq!(pwm_command(10.0, 3.7, 3.7), 65535);
    }
}
