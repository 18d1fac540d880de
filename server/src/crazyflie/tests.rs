//! The log client against the real drone-side CRTP stack (`CrtpDrone`), in process.

use std::collections::HashMap;

use swarmdeck_firmware::crtp::{CrtpDrone, LOG_TOC};
use swarmdeck_firmware::{
    Command, FlightState, ImuSample, MocapPose, Params, PowerSample, Quat, Telemetry as FwTel, Vec3,
};
use swarmdeck_protocol::{LogType, LogValue, RawPacket, f16_bits_to_f32, f32_to_f16_bits};
use swarmdeck_sim::{DroneSpawn, World, WorldConfig};

use super::*;

const TICK_US: u64 = 2_000;

fn wire(p: &RawPacket) -> Vec<u8> {
    let (b, n) = p.to_bytes();
    b[..n].to_vec()
}

fn at_rest() -> ImuSample {
    ImuSample {
        gyro_rad_s: Vec3::ZERO,
        accel_m_s2: Vec3::new(0.0, 0.0, 9.81),
    }
}

/// A level pose turned by 0.5 rad of yaw, at `(0.3, -0.7, 0.05)`.
fn pose() -> MocapPose {
    MocapPose {
        position_m: Vec3::new(0.3, -0.7, 0.05),
        mocap_from_marker: Quat::new(0.25f32.cos(), 0.0, 0.0, 0.25f32.sin()),
    }
}

/// What the drone knew at one tick: firmware telemetry and the reported position.
#[derive(Clone, Copy)]
struct Truth {
    t: FwTel,
    position_m: Vec3,
}

/// Client and drone with a lossy link between them: `drop_every` drops every n-th packet in
/// each direction. Each 2 ms tick carries at most 2 uplink packets.
struct Rig {
    drone: CrtpDrone,
    client: LogClient,
    now_us: u64,
    drop_every: Option<u64>,
    up_count: u64,
    down_count: u64,
    history: HashMap<u64, Truth>,
    power: PowerSample,
}

impl Rig {
    fn new(client: LogClient) -> Self {
        Self {
            drone: CrtpDrone::new(Params::full(), 0xE7),
            client,
            now_us: 0,
            drop_every: None,
            up_count: 0,
            down_count: 0,
            history: HashMap::new(),
            power: PowerSample {
                battery_v: 3.87,
                current_a: 1.25,
            },
        }
    }

    fn lost(count: &mut u64, every: Option<u64>) -> bool {
        *count += 1;
        every.is_some_and(|n| (*count).is_multiple_of(n))
    }

    fn tick(&mut self) {
        for _ in 0..2 {
            let Some(p) = self.client.poll_uplink(self.now_us) else {
                break;
            };
            if !Self::lost(&mut self.up_count, self.drop_every) {
                // Refusals (a delete of an unknown block, say) are answered and fine.
                let _ = self.drone.receive(&wire(&p));
            }
        }
        self.drone
            .tick_with_pose(at_rest(), self.power, Some(pose()));
        self.history.insert(
            u64::from(self.drone.clock_ms()),
            Truth {
                t: self.drone.firmware().telemetry(),
                position_m: self.drone.reported_position_m(),
            },
        );
        while let Some(p) = self.drone.pop_downlink() {
            if !Self::lost(&mut self.down_count, self.drop_every) {
                self.client.on_downlink(&p, self.now_us);
            }
        }
        self.now_us += TICK_US;
    }

    /// Ticks until streaming and a first telemetry, at most `max_ticks`.
    fn run_until_streaming(&mut self, max_ticks: usize) -> usize {
        for i in 0..max_ticks {
            if self.client.state() == LogClientState::Streaming && self.client.latest().is_some() {
                return i;
            }
            self.tick();
        }
        panic!(
            "not streaming after {max_ticks} ticks: {:?}, {:?}",
            self.client.state(),
            self.client.stats()
        );
    }
}

