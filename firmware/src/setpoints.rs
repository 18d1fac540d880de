//! The setpoint sources: where the position loop's target comes from (hold, take-off, go-to,
//! landing ramp, streamed setpoints, manual sticks) and the heading it is given (slewed
//! towards the commanded yaw). Advanced at 100 Hz by [`crate::Firmware`].

use crate::filters::ThirdOrderFilter;
use crate::flight::{POSITION_DIVIDER, secs_to_ticks};
use crate::math::{Quat, Vec3, wrap_pi};
use crate::params::Params;
use crate::types::{ManualInput, Setpoint, YawSetpoint};

/// Take-off is complete when the estimate is this close to the target height [m].
const TAKEOFF_TOLERANCE_M: f32 = 0.05;
/// Manual thrust at zero for this long means the pilot put the drone down [s].
const MANUAL_ZERO_S: f32 = 0.5;
/// The landing ramp stops this far below where it started [m].
const LAND_RAMP_DEPTH_M: f32 = 3.0;

/// Where the position loop's setpoint comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Source {
    /// Hold a point.
    Hold { position_m: Vec3 },
    /// Climb from the ground to `target_m`.
    Takeoff { position_m: Vec3, target_m: Vec3 },
    /// Straight move at the go-to speed.
    GoTo { position_m: Vec3, target_m: Vec3 },
    /// Descend at the landing speed until the ramp depth.
    Land { position_m: Vec3, floor_z_m: f32 },
    /// A streamed setpoint.
    Stream(Setpoint),
    /// Manual attitude and thrust.
    Manual(ManualInput),
}

impl Source {
    fn position_m(&self) -> Option<Vec3> {
        match *self {
            Self::Hold { position_m }
            | Self::Takeoff { position_m, .. }
            | Self::GoTo { position_m, .. }
            | Self::Land { position_m, .. } => Some(position_m),
            Self::Stream(sp) => Some(sp.position_m),
            Self::Manual(_) => None,
        }
    }
}

/// What the manual sticks ask for on one position step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ManualOutput {
    /// Desired attitude.
    pub attitude: Quat,
    /// Collective thrust [N].
    pub thrust_n: f32,
    /// The thrust stayed at zero long enough: the pilot put the drone down.
    pub put_down: bool,
}

/// The active setpoint source and the heading.
#[derive(Clone, Debug)]
pub(crate) struct Setpoints {
    /// The active source.
    pub source: Source,
    /// Heading the attitude loop is given (slewed towards the target) [rad].
    pub yaw_rad: f32,
    /// Heading last commanded [rad].
    pub yaw_target_rad: f32,
    /// Manual thrust is unlocked (a zero-thrust packet was seen).
    pub manual_unlocked: bool,
    manual_zero_ticks: u32,
}

impl Default for Setpoints {
    fn default() -> Self {
        Self {
            source: Source::Hold {
                position_m: Vec3::ZERO,
            },
            yaw_rad: 0.0,
            yaw_target_rad: 0.0,
            manual_unlocked: false,
            manual_zero_ticks: 0,
        }
    }
}

impl Setpoints {
    /// Heads where the drone points now [rad] (motor start, manual start).
    pub fn set_yaw(&mut self, yaw_rad: f32) {
        self.yaw_rad = yaw_rad;
        self.yaw_target_rad = yaw_rad;
    }

    /// The position aimed at (raw, before any collision offset) [m]; `filtered_m`, the setpoint
    /// filter's output, when the source has none (manual).
    pub fn target_m(&self, filtered_m: Vec3) -> Vec3 {
        self.source.position_m().unwrap_or(filtered_m)
    }

    /// Whether manual input is flying the drone.
    pub fn is_manual(&self) -> bool {
        matches!(self.source, Source::Manual(_))
    }

    /// Starts the landing ramp from `start_m` [m].
    pub fn land_from(&mut self, start_m: Vec3) {
        self.source = Source::Land {
            position_m: start_m,
            floor_z_m: start_m.z - LAND_RAMP_DEPTH_M,
        };
    }

    /// Takes a streamed setpoint (its heading too, if it gives an angle).
    pub fn stream(&mut self, sp: Setpoint) {
        if let YawSetpoint::Angle(yaw) = sp.yaw {
            self.yaw_target_rad = wrap_pi(yaw);
        }
        self.source = Source::Stream(sp);
    }

