//! Gamepad and keyboard input mapped to manual-control demands, pure and device-free: the
//! browser half reads the Gamepad API and key events and hands plain snapshots to these
//! functions.
//!
//! Standard mapping (W3C Gamepad): axes 0/1 left stick x/y (y down positive), 2/3 right stick;
//! buttons 0 A, 1 B, 8 Back/Select.

use serde::{Deserialize, Serialize};

/// What a button can do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Action {
    /// Take off the selection.
    Takeoff,
    /// Land the selection.
    Land,
    /// Emergency stop every drone.
    EmergencyStop,
}

/// Which pad axis or button does what; stored as JSON in `localStorage`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GamepadMapping {
    /// Axis for sideways velocity (right positive).
    pub axis_vx: usize,
    /// Axis for forward velocity (stick up is negative on the pad, inverted here).
    pub axis_vy: usize,
    /// Axis for vertical velocity (stick up is negative on the pad, inverted here).
    pub axis_vz: usize,
    /// Axis for yaw rate (stick right turns clockwise).
    pub axis_yaw: usize,
    /// Button for take-off.
    pub button_takeoff: usize,
    /// Button for landing.
    pub button_land: usize,
    /// Button for the emergency stop.
    pub button_estop: usize,
    /// Dead zone of the sticks, as a fraction of full deflection.
    pub dead_zone: f32,
    /// Stick directions relative to the camera's heading (else: world x/y).
    pub camera_relative: bool,
}

impl Default for GamepadMapping {
    fn default() -> Self {
        Self {
            axis_vx: 0,
            axis_vy: 1,
            axis_vz: 3,
            axis_yaw: 2,
            button_takeoff: 0,
            button_land: 1,
            button_estop: 8,
            dead_zone: 0.15,
            camera_relative: true,
        }
    }
}

impl GamepadMapping {
    /// Parses a stored mapping; anything unreadable gives the default.
    pub fn from_json_or_default(text: Option<&str>) -> Self {
        text.and_then(|t| serde_json::from_str::<Self>(t).ok())
            .map(|m| Self {
                dead_zone: if m.dead_zone.is_finite() {
                    m.dead_zone.clamp(0.0, 0.9)
                } else {
                    0.15
                },
                ..m
            })
            .unwrap_or_default()
    }

    /// The mapping as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }
}

/// One reading of a pad: axis values in `[-1, 1]` and which buttons are pressed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PadSnapshot {
    /// Axis values.
    pub axes: Vec<f32>,
    /// Pressed buttons.
    pub buttons: Vec<bool>,
}

/// A manual-control demand: velocity (stick frame or world) and yaw rate, each in `[-1, 1]`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Demand {
    /// Right, forward, up.
    pub axes: [f32; 3],
    /// Yaw rate, positive counter-clockwise.
    pub yaw: f32,
}

impl Demand {
    /// `true` if any part is non-zero.
    pub fn is_active(&self) -> bool {
        self.axes.iter().chain([&self.yaw]).any(|a| *a != 0.0)
    }

    /// Rotates the horizontal part from the camera's frame (forward = away from the eye) to
    /// world x/y, for a camera whose eye sits at heading `camera_yaw_rad` around its target.
    pub fn camera_to_world(self, camera_yaw_rad: f32) -> Self {
        // Forward on screen is from the eye to the target: heading camera_yaw + π.
        let (s, c) = camera_yaw_rad.sin_cos();
        let forward = [-c, -s];
        let right = [-s, c];
        let [r, f, u] = self.axes;
        let x = r * right[0] + f * forward[0];
        let y = r * right[1] + f * forward[1];
        Self {
            axes: [x.clamp(-1.0, 1.0), y.clamp(-1.0, 1.0), u],
            yaw: self.yaw,
        }
    }
}

/// A stick value with the dead zone removed and the rest rescaled to reach ±1; NaN gives 0.
pub fn apply_dead_zone(value: f32, dead_zone: f32) -> f32 {
    if !value.is_finite() {
        return 0.0;
    }
    let v = value.clamp(-1.0, 1.0);
    let dz = dead_zone.clamp(0.0, 0.99);
    if v.abs() <= dz {
        0.0
    } else {
        v.signum() * (v.abs() - dz) / (1.0 - dz)
    }
}

/// The demand of a pad reading under a mapping (stick frame: right, forward, up).
pub fn map_pad(pad: &PadSnapshot, mapping: &GamepadMapping) -> Demand {
    let axis =
        |i: usize| apply_dead_zone(pad.axes.get(i).copied().unwrap_or(0.0), mapping.dead_zone);
    Demand {
        axes: [
            axis(mapping.axis_vx),
            -axis(mapping.axis_vy),
            -axis(mapping.axis_vz),
        ],
        yaw: -axis(mapping.axis_yaw),
    }
}