/// `a` is `b` to FP16 precision (half an ulp of the half float, plus rounding slack).
fn close_fp16(a: f32, b: f32, what: &str) {
    let h = f16_bits_to_f32(f32_to_f16_bits(b));
    assert!(
        (a - h).abs() <= 1e-6 * h.abs().max(1.0),
        "{what}: decoded {a}, firmware {b} (as FP16 {h})"
    );
}

fn close3(a: Option<[f32; 3]>, b: Vec3, what: &str) {
    let a = a.unwrap_or_else(|| panic!("{what} missing"));
    for (x, y) in a.iter().zip(b.to_array()) {
        close_fp16(*x, y, what);
    }
}

#[test]
fn default_telemetry_streams_and_matches_the_firmware() {
    let mut rig = Rig::new(LogClient::new(TELEMETRY_VARIABLES, 10));
    rig.run_until_streaming(2_000);
    assert!(
        rig.client.missing().is_empty(),
        "{:?}",
        rig.client.missing()
    );
    assert_eq!(
        rig.client.block_count(),
        2,
        "FP16 packs 21 variables in 2 blocks"
    );
    assert_eq!(rig.client.toc().map(|t| t.len()), Some(LOG_TOC.len()));
    // Let values settle at rest so that every block's latest sample agrees.
    for _ in 0..500 {
        rig.tick();
    }
    let got = *rig.client.latest().expect("telemetry");
    let truth = rig.history[&got.timestamp_ms];
    let t = truth.t;
    close3(got.position_m, truth.position_m, "position");
    assert!(got.position_m.unwrap()[0] > 0.2, "position is not zero");
    close3(got.velocity_m_s, t.velocity_m_s, "velocity");
    close3(got.setpoint_m, t.setpoint_raw_m, "setpoint");
    close3(got.force_estimate_n, t.force_estimate_n, "force");
    let q = got.attitude_wxyz.expect("attitude");
    let fq = t.world_from_body;
    for (a, b) in q.iter().zip([fq.w, fq.x, fq.y, fq.z]) {
        close_fp16(*a, b, "quaternion");
    }
    assert!(q[3].abs() > 0.1, "yawed attitude: {q:?}");
    let yaw = got.roll_pitch_yaw_rad().expect("rpy")[2];
    assert!((yaw - fq.to_euler_zyx().2).abs() < 2e-3, "yaw {yaw}");
    close_fp16(got.thrust_n.expect("thrust"), t.thrust_n, "thrust");
    close_fp16(got.battery_v.expect("vbat"), t.battery_v, "vbat");
    assert!((got.battery_v.unwrap() - 3.87).abs() < 0.1);
    close_fp16(got.current_a.expect("current"), t.current_a, "current");
    assert_eq!(
        got.flight_state,
        Some(ReportedFlightState::Known(FlightState::Idle))
    );
    assert_eq!(got.pose_age_ticks, Some(t.pose_age_ticks));
    let s = rig.client.stats();
    assert_eq!(s.malformed, 0);
    assert_eq!(s.retries, 0, "{s:?}");
    assert!(s.data_packets > 50, "{s:?}");
    // Generic access by name.
    assert!(matches!(
        rig.client.value("swarmdeck.spx"),
        Some(LogValue::Fp16(_))
    ));
    assert_eq!(
        rig.client
            .value("stateEstimate.x")
            .map(|v| v.to_f64() as f32),
        { got.position_m.map(|p| p[0]) }
    );
}

