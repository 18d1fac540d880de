//! Radio scheduler benchmark: how many drones get their poses at ≥ 100 Hz from one radio,
//! and the pose-to-drone latency.
//!
//! The scheduler runs against an in-process radio medium modelled here (deterministic for a
//! seed): each transmission occupies the radio for its airtime; a broadcast reaches each
//! drone it carries independently with probability `1 − loss`; a unicast attempt is lost
//! with probability `loss`, retried up to ARC = 3 times at `retry_us` each. Mocap frames
//! (every drone at once) arrive at a fixed rate. A drone "gets its poses at 100 Hz" when it
//! receives at least `100·T − 1` distinct poses in a measured window of `T` = 5 s (after 0.5 s
//! of warm-up). Latency = from the mocap capture to the end of the packet that reached the
//! drone.
//!
//! USB costs are charged too: every transmission goes through the real Crazyradio driver
//! (`link::radio::Crazyradio`) on the USB test double (`FakeUsb`), and each control transfer
//! it makes (a new address when the drone changes, the ack flag when switching between
//! unicast and broadcast) costs [`CONTROL_TRANSFER_US`]; in Crazyradio 2.0 inline mode
//! (`docs/crazyradio-inline-mode.md`) the settings travel in each packet instead, and each
//! broadcast gets an IN report, which costs [`INLINE_BROADCAST_IN_US`]. The last section
//! compares the two on a 20-drone swarm with telemetry polls.
//!
//! Run: `cargo bench -p swarmdeck-server --bench radio_scheduler`.

use rand_core::{RngCore, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use swarmdeck_server::link::radio::fake::{FakeUsb, UsbEvent};
use swarmdeck_server::link::radio::{Crazyradio, RadioSettings};
use swarmdeck_server::link::{DataRate, Delivery, RadioAddress};
use swarmdeck_server::radio_scheduler::{
    Airtime, MocapPose, PoseEncoding, RadioScheduler, SchedulerConfig, Target,
};

/// One USB control transfer to the dongle [µs]: Bitcraze's Crazyradio USB protocol document
/// gives about 1 ms for a setup transaction (a full-speed control transfer spans frames).
const CONTROL_TRANSFER_US: u64 = 1000;
/// The IN report a Crazyradio 2.0 sends after each broadcast in inline mode [µs]: the IN half
/// of an acked exchange in the simulator's Crazyradio timing (1002 µs acked, 501 µs without
/// the IN).
const INLINE_BROADCAST_IN_US: u64 = 501;

/// The dongle: `bcdDevice` of a Crazyradio PA (legacy control requests) or of a Crazyradio 2.0
/// with inline mode.
#[derive(Clone, Copy, PartialEq)]
enum Dongle {
    Pa,
    Cr2Inline,
}

impl Dongle {
    fn bcd(self) -> u16 {
        match self {
            Self::Pa => 0x9955,
            Self::Cr2Inline => 0x0504,
        }
    }
}

/// The real driver on the USB double; [`UsbCharge::send`] returns the extra time the USB
/// transfers of one transmission cost beyond its modelled airtime.
struct UsbCharge {
    fake: FakeUsb,
    radio: Crazyradio<FakeUsb>,
    control_transfers: u64,
}

impl UsbCharge {
    fn new(dongle: Dongle) -> Self {
        let fake = FakeUsb::new(dongle.bcd());
        let radio = Crazyradio::new(fake.clone(), RadioSettings::new(80, DataRate::Mbps2))
            .expect("the double opens");
        assert_eq!(radio.inline_mode(), dongle == Dongle::Cr2Inline);
        fake.take_events();
        Self {
            fake,
            radio,
            control_transfers: 0,
        }
    }

    fn send(&mut self, target: Target, packet: &[u8], acked: bool) -> u64 {
        let inline = self.radio.inline_mode();
        match target {
            Target::Broadcast => {
                if inline {
                    self.fake.inline_ack(false, 0, &[]);
                }
                self.radio.send_broadcast(packet).expect("broadcast");
            }
            Target::Unicast(to) => {
                if inline {
                    self.fake.inline_ack(acked, 0, &[]);
                } else if acked {
                    self.fake.ack(0, &[]);
                } else {
                    self.fake.no_ack(3);
                }
                self.radio.send_acked(to, packet).expect("unicast");
            }
        }
        let mut extra = 0;
        for e in self.fake.take_events() {
            if matches!(e, UsbEvent::ControlOut { .. }) {
                extra += CONTROL_TRANSFER_US;
                self.control_transfers += 1;
            }
        }
        if inline && matches!(target, Target::Broadcast) {
            extra += INLINE_BROADCAST_IN_US;
        }
        extra
    }
}

const WARMUP_US: u64 = 500_000;
const WINDOW_US: u64 = 5_000_000;
const TARGET_HZ: u64 = 100;

#[derive(Clone, Copy)]
struct Scenario {
    name: &'static str,
    airtime: Airtime,
    mocap_hz: f64,
    loss: f64,
    poll_hz: f64,
}

struct Outcome {
    min_rate_hz: f64,
    latencies_us: Vec<u64>,
    /// Transmissions completed in the measured window, per second.
    packets_per_s: f64,
    /// Acked unicast exchanges (round trips) in the window, per second.
    round_trips_per_s: f64,
    /// USB control transfers in the window, per second.
    control_transfers_per_s: f64,
}

fn address(i: usize) -> RadioAddress {
    RadioAddress([0xE7, 0xE7, 0xE7, (i >> 8) as u8, i as u8])
}

fn chance(rng: &mut Xoshiro256PlusPlus, p: f64) -> bool {
    ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64) < p
}

