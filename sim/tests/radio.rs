//! The simulated radio medium: airtime, retries and losses against theory, broadcast, ack
//! payload order, duplicates after lost acks (and safelink removing them), determinism, and
//! typed errors for bad input.

use std::collections::VecDeque;

use swarmdeck_protocol::RawPacket;
use swarmdeck_sim::radio::{
    DataRate, LinkConditions, RadioAddress, RadioConfig, RadioEndpoint, RadioError, RadioEvent,
    SafelinkHost, SimRadio, TicketId, ard_for_ack_us, null_packet,
};

/// A drone without safelink: records every delivery and hands out its queued downlink packets
/// one per ack (gone once handed out, as on a real nRF without safelink).
#[derive(Default)]
struct Plain {
    delivered: Vec<Vec<u8>>,
    downlink: VecDeque<RawPacket>,
    ack_calls: usize,
    /// If set, an ack payload of this packet whenever the queue is empty.
    always: Option<RawPacket>,
}

impl RadioEndpoint for Plain {
    fn deliver(&mut self, bytes: &[u8]) {
        self.delivered.push(bytes.to_vec());
    }

    fn ack_payload(&mut self) -> Option<RawPacket> {
        self.ack_calls += 1;
        self.downlink.pop_front().or(self.always)
    }
}

/// A drone with safelink (the nRF side of the Crazyradio safelink and broadcast address): drops uplink repeats by the up toggle and
/// keeps each downlink packet until the down toggle says the host got it.
struct Safe {
    enabled: bool,
    last_up: u8,
    /// The down bit the head of `downlink` was last sent with.
    head_sent_with: Option<u8>,
    reply_enable: bool,
    accepted: Vec<Vec<u8>>,
    raw_deliveries: usize,
    downlink: VecDeque<RawPacket>,
    /// The down bit of the latest uplink.
    host_down: u8,
}

impl Safe {
    fn new(downlink: VecDeque<RawPacket>) -> Self {
        Self {
            enabled: false,
            last_up: 1,
            head_sent_with: None,
            reply_enable: false,
            accepted: Vec::new(),
            raw_deliveries: 0,
            downlink,
            host_down: 0,
        }
    }
}

impl RadioEndpoint for Safe {
    fn deliver(&mut self, bytes: &[u8]) {
        self.raw_deliveries += 1;
        if bytes == [0xFF, 0x05, 0x01] {
            self.enabled = true;
            self.reply_enable = true;
            self.last_up = 1;
            self.head_sent_with = None;
            return;
        }
        let Some(&h) = bytes.first() else { return };
        if !self.enabled {
            if h & 0xF3 != 0xF3 {
                self.accepted.push(bytes.to_vec());
            }
            return;
        }
        let (up, down) = ((h >> 3) & 1, (h >> 2) & 1);
        // The host flipped its down toggle: it has the packet we last sent.
        if self.head_sent_with.is_some_and(|b| b != down) {
            self.downlink.pop_front();
            self.head_sent_with = None;
        }
        self.host_down = down;
        if up != self.last_up {
            self.last_up = up;
            if h & 0xF3 != 0xF3 {
                self.accepted.push(bytes.to_vec());
            }
        }
    }

    fn ack_payload(&mut self) -> Option<RawPacket> {
        if std::mem::take(&mut self.reply_enable) {
            return Some(SafelinkHost::enable_packet());
        }
        if !self.enabled {
            return self.downlink.pop_front();
        }
        let head = self.downlink.front()?;
        self.head_sent_with = Some(self.host_down);
        Some(head.with_link_bits((1 << 1) | self.host_down))
    }
}

fn addr(i: u64) -> RadioAddress {
    RadioAddress::new(0xE7_E7E7_E700 + i).expect("40-bit address")
}

fn packet(header: u8, fill: u8, len: usize) -> RawPacket {
    RawPacket::new(header, &vec![fill; len]).expect("fits")
}

/// A CRTP packet on port 3 (commander) with a sequence number in its first two bytes.
fn numbered(n: u16, len: usize) -> RawPacket {
    let mut data = vec![0u8; len.max(2)];
    data[..2].copy_from_slice(&n.to_le_bytes());
    RawPacket::new(0x30, &data).expect("fits")
}

fn number_of(bytes: &[u8]) -> u16 {
    u16::from_le_bytes([bytes[1], bytes[2]])
}

