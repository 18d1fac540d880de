//! The waypoint list being edited: add, move, delete, checked against the geofence before
//! anything is sent, and turned into a `waypoints` command; and what a click in the 3D view
//! means ([`click_intent`]).

use swarmdeck_protocol::console::{Aabb, Command, MAX_WAYPOINTS};

/// Why an edit was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum Refusal {
    /// The point is outside the geofence.
    OutsideGeofence([f32; 3]),
    /// The list is full.
    TooMany,
    /// No such waypoint.
    NoSuchIndex(usize),
    /// A number is not finite.
    NotFinite,
}

impl core::fmt::Display for Refusal {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::OutsideGeofence(p) => write!(
                f,
                "({:.2}, {:.2}, {:.2}) m is outside the geofence",
                p[0], p[1], p[2]
            ),
            Self::TooMany => write!(f, "at most {MAX_WAYPOINTS} waypoints"),
            Self::NoSuchIndex(i) => write!(f, "no waypoint {}", i + 1),
            Self::NotFinite => f.write_str("not a finite position"),
        }
    }
}

/// Checks a target point against the geofence (when one is known).
pub fn check_point(point_m: [f32; 3], geofence: Option<&Aabb>) -> Result<(), Refusal> {
    if !point_m.iter().all(|v| v.is_finite()) {
        return Err(Refusal::NotFinite);
    }
    match geofence {
        Some(g) if !g.contains(point_m) => Err(Refusal::OutsideGeofence(point_m)),
        _ => Ok(()),
    }
}

/// The waypoint list.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WaypointList {
    points_m: Vec<[f32; 3]>,
}

impl WaypointList {
    /// The points, in flying order (world) [m].
    pub fn points_m(&self) -> &[[f32; 3]] {
        &self.points_m
    }

    /// `true` when there are no points.
    pub fn is_empty(&self) -> bool {
        self.points_m.is_empty()
    }

    /// Appends a point inside the geofence.
    pub fn push(&mut self, point_m: [f32; 3], geofence: Option<&Aabb>) -> Result<(), Refusal> {
        check_point(point_m, geofence)?;
        if self.points_m.len() >= MAX_WAYPOINTS {
            return Err(Refusal::TooMany);
        }
        self.points_m.push(point_m);
        Ok(())
    }

    /// Moves point `index` to a new place inside the geofence.
    pub fn move_to(
        &mut self,
        index: usize,
        point_m: [f32; 3],
        geofence: Option<&Aabb>,
    ) -> Result<(), Refusal> {
        check_point(point_m, geofence)?;
        let slot = self
            .points_m
            .get_mut(index)
            .ok_or(Refusal::NoSuchIndex(index))?;
        *slot = point_m;
        Ok(())
    }

    /// Deletes point `index`.
    pub fn remove(&mut self, index: usize) -> Result<[f32; 3], Refusal> {
        if index < self.points_m.len() {
            Ok(self.points_m.remove(index))
        } else {
            Err(Refusal::NoSuchIndex(index))
        }
    }

    /// Deletes every point.
    pub fn clear(&mut self) {
        self.points_m.clear();
    }

    /// The mission command, re-checking every point (the geofence may have changed), or
    /// `None` for an empty list.
    pub fn to_command(&self, geofence: Option<&Aabb>) -> Result<Option<Command>, Refusal> {
        for p in &self.points_m {
            check_point(*p, geofence)?;
        }
        Ok((!self.points_m.is_empty()).then(|| Command::Waypoints {
            waypoints: self.points_m.clone(),
            speed_m_s: None,
        }))
    }
}

/// Height a click flies to or places a waypoint at when the height field is empty [m].
pub const DEFAULT_CLICK_HEIGHT_M: f32 = 1.0;
/// A selection whose centroid is below this is on the ground: a click sends it to the height
/// field's value instead of its own height [m].
pub const GROUNDED_BELOW_M: f32 = 0.15;

/// What a click (a press that did not move) in the 3D view asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ClickIntent {
    /// Select the drone (toggle it in or out of the selection with shift).
    Pick {
        /// The drone under the cursor.
        id: u32,
        /// Shift held: toggle instead of replace.
        toggle: bool,
    },
    /// Add a waypoint here [m].
    AddWaypoint([f32; 3]),
    /// Fly the selection here [m].
    GoTo([f32; 3]),
    /// Nothing (the click missed the floor).
    Nothing,
}

