//! What the console knows: the scene, the latest drone states, short trails, per-drone plot
//! histories, the event log, replay state, the selection, event flashes and the reconnect
//! back-off. Fed with [`ServerMessage`]s; no clock is read here (time is passed in).

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use swarmdeck_protocol::console::{
    DroneState, Event, EventKind, ReplayStatus, Scene, ServerMessage, TelemetryFrame,
};

use crate::math;

/// Points kept per trail.
pub const TRAIL_POINTS: usize = 48;
/// Least distance between two trail points [m].
pub const TRAIL_STEP_M: f32 = 0.03;
/// Samples kept per plot history (10 s at 30 Hz).
pub const PLOT_SAMPLES: usize = 300;
/// Events kept in the log.
pub const EVENT_LOG_LEN: usize = 200;
/// How long an event flash lasts [s].
pub const FLASH_S: f64 = 1.2;

/// A ring buffer of the last `capacity` items.
#[derive(Debug, Clone)]
pub struct Ring<T> {
    items: VecDeque<T>,
    capacity: usize,
}

impl<T> Ring<T> {
    /// An empty ring.
    pub fn new(capacity: usize) -> Self {
        Self {
            items: VecDeque::with_capacity(capacity),
            capacity: capacity.max(1),
        }
    }

    /// Adds an item, dropping the oldest when full.
    pub fn push(&mut self, item: T) {
        if self.items.len() == self.capacity {
            self.items.pop_front();
        }
        self.items.push_back(item);
    }

    /// The items, oldest first.
    pub fn iter(&self) -> impl DoubleEndedIterator<Item = &T> + ExactSizeIterator {
        self.items.iter()
    }

    /// The newest item.
    pub fn last(&self) -> Option<&T> {
        self.items.back()
    }

    /// How many items.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// `true` when empty.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}

/// One plot sample of one drone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlotSample {
    /// Flight time [s].
    pub t_s: f64,
    /// Position [m].
    pub position_m: [f32; 3],
    /// Setpoint [m].
    pub setpoint_m: [f32; 3],
    /// Roll, pitch, yaw [rad].
    pub attitude_rad: [f32; 3],
    /// Collective thrust [N].
    pub thrust_n: f32,
    /// Magnitude of the estimated external force [N].
    pub force_n: f32,
}

impl PlotSample {
    /// The sample of a drone state at time `t_s`.
    pub fn of(d: &DroneState, t_s: f64) -> Self {
        Self {
            t_s,
            position_m: d.position_m,
            setpoint_m: d.setpoint_m,
            attitude_rad: math::quat_to_euler_rad(d.attitude_wxyz),
            thrust_n: d.thrust_n,
            force_n: math::length(d.force_n),
        }
    }
}

/// Smallest and largest of a series, widened so a flat series still has a range.
pub fn plot_range(values: impl IntoIterator<Item = f32>) -> Option<(f32, f32)> {
    let (lo, hi) =
        values
            .into_iter()
            .filter(|v| v.is_finite())
            .fold(None, |acc: Option<(f32, f32)>, v| match acc {
                None => Some((v, v)),
                Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
            })?;
    let pad = ((hi - lo) * 0.1).max(0.05);
    Some((lo - pad, hi + pad))
}

/// A short-lived highlight at a drone (collision, landing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flash {
    /// The drone.
    pub drone: u32,
    /// What happened.
    pub kind: EventKind,
    /// When (the caller's clock) [s].
    pub started_s: f64,
}

impl Flash {
    /// Progress from 0 (new) to 1 (gone) at time `now_s`.
    pub fn progress(&self, now_s: f64) -> f32 {
        ((now_s - self.started_s) / FLASH_S).clamp(0.0, 1.0) as f32
    }
}

/// Which events flash in the view.
pub fn flashes_for(kind: EventKind) -> bool {
    matches!(
        kind,
        EventKind::Collision
            | EventKind::Landed
            | EventKind::EmergencyStop
            | EventKind::GeofenceBreach
    )
}