fn radio(config: RadioConfig, drones: usize) -> SimRadio {
    let mut r = SimRadio::new(config).expect("valid config");
    for i in 0..drones {
        r.add_drone(addr(i as u64), i).expect("new address");
    }
    r
}

#[test]
fn airtime_numbers_follow_the_esb_frame_at_2_mbit() {
    let rate = DataRate::Mbps2;
    assert_eq!(rate.air_time_us(1), 41); // (73 + 8) bits / 2
    assert_eq!(rate.air_time_us(31), 161); // (73 + 248) / 2, rounded up
    assert_eq!(rate.air_time_us(0), 37);
    assert_eq!(DataRate::Mbps1.air_time_us(32), 329);
    assert_eq!(ard_for_ack_us(rate, 32), 500);
    assert_eq!(ard_for_ack_us(rate, 0), 250);
    assert_eq!(ard_for_ack_us(DataRate::Kbps250, 32), 1500);
    let c = RadioConfig::default();
    assert_eq!(c.ard_us, 500);
    assert_eq!(c.exchange_us(31, 31), 1002);
    assert_eq!(c.exchange_us(1, 0), 758);
    assert_eq!(c.broadcast_us(31), 501);
}

/// Runs `secs` of back-to-back unicasts to one drone, polling every millisecond, and returns
/// (acked packets per second, radio utilisation).
fn saturate(uplink: RawPacket, ack: Option<RawPacket>, secs: u64) -> (f64, f64) {
    let config = RadioConfig {
        queue_capacity: 4096,
        ..RadioConfig::default()
    };
    let mut r = radio(config, 1);
    let mut drones = vec![Plain {
        always: ack,
        ..Plain::default()
    }];
    for _ in 0..(1500 * secs) {
        r.send_unicast(addr(0), uplink).expect("queued");
    }
    let mut acked = 0u64;
    for ms in 1..=(1000 * secs) {
        for e in r.poll(ms * 1000, &mut drones).expect("time moves on") {
            assert!(matches!(e, RadioEvent::Acked { retries: 0, .. }));
            acked += 1;
        }
    }
    let stats = r.radio_stats();
    // The exchange on the air when the time ran out may be counted before its event.
    assert!(stats.exchanges - acked <= 1);
    (acked as f64 / secs as f64, stats.utilisation)
}

#[test]
fn airtime_caps_throughput_at_about_1000_packets_per_second() {
    let full = packet(0x30, 7, 30);
    let (rate, util) = saturate(full, Some(packet(0x52, 1, 30)), 2);
    println!("full-size exchanges: {rate:.0} packets/s, utilisation {util:.3}");
    assert!((990.0..=1000.0).contains(&rate), "{rate}");
    assert!(util > 0.99 && util <= 1.0, "{util}");
    // Null polls with empty acks are shorter: 758 µs each.
    let (rate, _) = saturate(null_packet(), None, 1);
    println!("null polls, empty acks: {rate:.0} packets/s");
    assert!((1300.0..=1320.0).contains(&rate), "{rate}");
}

#[test]
fn retries_and_final_loss_match_theory() {
    let (pu, pd, n) = (0.2, 0.1, 20_000usize);
    let config = RadioConfig {
        queue_capacity: n,
        link: LinkConditions {
            uplink_loss: pu,
            ack_loss: pd,
            in_range: true,
        },
        seed: 7,
        ..RadioConfig::default()
    };
    let arc = config.arc;
    let mut r = radio(config, 1);
    let mut drones = vec![Plain::default()];
    for i in 0..n {
        r.send_unicast(addr(0), numbered(i as u16, 10))
            .expect("queued");
    }
    let events = r.poll(u64::MAX / 2, &mut drones).expect("time moves on");
    assert_eq!(events.len(), n);
    let mut buckets = [0usize; 5]; // retries 0..=3 acked, then lost
    for e in &events {
        match *e {
            RadioEvent::Acked { retries, .. } => buckets[usize::from(retries)] += 1,
            RadioEvent::Lost { retries, .. } => {
                assert_eq!(retries, arc);
                buckets[4] += 1;
            }
            RadioEvent::Broadcast { .. } => unreachable!(),
        }
    }
    // One attempt succeeds with q = (1 − pu)(1 − pd).
    let q: f64 = (1.0 - pu) * (1.0 - pd);
    let expected = [
        q,
        (1.0 - q) * q,
        (1.0 - q).powi(2) * q,
        (1.0 - q).powi(3) * q,
        (1.0 - q).powi(4),
    ];
    for (k, (&got, &p)) in buckets.iter().zip(&expected).enumerate() {
        let f = got as f64 / n as f64;
        let sigma = (p * (1.0 - p) / n as f64).sqrt();
        println!("retries {k}: {f:.4} (theory {p:.4})");
        assert!((f - p).abs() < 4.0 * sigma + 1e-4, "bucket {k}: {f} vs {p}");
    }
    // The drone hears each attempt with probability 1 − pu; every hearing after the first of
    // a packet is a duplicate.
    let stats = r.link_stats(addr(0)).expect("registered");
    let attempts = n as f64 + stats.retries as f64;
    let heard = stats.delivered as f64;
    assert!((heard / attempts - (1.0 - pu)).abs() < 0.01);
    assert_eq!(drones[0].delivered.len() as u64, stats.delivered);
    assert!(stats.duplicates > 0);
    assert_eq!(stats.sent, n as u64);
    assert_eq!(stats.acked + stats.lost, n as u64);
    // cflib's link quality: the mean of (10 − retries)·10 over the last 100, lost = 0.
    let last: f32 = events[n - 100..]
        .iter()
        .map(|e| match *e {
            RadioEvent::Acked { retries, .. } => f32::from(100 - 10 * retries),
            _ => 0.0,
        })
        .sum::<f32>()
        / 100.0;
    assert!((stats.link_quality_pct - last).abs() < 1e-3);
}

