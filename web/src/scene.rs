//! What the 3D view draws, built from the console's state: the floor grid, geofence and
//! obstacles, each drone (coloured by status and selection) with its setpoint, force arrow and
//! trail, the waypoint path, and event flashes, with less detail per drone as the swarm grows
//! ([`Lod`]). Pure: the renderer uploads the result as it is.

use swarmdeck_protocol::console::{EventKind, FlightStatus};

use crate::geometry::{Instances, Lines};
use crate::math;
use crate::mission::WaypointList;
use crate::state::{self, ConsoleState, Selection};

/// Drawn drone scale (a Crazyflie is small: drawn larger to be seen and clicked).
pub const DRONE_SCALE: f32 = 1.8;
/// Force arrow length per newton [m/N].
pub const FORCE_ARROW_M_PER_N: f32 = 5.0;
/// Force magnitude drawn full red [N].
pub const FORCE_FULL_SCALE_N: f32 = 0.1;
/// Colour of a selected drone.
pub const SELECTED_RGBA: [f32; 4] = [1.0, 0.85, 0.2, 1.0];
/// Colour of the waypoint path and markers.
const WAYPOINT_RGBA: [f32; 4] = [1.0, 0.35, 0.9, 1.0];
/// Colour of setpoint markers and lines.
const SETPOINT_RGBA: [f32; 4] = [0.3, 1.0, 0.6, 1.0];
/// The identity rotation `[w, x, y, z]`.
const UPRIGHT: [f32; 4] = [1.0, 0.0, 0.0, 0.0];

/// How much detail each drone gets, by swarm size. On a software rasteriser the cost is per
/// primitive, so big swarms (a few pixels per drone at the distance they are seen from) get
/// fewer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Lod {
    /// Up to 200 drones: the full mesh, setpoint markers, arrows, full trails.
    #[default]
    Full,
    /// Up to 500: the simpler mesh and 12-point trails.
    Low,
    /// Above: flat diamonds, force arrows without their (sub-pixel) heads, 6-point trails,
    /// setpoint markers only on selected drones (every drone keeps its setpoint line).
    Far,
}

impl Lod {
    /// The detail for a swarm of `drones`.
    pub fn of(drones: usize) -> Self {
        match drones {
            0..=200 => Self::Full,
            201..=500 => Self::Low,
            _ => Self::Far,
        }
    }

    /// Trail points drawn per drone.
    pub fn trail_points(self) -> usize {
        match self {
            Self::Full => state::TRAIL_POINTS,
            Self::Low => 12,
            Self::Far => 6,
        }
    }
}

/// What the view shows besides the drones.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layers {
    /// Each drone's estimated disturbance force as an arrow.
    pub forces: bool,
    /// Each drone's recent path.
    pub trails: bool,
}

/// The geometry of one frame, drawn with one line list and four instanced meshes.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    /// Grid, boxes, setpoint lines, arrows, trails, paths.
    pub lines: Lines,
    /// Drones (drawn with the mesh of the frame's [`Lod`]).
    pub drones: Instances,
    /// Obstacles.
    pub cubes: Instances,
    /// Setpoints and waypoints.
    pub markers: Instances,
    /// Selection halos and event flashes (blended).
    pub glows: Instances,
    /// The detail this frame was built at.
    pub lod: Lod,
}

/// A drone's colour by flight status.
pub fn status_rgba(status: FlightStatus) -> [f32; 4] {
    match status {
        FlightStatus::EmergencyStop => [0.95, 0.2, 0.2, 1.0],
        FlightStatus::Unreachable | FlightStatus::FailsafeDescent => [0.6, 0.3, 0.6, 1.0],
        FlightStatus::CollisionReaction => [1.0, 0.5, 0.1, 1.0],
        FlightStatus::Idle | FlightStatus::Landed => [0.6, 0.62, 0.66, 1.0],
        _ => [0.55, 0.75, 1.0, 1.0],
    }
}

impl Scene {
    /// Rebuilds the frame at time `now_s` [s] (the page clock flashes are timed on), reusing
    /// the buffers' memory.
    pub fn build(
        &mut self,
        state: &ConsoleState,
        selection: &Selection,
        waypoints: &WaypointList,
        layers: Layers,
        now_s: f64,
    ) {
        self.lines.clear();
        self.drones.clear();
        self.cubes.clear();
        self.markers.clear();
        self.glows.clear();
        self.floor_and_obstacles(state);
        let lod = Lod::of(state.drones.len());
        self.lod = lod;
        self.drones_of(state, selection, layers, lod);
        self.waypoint_path(state, selection, waypoints);
        self.flashes(state, now_s);
    }