    /// Advances the onboard sources by `dt_s` [s]; `measured_z_m`, the estimated height [m].
    /// Returns whether the take-off ramp ended with the drone at its height.
    pub fn advance(&mut self, p: &Params, measured_z_m: f32, dt_s: f32) -> bool {
        let mut takeoff_reached = false;
        match &mut self.source {
            Source::Takeoff {
                position_m,
                target_m,
            } => {
                *position_m = step_towards(*position_m, *target_m, p.takeoff_speed_m_s * dt_s);
                let done = (*position_m - *target_m).norm() < 1e-6;
                takeoff_reached = done && (measured_z_m - target_m.z).abs() < TAKEOFF_TOLERANCE_M;
            }
            Source::GoTo {
                position_m,
                target_m,
            } => {
                *position_m = step_towards(*position_m, *target_m, p.goto_speed_m_s * dt_s);
            }
            Source::Land {
                position_m,
                floor_z_m,
            } => {
                position_m.z = (position_m.z - p.land_speed_m_s * dt_s).max(*floor_z_m);
            }
            Source::Hold { .. } | Source::Stream(_) | Source::Manual(_) => {}
        }
        if let Source::Stream(Setpoint {
            yaw: YawSetpoint::Rate(rate),
            ..
        }) = self.source
        {
            self.yaw_target_rad = wrap_pi(self.yaw_target_rad + rate * dt_s);
        }
        takeoff_reached
    }

    /// The take-off ended: hold its target.
    pub fn takeoff_done(&mut self) {
        if let Source::Takeoff { target_m, .. } = self.source {
            self.source = Source::Hold {
                position_m: target_m,
            };
        }
    }

    /// The force law's target [m] and the feed-forward lead added to it [m] (streamed velocity
    /// and acceleration through the setpoint filter of bandwidth `sp_lambda` [rad/s]).
    pub fn force_target_m(&self, filtered_m: Vec3, sp_lambda: f32) -> (Vec3, Vec3) {
        match self.source {
            Source::Stream(sp) => (
                sp.position_m,
                ThirdOrderFilter::lead_input(
                    sp.position_m,
                    sp.velocity_m_s,
                    sp.acceleration_m_s2,
                    sp_lambda,
                ) - sp.position_m,
            ),
            _ => (self.target_m(filtered_m), Vec3::ZERO),
        }
    }

    /// Slews the heading towards its target by at most `max_step_rad` [rad].
    pub fn slew_yaw(&mut self, max_step_rad: f32) {
        self.yaw_rad = wrap_pi(
            self.yaw_rad
                + wrap_pi(self.yaw_target_rad - self.yaw_rad).clamp(-max_step_rad, max_step_rad),
        );
    }

    /// One position step of manual flight (`None` unless manual input flies the drone):
    /// the sticks' attitude and thrust, and whether zero thrust was held long enough.
    pub fn manual_step(&mut self, motor_thrust_max_n: f32, dt_s: f32) -> Option<ManualOutput> {
        let Source::Manual(input) = self.source else {
            return None;
        };
        let deg = core::f32::consts::PI / 180.0;
        self.yaw_rad = wrap_pi(self.yaw_rad + input.yaw_rate_deg_s * deg * dt_s);
        self.yaw_target_rad = self.yaw_rad;
        let q = Quat::from_euler_zyx(input.roll_deg * deg, input.pitch_deg * deg, self.yaw_rad);
        let thrust = if self.manual_unlocked {
            f32::from(input.thrust) / 65535.0
        } else {
            0.0
        };
        let mut put_down = false;
        if input.thrust == 0 {
            self.manual_zero_ticks = self.manual_zero_ticks.saturating_add(POSITION_DIVIDER);
            if self.manual_zero_ticks >= secs_to_ticks(MANUAL_ZERO_S) {
                self.manual_zero_ticks = 0;
                put_down = true;
            }
        } else {
            self.manual_zero_ticks = 0;
        }
        Some(ManualOutput {
            attitude: q,
            thrust_n: thrust * 4.0 * motor_thrust_max_n,
            put_down,
        })
    }
}