#[test]
fn broadcast_reaches_every_drone_in_range_without_acks_and_costs_airtime() {
    let mut r = radio(RadioConfig::default(), 5);
    r.set_link(
        addr(3),
        LinkConditions {
            in_range: false,
            ..LinkConditions::default()
        },
    )
    .expect("registered");
    let mut drones: Vec<Plain> = (0..5).map(|_| Plain::default()).collect();
    let mut tickets = Vec::new();
    for i in 0..10 {
        tickets.push(r.send_broadcast(numbered(i, 20)).expect("queued"));
    }
    let events = r.poll(1_000_000, &mut drones).expect("time moves on");
    assert_eq!(events.len(), 10);
    for (e, t) in events.iter().zip(&tickets) {
        assert!(matches!(e, RadioEvent::Broadcast { ticket, .. } if ticket == t));
        assert_eq!(e.status_byte(), None);
    }
    for (i, d) in drones.iter().enumerate() {
        assert_eq!(d.ack_calls, 0, "no acks for broadcasts");
        if i == 3 {
            assert!(d.delivered.is_empty());
        } else {
            let got: Vec<u16> = d.delivered.iter().map(|b| number_of(b)).collect();
            assert_eq!(got, (0..10).collect::<Vec<_>>());
        }
    }
    let stats = r.radio_stats();
    let each = u64::from(r.config().broadcast_us(21));
    assert_eq!(stats.broadcasts, 10);
    assert_eq!(stats.busy_us, 10 * each);
    assert_eq!(
        stats.on_air_us,
        10 * u64::from(DataRate::Mbps2.air_time_us(21))
    );
    // Each broadcast's latency is its wait in the queue plus its own time.
    if let RadioEvent::Broadcast { latency_us, .. } = events[9] {
        assert_eq!(latency_us, 10 * each);
    }
}

#[test]
fn ack_payloads_come_back_in_order() {
    let mut r = radio(RadioConfig::default(), 1);
    let mut drones = vec![Plain {
        downlink: (0..50).map(|i| numbered(i, 28)).collect(),
        ..Plain::default()
    }];
    let mut got = Vec::new();
    let mut empty = 0;
    for ms in 1..=100 {
        r.poll_drone_if_idle(addr(0)).expect("registered");
        // Only one poll in the queue at a time.
        assert!(r.queued() <= 1);
        for e in r.poll(ms * 1000, &mut drones).expect("time moves on") {
            match e {
                RadioEvent::Acked {
                    payload: Some(p), ..
                } => got.push(number_of(&p.to_vec())),
                RadioEvent::Acked { payload: None, .. } => empty += 1,
                other => panic!("unexpected {other:?}"),
            }
        }
    }
    assert_eq!(got, (0..50).collect::<Vec<_>>());
    assert!(empty > 0);
    // Every uplink was a null packet.
    assert!(drones[0].delivered.iter().all(|b| b == &[0xFF]));
}

