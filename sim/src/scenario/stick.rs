//! Manual control as a gamepad gives it: stick deflections integrated into a moving setpoint.
//!
//! This is the ground-station side of manual flight (the server's gamepad path uses it too):
//! sticks in `[−1, 1]` with a dead zone give a velocity of at most `max_speed_m_s` horizontally
//! (the paper's 1.5 m/s) and `max_climb_m_s` vertically, reached with at most `max_accel_m_s2`;
//! the setpoint position integrates it, clamped to a box, and the acceleration is the velocity's
//! rate of change. The drone gets a
//! full setpoint (position, velocity, acceleration), so its setpoint filter can run without lag.

use swarmdeck_firmware::math::Vec3;
use swarmdeck_firmware::{Setpoint, YawSetpoint};

/// Stick input of one gamepad frame, each axis in `[−1, 1]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sticks {
    /// Forward (+x world) deflection.
    pub forward: f32,
    /// Left (+y world) deflection.
    pub left: f32,
    /// Up (+z) deflection.
    pub up: f32,
    /// Yaw-left (counter-clockwise) deflection.
    pub yaw_left: f32,
}

/// Integrates sticks into a setpoint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StickIntegrator {
    /// Current setpoint position [m].
    pub position_m: Vec3,
    /// Current setpoint velocity [m/s].
    pub velocity_m_s: Vec3,
    /// Current setpoint acceleration [m/s²].
    pub acceleration_m_s2: Vec3,
    /// Current heading [rad].
    pub yaw_rad: f32,
    /// Largest horizontal speed [m/s].
    pub max_speed_m_s: f32,
    /// Largest vertical speed [m/s].
    pub max_climb_m_s: f32,
    /// Largest rate of change of the setpoint velocity [m/s²] (smooths stick jerks and stops).
    pub max_accel_m_s2: f32,
    /// Largest yaw rate [rad/s].
    pub max_yaw_rate_rad_s: f32,
    /// Deflections below this are zero.
    pub dead_zone: f32,
    /// The setpoint stays inside this box: `(min, max)` [m].
    pub bounds_m: (Vec3, Vec3),
}

impl StickIntegrator {
    /// Starts at `position_m` [m] with the paper's 1.5 m/s limit.
    pub fn new(position_m: Vec3, yaw_rad: f32) -> Self {
        Self {
            position_m,
            velocity_m_s: Vec3::ZERO,
            acceleration_m_s2: Vec3::ZERO,
            yaw_rad,
            max_speed_m_s: 1.5,
            max_climb_m_s: 0.5,
            max_yaw_rate_rad_s: 1.5,
            max_accel_m_s2: 4.0,
            dead_zone: 0.05,
            bounds_m: (Vec3::new(-50.0, -50.0, 0.1), Vec3::new(50.0, 50.0, 5.0)),
        }
    }

