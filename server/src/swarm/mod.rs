//! The swarm manager: operators' commands in, uplink actions out, safety on the way. Pure logic,
//! time passed in (flight time [s]); the runtime feeds it what each drone reports and sends what
//! it asks for through the radio scheduler.
//!
//! - Take-off and land are the drone's own (high-level commander: arm, take off to an absolute
//!   height; land until the landing is detected from the force estimate).
//! - Go-to, waypoint missions and formation moves are minimum-jerk trajectories generated here
//!   and streamed as full-state setpoints (position, velocity, acceleration, heading) at the
//!   manager's update rate; when one ends the drone gets a notify-setpoint-stop and holds the
//!   last point onboard.
//! - Manual control integrates stick input into a setpoint moving at up to
//!   [`SwarmConfig::manual_speed_m_s`], kept inside the geofence and within a leash of the
//!   drone; without input for [`SwarmConfig::deadman_s`] the setpoint stops moving (and after
//!   [`SwarmConfig::manual_release_s`] more the drone is handed back to onboard hover).
//! - Safety: waypoints outside the geofence are refused; a drone outside it (by more than
//!   [`SwarmConfig::geofence_margin_m`]) is made to land; pairs closer than
//!   [`SwarmConfig::min_separation_m`] raise warnings; low battery returns the drone above its
//!   take-off point and lands it; link and mocap losses end the server's plan for the drone
//!   (the drone's own watchdogs hold, land, or descend blind) and are reported.

pub mod trajectory;

use swarmdeck_protocol::console::{
    Aabb, Activity, ApiError, Command, CommandReply, DEFAULT_TAKEOFF_HEIGHT_M, ErrorCode, Event,
    EventKind, FlightStatus, Severity,
};

use trajectory::{Trajectory, TrajectoryPoint, wrap_pi};

/// Settings of the manager.
#[derive(Debug, Clone, PartialEq)]
pub struct SwarmConfig {
    /// Where drones may fly.
    pub geofence: Aabb,
    /// How far outside the geofence a drone may drift before it is made to land [m].
    pub geofence_margin_m: f32,
    /// Cruise speed of go-to and missions when a command gives none [m/s].
    pub cruise_speed_m_s: f32,
    /// Top speed of the manual setpoint [m/s].
    pub manual_speed_m_s: f32,
    /// Top yaw rate of manual control [rad/s].
    pub manual_yaw_rate_rad_s: f32,
    /// Farthest the manual setpoint may lead the drone [m].
    pub manual_leash_m: f32,
    /// Manual input older than this stops the setpoint (dead man) [s].
    pub deadman_s: f64,
    /// After the dead man, hand the drone back to onboard hover after this much more [s].
    pub manual_release_s: f64,
    /// Pairs of airborne drones closer than this raise a warning [m].
    pub min_separation_m: f32,
    /// A flying drone below this battery voltage returns and lands [V].
    pub low_battery_v: f32,
    /// How long a voltage must stay low before it counts [s] (ignores sag spikes).
    pub low_battery_hold_s: f64,
    /// After the last streamed trajectory point, keep streaming it this long before the
    /// notify-setpoint-stop [s].
    pub settle_s: f64,
}

impl Default for SwarmConfig {
    fn default() -> Self {
        Self {
            geofence: Aabb {
                min_m: [-3.0, -3.0, 0.0],
                max_m: [3.0, 3.0, 2.0],
            },
            geofence_margin_m: 0.3,
            cruise_speed_m_s: 0.5,
            manual_speed_m_s: 1.5,
            manual_yaw_rate_rad_s: 1.5,
            manual_leash_m: 0.5,
            deadman_s: 0.5,
            manual_release_s: 5.0,
            min_separation_m: 0.25,
            low_battery_v: 3.1,
            low_battery_hold_s: 2.0,
            settle_s: 0.5,
        }
    }
}

/// What the server knows of a drone at an instant (from telemetry and mocap).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Observed {
    /// Position estimate (world) [m].
    pub position_m: [f32; 3],
    /// Heading [rad].
    pub yaw_rad: f32,
    /// Flight state the drone reports.
    pub status: FlightStatus,
    /// Battery voltage [V] (0 = unknown).
    pub battery_v: f32,
    /// The mocap sees it.
    pub mocap_ok: bool,
    /// The radio reaches it.
    pub link_ok: bool,
}

