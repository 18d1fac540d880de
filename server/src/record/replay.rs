//! [`Replayer`]: what to send to the console while replaying, from wall time passed in.

use swarmdeck_protocol::console::{Event, ReplayStatus, TelemetryFrame};

use super::{RecordError, Recording};

/// Something to send to the console.
#[derive(Debug, Clone, PartialEq)]
pub enum ReplayItem {
    /// The swarm's state at this point of the recording.
    Telemetry(TelemetryFrame),
    /// An event the replay passed.
    Event(Event),
}

impl ReplayItem {
    /// The item's flight time [s].
    pub fn t_s(&self) -> f64 {
        match self {
            Self::Telemetry(f) => f.t_s,
            Self::Event(e) => e.t_s,
        }
    }
}

/// Replay logic, without a clock: the caller passes the wall time that went by to
/// [`advance`](Self::advance) and sends what it returns.
///
/// Positions are seconds from the recording's first item (see [`Recording::span_s`]), in
/// `[0, duration_s]`. A new replayer is paused at 0; its first `advance` sends the frame and
/// events at 0. Playing to the end pauses there; [`play`](Self::play) at the end starts over.
///
/// Each `advance` returns, in time order, every event passed since the last call and at most
/// one telemetry frame, the newest one passed: a slow caller gets fewer frames, not a flood.
/// After a [`seek`](Self::seek) (back or forward) the next `advance` sends the frame at the new
/// position (the last one at or before it) even while paused; events between the old and the
/// new position are skipped, and after seeking back, events after the new position are sent
/// again as the replay passes them.
#[derive(Debug, Clone)]
pub struct Replayer {
    recording: Recording,
    /// Flight time of position 0 [s].
    start_s: f64,
    duration_s: f64,
    position_s: f64,
    paused: bool,
    /// Frames with `t ≤ position` already accounted for (sent or passed over).
    frames_done: usize,
    /// Events with `t ≤ position` already sent (or skipped by a seek).
    events_done: usize,
    /// Send the frame at the position on the next `advance`, even if no new frame was passed.
    resend: bool,
}

impl Replayer {
    /// A replayer of `recording`, paused at 0.
    pub fn new(recording: Recording) -> Self {
        let (start_s, end_s) = recording.span_s().unwrap_or((0.0, 0.0));
        Self {
            recording,
            start_s,
            duration_s: end_s - start_s,
            position_s: 0.0,
            paused: true,
            frames_done: 0,
            events_done: 0,
            resend: true,
        }
    }

    /// The recording.
    pub fn recording(&self) -> &Recording {
        &self.recording
    }

    /// Where the replay is [s from the start].
    pub fn position_s(&self) -> f64 {
        self.position_s
    }

    /// The recording's length [s].
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// `true` while paused.
    pub fn is_paused(&self) -> bool {
        self.paused
    }

    /// Plays from the current position; at the end, from the start.
    pub fn play(&mut self) {
        if self.position_s >= self.duration_s && self.duration_s > 0.0 {
            self.jump(0.0);
        }
        self.paused = false;
    }

    /// Pauses.
    pub fn pause(&mut self) {
        self.paused = true;
    }

    /// Jumps to `position_s` [s from the start], clamped to `[0, duration_s]`; the next
    /// [`advance`](Self::advance) sends the frame there. Error for NaN. Playing or paused stays
    /// as it was.
    pub fn seek(&mut self, position_s: f64) -> Result<(), RecordError> {
        if position_s.is_nan() {
            return Err(RecordError::InvalidSeek { position_s });
        }
        self.jump(position_s.clamp(0.0, self.duration_s));
        Ok(())
    }

    fn jump(&mut self, position_s: f64) {
        self.position_s = position_s;
        let t = self.start_s + position_s;
        self.frames_done = self.recording.telemetry.partition_point(|f| f.t_s <= t);
        self.events_done = self.recording.events.partition_point(|e| e.t_s <= t);
        self.resend = true;
    }

    /// Moves the replay on by `wall_dt_s` of wall time [s] (when playing; a negative or NaN
    /// step counts as 0) and returns what to send for that stretch, in time order.
    pub fn advance(&mut self, wall_dt_s: f64) -> Vec<ReplayItem> {
        if !self.paused && wall_dt_s > 0.0 {
            self.position_s = (self.position_s + wall_dt_s).min(self.duration_s);
            if self.position_s >= self.duration_s {
                self.paused = true;
            }
        }
        let t = self.start_s + self.position_s;
        let mut out = Vec::new();
        let events_to = self.recording.events.partition_point(|e| e.t_s <= t);
        if events_to > self.events_done {
            out.extend(
                self.recording.events[self.events_done..events_to]
                    .iter()
                    .cloned()
                    .map(ReplayItem::Event),
            );
        }
        self.events_done = self.events_done.max(events_to);
        let frames_to = self.recording.telemetry.partition_point(|f| f.t_s <= t);
        if (frames_to > self.frames_done || self.resend) && frames_to > 0 {
            let frame = self.recording.telemetry[frames_to - 1].clone();
            // In time order among the events.
            let at = out.partition_point(|item| item.t_s() <= frame.t_s);
            out.insert(at, ReplayItem::Telemetry(frame));
        }
        self.frames_done = self.frames_done.max(frames_to);
        self.resend = false;
        out
    }

    /// The replay state, as the console shows it.
    pub fn status(&self) -> ReplayStatus {
        ReplayStatus {
            file: self.recording.file_name(),
            duration_s: self.duration_s,
            position_s: self.position_s,
            paused: self.paused,
        }
    }
}
