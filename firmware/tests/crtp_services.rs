//! Every CRTP service of the drone: bytes in, the expected bytes out (built with the protocol
//! crate's encoders), and the effect on the firmware.

mod crtp_util;

use crtp_util::*;
use swarmdeck_firmware::crtp::{
    CrtpError, DEVICE_TYPE, EXTRA_PARAMS, FIRMWARE_VERSION, LOG_TOC, PROTOCOL_VERSION,
};
use swarmdeck_firmware::{
    Command, CommandError, Firmware, FlightState, ManualInput, MocapPose, PARAM_TABLE, Params,
    PowerSample, Quat, Setpoint as FwSetpoint, TickInput, Vec3, YawSetpoint,
};
use swarmdeck_protocol::commander::{
    Hover, Manual, MetaCommand, Position, Rpyt, Setpoint, VelocityWorld, ZDistance,
};
use swarmdeck_protocol::high_level::{GoTo, HighLevel, HighLevelReply, TakeoffLand};
use swarmdeck_protocol::localization::{Localization, PackedPose, PackedPosition};
use swarmdeck_protocol::log::{
    LogControl, LogControlReply, LogData, LogTocEntry, LogTocReply, LogVariable, TocRequest,
};
use swarmdeck_protocol::param::{
    ParamMiscReply, ParamMiscRequest, ParamReadReply, ParamTocReply, ParamWrite, SetByName,
};
use swarmdeck_protocol::supervisor::{
    SupervisorCommand, SupervisorCommandReply, SupervisorQuery, SupervisorQueryReply, VersionReply,
    VersionRequest,
};
use swarmdeck_protocol::{
    BoundedVec, Downlink, LogType, LogValue, PARAM_FLAG_CORE, PARAM_FLAG_READ_ONLY, ParamType,
    ParamValue, TocCrc, TocName, compress_quat,
};

fn bv<const N: usize>(b: &[u8]) -> BoundedVec<u8, N> {
    BoundedVec::from_slice(b).unwrap()
}

fn log_id(group: &str, name: &str) -> u16 {
    LOG_TOC
        .iter()
        .position(|d| d.group == group && d.name == name)
        .unwrap() as u16
}

fn hl(cmd: HighLevel) -> Vec<u8> {
    up(swarmdeck_protocol::Uplink::HighLevel(cmd))
}

fn hl_reply(command: u8, echo: [u8; 2], errno: u8) -> Vec<u8> {
    down(Downlink::HighLevel(HighLevelReply {
        command,
        echo,
        errno,
    }))
}

fn takeoff2(height_m: f32) -> HighLevel {
    HighLevel::Takeoff(TakeoffLand {
        group_mask: 0,
        height_m,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s: 2.0,
    })
}

fn land2() -> HighLevel {
    HighLevel::Land(TakeoffLand {
        group_mask: 0,
        height_m: 0.0,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s: 2.0,
    })
}

use swarmdeck_protocol::Uplink as U;

// --- link and platform ---------------------------------------------------------------------

#[test]
fn link_source_probe_answers_bitcraze_crazyflie_and_echo_echoes() {
    let mut d = drone();
    let r = ask(&mut d, &up(U::LinkSource(bv(&[0]))));
    assert_eq!(r[0], 0xFD, "port 15 channel 1 with cflib's link bits");
    assert_eq!(&r[1..19], b"Bitcraze Crazyflie");
    assert_eq!(r.len(), 31);
    let echo = up(U::LinkEcho(bv(b"hello")));
    assert_eq!(ask(&mut d, &echo), down(Downlink::LinkEcho(bv(b"hello"))));
    // Sink and null: accepted, no answer.
    d.receive(&up(U::LinkSink(bv(b"x")))).unwrap();
    d.receive(&[0xFF]).unwrap();
    assert!(d.pop_downlink().is_none());
}

#[test]
fn version_channel_answers_protocol_12_firmware_and_device() {
    let mut d = drone();
    assert_eq!(PROTOCOL_VERSION, 12);
    assert_eq!(
        ask(&mut d, &up(U::Version(VersionRequest::ProtocolVersion))),
        down(Downlink::Version(VersionReply::ProtocolVersion(12)))
    );
    assert_eq!(
        ask(&mut d, &up(U::Version(VersionRequest::FirmwareVersion))),
        down(Downlink::Version(VersionReply::FirmwareVersion(bv(
            FIRMWARE_VERSION.as_bytes()
        ))))
    );
    assert_eq!(
        ask(&mut d, &up(U::Version(VersionRequest::DeviceType))),
        down(Downlink::Version(VersionReply::DeviceType(bv(
            DEVICE_TYPE.as_bytes()
        ))))
    );
}

#[test]
fn memory_port_reports_no_memories() {
    let mut d = drone();
    // cflib: header 0x4C (port 4, channel 0, link bits 0b11), GET_NUMBER_OF_MEMS.
    assert_eq!(ask(&mut d, &[0x4C, 0x01]), vec![0x4C, 0x01, 0x00]);
    assert_eq!(d.receive(&[0x4C, 0x02, 0x00]), Err(CrtpError::Unsupported));
}

// --- log -------------------------------------------------------------------------------------

#[test]
fn log_toc_info_and_items() {
    let mut d = drone();
    let crc = LOG_TOC
        .iter()
        .fold(TocCrc::new(), |c, e| {
            // No flags: cflib does not mask the log type byte.
            c.entry(e.ty.code(), e.group.as_bytes(), e.name.as_bytes())
        })
        .finish();
    assert_eq!(
        ask(&mut d, &up(U::LogToc(TocRequest::GetInfo))),
        down(Downlink::LogToc(LogTocReply::Info {
            count: LOG_TOC.len() as u16,
            crc,
            max_blocks: 16,
            max_ops: 128,
        }))
    );
    for (group, name, ty) in [
        ("stateEstimate", "z", LogType::F32),
        ("stateEstimate", "qw", LogType::F32),
        ("pm", "vbat", LogType::F32),
        ("pm", "state", LogType::I8),
        ("supervisor", "info", LogType::U16),
        ("swarmdeck", "fez", LogType::F32),
        ("swarmdeck", "state", LogType::U8),
        ("swarmdeck", "m4", LogType::F32),
    ] {
        let id = log_id(group, name);
        let entry = LogTocEntry::new(ty, 0, TocName::new(group, name).unwrap()).unwrap();
        assert_eq!(
            ask(&mut d, &up(U::LogToc(TocRequest::GetItem { id }))),
            down(Downlink::LogToc(LogTocReply::Item { id, entry })),
            "{group}.{name}"
        );
    }
    assert_eq!(
        ask(
            &mut d,
            &up(U::LogToc(TocRequest::GetItem {
                id: LOG_TOC.len() as u16
            }))
        ),
        down(Downlink::LogToc(LogTocReply::NoItem))
    );
}

