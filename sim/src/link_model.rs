//! Packet links in steps: a lossy, fixed-latency link ([`LinkModel`]) and a fixed-capacity
//! FIFO of items due at given steps ([`DelayLine`]).
//!
//! Used for the mocap poses (mocap latency and jitter, then the radio's broadcast loss and
//! latency); reusable for any other packet stream of the world or the scenarios (commands).
//! Everything is in physics steps and draws from the caller's RNG, so results stay seeded.

use crate::config::LinkConfig;
use rand_core::RngCore;

/// A one-way link that loses each packet independently with a fixed chance and delays the
/// rest by a fixed latency.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkModel {
    /// A packet is lost when a uniform `u32` draw is below this (`0`: never; `u64` so that a
    /// loss of 1 loses every packet).
    loss_threshold: u64,
    /// Latency [physics steps], fractional.
    latency_steps: f32,
}

impl LinkModel {
    /// The link of `config` in a world stepped at `steps_per_s` [Hz]. Out-of-range values are
    /// clamped (loss to `0..=1`, latency to `≥ 0`; NaN reads as 0).
    pub fn new(config: &LinkConfig, steps_per_s: f32) -> Self {
        let loss = if config.loss.is_finite() {
            config.loss.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let latency = if config.latency_s.is_finite() {
            config.latency_s.max(0.0)
        } else {
            0.0
        };
        Self {
            loss_threshold: (f64::from(loss) * 4_294_967_296.0).round() as u64,
            latency_steps: latency * steps_per_s,
        }
    }

    /// A perfect link: nothing lost, no latency.
    pub fn ideal() -> Self {
        Self {
            loss_threshold: 0,
            latency_steps: 0.0,
        }
    }

    /// Whether the link can lose packets (if not, [`Self::lost`] never draws).
    pub fn lossy(&self) -> bool {
        self.loss_threshold > 0
    }

    /// Latency [physics steps], fractional.
    pub fn latency_steps(&self) -> f32 {
        self.latency_steps
    }

    /// Draws whether one packet is lost (one `u32` from `rng`, none on a lossless link).
    #[inline]
    pub fn lost<R: RngCore>(&self, rng: &mut R) -> bool {
        self.lossy() && u64::from(rng.next_u32()) < self.loss_threshold
    }

    /// The step at which a packet sent at `sent_step` arrives (the first step at or after
    /// `sent_step + latency`), or `None` when it is lost.
    #[inline]
    pub fn arrival_step<R: RngCore>(&self, rng: &mut R, sent_step: u64) -> Option<u64> {
        if self.lost(rng) {
            None
        } else {
            Some(sent_step + ceil_steps(self.latency_steps))
        }
    }
}

/// `⌈x⌉` in whole steps for a latency `x ≥ 0` [steps] (a hair of rounding below an integer
/// counts as that integer, so 8 ms at 1 kHz is 8 steps, not 9).
#[inline]
pub fn ceil_steps(x: f32) -> u64 {
    let c = (x - 1e-4).ceil();
    if c > 0.0 { c as u64 } else { 0 }
}

/// A FIFO of up to `N` items, each due at a step; items never overtake each other: an item
/// pushed with an earlier due step than the one before it becomes due with that one.
#[derive(Clone, Debug)]
pub struct DelayLine<T: Copy, const N: usize> {
    slots: [(u64, T); N],
    head: usize,
    len: usize,
    /// Due step of the latest item pushed (kept after it is popped).
    last_due: u64,
}

impl<T: Copy, const N: usize> DelayLine<T, N> {
    /// An empty line; `fill` only initialises the storage.
    pub fn new(fill: T) -> Self {
        Self {
            slots: [(0, fill); N],
            head: 0,
            len: 0,
            last_due: 0,
        }
    }

    /// Items waiting.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Nothing waiting.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends `item`, due at `due_step` or at the previous item's due step if that is later.
    /// Returns the due step in force. When full the oldest item is dropped to make room (a
    /// capacity sized for the longest latency never is).
    pub fn push(&mut self, due_step: u64, item: T) -> u64 {
        if N == 0 {
            return due_step;
        }
        let due = due_step.max(self.last_due);
        if self.len == N {
            self.head = (self.head + 1) % N;
            self.len -= 1;
        }
        let tail = (self.head + self.len) % N;
        if let Some(slot) = self.slots.get_mut(tail) {
            *slot = (due, item);
        }
        self.len += 1;
        self.last_due = due;
        due
    }

    /// The oldest item if it is due at or before `step`, removed.
    #[inline]
    pub fn pop_due(&mut self, step: u64) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        let &(due, item) = self.slots.get(self.head)?;
        if due > step {
            return None;
        }
        self.head = (self.head + 1) % N;
        self.len -= 1;
        Some(item)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::SeedableRng;

    #[test]
    fn the_loss_fraction_and_the_latency_are_the_configured_ones() {
        let link = LinkModel::new(
            &LinkConfig {
                loss: 0.1,
                latency_s: 0.0025,
            },
            1000.0,
        );
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let n = 100_000;
        let mut lost = 0;
        for s in 0..n {
            match link.arrival_step(&mut rng, s) {
                Some(a) => assert_eq!(a, s + 3),
                None => lost += 1,
            }
        }
        let frac = f64::from(lost) / n as f64;
        assert!((frac - 0.1).abs() < 0.005, "lost {frac}");
        let never = LinkModel::new(&LinkConfig::ideal(), 1000.0);
        assert!(!never.lossy());
        assert_eq!(never.arrival_step(&mut rng, 7), Some(7));
        let always = LinkModel::new(
            &LinkConfig {
                loss: 1.0,
                latency_s: 0.0,
            },
            1000.0,
        );
        assert!((0..1000).all(|s| always.arrival_step(&mut rng, s).is_none()));
        let nan = LinkModel::new(
            &LinkConfig {
                loss: f32::NAN,
                latency_s: f32::NAN,
            },
            1000.0,
        );
        assert_eq!(nan, LinkModel::ideal());
    }

    #[test]
    fn exact_latencies_round_to_their_own_step() {
        assert_eq!(ceil_steps(0.0), 0);
        assert_eq!(ceil_steps(8.0), 8);
        assert_eq!(ceil_steps(0.008 * 1000.0), 8);
        assert_eq!(ceil_steps(8.2), 9);
        assert_eq!(ceil_steps(-1.0), 0);
    }

    #[test]
    fn the_delay_line_is_fifo_and_never_lets_an_item_overtake() {
        let mut d: DelayLine<u32, 4> = DelayLine::new(0);
        assert_eq!(d.push(10, 1), 10);
        // Due earlier than its predecessor: held back to 10.
        assert_eq!(d.push(8, 2), 10);
        assert_eq!(d.push(12, 3), 12);
        assert_eq!(d.pop_due(9), None);
        assert_eq!(d.pop_due(10), Some(1));
        assert_eq!(d.pop_due(10), Some(2));
        assert_eq!(d.pop_due(11), None);
        assert_eq!(d.len(), 1);
        assert_eq!(d.pop_due(20), Some(3));
        assert!(d.is_empty());
        // Later pushes still respect the last due step.
        assert_eq!(d.push(5, 4), 12);
        // Full: the oldest goes.
        for i in 5..9 {
            d.push(30, i);
        }
        assert_eq!(d.len(), 4);
        assert_eq!(d.pop_due(30), Some(5));
    }
}
