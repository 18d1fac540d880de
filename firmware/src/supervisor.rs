//! The supervisor: the flight state and what moves it. Fires the state machine's triggers
//! (the entry actions are [`crate::Firmware`]'s), watches the setpoint stream and the poses,
//! times the collision reaction and its re-arming, flies the blind failsafe descent, checks
//! the battery, and keeps the queue of events for the ground.

use crate::GRAVITY_M_S2;
use crate::flight::{POSITION_DIVIDER, POSITION_HZ, secs_to_ticks};
use crate::math::{Vec3, finite_or};
use crate::params::Params;
use crate::state_machine::{Trigger, next_state};
use crate::types::{Event, EventKind, FlightState};

/// Pending events kept when nobody drains them (oldest dropped first).
const EVENT_CAPACITY: usize = 16;
/// Gain of the failsafe descent's climb-rate loop [1/s].
const FAILSAFE_RATE_GAIN: f32 = 2.0;

/// A fixed-size queue of events; when full, the oldest is dropped.
#[derive(Clone, Debug)]
pub(crate) struct EventQueue {
    events: [Option<Event>; EVENT_CAPACITY],
    head: usize,
    len: usize,
}

impl Default for EventQueue {
    fn default() -> Self {
        Self {
            events: [None; EVENT_CAPACITY],
            head: 0,
            len: 0,
        }
    }
}

impl EventQueue {
    /// Adds an event stamped with `tick`.
    pub fn push(&mut self, tick: u32, kind: EventKind) {
        if self.len == EVENT_CAPACITY {
            // Full: drop the oldest so the newest is kept.
            self.head = (self.head + 1) % EVENT_CAPACITY;
            self.len -= 1;
        }
        let slot = (self.head + self.len) % EVENT_CAPACITY;
        self.events[slot] = Some(Event { tick, kind });
        self.len += 1;
    }

    /// Takes the oldest event.
    pub fn pop(&mut self) -> Option<Event> {
        if self.len == 0 {
            return None;
        }
        let e = self.events[self.head].take();
        self.head = (self.head + 1) % EVENT_CAPACITY;
        self.len -= 1;
        e
    }
}

/// The setpoint watchdog's phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum StreamWatch {
    /// Not watching (onboard moves need no stream).
    Off,
    /// Setpoints are streaming.
    Streaming,
    /// The warning time passed: holding position, landing at the shutdown time.
    Holding,
}

/// What the setpoint watchdog asks for on one position step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum StreamAlarm {
    /// Nothing to do.
    None,
    /// The warning time passed: hold position.
    Hold,
    /// The shutdown time passed: land.
    Land,
}

/// Flight state, watchdogs and timers of one drone.
#[derive(Clone, Debug)]
pub(crate) struct Supervisor {
    /// The flight state.
    pub state: FlightState,
    /// 500 Hz ticks since the state was entered.
    pub ticks_in_state: u32,
    /// Offset added to the setpoint during a collision reaction [m].
    pub collision_offset_m: Vec3,
    /// Ticks left of the collision reaction.
    pub collision_ticks_left: u32,
    /// Ticks until collision detection is armed again.
    pub collision_rearm_ticks: u32,
    /// Ticks since the last streamed setpoint or manual input.
    pub stream_age_ticks: u32,
    /// The setpoint watchdog's phase.
    pub stream_watch: StreamWatch,
    /// Dead-reckoned climb rate during the failsafe descent [m/s].
    pub failsafe_vz_m_s: f32,
    /// Battery current, low-passed at 100 Hz [A].
    pub current_a: f32,
    low_battery_steps: u32,
    battery_low_reported: bool,
    /// Events for the ground.
    pub events: EventQueue,
}

impl Default for Supervisor {
    fn default() -> Self {
        Self {
            state: FlightState::Idle,
            ticks_in_state: 0,
            collision_offset_m: Vec3::ZERO,
            collision_ticks_left: 0,
            collision_rearm_ticks: 0,
            stream_age_ticks: 0,
            stream_watch: StreamWatch::Off,
            failsafe_vz_m_s: 0.0,
            current_a: 0.0,
            low_battery_steps: 0,
            battery_low_reported: false,
            events: EventQueue::default(),
        }
    }
}

