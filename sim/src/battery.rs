//! 1S LiPo battery: open-circuit voltage against state of charge, internal resistance, drain.

use crate::constants::BATTERY_OCV_V;

/// Open-circuit voltage [V] at state of charge `soc` (0..=1), linear between the 10 % points of
/// [`BATTERY_OCV_V`]; clamped outside (NaN reads as empty).
pub fn open_circuit_voltage_v(soc: f32) -> f32 {
    let x = if soc.is_nan() {
        0.0
    } else {
        soc.clamp(0.0, 1.0) * 10.0
    };
    let i = (x as usize).min(9);
    let f = x - i as f32;
    BATTERY_OCV_V[i] + (BATTERY_OCV_V[i + 1] - BATTERY_OCV_V[i]) * f
}

/// Battery state of one drone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Battery {
    /// State of charge, 0..=1.
    pub soc: f32,
    /// Open-circuit voltage, refreshed every firmware tick (it moves by µV per tick) [V].
    pub ocv_v: f32,
    /// Terminal voltage under load [V].
    pub loaded_v: f32,
    /// Current drawn [A].
    pub current_a: f32,
}

impl Battery {
    pub fn new(soc: f32, electronics_a: f32, r_ohm: f32) -> Self {
        let ocv = open_circuit_voltage_v(soc);
        Self {
            soc,
            ocv_v: ocv,
            loaded_v: ocv - electronics_a * r_ohm,
            current_a: electronics_a,
        }
    }

    /// Draws `electronics_a` plus the motors' electrical power `motor_power_w` for `dt_s`.
    ///
    /// The terminal voltage solves `V = V_oc − R·(I_e + P/V)` exactly (constant-power load), i.e.
    /// `V² − (V_oc − R·I_e)·V + R·P = 0`, larger root; when the power exceeds what the cell can
    /// deliver the voltage collapses to the maximum-power point `(V_oc − R·I_e)/2`.
    #[inline]
    pub fn draw(
        &mut self,
        motor_power_w: f32,
        electronics_a: f32,
        r_ohm: f32,
        inv_capacity_as: f32,
        dt_s: f32,
    ) {
        let b = self.ocv_v - r_ohm * electronics_a;
        let disc = (b * b - 4.0 * r_ohm * motor_power_w).max(0.0);
        let v = (0.5 * (b + disc.sqrt())).max(0.1);
        self.loaded_v = v;
        self.current_a = electronics_a + motor_power_w / v;
        self.soc = (self.soc - self.current_a * dt_s * inv_capacity_as).max(0.0);
    }

    pub fn refresh_ocv(&mut self) {
        self.ocv_v = open_circuit_voltage_v(self.soc);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ocv_curve_ends() {
        assert_eq!(open_circuit_voltage_v(1.0), 4.2);
        assert_eq!(open_circuit_voltage_v(0.0), 3.0);
        assert_eq!(open_circuit_voltage_v(2.0), 4.2);
        assert!(open_circuit_voltage_v(f32::NAN).is_finite());
        assert!((open_circuit_voltage_v(0.95) - 4.15).abs() < 1e-5);
    }

    #[test]
    fn voltage_sags_under_load_and_charge_drains() {
        let mut b = Battery::new(1.0, 0.1, 0.12);
        let cap = 1.0 / (0.25 * 3600.0);
        b.draw(7.4, 0.1, 0.12, cap, 0.001);
        assert!(b.loaded_v < 4.2 - 0.2 && b.loaded_v > 3.8);
        assert!((b.current_a - (0.1 + 7.4 / b.loaded_v)).abs() < 1e-5);
        assert!((4.2 - b.loaded_v - b.current_a * 0.12).abs() < 1e-4);
        for _ in 0..60_000 {
            b.draw(7.4, 0.1, 0.12, cap, 0.001);
            b.refresh_ocv();
        }
        assert!(b.soc < 0.9 && b.soc > 0.8, "soc {}", b.soc);
        b.draw(1e6, 0.1, 0.12, cap, 0.001);
        assert!(b.loaded_v.is_finite() && b.current_a.is_finite());
    }
}
