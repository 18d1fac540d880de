//! Trajectories the server streams as full-state setpoints: minimum-jerk segments (quintic in
//! time, zero velocity and acceleration at both ends), chained through waypoints.

/// Shortest time a segment may take [s].
pub const MIN_SEGMENT_S: f32 = 0.5;

/// Peak speed of a minimum-jerk segment is this times its mean speed.
const PEAK_OVER_MEAN: f32 = 1.875;

/// A point of a trajectory: what a full-state setpoint carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryPoint {
    /// Position (world) [m].
    pub position_m: [f32; 3],
    /// Velocity (world) [m/s].
    pub velocity_m_s: [f32; 3],
    /// Acceleration (world) [m/s²].
    pub acceleration_m_s2: [f32; 3],
    /// Heading [rad].
    pub yaw_rad: f32,
}

/// One minimum-jerk move from `from_m` to `to_m` in `duration_s`, the heading turning the
/// short way from `yaw_from_rad` to `yaw_to_rad` on the same time law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Start [m].
    pub from_m: [f32; 3],
    /// End [m].
    pub to_m: [f32; 3],
    /// Start heading [rad].
    pub yaw_from_rad: f32,
    /// End heading [rad].
    pub yaw_to_rad: f32,
    /// Length in time [s].
    pub duration_s: f32,
}

/// Wraps an angle to (−π, π] [rad].
pub fn wrap_pi(a: f32) -> f32 {
    let two_pi = std::f32::consts::TAU;
    let mut x = (a + std::f32::consts::PI).rem_euclid(two_pi) - std::f32::consts::PI;
    if x <= -std::f32::consts::PI {
        x += two_pi;
    }
    x
}

fn distance(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

impl Segment {
    /// A move whose peak speed is `speed_m_s` (at least [`MIN_SEGMENT_S`] long).
    pub fn at_speed(
        from_m: [f32; 3],
        to_m: [f32; 3],
        yaw_from_rad: f32,
        yaw_to_rad: f32,
        speed_m_s: f32,
    ) -> Self {
        let d = distance(from_m, to_m);
        let duration_s = (PEAK_OVER_MEAN * d / speed_m_s.max(1e-3)).max(MIN_SEGMENT_S);
        Self {
            from_m,
            to_m,
            yaw_from_rad,
            yaw_to_rad,
            duration_s,
        }
    }

    /// The point `t_s` after the segment's start (clamped to the segment).
    pub fn eval(&self, t_s: f32) -> TrajectoryPoint {
        let big_t = self.duration_s.max(1e-3);
        let tau = (t_s / big_t).clamp(0.0, 1.0);
        let (t2, t3) = (tau * tau, tau * tau * tau);
        let s = 10.0 * t3 - 15.0 * t3 * tau + 6.0 * t3 * t2;
        let ds = (30.0 * t2 - 60.0 * t3 + 30.0 * t2 * t2) / big_t;
        let dds = (60.0 * tau - 180.0 * t2 + 120.0 * t3) / (big_t * big_t);
        let mut p = TrajectoryPoint {
            position_m: [0.0; 3],
            velocity_m_s: [0.0; 3],
            acceleration_m_s2: [0.0; 3],
            yaw_rad: 0.0,
        };
        for i in 0..3 {
            let d = self.to_m[i] - self.from_m[i];
            p.position_m[i] = self.from_m[i] + d * s;
            p.velocity_m_s[i] = d * ds;
            p.acceleration_m_s2[i] = d * dds;
        }
        let dyaw = wrap_pi(self.yaw_to_rad - self.yaw_from_rad);
        p.yaw_rad = wrap_pi(self.yaw_from_rad + dyaw * s);
        p
    }
}

/// Segments flown one after the other.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    segments: Vec<Segment>,
    /// Start time of each segment, from the trajectory's start [s].
    starts_s: Vec<f32>,
    /// When the trajectory started (flight time) [s].
    pub t0_s: f64,
}