impl Supervisor {
    /// Moves the state machine: `None` (and nothing changes) if the table refuses, else
    /// whether the motors start with this transition (the caller runs the motor-start entry
    /// action and, if the new state has them off, clears the outputs).
    pub fn transition(&mut self, trigger: Trigger) -> Option<bool> {
        let next = next_state(self.state, trigger)?;
        let start = next.motors_enabled() && !self.state.motors_enabled();
        if !next.motors_enabled() {
            self.stream_watch = StreamWatch::Off;
        }
        if next != self.state {
            self.ticks_in_state = 0;
        }
        self.state = next;
        Some(start)
    }

    /// Motors started: no reaction, detection re-arms after `rearm_s` [s].
    pub fn reset_collision(&mut self, rearm_s: f32) {
        self.leave_collision_reaction();
        self.collision_rearm_ticks = secs_to_ticks(rearm_s);
    }

    /// Drops any collision offset and the reaction timer.
    pub fn leave_collision_reaction(&mut self) {
        self.collision_offset_m = Vec3::ZERO;
        self.collision_ticks_left = 0;
    }

    /// A streamed setpoint or manual input arrived: (re)start the watchdog.
    pub fn stream_fed(&mut self) {
        self.stream_age_ticks = 0;
        self.stream_watch = StreamWatch::Streaming;
    }

    /// One position step of the setpoint watchdog (`warn_s`, `land_s` [s]).
    pub fn stream_step(&mut self, warn_s: f32, land_s: f32) -> StreamAlarm {
        if self.stream_watch == StreamWatch::Off {
            return StreamAlarm::None;
        }
        self.stream_age_ticks = self.stream_age_ticks.saturating_add(POSITION_DIVIDER);
        if self.stream_watch == StreamWatch::Streaming
            && self.stream_age_ticks >= secs_to_ticks(warn_s)
        {
            self.stream_watch = StreamWatch::Holding;
            StreamAlarm::Hold
        } else if self.stream_watch == StreamWatch::Holding
            && self.stream_age_ticks >= secs_to_ticks(land_s)
        {
            StreamAlarm::Land
        } else {
            StreamAlarm::None
        }
    }

    /// One position step of the collision reaction timer: `true` when it ran out now.
    pub fn reaction_expired(&mut self) -> bool {
        if self.state != FlightState::CollisionReaction {
            return false;
        }
        self.collision_ticks_left = self.collision_ticks_left.saturating_sub(POSITION_DIVIDER);
        self.collision_ticks_left == 0
    }

    /// The reaction ended: no offset, detection re-arms after `rearm_s` [s].
    pub fn reaction_done(&mut self, rearm_s: f32) {
        self.collision_offset_m = Vec3::ZERO;
        self.collision_rearm_ticks = secs_to_ticks(rearm_s);
    }

    /// One position step of the re-arm timer; then whether detection is armed.
    pub fn detection_armed(&mut self) -> bool {
        self.collision_rearm_ticks = self.collision_rearm_ticks.saturating_sub(POSITION_DIVIDER);
        self.state == FlightState::Flying && self.collision_rearm_ticks == 0
    }

    /// A collision was detected along the unit `direction`: back off against it.
    pub fn begin_reaction(&mut self, direction: Vec3, p: &Params) {
        self.collision_offset_m = direction * p.collision_offset_m;
        self.collision_ticks_left = secs_to_ticks(p.collision_hold_s).max(1);
    }

    /// One position step of the blind descent: integrates the world-frame specific force's
    /// vertical mean `specific_force_z_m_s2` [m/s²] into the climb rate, and returns the
    /// collective thrust [N] that descends at the landing speed, for mass `mass_kg` [kg] and
    /// vertical force estimate `f_hat_z_n` [N].
    pub fn failsafe_thrust_n(
        &mut self,
        specific_force_z_m_s2: f32,
        mass_kg: f32,
        f_hat_z_n: f32,
        p: &Params,
        dt_s: f32,
    ) -> f32 {
        self.failsafe_vz_m_s += (specific_force_z_m_s2 - GRAVITY_M_S2) * dt_s;
        self.failsafe_vz_m_s = finite_or(self.failsafe_vz_m_s, 0.0).clamp(-5.0, 5.0);
        let accel = FAILSAFE_RATE_GAIN * (-p.land_speed_m_s - self.failsafe_vz_m_s);
        let thrust = mass_kg * (GRAVITY_M_S2 + accel) - f_hat_z_n;
        finite_or(thrust, 0.0).clamp(0.0, p.pos_f_limit_z_n)
    }