fn control_reply(command: u8, block_id: u8, errno: u8) -> Vec<u8> {
    down(Downlink::LogControl(LogControlReply {
        command,
        block_id,
        errno,
    }))
}

#[test]
fn log_block_with_state_estimate_z_emits_at_its_period_with_timestamps() {
    let mut d = drone();
    // cflib's connection: reset first.
    assert_eq!(
        ask(&mut d, &up(U::LogControl(LogControl::Reset))),
        control_reply(5, 0, 0)
    );
    let z = log_id("stateEstimate", "z");
    let create = LogControl::CreateBlock {
        block_id: 0,
        variables: BoundedVec::from_slice(&[LogVariable::new(z, LogType::F32)]).unwrap(),
    };
    assert_eq!(
        ask(&mut d, &up(U::LogControl(create))),
        control_reply(6, 0, 0)
    );
    // START_BLOCK (cflib): period in 10 ms units: 100 ms.
    let start = LogControl::StartBlock {
        block_id: 0,
        period_10ms: 10,
    };
    assert_eq!(
        ask(&mut d, &up(U::LogControl(start))),
        control_reply(3, 0, 0)
    );
    // One second of ticks with the pose at z = 0.3: ten packets at 100, 200, ... ms.
    let mut got = Vec::new();
    for _ in 0..500 {
        d.receive(&pose_packet([0.0, 0.0, 0.3])).unwrap();
        d.tick(at_rest(), PowerSample::default());
        while let Some(p) = d.pop_downlink() {
            let Downlink::LogData(data) = Downlink::decode(&p).unwrap() else {
                panic!("not log data: {p:?}");
            };
            // On the ground the estimate is the last pose.
            let z_now = 0.3f32;
            got.push((data.timestamp_ms, data.clone_values(), z_now));
            assert_eq!(data.timestamp_ms, d.clock_ms());
            assert_eq!(
                wire(&p),
                down(Downlink::LogData(LogData {
                    block_id: 0,
                    timestamp_ms: d.clock_ms(),
                    values: bv(&z_now.to_le_bytes()),
                }))
            );
        }
    }
    let stamps: Vec<u32> = got.iter().map(|g| g.0).collect();
    assert_eq!(stamps, (1..=10).map(|i| i * 100).collect::<Vec<_>>());
    let mut out = [LogValue::U8(0)];
    LogValue::decode_block(&[LogType::F32], &got[9].1, &mut out).unwrap();
    assert!(
        matches!(out[0], LogValue::F32(z) if z > 0.2 && z <= 0.3 + 1e-6),
        "{out:?}"
    );

    // START_V2 in ms: 20 ms → 5 packets in the next 100 ms.
    let start = LogControl::StartBlockMs {
        block_id: 0,
        period_ms: 20,
    };
    assert_eq!(
        ask(&mut d, &up(U::LogControl(start))),
        control_reply(8, 0, 0)
    );
    ticks(&mut d, 50);
    assert_eq!(drain(&mut d).len(), 5);
    // Stop: silence.
    let stop = LogControl::StopBlock { block_id: 0 };
    assert_eq!(
        ask(&mut d, &up(U::LogControl(stop))),
        control_reply(4, 0, 0)
    );
    ticks(&mut d, 100);
    assert!(drain(&mut d).is_empty());
}

trait Values {
    fn clone_values(&self) -> Vec<u8>;
}
impl Values for LogData {
    fn clone_values(&self) -> Vec<u8> {
        self.values.to_vec()
    }
}

#[test]
fn log_values_are_converted_to_the_requested_type() {
    let mut d = drone();
    let state = log_id("swarmdeck", "state");
    let vbat = log_id("pm", "vbatMV");
    let sup = log_id("supervisor", "info");
    let create = LogControl::CreateBlock {
        block_id: 7,
        variables: BoundedVec::from_slice(&[
            // Stored u8, fetched as float.
            LogVariable::new(state, LogType::F32),
            LogVariable::new(vbat, LogType::U16),
            LogVariable::new(sup, LogType::U16),
            // Stored float, fetched as half float.
            LogVariable::new(log_id("stateEstimate", "qw"), LogType::Fp16),
        ])
        .unwrap(),
    };
    assert_eq!(
        ask(&mut d, &up(U::LogControl(create))),
        control_reply(6, 7, 0)
    );
    let start = LogControl::StartBlockMs {
        block_id: 7,
        period_ms: 10,
    };
    ask(&mut d, &up(U::LogControl(start)));
    ticks(&mut d, 5);
    let p = d.pop_downlink().unwrap();
    let Downlink::LogData(data) = Downlink::decode(&p).unwrap() else {
        panic!()
    };
    let mut out = [LogValue::U8(0); 4];
    LogValue::decode_block(
        &[LogType::F32, LogType::U16, LogType::U16, LogType::Fp16],
        &data.values,
        &mut out,
    )
    .unwrap();
    let t = d.firmware().telemetry();
    assert_eq!(out[0], LogValue::F32(0.0), "idle");
    assert_eq!(out[1], LogValue::U16((t.battery_v * 1000.0) as u16));
    assert_eq!(out[2], LogValue::U16(d.supervisor_bits()));
    assert_eq!(out[3], LogValue::Fp16(0x3C00), "qw = 1 at rest");
}