/// One block in full precision, flying in the simulator: every decoded sample equals the
/// firmware's telemetry at the sample's timestamp, bit for bit.
#[test]
fn full_precision_samples_equal_the_firmware_at_their_timestamp_in_flight() {
    let wanted = [
        "stateEstimate.x",
        "stateEstimate.y",
        "stateEstimate.z",
        "stateEstimate.vz",
        "swarmdeck.thrust",
        "swarmdeck.state",
    ];
    let mut config = LogClientConfig::new(20);
    config.float_fetch = FloatFetch::Native;
    let mut client = LogClient::with_config(&wanted, config);
    let spawns = [DroneSpawn::on_ground(0.5, 0.25).with_params(Params::full())];
    let mut world = World::new(WorldConfig::default(), &spawns).expect("world");
    let mut history: HashMap<u64, (f32, f32, f32, f32, f32, u8)> = HashMap::new();
    let mut now_us = 0u64;
    let mut last_clock = None;
    let mut checked = 0;
    let mut took_off = false;
    while world.time_s() < 4.0 {
        if let Some(p) = client.poll_uplink(now_us) {
            let _ = world.crtp_receive(0, &wire(&p));
        }
        world.step();
        now_us = (world.time_s() * 1e6) as u64;
        let crtp = world.crtp(0).expect("drone");
        let clock = crtp.clock_ms();
        if last_clock != Some(clock) {
            last_clock = Some(clock);
            let t = crtp.firmware().telemetry();
            let p = crtp.reported_position_m();
            history.insert(
                u64::from(clock),
                (p.x, p.y, p.z, t.velocity_m_s.z, t.thrust_n, t.state as u8),
            );
        }
        while let Some(p) = world.crtp_pop_downlink(0) {
            let before = client.stats().data_packets;
            client.on_downlink(&p, now_us);
            if client.stats().data_packets > before {
                let got = client.latest().expect("telemetry");
                let truth = history[&got.timestamp_ms];
                let [x, y, z] = got.position_m.expect("position");
                assert_eq!((x, y, z), (truth.0, truth.1, truth.2));
                assert_eq!(got.thrust_n, Some(truth.4));
                assert_eq!(
                    client.value("stateEstimate.vz"),
                    Some(LogValue::F32(truth.3))
                );
                assert_eq!(
                    got.flight_state,
                    Some(ReportedFlightState::from_code(truth.5))
                );
                checked += 1;
            }
        }
        if !took_off && world.time_s() > 0.5 {
            world
                .command(0, Command::Takeoff { height_m: 0.5 })
                .expect("take-off");
            took_off = true;
        }
    }
    let got = client.latest().expect("telemetry");
    assert!(got.position_m.unwrap()[2] > 0.3, "{got:?}");
    assert!(got.thrust_n.unwrap() > 0.1);
    assert!(checked > 100, "{checked} samples");
    assert_eq!(client.block_count(), 1);
}

#[test]
fn every_third_packet_lost_both_ways_still_streams() {
    let mut rig = Rig::new(LogClient::new(TELEMETRY_VARIABLES, 10));
    rig.drop_every = Some(3);
    rig.run_until_streaming(50_000);
    for _ in 0..300 {
        rig.tick();
    }
    let s = rig.client.stats();
    assert!(s.retries > 5, "losses were retried: {s:?}");
    assert_eq!(s.malformed, 0, "{s:?}");
    let got = *rig.client.latest().unwrap();
    assert!(got.position_m.is_some() && got.battery_v.is_some() && got.force_estimate_n.is_some());
    let truth = rig.history[&got.timestamp_ms];
    close_fp16(got.position_m.unwrap()[1], truth.position_m.y, "y");
    // Nothing doubled in a block (a lost create reply rebuilt its block cleanly).
    assert_eq!(rig.client.block_count(), 2);
}