/// The actions whose buttons are pressed in a reading.
pub fn pressed_actions(pad: &PadSnapshot, mapping: &GamepadMapping) -> Vec<Action> {
    let pressed = |i: usize| pad.buttons.get(i).copied().unwrap_or(false);
    [
        (mapping.button_takeoff, Action::Takeoff),
        (mapping.button_land, Action::Land),
        (mapping.button_estop, Action::EmergencyStop),
    ]
    .into_iter()
    .filter(|(b, _)| pressed(*b))
    .map(|(_, a)| a)
    .collect()
}

/// Turns "held" into "just pressed", so a held button fires once.
#[derive(Debug, Default, Clone)]
pub struct EdgeDetector {
    held: Vec<Action>,
}

impl EdgeDetector {
    /// The actions pressed now that were not pressed at the previous call.
    pub fn update(&mut self, now: &[Action]) -> Vec<Action> {
        let fresh = now
            .iter()
            .filter(|a| !self.held.contains(a))
            .copied()
            .collect();
        self.held = now.to_vec();
        fresh
    }
}

/// What a key does, by `KeyboardEvent.code`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KeyRole {
    /// Adds to the demand while held: (right, forward, up, yaw).
    Axis([f32; 4]),
    /// Fires once on press.
    Action(Action),
}

/// The keyboard layout: WASD/arrows move, R/F up/down, Q/E yaw, T take off, L land, Escape
/// (and Space outside form controls) emergency stop.
pub fn key_role(code: &str) -> Option<KeyRole> {
    Some(match code {
        "KeyW" | "ArrowUp" => KeyRole::Axis([0.0, 1.0, 0.0, 0.0]),
        "KeyS" | "ArrowDown" => KeyRole::Axis([0.0, -1.0, 0.0, 0.0]),
        "KeyA" | "ArrowLeft" => KeyRole::Axis([-1.0, 0.0, 0.0, 0.0]),
        "KeyD" | "ArrowRight" => KeyRole::Axis([1.0, 0.0, 0.0, 0.0]),
        "KeyR" => KeyRole::Axis([0.0, 0.0, 1.0, 0.0]),
        "KeyF" => KeyRole::Axis([0.0, 0.0, -1.0, 0.0]),
        "KeyQ" => KeyRole::Axis([0.0, 0.0, 0.0, 1.0]),
        "KeyE" => KeyRole::Axis([0.0, 0.0, 0.0, -1.0]),
        "KeyT" => KeyRole::Action(Action::Takeoff),
        "KeyL" => KeyRole::Action(Action::Land),
        "Escape" | "Space" => KeyRole::Action(Action::EmergencyStop),
        _ => return None,
    })
}

/// The demand of the held keys (stick frame), each part clamped to `[-1, 1]`.
pub fn keyboard_demand<'a>(held_codes: impl IntoIterator<Item = &'a str>) -> Demand {
    let mut sum = [0.0f32; 4];
    for code in held_codes {
        if let Some(KeyRole::Axis(a)) = key_role(code) {
            for (s, v) in sum.iter_mut().zip(a) {
                *s += v;
            }
        }
    }
    let c = |v: f32| v.clamp(-1.0, 1.0);
    Demand {
        axes: [c(sum[0]), c(sum[1]), c(sum[2])],
        yaw: c(sum[3]),
    }
}

/// How often manual input is sent while active [s].
pub const MANUAL_PERIOD_S: f64 = 0.05;
/// How long zeros are still sent after the input goes idle [s], so the drone stops at once
/// rather than at the server's dead-man time-out.
pub const MANUAL_TRAILING_S: f64 = 0.2;

/// Paces manual messages: ~20 Hz while the input is active, a short trail of zeros after.
#[derive(Debug, Default, Clone)]
pub struct ManualPacer {
    last_sent_s: Option<f64>,
    last_active_s: Option<f64>,
}

impl ManualPacer {
    /// Given the time and the current demand, the demand to send now, if any.
    pub fn tick(&mut self, now_s: f64, demand: Demand) -> Option<Demand> {
        if demand.is_active() {
            self.last_active_s = Some(now_s);
        }
        let recently_active = self
            .last_active_s
            .is_some_and(|t| now_s - t <= MANUAL_TRAILING_S);
        if !recently_active {
            return None;
        }
        let due = self
            .last_sent_s
            .is_none_or(|t| now_s - t >= MANUAL_PERIOD_S - 1e-6);
        if due {
            self.last_sent_s = Some(now_s);
            Some(demand)
        } else {
            None
        }
    }