    fn floor_and_obstacles(&mut self, state: &ConsoleState) {
        let half = state
            .scene
            .as_ref()
            .map(|s| {
                s.geofence.min_m[..2]
                    .iter()
                    .chain(&s.geofence.max_m[..2])
                    .fold(0.0f32, |a, v| a.max(v.abs()))
            })
            .unwrap_or(3.0);
        self.lines.floor_grid((half + 1.0).ceil(), 0.5);
        let Some(scene) = &state.scene else {
            return;
        };
        self.lines.box_edges(
            scene.geofence.min_m,
            scene.geofence.max_m,
            [0.2, 0.8, 0.9, 0.8],
        );
        for o in &scene.obstacles {
            let centre = math::scale(math::add(o.min_m, o.max_m), 0.5);
            let size = math::sub(o.max_m, o.min_m);
            self.cubes
                .push(centre, UPRIGHT, size, [0.75, 0.45, 0.2, 1.0]);
            self.lines
                .box_edges(o.min_m, o.max_m, [1.0, 0.7, 0.35, 1.0]);
        }
    }

    fn drones_of(&mut self, state: &ConsoleState, selection: &Selection, layers: Layers, lod: Lod) {
        let far = lod == Lod::Far;
        let trail_points = lod.trail_points();
        for d in state.drones.values() {
            let selected = selection.contains(d.id);
            let colour = if selected {
                SELECTED_RGBA
            } else {
                status_rgba(d.status)
            };
            self.drones
                .push(d.position_m, d.attitude_wxyz, [DRONE_SCALE; 3], colour);
            if selected {
                self.glows.push(
                    d.position_m,
                    UPRIGHT,
                    [0.12, 0.12, 0.05],
                    [1.0, 0.85, 0.2, 0.25],
                );
            }
            let airborne = !matches!(d.status, FlightStatus::Idle | FlightStatus::Landed);
            if airborne {
                if !far || selected {
                    self.markers
                        .push(d.setpoint_m, UPRIGHT, [0.02; 3], SETPOINT_RGBA);
                }
                self.lines
                    .segment(d.position_m, d.setpoint_m, [0.3, 1.0, 0.6, 0.6]);
            }
            // A drone without a force estimate (stock firmware) gets no arrow (the drone
            // table's note says why).
            if layers.forces && !d.no_force_estimate {
                let f = d.force_n;
                let rgba = state::force_colour(math::length(f), FORCE_FULL_SCALE_N);
                let vector_m = math::scale(f, FORCE_ARROW_M_PER_N);
                if far {
                    self.lines
                        .segment(d.position_m, math::add(d.position_m, vector_m), rgba);
                } else {
                    self.lines.arrow(d.position_m, vector_m, rgba);
                }
            }
            if layers.trails
                && let Some(trail) = state.trails.get(&d.id)
            {
                let skip = trail.len().saturating_sub(trail_points);
                self.lines.fading_polyline(
                    trail.iter().skip(skip),
                    [colour[0], colour[1], colour[2], 0.7],
                );
            }
        }
    }

    /// From the selection's centroid through the points, each marked and dropped to the floor.
    fn waypoint_path(
        &mut self,
        state: &ConsoleState,
        selection: &Selection,
        waypoints: &WaypointList,
    ) {
        let wps = waypoints.points_m();
        if wps.is_empty() {
            return;
        }
        if let Some(c) = state.centroid_m(selection.ids()) {
            self.lines.segment(c, wps[0], [1.0, 0.35, 0.9, 0.4]);
        }
        for pair in wps.windows(2) {
            self.lines.segment(pair[0], pair[1], WAYPOINT_RGBA);
        }
        for p in wps {
            self.markers.push(*p, UPRIGHT, [0.04; 3], WAYPOINT_RGBA);
            self.lines
                .segment(*p, [p[0], p[1], 0.0], [1.0, 0.35, 0.9, 0.3]);
        }
    }

