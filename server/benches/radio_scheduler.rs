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
//! Run: `cargo bench -p swarmdeck-server --bench radio_scheduler`.

use rand_core::{RngCore, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use swarmdeck_server::link::{Delivery, RadioAddress};
use swarmdeck_server::radio_scheduler::{
    Airtime, MocapPose, PoseEncoding, RadioScheduler, SchedulerConfig, Target,
};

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
}

fn address(i: usize) -> RadioAddress {
    RadioAddress([0xE7, 0xE7, 0xE7, (i >> 8) as u8, i as u8])
}

fn chance(rng: &mut Xoshiro256PlusPlus, p: f64) -> bool {
    ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64) < p
}

fn run(s: &Scenario, encoding: PoseEncoding, drones: usize, seed: u64) -> Outcome {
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
        let (done, delivery) = match tx.target {
            Target::Broadcast => {
                let done = now + u64::from(tx.airtime_us);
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
                    + u64::from(retries) * u64::from(s.airtime.retry_us);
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
        sched.complete(tx.ticket, delivery, done);
        now = done;
    }
    let window_s = WINDOW_US as f64 * 1e-6;
    let min_rate_hz = received.iter().copied().min().unwrap_or(0) as f64 / window_s;
    Outcome {
        min_rate_hz,
        latencies_us,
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
}