#[test]
fn log_control_errors_follow_the_stock() {
    let mut d = drone();
    let z = log_id("stateEstimate", "z");
    let vars = |n: usize, id: u16| {
        BoundedVec::from_slice(&vec![LogVariable::new(id, LogType::F32); n]).unwrap()
    };
    let create = |id, v| {
        up(U::LogControl(LogControl::CreateBlock {
            block_id: id,
            variables: v,
        }))
    };
    assert_eq!(ask(&mut d, &create(1, vars(6, z))), control_reply(6, 1, 0));
    // Exists.
    drain(&mut d);
    assert_eq!(
        d.receive(&create(1, vars(1, z))),
        Err(CrtpError::Log { errno: 17 })
    );
    assert_eq!(drain(&mut d), vec![control_reply(6, 1, 17)]);
    // 6 floats = 24 bytes; one more float is too big, nothing appended.
    let append = |v| {
        up(U::LogControl(LogControl::AppendBlock {
            block_id: 1,
            variables: v,
        }))
    };
    assert_eq!(
        d.receive(&append(vars(1, z))),
        Err(CrtpError::Log { errno: 7 })
    );
    drain(&mut d);
    let half = BoundedVec::from_slice(&[LogVariable::new(z, LogType::U16)]).unwrap();
    assert_eq!(ask(&mut d, &append(half)), control_reply(7, 1, 0));
    // Unknown variable, unknown block.
    assert_eq!(
        d.receive(&create(2, vars(1, 9999))),
        Err(CrtpError::Log { errno: 2 })
    );
    let start = up(U::LogControl(LogControl::StartBlock {
        block_id: 9,
        period_10ms: 10,
    }));
    assert_eq!(d.receive(&start), Err(CrtpError::Log { errno: 2 }));
    // 16 blocks at most.
    for id in 2..17 {
        d.receive(&create(id, vars(1, z))).unwrap();
    }
    assert_eq!(
        d.receive(&create(17, vars(1, z))),
        Err(CrtpError::Log { errno: 12 })
    );
    // Delete frees a slot.
    d.receive(&up(U::LogControl(LogControl::DeleteBlock { block_id: 16 })))
        .unwrap();
    d.receive(&create(17, vars(1, z))).unwrap();
}

// --- param -----------------------------------------------------------------------------------

fn param_count() -> usize {
    PARAM_TABLE.len() + EXTRA_PARAMS.len()
}

fn extra_id(group: &str, name: &str) -> u16 {
    (PARAM_TABLE.len()
        + EXTRA_PARAMS
            .iter()
            .position(|e| e.group == group && e.name == name)
            .unwrap()) as u16
}

#[test]
fn param_toc_info_and_items() {
    let mut d = drone();
    let mut crc = TocCrc::new();
    for p in PARAM_TABLE {
        let (g, n) = p.name.split_once('.').unwrap();
        crc = crc.entry(PARAM_FLAG_CORE | 0x06, g.as_bytes(), n.as_bytes());
    }
    for e in EXTRA_PARAMS {
        let ro = if e.read_only { PARAM_FLAG_READ_ONLY } else { 0 };
        crc = crc.entry(
            PARAM_FLAG_CORE | ro | e.ty.code(),
            e.group.as_bytes(),
            e.name.as_bytes(),
        );
    }
    assert_eq!(
        ask(&mut d, &up(U::ParamToc(TocRequest::GetInfo))),
        down(Downlink::ParamToc(ParamTocReply::Info {
            count: param_count() as u16,
            crc: crc.finish(),
        }))
    );
    let id = Params::index_of("pos.kpXY").unwrap() as u16;
    let entry = swarmdeck_protocol::param::ParamTocEntry::new(
        ParamType::F32,
        PARAM_FLAG_CORE,
        TocName::new("pos", "kpXY").unwrap(),
    )
    .unwrap();
    assert_eq!(
        ask(&mut d, &up(U::ParamToc(TocRequest::GetItem { id }))),
        down(Downlink::ParamToc(ParamTocReply::Item { id, entry }))
    );
    let id = extra_id("stabilizer", "estimator");
    let entry = swarmdeck_protocol::param::ParamTocEntry::new(
        ParamType::U8,
        PARAM_FLAG_CORE | PARAM_FLAG_READ_ONLY,
        TocName::new("stabilizer", "estimator").unwrap(),
    )
    .unwrap();
    assert_eq!(
        ask(&mut d, &up(U::ParamToc(TocRequest::GetItem { id }))),
        down(Downlink::ParamToc(ParamTocReply::Item { id, entry }))
    );
    assert_eq!(
        ask(
            &mut d,
            &up(U::ParamToc(TocRequest::GetItem {
                id: param_count() as u16
            }))
        ),
        down(Downlink::ParamToc(ParamTocReply::NoItem))
    );
}

fn read_reply(id: u16, status: u8, value: &[u8]) -> Vec<u8> {
    down(Downlink::ParamRead(ParamReadReply {
        id,
        status,
        value: bv(value),
    }))
}

#[test]
fn param_read_write_change_the_firmware_gain() {
    let mut d = drone();
    let id = Params::index_of("pos.kpXY").unwrap() as u16;
    let kp = Params::full().pos_kp_xy;
    assert_eq!(
        ask(&mut d, &up(U::ParamRead { id })),
        read_reply(id, 0, &kp.to_le_bytes())
    );
    // Write 2.5: echoed, and the firmware's gain changed.
    let w = ParamWrite::new(id, ParamValue::F32(2.5));
    assert_eq!(
        ask(&mut d, &up(U::ParamWrite(w))),
        down(Downlink::ParamWrite(w))
    );
    assert_eq!(d.firmware().params().pos_kp_xy, 2.5);
    // Out of range: refused, the stored value echoed.
    drain(&mut d);
    let w = ParamWrite::new(id, ParamValue::F32(1e9));
    assert_eq!(
        d.receive(&up(U::ParamWrite(w))),
        Err(CrtpError::Param(swarmdeck_firmware::ParamError::OutOfRange))
    );
    assert_eq!(
        drain(&mut d),
        vec![down(Downlink::ParamWrite(ParamWrite::new(
            id,
            ParamValue::F32(2.5)
        )))]
    );
    assert_eq!(d.firmware().params().pos_kp_xy, 2.5);
    // Wrong size for a float: malformed, no answer.
    let w = ParamWrite {
        id,
        value: bv(&[1, 2]),
    };
    assert!(matches!(
        d.receive(&up(U::ParamWrite(w))),
        Err(CrtpError::Decode(_))
    ));
    assert!(drain(&mut d).is_empty());
    // Unknown id: read says ENOENT.
    let bad = param_count() as u16;
    assert_eq!(
        d.receive(&up(U::ParamRead { id: bad })),
        Err(CrtpError::Param(swarmdeck_firmware::ParamError::Unknown))
    );
    assert_eq!(drain(&mut d), vec![read_reply(bad, 2, &[])]);
}

