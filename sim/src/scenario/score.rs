//! Matching the firmware's collision and landing events against their physical causes, and
//! the crash checks: pure functions of what the runner recorded, so that they can be tested
//! with injected events.
//!
//! # Windows
//!
//! - A `collision_detected` event of drone `d` at `t` has a physical cause when one of `d`'s
//!   causes (a push, a drone–drone contact, a box or floor contact) was active at some time in
//!   `[t − COLLISION_WINDOW_S, t]`, i.e. its interval `[start, end]` satisfies
//!   `start ≤ t` and `end ≥ t − COLLISION_WINDOW_S`. 0.6 s covers the firmware's band-pass
//!   delay and the longest (250 ms) push with margin.
//! - A `landing_detected` event at `t` has a cause only while an actual landing is under way
//!   and the drone is on something: a land command to that drone at `c` with
//!   `c ≤ t ≤ c + LANDING_WINDOW_S`, and a floor, box or drone contact active in
//!   `[t − COLLISION_WINDOW_S, t + LANDING_TOUCH_TOLERANCE_S]`. A landing event at any other time, or in mid-air during a
//!   landing (the motors cut above the floor), is false.
//!
//! "Armed": the firmware's collision detector re-arms 1.5 s after take-off and after each
//! reaction; an event is counted whenever it is raised inside the scored window, armed or not
//! (an event the firmware raises is one the drone reacts to).

use swarmdeck_firmware::math::Vec3;

/// Longest time from the start of a cause to the collision event it explains [s]; an event
/// also counts as caused while its cause is still active.
pub const COLLISION_WINDOW_S: f64 = 0.6;
/// A landing event still counts as caused when the touch-down comes this soon after it [s]
/// (a detection a few centimetres above the floor: in 0.1 s a drone falls 5 cm).
pub const LANDING_TOUCH_TOLERANCE_S: f64 = 0.1;
/// Longest time from a land command to the landing event it explains [s].
pub const LANDING_WINDOW_S: f64 = 12.0;
/// A contact (floor, box or another drone) at a speed above this is a crash [m/s].
pub const CRASH_SPEED_M_S: f32 = 1.0;
/// A tilt beyond this is a crash (upside down) [deg].
pub const CRASH_TILT_DEG: f32 = 90.0;

/// What a scored event was.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ScoredKind {
    /// `collision_detected`, with the estimated direction (unit, mocap frame).
    Collision {
        /// Estimated force direction `c_d` (mocap frame).
        direction: Vec3,
    },
    /// `landing_detected`.
    Landing,
}

/// One event the scorer looks at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScoredEvent {
    /// Time [s].
    pub t_s: f64,
    /// Drone index.
    pub drone: usize,
    /// Kind.
    pub kind: ScoredKind,
}

/// A physical cause of a collision event, active over `[start_s, end_s]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cause {
    /// Drone index.
    pub drone: usize,
    /// Start [s].
    pub start_s: f64,
    /// End [s] (≥ start).
    pub end_s: f64,
    /// Push force direction in the mocap frame (unit), for pushes only; `None` for contacts.
    pub push_direction: Option<Vec3>,
}

/// The scorer's input: events, causes, land commands and the scored window.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScorerInput {
    /// Events raised (collision and landing detections).
    pub events: Vec<ScoredEvent>,
    /// Pushes and contacts.
    pub causes: Vec<Cause>,
    /// Land commands `(t [s], drone)`.
    pub land_commands: Vec<(f64, usize)>,
    /// Scored window `[start, end]` [s].
    pub window_s: [f64; 2],
}

/// What the matching found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Matching {
    /// Events in the window without a physical cause (collision and landing).
    pub false_detections: usize,
    /// Of those, landing events outside a landing.
    pub false_landings: usize,
    /// Pushes in the window (causes with a push direction).
    pub pushes: usize,
    /// Pushes with a collision event within the window after their start.
    pub detected: usize,
    /// Per detected push: delay from push start to event [s].
    pub delays_s: Vec<f64>,
    /// Per detected push: angle between `c_d` and the push force [deg].
    pub direction_errors_deg: Vec<f64>,
    /// Indices (into `events`) of the false ones.
    pub false_indices: Vec<usize>,
}

/// Angle between two vectors [deg]; 180° when either is zero or not finite.
pub fn angle_deg(a: Vec3, b: Vec3) -> f64 {
    let (na, nb) = (a.norm(), b.norm());
    if !(na > 0.0 && nb > 0.0 && na.is_finite() && nb.is_finite()) {
        return 180.0;
    }
    f64::from((a.dot(b) / (na * nb)).clamp(-1.0, 1.0))
        .acos()
        .to_degrees()
}

