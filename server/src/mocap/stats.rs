//! Stream health: frame counts, rate and dropouts, with the clock passed in (pure, testable).

use std::collections::{HashSet, VecDeque};
use std::time::{Duration, Instant};

/// The window the rate is measured over.
pub const RATE_WINDOW: Duration = Duration::from_secs(1);
/// A silence longer than this many expected frame intervals is a stall (one dropout).
pub const STALL_INTERVALS: f64 = 3.0;
/// How many recent frame intervals the expected interval is the median of.
const INTERVAL_HISTORY: usize = 16;
/// Intervals needed before stalls are detected (too few give a noisy estimate).
const MIN_INTERVALS: usize = 3;
/// At most this many distinct unknown names are remembered and counted (bounded memory when a
/// source sends garbage names).
pub const MAX_UNKNOWN_NAMES: usize = 4096;
/// At most this many arrival times are kept for the rate.
const MAX_ARRIVALS: usize = 100_000;

/// A snapshot of a source's health.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MocapStats {
    /// Frames received and parsed.
    pub frames: u64,
    /// Frame rate [Hz] over the last second ([`RATE_WINDOW`]): (frames − 1) / their time span;
    /// 0 with fewer than two frames in the window.
    pub rate_hz: f64,
    /// Dropouts: `frame_gaps + stalls`.
    pub dropouts: u64,
    /// Jumps forward in the source's frame number (one per jump, however many were skipped).
    pub frame_gaps: u64,
    /// Frame numbers skipped by those jumps.
    pub missed_frames: u64,
    /// Silences longer than [`STALL_INTERVALS`] expected frame intervals that are not a frame
    /// gap (counted once per silence, while it lasts or when it ends).
    pub stalls: u64,
    /// Datagrams or lines that did not parse (dropped).
    pub malformed: u64,
    /// Distinct body names that the body map gives no drone id (up to [`MAX_UNKNOWN_NAMES`]).
    pub unknown_bodies: u64,
    /// Time since the newest frame arrived [s]; `None` before the first.
    pub last_frame_age_s: Option<f64>,
    /// Socket errors (receive or send) so far.
    pub socket_errors: u64,
    /// The latest socket or protocol error, if any.
    pub last_error: Option<String>,
}

/// Accumulates [`MocapStats`]; every method takes the time it is called at.
#[derive(Debug, Default)]
pub struct StatsTracker {
    stats: MocapStats,
    last_seq: Option<u64>,
    last_arrival: Option<Instant>,
    arrivals: VecDeque<Instant>,
    intervals_s: VecDeque<f64>,
    stall_counted: bool,
    unknown: HashSet<String>,
}

impl StatsTracker {
    /// A tracker with nothing received.
    pub fn new() -> Self {
        Self::default()
    }

    /// The expected frame interval [s]: the median of the recent intervals between consecutive
    /// frame numbers; `None` until there are a few.
    pub fn expected_interval_s(&self) -> Option<f64> {
        if self.intervals_s.len() < MIN_INTERVALS {
            return None;
        }
        let mut sorted: Vec<f64> = self.intervals_s.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        Some(sorted[sorted.len() / 2])
    }

    fn stall_threshold_s(&self) -> Option<f64> {
        self.expected_interval_s().map(|i| i * STALL_INTERVALS)
    }

    /// A frame with the source's frame number `seq` arrived at `at`.
    ///
    /// A frame number lower than or equal to the previous one (a server restart, a replay
    /// loop) is no dropout; counting restarts from it.
    pub fn on_frame(&mut self, seq: u64, at: Instant) {
        self.stats.frames += 1;
        let dt_s = self
            .last_arrival
            .map(|last| at.saturating_duration_since(last).as_secs_f64());
        let already_counted = self.stall_counted;
        match self.last_seq {
            Some(last) if seq > last.saturating_add(1) => {
                self.stats.missed_frames += seq - last - 1;
                if !already_counted {
                    self.stats.frame_gaps += 1;
                }
            }
            Some(last) if seq == last + 1 => {
                if let (Some(dt), Some(limit)) = (dt_s, self.stall_threshold_s())
                    && dt > limit
                    && !already_counted
                {
                    self.stats.stalls += 1;
                }
                if let Some(dt) = dt_s {
                    if self.intervals_s.len() == INTERVAL_HISTORY {
                        self.intervals_s.pop_front();
                    }
                    self.intervals_s.push_back(dt);
                }
            }
            _ => {}
        }
        self.stall_counted = false;
        self.last_seq = Some(seq);
        self.last_arrival = Some(at);
        if self.arrivals.len() == MAX_ARRIVALS {
            self.arrivals.pop_front();
        }
        self.arrivals.push_back(at);
        self.trim(at);
    }

    fn trim(&mut self, now: Instant) {
        while let Some(&first) = self.arrivals.front() {
            if now.saturating_duration_since(first) > RATE_WINDOW {
                self.arrivals.pop_front();
            } else {
                break;
            }
        }
    }

    /// Counts an ongoing silence as a stall (once) if it is already too long at `now`.
    pub fn poll(&mut self, now: Instant) {
        if self.stall_counted {
            return;
        }
        if let (Some(last), Some(limit)) = (self.last_arrival, self.stall_threshold_s())
            && now.saturating_duration_since(last).as_secs_f64() > limit
        {
            self.stats.stalls += 1;
            self.stall_counted = true;
        }
    }

