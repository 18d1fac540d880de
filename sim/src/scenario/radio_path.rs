//! The scenarios' uplink: a delay line with loss and retries, as a Crazyradio's acked unicast
//! packets see it.
//!
//! Each packet is tried up to `1 + RETRIES` times, [`RETRY_DELAY_S`] apart; each try is lost
//! with probability `loss` (one draw per try from the path's own seeded RNG, in send order, so
//! the same seed gives the same deliveries). The first try that gets through arrives
//! `latency_s` after it was sent; a packet lost on every try is dropped. Packets to one drone
//! arrive in the order they were sent (the radio does not send the next one before the current
//! one is acknowledged or given up), so a retried packet is never overtaken.

use rand_core::{RngCore, SeedableRng};
use std::collections::VecDeque;

/// Retransmissions after the first try: about what the server gives a command (a few sends,
/// each with the radio's own automatic retries).
pub const RETRIES: u32 = 10;
/// Wait between tries (the nRF24's auto-retransmit delay) [s].
pub const RETRY_DELAY_S: f64 = 0.0005;

/// A packet on its way.
#[derive(Clone, Debug, PartialEq)]
struct InFlight {
    arrive_s: f64,
    drone: usize,
    bytes: Vec<u8>,
}

/// The delay line.
#[derive(Clone, Debug)]
pub struct RadioPath {
    latency_s: f64,
    loss: f64,
    rng: rand_xoshiro::Xoshiro256PlusPlus,
    queue: VecDeque<InFlight>,
    /// Packets sent.
    pub sent: u64,
    /// Packets lost on every try.
    pub dropped: u64,
    /// Retransmissions made.
    pub retries: u64,
}

impl RadioPath {
    /// A path with one-way `latency_s` [s] and per-try loss `loss` (clamped to 0..=1; not
    /// finite → 0), seeded with `seed`.
    pub fn new(latency_s: f64, loss: f64, seed: u64) -> Self {
        let clean = |v: f64, hi: f64| if v.is_finite() { v.clamp(0.0, hi) } else { 0.0 };
        Self {
            latency_s: clean(latency_s, 1.0),
            loss: clean(loss, 1.0),
            rng: rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5ad1_0c0d),
            queue: VecDeque::new(),
            sent: 0,
            dropped: 0,
            retries: 0,
        }
    }

    fn lost(&mut self) -> bool {
        if self.loss <= 0.0 {
            return false;
        }
        let u = (self.rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        u < self.loss
    }

    /// Sends `bytes` to `drone` at `now_s` [s]. Returns whether it will arrive.
    pub fn send(&mut self, now_s: f64, drone: usize, bytes: Vec<u8>) -> bool {
        self.sent += 1;
        for attempt in 0..=RETRIES {
            if !self.lost() {
                self.retries += u64::from(attempt);
                let own = now_s + f64::from(attempt) * RETRY_DELAY_S + self.latency_s;
                // Not before the packet sent ahead of it to the same drone.
                let behind = self
                    .queue
                    .iter()
                    .filter(|p| p.drone == drone)
                    .map(|p| p.arrive_s)
                    .fold(f64::NEG_INFINITY, f64::max);
                let arrive_s = own.max(behind);
                // Keep the queue ordered by arrival (FIFO among equal times).
                let at = self.queue.partition_point(|p| p.arrive_s <= arrive_s);
                self.queue.insert(
                    at,
                    InFlight {
                        arrive_s,
                        drone,
                        bytes,
                    },
                );
                return true;
            }
        }
        self.retries += u64::from(RETRIES);
        self.dropped += 1;
        false
    }

    /// Arrival time of the next packet [s], if any.
    pub fn next_arrival_s(&self) -> Option<f64> {
        self.queue.front().map(|p| p.arrive_s)
    }

    /// The next packet due by `now_s` [s]: `(drone, bytes)`.
    pub fn pop_due(&mut self, now_s: f64) -> Option<(usize, Vec<u8>)> {
        if self.queue.front()?.arrive_s <= now_s {
            self.queue.pop_front().map(|p| (p.drone, p.bytes))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lossless_packets_arrive_after_the_latency_in_order() {
        let mut r = RadioPath::new(0.004, 0.0, 1);
        assert!(r.send(1.0, 0, vec![1]));
        assert!(r.send(1.001, 1, vec![2]));
        assert_eq!(r.pop_due(1.0039), None);
        assert_eq!(r.pop_due(1.004), Some((0, vec![1])));
        assert_eq!(r.pop_due(1.0045), None);
        assert_eq!(r.pop_due(1.006), Some((1, vec![2])));
        assert_eq!(r.next_arrival_s(), None);
        assert_eq!((r.sent, r.dropped, r.retries), (2, 0, 0));
    }

    #[test]
    fn total_loss_drops_everything_and_partial_loss_retries() {
        let mut dead = RadioPath::new(0.0, 1.0, 1);
        assert!(!dead.send(0.0, 0, vec![1]));
        assert_eq!(dead.pop_due(1.0), None);
        assert_eq!(dead.dropped, 1);
        let mut lossy = RadioPath::new(0.0, 0.5, 7);
        let arrived = (0..1000).filter(|_| lossy.send(0.0, 0, vec![0])).count();
        // 0.5^11 ≈ 0.05 % dropped; about one retry per packet.
        assert!(arrived >= 995, "{arrived}");
        assert!(
            lossy.retries > 700 && lossy.retries < 1300,
            "{}",
            lossy.retries
        );
        // A retried packet arrives later than the latency alone.
        let mut late = RadioPath::new(0.0, 0.5, 7);
        let mut latest = 0.0f64;
        for _ in 0..100 {
            late.send(0.0, 0, vec![0]);
        }
        while let Some(t) = late.next_arrival_s() {
            latest = latest.max(t);
            late.pop_due(t);
        }
        assert!(latest >= RETRY_DELAY_S);
    }

    #[test]
    fn a_retried_packet_is_not_overtaken_by_the_next_one_to_the_same_drone() {
        // Loss 0.5: some first tries are lost; whatever the draws, each drone's packets come
        // out in send order, and other drones' packets are not held back by them.
        let mut path = RadioPath::new(0.002, 0.5, 7);
        for k in 0..200u8 {
            path.send(f64::from(k) * 1e-4, usize::from(k % 2), vec![k]);
        }
        assert!(path.retries > 0, "the test needs retries");
        let mut last = [None::<u8>; 2];
        while let Some((drone, bytes)) = path.pop_due(1.0) {
            if let Some(prev) = last[drone] {
                assert!(bytes[0] > prev, "drone {drone}: {} after {prev}", bytes[0]);
            }
            last[drone] = Some(bytes[0]);
        }
        assert!(last[0].is_some() && last[1].is_some());
    }

    #[test]
    fn the_same_seed_gives_the_same_deliveries() {
        let run = |seed| {
            let mut r = RadioPath::new(0.001, 0.7, seed);
            (0..200)
                .map(|_| r.send(0.0, 0, vec![0]))
                .collect::<Vec<_>>()
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    #[test]
    fn odd_parameters_are_clamped() {
        let mut r = RadioPath::new(f64::NAN, 2.0, 0);
        assert!(!r.send(0.0, 0, vec![0]));
        let mut r = RadioPath::new(-1.0, f64::INFINITY, 0);
        assert!(r.send(0.0, 0, vec![0]));
        assert_eq!(r.pop_due(0.0), Some((0, vec![0])));
    }
}
