//! The pointer gesture machine of the 3D view: presses, moves and releases of mouse, pen or
//! fingers in, camera moves, selection boxes, clicks and waypoint drags out. Pure: the browser
//! half feeds it pointer events (with what is under the cursor) and carries out the
//! [`Effect`]s, so every gesture is tested natively.
//!
//! The bindings (also in the page's help text):
//! - left drag: orbit; shift + left drag, middle or right drag, ctrl + shift drag: pan;
//! - ctrl (or cmd) + drag: box selection (with shift: added to the selection);
//! - a press that moves less than [`CLICK_SLOP_PX`] is a click (shift, alt and ctrl kept);
//! - a press on a waypoint marker drags the waypoint;
//! - two fingers: pinch zoom and pan; when one lifts, the other orbits.

use std::collections::BTreeMap;

/// Drag distance below which a press is a click [CSS px].
pub const CLICK_SLOP_PX: f32 = 5.0;

/// One pointer press.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Press {
    /// The pointer's id (one per finger or mouse).
    pub pointer: i32,
    /// Where, in canvas CSS pixels.
    pub at_px: [f32; 2],
    /// The DOM button number (0 left, 1 middle, 2 right).
    pub button: i16,
    /// Shift held.
    pub shift: bool,
    /// Alt held.
    pub alt: bool,
    /// Ctrl (or cmd) held.
    pub ctrl: bool,
    /// The waypoint marker under the press, if any (picked by the caller).
    pub on_waypoint: Option<usize>,
}

/// What the browser half does in answer to a pointer event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Effect {
    /// Orbit the camera by a pointer movement [px].
    Orbit {
        /// Horizontal movement [px].
        dx_px: f32,
        /// Vertical movement [px].
        dy_px: f32,
    },
    /// Pan the camera by a pointer movement [px].
    Pan {
        /// Horizontal movement [px].
        dx_px: f32,
        /// Vertical movement [px].
        dy_px: f32,
    },
    /// Zoom the camera: its distance times this factor.
    Zoom {
        /// Distance ratio (< 1 closer).
        factor: f32,
    },
    /// Draw the selection rectangle between two corners [px].
    ShowBox {
        /// Where the drag started.
        start_px: [f32; 2],
        /// Where the pointer is.
        now_px: [f32; 2],
    },
    /// Select the drones inside the rectangle (and hide it).
    SelectInBox {
        /// Where the drag started.
        start_px: [f32; 2],
        /// Where it ended.
        end_px: [f32; 2],
        /// Add to the selection instead of replacing it.
        add: bool,
    },
    /// A click (a press that did not move).
    Click {
        /// Where [px].
        at_px: [f32; 2],
        /// Shift held.
        shift: bool,
        /// Place a waypoint rather than pick or go to (alt, or ctrl without shift).
        waypoint: bool,
    },
    /// Move waypoint `index` to where the pointer is [px].
    MoveWaypoint {
        /// The waypoint's place in the list.
        index: usize,
        /// The pointer [px].
        to_px: [f32; 2],
    },
}

/// What a press is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Gesture {
    None,
    /// Pressed, not moved far yet: a click if released now.
    Pending {
        start: [f32; 2],
        shift: bool,
        alt: bool,
        ctrl: bool,
    },
    Orbit {
        last: [f32; 2],
    },
    Pan {
        last: [f32; 2],
    },
    Box {
        start: [f32; 2],
        now: [f32; 2],
        add: bool,
    },
    Waypoint {
        index: usize,
    },
    Pinch {
        distance: f32,
        mid: [f32; 2],
    },
}

/// The pointers down and the gesture they make.
#[derive(Debug, Clone)]
pub struct Gestures {
    gesture: Gesture,
    pointers: BTreeMap<i32, [f32; 2]>,
}

impl Default for Gestures {
    fn default() -> Self {
        Self {
            gesture: Gesture::None,
            pointers: BTreeMap::new(),
        }
    }
}

impl Gestures {
    /// A pointer went down.
    pub fn down(&mut self, press: Press) -> Vec<Effect> {
        let p = press.at_px;
        self.pointers.insert(press.pointer, p);
        match self.pointers.len() {
            2 => {
                let (a, b) = self.two_pointers().unwrap_or((p, p));
                self.gesture = Gesture::Pinch {
                    distance: dist(a, b),
                    mid: mid(a, b),
                };
                return Vec::new();
            }
            n if n > 2 => return Vec::new(),
            _ => {}
        }
        self.gesture = if press.button == 1 || press.button == 2 || (press.shift && press.ctrl) {
            Gesture::Pan { last: p }
        } else if let Some(index) = press.on_waypoint {
            Gesture::Waypoint { index }
        } else {
            Gesture::Pending {
                start: p,
                shift: press.shift,
                alt: press.alt,
                ctrl: press.ctrl,
            }
        };
        Vec::new()
    }