/// What the stock PC client (cfclient) reads and writes: it writes `commander.enHighLevel = 1`
/// before each take-off (a no-op kept and echoed, as the stock), and offers command-based
/// flight only when a positioning deck flag is 1 (`deck.bcFlow2` stands for the motion
/// capture, see `docs/crtp-variables.md`); the other deck flags read 0 and are read-only.
#[test]
fn cfclient_writes_en_high_level_and_reads_the_deck_flags() {
    let mut d = drone();
    let en = extra_id("commander", "enHighLevel");
    let w = ParamWrite::new(en, ParamValue::U8(1));
    assert_eq!(
        ask(&mut d, &up(U::ParamWrite(w))),
        down(Downlink::ParamWrite(w))
    );
    let w = ParamWrite::new(en, ParamValue::U8(0));
    ask(&mut d, &up(U::ParamWrite(w)));
    assert_eq!(
        ask(&mut d, &up(U::ParamRead { id: en })),
        read_reply(en, 0, &[0])
    );
    for (name, fitted) in [
        ("bcFlow2", 1),
        ("bcFlow", 0),
        ("bcLighthouse4", 0),
        ("bcLoco", 0),
        ("bcDWM1000", 0),
        ("bcZRanger", 0),
        ("bcZRanger2", 0),
        ("bcLedRing", 0),
        ("bcColorLedBot", 0),
        ("bcColorLedTop", 0),
    ] {
        let id = extra_id("deck", name);
        assert_eq!(
            ask(&mut d, &up(U::ParamRead { id })),
            read_reply(id, 0, &[fitted]),
            "deck.{name}"
        );
        let w = ParamWrite::new(id, ParamValue::U8(1 - fitted));
        assert_eq!(d.receive(&up(U::ParamWrite(w))), Err(CrtpError::ReadOnly));
    }
    assert!(drain(&mut d).is_empty(), "read-only: no answer");
}

#[test]
fn stock_params_group_mask_is_writable_and_the_others_read_only() {
    let mut d = drone();
    let gm = extra_id("hlCommander", "groupmask");
    assert_eq!(
        ask(&mut d, &up(U::ParamRead { id: gm })),
        read_reply(gm, 0, &[0])
    );
    let w = ParamWrite::new(gm, ParamValue::U8(0b10));
    assert_eq!(
        ask(&mut d, &up(U::ParamWrite(w))),
        down(Downlink::ParamWrite(w))
    );
    assert_eq!(d.group_mask(), 0b10);
    let en = extra_id("commander", "enHighLevel");
    assert_eq!(
        ask(&mut d, &up(U::ParamRead { id: en })),
        read_reply(en, 0, &[1])
    );
    let est = extra_id("stabilizer", "estimator");
    let w = ParamWrite::new(est, ParamValue::U8(2));
    assert_eq!(d.receive(&up(U::ParamWrite(w))), Err(CrtpError::ReadOnly));
    assert!(drain(&mut d).is_empty(), "read-only: no answer");
    let sd = extra_id("locSrv", "extPosStdDev");
    assert_eq!(
        ask(&mut d, &up(U::ParamRead { id: sd })),
        read_reply(sd, 0, &0.01f32.to_le_bytes())
    );
}

fn set_by_name(group: &str, name: &str, v: ParamValue) -> (Vec<u8>, TocName) {
    let n = TocName::new(group, name).unwrap();
    let req = ParamMiscRequest::SetByName(SetByName::new(n, v).unwrap());
    (up(U::ParamMisc(req)), n)
}

#[test]
fn set_by_name_sets_and_answers_with_errno() {
    let mut d = drone();
    let (req, name) = set_by_name("pos", "kpZ", ParamValue::F32(4.0));
    assert_eq!(
        ask(&mut d, &req),
        down(Downlink::ParamMisc(ParamMiscReply::SetByName {
            name,
            errno: 0
        }))
    );
    assert_eq!(d.firmware().params().pos_kp_z, 4.0);
    let before = *d.firmware().params();
    for (group, pname, v, errno) in [
        ("pos", "kpZ", ParamValue::F32(1e9), 34),
        ("pos", "kpZ", ParamValue::U8(4), 22),
        ("no", "such", ParamValue::F32(1.0), 2),
        ("stabilizer", "estimator", ParamValue::U8(2), 13),
    ] {
        let (req, name) = set_by_name(group, pname, v);
        drain(&mut d);
        assert!(d.receive(&req).is_err());
        assert_eq!(
            drain(&mut d),
            vec![down(Downlink::ParamMisc(ParamMiscReply::SetByName {
                name,
                errno
            }))],
            "{group}.{pname}"
        );
    }
    assert_eq!(*d.firmware().params(), before);
    let (req, _) = set_by_name("hlCommander", "groupmask", ParamValue::U8(3));
    d.receive(&req).unwrap();
    assert_eq!(d.group_mask(), 3);
}

// --- high-level commander --------------------------------------------------------------------

#[test]
fn hl_takeoff_via_crtp_starts_the_take_off_and_land_lands() {
    let mut d = drone();
    ticks_with_pose(&mut d, 50, [0.0, 0.0, 0.0]);
    let req = hl(takeoff2(0.5));
    // Reply: command, first two payload bytes (group mask, first height byte), errno 0.
    assert_eq!(ask(&mut d, &req), hl_reply(7, [req[2], req[3]], 0));
    ticks_with_pose(&mut d, 10, [0.0, 0.0, 0.0]);
    assert_eq!(d.firmware().state(), FlightState::TakingOff);
    let req = hl(land2());
    assert_eq!(ask(&mut d, &req), hl_reply(8, [req[2], req[3]], 0));
    assert_eq!(d.firmware().state(), FlightState::Landing);
}