fn run(s: &Scenario, encoding: PoseEncoding, drones: usize, seed: u64) -> Outcome {
    run_on(s, encoding, drones, seed, Dongle::Pa)
}

fn run_on(
    s: &Scenario,
    encoding: PoseEncoding,
    drones: usize,
    seed: u64,
    dongle: Dongle,
) -> Outcome {
    let mut usb = UsbCharge::new(dongle);
    let (mut packets, mut round_trips, mut controls_before) = (0u64, 0u64, None);
    let config = SchedulerConfig {
        pose_encoding: encoding,
        airtime: s.airtime,
        telemetry_poll_hz: s.poll_hz,
        ..SchedulerConfig::default()
    };
    let mut sched = RadioScheduler::new(config).expect("valid config");
    for i in 0..drones {
        sched.add_drone(address(i)).expect("unique ids");
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let period_us = (1e6 / s.mocap_hz).round() as u64;
    let end_us = WARMUP_US + WINDOW_US;
    let mut received = vec![0u64; drones];
    let mut latencies_us = Vec::new();
    let (mut now, mut next_frame) = (0u64, 0u64);
    while now < end_us {
        while next_frame <= now {
            for i in 0..drones {
                let t = next_frame as f32 * 1e-6;
                let pose = MocapPose {
                    pos_m: [i as f32 * 0.3, t.sin(), 1.0],
                    quat_xyzw: Some([0.0, 0.0, 0.0, 1.0]),
                    captured_us: next_frame,
                };
                sched.update_pose(address(i), pose).expect("finite pose");
            }
            next_frame += period_us;
        }
        let Some(tx) = sched.next(now) else {
            now = sched
                .next_event_us(now)
                .map_or(next_frame, |t| t.min(next_frame))
                .max(now + 1);
            continue;
        };
        if controls_before.is_none() && now >= WARMUP_US {
            controls_before = Some(usb.control_transfers);
        }
        let (done, delivery) = match tx.target {
            Target::Broadcast => {
                let done = now
                    + u64::from(tx.airtime_us)
                    + usb.send(tx.target, &tx.packet.to_vec(), false);
                for &(a, captured) in tx.poses.iter() {
                    if !chance(&mut rng, s.loss) && (WARMUP_US..end_us).contains(&done) {
                        let i = usize::from(a.0[3]) << 8 | usize::from(a.0[4]);
                        received[i] += 1;
                        latencies_us.push(done - captured);
                    }
                }
                (done, Delivery::Sent)
            }
            Target::Unicast(_) => {
                let mut retries = 0u8;
                let acked = loop {
                    if !chance(&mut rng, s.loss) {
                        break true;
                    }
                    if retries == 3 {
                        break false;
                    }
                    retries += 1;
                };
                let done = now
                    + u64::from(tx.airtime_us)
                    + u64::from(retries) * u64::from(s.airtime.retry_us)
                    + usb.send(tx.target, &tx.packet.to_vec(), acked);
                if acked && (WARMUP_US..end_us).contains(&done) {
                    round_trips += 1;
                }
                let delivery = if acked {
                    Delivery::Acked {
                        retries,
                        downlink: None,
                    }
                } else {
                    Delivery::Lost { retries }
                };
                (done, delivery)
            }
        };
        if (WARMUP_US..end_us).contains(&done) {
            packets += 1;
        }
        sched.complete(tx.ticket, delivery, done);
        now = done;
    }
    let window_s = WINDOW_US as f64 * 1e-6;
    let min_rate_hz = received.iter().copied().min().unwrap_or(0) as f64 / window_s;
    let controls = usb.control_transfers - controls_before.unwrap_or(usb.control_transfers);
    Outcome {
        min_rate_hz,
        latencies_us,
        packets_per_s: packets as f64 / window_s,
        round_trips_per_s: round_trips as f64 / window_s,
        control_transfers_per_s: controls as f64 / window_s,
    }
}

fn passes(o: &Outcome) -> bool {
    let window_s = WINDOW_US as f64 * 1e-6;
    o.min_rate_hz * window_s >= TARGET_HZ as f64 * window_s - 1.0
}

fn largest_n(s: &Scenario, encoding: PoseEncoding) -> usize {
    // Passing is monotonic in N here; scan from the top of a generous range down.
    let mut best = 0;
    for n in 1..=200 {
        if passes(&run(s, encoding, n, n as u64)) {
            best = n;
        } else if n > best + 5 {
            break;
        }
    }
    best
}

fn percentile(sorted: &[u64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[k] as f64 * 1e-3
}

fn main() {
    let reference = Airtime::default();
    // The simulator crate's Crazyradio timing (sim/src/radio.rs): a full acked exchange
    // 1002 µs, a null poll 758 µs, a broadcast 501 µs (USB OUT + settle + air, no IN).
    let sim_timing = Airtime {
        unicast_us: 1002,
        poll_us: 758,
        broadcast_us: 501,
        retry_us: 500 + 130 + 161,
    };
    let scenarios = [
        Scenario {
            name: "1 ms/packet, no loss, mocap 100 Hz, poses only",
            airtime: reference,
            mocap_hz: 100.0,
            loss: 0.0,
            poll_hz: 0.0,
        },
        Scenario {
            name: "1 ms/packet, 2 % loss, mocap 250 Hz, poses only",
            airtime: reference,
            mocap_hz: 250.0,
            loss: 0.02,
            poll_hz: 0.0,
        },
        Scenario {
            name: "1 ms/packet, no loss, mocap 100 Hz, 10 Hz telemetry polls (10 % share)",
            airtime: reference,
            mocap_hz: 100.0,
            loss: 0.0,
            poll_hz: 10.0,
        },
        Scenario {
            name: "sim timing (broadcast 501 µs), no loss, mocap 100 Hz, poses only",
            airtime: sim_timing,
            mocap_hz: 100.0,
            loss: 0.0,
            poll_hz: 0.0,
        },
    ];
    println!("radio scheduler: one radio, drones receiving poses at >= {TARGET_HZ} Hz");
    println!(
        "physical limit at 1 ms/packet: {} drones (packed positions), {} (packed poses)",
        1000 / TARGET_HZ * 4,
        1000 / TARGET_HZ * 2
    );
    for s in &scenarios {
        println!("\n{}", s.name);
        for (encoding, label, limit) in [
            (PoseEncoding::PackedPosition, "packed positions", 4.0),
            (PoseEncoding::PackedPose, "packed poses    ", 2.0),
        ] {
            let n = largest_n(s, encoding);
            let physical = 1e6 / f64::from(s.airtime.broadcast_us) / TARGET_HZ as f64 * limit;
            print!(
                "  {label}: max {n:3} drones ({:5.1} % of {physical:.1})",
                n as f64 / physical * 100.0
            );
            for drones in [10, 40] {
                let mut o = run(s, encoding, drones, 7);
                o.latencies_us.sort_unstable();
                print!(
                    " | {drones} drones: latency median {:.2} ms p99 {:.2} ms, min rate {:.1} Hz",
                    percentile(&o.latencies_us, 0.5),
                    percentile(&o.latencies_us, 0.99),
                    o.min_rate_hz
                );
            }
            println!();
        }
    }

    // One dongle, 20 drones. First each drone in turn gets an acked packet (setpoints, polls,
    // commands: every packet a drone switch): a Crazyradio PA pays a control transfer (the
    // address) per switch, a Crazyradio 2.0 in inline mode does not. Then the mixed traffic of
    // the scheduler (poses broadcast, 10 Hz telemetry polls), where inline mode also costs an
    // IN report per broadcast.
    let drones = 20;
    println!(
        "\n{drones} drones on one dongle, sim timing (acked exchange {} µs), USB control transfer {CONTROL_TRANSFER_US} µs",
        sim_timing.unicast_us
    );
    for (dongle, label) in [
        (Dongle::Pa, "Crazyradio PA (control requests)"),
        (Dongle::Cr2Inline, "Crazyradio 2.0 inline mode      "),
    ] {
        let mut usb = UsbCharge::new(dongle);
        let (mut t_us, mut round_trips) = (0u64, 0u64);
        while t_us < WINDOW_US {
            let to = address(round_trips as usize % drones);
            t_us += u64::from(sim_timing.unicast_us) + usb.send(Target::Unicast(to), &[0xFF], true);
            round_trips += 1;
        }
        let window_s = t_us as f64 * 1e-6;
        println!(
            "  round robin, {label}: {:6.0} round trips/s ({:.0} per drone), {:5.0} control transfers/s",
            round_trips as f64 / window_s,
            round_trips as f64 / window_s / drones as f64,
            usb.control_transfers as f64 / window_s
        );
    }
    let s = Scenario {
        name: "",
        airtime: sim_timing,
        mocap_hz: 100.0,
        loss: 0.0,
        poll_hz: 10.0,
    };
    for (dongle, label) in [
        (Dongle::Pa, "Crazyradio PA (control requests)"),
        (Dongle::Cr2Inline, "Crazyradio 2.0 inline mode      "),
    ] {
        let o = run_on(&s, PoseEncoding::PackedPose, drones, 7, dongle);
        println!(
            "  poses + 10 Hz polls, {label}: {:6.0} packets/s, {:5.0} round trips/s, \
             {:5.0} control transfers/s, min pose rate {:5.1} Hz",
            o.packets_per_s, o.round_trips_per_s, o.control_transfers_per_s, o.min_rate_hz
        );
    }
}