/// Matches the events of `input` against causes and land commands (see the module doc).
/// Each push is matched to at most one (its first unmatched) collision event; other collision
/// events a push explains (a second detection of the same bump) are not false.
pub fn match_events(input: &ScorerInput) -> Matching {
    let [w0, w1] = input.window_s;
    let in_window = |t: f64| t >= w0 && t <= w1;
    let mut m = Matching::default();
    let mut used = vec![false; input.events.len()];
    for c in &input.causes {
        let Some(dir) = c.push_direction else {
            continue;
        };
        if !in_window(c.start_s) {
            continue;
        }
        m.pushes += 1;
        let hit = input.events.iter().enumerate().position(|(j, e)| {
            !used[j]
                && e.drone == c.drone
                && matches!(e.kind, ScoredKind::Collision { .. })
                && e.t_s >= c.start_s
                && e.t_s <= c.start_s + COLLISION_WINDOW_S
        });
        if let Some(j) = hit {
            used[j] = true;
            m.detected += 1;
            let e = input.events[j];
            m.delays_s.push(e.t_s - c.start_s);
            if let ScoredKind::Collision { direction } = e.kind {
                m.direction_errors_deg.push(angle_deg(direction, dir));
            }
        }
    }
    for (j, e) in input.events.iter().enumerate() {
        if !in_window(e.t_s) || used[j] {
            continue;
        }
        let caused = match e.kind {
            ScoredKind::Collision { .. } => input.causes.iter().any(|c| {
                c.drone == e.drone && c.start_s <= e.t_s && c.end_s >= e.t_s - COLLISION_WINDOW_S
            }),
            // A landing needs a land command under way and the drone on something: a landing
            // detected in mid-air (motors cut above the floor) is false.
            ScoredKind::Landing => {
                input
                    .land_commands
                    .iter()
                    .any(|&(t, d)| d == e.drone && t <= e.t_s && e.t_s <= t + LANDING_WINDOW_S)
                    && input.causes.iter().any(|c| {
                        c.drone == e.drone
                            && c.push_direction.is_none()
                            && c.start_s <= e.t_s + LANDING_TOUCH_TOLERANCE_S
                            && c.end_s >= e.t_s - COLLISION_WINDOW_S
                    })
            }
        };
        if !caused {
            m.false_detections += 1;
            if e.kind == ScoredKind::Landing {
                m.false_landings += 1;
            }
            m.false_indices.push(j);
        }
    }
    m
}

/// One sample of a drone's truth for the crash check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrashSample {
    /// Speed [m/s].
    pub speed_m_s: f32,
    /// Tilt from level [deg].
    pub tilt_deg: f32,
    /// Touching the floor, a box or another drone.
    pub contact: bool,
    /// What it touched, for the reason text.
    pub contact_what: &'static str,
}

/// Why `s` is a crash, if it is: a contact at more than [`CRASH_SPEED_M_S`] or a tilt beyond
/// [`CRASH_TILT_DEG`].
pub fn crash_reason(s: &CrashSample) -> Option<String> {
    if !s.tilt_deg.is_finite() || s.tilt_deg > CRASH_TILT_DEG {
        return Some(format!(
            "tilt {:.0}° beyond {CRASH_TILT_DEG:.0}°",
            s.tilt_deg
        ));
    }
    if s.contact && (s.speed_m_s > CRASH_SPEED_M_S || s.speed_m_s.is_nan()) {
        return Some(format!(
            "{} contact at {:.2} m/s (above {CRASH_SPEED_M_S} m/s)",
            s.contact_what, s.speed_m_s
        ));
    }
    None
}

