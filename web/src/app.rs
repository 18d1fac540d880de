//! The browser half: page wiring, the frame loop, pointer/keyboard/gamepad handling, the
//! WebSocket client with reconnect, and the DOM panels and plots. Only on `wasm32`.

use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};
use std::rc::Rc;

use swarmdeck_protocol::console::{ClientMessage, Command, ReplayControl, Severity};
use wasm_bindgen::JsCast as _;
use wasm_bindgen::prelude::*;

use crate::camera::{self, OrbitCamera};
use crate::gesture::{Effect, Gestures, Press};
use crate::input::{self, Action, Demand, EdgeDetector, GamepadMapping, ManualPacer, PadSnapshot};
use crate::math;
use crate::mission::{self, ClickIntent, WaypointList};
use crate::render::{Batch, Renderer};
use crate::scene::{Layers, Lod, Scene};
use crate::state::{self, Backoff, ConsoleState, Reaction, Selection};
use crate::synthetic;
use crate::ui_action::{self, UiAction};

/// Drone pick radius [m] (the drawn drone is about 0.15 m across).
const PICK_RADIUS_M: f32 = 0.14;
/// Waypoint marker pick radius [m].
const WAYPOINT_PICK_RADIUS_M: f32 = 0.1;
/// Rows shown at most in the drone table.
const MAX_TABLE_ROWS: usize = 100;
/// localStorage key of the gamepad mapping.
const MAPPING_KEY: &str = "swarmdeck.gamepad";
/// Frames measured in bench mode (after the warm-up).
const BENCH_FRAMES: usize = 240;
/// Frames of warm-up in bench mode.
const BENCH_WARMUP: usize = 60;

thread_local! {
    static APP: RefCell<Option<App>> = const { RefCell::new(None) };
    /// Drone ids whose table rows are on screen, kept by [`ROW_OBSERVER`]'s callback.
    static ROWS_ON_SCREEN: RefCell<BTreeSet<u32>> = const { RefCell::new(BTreeSet::new()) };
    /// Watches the drone table's rows (None where the browser lacks IntersectionObserver).
    static ROW_OBSERVER: Option<web_sys::IntersectionObserver> = new_row_observer();
}

/// An IntersectionObserver that keeps [`ROWS_ON_SCREEN`]: rows scrolled out of the panel are
/// not rewritten each panel tick (at 1000 drones the 100-row relayout cost about 6 ms a frame).
fn new_row_observer() -> Option<web_sys::IntersectionObserver> {
    let callback = Closure::<dyn FnMut(js_sys::Array)>::new(|entries: js_sys::Array| {
        ROWS_ON_SCREEN.with(|set| {
            let mut set = set.borrow_mut();
            for entry in entries.iter() {
                let Ok(entry) = entry.dyn_into::<web_sys::IntersectionObserverEntry>() else {
                    continue;
                };
                let Some(id) = entry
                    .target()
                    .get_attribute("data-id")
                    .and_then(|s| s.parse().ok())
                else {
                    continue;
                };
                if entry.is_intersecting() {
                    set.insert(id);
                } else {
                    set.remove(&id);
                }
            }
        });
    });
    let observer = web_sys::IntersectionObserver::new(callback.as_ref().unchecked_ref()).ok()?;
    // It lives as long as the page.
    callback.forget();
    Some(observer)
}

/// Watches the first `count` of `rows` (a fresh table) in place of the rows watched before.
fn observe_rows(rows: &web_sys::HtmlCollection, count: usize) {
    ROWS_ON_SCREEN.with(|s| s.borrow_mut().clear());
    ROW_OBSERVER.with(|o| {
        let Some(o) = o else { return };
        o.disconnect();
        for row in (0..count as u32).filter_map(|i| rows.item(i)) {
            o.observe(&row);
        }
    });
}

/// Whether drone `id`'s table row should be refreshed: it is on screen, or nothing observes.
fn row_on_screen(id: u32) -> bool {
    ROW_OBSERVER.with(|o| o.is_none()) || ROWS_ON_SCREEN.with(|s| s.borrow().contains(&id))
}

fn with_app<R>(f: impl FnOnce(&mut App) -> R) -> Option<R> {
    APP.with(|cell| {
        cell.try_borrow_mut()
            .ok()
            .and_then(|mut g| g.as_mut().map(f))
    })
}

fn window() -> web_sys::Window {
    web_sys::window().expect("a window")
}

fn document() -> web_sys::Document {
    window().document().expect("a document")
}

fn el(id: &str) -> Option<web_sys::Element> {
    document().get_element_by_id(id)
}

fn set_text(id: &str, text: &str) {
    if let Some(e) = el(id)
        && e.text_content().as_deref() != Some(text)
    {
        e.set_text_content(Some(text));
    }
}

fn set_attr(id: &str, name: &str, value: &str) {
    if let Some(e) = el(id) {
        let _ = e.set_attribute(name, value);
    }
}

fn input_value(id: &str) -> Option<f64> {
    el(id)?
        .dyn_into::<web_sys::HtmlInputElement>()
        .ok()
        .map(|i| i.value_as_number())
        .filter(|v| v.is_finite())
}

fn now_s() -> f64 {
    window().performance().map(|p| p.now()).unwrap_or(0.0) / 1000.0
}

fn log(text: &str) {
    web_sys::console::log_1(&text.into());
}

fn listen<E: JsCast + 'static>(
    target: &web_sys::EventTarget,
    event: &str,
    passive: bool,
    mut f: impl FnMut(E) + 'static,
) {
    let closure = Closure::<dyn FnMut(web_sys::Event)>::new(move |e: web_sys::Event| {
        if let Ok(e) = e.dyn_into::<E>() {
            f(e);
        }
    });
    let opts = web_sys::AddEventListenerOptions::new();
    opts.set_passive(passive);
    let _ = target.add_event_listener_with_callback_and_add_event_listener_options(
        event,
        closure.as_ref().unchecked_ref(),
        &opts,
    );
    closure.forget();
}

/// Frame timing in bench mode.
#[derive(Default)]
struct BenchStats {
    cpu_ms: Vec<f64>,
    interval_ms: Vec<f64>,
    last_frame_s: Option<f64>,
    done: bool,
}

fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(|a, b| a.total_cmp(b));
    values[values.len() / 2]
}