impl Observed {
    fn airborne(&self) -> bool {
        matches!(
            self.status,
            FlightStatus::TakingOff
                | FlightStatus::Flying
                | FlightStatus::Landing
                | FlightStatus::CollisionReaction
                | FlightStatus::FailsafeDescent
        )
    }
}

/// What the manager wants sent to a drone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// Arm, then take off to `height_m` (absolute).
    Takeoff {
        /// Hover height [m].
        height_m: f32,
    },
    /// Land where it is.
    Land,
    /// Cut the motors.
    EmergencyStop,
    /// Leave the emergency stop.
    Reset,
    /// Stop streaming: the drone holds its last setpoint onboard.
    StopStreaming,
    /// A streamed full-state setpoint.
    Setpoint(TrajectoryPoint),
}

impl Action {
    /// `true` for a streamed setpoint (replaced by the next one; the others are queued and
    /// must arrive).
    pub fn is_streamed(&self) -> bool {
        matches!(self, Self::Setpoint(_))
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Plan {
    None,
    Trajectory {
        traj: Trajectory,
        mission: bool,
        reached: usize,
        done_at_s: Option<f64>,
    },
    Manual {
        setpoint_m: [f32; 3],
        yaw_rad: f32,
        axes: [f32; 3],
        yaw_in: f32,
        last_input_s: f64,
        deadman: bool,
    },
    ReturnHome {
        traj: Trajectory,
    },
}

#[derive(Debug, Clone)]
struct DroneCtl {
    id: u32,
    activity: Activity,
    plan: Plan,
    /// The point the drone is asked to hold or track [m] (for display).
    setpoint_m: [f32; 3],
    setpoint_yaw_rad: f32,
    /// Where it took off [m].
    home_m: [f32; 3],
    streaming: bool,
    last: Observed,
    seen: bool,
    low_battery_since_s: Option<f64>,
    low_battery_handled: bool,
    breach_handled: bool,
    /// A loss was reported (so a recovery is worth reporting).
    link_lost_reported: bool,
    mocap_lost_reported: bool,
}

/// The swarm manager.
#[derive(Debug)]
pub struct SwarmManager {
    config: SwarmConfig,
    drones: Vec<DroneCtl>,
    events: Vec<Event>,
    /// Last separation warning per pair, to repeat at most every 2 s.
    separation_warned: std::collections::HashMap<(u32, u32), f64>,
    actions: Vec<(usize, Action)>,
}

/// A drone index and the points it flies through [m].
type DronePath = (usize, Vec<[f32; 3]>);

/// How often a pair's separation warning repeats [s].
const SEPARATION_REPEAT_S: f64 = 2.0;

impl SwarmManager {
    /// A manager for drones with these ids, in this order (the index used everywhere else).
    pub fn new(config: SwarmConfig, ids: &[u32]) -> Self {
        let drones = ids
            .iter()
            .map(|&id| DroneCtl {
                id,
                activity: Activity::Idle,
                plan: Plan::None,
                setpoint_m: [0.0; 3],
                setpoint_yaw_rad: 0.0,
                home_m: [0.0; 3],
                streaming: false,
                last: Observed::default(),
                seen: false,
                low_battery_since_s: None,
                low_battery_handled: false,
                breach_handled: false,
                link_lost_reported: false,
                mocap_lost_reported: false,
            })
            .collect();
        Self {
            config,
            drones,
            events: Vec::new(),
            separation_warned: Default::default(),
            actions: Vec::new(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &SwarmConfig {
        &self.config
    }

    /// Index of the drone with this id.
    pub fn index_of(&self, id: u32) -> Option<usize> {
        self.drones.iter().position(|d| d.id == id)
    }

    /// Drones a take-off would refuse for want of a pose or a link, as the manager last
    /// observed them (a drone never observed counts as not ready).
    pub fn not_ready(&self) -> Vec<u32> {
        self.drones
            .iter()
            .filter(|d| !(d.seen && d.last.mocap_ok && d.last.link_ok))
            .map(|d| d.id)
            .collect()
    }

    /// Ids, in index order.
    pub fn ids(&self) -> Vec<u32> {
        self.drones.iter().map(|d| d.id).collect()
    }

    /// What the server does with drone `i`, its setpoint [m], and the waypoint being flown to.
    pub fn view(&self, i: usize) -> Option<(Activity, [f32; 3], Option<u32>)> {
        self.drones.get(i).map(|d| {
            let wp = match &d.plan {
                Plan::Trajectory {
                    mission: true,
                    reached,
                    ..
                } => Some(*reached as u32),
                _ => None,
            };
            (d.activity, d.setpoint_m, wp)
        })
    }

    /// Events since the last call, oldest first.
    pub fn drain_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    fn event(
        &mut self,
        t_s: f64,
        drone: Option<u32>,
        kind: EventKind,
        severity: Severity,
        message: String,
    ) {
        self.events.push(Event {
            t_s,
            drone,
            kind,
            severity,
            message,
        });
    }

    fn selection(&self, ids: Option<&[u32]>) -> Result<Vec<usize>, ApiError> {
        match ids {
            None => Ok((0..self.drones.len()).collect()),
            Some([]) => Err(ApiError::new(
                ErrorCode::BadRequest,
                "the selection \"drones\" is empty",
            )),
            Some(ids) => {
                let mut out = Vec::with_capacity(ids.len());
                for &id in ids {
                    let i = self.index_of(id).ok_or_else(|| {
                        ApiError::new(ErrorCode::UnknownDrone, format!("no drone with id {id}"))
                    })?;
                    if !out.contains(&i) {
                        out.push(i);
                    }
                }
                Ok(out)
            }
        }
    }

    fn outside_fence(&self, id: u32, p: [f32; 3]) -> Option<ApiError> {
        if self.config.geofence.contains(p) {
            return None;
        }
        let g = self.config.geofence;
        Some(ApiError::new(
            ErrorCode::OutsideGeofence,
            format!(
                "drone {id}: target ({:.2}, {:.2}, {:.2}) m is outside the geofence \
                 x {:.2}..{:.2}, y {:.2}..{:.2}, z {:.2}..{:.2} m",
                p[0],
                p[1],
                p[2],
                g.min_m[0],
                g.max_m[0],
                g.min_m[1],
                g.max_m[1],
                g.min_m[2],
                g.max_m[2]
            ),
        ))
    }

    /// Applies a command to drones `ids` (all when `None`) at flight time `t_s`. Checks
    /// everything first: on an error nothing has changed.
    pub fn command(
        &mut self,
        t_s: f64,
        ids: Option<&[u32]>,
        command: &Command,
    ) -> Result<CommandReply, ApiError> {
        let result = self.command_inner(t_s, ids, command);
        match &result {
            Ok(reply) => {
                if !matches!(command, Command::Manual { .. }) {
                    let msg = format!("{} → drones {:?}", command.name(), reply.drones);
                    self.event(t_s, None, EventKind::Command, Severity::Info, msg);
                }
            }
            Err(e) => {
                let msg = format!("{} refused: {}", command.name(), e.message);
                self.event(
                    t_s,
                    None,
                    EventKind::CommandRejected,
                    Severity::Warning,
                    msg,
                );
            }
        }
        result
    }

    fn command_inner(
        &mut self,
        t_s: f64,
        ids: Option<&[u32]>,
        command: &Command,
    ) -> Result<CommandReply, ApiError> {
        command
            .validate()
            .map_err(|e| ApiError::new(ErrorCode::InvalidValue, e.0))?;
        let sel = self.selection(ids)?;
        let reply = CommandReply {
            drones: sel.iter().map(|&i| self.drones[i].id).collect(),
            command: command.name().to_owned(),
        };
        match command {
            Command::Takeoff { height_m } => {
                let h = height_m.unwrap_or(DEFAULT_TAKEOFF_HEIGHT_M);
                for &i in &sel {
                    let d = &self.drones[i];
                    let target = [d.last.position_m[0], d.last.position_m[1], h];
                    if let Some(e) = self.outside_fence(d.id, target) {
                        return Err(e);
                    }
                    if d.last.status == FlightStatus::EmergencyStop {
                        return Err(ApiError::new(
                            ErrorCode::InvalidState,
                            format!("drone {} is emergency-stopped: send reset first", d.id),
                        ));
                    }
                    if !d.last.mocap_ok {
                        return Err(ApiError::new(
                            ErrorCode::InvalidState,
                            format!("drone {}: the mocap does not see it", d.id),
                        ));
                    }
                }
                for &i in &sel {
                    let d = &mut self.drones[i];
                    if d.last.airborne() {
                        // Already up: go to the height instead (as a trajectory).
                        let to = [d.setpoint_m[0], d.setpoint_m[1], h];
                        let traj = Trajectory::through(
                            d.setpoint_m,
                            &[to],
                            d.setpoint_yaw_rad,
                            d.setpoint_yaw_rad,
                            self.config.cruise_speed_m_s,
                            t_s,
                        );
                        d.plan = Plan::Trajectory {
                            traj,
                            mission: false,
                            reached: 0,
                            done_at_s: None,
                        };
                        d.activity = Activity::Goto;
                        continue;
                    }
                    d.home_m = d.last.position_m;
                    d.setpoint_m = [d.last.position_m[0], d.last.position_m[1], h];
                    d.setpoint_yaw_rad = d.last.yaw_rad;
                    d.plan = Plan::None;
                    d.activity = Activity::Takeoff;
                    d.streaming = false;
                    d.low_battery_handled = false;
                    d.breach_handled = false;
                    self.actions.push((i, Action::Takeoff { height_m: h }));
                }
            }
            Command::Land {} => {
                for &i in &sel {
                    self.land(i);
                }
            }
            Command::Hover {} => {
                for &i in &sel {
                    let d = &mut self.drones[i];
                    if d.last.airborne() {
                        d.plan = Plan::None;
                        d.activity = Activity::Hover;
                        if d.streaming {
                            d.streaming = false;
                            self.actions.push((i, Action::StopStreaming));
                        }
                    }
                }
            }
            Command::Goto {
                position_m,
                yaw_rad,
                speed_m_s,
            } => {
                let speed = speed_m_s.unwrap_or(self.config.cruise_speed_m_s);
                let plans = self.formation(&sel, &[*position_m])?;
                for (i, points) in plans {
                    let d = &self.drones[i];
                    let yaw_to = yaw_rad.unwrap_or(d.setpoint_yaw_rad);
                    self.start_trajectory(i, &points, yaw_to, speed, t_s, false);
                }
            }
            Command::Waypoints {
                waypoints,
                speed_m_s,
            } => {
                let speed = speed_m_s.unwrap_or(self.config.cruise_speed_m_s);
                let plans = self.formation(&sel, waypoints)?;
                for (i, points) in plans {
                    let yaw_to = self.drones[i].setpoint_yaw_rad;
                    self.start_trajectory(i, &points, yaw_to, speed, t_s, true);
                }
            }
            Command::Manual { axes, yaw } => {
                for &i in &sel {
                    let d = &self.drones[i];
                    if !matches!(
                        d.last.status,
                        FlightStatus::Flying | FlightStatus::CollisionReaction
                    ) {
                        return Err(ApiError::new(
                            ErrorCode::InvalidState,
                            format!(
                                "drone {}: manual control needs it flying (take off first)",
                                d.id
                            ),
                        ));
                    }
                }
                for &i in &sel {
                    let d = &mut self.drones[i];
                    match &mut d.plan {
                        Plan::Manual {
                            axes: a,
                            yaw_in,
                            last_input_s,
                            deadman,
                            ..
                        } => {
                            *a = *axes;
                            *yaw_in = *yaw;
                            *last_input_s = t_s;
                            *deadman = false;
                        }
                        _ => {
                            d.plan = Plan::Manual {
                                setpoint_m: d.setpoint_m,
                                yaw_rad: d.setpoint_yaw_rad,
                                axes: *axes,
                                yaw_in: *yaw,
                                last_input_s: t_s,
                                deadman: false,
                            };
                            d.activity = Activity::Manual;
                        }
                    }
                }
            }
            Command::EmergencyStop {} => {
                for &i in &sel {
                    let d = &mut self.drones[i];
                    d.plan = Plan::None;
                    d.activity = Activity::Stopped;
                    d.streaming = false;
                    self.actions.push((i, Action::EmergencyStop));
                }
                let ids: Vec<u32> = sel.iter().map(|&i| self.drones[i].id).collect();
                self.event(
                    t_s,
                    None,
                    EventKind::EmergencyStop,
                    Severity::Error,
                    format!("emergency stop: drones {ids:?}"),
                );
            }
            Command::Reset {} => {
                for &i in &sel {
                    let d = &self.drones[i];
                    if d.last.airborne() {
                        return Err(ApiError::new(
                            ErrorCode::InvalidState,
                            format!("drone {} is flying: reset is for stopped drones", d.id),
                        ));
                    }
                }
                for &i in &sel {
                    let d = &mut self.drones[i];
                    d.plan = Plan::None;
                    d.activity = Activity::Idle;
                    self.actions.push((i, Action::Reset));
                }
            }
        }
        Ok(reply)
    }

    /// Per drone, the points it flies through for a (formation) move of the selection: the
    /// points are the selection's centroid; each drone keeps its offset from it. Refuses the
    /// whole move if a drone is not flying or any point falls outside the geofence.
    fn formation(&self, sel: &[usize], points: &[[f32; 3]]) -> Result<Vec<DronePath>, ApiError> {
        for &i in sel {
            let d = &self.drones[i];
            if !matches!(
                d.last.status,
                FlightStatus::Flying | FlightStatus::CollisionReaction | FlightStatus::TakingOff
            ) || matches!(d.activity, Activity::Land | Activity::Stopped)
            {
                return Err(ApiError::new(
                    ErrorCode::InvalidState,
                    format!("drone {} is not flying (take off first)", d.id),
                ));
            }
        }
        let n = sel.len() as f32;
        let mut c = [0.0f32; 3];
        for &i in sel {
            for (k, ck) in c.iter_mut().enumerate() {
                *ck += self.drones[i].setpoint_m[k] / n;
            }
        }
        let mut out = Vec::with_capacity(sel.len());
        for &i in sel {
            let d = &self.drones[i];
            let off = if sel.len() == 1 {
                [0.0; 3]
            } else {
                [
                    d.setpoint_m[0] - c[0],
                    d.setpoint_m[1] - c[1],
                    d.setpoint_m[2] - c[2],
                ]
            };
            let mut pts = Vec::with_capacity(points.len());
            for p in points {
                let q = [p[0] + off[0], p[1] + off[1], p[2] + off[2]];
                if let Some(e) = self.outside_fence(d.id, q) {
                    return Err(e);
                }
                pts.push(q);
            }
            out.push((i, pts));
        }
        Ok(out)
    }

    fn start_trajectory(
        &mut self,
        i: usize,
        points: &[[f32; 3]],
        yaw_to_rad: f32,
        speed_m_s: f32,
        t_s: f64,
        mission: bool,
    ) {
        let d = &mut self.drones[i];
        let traj = Trajectory::through(
            d.setpoint_m,
            points,
            d.setpoint_yaw_rad,
            yaw_to_rad,
            speed_m_s,
            t_s,
        );
        d.plan = Plan::Trajectory {
            traj,
            mission,
            reached: 0,
            done_at_s: None,
        };
        d.activity = if mission {
            Activity::Mission
        } else {
            Activity::Goto
        };
    }

    fn land(&mut self, i: usize) {
        let d = &mut self.drones[i];
        d.plan = Plan::None;
        if d.last.airborne() || d.activity == Activity::Takeoff {
            d.activity = Activity::Land;
            d.setpoint_m = [d.last.position_m[0], d.last.position_m[1], 0.0];
            if d.streaming {
                d.streaming = false;
                self.actions.push((i, Action::StopStreaming));
            }
            self.actions.push((i, Action::Land));
        }
    }

    /// One update at flight time `t_s` after `dt_s`, with what each drone reports (index
    /// order). Returns the actions to send, per drone index.
    pub fn update(&mut self, t_s: f64, dt_s: f64, observed: &[Observed]) -> Vec<(usize, Action)> {
        for (i, o) in observed.iter().enumerate().take(self.drones.len()) {
            self.observe(t_s, i, *o);
        }
        for i in 0..self.drones.len() {
            self.safety(t_s, i);
            self.step_plan(t_s, dt_s, i);
        }
        self.separation(t_s);
        std::mem::take(&mut self.actions)
    }

    fn observe(&mut self, t_s: f64, i: usize, o: Observed) {
        let d = &mut self.drones[i];
        let prev = d.last;
        let first = !d.seen;
        d.last = o;
        d.seen = true;
        if first {
            d.setpoint_m = o.position_m;
            d.setpoint_yaw_rad = o.yaw_rad;
            d.home_m = o.position_m;
            return;
        }
        let id = d.id;
        // Activities that end with the drone's state.
        match (d.activity, o.status) {
            (Activity::Takeoff, FlightStatus::Flying) => {
                d.activity = Activity::Hover;
                self.event(
                    t_s,
                    Some(id),
                    EventKind::TakeoffComplete,
                    Severity::Info,
                    format!("drone {id} is up"),
                );
            }
            (Activity::Land, FlightStatus::Landed | FlightStatus::Idle) => {
                d.activity = Activity::Idle;
                d.setpoint_m = o.position_m;
                self.event(
                    t_s,
                    Some(id),
                    EventKind::Landed,
                    Severity::Info,
                    format!("drone {id} landed"),
                );
            }
            (a, FlightStatus::Landed | FlightStatus::Idle)
                if prev.airborne() && !matches!(a, Activity::Idle | Activity::Stopped) =>
            {
                // Landed by itself (watchdog, failsafe): nothing to stream any more.
                d.activity = Activity::Idle;
                d.plan = Plan::None;
                d.streaming = false;
                d.setpoint_m = o.position_m;
                self.event(
                    t_s,
                    Some(id),
                    EventKind::Landed,
                    Severity::Warning,
                    format!("drone {id} landed by itself"),
                );
            }
            (a, FlightStatus::EmergencyStop) if a != Activity::Stopped => {
                d.activity = Activity::Stopped;
                d.plan = Plan::None;
                d.streaming = false;
            }
            _ => {}
        }
        if o.status == FlightStatus::CollisionReaction
            && prev.status != FlightStatus::CollisionReaction
        {
            self.event(
                t_s,
                Some(id),
                EventKind::Collision,
                Severity::Warning,
                format!("drone {id} detected a collision"),
            );
        }
        if prev.link_ok && !o.link_ok {
            let d = &mut self.drones[i];
            d.link_lost_reported = true;
            let had_plan = d.plan != Plan::None;
            d.plan = Plan::None;
            d.streaming = false;
            if had_plan {
                d.activity = Activity::Hover;
            }
            self.event(
                t_s,
                Some(id),
                EventKind::LinkLost,
                Severity::Error,
                format!("drone {id}: no answer on the radio (its watchdog holds, then lands)"),
            );
        } else if !prev.link_ok && o.link_ok && self.drones[i].link_lost_reported {
            self.drones[i].link_lost_reported = false;
            self.event(
                t_s,
                Some(id),
                EventKind::LinkRestored,
                Severity::Info,
                format!("drone {id}: the radio reaches it again"),
            );
        }
        if prev.mocap_ok && !o.mocap_ok {
            let d = &mut self.drones[i];
            d.mocap_lost_reported = true;
            let airborne = o.airborne();
            d.plan = Plan::None;
            if d.streaming {
                d.streaming = false;
                self.actions.push((i, Action::StopStreaming));
            }
            if airborne {
                d.activity = Activity::Land;
            }
            self.event(
                t_s,
                Some(id),
                EventKind::MocapLost,
                Severity::Error,
                format!("drone {id}: the mocap lost it (it descends blind)"),
            );
        } else if !prev.mocap_ok && o.mocap_ok && self.drones[i].mocap_lost_reported {
            self.drones[i].mocap_lost_reported = false;
            self.event(
                t_s,
                Some(id),
                EventKind::MocapRestored,
                Severity::Info,
                format!("drone {id}: the mocap sees it again"),
            );
        }
    }

    fn safety(&mut self, t_s: f64, i: usize) {
        let d = &self.drones[i];
        let o = d.last;
        if !o.airborne() || matches!(d.activity, Activity::Land | Activity::Stopped) {
            if !o.airborne() {
                self.drones[i].low_battery_since_s = None;
            }
            return;
        }
        let id = d.id;
        // Geofence: outside by more than the margin → land.
        let g = self.config.geofence;
        let m = self.config.geofence_margin_m;
        let outside =
            (0..3).any(|k| o.position_m[k] < g.min_m[k] - m || (o.position_m[k] > g.max_m[k] + m));
        if outside && !d.breach_handled {
            self.drones[i].breach_handled = true;
            let p = o.position_m;
            self.event(
                t_s,
                Some(id),
                EventKind::GeofenceBreach,
                Severity::Error,
                format!(
                    "drone {id} left the geofence at ({:.2}, {:.2}, {:.2}) m: landing",
                    p[0], p[1], p[2]
                ),
            );
            self.land(i);
            return;
        }
        // Low battery, held for a while → fly above home, land.
        let d = &mut self.drones[i];
        if o.battery_v > 0.0 && o.battery_v < self.config.low_battery_v {
            let since = *d.low_battery_since_s.get_or_insert(t_s);
            if t_s - since >= self.config.low_battery_hold_s && !d.low_battery_handled {
                d.low_battery_handled = true;
                let to = [d.home_m[0], d.home_m[1], d.setpoint_m[2]];
                let traj = Trajectory::through(
                    d.setpoint_m,
                    &[to],
                    d.setpoint_yaw_rad,
                    d.setpoint_yaw_rad,
                    self.config.cruise_speed_m_s,
                    t_s,
                );
                d.plan = Plan::ReturnHome { traj };
                d.activity = Activity::Land;
                let v = o.battery_v;
                self.event(
                    t_s,
                    Some(id),
                    EventKind::LowBattery,
                    Severity::Warning,
                    format!("drone {id}: battery {v:.2} V: returning home to land"),
                );
            }
        } else {
            d.low_battery_since_s = None;
        }
    }

    fn step_plan(&mut self, t_s: f64, dt_s: f64, i: usize) {
        let cfg = self.config.clone();
        let d = &mut self.drones[i];
        let id = d.id;
        let mut new_events = Vec::new();
        let mut finished = false;
        let mut land_now = false;
        match &mut d.plan {
            Plan::None => {}
            Plan::Trajectory {
                traj,
                mission,
                reached,
                done_at_s,
            } => {
                if let Some((k, p)) = traj.eval(t_s) {
                    while *reached < k {
                        *reached += 1;
                        if *mission {
                            new_events.push((
                                EventKind::WaypointReached,
                                format!("drone {id} reached waypoint {}", *reached - 1),
                            ));
                        }
                    }
                    d.setpoint_m = p.position_m;
                    d.setpoint_yaw_rad = p.yaw_rad;
                    d.streaming = true;
                    self.actions.push((i, Action::Setpoint(p)));
                    let end_s = traj.t0_s + f64::from(traj.duration_s());
                    if t_s >= end_s {
                        let done = *done_at_s.get_or_insert(t_s);
                        if t_s - done >= cfg.settle_s {
                            if *mission {
                                new_events.push((
                                    EventKind::WaypointReached,
                                    format!("drone {id} reached waypoint {}", traj.len() - 1),
                                ));
                                new_events.push((
                                    EventKind::MissionComplete,
                                    format!("drone {id} finished its mission"),
                                ));
                            }
                            finished = true;
                        }
                    }
                }
            }
            Plan::ReturnHome { traj } => {
                if let Some((_, p)) = traj.eval(t_s) {
                    d.setpoint_m = p.position_m;
                    d.setpoint_yaw_rad = p.yaw_rad;
                    d.streaming = true;
                    self.actions.push((i, Action::Setpoint(p)));
                    if t_s >= traj.t0_s + f64::from(traj.duration_s()) + cfg.settle_s {
                        land_now = true;
                    }
                }
            }
            Plan::Manual {
                setpoint_m,
                yaw_rad,
                axes,
                yaw_in,
                last_input_s,
                deadman,
            } => {
                let idle_s = t_s - *last_input_s;
                if idle_s > cfg.deadman_s && !*deadman {
                    *deadman = true;
                    *axes = [0.0; 3];
                    *yaw_in = 0.0;
                    new_events.push((
                        EventKind::DeadMan,
                        format!(
                            "drone {id}: no manual input for {:.1} s: holding",
                            cfg.deadman_s
                        ),
                    ));
                }
                let dt = dt_s as f32;
                let v = axes.map(|a| a * cfg.manual_speed_m_s);
                let g = cfg.geofence;
                let pos = d.last.position_m;
                for k in 0..3 {
                    let next = setpoint_m[k] + v[k] * dt;
                    // Leash: never lead the drone by more than the leash.
                    let lo = pos[k] - cfg.manual_leash_m;
                    let hi = pos[k] + cfg.manual_leash_m;
                    let next = if next > hi && v[k] > 0.0 {
                        setpoint_m[k].max(hi)
                    } else if next < lo && v[k] < 0.0 {
                        setpoint_m[k].min(lo)
                    } else {
                        next
                    };
                    setpoint_m[k] = next.clamp(g.min_m[k], g.max_m[k]);
                }
                // Keep the floor out of reach.
                setpoint_m[2] = setpoint_m[2].max(g.min_m[2] + 0.1);
                *yaw_rad = wrap_pi(*yaw_rad + *yaw_in * cfg.manual_yaw_rate_rad_s * dt);
                let at_limit =
                    |k: usize| setpoint_m[k] <= g.min_m[k] || setpoint_m[k] >= g.max_m[k];
                let vel = [0, 1, 2].map(|k| if at_limit(k) { 0.0 } else { v[k] });
                let p = TrajectoryPoint {
                    position_m: *setpoint_m,
                    velocity_m_s: vel,
                    acceleration_m_s2: [0.0; 3],
                    yaw_rad: *yaw_rad,
                };
                d.setpoint_m = p.position_m;
                d.setpoint_yaw_rad = p.yaw_rad;
                d.streaming = true;
                self.actions.push((i, Action::Setpoint(p)));
                if *deadman && idle_s > cfg.deadman_s + cfg.manual_release_s {
                    finished = true;
                }
            }
        }
        if finished {
            d.plan = Plan::None;
            d.activity = Activity::Hover;
            d.streaming = false;
            self.actions.push((i, Action::StopStreaming));
        }
        for (kind, msg) in new_events {
            self.event(t_s, Some(id), kind, Severity::Info, msg);
        }
        if land_now {
            self.land(i);
        }
    }

    fn separation(&mut self, t_s: f64) {
        let min2 = self.config.min_separation_m.powi(2);
        let airborne: Vec<(u32, [f32; 3])> = self
            .drones
            .iter()
            .filter(|d| d.last.airborne())
            .map(|d| (d.id, d.last.position_m))
            .collect();
        let mut warn = Vec::new();
        for (a, pa) in airborne.iter().enumerate() {
            for (b, pb) in airborne.iter().enumerate().skip(a + 1) {
                let d2: f32 = (0..3).map(|k| (pa.1[k] - pb.1[k]).powi(2)).sum();
                if d2 < min2 {
                    warn.push((airborne[a].0, airborne[b].0, d2.sqrt()));
                }
            }
        }
        for (a, b, dist) in warn {
            let last = self.separation_warned.get(&(a, b)).copied();
            if last.is_none_or(|l| t_s - l >= SEPARATION_REPEAT_S) {
                self.separation_warned.insert((a, b), t_s);
                self.event(
                    t_s,
                    Some(a),
                    EventKind::SeparationWarning,
                    Severity::Warning,
                    format!(
                        "drones {a} and {b} are {dist:.2} m apart (minimum {:.2} m)",
                        self.config.min_separation_m
                    ),
                );
            }
        }
    }
}

#[cfg(test)]
mod tests;