    /// `true` while the pacer is sending.
    pub fn is_sending(&self, now_s: f64) -> bool {
        self.last_active_s
            .is_some_and(|t| now_s - t <= MANUAL_TRAILING_S)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    #[test]
    fn dead_zone_zeroes_small_values_and_rescales_the_rest() {
        assert_eq!(apply_dead_zone(0.1, 0.15), 0.0);
        assert_eq!(apply_dead_zone(-0.15, 0.15), 0.0);
        assert!(close(apply_dead_zone(1.0, 0.15), 1.0));
        assert!(close(apply_dead_zone(-0.575, 0.15), -0.5));
        assert_eq!(apply_dead_zone(f32::NAN, 0.1), 0.0);
        assert!(close(apply_dead_zone(3.0, 0.1), 1.0));
    }

    #[test]
    fn standard_mapping_turns_stick_up_into_forward_and_climb() {
        let pad = PadSnapshot {
            axes: vec![0.5, -1.0, 1.0, -1.0],
            buttons: vec![],
        };
        let m = GamepadMapping {
            dead_zone: 0.0,
            ..GamepadMapping::default()
        };
        let d = map_pad(&pad, &m);
        assert_eq!(d.axes, [0.5, 1.0, 1.0]);
        // Right stick right: clockwise, negative yaw.
        assert_eq!(d.yaw, -1.0);
    }

    #[test]
    fn missing_axes_read_as_zero() {
        let d = map_pad(&PadSnapshot::default(), &GamepadMapping::default());
        assert!(!d.is_active());
    }

    #[test]
    fn remapped_buttons_fire_their_actions_once() {
        let m = GamepadMapping {
            button_estop: 3,
            ..GamepadMapping::default()
        };
        let mut pad = PadSnapshot {
            axes: vec![],
            buttons: vec![false, false, false, true, false, false, false, false, true],
        };
        let mut edges = EdgeDetector::default();
        assert_eq!(
            edges.update(&pressed_actions(&pad, &m)),
            vec![Action::EmergencyStop]
        );
        assert_eq!(edges.update(&pressed_actions(&pad, &m)), vec![]);
        pad.buttons[3] = false;
        pad.buttons[0] = true;
        assert_eq!(
            edges.update(&pressed_actions(&pad, &m)),
            vec![Action::Takeoff]
        );
    }

    #[test]
    fn mapping_round_trips_and_bad_json_gives_the_default() {
        let m = GamepadMapping {
            axis_vx: 4,
            dead_zone: 0.3,
            ..GamepadMapping::default()
        };
        assert_eq!(GamepadMapping::from_json_or_default(Some(&m.to_json())), m);
        assert_eq!(
            GamepadMapping::from_json_or_default(Some("{nope")),
            GamepadMapping::default()
        );
        assert_eq!(
            GamepadMapping::from_json_or_default(Some(r#"{"dead_zone": 5}"#)).dead_zone,
            0.9
        );
    }

    #[test]
    fn camera_relative_forward_points_away_from_the_eye() {
        // Eye on the -y side of the target (heading -90°): forward is +y.
        let d = Demand {
            axes: [0.0, 1.0, 0.0],
            yaw: 0.0,
        }
        .camera_to_world(-core::f32::consts::FRAC_PI_2);
        assert!(close(d.axes[0], 0.0) && close(d.axes[1], 1.0), "{d:?}");
        let r = Demand {
            axes: [1.0, 0.0, 0.0],
            yaw: 0.0,
        }
        .camera_to_world(-core::f32::consts::FRAC_PI_2);
        assert!(close(r.axes[0], 1.0) && close(r.axes[1], 0.0), "{r:?}");
    }

    #[test]
    fn keyboard_sums_and_clamps_held_keys() {
        let d = keyboard_demand(["KeyW", "ArrowUp", "KeyD", "KeyR", "KeyQ", "KeyX"]);
        assert_eq!(d.axes, [1.0, 1.0, 1.0]);
        assert_eq!(d.yaw, 1.0);
        assert_eq!(keyboard_demand(["KeyA", "KeyD"]).axes[0], 0.0);
        assert_eq!(
            key_role("Escape"),
            Some(KeyRole::Action(Action::EmergencyStop))
        );
    }

    #[test]
    fn pacer_sends_at_twenty_hertz_then_a_short_trail_of_zeros() {
        let mut p = ManualPacer::default();
        let on = Demand {
            axes: [1.0, 0.0, 0.0],
            yaw: 0.0,
        };
        let sent: usize = (0..60)
            .filter(|i| p.tick(*i as f64 / 60.0, on).is_some())
            .count();
        assert!((19..=21).contains(&sent), "{sent}");
        let t0 = 1.0;
        let trail: usize = (0..60)
            .filter(|i| p.tick(t0 + *i as f64 / 60.0, Demand::default()).is_some())
            .count();
        assert!((3..=5).contains(&trail), "{trail}");
        assert!(!p.is_sending(3.0));
        assert_eq!(p.tick(3.0, Demand::default()), None);
    }
}