#[test]
fn garbage_downlink_is_ignored_and_counted() {
    let mut rig = Rig::new(LogClient::new(TELEMETRY_VARIABLES, 10));
    let garbage: Vec<RawPacket> = [
        &[0x50u8][..],                            // log TOC, empty
        &[0x50, 0x03, 1, 2],                      // short info
        &[0x50, 0x02, 0x00, 0x00, 0x0F, b'a', 0], // bad type, no name end
        &[0x51, 0x06],                            // short control reply
        &[0x51, 0x06, 0x00, 0x00],                // create ok for a block in no state
        &[0x52, 0x00, 1, 2, 3, 9, 9, 9],          // data for a block not started
        &[0x52, 0x00],                            // data, too short
        &[0x53, 1, 2, 3],                         // log channel 3
        &[0x00, b'h', b'i'],                      // console
        &[0xFF],                                  // null
        &[0x21, 0xFF],                            // param
    ]
    .iter()
    .filter_map(|b| RawPacket::from_bytes(b).ok())
    .collect();
    assert!(garbage.len() >= 10);
    for i in 0..3_000 {
        if i % 7 == 0 {
            for g in &garbage {
                rig.client.on_downlink(g, rig.now_us);
            }
        }
        rig.tick();
    }
    assert_eq!(rig.client.state(), LogClientState::Streaming);
    let s = rig.client.stats();
    assert!(
        s.malformed > 0 && s.ignored > 0 && s.unexpected > 0,
        "{s:?}"
    );
    assert!(rig.client.latest().unwrap().position_m.is_some());
}

#[test]
fn wrong_data_length_is_malformed_not_decoded() {
    let mut rig = Rig::new(LogClient::new(&["stateEstimate.x", "pm.vbat"], 10));
    rig.run_until_streaming(2_000);
    let before = *rig.client.latest().unwrap();
    let bad = RawPacket::from_bytes(&[0x52, 0x00, 0xFF, 0xFF, 0x00, 1, 2, 3]).unwrap();
    rig.client.on_downlink(&bad, rig.now_us);
    assert_eq!(rig.client.stats().malformed, 1);
    assert_eq!(*rig.client.latest().unwrap(), before);
}

#[test]
fn variables_missing_from_the_toc_are_reported_and_absent() {
    let wanted = [
        "stateEstimate.x",
        "stateEstimate.y",
        "stateEstimate.z",
        "ctrltarget.x",
        "ctrltarget.y",
        "ctrltarget.z",
        "kalman.varPX",
        "pm.vbat",
    ];
    let mut rig = Rig::new(LogClient::new(&wanted, 10));
    rig.run_until_streaming(2_000);
    assert_eq!(
        rig.client.missing(),
        [
            "ctrltarget.x",
            "ctrltarget.y",
            "ctrltarget.z",
            "kalman.varPX"
        ]
    );
    let got = rig.client.latest().unwrap();
    assert!(got.position_m.is_some() && got.battery_v.is_some());
    assert_eq!(got.setpoint_m, None);
    assert_eq!(got.force_estimate_n, None);
    assert_eq!(rig.client.value("kalman.varPX"), None);
}

#[test]
fn nothing_wanted_in_the_toc_fails_with_a_reason() {
    let mut rig = Rig::new(LogClient::new(&["kalman.varPX", "nope.nope"], 10));
    for _ in 0..500 {
        rig.tick();
    }
    assert_eq!(
        rig.client.state(),
        LogClientState::Failed(LogClientError::NothingToLog)
    );
    assert_eq!(rig.client.poll_uplink(rig.now_us), None);
}

#[test]
fn a_silent_drone_fails_after_the_attempts() {
    let mut config = LogClientConfig::new(10);
    config.max_attempts = 3;
    let mut client = LogClient::with_config(TELEMETRY_VARIABLES, config);
    let mut sent = 0;
    for ms in 0..1_000u64 {
        if client.poll_uplink(ms * 1_000).is_some() {
            sent += 1;
        }
    }
    assert_eq!(sent, 3);
    assert!(matches!(
        client.state(),
        LogClientState::Failed(LogClientError::NoReply { attempts: 3, .. })
    ));
}

#[test]
fn a_cached_toc_skips_the_download() {
    let mut rig = Rig::new(LogClient::new(TELEMETRY_VARIABLES, 10));
    rig.run_until_streaming(2_000);
    let mut cache = TocCache::new();
    cache.insert(rig.client.toc().unwrap().clone());
    let first_uplinks = rig.up_count;

    let mut second = Rig::new(LogClient::new(TELEMETRY_VARIABLES, 10).with_toc_cache(&cache));
    let mut saw_download = false;
    for _ in 0..2_000 {
        if matches!(second.client.state(), LogClientState::DownloadingToc { .. }) {
            saw_download = true;
        }
        if second.client.state() == LogClientState::Streaming {
            break;
        }
        second.tick();
    }
    assert_eq!(second.client.state(), LogClientState::Streaming);
    assert!(!saw_download);
    assert_eq!(second.client.stats().toc_cache_hits, 1);
    assert!(
        second.up_count + LOG_TOC.len() as u64 <= first_uplinks,
        "{} vs {first_uplinks}",
        second.up_count
    );
}