#[test]
fn a_lost_ack_delivers_a_duplicate() {
    let config = RadioConfig {
        link: LinkConditions {
            ack_loss: 1.0,
            ..LinkConditions::default()
        },
        ..RadioConfig::default()
    };
    let mut r = radio(config, 1);
    let mut drones = vec![Plain::default()];
    let p = numbered(42, 10);
    let t = r.send_unicast(addr(0), p).expect("queued");
    let events = r.poll(100_000, &mut drones).expect("time moves on");
    assert_eq!(
        events,
        vec![RadioEvent::Lost {
            ticket: t,
            address: addr(0),
            retries: 3
        }]
    );
    assert_eq!(events[0].status_byte(), Some(0x30));
    // The drone heard all four attempts: the same bytes four times.
    assert_eq!(drones[0].delivered, vec![p.to_vec(); 4]);
    let s = r.link_stats(addr(0)).expect("registered");
    assert_eq!((s.delivered, s.duplicates, s.lost), (4, 3, 1));
    assert_eq!(s.link_quality_pct, 0.0);
}

#[test]
fn an_ack_too_long_for_the_ard_is_never_heard() {
    let config = RadioConfig {
        ard_us: 250,
        ..RadioConfig::default()
    };
    let mut r = radio(config, 1);
    let mut drones = vec![Plain {
        always: Some(packet(0x52, 0, 30)),
        ..Plain::default()
    }];
    r.send_unicast(addr(0), null_packet()).expect("queued");
    let events = r.poll(100_000, &mut drones).expect("time moves on");
    assert!(matches!(events[..], [RadioEvent::Lost { retries: 3, .. }]));
    // A short ack fits in 250 µs (130 + 37 + margin).
    drones[0].always = None;
    r.send_unicast(addr(0), null_packet()).expect("queued");
    let events = r.poll(200_000, &mut drones).expect("time moves on");
    assert!(matches!(events[..], [RadioEvent::Acked { retries: 0, .. }]));
}

/// Stop-and-wait safelink host over a lossy link; returns what the drone accepted, what the
/// host received, and the drone's raw delivery count.
fn safelink_run(safelink: bool, seed: u64) -> (Vec<u16>, Vec<u16>, usize, u64) {
    let config = RadioConfig {
        link: LinkConditions {
            uplink_loss: 0.1,
            ack_loss: 0.3,
            in_range: true,
        },
        seed,
        ..RadioConfig::default()
    };
    let mut r = radio(config, 1);
    let mut drones = vec![Safe::new((0..100).map(|i| numbered(i, 20)).collect())];
    let mut host = SafelinkHost::new();
    let mut enabled = !safelink;
    let mut next = 0u16;
    let mut outstanding: Option<(TicketId, RawPacket)> = None;
    let mut received = Vec::new();
    for ms in 1..=3000u64 {
        if outstanding.is_none() {
            let p = if !enabled {
                SafelinkHost::enable_packet()
            } else if next < 200 {
                numbered(next, 12)
            } else {
                null_packet()
            };
            let framed = if enabled && safelink {
                host.frame(p)
            } else {
                p
            };
            let t = r.send_unicast(addr(0), framed).expect("queued");
            outstanding = Some((t, framed));
        }
        for e in r.poll(ms * 1000, &mut drones).expect("time moves on") {
            let Some((t, framed)) = outstanding else {
                panic!("event without a packet")
            };
            assert_eq!(e.ticket(), t);
            match e {
                RadioEvent::Acked { payload, .. } => {
                    outstanding = None;
                    if !enabled {
                        if SafelinkHost::is_enable_reply(payload.as_ref()) {
                            enabled = true;
                        }
                        continue;
                    }
                    if framed.header_byte() & 0xF3 != 0xF3 {
                        next += 1;
                    }
                    let data = if safelink {
                        host.on_acked(payload)
                    } else {
                        payload
                    };
                    if let Some(d) = data {
                        received.push(number_of(&d.to_vec()));
                    }
                }
                RadioEvent::Lost { .. } => {
                    // Resend the same framed bytes.
                    let t = r.send_unicast(addr(0), framed).expect("queued");
                    outstanding = Some((t, framed));
                }
                RadioEvent::Broadcast { .. } => unreachable!(),
            }
        }
    }
    let d = &drones[0];
    let accepted = d.accepted.iter().map(|b| number_of(b)).collect();
    let dups = r.link_stats(addr(0)).expect("registered").duplicates;
    (accepted, received, d.raw_deliveries, dups)
}