struct App {
    renderer: Renderer,
    canvas: web_sys::HtmlCanvasElement,
    camera: OrbitCamera,
    state: ConsoleState,
    selection: Selection,
    waypoints: WaypointList,
    waypoints_changed: bool,
    mapping: GamepadMapping,
    pad_edges: EdgeDetector,
    pacer: ManualPacer,
    keys_held: BTreeSet<String>,
    ws: Option<web_sys::WebSocket>,
    ws_open: bool,
    backoff: Backoff,
    reconnect_at_s: Option<f64>,
    token: Option<String>,
    next_request: u64,
    pending: BTreeMap<u64, String>,
    bench: Option<usize>,
    bench_stats: BenchStats,
    frames_drawn: u64,
    show_forces: bool,
    show_trails: bool,
    gestures: Gestures,
    scene: Scene,
    last_panel_s: f64,
    last_plot_s: f64,
    roster_drawn: Vec<u32>,
    /// The note on drones without a force estimate, as shown (`None`: hidden).
    force_note_drawn: Option<String>,
    selection_drawn: Vec<u32>,
    message_until_s: f64,
    pad_seen: bool,
    last_manual: Option<Demand>,
}

/// Where this page's commands and telemetry come from.
fn ws_url(token: Option<&str>) -> String {
    let loc = window().location();
    let proto = if loc.protocol().ok().as_deref() == Some("https:") {
        "wss:"
    } else {
        "ws:"
    };
    let host = loc.host().unwrap_or_default();
    match token {
        Some(t) => format!(
            "{proto}//{host}/api/v1/ws?token={}",
            js_sys::encode_uri_component(t)
        ),
        None => format!("{proto}//{host}/api/v1/ws"),
    }
}

impl App {
    fn show_message(&mut self, text: &str, severity: Severity) {
        set_text("message", text);
        set_attr(
            "message",
            "data-severity",
            match severity {
                Severity::Info => "info",
                Severity::Warning => "warning",
                Severity::Error => "error",
            },
        );
        set_attr("message", "data-visible", "true");
        self.message_until_s = now_s() + 4.0;
    }

    fn connect(&mut self) {
        let url = ws_url(self.token.as_deref());
        self.reconnect_at_s = None;
        set_attr("conn", "data-state", "connecting");
        set_text("conn", "connecting…");
        let ws = match web_sys::WebSocket::new(&url) {
            Ok(ws) => ws,
            Err(_) => {
                self.schedule_reconnect();
                return;
            }
        };
        let target: &web_sys::EventTarget = ws.as_ref();
        listen::<web_sys::Event>(target, "open", false, |_| {
            with_app(|app| {
                app.ws_open = true;
                app.backoff.reset();
                set_attr("conn", "data-state", "connected");
                set_text("conn", "connected");
            });
        });
        listen::<web_sys::MessageEvent>(target, "message", false, |e| {
            if let Some(text) = e.data().as_string() {
                with_app(|app| app.on_server_text(&text));
            }
        });
        listen::<web_sys::Event>(target, "close", false, |_| {
            with_app(|app| {
                app.ws = None;
                app.ws_open = false;
                app.schedule_reconnect();
            });
        });
        self.ws = Some(ws);
    }

    fn schedule_reconnect(&mut self) {
        let delay = self.backoff.next_delay_s();
        self.reconnect_at_s = Some(now_s() + delay);
        set_attr("conn", "data-state", "disconnected");
        set_text("conn", &format!("disconnected, retrying in {delay:.1} s"));
    }

    fn on_server_text(&mut self, text: &str) {
        match self.state.apply_text(text, now_s()) {
            Ok(Reaction::Hello) => {
                if let Some(v) = &self.state.server_version {
                    set_text("server-version", &format!("server {v}"));
                }
            }
            Ok(Reaction::Reply(request, result)) => {
                let what = self.pending.remove(&request).unwrap_or_default();
                if let Err(msg) = result {
                    self.show_message(&format!("{what} refused: {msg}"), Severity::Error);
                }
            }
            Ok(Reaction::None) => {}
            Err(e) => log(&e),
        }
    }

    fn send(&mut self, msg: &ClientMessage, what: &str) -> bool {
        let Some(ws) = self.ws.as_ref().filter(|_| self.ws_open) else {
            if self.bench.is_none() {
                self.show_message("not connected to the server", Severity::Warning);
            }
            return false;
        };
        match serde_json::to_string(msg) {
            Ok(text) => {
                let ok = ws.send_with_str(&text).is_ok();
                if ok && what != "manual" {
                    let request = match msg {
                        ClientMessage::Command { request, .. }
                        | ClientMessage::Replay { request, .. } => *request,
                    };
                    self.pending.insert(request, what.to_owned());
                    if self.pending.len() > 256 {
                        self.pending.pop_first();
                    }
                }
                ok
            }
            Err(_) => false,
        }
    }

    fn command(&mut self, drones: Option<Vec<u32>>, command: Command) -> bool {
        if let Err(e) = command.validate() {
            self.show_message(&e.0, Severity::Error);
            return false;
        }
        self.next_request += 1;
        let what = command.name().to_owned();
        let msg = ClientMessage::Command {
            request: self.next_request,
            drones,
            command,
        };
        self.send(&msg, &what)
    }

    fn selected_or_warn(&mut self) -> Option<Vec<u32>> {
        self.selection.retain_known(&self.state.drones);
        if self.selection.ids().is_empty() {
            self.show_message("select a drone first (click it)", Severity::Warning);
            None
        } else {
            Some(self.selection.to_vec())
        }
    }

    fn emergency_stop_all(&mut self) {
        self.command(None, Command::EmergencyStop {});
        self.show_message("EMERGENCY STOP sent to every drone", Severity::Error);
    }

    fn do_action(&mut self, action: Action) {
        match action {
            Action::EmergencyStop => self.emergency_stop_all(),
            Action::Takeoff => {
                if let Some(sel) = self.selected_or_warn() {
                    self.command(
                        Some(sel),
                        Command::Takeoff {
                            height_m: self.height_m(),
                        },
                    );
                }
            }
            Action::Land => {
                if let Some(sel) = self.selected_or_warn() {
                    self.command(Some(sel), Command::Land {});
                }
            }
        }
    }

    fn height_m(&self) -> Option<f32> {
        input_value("height").map(|v| v as f32)
    }

    fn viewport(&self) -> (f32, f32) {
        (
            self.canvas.client_width().max(1) as f32,
            self.canvas.client_height().max(1) as f32,
        )
    }