/// The tilt [deg] a commanded acceleration `a` [m/s²] needs: `atan(|a_xy| / (g + a_z))`
/// (90° when the commanded vertical acceleration cancels gravity or more).
pub fn required_tilt_deg(a: Vec3) -> f64 {
    const G: f64 = 9.81;
    let axy = f64::from(a.x).hypot(f64::from(a.y));
    let up = G + f64::from(a.z);
    if !axy.is_finite() || !up.is_finite() {
        return 90.0;
    }
    if up <= 0.0 {
        return 90.0;
    }
    axy.atan2(up).to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn push(drone: usize, start: f64, dir: Vec3) -> Cause {
        Cause {
            drone,
            start_s: start,
            end_s: start + 0.02,
            push_direction: Some(dir),
        }
    }

    fn collision(t: f64, drone: usize, dir: Vec3) -> ScoredEvent {
        ScoredEvent {
            t_s: t,
            drone,
            kind: ScoredKind::Collision { direction: dir },
        }
    }

    #[test]
    fn a_detected_push_gives_delay_and_direction_error() {
        let input = ScorerInput {
            events: vec![collision(1.1, 0, Vec3::Y)],
            causes: vec![push(0, 1.0, Vec3::X)],
            window_s: [0.0, 10.0],
            ..ScorerInput::default()
        };
        let m = match_events(&input);
        assert_eq!((m.pushes, m.detected, m.false_detections), (1, 1, 0));
        assert!((m.delays_s[0] - 0.1).abs() < 1e-9);
        assert!((m.direction_errors_deg[0] - 90.0).abs() < 1e-3);
    }

    #[test]
    fn a_scenario_with_an_injected_false_event_reports_it() {
        let mut input = ScorerInput {
            events: vec![collision(1.1, 0, Vec3::X)],
            causes: vec![push(0, 1.0, Vec3::X)],
            land_commands: vec![(8.0, 0)],
            window_s: [0.0, 10.0],
        };
        assert_eq!(match_events(&input).false_detections, 0);
        // A collision 2 s after the push, one on the other drone, a landing before the command.
        input.events.push(collision(3.1, 0, Vec3::X));
        input.events.push(collision(1.1, 1, Vec3::X));
        input.events.push(ScoredEvent {
            t_s: 5.0,
            drone: 0,
            kind: ScoredKind::Landing,
        });
        let m = match_events(&input);
        assert_eq!(m.false_detections, 3);
        assert_eq!(m.false_landings, 1);
        assert_eq!(m.false_indices, vec![1, 2, 3]);
    }

    #[test]
    fn contacts_and_land_commands_explain_events_and_the_window_bounds_the_count() {
        let input = ScorerInput {
            events: vec![
                collision(2.3, 0, Vec3::X),
                ScoredEvent {
                    t_s: 9.0,
                    drone: 0,
                    kind: ScoredKind::Landing,
                },
                // Outside the window: not counted.
                collision(20.0, 0, Vec3::X),
            ],
            causes: vec![
                Cause {
                    drone: 0,
                    start_s: 1.0,
                    end_s: 2.0,
                    push_direction: None,
                },
                // Touch-down.
                Cause {
                    drone: 0,
                    start_s: 8.95,
                    end_s: 10.0,
                    push_direction: None,
                },
            ],
            land_commands: vec![(8.0, 0)],
            window_s: [0.0, 10.0],
        };
        let m = match_events(&input);
        assert_eq!((m.pushes, m.false_detections), (0, 0));
        // The same landing event without the touch-down (detected in mid-air): false.
        let mut mid_air = input.clone();
        mid_air.causes.pop();
        let m = match_events(&mid_air);
        assert_eq!((m.false_detections, m.false_landings), (1, 1));
        // Just past the window after the contact ended: false.
        let mut late = input.clone();
        late.events[0].t_s = 2.0 + COLLISION_WINDOW_S + 0.01;
        assert_eq!(match_events(&late).false_detections, 1);
    }

    #[test]
    fn a_second_event_for_one_push_is_not_false_but_an_undetected_push_is_missed() {
        let input = ScorerInput {
            events: vec![collision(1.1, 0, Vec3::X), collision(1.3, 0, Vec3::X)],
            causes: vec![push(0, 1.0, Vec3::X), push(0, 5.0, Vec3::Y)],
            window_s: [0.0, 10.0],
            ..ScorerInput::default()
        };
        let m = match_events(&input);
        assert_eq!((m.pushes, m.detected, m.false_detections), (2, 1, 0));
    }

    #[test]
    fn crash_checks() {
        let ok = CrashSample {
            speed_m_s: 0.5,
            tilt_deg: 10.0,
            contact: true,
            contact_what: "floor",
        };
        assert_eq!(crash_reason(&ok), None);
        let fast = CrashSample {
            speed_m_s: 1.5,
            ..ok
        };
        assert!(crash_reason(&fast).is_some_and(|r| r.contains("floor")));
        let flying_fast = CrashSample {
            contact: false,
            ..fast
        };
        assert_eq!(crash_reason(&flying_fast), None);
        let flipped = CrashSample {
            tilt_deg: 120.0,
            ..ok
        };
        assert!(crash_reason(&flipped).is_some());
        let nan = CrashSample {
            tilt_deg: f32::NAN,
            ..ok
        };
        assert!(crash_reason(&nan).is_some());
    }

    #[test]
    fn required_tilt_of_simple_accelerations() {
        assert!(required_tilt_deg(Vec3::ZERO).abs() < 1e-9);
        assert!((required_tilt_deg(Vec3::new(9.81, 0.0, 0.0)) - 45.0).abs() < 1e-3);
        assert!((required_tilt_deg(Vec3::new(0.0, 1.0, -20.0)) - 90.0).abs() < 1e-9);
        assert!((required_tilt_deg(Vec3::new(f32::NAN, 0.0, 0.0)) - 90.0).abs() < 1e-9);
        assert!(angle_deg(Vec3::ZERO, Vec3::X) == 180.0);
    }
}