#[test]
fn safelink_removes_the_duplicates_the_medium_delivers() {
    let (accepted, received, raw, dups) = safelink_run(true, 3);
    assert!(
        dups > 10,
        "lost acks must reach the drone as duplicates ({dups})"
    );
    assert!(raw >= 200 + dups as usize);
    assert_eq!(accepted, (0..200).collect::<Vec<_>>());
    assert_eq!(received, (0..100).collect::<Vec<_>>());
    // Without safelink the same air duplicates uplinks and loses downlinks.
    let (accepted, received, _, _) = safelink_run(false, 3);
    assert!(accepted.len() > 200, "duplicates: {}", accepted.len());
    assert!(received.len() < 100, "lost downlinks: {}", received.len());
}

/// A mixed run: unicasts with losses to three drones, broadcasts, null polls.
fn mixed_run(seed: u64) -> (Vec<RadioEvent>, Vec<Vec<Vec<u8>>>) {
    let config = RadioConfig {
        link: LinkConditions {
            uplink_loss: 0.15,
            ack_loss: 0.15,
            in_range: true,
        },
        address_switch_us: 300,
        host_latency_us: 150,
        seed,
        ..RadioConfig::default()
    };
    let mut r = radio(config, 3);
    let mut drones: Vec<Plain> = (0..3)
        .map(|i| Plain {
            downlink: (0..30).map(|k| numbered(k + 100 * i, 25)).collect(),
            ..Plain::default()
        })
        .collect();
    let mut events = Vec::new();
    for ms in 1..=500u64 {
        if ms % 7 == 0 {
            r.send_broadcast(numbered(ms as u16, 15)).expect("queued");
        }
        for i in 0..3 {
            if ms % 3 == i {
                r.send_unicast(addr(i), numbered(ms as u16, 10))
                    .expect("queued");
            }
        }
        r.poll_into(ms * 1000, &mut drones, &mut events)
            .expect("time moves on");
    }
    (events, drones.into_iter().map(|d| d.delivered).collect())
}

#[test]
fn the_same_seed_gives_the_same_events() {
    let a = mixed_run(11);
    let b = mixed_run(11);
    assert!(a.0.len() > 300);
    assert_eq!(a, b);
    let c = mixed_run(12);
    assert_ne!(a.0, c.0);
}

#[test]
fn latency_is_queueing_plus_exchange_plus_host() {
    let config = RadioConfig {
        host_latency_us: 400,
        address_switch_us: 1000,
        ..RadioConfig::default()
    };
    let c = config;
    let mut r = radio(config, 2);
    let mut drones = vec![Plain::default(), Plain::default()];
    r.poll(5_000, &mut drones).expect("time moves on");
    let p = numbered(1, 30); // 31 bytes on the wire
    r.send_unicast(addr(0), p).expect("queued");
    r.send_unicast(addr(0), p).expect("queued");
    r.send_unicast(addr(1), p).expect("queued");
    let ex = u64::from(c.exchange_us(31, 0));
    // Nothing is visible before the host latency has passed.
    let early = r
        .poll(5_000 + ex + 399, &mut drones)
        .expect("time moves on");
    assert!(early.is_empty());
    let events = r.poll(100_000, &mut drones).expect("time moves on");
    let lat: Vec<u64> = events
        .iter()
        .map(|e| match *e {
            RadioEvent::Acked { latency_us, .. } => latency_us,
            _ => panic!("{e:?}"),
        })
        .collect();
    // The third packet waits for two exchanges and the switch to the second drone's address.
    assert_eq!(lat, vec![ex + 400, 2 * ex + 400, 3 * ex + 1000 + 400]);
    let s = r.link_stats(addr(0)).expect("registered");
    assert_eq!(s.mean_latency_us, (3 * ex + 800) as f64 / 2.0);
    assert_eq!(s.max_latency_us, 2 * ex + 400);
    assert_eq!(r.radio_stats().busy_us, 3 * ex + 1000);
}