/// The meaning of a click: `picked` is the drone under the cursor (if any), `floor_m` where the
/// cursor's ray meets the floor, `waypoint` whether the click places a waypoint (alt, or ctrl
/// without shift), `centroid_m` the selection's centroid and `height_m` the height field.
///
/// A drone under the cursor is picked unless the click places a waypoint; on the floor, a
/// shift or waypoint click adds a waypoint at the height field's value, and a plain click
/// sends the selection there at its own height (or the field's, when it is on the ground).
pub fn click_intent(
    picked: Option<u32>,
    floor_m: Option<[f32; 3]>,
    shift: bool,
    waypoint: bool,
    centroid_m: Option<[f32; 3]>,
    height_m: Option<f32>,
) -> ClickIntent {
    if !waypoint && let Some(id) = picked {
        return ClickIntent::Pick { id, toggle: shift };
    }
    let Some(floor) = floor_m else {
        return ClickIntent::Nothing;
    };
    let field = height_m.unwrap_or(DEFAULT_CLICK_HEIGHT_M);
    if waypoint || shift {
        return ClickIntent::AddWaypoint([floor[0], floor[1], field]);
    }
    let z = match centroid_m {
        Some(c) if c[2] > GROUNDED_BELOW_M => c[2],
        _ => field,
    };
    ClickIntent::GoTo([floor[0], floor[1], z])
}

#[cfg(test)]
mod tests {
    use super::*;

    const FENCE: Aabb = Aabb {
        min_m: [-2.0, -2.0, 0.0],
        max_m: [2.0, 2.0, 2.0],
    };

    #[test]
    fn points_outside_the_geofence_are_refused() {
        let mut list = WaypointList::default();
        assert!(list.push([0.0, 0.0, 1.0], Some(&FENCE)).is_ok());
        assert_eq!(
            list.push([3.0, 0.0, 1.0], Some(&FENCE)),
            Err(Refusal::OutsideGeofence([3.0, 0.0, 1.0]))
        );
        assert_eq!(
            list.push([0.0, f32::NAN, 1.0], None),
            Err(Refusal::NotFinite)
        );
        assert_eq!(list.points_m().len(), 1);
        assert_eq!(
            list.move_to(0, [0.0, 0.0, 2.5], Some(&FENCE)),
            Err(Refusal::OutsideGeofence([0.0, 0.0, 2.5]))
        );
        assert_eq!(list.points_m()[0], [0.0, 0.0, 1.0]);
    }

    #[test]
    fn edits_move_and_delete_points_in_order() {
        let mut list = WaypointList::default();
        for x in [0.0, 1.0, -1.0] {
            list.push([x, 0.0, 1.0], Some(&FENCE)).expect("inside");
        }
        list.move_to(1, [1.0, 1.0, 1.5], Some(&FENCE))
            .expect("inside");
        assert_eq!(list.remove(0), Ok([0.0, 0.0, 1.0]));
        assert_eq!(list.remove(7), Err(Refusal::NoSuchIndex(7)));
        assert_eq!(list.points_m(), &[[1.0, 1.0, 1.5], [-1.0, 0.0, 1.0]]);
        let json = serde_json::to_value(
            list.to_command(Some(&FENCE))
                .expect("inside")
                .expect("non-empty"),
        )
        .expect("serialises");
        assert_eq!(
            json,
            serde_json::json!({"type": "waypoints", "waypoints": [[1.0, 1.0, 1.5], [-1.0, 0.0, 1.0]]})
        );
        list.clear();
        assert_eq!(list.to_command(None), Ok(None));
    }

    #[test]
    fn a_full_list_refuses_more() {
        let mut list = WaypointList::default();
        for _ in 0..MAX_WAYPOINTS {
            list.push([0.0, 0.0, 1.0], None).expect("room");
        }
        assert_eq!(list.push([0.0, 0.0, 1.0], None), Err(Refusal::TooMany));
    }

    #[test]
    fn a_click_picks_a_drone_unless_it_places_a_waypoint() {
        let floor = Some([1.0, 2.0, 0.0]);
        assert_eq!(
            click_intent(Some(3), floor, false, false, None, None),
            ClickIntent::Pick {
                id: 3,
                toggle: false
            }
        );
        assert_eq!(
            click_intent(Some(3), floor, true, false, None, None),
            ClickIntent::Pick {
                id: 3,
                toggle: true
            }
        );
        assert_eq!(
            click_intent(Some(3), floor, false, true, None, Some(0.8)),
            ClickIntent::AddWaypoint([1.0, 2.0, 0.8])
        );
    }

    #[test]
    fn a_floor_click_adds_a_waypoint_with_shift_and_flies_the_selection_without() {
        let floor = Some([1.0, 2.0, 0.0]);
        assert_eq!(
            click_intent(None, floor, true, false, None, None),
            ClickIntent::AddWaypoint([1.0, 2.0, DEFAULT_CLICK_HEIGHT_M])
        );
        // Airborne selection: keeps its height; on the ground: the height field's.
        assert_eq!(
            click_intent(None, floor, false, false, Some([0.0, 0.0, 0.7]), Some(1.2)),
            ClickIntent::GoTo([1.0, 2.0, 0.7])
        );
        assert_eq!(
            click_intent(None, floor, false, false, Some([0.0, 0.0, 0.02]), Some(1.2)),
            ClickIntent::GoTo([1.0, 2.0, 1.2])
        );
        assert_eq!(
            click_intent(None, None, false, false, None, None),
            ClickIntent::Nothing
        );
    }
}