/// Moves `from` towards `to` by at most `step` [m].
fn step_towards(from: Vec3, to: Vec3, step: f32) -> Vec3 {
    let d = to - from;
    let n = d.norm();
    if n <= step || n == 0.0 {
        to
    } else {
        from + d * (step / n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f32 = 0.01;

    #[test]
    fn take_off_ramps_at_the_take_off_speed_and_ends_at_height() {
        let p = Params::full();
        let mut s = Setpoints {
            source: Source::Takeoff {
                position_m: Vec3::ZERO,
                target_m: Vec3::new(0.0, 0.0, 0.5),
            },
            ..Setpoints::default()
        };
        assert!(!s.advance(&p, 0.0, DT));
        let z = s.target_m(Vec3::ZERO).z;
        assert!((z - p.takeoff_speed_m_s * DT).abs() < 1e-6, "{z}");
        let mut reached = false;
        for _ in 0..10_000 {
            if s.advance(&p, 0.5, DT) {
                reached = true;
                break;
            }
        }
        assert!(reached);
        s.takeoff_done();
        assert_eq!(
            s.source,
            Source::Hold {
                position_m: Vec3::new(0.0, 0.0, 0.5)
            }
        );
        // Not at height: the ramp ends but the take-off does not.
        let mut s = Setpoints {
            source: Source::Takeoff {
                position_m: Vec3::new(0.0, 0.0, 0.5),
                target_m: Vec3::new(0.0, 0.0, 0.5),
            },
            ..Setpoints::default()
        };
        assert!(!s.advance(&p, 0.2, DT));
    }

    #[test]
    fn the_landing_ramp_descends_at_the_landing_speed_to_its_floor() {
        let p = Params::full();
        let mut s = Setpoints::default();
        s.land_from(Vec3::new(1.0, 0.0, 1.0));
        s.advance(&p, 1.0, DT);
        let z = s.target_m(Vec3::ZERO).z;
        assert!((z - (1.0 - p.land_speed_m_s * DT)).abs() < 1e-6, "{z}");
        for _ in 0..100_000 {
            s.advance(&p, 0.0, DT);
        }
        assert!((s.target_m(Vec3::ZERO).z - (1.0 - LAND_RAMP_DEPTH_M)).abs() < 1e-5);
    }

    #[test]
    fn streamed_feed_forward_leads_the_setpoint_filter() {
        let mut s = Setpoints::default();
        s.stream(Setpoint {
            position_m: Vec3::new(1.0, 0.0, 1.0),
            velocity_m_s: Vec3::new(1.0, 0.0, 0.0),
            acceleration_m_s2: Vec3::ZERO,
            yaw: YawSetpoint::Angle(0.5),
        });
        assert_eq!(s.yaw_target_rad, 0.5);
        let (target, lead) = s.force_target_m(Vec3::ZERO, 5.0);
        assert_eq!(target, Vec3::new(1.0, 0.0, 1.0));
        // u = p + 3v/Λ.
        assert!((lead.x - 0.6).abs() < 1e-6, "{lead:?}");
        // A yaw step is slewed.
        s.slew_yaw(0.1);
        assert!((s.yaw_rad - 0.1).abs() < 1e-6);
    }

    #[test]
    fn manual_thrust_is_locked_until_a_zero_packet_and_zero_thrust_puts_it_down() {
        let mut s = Setpoints {
            source: Source::Manual(ManualInput {
                roll_deg: 0.0,
                pitch_deg: 0.0,
                yaw_rate_deg_s: 0.0,
                thrust: 40_000,
            }),
            ..Setpoints::default()
        };
        let out = s.manual_step(0.15, DT).expect("manual");
        assert_eq!(out.thrust_n, 0.0, "locked");
        s.manual_unlocked = true;
        let out = s.manual_step(0.15, DT).expect("manual");
        assert!(out.thrust_n > 0.3 && !out.put_down);
        if let Source::Manual(ref mut m) = s.source {
            m.thrust = 0;
        }
        let steps = (0..1000)
            .position(|_| s.manual_step(0.15, DT).expect("manual").put_down)
            .expect("put down");
        assert_eq!(steps + 1, (MANUAL_ZERO_S / DT).round() as usize);
        assert_eq!(Setpoints::default().manual_step(0.15, DT), None);
    }
}