    fn drone_list(&self) -> (Vec<u32>, Vec<[f32; 3]>) {
        self.state
            .drones
            .values()
            .map(|d| (d.id, d.position_m))
            .unzip()
    }

    fn click(&mut self, p: [f32; 2], shift: bool, waypoint: bool) {
        let (w, h) = self.viewport();
        let ray = self.camera.ray(p[0], p[1], w, h);
        let (ids, positions) = self.drone_list();
        let picked = camera::pick_nearest(&ray, &positions, PICK_RADIUS_M).map(|i| ids[i]);
        let intent = mission::click_intent(
            picked,
            camera::hit_plane_z(&ray, 0.0),
            shift,
            waypoint,
            self.state.centroid_m(self.selection.ids()),
            self.height_m(),
        );
        let geofence = self.state.scene.as_ref().map(|s| s.geofence);
        match intent {
            ClickIntent::Nothing => {}
            ClickIntent::Pick { id, toggle: true } => self.selection.toggle(id),
            ClickIntent::Pick { id, toggle: false } => self.selection.click(id),
            ClickIntent::AddWaypoint(point) => {
                match self.waypoints.push(point, geofence.as_ref()) {
                    Ok(()) => self.waypoints_changed = true,
                    Err(e) => {
                        self.show_message(&format!("waypoint refused: {e}"), Severity::Error);
                    }
                }
            }
            ClickIntent::GoTo(target) => {
                let Some(sel) = self.selected_or_warn() else {
                    return;
                };
                if let Err(e) = mission::check_point(target, geofence.as_ref()) {
                    self.show_message(&format!("go-to refused: {e}"), Severity::Error);
                    return;
                }
                self.command(
                    Some(sel),
                    Command::Goto {
                        position_m: target,
                        yaw_rad: None,
                        speed_m_s: None,
                    },
                );
                self.state.flashes.retain(|f| f.drone != u32::MAX);
                set_attr(
                    "view",
                    "data-last-goto",
                    &format!("{:.3},{:.3},{:.3}", target[0], target[1], target[2]),
                );
            }
        }
    }

    fn pointer_down(&mut self, e: &web_sys::PointerEvent) {
        let p = [e.offset_x() as f32, e.offset_y() as f32];
        let _ = self.canvas.set_pointer_capture(e.pointer_id());
        let _ = self.canvas.focus();
        // A waypoint marker under the cursor starts a move (the machine decides whether the
        // press can be one).
        let (w, h) = self.viewport();
        let ray = self.camera.ray(p[0], p[1], w, h);
        let on_waypoint =
            camera::pick_nearest(&ray, self.waypoints.points_m(), WAYPOINT_PICK_RADIUS_M);
        let effects = self.gestures.down(Press {
            pointer: e.pointer_id(),
            at_px: p,
            button: e.button(),
            shift: e.shift_key(),
            alt: e.alt_key(),
            ctrl: e.ctrl_key() || e.meta_key(),
            on_waypoint,
        });
        self.apply_gestures(effects);
    }

    fn pointer_move(&mut self, e: &web_sys::PointerEvent) {
        let p = [e.offset_x() as f32, e.offset_y() as f32];
        let effects = self.gestures.moved(e.pointer_id(), p);
        self.apply_gestures(effects);
    }

    fn pointer_up(&mut self, e: &web_sys::PointerEvent) {
        let effects = self.gestures.up(e.pointer_id());
        self.apply_gestures(effects);
    }

    /// Carries out what the gesture machine asks for.
    fn apply_gestures(&mut self, effects: Vec<Effect>) {
        let (w, h) = self.viewport();
        for effect in effects {
            match effect {
                Effect::Orbit { dx_px, dy_px } => self.camera.orbit(dx_px, dy_px),
                Effect::Pan { dx_px, dy_px } => self.camera.pan(dx_px, dy_px, h),
                Effect::Zoom { factor } => self.camera.zoom(factor),
                Effect::ShowBox { start_px, now_px } => {
                    if let Some(b) = el("selbox") {
                        let style = format!(
                            "display:block;left:{}px;top:{}px;width:{}px;height:{}px",
                            start_px[0].min(now_px[0]),
                            start_px[1].min(now_px[1]),
                            (start_px[0] - now_px[0]).abs(),
                            (start_px[1] - now_px[1]).abs()
                        );
                        let _ = b.set_attribute("style", &style);
                    }
                }
                Effect::SelectInBox {
                    start_px,
                    end_px,
                    add,
                } => {
                    if let Some(b) = el("selbox") {
                        let _ = b.set_attribute("style", "display:none");
                    }
                    let (ids, positions) = self.drone_list();
                    let inside =
                        camera::select_in_rect(&self.camera, &positions, start_px, end_px, w, h);
                    self.selection
                        .set_many(inside.into_iter().map(|i| ids[i]), add);
                }
                Effect::Click {
                    at_px,
                    shift,
                    waypoint,
                } => self.click(at_px, shift, waypoint),
                Effect::MoveWaypoint { index, to_px } => {
                    let Some(z) = self.waypoints.points_m().get(index).map(|p| p[2]) else {
                        continue;
                    };
                    let ray = self.camera.ray(to_px[0], to_px[1], w, h);
                    if let Some(hit) = camera::hit_plane_z(&ray, z) {
                        let geofence = self.state.scene.as_ref().map(|s| s.geofence);
                        if self
                            .waypoints
                            .move_to(index, hit, geofence.as_ref())
                            .is_ok()
                        {
                            self.waypoints_changed = true;
                        }
                    }
                }
            }
        }
    }

    fn key_down(&mut self, e: &web_sys::KeyboardEvent) {
        let code = e.code();
        let in_form = e
            .target()
            .and_then(|t| t.dyn_into::<web_sys::Element>().ok())
            .map(|t| {
                matches!(
                    t.tag_name().as_str(),
                    "INPUT" | "SELECT" | "TEXTAREA" | "BUTTON" | "SUMMARY"
                )
            })
            .unwrap_or(false);
        if code == "Escape" {
            e.prevent_default();
            self.emergency_stop_all();
            return;
        }
        if in_form {
            return;
        }
        match input::key_role(&code) {
            Some(input::KeyRole::Axis(_)) => {
                e.prevent_default();
                self.keys_held.insert(code);
            }
            Some(input::KeyRole::Action(a)) => {
                e.prevent_default();
                if !e.repeat() {
                    self.do_action(a);
                }
            }
            None => {}
        }
    }