    /// At 100 Hz: low-pass the current sample `current_a` [A] and check the sag-compensated
    /// voltage of `battery_v` [V]; `true` once, after one second below the threshold.
    pub fn check_battery(&mut self, current_a: f32, battery_v: f32, p: &Params) -> bool {
        if current_a.is_finite() && (-1.0..30.0).contains(&current_a) {
            self.current_a += (current_a - self.current_a) * 0.1;
        }
        let resting_v = battery_v + self.current_a * p.battery_r_ohm;
        if resting_v < p.battery_low_v {
            self.low_battery_steps = self.low_battery_steps.saturating_add(1);
        } else {
            self.low_battery_steps = 0;
        }
        // One second below the threshold.
        if self.low_battery_steps > POSITION_HZ && !self.battery_low_reported {
            self.battery_low_reported = true;
            return true;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_event_queue_keeps_the_newest_when_full() {
        let mut q = EventQueue::default();
        for tick in 0..(EVENT_CAPACITY as u32 + 3) {
            q.push(tick, EventKind::BatteryLow);
        }
        let ticks: Vec<u32> = core::iter::from_fn(|| q.pop()).map(|e| e.tick).collect();
        assert_eq!(ticks.len(), EVENT_CAPACITY);
        assert_eq!(ticks[0], 3);
        assert_eq!(*ticks.last().expect("some"), EVENT_CAPACITY as u32 + 2);
        assert_eq!(q.pop(), None);
    }

    #[test]
    fn a_refused_trigger_changes_nothing_and_motor_start_is_reported() {
        let mut s = Supervisor::default();
        assert_eq!(s.transition(Trigger::ReactionDone), None);
        assert_eq!(s.state, FlightState::Idle);
        assert_eq!(s.transition(Trigger::TakeoffCommand), Some(true));
        assert_eq!(s.state, FlightState::TakingOff);
        s.stream_fed();
        assert_eq!(s.transition(Trigger::EmergencyStopCommand), Some(false));
        assert_eq!(
            s.stream_watch,
            StreamWatch::Off,
            "motors off stop the watchdog"
        );
    }

    #[test]
    fn the_stream_watchdog_holds_then_lands() {
        let mut s = Supervisor::default();
        assert_eq!(s.stream_step(0.5, 2.0), StreamAlarm::None, "off");
        s.stream_fed();
        let steps = |s: &mut Supervisor, alarm| {
            (1..1000)
                .find(|_| s.stream_step(0.5, 2.0) == alarm)
                .expect("alarm")
        };
        assert_eq!(steps(&mut s, StreamAlarm::Hold), 50);
        assert_eq!(steps(&mut s, StreamAlarm::Land), 150);
    }

    #[test]
    fn the_reaction_holds_for_its_time_and_detection_rearms_after_it() {
        let p = Params::full();
        let mut s = Supervisor {
            state: FlightState::Flying,
            ..Supervisor::default()
        };
        assert!(s.detection_armed());
        s.transition(Trigger::CollisionDetected);
        s.begin_reaction(Vec3::X, &p);
        assert_eq!(s.collision_offset_m, Vec3::X * p.collision_offset_m);
        let steps = (1..10_000).find(|_| s.reaction_expired()).expect("ends");
        assert_eq!(
            steps as f32,
            (p.collision_hold_s * POSITION_HZ as f32).round()
        );
        s.transition(Trigger::ReactionDone);
        s.reaction_done(p.collision_rearm_s);
        assert_eq!(s.collision_offset_m, Vec3::ZERO);
        assert!(!s.detection_armed());
    }

    #[test]
    fn the_blind_descent_asks_for_less_than_hover_thrust_when_not_sinking() {
        let p = Params::full();
        let mut s = Supervisor::default();
        let hover = p.mass_kg * GRAVITY_M_S2;
        let t = s.failsafe_thrust_n(GRAVITY_M_S2, p.mass_kg, 0.0, &p, 0.01);
        assert!(t < hover && t > 0.0, "{t} vs {hover}");
        // Bad input gives a bounded thrust, no panic.
        let t = s.failsafe_thrust_n(f32::NAN, f32::NAN, f32::INFINITY, &p, 0.01);
        assert!((0.0..=p.pos_f_limit_z_n).contains(&t));
    }

    #[test]
    fn low_battery_is_reported_once_after_a_second() {
        let p = Params::full();
        let mut s = Supervisor::default();
        let low = p.battery_low_v - 0.2;
        let first = (1..1000)
            .find(|_| s.check_battery(0.0, low, &p))
            .expect("once");
        assert_eq!(first as u32, POSITION_HZ + 1);
        assert!(!(0..500).any(|_| s.check_battery(0.0, low, &p)));
        assert!(!Supervisor::default().check_battery(f32::NAN, 4.2, &p));
    }
}