impl Trajectory {
    /// A trajectory through `points` (from `start_m`), each leg at `speed_m_s`, starting at
    /// flight time `t0_s`; the heading goes to `yaw_to_rad` on the first leg.
    pub fn through(
        start_m: [f32; 3],
        points: &[[f32; 3]],
        yaw_from_rad: f32,
        yaw_to_rad: f32,
        speed_m_s: f32,
        t0_s: f64,
    ) -> Self {
        let mut segments = Vec::with_capacity(points.len());
        let mut starts_s = Vec::with_capacity(points.len());
        let (mut from, mut t, mut yaw) = (start_m, 0.0f32, yaw_from_rad);
        for (k, &p) in points.iter().enumerate() {
            let yaw_to = if k == 0 { yaw_to_rad } else { yaw };
            let seg = Segment::at_speed(from, p, yaw, yaw_to, speed_m_s);
            starts_s.push(t);
            t += seg.duration_s;
            segments.push(seg);
            from = p;
            yaw = yaw_to;
        }
        Self {
            segments,
            starts_s,
            t0_s,
        }
    }

    /// Total length [s].
    pub fn duration_s(&self) -> f32 {
        match (self.starts_s.last(), self.segments.last()) {
            (Some(s), Some(seg)) => s + seg.duration_s,
            _ => 0.0,
        }
    }

    /// Number of segments (waypoints).
    pub fn len(&self) -> usize {
        self.segments.len()
    }

    /// `true` without segments.
    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }

    /// The segment flown at flight time `now_s`, and the point there.
    pub fn eval(&self, now_s: f64) -> Option<(usize, TrajectoryPoint)> {
        let t = (now_s - self.t0_s).max(0.0) as f32;
        let k = self.starts_s.iter().rposition(|&s| s <= t)?;
        Some((k, self.segments[k].eval(t - self.starts_s[k])))
    }

    /// The last point.
    pub fn end(&self) -> Option<[f32; 3]> {
        self.segments.last().map(|s| s.to_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_starts_and_ends_at_rest_and_peaks_at_the_asked_speed() {
        let s = Segment::at_speed([0.0; 3], [2.0, 0.0, 0.0], 0.0, 0.0, 1.0);
        let a = s.eval(0.0);
        let b = s.eval(s.duration_s);
        assert_eq!(a.position_m, [0.0; 3]);
        assert!((b.position_m[0] - 2.0).abs() < 1e-5);
        assert!(a.velocity_m_s[0].abs() < 1e-6 && b.velocity_m_s[0].abs() < 1e-5);
        let mid = s.eval(s.duration_s / 2.0);
        assert!((mid.velocity_m_s[0] - 1.0).abs() < 1e-3, "{mid:?}");
        // Velocity is the derivative of position.
        let h = 1e-3;
        let num = (s.eval(0.3 + h).position_m[0] - s.eval(0.3 - h).position_m[0]) / (2.0 * h);
        assert!((num - s.eval(0.3).velocity_m_s[0]).abs() < 1e-2);
    }

    #[test]
    fn yaw_turns_the_short_way() {
        let s = Segment::at_speed([0.0; 3], [1.0, 0.0, 0.0], 3.0, -3.0, 1.0);
        let mid = s.eval(s.duration_s / 2.0).yaw_rad;
        assert!(mid.abs() > 3.0, "went through zero: {mid}");
    }

    #[test]
    fn a_trajectory_visits_every_waypoint_in_order() {
        let t = Trajectory::through(
            [0.0, 0.0, 0.5],
            &[[1.0, 0.0, 0.5], [1.0, 1.0, 0.5]],
            0.0,
            0.0,
            1.0,
            10.0,
        );
        assert_eq!(t.len(), 2);
        let (k, p) = t.eval(10.0 + f64::from(t.starts_s[1])).unwrap();
        assert_eq!(k, 1);
        assert!((p.position_m[0] - 1.0).abs() < 1e-5 && p.position_m[1].abs() < 1e-5);
        let (k, p) = t.eval(100.0).unwrap();
        assert_eq!(k, 1);
        assert!((p.position_m[1] - 1.0).abs() < 1e-5);
    }
}