/// The console's state.
#[derive(Debug, Clone)]
pub struct ConsoleState {
    /// The scene from the last hello.
    pub scene: Option<Scene>,
    /// The server's version from the last hello.
    pub server_version: Option<String>,
    /// The latest state of each drone, by id.
    pub drones: BTreeMap<u32, DroneState>,
    /// Recent positions of each drone.
    pub trails: BTreeMap<u32, Ring<[f32; 3]>>,
    /// Plot history of each drone.
    pub plots: BTreeMap<u32, Ring<PlotSample>>,
    /// The event log, oldest first.
    pub events: Ring<Event>,
    /// Events added since the panel last drew them.
    pub events_added: usize,
    /// Replay state, when replaying.
    pub replay: Option<ReplayStatus>,
    /// Active event flashes.
    pub flashes: Vec<Flash>,
    /// The last frame's number and time.
    pub last_seq: Option<u64>,
    /// Flight time of the last frame [s].
    pub t_s: f64,
    /// Frames received.
    pub frames: u64,
    /// `true` when the set of drone ids changed since the panel last drew it.
    pub roster_changed: bool,
}

impl Default for ConsoleState {
    fn default() -> Self {
        Self {
            scene: None,
            server_version: None,
            drones: BTreeMap::new(),
            trails: BTreeMap::new(),
            plots: BTreeMap::new(),
            events: Ring::new(EVENT_LOG_LEN),
            events_added: 0,
            replay: None,
            flashes: Vec::new(),
            last_seq: None,
            t_s: 0.0,
            frames: 0,
            roster_changed: false,
        }
    }
}

/// What a server message needs from the caller besides the state change.
#[derive(Debug, Clone, PartialEq)]
pub enum Reaction {
    /// Nothing.
    None,
    /// A hello arrived: the scene may have changed.
    Hello,
    /// A reply to request `request`: `Ok(())` or the error message.
    Reply(u64, Result<(), String>),
}

impl ConsoleState {
    /// Parses and applies one message from the server.
    pub fn apply_text(&mut self, text: &str, now_s: f64) -> Result<Reaction, String> {
        let msg: ServerMessage =
            serde_json::from_str(text).map_err(|e| format!("unreadable server message: {e}"))?;
        Ok(self.apply(msg, now_s))
    }

    /// Applies one message from the server.
    pub fn apply(&mut self, msg: ServerMessage, now_s: f64) -> Reaction {
        match msg {
            ServerMessage::Hello {
                server_version,
                scene,
                replay,
                events,
            } => {
                self.scene = Some(scene);
                self.server_version = Some(server_version);
                self.replay = replay;
                self.events = Ring::new(EVENT_LOG_LEN);
                self.events_added = events.len();
                for e in events {
                    self.events.push(e);
                }
                Reaction::Hello
            }
            ServerMessage::Telemetry { frame } => {
                self.apply_frame(frame);
                Reaction::None
            }
            ServerMessage::Event { event } => {
                self.push_event(event, now_s);
                Reaction::None
            }
            ServerMessage::Reply { request, ok, error } => match (ok, error) {
                (_, Some(err)) => Reaction::Reply(request, Err(err.message)),
                _ => Reaction::Reply(request, Ok(())),
            },
            ServerMessage::Replay { status } => {
                self.replay = Some(status);
                Reaction::None
            }
        }
    }

    /// Adds an event to the log (and a flash where it is one of those).
    pub fn push_event(&mut self, event: Event, now_s: f64) {
        if let Some(drone) = event.drone.filter(|_| flashes_for(event.kind)) {
            self.flashes.push(Flash {
                drone,
                kind: event.kind,
                started_s: now_s,
            });
        }
        self.events.push(event);
        self.events_added += 1;
    }

    /// Drops finished flashes.
    pub fn expire_flashes(&mut self, now_s: f64) {
        self.flashes.retain(|f| f.progress(now_s) < 1.0);
    }