    /// A pointer moved to `at_px` (pointers not pressed are ignored).
    pub fn moved(&mut self, pointer: i32, at_px: [f32; 2]) -> Vec<Effect> {
        let Some(slot) = self.pointers.get_mut(&pointer) else {
            return Vec::new();
        };
        *slot = at_px;
        let p = at_px;
        match self.gesture {
            Gesture::Pending {
                start, shift, ctrl, ..
            } => {
                if dist(start, p) <= CLICK_SLOP_PX {
                    return Vec::new();
                }
                // Far enough: the drag starts where the press was, and this move applies.
                self.gesture = if ctrl {
                    Gesture::Box {
                        start,
                        now: start,
                        add: shift,
                    }
                } else if shift {
                    Gesture::Pan { last: start }
                } else {
                    Gesture::Orbit { last: start }
                };
                self.moved(pointer, at_px)
            }
            Gesture::Orbit { last } => {
                self.gesture = Gesture::Orbit { last: p };
                vec![Effect::Orbit {
                    dx_px: p[0] - last[0],
                    dy_px: p[1] - last[1],
                }]
            }
            Gesture::Pan { last } => {
                self.gesture = Gesture::Pan { last: p };
                vec![Effect::Pan {
                    dx_px: p[0] - last[0],
                    dy_px: p[1] - last[1],
                }]
            }
            Gesture::Box { start, add, .. } => {
                self.gesture = Gesture::Box { start, now: p, add };
                vec![Effect::ShowBox {
                    start_px: start,
                    now_px: p,
                }]
            }
            Gesture::Waypoint { index } => vec![Effect::MoveWaypoint { index, to_px: p }],
            Gesture::Pinch { distance, mid: m0 } => {
                let Some((a, b)) = self.two_pointers() else {
                    return Vec::new();
                };
                let d = dist(a, b);
                let m = mid(a, b);
                self.gesture = Gesture::Pinch {
                    distance: d,
                    mid: m,
                };
                let mut out = Vec::with_capacity(2);
                if d > 1.0 {
                    out.push(Effect::Zoom {
                        factor: distance / d,
                    });
                }
                out.push(Effect::Pan {
                    dx_px: m[0] - m0[0],
                    dy_px: m[1] - m0[1],
                });
                out
            }
            Gesture::None => Vec::new(),
        }
    }

    /// A pointer went up (or was cancelled).
    pub fn up(&mut self, pointer: i32) -> Vec<Effect> {
        self.pointers.remove(&pointer);
        match core::mem::replace(&mut self.gesture, Gesture::None) {
            Gesture::Pending {
                start,
                shift,
                alt,
                ctrl,
            } => vec![Effect::Click {
                at_px: start,
                shift,
                waypoint: alt || (ctrl && !shift),
            }],
            Gesture::Box { start, now, add } => vec![Effect::SelectInBox {
                start_px: start,
                end_px: now,
                add,
            }],
            Gesture::Pinch { .. } => {
                // One finger left: keep orbiting from where it is.
                if let Some(&p) = self.pointers.values().next() {
                    self.gesture = Gesture::Orbit { last: p };
                }
                Vec::new()
            }
            _ => Vec::new(),
        }
    }

    /// Whether a selection box is being drawn (the page hides it otherwise).
    pub fn drawing_box(&self) -> bool {
        matches!(self.gesture, Gesture::Box { .. })
    }

    /// How many pointers are down.
    pub fn pointers_down(&self) -> usize {
        self.pointers.len()
    }

    fn two_pointers(&self) -> Option<([f32; 2], [f32; 2])> {
        let mut it = self.pointers.values().copied();
        Some((it.next()?, it.next()?))
    }
}

fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