#[test]
fn hl_takeoff_height_is_absolute_and_refusals_carry_an_errno() {
    let mut d = drone();
    // No pose yet: EAGAIN.
    let req = hl(takeoff2(0.5));
    assert_eq!(
        d.receive(&req),
        Err(CrtpError::Command(CommandError::NoPose))
    );
    assert_eq!(drain(&mut d), vec![hl_reply(7, [req[2], req[3]], 11)]);
    // Standing at z = 0.4: a take-off "to 0.5 m" is a 0.1 m climb; to 0.42 m is too small.
    ticks_with_pose(&mut d, 50, [0.0, 0.0, 0.4]);
    let req = hl(takeoff2(0.42));
    assert_eq!(
        d.receive(&req),
        Err(CrtpError::Command(CommandError::OutOfRange))
    );
    assert_eq!(drain(&mut d), vec![hl_reply(7, [req[2], req[3]], 22)]);
    assert_eq!(d.firmware().state(), FlightState::Idle);
    // Unknown command: ENOEXEC.
    assert!(d.receive(&[0x8C, 0x63, 0x00]).is_err());
    assert_eq!(drain(&mut d), vec![hl_reply(0x63, [0, 0], 8)]);
    // Trajectories: not here.
    let traj = hl(HighLevel::Spiral(swarmdeck_protocol::high_level::Spiral {
        group_mask: 0,
        sideways: false,
        clockwise: false,
        phi_rad: 1.0,
        r0_m: 1.0,
        rf_m: 1.0,
        dz_m: 0.0,
        duration_s: 1.0,
    }));
    assert_eq!(d.receive(&traj), Err(CrtpError::Unsupported));
    assert_eq!(drain(&mut d), vec![hl_reply(11, [0, 0], 8)]);
}

#[test]
fn hl_v1_takeoff_and_land_are_understood() {
    let mut d = drone();
    ticks_with_pose(&mut d, 50, [0.0, 0.0, 0.0]);
    let mut req = vec![0x8C, 1, 0];
    req.extend_from_slice(&0.5f32.to_le_bytes());
    req.extend_from_slice(&2.0f32.to_le_bytes());
    assert_eq!(ask(&mut d, &req), hl_reply(1, [0, req[3]], 0));
    assert_eq!(d.firmware().state(), FlightState::TakingOff);
    req[1] = 2;
    assert_eq!(ask(&mut d, &req), hl_reply(2, [0, req[3]], 0));
    assert_eq!(d.firmware().state(), FlightState::Landing);
    // Truncated: refused, no change.
    assert!(matches!(d.receive(&req[..8]), Err(CrtpError::Decode(_))));
}

#[test]
fn hl_group_mask_selects_the_addressed_drones() {
    let mut d = drone();
    ticks_with_pose(&mut d, 50, [0.0, 0.0, 0.0]);
    let mut t = takeoff2(0.5);
    if let HighLevel::Takeoff(ref mut tl) = t {
        tl.group_mask = 0b100;
    }
    let req = hl(t);
    assert_eq!(ask(&mut d, &req), hl_reply(7, [4, req[3]], 0));
    assert_eq!(d.firmware().state(), FlightState::Idle, "not in group 3");
    d.receive(&hl(HighLevel::SetGroupMask { group_mask: 0b110 }))
        .unwrap();
    d.receive(&req).unwrap();
    assert_eq!(d.firmware().state(), FlightState::TakingOff);
}

#[test]
fn hl_go_to_drives_the_firmware_go_to() {
    let mut d = drone();
    let mut twin = Firmware::new(Params::full());
    let pose = MocapPose {
        position_m: Vec3::ZERO,
        mocap_from_marker: Quat::IDENTITY,
    };
    let step = |d: &mut crtp_util_alias::Drone, twin: &mut Firmware| {
        d.receive(&pose_packet([0.0; 3])).unwrap();
        d.tick(at_rest(), PowerSample::default());
        twin.tick(&TickInput {
            imu: at_rest(),
            power: PowerSample::default(),
            pose: Some(pose),
        });
    };
    for _ in 0..50 {
        step(&mut d, &mut twin);
    }
    d.receive(&hl(takeoff2(0.5))).unwrap();
    twin.command(Command::Takeoff { height_m: 0.5 }).unwrap();
    for _ in 0..20 {
        step(&mut d, &mut twin);
    }
    let go = GoTo {
        group_mask: 0,
        relative: false,
        linear: false,
        pos_m: [1.0, 0.5, 0.8],
        yaw_rad: 0.3,
        duration_s: 2.0,
    };
    d.receive(&hl(HighLevel::GoTo(go))).unwrap();
    twin.command(Command::GoTo {
        position_m: Vec3::new(1.0, 0.5, 0.8),
        yaw_rad: 0.3,
    })
    .unwrap();
    for _ in 0..100 {
        step(&mut d, &mut twin);
    }
    assert_eq!(d.firmware().telemetry(), twin.telemetry());
}

mod crtp_util_alias {
    pub type Drone = swarmdeck_firmware::crtp::CrtpDrone;
}

// --- streamed setpoints ----------------------------------------------------------------------

/// Runs `d` and a bare firmware side by side with the same sensors and poses; `send` gives the
/// packet to the drone and the command to the twin at tick 50.
fn twin_run(packet: Vec<u8>, command: Command, n: usize) -> (crtp_util_alias::Drone, Firmware) {
    let mut d = drone();
    let mut twin = Firmware::new(Params::full());
    let pose = MocapPose {
        position_m: Vec3::new(0.1, 0.2, 0.0),
        mocap_from_marker: Quat::IDENTITY,
    };
    for i in 0..50 + n {
        if i == 50 {
            d.receive(&packet).unwrap();
            twin.command(command).unwrap();
        }
        d.receive(&pose_packet([0.1, 0.2, 0.0])).unwrap();
        d.tick(at_rest(), PowerSample::default());
        twin.tick(&TickInput {
            imu: at_rest(),
            power: PowerSample::default(),
            pose: Some(pose),
        });
    }
    (d, twin)
}