    fn read_pad(&mut self) -> Option<PadSnapshot> {
        let pads = window().navigator().get_gamepads().ok()?;
        for entry in pads.iter() {
            let Ok(pad) = entry.dyn_into::<web_sys::Gamepad>() else {
                continue;
            };
            if !pad.connected() {
                continue;
            }
            let axes = pad
                .axes()
                .iter()
                .map(|a| a.as_f64().unwrap_or(0.0) as f32)
                .collect();
            let buttons = pad
                .buttons()
                .iter()
                .map(|b| {
                    b.dyn_into::<web_sys::GamepadButton>()
                        .map(|b| b.pressed())
                        .unwrap_or(false)
                })
                .collect();
            if !self.pad_seen {
                self.pad_seen = true;
                set_text("pad-name", &pad.id());
            }
            return Some(PadSnapshot { axes, buttons });
        }
        None
    }

    fn poll_input(&mut self, now: f64) {
        let pad = self.read_pad();
        let pad_demand = pad
            .as_ref()
            .map(|p| input::map_pad(p, &self.mapping))
            .unwrap_or_default();
        if let Some(p) = &pad {
            let fresh = self
                .pad_edges
                .update(&input::pressed_actions(p, &self.mapping));
            for a in fresh {
                self.do_action(a);
            }
        }
        let key_demand = input::keyboard_demand(self.keys_held.iter().map(String::as_str));
        let mut demand = Demand {
            axes: [0.0; 3],
            yaw: (pad_demand.yaw + key_demand.yaw).clamp(-1.0, 1.0),
        };
        for i in 0..3 {
            demand.axes[i] = (pad_demand.axes[i] + key_demand.axes[i]).clamp(-1.0, 1.0);
        }
        if self.mapping.camera_relative {
            demand = demand.camera_to_world(self.camera.yaw_rad);
        }
        let state = match (&pad, demand.is_active()) {
            (None, false) => "no pad".to_owned(),
            (_, true) => format!(
                "{} vx {:+.2} vy {:+.2} vz {:+.2} yaw {:+.2}",
                if pad.is_some() { "pad" } else { "keys" },
                demand.axes[0],
                demand.axes[1],
                demand.axes[2],
                demand.yaw
            ),
            (Some(_), false) => "pad idle".to_owned(),
        };
        set_text("pad-status", &state);
        set_attr(
            "pad-status",
            "data-active",
            if demand.is_active() { "true" } else { "false" },
        );
        if let Some(d) = self.pacer.tick(now, demand) {
            self.selection.retain_known(&self.state.drones);
            if self.selection.ids().is_empty() {
                if d.is_active() && self.last_manual.is_none() {
                    self.show_message("select a drone to fly it by hand", Severity::Warning);
                    self.last_manual = Some(d);
                }
                return;
            }
            self.last_manual = Some(d);
            self.next_request += 1;
            let msg = ClientMessage::Command {
                request: self.next_request,
                drones: Some(self.selection.to_vec()),
                command: Command::Manual {
                    axes: d.axes,
                    yaw: d.yaw,
                },
            };
            self.send(&msg, "manual");
        } else if !self.pacer.is_sending(now) {
            self.last_manual = None;
        }
    }

    fn build_scene(&mut self, now: f64) {
        self.state.expire_flashes(now);
        let layers = Layers {
            forces: self.show_forces,
            trails: self.show_trails,
        };
        self.scene
            .build(&self.state, &self.selection, &self.waypoints, layers, now);
    }

    fn frame(&mut self, now: f64) {
        if self.reconnect_at_s.is_some_and(|t| now >= t) {
            self.connect();
        }
        if let Some(n) = self.bench {
            self.state
                .apply_frame(synthetic::frame(n, self.frames_drawn, now));
        }
        let started = now_s();
        self.poll_input(now);
        // Follow the canvas size in device pixels (capped at 2× for software rendering).
        let dpr = window().device_pixel_ratio().clamp(1.0, 2.0);
        let (w, h) = self.viewport();
        let (pw, ph) = ((w as f64 * dpr) as u32, (h as f64 * dpr) as u32);
        if self.canvas.width() != pw || self.canvas.height() != ph {
            self.canvas.set_width(pw);
            self.canvas.set_height(ph);
        }
        self.renderer.resize(pw, ph);
        self.build_scene(now);
        let view_proj = self.camera.view_proj(w / h);
        let meshes = &self.renderer.meshes;
        let drone = match self.scene.lod {
            Lod::Full => meshes.drone,
            Lod::Low => meshes.drone_low,
            Lod::Far => meshes.drone_far,
        };
        let (cube, marker) = (meshes.cube, meshes.marker);
        let batches = [
            Batch {
                mesh: cube,
                instances: &self.scene.cubes,
                blended: false,
            },
            Batch {
                mesh: drone,
                instances: &self.scene.drones,
                blended: false,
            },
            Batch {
                mesh: marker,
                instances: &self.scene.markers,
                blended: false,
            },
            Batch {
                mesh: marker,
                instances: &self.scene.glows,
                blended: true,
            },
        ];
        self.renderer.draw(&view_proj, &self.scene.lines, &batches);
        self.frames_drawn += 1;
        if self.frames_drawn == 1 {
            set_attr("view", "data-ready", "true");
            set_attr("view", "data-backend", self.renderer.backend);
            set_text("backend", self.renderer.backend);
            log(&format!(
                "swarmdeck: first frame drawn ({})",
                self.renderer.backend
            ));
        }
        if now - self.last_panel_s >= 0.2 {
            self.last_panel_s = now;
            self.update_panels(now);
        }
        if now - self.last_plot_s >= 0.1 {
            self.last_plot_s = now;
            self.draw_plots();
        }
        let cpu_ms = (now_s() - started) * 1000.0;
        if self.bench.is_some() {
            self.bench_record(now, cpu_ms);
        }
    }

    fn bench_record(&mut self, now: f64, cpu_ms: f64) {
        let s = &mut self.bench_stats;
        if s.done {
            return;
        }
        if let Some(last) = s.last_frame_s
            && self.frames_drawn as usize > BENCH_WARMUP
        {
            s.interval_ms.push((now - last) * 1000.0);
            s.cpu_ms.push(cpu_ms);
        }
        s.last_frame_s = Some(now);
        if s.cpu_ms.len() >= BENCH_FRAMES {
            s.done = true;
            let cpu = median(&mut s.cpu_ms);
            let interval = median(&mut s.interval_ms);
            let json = format!(
                r#"{{"drones":{},"frames":{},"cpu_median_ms":{cpu:.3},"frame_median_ms":{interval:.3},"backend":"{}"}}"#,
                self.bench.unwrap_or(0),
                s.cpu_ms.len(),
                self.renderer.backend
            );
            set_attr("view", "data-bench", &json);
            log(&format!("swarmdeck bench: {json}"));
        }
    }