    /// Applies a telemetry frame: latest states, trails, plots. A replay seek backwards (a
    /// frame time earlier than the last) clears trails and plots.
    pub fn apply_frame(&mut self, frame: TelemetryFrame) {
        if frame.t_s < self.t_s {
            self.trails.clear();
            self.plots.clear();
        }
        self.t_s = frame.t_s;
        self.last_seq = Some(frame.seq);
        self.frames += 1;
        let before: Vec<u32> = self.drones.keys().copied().collect();
        let ids: Vec<u32> = frame.drones.iter().map(|d| d.id).collect();
        let mut sorted = ids.clone();
        sorted.sort_unstable();
        if sorted != before {
            self.roster_changed = true;
            self.drones.retain(|id, _| ids.contains(id));
            self.trails.retain(|id, _| ids.contains(id));
            self.plots.retain(|id, _| ids.contains(id));
        }
        for d in frame.drones {
            let trail = self
                .trails
                .entry(d.id)
                .or_insert_with(|| Ring::new(TRAIL_POINTS));
            let far_enough = trail
                .last()
                .is_none_or(|p| math::length(math::sub(*p, d.position_m)) >= TRAIL_STEP_M);
            if far_enough && d.position_m.iter().all(|v| v.is_finite()) {
                trail.push(d.position_m);
            }
            self.plots
                .entry(d.id)
                .or_insert_with(|| Ring::new(PLOT_SAMPLES))
                .push(PlotSample::of(&d, frame.t_s));
            self.drones.insert(d.id, d);
        }
    }

    /// The centroid of the given drones' positions, if any of them is known.
    pub fn centroid_m(&self, ids: &BTreeSet<u32>) -> Option<[f32; 3]> {
        let pts: Vec<[f32; 3]> = ids
            .iter()
            .filter_map(|id| self.drones.get(id).map(|d| d.position_m))
            .collect();
        if pts.is_empty() {
            return None;
        }
        let sum = pts.iter().fold([0.0; 3], |a, p| math::add(a, *p));
        Some(math::scale(sum, 1.0 / pts.len() as f32))
    }
}

/// Which drones are selected.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Selection {
    ids: BTreeSet<u32>,
}

impl Selection {
    /// The selected ids.
    pub fn ids(&self) -> &BTreeSet<u32> {
        &self.ids
    }

    /// `true` if `id` is selected.
    pub fn contains(&self, id: u32) -> bool {
        self.ids.contains(&id)
    }

    /// A plain click on a drone: it alone is selected.
    pub fn click(&mut self, id: u32) {
        self.ids.clear();
        self.ids.insert(id);
    }

    /// A shift-click: add or remove one drone.
    pub fn toggle(&mut self, id: u32) {
        if !self.ids.remove(&id) {
            self.ids.insert(id);
        }
    }

    /// A drag box: these drones, added to the selection when `add` (shift) or instead of it.
    pub fn set_many(&mut self, ids: impl IntoIterator<Item = u32>, add: bool) {
        if !add {
            self.ids.clear();
        }
        self.ids.extend(ids);
    }

    /// Nothing selected.
    pub fn clear(&mut self) {
        self.ids.clear();
    }

    /// Keeps only drones that exist.
    pub fn retain_known(&mut self, known: &BTreeMap<u32, DroneState>) {
        self.ids.retain(|id| known.contains_key(id));
    }

    /// The selection as a list, for a command's `drones`.
    pub fn to_vec(&self) -> Vec<u32> {
        self.ids.iter().copied().collect()
    }
}

/// Exponential reconnect back-off: 0.5 s, 1 s, 2 s, … up to 8 s; reset once connected.
#[derive(Debug, Clone, Default)]
pub struct Backoff {
    attempts: u32,
}

impl Backoff {
    /// First delay [s].
    pub const BASE_S: f64 = 0.5;
    /// Longest delay [s].
    pub const MAX_S: f64 = 8.0;

    /// The delay before the next attempt [s]; counts the attempt.
    pub fn next_delay_s(&mut self) -> f64 {
        let d = (Self::BASE_S * 2f64.powi(self.attempts.min(16) as i32)).min(Self::MAX_S);
        self.attempts = self.attempts.saturating_add(1);
        d
    }

    /// Connected: the next failure starts from the first delay again.
    pub fn reset(&mut self) {
        self.attempts = 0;
    }
}

/// The drone panel's note on drones without a force estimate (stock Crazyflie firmware: no
/// `swarmdeck.*` log variables), or `None` when every drone has one. At most `max_names` names,
/// then a count.
pub fn no_force_note<'a>(
    drones: impl IntoIterator<Item = &'a DroneState>,
    max_names: usize,
) -> Option<String> {
    let names: Vec<&str> = drones
        .into_iter()
        .filter(|d| d.no_force_estimate)
        .map(|d| d.name.as_str())
        .collect();
    if names.is_empty() {
        return None;
    }
    let mut list = names
        .iter()
        .take(max_names)
        .copied()
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > max_names {
        list.push_str(&format!(" and {} more", names.len() - max_names));
    }
    let verb = if names.len() == 1 { "runs" } else { "run" };
    Some(format!(
        "No force estimate: {list} {verb} stock Crazyflie firmware (no swarmdeck.* log \
         variables), so there is no force arrow and no collision detection."
    ))
}