#[test]
fn a_streamed_position_setpoint_reaches_firmware_command() {
    let sp = Setpoint::Position(Position {
        pos_m: [1.0, 2.0, 0.5],
        yaw_deg: 90.0,
    });
    let (d, twin) = twin_run(
        up(U::Setpoint(sp)),
        Command::Setpoint(FwSetpoint::position(
            Vec3::new(1.0, 2.0, 0.5),
            90f32.to_radians(),
        )),
        100,
    );
    assert_eq!(d.firmware().state(), FlightState::Flying);
    assert_eq!(d.firmware().telemetry(), twin.telemetry());
}

#[test]
fn velocity_and_hover_setpoints_become_position_references_with_feed_forward() {
    // The first packet of a velocity stream starts at the position estimate.
    let v = Setpoint::VelocityWorld(VelocityWorld {
        vel_m_s: [0.2, 0.0, 0.1],
        yaw_rate_deg_s: 10.0,
    });
    let mut d = drone();
    ticks_with_pose(&mut d, 50, [0.1, 0.2, 0.0]);
    // On the ground: the last pose.
    let start = Vec3::new(0.1, 0.2, 0.0);
    let twin_cmd = |d: &mut crtp_util_alias::Drone, bytes: Vec<u8>| {
        d.receive(&bytes).unwrap();
    };
    twin_cmd(&mut d, up(U::Setpoint(v)));
    assert_eq!(d.firmware().state(), FlightState::Flying);
    ticks_with_pose(&mut d, 50, [0.1, 0.2, 0.0]);
    // 100 ms later the next packet moves the reference by v·0.1 s.
    twin_cmd(&mut d, up(U::Setpoint(v)));
    ticks_with_pose(&mut d, 5, [0.1, 0.2, 0.0]);
    let sp = d.firmware().telemetry().setpoint_raw_m;
    assert!(
        (sp.x - (start.x + 0.02)).abs() < 1e-5,
        "{sp:?} from {start:?}"
    );
    assert!((sp.z - (start.z + 0.01)).abs() < 1e-5);

    // Legacy id 1: the yaw rate sign is flipped (cflib sends −yawrate there).
    let legacy = Setpoint::VelocityWorldLegacy(VelocityWorld {
        vel_m_s: [0.0; 3],
        yaw_rate_deg_s: -10.0,
    });
    let modern = Setpoint::VelocityWorld(VelocityWorld {
        vel_m_s: [0.0; 3],
        yaw_rate_deg_s: 10.0,
    });
    let mut a = drone();
    let mut b = drone();
    for (x, s) in [(&mut a, legacy), (&mut b, modern)] {
        ticks_with_pose(x, 50, [0.0; 3]);
        x.receive(&up(U::Setpoint(s))).unwrap();
        ticks_with_pose(x, 100, [0.0; 3]);
    }
    assert_eq!(a.firmware().telemetry(), b.firmware().telemetry());

    // Hover: body velocity and an absolute height.
    let h = Setpoint::Hover(Hover {
        vx_body_m_s: 0.0,
        vy_body_m_s: 0.0,
        yaw_rate_deg_s: 0.0,
        z_m: 0.7,
    });
    let mut d = drone();
    ticks_with_pose(&mut d, 50, [0.0; 3]);
    d.receive(&up(U::Setpoint(h))).unwrap();
    ticks_with_pose(&mut d, 5, [0.0; 3]);
    assert_eq!(d.firmware().telemetry().setpoint_raw_m.z, 0.7);
}

#[test]
fn full_state_setpoint_maps_position_velocity_acceleration_and_yaw() {
    let yaw = 0.5f32;
    let q = [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()];
    let fs = swarmdeck_protocol::commander::FullState {
        pos_mm: [500, -250, 800],
        vel_mm_s: [100, 0, 0],
        acc_mm_s2: [0, 50, 0],
        quat: compress_quat(q),
        rate_mrad_s: [0, 0, 0],
    };
    let [x, y, z, w] = swarmdeck_protocol::decompress_quat(fs.quat);
    let yaw_sent = Quat::new(w, x, y, z).to_euler_zyx().2;
    let (d, twin) = twin_run(
        up(U::Setpoint(Setpoint::FullState(fs))),
        Command::Setpoint(FwSetpoint {
            position_m: Vec3::new(0.5, -0.25, 0.8),
            velocity_m_s: Vec3::new(0.1, 0.0, 0.0),
            acceleration_m_s2: Vec3::new(0.0, 0.05, 0.0),
            yaw: YawSetpoint::Angle(yaw_sent),
        }),
        50,
    );
    assert_eq!(d.firmware().telemetry(), twin.telemetry());
}

#[test]
fn legacy_rpyt_and_manual_map_with_the_stock_sign_quirks() {
    // cflib send_setpoint(roll 5, pitch 3, yawrate 20, thrust 0): wire pitch −3, the firmware
    // uses −yawrate.
    let rpyt = Rpyt::from_client(5.0, 3.0, 20.0, 0);
    let (d, twin) = twin_run(
        up(U::Rpyt(rpyt)),
        Command::Manual(ManualInput {
            roll_deg: 5.0,
            pitch_deg: 3.0,
            yaw_rate_deg_s: -20.0,
            thrust: 0,
        }),
        50,
    );
    assert_eq!(d.firmware().telemetry(), twin.telemetry());
    // Thrust below 1000 counts as zero (and unlocks), above 60000 is clamped.
    let rpyt = Rpyt::from_client(0.0, 0.0, 0.0, 999);
    let (d, twin) = twin_run(
        up(U::Rpyt(rpyt)),
        Command::Manual(ManualInput {
            roll_deg: 0.0,
            pitch_deg: 0.0,
            yaw_rate_deg_s: 0.0,
            thrust: 0,
        }),
        20,
    );
    assert_eq!(d.firmware().telemetry(), twin.telemetry());
    // Manual (type 11): cflib sends −pitch; yaw rate as is.
    let m = Manual::from_client(2.0, 4.0, 30.0, 0.0, false);
    let (d, twin) = twin_run(
        up(U::Setpoint(Setpoint::Manual(m))),
        Command::Manual(ManualInput {
            roll_deg: 2.0,
            pitch_deg: 4.0,
            yaw_rate_deg_s: 30.0,
            thrust: 10001,
        }),
        20,
    );
    assert_eq!(d.firmware().telemetry(), twin.telemetry());
    // Rate mode and attitude + height modes do not exist in this control law.
    let mut d = drone();
    let m = Manual::from_client(2.0, 4.0, 30.0, 0.0, true);
    assert_eq!(
        d.receive(&up(U::Setpoint(Setpoint::Manual(m)))),
        Err(CrtpError::Unsupported)
    );
    let zd = Setpoint::ZDistance(ZDistance {
        roll_deg: 0.0,
        pitch_deg: 0.0,
        yaw_rate_deg_s: 0.0,
        z_m: 0.5,
    });
    assert_eq!(d.receive(&up(U::Setpoint(zd))), Err(CrtpError::Unsupported));
}