    fn shape(&self, v: f32) -> f32 {
        let v = if v.is_finite() {
            v.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        if v.abs() <= self.dead_zone {
            0.0
        } else {
            // Rescale so that the output is continuous at the dead-zone edge.
            v.signum() * (v.abs() - self.dead_zone) / (1.0 - self.dead_zone)
        }
    }

    /// Advances by `dt_s` [s] with `sticks`; returns the setpoint to stream.
    pub fn update(&mut self, sticks: Sticks, dt_s: f32) -> Setpoint {
        let mut v_xy = Vec3::new(self.shape(sticks.forward), self.shape(sticks.left), 0.0);
        // A diagonal is no faster than a straight push.
        if v_xy.norm() > 1.0 {
            v_xy = v_xy / v_xy.norm();
        }
        let target =
            v_xy * self.max_speed_m_s + Vec3::Z * (self.shape(sticks.up) * self.max_climb_m_s);
        let dt_s = if dt_s.is_finite() {
            dt_s.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let dv = (target - self.velocity_m_s).clamp_norm(self.max_accel_m_s2 * dt_s);
        let mut v = self.velocity_m_s + dv;
        let yaw_rate = self.shape(sticks.yaw_left) * self.max_yaw_rate_rad_s;
        let (lo, hi) = self.bounds_m;
        let mut p = self.position_m + v * dt_s;
        // At a bound the setpoint stops there and its velocity along that axis is zero.
        for (pi, vi, l, h) in [
            (&mut p.x, &mut v.x, lo.x, hi.x),
            (&mut p.y, &mut v.y, lo.y, hi.y),
            (&mut p.z, &mut v.z, lo.z, hi.z),
        ] {
            if *pi < l || *pi > h {
                *pi = pi.clamp(l, h);
                *vi = 0.0;
            }
        }
        if dt_s > 0.0 {
            // A stop at a bound is not an acceleration the drone can fly: report it capped.
            self.acceleration_m_s2 =
                ((v - self.velocity_m_s) / dt_s).clamp_norm(self.max_accel_m_s2);
        }
        self.position_m = p;
        self.velocity_m_s = v;
        self.yaw_rad = swarmdeck_firmware::math::wrap_pi(self.yaw_rad + yaw_rate * dt_s);
        Setpoint {
            position_m: self.position_m,
            velocity_m_s: self.velocity_m_s,
            acceleration_m_s2: self.acceleration_m_s2,
            yaw: YawSetpoint::Angle(self.yaw_rad),
        }
    }
}

/// The manual scenario's smooth stick profile at `t` [s] into it (its first 30 s), reaching full
/// deflection (1.5 m/s) on each axis.
pub fn smooth_sticks(t: f64) -> Sticks {
    let tau = core::f64::consts::TAU;
    let forward = (tau * t / 10.0).sin();
    let left = (tau * t / 7.5).sin() * (tau * t / 30.0).sin().abs().sqrt();
    let up = 0.3 * (tau * t / 12.0).sin();
    Sticks {
        forward: forward as f32,
        left: left as f32,
        up: up as f32,
        yaw_left: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_deflection_moves_at_the_speed_limit_and_diagonals_are_capped() {
        let mut s = StickIntegrator::new(Vec3::new(0.0, 0.0, 1.0), 0.0);
        for _ in 0..200 {
            let sp = s.update(
                Sticks {
                    forward: 1.0,
                    left: 1.0,
                    ..Sticks::default()
                },
                0.01,
            );
            assert!(sp.acceleration_m_s2.norm() <= 4.0 + 1e-4);
        }
        assert!((s.velocity_m_s.norm() - 1.5).abs() < 1e-5);
        // Ramps up at 4 m/s² (0.375 s, 0.28 m), then 1.625 s at full speed.
        let travelled = s.position_m.x.hypot(s.position_m.y);
        assert!(
            (travelled - (0.28125 + 1.5 * 1.625)).abs() < 0.02,
            "{travelled}"
        );
    }

    #[test]
    fn dead_zone_and_garbage_give_no_motion() {
        let mut s = StickIntegrator::new(Vec3::new(0.0, 0.0, 1.0), 0.0);
        let sp = s.update(
            Sticks {
                forward: 0.04,
                left: f32::NAN,
                up: f32::INFINITY,
                yaw_left: -0.01,
            },
            0.01,
        );
        assert_eq!(sp.velocity_m_s.x, 0.0);
        assert_eq!(sp.velocity_m_s.y, 0.0);
        assert!(sp.position_m.is_finite());
    }

    #[test]
    fn setpoint_stays_in_bounds() {
        let mut s = StickIntegrator::new(Vec3::new(0.0, 0.0, 0.2), 0.0);
        for _ in 0..1000 {
            s.update(
                Sticks {
                    up: -1.0,
                    ..Sticks::default()
                },
                0.01,
            );
        }
        assert_eq!(s.position_m.z, 0.1);
        assert_eq!(s.velocity_m_s.z, 0.0);
    }
}