    fn update_panels(&mut self, now: f64) {
        if now > self.message_until_s {
            set_attr("message", "data-visible", "false");
        }
        set_text(
            "stats",
            &format!(
                "{} drones · {} frames",
                self.state.drones.len(),
                self.state.frames
            ),
        );
        self.selection.retain_known(&self.state.drones);
        let sel = self.selection.to_vec();
        set_text(
            "selection",
            &if sel.is_empty() {
                "none".to_owned()
            } else {
                sel.iter()
                    .map(|id| format!("cf{id}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            },
        );
        self.update_drone_table(&sel);
        self.update_events();
        if self.waypoints_changed {
            self.waypoints_changed = false;
            self.update_waypoint_list();
        }
        self.update_replay();
    }

    fn update_drone_table(&mut self, sel: &[u32]) {
        let note = state::no_force_note(self.state.drones.values(), 4);
        if note != self.force_note_drawn
            && let Some(p) = el("force-note")
        {
            p.set_text_content(note.as_deref());
            if note.is_some() {
                let _ = p.remove_attribute("hidden");
            } else {
                let _ = p.set_attribute("hidden", "");
            }
            self.force_note_drawn = note;
        }
        let Some(body) = el("drone-rows") else {
            return;
        };
        let ids: Vec<u32> = self
            .state
            .drones
            .keys()
            .copied()
            .take(MAX_TABLE_ROWS)
            .collect();
        if ids != self.roster_drawn {
            let mut html = String::new();
            for id in &ids {
                let name = self
                    .state
                    .drones
                    .get(id)
                    .map(|d| state::escape_html(&d.name))
                    .unwrap_or_default();
                let select = ui_action::SELECT;
                html.push_str(&format!(
                    r#"<tr id="drone-{id}" data-id="{id}"><td><button type="button" class="pick" data-action="{select}" data-id="{id}" aria-pressed="false" aria-label="select {name}">{name}</button></td><td class="st"></td><td class="num bat"></td><td class="num cur"></td><td class="num lq"></td><td class="num f"></td></tr>"#
                ));
            }
            let more = self.state.drones.len().saturating_sub(ids.len());
            if more > 0 {
                html.push_str(&format!(
                    r#"<tr><td colspan="6">… and {more} more</td></tr>"#
                ));
            }
            body.set_inner_html(&html);
            observe_rows(&body.children(), ids.len());
            self.roster_drawn = ids.clone();
            self.selection_drawn.clear();
        }
        let rows = body.children();
        for (i, id) in ids.iter().enumerate() {
            if !row_on_screen(*id) {
                continue;
            }
            let (Some(row), Some(d)) = (rows.item(i as u32), self.state.drones.get(id)) else {
                continue;
            };
            let cells = row.children();
            let set = |j: u32, text: &str| {
                if let Some(c) = cells.item(j)
                    && c.text_content().as_deref() != Some(text)
                {
                    c.set_text_content(Some(text));
                }
            };
            let status = serde_json::to_value(d.status)
                .ok()
                .and_then(|v| v.as_str().map(|s| s.replace('_', " ")))
                .unwrap_or_default();
            set(1, &status);
            set(2, &format!("{:.2}", d.battery_v));
            set(3, &format!("{:.1}", d.current_a));
            set(
                4,
                &d.link_quality_pct
                    .map(|q| format!("{q:.0}"))
                    .unwrap_or_else(|| "–".to_owned()),
            );
            if d.no_force_estimate {
                set(5, "n/a");
            } else {
                set(5, &format!("{:.3}", math::length(d.force_n)));
            }
            let _ = row.set_attribute("data-status", &status);
        }
        if sel != self.selection_drawn.as_slice() {
            for (i, id) in ids.iter().enumerate() {
                if let Some(row) = rows.item(i as u32) {
                    let on = sel.contains(id);
                    let _ = row.set_attribute("aria-selected", if on { "true" } else { "false" });
                    if let Ok(Some(b)) = row.query_selector("button") {
                        let _ = b.set_attribute("aria-pressed", if on { "true" } else { "false" });
                    }
                }
            }
            self.selection_drawn = sel.to_vec();
        }
    }

    fn update_events(&mut self) {
        if self.state.events_added == 0 {
            return;
        }
        let Some(list) = el("events") else {
            return;
        };
        let mut html = String::new();
        for e in self.state.events.iter().rev().take(60) {
            let sev = match e.severity {
                Severity::Info => "info",
                Severity::Warning => "warning",
                Severity::Error => "error",
            };
            let drone = e.drone.map(|d| format!("cf{d} ")).unwrap_or_default();
            html.push_str(&format!(
                r#"<li class="{sev}"><span class="t">{:.1}s</span> {}{}</li>"#,
                e.t_s,
                state::escape_html(&drone),
                state::escape_html(&e.message)
            ));
        }
        list.set_inner_html(&html);
        self.state.events_added = 0;
    }

    fn update_waypoint_list(&mut self) {
        let Some(list) = el("wp-list") else {
            return;
        };
        let mut html = String::new();
        for (i, p) in self.waypoints.points_m().iter().enumerate() {
            html.push_str(&format!(
                r#"<li data-index="{i}"><span>{}. ({:.2}, {:.2}, {:.2}) m</span> <button type="button" data-action="{delete}" data-index="{i}" aria-label="delete waypoint {}">✕</button></li>"#,
                i + 1,
                p[0],
                p[1],
                p[2],
                i + 1,
                delete = ui_action::WAYPOINT_DELETE,
            ));
        }
        list.set_inner_html(&html);
        set_text("wp-count", &self.waypoints.points_m().len().to_string());
    }

    fn update_replay(&mut self) {
        let Some(bar) = el("replay") else {
            return;
        };
        match &self.state.replay {
            None => {
                let _ = bar.set_attribute("hidden", "");
            }
            Some(r) => {
                let _ = bar.remove_attribute("hidden");
                set_text("replay-file", &r.file);
                set_text(
                    "replay-pos",
                    &format!("{:.1} / {:.1} s", r.position_s, r.duration_s),
                );
                set_text("replay-toggle", if r.paused { "Play" } else { "Pause" });
                if let Some(slider) =
                    el("replay-seek").and_then(|e| e.dyn_into::<web_sys::HtmlInputElement>().ok())
                {
                    slider.set_max(&format!("{}", r.duration_s));
                    let active = document()
                        .active_element()
                        .is_some_and(|a| a.id() == "replay-seek");
                    if !active {
                        slider.set_value_as_number(r.position_s);
                    }
                }
            }
        }
    }

    fn draw_plots(&mut self) {
        let Some(canvas) =
            el("plots").and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
        else {
            return;
        };
        let (cw, ch) = (
            canvas.client_width().max(1) as u32,
            canvas.client_height().max(1) as u32,
        );
        if canvas.width() != cw || canvas.height() != ch {
            canvas.set_width(cw);
            canvas.set_height(ch);
        }
        let Some(ctx) = canvas
            .get_context("2d")
            .ok()
            .flatten()
            .and_then(|c| c.dyn_into::<web_sys::CanvasRenderingContext2d>().ok())
        else {
            return;
        };
        let (w, h) = (cw as f64, ch as f64);
        ctx.clear_rect(0.0, 0.0, w, h);
        let Some(id) = self.selection.ids().iter().next().copied() else {
            ctx.set_fill_style_str("#8a93a6");
            ctx.set_font("12px sans-serif");
            let _ = ctx.fill_text("select a drone to plot it", 8.0, 18.0);
            return;
        };
        let Some(samples) = self.state.plots.get(&id) else {
            return;
        };
        let samples: Vec<&state::PlotSample> = samples.iter().collect();
        if samples.len() < 2 {
            return;
        }
        let t0 = samples[0].t_s;
        let t1 = samples[samples.len() - 1].t_s.max(t0 + 1e-3);
        type Getter = fn(&state::PlotSample) -> f32;
        type Series<'a> = Vec<(Getter, &'a str, bool)>;
        let rows: [(&str, Series<'_>); 4] = [
            (
                "position / setpoint [m]",
                vec![
                    (|s| s.position_m[0], "#ff6b6b", false),
                    (|s| s.setpoint_m[0], "#ff6b6b", true),
                    (|s| s.position_m[1], "#6bff8a", false),
                    (|s| s.setpoint_m[1], "#6bff8a", true),
                    (|s| s.position_m[2], "#6bb5ff", false),
                    (|s| s.setpoint_m[2], "#6bb5ff", true),
                ],
            ),
            (
                "roll / pitch / yaw [°]",
                vec![
                    (|s| s.attitude_rad[0].to_degrees(), "#ff6b6b", false),
                    (|s| s.attitude_rad[1].to_degrees(), "#6bff8a", false),
                    (|s| s.attitude_rad[2].to_degrees(), "#6bb5ff", false),
                ],
            ),
            ("thrust [N]", vec![(|s| s.thrust_n, "#ffd36b", false)]),
            (
                "force estimate [N]",
                vec![(|s| s.force_n, "#ff9f43", false)],
            ),
        ];
        let row_h = h / rows.len() as f64;
        ctx.set_font("11px sans-serif");
        for (r, (title, series)) in rows.iter().enumerate() {
            let top = r as f64 * row_h;
            let Some((lo, hi)) = state::plot_range(
                series
                    .iter()
                    .flat_map(|(g, _, _)| samples.iter().map(move |s| g(s))),
            ) else {
                continue;
            };
            ctx.set_stroke_style_str("#2b3140");
            ctx.stroke_rect(0.5, top + 0.5, w - 1.0, row_h - 1.0);
            ctx.set_fill_style_str("#8a93a6");
            let _ = ctx.fill_text(
                &format!("cf{id} {title}  {lo:.2} … {hi:.2}"),
                6.0,
                top + 12.0,
            );
            for (g, colour, dashed) in series {
                ctx.set_stroke_style_str(colour);
                let dash = js_sys::Array::new();
                if *dashed {
                    dash.push(&JsValue::from(4.0));
                    dash.push(&JsValue::from(3.0));
                }
                let _ = ctx.set_line_dash(&dash);
                ctx.begin_path();
                for (i, s) in samples.iter().enumerate() {
                    let x = (s.t_s - t0) / (t1 - t0) * (w - 4.0) + 2.0;
                    let v = g(s);
                    let y = top + row_h - 2.0 - ((v - lo) / (hi - lo)) as f64 * (row_h - 18.0);
                    if i == 0 {
                        ctx.move_to(x, y);
                    } else {
                        ctx.line_to(x, y);
                    }
                }
                ctx.stroke();
            }
            let _ = ctx.set_line_dash(&js_sys::Array::new());
        }
    }

    fn on_click_action(&mut self, action: UiAction, shift: bool) {
        match action {
            UiAction::EmergencyStop => self.emergency_stop_all(),
            UiAction::TakeoffAll => {
                self.command(
                    None,
                    Command::Takeoff {
                        height_m: self.height_m(),
                    },
                );
            }
            UiAction::LandAll => {
                self.command(None, Command::Land {});
            }
            UiAction::HoverAll => {
                self.command(None, Command::Hover {});
            }
            UiAction::ResetAll => {
                self.command(None, Command::Reset {});
            }
            UiAction::TakeoffSelected => self.do_action(Action::Takeoff),
            UiAction::LandSelected => self.do_action(Action::Land),
            UiAction::HoverSelected => {
                if let Some(sel) = self.selected_or_warn() {
                    self.command(Some(sel), Command::Hover {});
                }
            }
            UiAction::Select { id } => {
                if shift {
                    self.selection.toggle(id);
                } else {
                    self.selection.click(id);
                }
            }
            UiAction::ClearSelection => self.selection.clear(),
            UiAction::SetHeight => {
                let (Some(sel), Some(z)) = (self.selected_or_warn(), self.height_m()) else {
                    return;
                };
                let Some(c) = self.state.centroid_m(self.selection.ids()) else {
                    return;
                };
                let target = [c[0], c[1], z];
                let geofence = self.state.scene.as_ref().map(|s| s.geofence);
                match mission::check_point(target, geofence.as_ref()) {
                    Ok(()) => {
                        self.command(
                            Some(sel),
                            Command::Goto {
                                position_m: target,
                                yaw_rad: None,
                                speed_m_s: None,
                            },
                        );
                    }
                    Err(e) => self.show_message(&format!("height refused: {e}"), Severity::Error),
                }
            }
            UiAction::WaypointDelete { index } => {
                if self.waypoints.remove(index).is_ok() {
                    self.waypoints_changed = true;
                }
            }
            UiAction::WaypointClear => {
                self.waypoints.clear();
                self.waypoints_changed = true;
            }
            UiAction::WaypointSend => {
                let geofence = self.state.scene.as_ref().map(|s| s.geofence);
                match self.waypoints.to_command(geofence.as_ref()) {
                    Ok(Some(cmd)) => {
                        if let Some(sel) = self.selected_or_warn() {
                            self.command(Some(sel), cmd);
                        }
                    }
                    Ok(None) => self.show_message(
                        "no waypoints: shift-click (or alt-click) the floor to add some",
                        Severity::Warning,
                    ),
                    Err(e) => self.show_message(&format!("mission refused: {e}"), Severity::Error),
                }
            }
            UiAction::ReplayToggle => {
                let paused = self.state.replay.as_ref().is_some_and(|r| r.paused);
                let control = if paused {
                    ReplayControl::Play {}
                } else {
                    ReplayControl::Pause {}
                };
                self.replay(control);
            }
            UiAction::SettingsSave => self.save_mapping(),
            UiAction::SettingsReset => {
                self.mapping = GamepadMapping::default();
                self.fill_mapping_form();
                self.save_mapping();
            }
        }
    }

    fn replay(&mut self, control: ReplayControl) {
        self.next_request += 1;
        let msg = ClientMessage::Replay {
            request: self.next_request,
            control,
        };
        self.send(&msg, "replay");
    }

    fn fill_mapping_form(&self) {
        let m = &self.mapping;
        let set = |id: &str, v: f64| {
            if let Some(i) = el(id).and_then(|e| e.dyn_into::<web_sys::HtmlInputElement>().ok()) {
                i.set_value_as_number(v);
            }
        };
        set("map-vx", m.axis_vx as f64);
        set("map-vy", m.axis_vy as f64);
        set("map-vz", m.axis_vz as f64);
        set("map-yaw", m.axis_yaw as f64);
        set("map-takeoff", m.button_takeoff as f64);
        set("map-land", m.button_land as f64);
        set("map-estop", m.button_estop as f64);
        set("map-deadzone", m.dead_zone as f64);
        if let Some(i) =
            el("map-camera").and_then(|e| e.dyn_into::<web_sys::HtmlInputElement>().ok())
        {
            i.set_checked(m.camera_relative);
        }
    }

    fn save_mapping(&mut self) {
        let get = |id: &str, default: usize| {
            input_value(id)
                .filter(|v| *v >= 0.0 && *v < 64.0)
                .map(|v| v as usize)
                .unwrap_or(default)
        };
        let d = GamepadMapping::default();
        let camera_relative = el("map-camera")
            .and_then(|e| e.dyn_into::<web_sys::HtmlInputElement>().ok())
            .map(|i| i.checked())
            .unwrap_or(true);
        let json = GamepadMapping {
            axis_vx: get("map-vx", d.axis_vx),
            axis_vy: get("map-vy", d.axis_vy),
            axis_vz: get("map-vz", d.axis_vz),
            axis_yaw: get("map-yaw", d.axis_yaw),
            button_takeoff: get("map-takeoff", d.button_takeoff),
            button_land: get("map-land", d.button_land),
            button_estop: get("map-estop", d.button_estop),
            dead_zone: input_value("map-deadzone")
                .map(|v| v as f32)
                .unwrap_or(d.dead_zone),
            camera_relative,
        }
        .to_json();
        self.mapping = GamepadMapping::from_json_or_default(Some(&json));
        if let Ok(Some(storage)) = window().local_storage() {
            let _ = storage.set_item(MAPPING_KEY, &self.mapping.to_json());
        }
        self.show_message("gamepad mapping saved", Severity::Info);
    }
}

fn install_handlers(canvas: &web_sys::HtmlCanvasElement) {
    let target: &web_sys::EventTarget = canvas.as_ref();
    listen::<web_sys::PointerEvent>(target, "pointerdown", false, |e| {
        e.prevent_default();
        with_app(|app| app.pointer_down(&e));
    });
    listen::<web_sys::PointerEvent>(target, "pointermove", false, |e| {
        with_app(|app| app.pointer_move(&e));
    });
    for name in ["pointerup", "pointercancel"] {
        listen::<web_sys::PointerEvent>(target, name, false, |e| {
            with_app(|app| app.pointer_up(&e));
        });
    }
    listen::<web_sys::WheelEvent>(target, "wheel", false, |e| {
        e.prevent_default();
        let factor = (e.delta_y() as f32 * 0.0015).exp();
        with_app(|app| app.camera.zoom(factor));
    });
    listen::<web_sys::Event>(target, "contextmenu", false, |e| e.prevent_default());
    let win: &web_sys::EventTarget = &window();
    listen::<web_sys::KeyboardEvent>(win, "keydown", false, |e| {
        with_app(|app| app.key_down(&e));
    });
    listen::<web_sys::KeyboardEvent>(win, "keyup", false, |e| {
        with_app(|app| app.keys_held.remove(&e.code()));
    });
    listen::<web_sys::Event>(win, "blur", false, |_| {
        with_app(|app| app.keys_held.clear());
    });
    let doc: &web_sys::EventTarget = &document();
    listen::<web_sys::MouseEvent>(doc, "click", false, |e| {
        let Some(target) = e
            .target()
            .and_then(|t| t.dyn_into::<web_sys::Element>().ok())
            .and_then(|t| t.closest("[data-action]").ok().flatten())
        else {
            return;
        };
        let Some(action) = target.get_attribute("data-action") else {
            return;
        };
        let id = target.get_attribute("data-id");
        let index = target.get_attribute("data-index");
        match UiAction::parse(&action, id.as_deref(), index.as_deref()) {
            Ok(action) => {
                with_app(|app| app.on_click_action(action, e.shift_key()));
            }
            Err(err) => {
                with_app(|app| app.show_message(&err.to_string(), Severity::Error));
            }
        }
    });
    if let Some(forces) = el("show-forces") {
        listen::<web_sys::Event>(&forces, "change", false, |e| {
            let on = e
                .target()
                .and_then(|t| t.dyn_into::<web_sys::HtmlInputElement>().ok())
                .map(|i| i.checked())
                .unwrap_or(true);
            with_app(|app| app.show_forces = on);
        });
    }
    if let Some(trails) = el("show-trails") {
        listen::<web_sys::Event>(&trails, "change", false, |e| {
            let on = e
                .target()
                .and_then(|t| t.dyn_into::<web_sys::HtmlInputElement>().ok())
                .map(|i| i.checked())
                .unwrap_or(true);
            with_app(|app| app.show_trails = on);
        });
    }
    if let Some(seek) = el("replay-seek") {
        listen::<web_sys::Event>(&seek, "change", false, |_| {
            if let Some(t) = input_value("replay-seek") {
                with_app(|app| app.replay(ReplayControl::Seek { position_s: t }));
            }
        });
    }
}

fn start_frame_loop() {
    type FrameCallback = Closure<dyn FnMut(f64)>;
    let slot: Rc<RefCell<Option<FrameCallback>>> = Rc::new(RefCell::new(None));
    let again = slot.clone();
    *slot.borrow_mut() = Some(Closure::new(move |t_ms: f64| {
        with_app(|app| app.frame(t_ms / 1000.0));
        if let Some(cb) = again.borrow().as_ref() {
            let _ = window().request_animation_frame(cb.as_ref().unchecked_ref());
        }
    }));
    if let Some(cb) = slot.borrow().as_ref() {
        let _ = window().request_animation_frame(cb.as_ref().unchecked_ref());
    }
}

async fn run() -> Result<(), String> {
    let params =
        web_sys::UrlSearchParams::new_with_str(&window().location().search().unwrap_or_default())
            .map_err(|_| "bad URL")?;
    let force_gl = params.get("backend").as_deref() == Some("gl");
    let bench = params
        .get("bench")
        .and_then(|n| n.parse::<usize>().ok())
        .map(|n| n.clamp(1, 20_000));
    let token = params.get("token").filter(|t| !t.is_empty());
    // `?forces=0` / `?trails=0`: start with force arrows / trails hidden (also for bench runs).
    let show_forces = params.get("forces").as_deref() != Some("0");
    let show_trails = params.get("trails").as_deref() != Some("0");
    for (id, on) in [("show-forces", show_forces), ("show-trails", show_trails)] {
        if let Some(cb) = el(id).and_then(|e| e.dyn_into::<web_sys::HtmlInputElement>().ok()) {
            cb.set_checked(on);
        }
    }
    let canvas = el("view")
        .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
        .ok_or("no <canvas id=view>")?;
    let dpr = window().device_pixel_ratio().clamp(1.0, 2.0);
    canvas.set_width((canvas.client_width().max(1) as f64 * dpr) as u32);
    canvas.set_height((canvas.client_height().max(1) as f64 * dpr) as u32);
    let renderer = Renderer::new(canvas.clone(), force_gl).await?;
    let stored = window()
        .local_storage()
        .ok()
        .flatten()
        .and_then(|s| s.get_item(MAPPING_KEY).ok().flatten());
    let mapping = GamepadMapping::from_json_or_default(stored.as_deref());
    let mut state = ConsoleState::default();
    let mut camera = OrbitCamera::default();
    if let Some(n) = bench {
        state.scene = Some(synthetic::scene(n));
        let half = state
            .scene
            .as_ref()
            .map(|s| s.geofence.max_m[0])
            .unwrap_or(3.0);
        camera.distance_m = (half * 2.4).max(6.0);
    }
    let app = App {
        renderer,
        canvas: canvas.clone(),
        camera,
        state,
        selection: Selection::default(),
        waypoints: WaypointList::default(),
        waypoints_changed: true,
        mapping,
        pad_edges: EdgeDetector::default(),
        pacer: ManualPacer::default(),
        keys_held: BTreeSet::new(),
        ws: None,
        ws_open: false,
        backoff: Backoff::default(),
        reconnect_at_s: None,
        token,
        next_request: 0,
        pending: BTreeMap::new(),
        bench,
        bench_stats: BenchStats::default(),
        frames_drawn: 0,
        show_forces,
        show_trails,
        gestures: Gestures::default(),
        scene: Scene::default(),
        last_panel_s: 0.0,
        last_plot_s: 0.0,
        roster_drawn: Vec::new(),
        force_note_drawn: None,
        selection_drawn: Vec::new(),
        message_until_s: 0.0,
        pad_seen: false,
        last_manual: None,
    };
    app.fill_mapping_form();
    APP.with(|cell| *cell.borrow_mut() = Some(app));
    install_handlers(&canvas);
    if bench.is_none() {
        with_app(|app| app.connect());
    } else {
        set_attr("conn", "data-state", "bench");
        set_text("conn", "bench mode (no server)");
    }
    start_frame_loop();
    Ok(())
}

/// Entry point: called by wasm-bindgen when the module loads.
#[wasm_bindgen(start)]
pub fn start() {
    std::panic::set_hook(Box::new(|info| {
        web_sys::console::error_1(&format!("swarmdeck panicked: {info}").into());
        set_attr("view", "data-error", "panic");
    }));
    wasm_bindgen_futures::spawn_local(async {
        if let Err(e) = run().await {
            web_sys::console::error_1(&format!("swarmdeck: {e}").into());
            set_attr("view", "data-error", &e);
            set_text("conn", &format!("cannot start: {e}"));
        }
    });
}

/// For tests and scripts: where world point `(x, y, z)` [m] is on the canvas [CSS px from its
/// top left], or an empty array when behind the camera or before start.
#[wasm_bindgen]
pub fn debug_project(x: f32, y: f32, z: f32) -> Vec<f32> {
    with_app(|app| {
        let (w, h) = app.viewport();
        app.camera.project([x, y, z], w, h).map(|p| p.to_vec())
    })
    .flatten()
    .unwrap_or_default()
}

/// For tests and scripts: a JSON summary of the console's state.
#[wasm_bindgen]
pub fn debug_state() -> String {
    with_app(|app| {
        serde_json::json!({
            "frames_drawn": app.frames_drawn,
            "telemetry_frames": app.state.frames,
            "connected": app.ws_open,
            "backend": app.renderer.backend,
            "selected": app.selection.to_vec(),
            "drones": app.state.drones.keys().collect::<Vec<_>>(),
            "waypoints": app.waypoints.points_m(),
            "camera_yaw_rad": app.camera.yaw_rad,
            "replay": app.state.replay.is_some(),
        })
        .to_string()
    })
    .unwrap_or_else(|| "{}".to_owned())
}