#[test]
fn streams_hold_priority_until_notify_setpoint_stop() {
    let mut d = drone();
    ticks_with_pose(&mut d, 50, [0.0; 3]);
    d.receive(&hl(takeoff2(0.5))).unwrap();
    ticks_with_pose(&mut d, 20, [0.0; 3]);
    let sp = up(U::Setpoint(Setpoint::Position(Position {
        pos_m: [0.0, 0.0, 0.5],
        yaw_deg: 0.0,
    })));
    d.receive(&sp).unwrap();
    ticks_with_pose(&mut d, 20, [0.0; 3]);
    // HL land while streaming: EBUSY, nothing changes.
    drain(&mut d);
    let req = hl(land2());
    assert_eq!(d.receive(&req), Err(CrtpError::Busy));
    assert_eq!(drain(&mut d), vec![hl_reply(8, [req[2], req[3]], 16)]);
    assert_eq!(d.firmware().state(), FlightState::Flying);
    // Notify stop: control back to the onboard commander (hold), then land is taken.
    let stop = up(U::Meta(MetaCommand::NotifySetpointsStop {
        remain_valid_ms: 0,
    }));
    d.receive(&stop).unwrap();
    assert_eq!(d.supervisor_bits() & (1 << 8), 1 << 8, "hlControlActive");
    d.receive(&req).unwrap();
    assert_eq!(d.firmware().state(), FlightState::Landing);
}

#[test]
fn stop_setpoint_cuts_the_motors_without_latching() {
    let mut d = drone();
    ticks_with_pose(&mut d, 50, [0.0; 3]);
    d.receive(&hl(takeoff2(0.5))).unwrap();
    ticks_with_pose(&mut d, 20, [0.0; 3]);
    d.receive(&up(U::Setpoint(Setpoint::Stop))).unwrap();
    assert_eq!(d.firmware().state(), FlightState::Idle);
    ticks_with_pose(&mut d, 2, [0.0; 3]);
    assert_eq!(d.firmware().telemetry().motor_pwm, [0; 4]);
    d.receive(&hl(takeoff2(0.5))).unwrap();
    assert_eq!(d.firmware().state(), FlightState::TakingOff);
}

// --- localization ----------------------------------------------------------------------------

#[test]
fn ext_pose_reaches_the_estimator_on_the_next_tick() {
    let q = Quat::from_yaw(0.4);
    let mut d = drone();
    let mut twin = Firmware::new(Params::full());
    for i in 0..200 {
        let p = [0.01 * i as f32, 0.5, 0.2];
        let pkt = up(U::Localization(Localization::ExtPose {
            pos_m: p,
            quat_xyzw: [q.x, q.y, q.z, q.w],
        }));
        d.receive(&pkt).unwrap();
        d.tick(at_rest(), PowerSample::default());
        twin.tick(&TickInput {
            imu: at_rest(),
            power: PowerSample::default(),
            pose: Some(MocapPose {
                position_m: Vec3::from_array(p),
                mocap_from_marker: q,
            }),
        });
    }
    assert_eq!(d.firmware().telemetry(), twin.telemetry());
    // Motors on: the position filter starts from the last pose.
    d.receive(&hl(takeoff2(0.5))).unwrap();
    d.tick(at_rest(), PowerSample::default());
    assert!((d.firmware().telemetry().position_m.y - 0.5).abs() < 1e-3);
}

#[test]
fn packed_poses_and_positions_are_taken_only_for_this_drones_id() {
    let q = Quat::from_yaw(-0.3);
    let qc = compress_quat([q.x, q.y, q.z, q.w]);
    let [x, y, z, w] = swarmdeck_protocol::decompress_quat(qc);
    let q_sent = Quat::new(w, x, y, z);
    let item = |id| PackedPose {
        id,
        pos_mm: [100, -200, 300],
        quat: qc,
    };
    let mut d = drone();
    let mut twin = Firmware::new(Params::full());
    for _ in 0..100 {
        // Ours second in the packet, someone else's first.
        let pkt = up(U::Localization(Localization::ExtPosePacked(
            BoundedVec::from_slice(&[item(ID.wrapping_add(1)), item(ID)]).unwrap(),
        )));
        d.receive(&pkt).unwrap();
        d.tick(at_rest(), PowerSample::default());
        twin.tick(&TickInput {
            imu: at_rest(),
            power: PowerSample::default(),
            pose: Some(MocapPose {
                position_m: Vec3::new(0.1, -0.2, 0.3),
                mocap_from_marker: q_sent,
            }),
        });
    }
    assert_eq!(d.firmware().telemetry(), twin.telemetry());

    // Another drone's only: no pose.
    let mut d = drone();
    let pkt = up(U::Localization(Localization::ExtPosePacked(
        BoundedVec::from_slice(&[item(3)]).unwrap(),
    )));
    d.receive(&pkt).unwrap();
    d.tick(at_rest(), PowerSample::default());
    assert_eq!(d.firmware().telemetry().pose_age_ticks, u16::MAX);

    // Packed positions (and ext position): position with the AHRS's own attitude.
    let mut d = drone();
    for _ in 0..100 {
        let pkt = up(U::Localization(Localization::ExtPositionPacked(
            BoundedVec::from_slice(&[
                PackedPosition {
                    id: 1,
                    pos_mm: [0, 0, 0],
                },
                PackedPosition {
                    id: ID,
                    pos_mm: [400, 0, 0],
                },
            ])
            .unwrap(),
        )));
        d.receive(&pkt).unwrap();
        d.tick(at_rest(), PowerSample::default());
    }
    assert_eq!(d.firmware().telemetry().pose_age_ticks, 0);
    d.receive(&hl(takeoff2(0.5))).unwrap();
    d.tick(at_rest(), PowerSample::default());
    let t = d.firmware().telemetry();
    assert!((t.position_m.x - 0.4).abs() < 1e-3, "{t:?}");
    let mut d = drone();
    d.receive(&up(U::Localization(Localization::ExtPosition {
        pos_m: [0.0, 0.3, 0.0],
    })))
    .unwrap();
    d.tick(at_rest(), PowerSample::default());
    assert_eq!(d.firmware().telemetry().pose_age_ticks, 0);
    // The radio id is configurable.
    d.set_radio_id(3);
    assert_eq!(d.radio_id(), 3);
}

