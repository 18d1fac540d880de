//! The one table of (value, bytes) that drives both directions of the codec tests: each value
//! must encode to its bytes, and the bytes must decode to the value. Shared by
//! `codec_table.rs` and `examples/fuzz_decode.rs` (as the seed corpus).

#![allow(dead_code)]

use swarmdeck_protocol::commander::*;
use swarmdeck_protocol::high_level::*;
use swarmdeck_protocol::localization::*;
use swarmdeck_protocol::log::*;
use swarmdeck_protocol::param::*;
use swarmdeck_protocol::supervisor::*;
use swarmdeck_protocol::*;

/// A packet of either direction.
#[derive(Debug, Clone, PartialEq)]
pub enum Case {
    Up(Uplink),
    Down(Downlink),
}

impl Case {
    pub fn encode(&self) -> RawPacket {
        match self {
            Case::Up(p) => p.encode(),
            Case::Down(p) => p.encode(),
        }
    }
}

/// Hex to bytes ("3c 00 ff", spaces ignored).
pub fn hex(s: &str) -> Vec<u8> {
    let digits: Vec<u8> = s.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
    digits
        .chunks(2)
        .map(|pair| u8::from_str_radix(std::str::from_utf8(pair).unwrap(), 16).unwrap())
        .collect()
}

fn b<const N: usize>(bytes: &[u8]) -> BoundedVec<u8, N> {
    BoundedVec::from_slice(bytes).unwrap()
}

fn up(name: &'static str, p: Uplink, bytes: &str) -> (&'static str, Case, Vec<u8>) {
    (name, Case::Up(p), hex(bytes))
}

fn down(name: &'static str, p: Downlink, bytes: &str) -> (&'static str, Case, Vec<u8>) {
    (name, Case::Down(p), hex(bytes))
}