/// The colour of a force of `magnitude_n` [N] on a green → yellow → red scale, full red at
/// `full_scale_n`; RGBA in 0..1.
pub fn force_colour(magnitude_n: f32, full_scale_n: f32) -> [f32; 4] {
    let x = if magnitude_n.is_finite() && full_scale_n > 0.0 {
        (magnitude_n / full_scale_n).clamp(0.0, 1.0)
    } else {
        1.0
    };
    if x < 0.5 {
        [x * 2.0, 0.85, 0.2, 1.0]
    } else {
        [1.0, 0.85 * (1.0 - (x - 0.5) * 2.0), 0.2 * (1.0 - x), 1.0]
    }
}

/// Escapes text for HTML.
pub fn escape_html(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmdeck_protocol::console::Severity;

    fn drone(id: u32, x: f32) -> DroneState {
        DroneState {
            id,
            name: format!("cf{id}"),
            position_m: [x, 0.0, 0.0],
            attitude_wxyz: [1.0, 0.0, 0.0, 0.0],
            force_n: [0.0, 0.03, 0.04],
            ..DroneState::default()
        }
    }

    fn frame(seq: u64, t_s: f64, drones: Vec<DroneState>) -> String {
        serde_json::to_string(&ServerMessage::Telemetry {
            frame: TelemetryFrame {
                seq,
                t_s,
                wall_us: 0,
                drones,
            },
        })
        .expect("serialises")
    }

    #[test]
    fn telemetry_updates_states_trails_and_plots() {
        let mut s = ConsoleState::default();
        s.apply_text(&frame(0, 0.0, vec![drone(1, 0.0), drone(2, 1.0)]), 0.0)
            .expect("parses");
        assert!(s.roster_changed);
        s.apply_text(&frame(1, 0.033, vec![drone(1, 0.001), drone(2, 1.5)]), 0.0)
            .expect("parses");
        assert_eq!(s.drones.len(), 2);
        // Drone 1 moved less than a trail step: one trail point; drone 2 two.
        assert_eq!(s.trails[&1].len(), 1);
        assert_eq!(s.trails[&2].len(), 2);
        assert_eq!(s.plots[&2].len(), 2);
        assert!((s.plots[&1].last().expect("sample").force_n - 0.05).abs() < 1e-6);
        assert_eq!(s.last_seq, Some(1));
    }

    #[test]
    fn drones_that_vanish_are_dropped_and_a_seek_back_clears_history() {
        let mut s = ConsoleState::default();
        s.apply_frame(TelemetryFrame {
            seq: 0,
            t_s: 5.0,
            wall_us: 0,
            drones: vec![drone(1, 0.0), drone(2, 0.0)],
        });
        s.roster_changed = false;
        s.apply_frame(TelemetryFrame {
            seq: 1,
            t_s: 1.0,
            wall_us: 0,
            drones: vec![drone(2, 0.0)],
        });
        assert!(s.roster_changed);
        assert_eq!(s.drones.keys().copied().collect::<Vec<_>>(), vec![2]);
        assert_eq!(s.plots[&2].len(), 1);
    }

    #[test]
    fn hello_sets_the_scene_and_replies_carry_errors() {
        let mut s = ConsoleState::default();
        let hello = r#"{"kind":"hello","server_version":"0.1.0","scene":{"geofence":{"min_m":[-2,-2,0],"max_m":[2,2,2]},"obstacles":[],"manual_speed_m_s":0.5},"replay":{"file":"a.log","duration_s":10,"position_s":1,"paused":true},"events":[{"t_s":0,"kind":"notice","severity":"info","message":"hi"}]}"#;
        assert_eq!(s.apply_text(hello, 0.0), Ok(Reaction::Hello));
        assert!(s.scene.is_some() && s.replay.is_some());
        assert_eq!(s.events.len(), 1);
        let reply =
            r#"{"kind":"reply","request":7,"error":{"code":"outside_geofence","message":"no"}}"#;
        assert_eq!(
            s.apply_text(reply, 0.0),
            Ok(Reaction::Reply(7, Err("no".to_owned())))
        );
        assert!(s.apply_text("{\"kind\":\"bogus\"}", 0.0).is_err());
    }

    #[test]
    fn collisions_flash_and_flashes_expire() {
        let mut s = ConsoleState::default();
        let ev = |kind| Event {
            t_s: 0.0,
            drone: Some(3),
            kind,
            severity: Severity::Warning,
            message: String::new(),
        };
        s.push_event(ev(EventKind::Collision), 10.0);
        s.push_event(ev(EventKind::Command), 10.0);
        assert_eq!(s.flashes.len(), 1);
        assert_eq!(s.events.len(), 2);
        s.expire_flashes(10.5);
        assert_eq!(s.flashes.len(), 1);
        s.expire_flashes(10.0 + FLASH_S);
        assert!(s.flashes.is_empty());
    }

    #[test]
    fn selection_clicks_toggles_and_boxes() {
        let mut sel = Selection::default();
        sel.click(1);
        sel.toggle(2);
        assert_eq!(sel.to_vec(), vec![1, 2]);
        sel.toggle(1);
        assert_eq!(sel.to_vec(), vec![2]);
        sel.set_many([4, 5], true);
        assert_eq!(sel.to_vec(), vec![2, 4, 5]);
        sel.set_many([6], false);
        assert_eq!(sel.to_vec(), vec![6]);
    }

    #[test]
    fn centroid_of_the_known_selected_drones() {
        let mut s = ConsoleState::default();
        s.apply_frame(TelemetryFrame {
            seq: 0,
            t_s: 0.0,
            wall_us: 0,
            drones: vec![drone(1, 0.0), drone(2, 2.0)],
        });
        let ids: BTreeSet<u32> = [1, 2, 9].into_iter().collect();
        assert_eq!(s.centroid_m(&ids), Some([1.0, 0.0, 0.0]));
        assert_eq!(s.centroid_m(&BTreeSet::new()), None);
    }

    #[test]
    fn backoff_doubles_to_a_cap_and_resets() {
        let mut b = Backoff::default();
        let d: Vec<f64> = (0..7).map(|_| b.next_delay_s()).collect();
        assert_eq!(d, vec![0.5, 1.0, 2.0, 4.0, 8.0, 8.0, 8.0]);
        b.reset();
        assert_eq!(b.next_delay_s(), 0.5);
    }

    #[test]
    fn plot_range_pads_flat_series_and_skips_nan() {
        assert_eq!(plot_range([]), None);
        let (lo, hi) = plot_range([1.0, f32::NAN, 1.0]).expect("values");
        assert!(lo < 1.0 && hi > 1.0);
    }

    #[test]
    fn the_note_names_the_drones_without_a_force_estimate() {
        let mut a = drone(1, 0.0);
        let mut b = drone(2, 0.0);
        assert_eq!(no_force_note([&a, &b], 3), None);
        b.no_force_estimate = true;
        let one = no_force_note([&a, &b], 3).expect("a note");
        assert!(
            one.starts_with("No force estimate: cf2 runs stock"),
            "{one}"
        );
        a.no_force_estimate = true;
        let both = no_force_note([&a, &b], 3).expect("a note");
        assert!(both.contains("cf1, cf2 run stock"), "{both}");
        let cut = no_force_note([&a, &b], 1).expect("a note");
        assert!(cut.contains("cf1 and 1 more run"), "{cut}");
    }

    #[test]
    fn force_colour_goes_from_green_to_red() {
        let g = force_colour(0.0, 0.1);
        let r = force_colour(0.2, 0.1);
        assert!(g[1] > g[0]);
        assert!(r[0] > r[1]);
        assert_eq!(force_colour(f32::NAN, 0.1), force_colour(1.0, 0.1));
    }

    #[test]
    fn html_is_escaped() {
        assert_eq!(
            escape_html("<b a=\"x\">&"),
            "&lt;b a=&quot;x&quot;&gt;&amp;"
        );
    }
}