#[test]
fn a_rebooted_drone_gets_its_blocks_again() {
    let mut rig = Rig::new(LogClient::new(&["stateEstimate.z", "pm.vbat"], 10));
    rig.run_until_streaming(2_000);
    for _ in 0..2_000 {
        rig.tick();
    }
    // Reboot: a fresh drone, no blocks, its clock from 0.
    rig.drone = CrtpDrone::new(Params::full(), 0xE7);
    for _ in 0..1_500 {
        rig.tick();
    }
    let s = rig.client.stats();
    assert_eq!(s.restarts, 1, "{s:?}");
    assert_eq!(s.toc_cache_hits, 1, "the own TOC was reused");
    assert_eq!(rig.client.state(), LogClientState::Streaming);
    let got = rig.client.latest().unwrap();
    let clock = u64::from(rig.drone.clock_ms());
    assert!(
        got.timestamp_ms <= clock && got.timestamp_ms + 100 > clock,
        "{} vs drone clock {clock}",
        got.timestamp_ms
    );
}

#[test]
fn many_variables_use_append_and_several_blocks() {
    // Every TOC variable, in full precision: more than 9 per block needs an append.
    let names: Vec<String> = LOG_TOC
        .iter()
        .map(|d| format!("{}.{}", d.group, d.name))
        .collect();
    let wanted: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut config = LogClientConfig::new(20);
    config.float_fetch = FloatFetch::Native;
    let mut rig = Rig::new(LogClient::with_config(&wanted, config));
    rig.drop_every = Some(5);
    rig.run_until_streaming(50_000);
    for _ in 0..200 {
        rig.tick();
    }
    assert!(rig.client.missing().is_empty());
    for name in &wanted {
        assert!(rig.client.value(name).is_some(), "{name}");
    }
    let got = rig.client.latest().unwrap();
    let truth = rig.history[&got.timestamp_ms];
    assert_eq!(got.battery_v, Some(truth.t.battery_v));
    assert_eq!(
        rig.client
            .value("swarmdeck.poseAge")
            .map(|v| v.to_f64() as u16),
        Some(truth.t.pose_age_ticks)
    );
}

#[test]
fn an_append_done_twice_is_detected_by_its_data_and_the_block_rebuilt() {
    // Ten small variables: one block, created with 9 and an append of 1.
    let wanted = [
        "pm.vbatMV",
        "supervisor.info",
        "motor.m1",
        "motor.m2",
        "motor.m3",
        "motor.m4",
        "swarmdeck.poseAge",
        "pm.state",
        "swarmdeck.state",
        "pm.vbat",
    ];
    let mut config = LogClientConfig::new(10);
    config.float_fetch = FloatFetch::Native;
    let mut rig = Rig::new(LogClient::with_config(&wanted, config));
    let mut dropped_append_reply = false;
    for _ in 0..3_000 {
        if let Some(p) = rig.client.poll_uplink(rig.now_us) {
            let _ = rig.drone.receive(&wire(&p));
        }
        rig.drone.tick_with_pose(at_rest(), rig.power, Some(pose()));
        while let Some(p) = rig.drone.pop_downlink() {
            // The first append's reply is lost: the client repeats it and the drone appends
            // the variable a second time.
            if !dropped_append_reply && p.header_byte() & 0xF3 == 0x51 && p.payload()[0] == 0x07 {
                dropped_append_reply = true;
                continue;
            }
            rig.client.on_downlink(&p, rig.now_us);
        }
        rig.now_us += TICK_US;
    }
    assert!(dropped_append_reply);
    let s = rig.client.stats();
    assert!(
        s.malformed >= 3,
        "the doubled block's data did not match: {s:?}"
    );
    assert_eq!(rig.client.state(), LogClientState::Streaming);
    let got = rig.client.latest().unwrap();
    assert!((got.battery_v.unwrap() - rig.power.battery_v).abs() < 0.05);
    assert_eq!(
        rig.client.value("pm.vbatMV").map(|v| v.to_f64() as u16),
        Some((rig.drone.firmware().telemetry().battery_v * 1000.0) as u16)
    );
}