#[test]
fn a_nan_pose_is_refused() {
    let mut d = drone();
    let pkt = up(U::Localization(Localization::ExtPose {
        pos_m: [f32::NAN, 0.0, 0.0],
        quat_xyzw: [0.0, 0.0, 0.0, 1.0],
    }));
    assert_eq!(d.receive(&pkt), Err(CrtpError::InvalidValue));
    let pkt = up(U::Localization(Localization::ExtPose {
        pos_m: [0.0; 3],
        quat_xyzw: [0.0; 4],
    }));
    assert_eq!(d.receive(&pkt), Err(CrtpError::InvalidValue));
    d.tick(at_rest(), PowerSample::default());
    assert_eq!(d.firmware().telemetry().pose_age_ticks, u16::MAX);
}

// --- supervisor ------------------------------------------------------------------------------

#[test]
fn supervisor_queries_arming_emergency_stop_and_recovery() {
    let mut d = drone();
    ticks_with_pose(&mut d, 10, [0.0; 3]);
    // canBeArmed, isArmed, isAutoArmed, canFly, hlControlDisabled.
    let idle = 0b100_0000_1111;
    assert_eq!(d.supervisor_bits(), idle);
    assert_eq!(
        ask(&mut d, &up(U::SupervisorQuery(SupervisorQuery::Bitfield))),
        down(Downlink::SupervisorQuery(SupervisorQueryReply::Bitfield(
            idle
        )))
    );
    assert_eq!(
        ask(&mut d, &up(U::SupervisorQuery(SupervisorQuery::IsFlying))),
        down(Downlink::SupervisorQuery(SupervisorQueryReply::Flag {
            query: SupervisorQuery::IsFlying,
            value: false
        }))
    );
    // Disarm: take-off refused with EPERM.
    assert_eq!(
        ask(&mut d, &up(U::Supervisor(SupervisorCommand::Arm(false)))),
        down(Downlink::Supervisor(SupervisorCommandReply::Arm {
            success: true,
            is_armed: false
        }))
    );
    let req = hl(takeoff2(0.5));
    assert_eq!(d.receive(&req), Err(CrtpError::NotArmed));
    assert_eq!(drain(&mut d), vec![hl_reply(7, [req[2], req[3]], 1)]);
    ask(&mut d, &up(U::Supervisor(SupervisorCommand::Arm(true))));
    d.receive(&req).unwrap();
    ticks_with_pose(&mut d, 10, [0.0; 3]);
    assert_ne!(d.supervisor_bits() & (1 << 4), 0, "isFlying");
    assert_ne!(d.supervisor_bits() & (1 << 8), 0, "hlControlActive");
    // Emergency stop: no reply, locked.
    drain(&mut d);
    d.receive(&up(U::Supervisor(SupervisorCommand::EmergencyStop)))
        .unwrap();
    assert!(drain(&mut d).is_empty());
    assert_eq!(d.firmware().state(), FlightState::EmergencyStop);
    assert_ne!(d.supervisor_bits() & (1 << 6), 0, "isLocked");
    assert_eq!(
        ask(&mut d, &up(U::Supervisor(SupervisorCommand::Recover))),
        down(Downlink::Supervisor(SupervisorCommandReply::Recover {
            success: true,
            is_recovered: true
        }))
    );
    assert_eq!(d.firmware().state(), FlightState::Idle);
}

#[test]
fn emergency_stop_watchdog_cuts_after_one_second_without_keep_alive() {
    let mut d = drone();
    ticks_with_pose(&mut d, 50, [0.0; 3]);
    d.receive(&hl(takeoff2(0.5))).unwrap();
    let keep_alive = up(U::Supervisor(SupervisorCommand::EmergencyStopWatchdog));
    for _ in 0..10 {
        d.receive(&keep_alive).unwrap();
        ticks_with_pose(&mut d, 400, [0.0; 3]);
    }
    assert_ne!(d.firmware().state(), FlightState::EmergencyStop);
    ticks_with_pose(&mut d, 101, [0.0; 3]);
    assert_eq!(d.firmware().state(), FlightState::EmergencyStop);
}

#[test]
fn downlink_drops_are_counted() {
    let mut d = drone();
    for _ in 0..40 {
        d.receive(&up(U::LinkEcho(bv(b"x")))).unwrap();
    }
    assert_eq!(
        d.downlink_len(),
        swarmdeck_firmware::crtp::DOWNLINK_CAPACITY
    );
    assert_eq!(d.dropped_replies(), 8);
    d.console(b"hello");
    assert_eq!(d.dropped_replies(), 9);
    drain(&mut d);
    d.console(&[b'a'; 45]);
    assert_eq!(drain(&mut d).len(), 2);
    let _ = FwSetpoint::position(Vec3::ZERO, 0.0);
}