/// Every packet type, with the bytes on the wire (header with link bits 0b11 first). Where a
/// vector has a cflib counterpart its bytes were taken from `cflib_vectors.jsonl`.
#[expect(
    clippy::approx_constant,
    reason = "3.14 is the argument the cflib vector uses"
)]
pub fn cases() -> Vec<(&'static str, Case, Vec<u8>)> {
    let name = |g, n| TocName::new(g, n).unwrap();
    vec![
        // Port 3: cflib send_setpoint(10, -5, 30, 40000) sends pitch +5.
        up(
            "rpyt",
            Uplink::Rpyt(Rpyt::from_client(10.0, -5.0, 30.0, 40000)),
            "3c 00002041 0000a040 0000f041 409c",
        ),
        // Port 7 channel 0.
        up("stop", Uplink::Setpoint(Setpoint::Stop), "7c 00"),
        up(
            "velocity_world",
            Uplink::Setpoint(Setpoint::VelocityWorld(VelocityWorld {
                vel_m_s: [0.5, -0.25, 1.0],
                yaw_rate_deg_s: 45.0,
            })),
            "7c 08 0000003f 000080be 0000803f 00003442",
        ),
        up(
            "velocity_world_legacy",
            Uplink::Setpoint(Setpoint::VelocityWorldLegacy(VelocityWorld {
                vel_m_s: [0.5, -0.25, 1.0],
                yaw_rate_deg_s: -45.0,
            })),
            "7c 01 0000003f 000080be 0000803f 000034c2",
        ),
        up(
            "z_distance",
            Uplink::Setpoint(Setpoint::ZDistance(ZDistance {
                roll_deg: 2.0,
                pitch_deg: -3.0,
                yaw_rate_deg_s: 15.0,
                z_m: 0.75,
            })),
            "7c 09 00000040 000040c0 00007041 0000403f",
        ),
        up(
            "z_distance_legacy",
            Uplink::Setpoint(Setpoint::ZDistanceLegacy(ZDistance {
                roll_deg: 2.0,
                pitch_deg: -3.0,
                yaw_rate_deg_s: -15.0,
                z_m: 0.75,
            })),
            "7c 02 00000040 000040c0 000070c1 0000403f",
        ),
        up(
            "cppm",
            Uplink::Setpoint(Setpoint::Cppm(Cppm {
                roll_us: 1500,
                pitch_us: 1500,
                yaw_us: 1000,
                thrust_us: 2000,
                aux_us: BoundedVec::from_slice(&[1200, 1800]).unwrap(),
            })),
            "7c 03 02 dc05 dc05 e803 d007 b004 0807",
        ),
        up(
            "alt_hold",
            Uplink::Setpoint(Setpoint::AltHold(AltHold {
                roll: 1.0,
                pitch: 2.0,
                yaw_rate_deg_s: 0.0,
                vz_m_s: -0.5,
            })),
            "7c 04 0000803f 00000040 00000000 000000bf",
        ),
        up(
            "hover",
            Uplink::Setpoint(Setpoint::Hover(Hover {
                vx_body_m_s: 0.1,
                vy_body_m_s: 0.2,
                yaw_rate_deg_s: -30.0,
                z_m: 0.5,
            })),
            "7c 0a cdcccc3d cdcc4c3e 0000f0c1 0000003f",
        ),
        up(
            "hover_legacy",
            Uplink::Setpoint(Setpoint::HoverLegacy(Hover {
                vx_body_m_s: 0.1,
                vy_body_m_s: 0.2,
                yaw_rate_deg_s: 30.0,
                z_m: 0.5,
            })),
            "7c 05 cdcccc3d cdcc4c3e 0000f041 0000003f",
        ),
        up(
            "full_state",
            Uplink::Setpoint(Setpoint::FullState(FullState {
                pos_mm: [1000, -500, 750],
                vel_mm_s: [100, 200, -300],
                acc_mm_s2: [0, 0, 9810],
                quat: 0xC000_0115,
                rate_mrad_s: [500, -250, 1000],
            })),
            "7c 06 e803 0cfe ee02 6400 c800 d4fe 0000 0000 5226 150100c0 f401 06ff e803",
        ),
        up(
            "position",
            Uplink::Setpoint(Setpoint::Position(Position {
                pos_m: [1.0, -2.0, 0.5],
                yaw_deg: 90.0,
            })),
            "7c 07 0000803f 000000c0 0000003f 0000b442",
        ),
        up(
            "manual",
            Uplink::Setpoint(Setpoint::Manual(Manual {
                roll: 5.0,
                pitch: -2.0,
                yaw_rate_deg_s: 10.0,
                thrust: 35000,
                rate: false,
            })),
            "7c 0b 0000a040 000000c0 00002041 b888 00",
        ),
        // Port 7 channel 1.
        up(
            "notify_setpoint_stop",
            Uplink::Meta(MetaCommand::NotifySetpointsStop {
                remain_valid_ms: 100,
            }),
            "7d 00 64000000",
        ),
        // Port 6.
        up(
            "ext_pos",
            Uplink::Localization(Localization::ExtPosition {
                pos_m: [1.5, -2.25, 0.125],
            }),
            "6c 0000c03f 000010c0 0000003e",
        ),
        up(
            "ext_pose",
            Uplink::Localization(Localization::ExtPose {
                pos_m: [0.5, 1.0, 1.5],
                quat_xyzw: [0.0, 0.0, 0.382_683_43, 0.923_879_5],
            }),
            "6d 08 0000003f 0000803f 0000c03f 00000000 00000000 15efc33e 5e836c3f",
        ),
        up(
            "loc_emergency_stop",
            Uplink::Localization(Localization::EmergencyStop),
            "6d 03",
        ),
        up(
            "loc_emergency_stop_watchdog",
            Uplink::Localization(Localization::EmergencyStopWatchdog),
            "6d 04",
        ),
        up(
            "ext_pose_packed",
            Uplink::Localization(Localization::ExtPosePacked(
                BoundedVec::from_slice(&[
                    PackedPose {
                        id: 0xE7,
                        pos_mm: [1000, -1000, 500],
                        quat: 0xC000_0000,
                    },
                    PackedPose {
                        id: 0x01,
                        pos_mm: [-1, 0, 32767],
                        quat: 0x4000_0115,
                    },
                ])
                .unwrap(),
            )),
            "6d 09 e7 e803 18fc f401 000000c0 01 ffff 0000 ff7f 15010040",
        ),
        up(
            "ext_pose_packed_empty",
            Uplink::Localization(Localization::ExtPosePacked(BoundedVec::new())),
            "6d 09",
        ),
        up(
            "ext_position_packed",
            Uplink::Localization(Localization::ExtPositionPacked(
                BoundedVec::from_slice(&[
                    PackedPosition {
                        id: 1,
                        pos_mm: [1, 2, 3],
                    },
                    PackedPosition {
                        id: 2,
                        pos_mm: [-1, -2, -3],
                    },
                    PackedPosition {
                        id: 3,
                        pos_mm: [0, 0, 0],
                    },
                    PackedPosition {
                        id: 4,
                        pos_mm: [i16::MIN, i16::MAX, 256],
                    },
                ])
                .unwrap(),
            )),
            "6e 01 0100 0200 0300 02 ffff feff fdff 03 0000 0000 0000 04 0080 ff7f 0001",
        ),
        // Port 8.
        up(
            "hl_takeoff",
            Uplink::HighLevel(HighLevel::Takeoff(TakeoffLand {
                group_mask: 3,
                height_m: 0.5,
                yaw_rad: 1.5,
                use_current_yaw: false,
                duration_s: 2.0,
            })),
            "8c 07 03 0000003f 0000c03f 00 00000040",
        ),
        up(
            "hl_land",
            Uplink::HighLevel(HighLevel::Land(TakeoffLand {
                group_mask: 0,
                height_m: 0.05,
                yaw_rad: 0.0,
                use_current_yaw: true,
                duration_s: 1.0,
            })),
            "8c 08 00 cdcc4c3d 00000000 01 0000803f",
        ),
        up(
            "hl_stop",
            Uplink::HighLevel(HighLevel::Stop { group_mask: 4 }),
            "8c 03 04",
        ),
        up(
            "hl_set_group_mask",
            Uplink::HighLevel(HighLevel::SetGroupMask { group_mask: 0x81 }),
            "8c 00 81",
        ),
        up(
            "hl_go_to",
            Uplink::HighLevel(HighLevel::GoTo(GoTo {
                group_mask: 2,
                relative: true,
                linear: false,
                pos_m: [1.0, 2.0, 0.5],
                yaw_rad: 0.25,
                duration_s: 3.0,
            })),
            "8c 0c 02 01 00 0000803f 00000040 0000003f 0000803e 00004040",
        ),
        up(
            "hl_go_to_v1",
            Uplink::HighLevel(HighLevel::GoToV1(GoTo {
                group_mask: 0,
                relative: true,
                linear: false,
                pos_m: [1.0, 2.0, 0.5],
                yaw_rad: 0.25,
                duration_s: 3.0,
            })),
            "8c 04 00 01 0000803f 00000040 0000003f 0000803e 00004040",
        ),
        up(
            "hl_takeoff_with_velocity",
            Uplink::HighLevel(HighLevel::TakeoffWithVelocity(TakeoffLandVelocity {
                group_mask: 1,
                height_m: 1.0,
                height_is_relative: true,
                yaw_rad: 0.0,
                use_current_yaw: true,
                velocity_m_s: 0.5,
            })),
            "8c 09 01 0000803f 01 00000000 01 0000003f",
        ),
        up(
            "hl_land_with_velocity",
            Uplink::HighLevel(HighLevel::LandWithVelocity(TakeoffLandVelocity {
                group_mask: 0,
                height_m: 0.0,
                height_is_relative: false,
                yaw_rad: -1.0,
                use_current_yaw: false,
                velocity_m_s: 0.25,
            })),
            "8c 0a 00 00000000 00 000080bf 00 0000803e",
        ),
        up(
            "hl_start_trajectory",
            Uplink::HighLevel(HighLevel::StartTrajectory(StartTrajectory {
                group_mask: 1,
                relative_position: true,
                relative_yaw: true,
                reversed: false,
                trajectory_id: 5,
                time_scale: 2.0,
            })),
            "8c 0d 01 01 01 00 05 00000040",
        ),
        up(
            "hl_start_trajectory_v1",
            Uplink::HighLevel(HighLevel::StartTrajectoryV1(StartTrajectory {
                group_mask: 1,
                relative_position: true,
                relative_yaw: true,
                reversed: true,
                trajectory_id: 5,
                time_scale: 2.0,
            })),
            "8c 05 01 01 01 05 00000040",
        ),
        up(
            "hl_define_trajectory",
            Uplink::HighLevel(HighLevel::DefineTrajectory(DefineTrajectory {
                trajectory_id: 3,
                location: 1,
                trajectory_type: 1,
                offset: 132,
                n_pieces: 10,
            })),
            "8c 06 03 01 01 84000000 0a",
        ),
        up(
            "hl_spiral",
            Uplink::HighLevel(HighLevel::Spiral(Spiral {
                group_mask: 0,
                sideways: true,
                clockwise: false,
                phi_rad: 3.14,
                r0_m: 0.5,
                rf_m: 1.0,
                dz_m: 0.25,
                duration_s: 4.0,
            })),
            "8c 0b 00 01 00 c3f54840 0000003f 0000803f 0000803e 00008040",
        ),
        down(
            "hl_reply",
            Downlink::HighLevel(HighLevelReply {
                command: 7,
                echo: [3, 0],
                errno: 0,
            }),
            "8c 07 03 00 00",
        ),
        // Port 9.
        up(
            "sup_query_can_fly",
            Uplink::SupervisorQuery(SupervisorQuery::CanFly),
            "9c 04",
        ),
        up(
            "sup_read_bitfield",
            Uplink::SupervisorQuery(SupervisorQuery::Bitfield),
            "9c 0c",
        ),
        down(
            "sup_reply_can_fly",
            Downlink::SupervisorQuery(SupervisorQueryReply::Flag {
                query: SupervisorQuery::CanFly,
                value: true,
            }),
            "9c 84 01",
        ),
        down(
            "sup_reply_bitfield",
            Downlink::SupervisorQuery(SupervisorQueryReply::Bitfield(0x0413)),
            "9c 8c 1304",
        ),
        up(
            "sup_arm",
            Uplink::Supervisor(SupervisorCommand::Arm(true)),
            "9d 01 01",
        ),
        up(
            "sup_disarm",
            Uplink::Supervisor(SupervisorCommand::Arm(false)),
            "9d 01 00",
        ),
        up(
            "sup_recover",
            Uplink::Supervisor(SupervisorCommand::Recover),
            "9d 02",
        ),
        up(
            "sup_emergency_stop",
            Uplink::Supervisor(SupervisorCommand::EmergencyStop),
            "9d 03",
        ),
        up(
            "sup_emergency_stop_watchdog",
            Uplink::Supervisor(SupervisorCommand::EmergencyStopWatchdog),
            "9d 04",
        ),
        down(
            "sup_arm_reply",
            Downlink::Supervisor(SupervisorCommandReply::Arm {
                success: true,
                is_armed: true,
            }),
            "9d 81 01 01",
        ),
        down(
            "sup_recover_reply",
            Downlink::Supervisor(SupervisorCommandReply::Recover {
                success: false,
                is_recovered: false,
            }),
            "9d 82 00 00",
        ),
        // Port 13.
        up(
            "platform_cont_wave",
            Uplink::Platform(PlatformCommand::SetContinuousWave(true)),
            "dc 00 01",
        ),
        up(
            "platform_arm",
            Uplink::Platform(PlatformCommand::RequestArming(true)),
            "dc 01 01",
        ),
        up(
            "platform_recover",
            Uplink::Platform(PlatformCommand::RequestCrashRecovery),
            "dc 02",
        ),
        up(
            "platform_notify",
            Uplink::Platform(PlatformCommand::UserNotification(false)),
            "dc 03 00",
        ),
        up(
            "version_protocol",
            Uplink::Version(VersionRequest::ProtocolVersion),
            "dd 00",
        ),
        up(
            "version_firmware",
            Uplink::Version(VersionRequest::FirmwareVersion),
            "dd 01",
        ),
        up(
            "version_device_type",
            Uplink::Version(VersionRequest::DeviceType),
            "dd 02",
        ),
        down(
            "version_protocol_reply",
            Downlink::Version(VersionReply::ProtocolVersion(10)),
            "dd 00 0a",
        ),
        down(
            "version_firmware_reply",
            Downlink::Version(VersionReply::FirmwareVersion(b(b"2025.09"))),
            "dd 01 323032352e3039",
        ),
        down(
            "version_device_type_reply",
            Downlink::Version(VersionReply::DeviceType(b(b"CF21"))),
            "dd 02 43463231",
        ),
        up(
            "app_channel",
            Uplink::AppChannel(b(&[1, 2, 3])),
            "de 010203",
        ),
        down("app_channel_reply", Downlink::AppChannel(b(&[])), "de"),
        // Port 15.
        up("null_poll", Uplink::Null(b(&[])), "ff"),
        up(
            "safelink_enable",
            Uplink::Null(b(&[0x05, 0x01])),
            "ff 05 01",
        ),
        up("link_echo", Uplink::LinkEcho(b(b"ping")), "fc 70696e67"),
        up("link_source", Uplink::LinkSource(b(&[0])), "fd 00"),
        up(
            "link_sink",
            Uplink::LinkSink(b(&[0xAA; 30])),
            format!("fe {}", "aa".repeat(30)).leak(),
        ),
        down(
            "link_echo_reply",
            Downlink::LinkEcho(b(b"ping")),
            "fc 70696e67",
        ),
        down(
            "link_source_reply",
            Downlink::LinkSource(b(b"Bitcraze Crazyflie")),
            "fd 4269746372617a65204372617a79666c6965",
        ),
        down(
            "empty_ack_rssi",
            Downlink::Null(b(&[0x01, 0x28])),
            "ff 01 28",
        ),
        // Port 0.
        down(
            "console",
            Downlink::Console(b(b"SYS: hello\n")),
            "0c 5359533a2068656c6c6f0a",
        ),
        // Port 5: log.
        up("log_toc_info", Uplink::LogToc(TocRequest::GetInfo), "5c 03"),
        up(
            "log_toc_item",
            Uplink::LogToc(TocRequest::GetItem { id: 260 }),
            "5c 02 0401",
        ),
        down(
            "log_toc_info_reply",
            Downlink::LogToc(LogTocReply::Info {
                count: 300,
                crc: 0xDEAD_BEEF,
                max_blocks: 16,
                max_ops: 128,
            }),
            "5c 03 2c01 efbeadde 10 80",
        ),
        down(
            "log_toc_item_reply",
            Downlink::LogToc(LogTocReply::Item {
                id: 7,
                entry: log::LogTocEntry::new(
                    LogType::F32,
                    LOG_FLAG_CORE,
                    name("stateEstimate", "x"),
                )
                .unwrap(),
            }),
            "5c 02 0700 27 7374617465457374696d61746500 7800",
        ),
        down(
            "log_toc_no_item",
            Downlink::LogToc(LogTocReply::NoItem),
            "5c 02",
        ),
        up(
            "log_create_block",
            Uplink::LogControl(LogControl::CreateBlock {
                block_id: 1,
                variables: BoundedVec::from_slice(&[
                    LogVariable::new(7, LogType::F32),
                    LogVariable::new(260, LogType::Fp16),
                ])
                .unwrap(),
            }),
            "5d 06 01 77 0700 88 0401",
        ),
        up(
            "log_append_block",
            Uplink::LogControl(LogControl::AppendBlock {
                block_id: 1,
                variables: BoundedVec::from_slice(&[LogVariable {
                    storage: 0,
                    fetch_as: LogType::U8,
                    id: 3,
                }])
                .unwrap(),
            }),
            "5d 07 01 01 0300",
        ),
        up(
            "log_delete_block",
            Uplink::LogControl(LogControl::DeleteBlock { block_id: 1 }),
            "5d 02 01",
        ),
        up(
            "log_start_block",
            Uplink::LogControl(LogControl::StartBlock {
                block_id: 1,
                period_10ms: 10,
            }),
            "5d 03 01 0a",
        ),
        up(
            "log_start_block_ms",
            Uplink::LogControl(LogControl::StartBlockMs {
                block_id: 2,
                period_ms: 1000,
            }),
            "5d 08 02 e803",
        ),
        up(
            "log_stop_block",
            Uplink::LogControl(LogControl::StopBlock { block_id: 1 }),
            "5d 04 01",
        ),
        up("log_reset", Uplink::LogControl(LogControl::Reset), "5d 05"),
        down(
            "log_control_reply",
            Downlink::LogControl(LogControlReply {
                command: 6,
                block_id: 1,
                errno: 17,
            }),
            "5d 06 01 11",
        ),
        down(
            "log_data",
            Downlink::LogData(LogData {
                block_id: 1,
                timestamp_ms: 0x12_3456,
                values: b(&[0, 0, 0x80, 0x3F, 0x00, 0x3C]),
            }),
            "5e 01 563412 0000803f 003c",
        ),
        // Port 2: param.
        up(
            "param_toc_info",
            Uplink::ParamToc(TocRequest::GetInfo),
            "2c 03",
        ),
        up(
            "param_toc_item",
            Uplink::ParamToc(TocRequest::GetItem { id: 5 }),
            "2c 02 0500",
        ),
        down(
            "param_toc_info_reply",
            Downlink::ParamToc(ParamTocReply::Info {
                count: 5,
                crc: 0x0102_0304,
            }),
            "2c 03 0500 04030201",
        ),
        down(
            "param_toc_item_reply",
            Downlink::ParamToc(ParamTocReply::Item {
                id: 5,
                entry: param::ParamTocEntry::new(
                    ParamType::U8,
                    PARAM_FLAG_CORE,
                    name("stabilizer", "estimator"),
                )
                .unwrap(),
            }),
            "2c 02 0500 28 73746162696c697a657200 657374696d61746f7200",
        ),
        down(
            "param_toc_no_item",
            Downlink::ParamToc(ParamTocReply::NoItem),
            "2c 02",
        ),
        up("param_read", Uplink::ParamRead { id: 300 }, "2d 2c01"),
        down(
            "param_read_reply",
            Downlink::ParamRead(ParamReadReply {
                id: 300,
                status: 0,
                value: b(&[0, 0, 0xC0, 0x3F]),
            }),
            "2d 2c01 00 0000c03f",
        ),
        down(
            "param_read_reply_enoent",
            Downlink::ParamRead(ParamReadReply {
                id: 999,
                status: 2,
                value: b(&[]),
            }),
            "2d e703 02",
        ),
        up(
            "param_write_u8",
            Uplink::ParamWrite(ParamWrite::new(5, ParamValue::U8(2))),
            "2e 0500 02",
        ),
        up(
            "param_write_f32",
            Uplink::ParamWrite(ParamWrite::new(300, ParamValue::F32(1.5))),
            "2e 2c01 0000c03f",
        ),
        down(
            "param_write_echo",
            Downlink::ParamWrite(ParamWrite::new(5, ParamValue::U8(2))),
            "2e 0500 02",
        ),
        up(
            "param_set_by_name",
            Uplink::ParamMisc(ParamMiscRequest::SetByName(
                SetByName::new(name("stabilizer", "estimator"), ParamValue::U8(2)).unwrap(),
            )),
            "2f 00 73746162696c697a657200 657374696d61746f7200 08 02",
        ),
        down(
            "param_set_by_name_reply",
            Downlink::ParamMisc(ParamMiscReply::SetByName {
                name: name("stabilizer", "estimator"),
                errno: 0,
            }),
            "2f 00 73746162696c697a657200 657374696d61746f7200 00",
        ),
        down(
            "param_value_updated",
            Downlink::ParamMisc(ParamMiscReply::ValueUpdated {
                id: 8,
                value: b(&[1, 0, 0, 0x80]),
            }),
            "2f 01 0800 01000080",
        ),
    ]
}