/// The log variables of stock Crazyflie firmware that the server can use (names as in the
/// firmware's public log documentation), and a few it does not ask for.
const STOCK_TOC: &[(&str, LogType)] = &[
    ("stateEstimate.x", LogType::F32),
    ("stateEstimate.y", LogType::F32),
    ("stateEstimate.z", LogType::F32),
    ("stateEstimate.vx", LogType::F32),
    ("stateEstimate.vy", LogType::F32),
    ("stateEstimate.vz", LogType::F32),
    ("stateEstimate.qx", LogType::F32),
    ("stateEstimate.qy", LogType::F32),
    ("stateEstimate.qz", LogType::F32),
    ("stateEstimate.qw", LogType::F32),
    ("stabilizer.roll", LogType::F32),
    ("stabilizer.pitch", LogType::F32),
    ("stabilizer.yaw", LogType::F32),
    ("stabilizer.thrust", LogType::F32),
    ("ctrltarget.x", LogType::F32),
    ("ctrltarget.y", LogType::F32),
    ("ctrltarget.z", LogType::F32),
    ("pm.vbat", LogType::F32),
    ("pm.state", LogType::I8),
    ("supervisor.info", LogType::U16),
    ("kalman.varPX", LogType::F32),
];

/// A client that knows `toc` from its cache, told the drone's TOC info: the TOC is known.
fn client_for_toc(toc: LogToc) -> LogClient {
    let (crc, count) = (toc.crc(), toc.len() as u16);
    let mut cache = TocCache::new();
    cache.insert(std::sync::Arc::new(toc));
    let mut client = LogClient::new(TELEMETRY_VARIABLES, 100).with_toc_cache(&cache);
    let ask = client.poll_uplink(0).expect("asks for the TOC info");
    assert!(matches!(
        swarmdeck_protocol::Uplink::decode(&ask),
        Ok(swarmdeck_protocol::Uplink::LogToc(
            swarmdeck_protocol::log::TocRequest::GetInfo
        ))
    ));
    let info = swarmdeck_protocol::Downlink::LogToc(swarmdeck_protocol::log::LogTocReply::Info {
        count,
        crc,
        max_blocks: 16,
        max_ops: 128,
    })
    .encode();
    client.on_downlink(&info, 1_000);
    assert!(
        matches!(client.state(), LogClientState::Creating { .. }),
        "{:?}",
        client.state()
    );
    client
}

#[test]
fn a_stock_toc_gets_the_stock_fallbacks_and_no_force_estimate() {
    let vars = STOCK_TOC
        .iter()
        .enumerate()
        .map(|(id, (name, log_type))| TocVariable {
            id: id as u16,
            name: (*name).to_owned(),
            log_type: *log_type,
        })
        .collect();
    let toc = LogToc::new(0x5EED_0001, vars);
    assert_eq!(LogProfile::of_toc(&toc), LogProfile::Stock);
    let client = client_for_toc(toc);
    let missing = client.missing();
    for v in SWARMDECK_VARIABLES {
        assert!(
            missing.iter().any(|m| m == v),
            "{v} not missing: {missing:?}"
        );
    }
    // The stock alternatives were chosen where `a|b` offered them; nothing stock is missing.
    for m in missing {
        assert!(m.starts_with("swarmdeck.") || m == "pm.current", "{m}");
    }
    assert!(
        !missing
            .iter()
            .any(|m| m.contains("stabilizer") || m.contains("ctrltarget"))
    );
    assert!(client.block_count() >= 1);
}

