//! The bounded downlink queue: replies, console text and log data waiting for the radio.
//!
//! When full, the oldest *log data* packet is dropped to make room (a newer sample replaces an
//! older one). When the queue holds only replies and console text, a new log data packet is
//! dropped, and a new reply is dropped too — but every drop is counted
//! ([`DownlinkQueue::dropped_replies`], [`DownlinkQueue::dropped_log_data`]), never silent.

use swarmdeck_protocol::RawPacket;

/// How many packets wait at most.
pub const DOWNLINK_CAPACITY: usize = 32;

/// What a queued packet is, for the drop policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    /// An answer to a request, or console text: never dropped for log data.
    Reply,
    /// A log block's data: the oldest goes first when the queue is full.
    LogData,
}

/// A fixed-size FIFO of downlink packets.
#[derive(Clone, Debug)]
pub(crate) struct DownlinkQueue {
    slots: [Option<(RawPacket, Kind)>; DOWNLINK_CAPACITY],
    head: usize,
    len: usize,
    dropped_replies: u32,
    dropped_log_data: u32,
}

impl DownlinkQueue {
    pub(crate) fn new() -> Self {
        Self {
            slots: [None; DOWNLINK_CAPACITY],
            head: 0,
            len: 0,
            dropped_replies: 0,
            dropped_log_data: 0,
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }

    pub(crate) fn dropped_replies(&self) -> u32 {
        self.dropped_replies
    }

    pub(crate) fn dropped_log_data(&self) -> u32 {
        self.dropped_log_data
    }

    fn slot(&self, i: usize) -> Option<&(RawPacket, Kind)> {
        self.slots
            .get((self.head + i) % DOWNLINK_CAPACITY)
            .and_then(Option::as_ref)
    }

    /// Removes the `i`-th queued packet (0 = oldest), keeping the order of the others.
    fn remove(&mut self, i: usize) {
        if i >= self.len {
            return;
        }
        for k in i..self.len - 1 {
            let next = self.slot(k + 1).copied();
            if let Some(s) = self.slots.get_mut((self.head + k) % DOWNLINK_CAPACITY) {
                *s = next;
            }
        }
        if let Some(s) = self
            .slots
            .get_mut((self.head + self.len - 1) % DOWNLINK_CAPACITY)
        {
            *s = None;
        }
        self.len -= 1;
    }

    /// Queues a packet, applying the drop policy when full.
    pub(crate) fn push(&mut self, packet: RawPacket, kind: Kind) {
        if self.len == DOWNLINK_CAPACITY {
            let oldest_log =
                (0..self.len).find(|&i| matches!(self.slot(i), Some((_, Kind::LogData))));
            match oldest_log {
                Some(i) => {
                    self.remove(i);
                    self.dropped_log_data = self.dropped_log_data.saturating_add(1);
                }
                None => {
                    match kind {
                        Kind::Reply => {
                            self.dropped_replies = self.dropped_replies.saturating_add(1);
                        }
                        Kind::LogData => {
                            self.dropped_log_data = self.dropped_log_data.saturating_add(1);
                        }
                    }
                    return;
                }
            }
        }
        if let Some(s) = self
            .slots
            .get_mut((self.head + self.len) % DOWNLINK_CAPACITY)
        {
            *s = Some((packet, kind));
            self.len += 1;
        }
    }

    /// Takes the oldest packet.
    pub(crate) fn pop(&mut self) -> Option<RawPacket> {
        if self.len == 0 {
            return None;
        }
        let p = self.slots.get_mut(self.head).and_then(Option::take);
        self.head = (self.head + 1) % DOWNLINK_CAPACITY;
        self.len -= 1;
        p.map(|(p, _)| p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pkt(b: u8) -> RawPacket {
        RawPacket::new(0x5E, &[b]).unwrap_or_else(|_| unreachable!())
    }

    #[test]
    fn full_queue_drops_the_oldest_log_data_first_and_counts_reply_drops() {
        let mut q = DownlinkQueue::new();
        q.push(pkt(0), Kind::LogData);
        for i in 1..DOWNLINK_CAPACITY as u8 {
            q.push(pkt(i), Kind::Reply);
        }
        assert_eq!(q.len(), DOWNLINK_CAPACITY);
        // A reply pushes out the only log data packet.
        q.push(pkt(100), Kind::Reply);
        assert_eq!(q.dropped_log_data(), 1);
        assert_eq!(q.pop(), Some(pkt(1)));
        q.push(pkt(101), Kind::Reply);
        // Now full of replies: the next reply is dropped and counted.
        q.push(pkt(102), Kind::Reply);
        assert_eq!(q.dropped_replies(), 1);
        let mut last = None;
        while let Some(p) = q.pop() {
            last = Some(p);
        }
        assert_eq!(last, Some(pkt(101)));
    }

    #[test]
    fn fifo_order_is_kept_across_wraps() {
        let mut q = DownlinkQueue::new();
        for round in 0..3u8 {
            for i in 0..20u8 {
                q.push(pkt(round * 20 + i), Kind::LogData);
            }
            for i in 0..20u8 {
                assert_eq!(q.pop(), Some(pkt(round * 20 + i)));
            }
        }
        assert_eq!(q.pop(), None);
    }
}