    /// A datagram or line did not parse.
    pub fn on_malformed(&mut self) {
        self.stats.malformed += 1;
    }

    /// A body name that maps to no drone.
    pub fn on_unknown_name(&mut self, name: &str) {
        if self.unknown.len() < MAX_UNKNOWN_NAMES && !self.unknown.contains(name) {
            self.unknown.insert(name.to_string());
            self.stats.unknown_bodies += 1;
        }
    }

    /// A socket error.
    pub fn on_socket_error(&mut self, message: String) {
        self.stats.socket_errors += 1;
        self.stats.last_error = Some(message);
    }

    /// A protocol-level error that stops the source from working (not a socket error).
    pub fn set_error(&mut self, message: String) {
        self.stats.last_error = Some(message);
    }

    /// The names counted in `unknown_bodies`.
    pub fn unknown_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.unknown.iter().cloned().collect();
        names.sort();
        names
    }

    /// The stats at `now` (counting an ongoing stall first).
    pub fn snapshot(&mut self, now: Instant) -> MocapStats {
        self.poll(now);
        self.trim(now);
        let mut stats = self.stats.clone();
        stats.dropouts = stats.frame_gaps + stats.stalls;
        stats.last_frame_age_s = self
            .last_arrival
            .map(|t| now.saturating_duration_since(t).as_secs_f64());
        stats.rate_hz = match (self.arrivals.front(), self.arrivals.back()) {
            (Some(&first), Some(&last)) if self.arrivals.len() >= 2 && last > first => {
                (self.arrivals.len() - 1) as f64 / (last - first).as_secs_f64()
            }
            _ => 0.0,
        };
        stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Duration = Duration::from_millis(1);

    fn steady(tracker: &mut StatsTracker, t0: Instant, seqs: impl IntoIterator<Item = u64>) {
        for (i, seq) in seqs.into_iter().enumerate() {
            tracker.on_frame(seq, t0 + 10 * MS * i as u32);
        }
    }

    #[test]
    fn steady_stream_has_rate_and_no_dropouts() {
        let t0 = Instant::now();
        let mut t = StatsTracker::new();
        steady(&mut t, t0, 1..=51);
        let s = t.snapshot(t0 + 500 * MS);
        assert_eq!(s.frames, 51);
        assert!((s.rate_hz - 100.0).abs() < 1e-6, "{}", s.rate_hz);
        assert_eq!(s.dropouts, 0);
        assert_eq!(s.last_frame_age_s, Some(0.0));
    }

    #[test]
    fn skipped_frame_number_is_one_dropout() {
        let t0 = Instant::now();
        let mut t = StatsTracker::new();
        steady(&mut t, t0, [1, 2, 3, 4, 6, 7, 10, 11]);
        let s = t.snapshot(t0 + 70 * MS);
        assert_eq!(s.frame_gaps, 2);
        assert_eq!(s.missed_frames, 3);
        assert_eq!(s.stalls, 0);
        assert_eq!(s.dropouts, 2);
    }

    #[test]
    fn silence_is_one_stall_while_it_lasts_and_after() {
        let t0 = Instant::now();
        let mut t = StatsTracker::new();
        steady(&mut t, t0, 1..=10); // last at 90 ms
        assert_eq!(
            t.snapshot(t0 + 115 * MS).stalls,
            0,
            "2.5 intervals is no stall"
        );
        assert_eq!(t.snapshot(t0 + 125 * MS).stalls, 1);
        assert_eq!(t.snapshot(t0 + 300 * MS).stalls, 1, "counted once");
        t.on_frame(11, t0 + 310 * MS);
        let s = t.snapshot(t0 + 310 * MS);
        assert_eq!((s.stalls, s.dropouts), (1, 1), "not again when it ends");
        // A silence seen only when it ends is counted then.
        t.on_frame(12, t0 + 320 * MS);
        t.on_frame(13, t0 + 400 * MS);
        assert_eq!(t.snapshot(t0 + 400 * MS).stalls, 2);
    }

    #[test]
    fn silence_ending_in_a_gap_counts_once() {
        let t0 = Instant::now();
        let mut t = StatsTracker::new();
        steady(&mut t, t0, 1..=10);
        t.on_frame(20, t0 + 200 * MS);
        let s = t.snapshot(t0 + 200 * MS);
        assert_eq!((s.frame_gaps, s.stalls, s.dropouts), (1, 0, 1));
    }

    #[test]
    fn restart_is_not_a_dropout_and_rate_decays() {
        let t0 = Instant::now();
        let mut t = StatsTracker::new();
        steady(&mut t, t0, [100, 101, 102, 1, 2]);
        let s = t.snapshot(t0 + 40 * MS);
        assert_eq!(s.frame_gaps, 0);
        assert_eq!(t.snapshot(t0 + 5000 * MS).rate_hz, 0.0);
    }

    #[test]
    fn unknown_names_are_counted_once_each() {
        let mut t = StatsTracker::new();
        t.on_unknown_name("wand");
        t.on_unknown_name("wand");
        t.on_unknown_name("table");
        assert_eq!(t.snapshot(Instant::now()).unknown_bodies, 2);
        assert_eq!(t.unknown_names(), ["table", "wand"]);
    }
}