#[test]
fn our_firmware_is_recognised_and_reports_state_and_supervisor_bits() {
    let mut rig = Rig::new(LogClient::new(TELEMETRY_VARIABLES, 10));
    rig.run_until_streaming(2_000);
    let toc = rig.client.toc().expect("TOC known").clone();
    assert_eq!(LogProfile::of_toc(&toc), LogProfile::Swarmdeck);
    assert!(
        rig.client.missing().is_empty(),
        "{:?}",
        rig.client.missing()
    );
    for _ in 0..100 {
        rig.tick();
    }
    let t = rig.client.latest().expect("telemetry");
    assert!(t.force_estimate_n.is_some());
    assert_eq!(
        t.flight_state,
        Some(ReportedFlightState::Known(FlightState::Idle))
    );
    // Auto-armed and able to be armed, not flying.
    let bits = t.supervisor_info.expect("supervisor.info");
    assert!(bits & supervisor_bits::CAN_BE_ARMED != 0 && bits & supervisor_bits::IS_FLYING == 0);
}

#[test]
fn stabilizer_angles_fill_the_logged_attitude_like_the_state_estimate() {
    for (k, name) in ["stabilizer.roll", "stabilizer.pitch", "stabilizer.yaw"]
        .iter()
        .enumerate()
    {
        assert_eq!(
            telemetry::field_of(name),
            telemetry::field_of(&name.replace("stabilizer", "stateEstimate"))
        );
        assert!(telemetry::field_of(name).is_some(), "{k}");
    }
}

#[test]
fn stock_supervisor_bits_and_commands_give_the_flight_status() {
    use supervisor_bits::*;
    use swarmdeck_protocol::console::FlightStatus as S;
    let flying = IS_ARMED | CAN_FLY | IS_FLYING;
    let resting = IS_ARMED | CAN_FLY | CAN_BE_ARMED;
    let cases = [
        (flying, S::TakingOff, S::TakingOff),
        (flying, S::Flying, S::Flying),
        (flying, S::Idle, S::Flying),
        (flying, S::Landing, S::Landing),
        (resting, S::Landing, S::Landed),
        (resting, S::Flying, S::Landed),
        (resting, S::Idle, S::Idle),
        (resting, S::TakingOff, S::TakingOff),
        (IS_LOCKED, S::Flying, S::EmergencyStop),
        (flying | IS_CRASHED, S::Flying, S::EmergencyStop),
    ];
    for (bits, inferred, want) in cases {
        assert_eq!(
            stock_flight_status(bits, inferred),
            want,
            "bits {bits:#06x}, inferred {inferred:?}"
        );
    }
}

#[test]
fn a_stock_drone_attitude_comes_from_its_logged_angles() {
    let t = telemetry::Telemetry {
        logged_roll_pitch_yaw_rad: Some([0.1, -0.2, 1.0]),
        ..Default::default()
    };
    let q = t
        .attitude_or_angles_wxyz()
        .expect("an attitude from the angles");
    let back = swarmdeck_firmware::math::Quat {
        w: q[0],
        x: q[1],
        y: q[2],
        z: q[3],
    }
    .to_euler_zyx();
    for (got, want) in [back.0, back.1, back.2].into_iter().zip([0.1, -0.2, 1.0]) {
        assert!((got - want).abs() < 1e-5, "{back:?}");
    }
    // A logged quaternion wins; nothing logged is nothing.
    let with_q = telemetry::Telemetry {
        attitude_wxyz: Some([1.0, 0.0, 0.0, 0.0]),
        ..t
    };
    assert_eq!(with_q.attitude_or_angles_wxyz(), Some([1.0, 0.0, 0.0, 0.0]));
    assert_eq!(
        telemetry::Telemetry::default().attitude_or_angles_wxyz(),
        None
    );
}