fn mid(a: [f32; 2], b: [f32; 2]) -> [f32; 2] {
    [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn press(at: [f32; 2]) -> Press {
        Press {
            pointer: 1,
            at_px: at,
            button: 0,
            shift: false,
            alt: false,
            ctrl: false,
            on_waypoint: None,
        }
    }

    #[test]
    fn a_press_that_stays_put_is_a_click() {
        let mut g = Gestures::default();
        assert!(g.down(press([10.0, 10.0])).is_empty());
        assert!(g.moved(1, [12.0, 11.0]).is_empty());
        assert_eq!(
            g.up(1),
            [Effect::Click {
                at_px: [10.0, 10.0],
                shift: false,
                waypoint: false
            }]
        );
        assert_eq!(g.pointers_down(), 0);
    }

    #[test]
    fn a_left_drag_orbits_from_the_press_point() {
        let mut g = Gestures::default();
        g.down(press([10.0, 10.0]));
        assert_eq!(
            g.moved(1, [30.0, 10.0]),
            [Effect::Orbit {
                dx_px: 20.0,
                dy_px: 0.0
            }]
        );
        assert_eq!(
            g.moved(1, [30.0, 15.0]),
            [Effect::Orbit {
                dx_px: 0.0,
                dy_px: 5.0
            }]
        );
        assert!(g.up(1).is_empty());
    }

    #[test]
    fn shift_drag_and_right_drag_pan() {
        let mut g = Gestures::default();
        g.down(Press {
            shift: true,
            ..press([0.0, 0.0])
        });
        assert_eq!(
            g.moved(1, [0.0, 9.0]),
            [Effect::Pan {
                dx_px: 0.0,
                dy_px: 9.0
            }]
        );
        g.up(1);
        g.down(Press {
            button: 2,
            ..press([0.0, 0.0])
        });
        // A right press pans at once, even within the click slop.
        assert_eq!(
            g.moved(1, [1.0, 0.0]),
            [Effect::Pan {
                dx_px: 1.0,
                dy_px: 0.0
            }]
        );
    }

    #[test]
    fn ctrl_drag_draws_a_box_and_selects_in_it() {
        let mut g = Gestures::default();
        g.down(Press {
            ctrl: true,
            shift: true,
            ..press([5.0, 5.0])
        });
        // ctrl + shift at the press is a pan (the help text's binding) ...
        assert!(matches!(g.moved(1, [40.0, 40.0])[0], Effect::Pan { .. }));
        g.up(1);
        // ... ctrl alone draws a box.
        g.down(Press {
            ctrl: true,
            ..press([5.0, 5.0])
        });
        assert_eq!(
            g.moved(1, [40.0, 30.0]),
            [Effect::ShowBox {
                start_px: [5.0, 5.0],
                now_px: [40.0, 30.0]
            }]
        );
        assert!(g.drawing_box());
        assert_eq!(
            g.up(1),
            [Effect::SelectInBox {
                start_px: [5.0, 5.0],
                end_px: [40.0, 30.0],
                add: false
            }]
        );
        assert!(!g.drawing_box());
    }

    #[test]
    fn alt_click_and_ctrl_click_place_waypoints_and_shift_click_toggles() {
        let mut g = Gestures::default();
        for (shift, alt, ctrl, waypoint) in [
            (false, true, false, true),
            (false, false, true, true),
            (true, false, false, false),
        ] {
            g.down(Press {
                shift,
                alt,
                ctrl,
                ..press([1.0, 2.0])
            });
            assert_eq!(
                g.up(1),
                [Effect::Click {
                    at_px: [1.0, 2.0],
                    shift,
                    waypoint
                }]
            );
        }
    }

    #[test]
    fn a_press_on_a_waypoint_drags_it() {
        let mut g = Gestures::default();
        g.down(Press {
            on_waypoint: Some(3),
            ..press([1.0, 1.0])
        });
        assert_eq!(
            g.moved(1, [2.0, 1.0]),
            [Effect::MoveWaypoint {
                index: 3,
                to_px: [2.0, 1.0]
            }]
        );
        assert!(g.up(1).is_empty());
    }

    #[test]
    fn two_fingers_pinch_zoom_and_pan_then_one_orbits() {
        let mut g = Gestures::default();
        g.down(press([0.0, 0.0]));
        g.down(Press {
            pointer: 2,
            ..press([100.0, 0.0])
        });
        // Spread to 200 px, midpoint moved 50 px right: zoom in by 2, pan 50.
        assert_eq!(
            g.moved(2, [200.0, 0.0]),
            [
                Effect::Zoom { factor: 0.5 },
                Effect::Pan {
                    dx_px: 50.0,
                    dy_px: 0.0
                }
            ]
        );
        assert!(g.up(2).is_empty());
        assert_eq!(
            g.moved(1, [0.0, 10.0]),
            [Effect::Orbit {
                dx_px: 0.0,
                dy_px: 10.0
            }]
        );
    }

    #[test]
    fn moves_of_pointers_not_pressed_do_nothing() {
        let mut g = Gestures::default();
        assert!(g.moved(9, [1.0, 1.0]).is_empty());
        assert!(g.up(9).is_empty());
        g.down(press([0.0, 0.0]));
        assert!(g.moved(9, [100.0, 100.0]).is_empty());
    }
}