    /// A growing, fading sphere per recent event (green for a landing, red otherwise).
    fn flashes(&mut self, state: &ConsoleState, now_s: f64) {
        for f in &state.flashes {
            if let Some(d) = state.drones.get(&f.drone) {
                let k = f.progress(now_s);
                let r = 0.08 + 0.35 * k;
                let rgb = match f.kind {
                    EventKind::Landed => [0.3, 1.0, 0.5],
                    _ => [1.0, 0.25, 0.2],
                };
                self.glows.push(
                    d.position_m,
                    UPRIGHT,
                    [r; 3],
                    [rgb[0], rgb[1], rgb[2], 0.6 * (1.0 - k)],
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::INSTANCE_FLOATS;
    use crate::state::Flash;
    use crate::synthetic;

    /// A console that has seen the hello and one frame of a synthetic swarm of `n`.
    fn console(n: usize) -> ConsoleState {
        let mut s = ConsoleState {
            scene: Some(synthetic::scene(n)),
            ..ConsoleState::default()
        };
        s.apply_frame(synthetic::frame(n, 1, 0.0));
        s
    }

    const ALL: Layers = Layers {
        forces: true,
        trails: true,
    };
    const NONE: Layers = Layers {
        forces: false,
        trails: false,
    };

    /// The RGBA of instance `i`.
    fn rgba(inst: &Instances, i: usize) -> [f32; 4] {
        let f = &inst.floats[i * INSTANCE_FLOATS + 16..(i + 1) * INSTANCE_FLOATS];
        [f[0], f[1], f[2], f[3]]
    }

    #[test]
    fn detail_drops_with_swarm_size() {
        assert_eq!(Lod::of(0), Lod::Full);
        assert_eq!(Lod::of(200), Lod::Full);
        assert_eq!(Lod::of(201), Lod::Low);
        assert_eq!(Lod::of(500), Lod::Low);
        assert_eq!(Lod::of(501), Lod::Far);
        assert!(Lod::Full.trail_points() > Lod::Low.trail_points());
        assert!(Lod::Low.trail_points() > Lod::Far.trail_points());
    }

    #[test]
    fn every_flying_drone_has_a_setpoint_marker_and_the_selection_is_highlighted() {
        let state = console(9);
        let mut sel = Selection::default();
        sel.click(4);
        let mut scene = Scene::default();
        scene.build(&state, &sel, &WaypointList::default(), NONE, 0.0);
        assert_eq!(scene.lod, Lod::Full);
        assert_eq!(scene.drones.len(), 9);
        assert_eq!(scene.markers.len(), 9);
        // One halo, for the selected drone, drawn in the selection colour.
        assert_eq!(scene.glows.len(), 1);
        assert_eq!(rgba(&scene.drones, 4), SELECTED_RGBA);
        assert_eq!(rgba(&scene.drones, 3), status_rgba(FlightStatus::Flying));
        let obstacles = state.scene.as_ref().map_or(0, |s| s.obstacles.len());
        assert_eq!(scene.cubes.len() as usize, obstacles);
    }

    #[test]
    fn far_swarms_mark_setpoints_only_on_the_selection() {
        let state = console(600);
        let mut sel = Selection::default();
        sel.set_many([1, 2, 3], false);
        let mut scene = Scene::default();
        scene.build(&state, &sel, &WaypointList::default(), NONE, 0.0);
        assert_eq!(scene.lod, Lod::Far);
        assert_eq!(scene.drones.len(), 600);
        assert_eq!(scene.markers.len(), 3);
    }

    #[test]
    fn force_arrows_and_trails_are_layers() {
        let mut state = console(4);
        for k in 2..10 {
            state.apply_frame(synthetic::frame(4, k, k as f64 * 0.1));
        }
        let sel = Selection::default();
        let wps = WaypointList::default();
        let mut plain = Scene::default();
        plain.build(&state, &sel, &wps, NONE, 0.0);
        let mut forces = Scene::default();
        forces.build(
            &state,
            &sel,
            &wps,
            Layers {
                forces: true,
                trails: false,
            },
            0.0,
        );
        let mut all = Scene::default();
        all.build(&state, &sel, &wps, ALL, 0.0);
        let (p, f, a) = (
            plain.lines.vertices(),
            forces.lines.vertices(),
            all.lines.vertices(),
        );
        // An arrow with its head is 5 segments (10 vertices) per drone with a force.
        assert!(f >= p + 4 * 10, "{p} {f}");
        assert!(a > f, "{f} {a}");
    }

    #[test]
    fn waypoints_get_markers_and_a_path_and_flashes_fade() {
        let mut state = console(2);
        let mut wps = WaypointList::default();
        wps.push([0.0, 0.0, 1.0], None).expect("inside");
        wps.push([1.0, 0.0, 1.0], None).expect("inside");
        state.flashes.push(Flash {
            drone: 1,
            kind: EventKind::Landed,
            started_s: 10.0,
        });
        let sel = Selection::default();
        let mut scene = Scene::default();
        scene.build(&state, &sel, &wps, NONE, 10.0);
        assert_eq!(scene.markers.len(), 2 + 2);
        assert_eq!(scene.glows.len(), 1);
        let fresh = rgba(&scene.glows, 0)[3];
        scene.build(&state, &sel, &wps, NONE, 10.5);
        let later = rgba(&scene.glows, 0)[3];
        assert!(later < fresh, "{fresh} {later}");
    }
}