#[test]
fn bad_input_is_a_typed_error() {
    assert!(matches!(
        RadioAddress::new(1 << 40),
        Err(RadioError::InvalidAddress(_))
    ));
    assert_eq!(
        RadioAddress::BROADCAST.to_string(),
        "FFE7E7E7E7",
        "URI spelling"
    );
    let mut r = radio(
        RadioConfig {
            queue_capacity: 2,
            ..RadioConfig::default()
        },
        1,
    );
    let mut drones = vec![Plain::default()];
    assert!(matches!(
        r.send_unicast_bytes(addr(0), &[0x30; 40]),
        Err(RadioError::Packet(_))
    ));
    assert!(matches!(
        r.send_unicast_bytes(addr(0), &[]),
        Err(RadioError::Packet(_))
    ));
    assert!(matches!(
        r.send_broadcast_bytes(&[0x30; 33]),
        Err(RadioError::Packet(_))
    ));
    assert_eq!(
        r.send_unicast(addr(9), null_packet()),
        Err(RadioError::UnknownAddress(addr(9)))
    );
    assert_eq!(
        r.send_unicast(RadioAddress::BROADCAST, null_packet()),
        Err(RadioError::BroadcastAddress)
    );
    assert_eq!(
        r.add_drone(RadioAddress::BROADCAST, 4),
        Err(RadioError::BroadcastAddress)
    );
    assert_eq!(
        r.add_drone(addr(0), 4),
        Err(RadioError::DuplicateAddress(addr(0)))
    );
    assert!(
        r.set_link(
            addr(0),
            LinkConditions {
                uplink_loss: f64::NAN,
                ..LinkConditions::default()
            }
        )
        .is_err()
    );
    r.send_unicast_bytes(addr(0), &[0xFF]).expect("queued");
    r.send_unicast_bytes(addr(0), &[0x30; 31]).expect("queued");
    assert_eq!(
        r.send_unicast(addr(0), null_packet()),
        Err(RadioError::QueueFull { capacity: 2 })
    );
    r.poll(10_000, &mut drones).expect("time moves on");
    assert!(matches!(
        r.poll(9_999, &mut drones),
        Err(RadioError::TimeWentBackwards { .. })
    ));
    for bad in [
        RadioConfig {
            ard_us: 300,
            ..RadioConfig::default()
        },
        RadioConfig {
            arc: 16,
            ..RadioConfig::default()
        },
        RadioConfig {
            channel: 126,
            ..RadioConfig::default()
        },
        RadioConfig {
            queue_capacity: 0,
            ..RadioConfig::default()
        },
        RadioConfig {
            link: LinkConditions {
                ack_loss: 1.5,
                ..LinkConditions::default()
            },
            ..RadioConfig::default()
        },
    ] {
        assert!(matches!(SimRadio::new(bad), Err(RadioError::Config { .. })));
    }
    // A registered drone with no endpoint behind it hears nothing: its packets are lost.
    r.add_drone(addr(5), 17).expect("new address");
    r.send_unicast(addr(5), null_packet()).expect("queued");
    let events = r.poll(100_000, &mut drones).expect("time moves on");
    assert!(matches!(events.last(), Some(RadioEvent::Lost { .. })));
    // A removed drone can no longer be addressed.
    r.remove_drone(addr(5)).expect("registered");
    assert!(r.send_unicast(addr(5), null_packet()).is_err());
}

#[test]
fn blocking_transmit_returns_the_packets_own_event_and_keeps_the_others() {
    let mut r = radio(RadioConfig::default(), 2);
    let mut drones = vec![
        Plain {
            downlink: [numbered(7, 20)].into(),
            ..Plain::default()
        },
        Plain::default(),
    ];
    let queued = r.send_unicast(addr(1), null_packet()).expect("queued");
    let e = r
        .transmit_unicast(addr(0), null_packet(), &mut drones)
        .expect("transmitted");
    let c = r.config();
    let ex = u64::from(c.exchange_us(1, 0) + c.exchange_us(1, 21));
    assert!(
        matches!(e, RadioEvent::Acked { payload: Some(p), latency_us, .. }
        if number_of(&p.to_vec()) == 7 && latency_us == ex)
    );
    // The host has its answer when both exchanges are done.
    assert_eq!(r.now_us(), ex);
    let b = r
        .transmit_broadcast(numbered(3, 4), &mut drones)
        .expect("transmitted");
    assert!(matches!(b, RadioEvent::Broadcast { .. }));
    assert_eq!(drones[1].delivered.len(), 2);
    // The first packet's event was kept for the next poll.
    let rest = r.poll(r.now_us(), &mut drones).expect("time moves on");
    assert_eq!(rest.len(), 1);
    assert_eq!(rest[0].ticket(), queued);
    assert_eq!(r.next_wakeup_us(), None);
    let a = RadioAddress::from_bytes([0xE7, 0xE7, 0xE7, 0xE7, 0x01]);
    assert_eq!(a, addr(1));
    assert_eq!(a.to_bytes(), [0xE7, 0xE7, 0xE7, 0xE7, 0x01]);
}
