//! Cross-check against the stock Python client: for each call in `cflib_vectors.py`, the bytes
//! cflib 0.1.34 sends must equal what this crate encodes for the same call.
//!
//! * `checked_in_vectors_match_our_encoder` always runs, on `cflib_vectors.jsonl` (the
//!   script's output, committed).
//! * `live_cflib_vectors_match_our_encoder` runs the script with the Python of a venv holding
//!   cflib 0.1.34: `$SWARMDECK_CFLIB_PYTHON`, else `target/pyenv/bin/python`, created on the
//!   fly with `python3 -m venv target/pyenv && target/pyenv/bin/pip install cflib==0.1.34` if
//!   absent. Without it the test fails, unless `SWARMDECK_SKIP_CFLIB=1` is set outside CI
//!   (`CI=true` always fails).

#[path = "support/cflib.rs"]
mod cflib;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use swarmdeck_protocol::commander::*;
use swarmdeck_protocol::high_level::*;
use swarmdeck_protocol::localization::*;
use swarmdeck_protocol::log::*;
use swarmdeck_protocol::param::*;
use swarmdeck_protocol::supervisor::*;
use swarmdeck_protocol::*;

use cflib::{CFLIB_VERSION, cflib_python_or_skip};

/// What we encode for each of the script's calls (same arguments, converted as cflib's API
/// documents: cflib's pitch is negated on the wire, HL yaw `None` = use current yaw, ...).
#[expect(
    clippy::approx_constant,
    reason = "3.14 is the argument the cflib vector uses"
)]
fn ours() -> BTreeMap<&'static str, Vec<u8>> {
    let q45 = [0.0, 0.0, 0.382_683_43, 0.923_879_5];
    let sp = |s| Uplink::Setpoint(s);
    let hl = |h| Uplink::HighLevel(h);
    let takeoff_land = |group_mask, height_m, yaw: Option<f32>, duration_s| TakeoffLand {
        group_mask,
        height_m,
        yaw_rad: yaw.unwrap_or(0.0),
        use_current_yaw: yaw.is_none(),
        duration_s,
    };
    let name = |g, n| TocName::new(g, n).unwrap();
    let packets: Vec<(&'static str, Uplink)> = vec![
        (
            "rpyt",
            Uplink::Rpyt(Rpyt::from_client(10.0, -5.0, 30.0, 40000)),
        ),
        (
            "rpyt_zero",
            Uplink::Rpyt(Rpyt::from_client(0.0, 0.0, 0.0, 0)),
        ),
        ("stop", sp(Setpoint::Stop)),
        (
            "velocity_world",
            sp(Setpoint::VelocityWorld(VelocityWorld {
                vel_m_s: [0.5, -0.25, 1.0],
                yaw_rate_deg_s: 45.0,
            })),
        ),
        (
            "z_distance",
            sp(Setpoint::ZDistance(ZDistance {
                roll_deg: 2.0,
                pitch_deg: -3.0,
                yaw_rate_deg_s: 15.0,
                z_m: 0.75,
            })),
        ),
        (
            "hover",
            sp(Setpoint::Hover(Hover {
                vx_body_m_s: 0.1,
                vy_body_m_s: 0.2,
                yaw_rate_deg_s: -30.0,
                z_m: 0.5,
            })),
        ),
        (
            "position",
            sp(Setpoint::Position(Position {
                pos_m: [1.0, -2.0, 0.5],
                yaw_deg: 90.0,
            })),
        ),
        (
            "manual_angle",
            sp(Setpoint::Manual(Manual::from_client(
                5.0, 2.0, 10.0, 50.0, false,
            ))),
        ),
        (
            "manual_rate",
            sp(Setpoint::Manual(Manual::from_client(
                -20.0, 30.0, 0.0, 0.0, true,
            ))),
        ),
        (
            "notify_setpoint_stop",
            Uplink::Meta(MetaCommand::NotifySetpointsStop {
                remain_valid_ms: 100,
            }),
        ),
        // cflib multiplies its "deg/s" rates by 1000; the firmware reads mrad/s. Passing the
        // same numbers as rad/s gives the same bytes.
        (
            "full_state",
            sp(Setpoint::FullState(FullState::from_si(
                [1.0, -0.5, 0.75],
                [0.1, 0.2, -0.3],
                [0.0, 0.0, 9.81],
                q45,
                [0.5, -0.25, 1.0],
            ))),
        ),
        (
            "full_state_quat_x",
            sp(Setpoint::FullState(FullState::from_si(
                [0.0; 3],
                [0.0; 3],
                [0.0; 3],
                [-0.8, 0.36, 0.48, 0.0],
                [0.0; 3],
            ))),
        ),
        (
            "full_state_quat_tie",
            sp(Setpoint::FullState(FullState::from_si(
                [-32.0, 32.0, 0.001],
                [0.0; 3],
                [0.0; 3],
                [0.1, -0.7, 0.1, 0.7],
                [0.0; 3],
            ))),
        ),
        (
            "velocity_world_legacy",
            sp(Setpoint::VelocityWorldLegacy(VelocityWorld {
                vel_m_s: [0.5, -0.25, 1.0],
                yaw_rate_deg_s: -45.0,
            })),
        ),
        (
            "z_distance_legacy",
            sp(Setpoint::ZDistanceLegacy(ZDistance {
                roll_deg: 2.0,
                pitch_deg: -3.0,
                yaw_rate_deg_s: -15.0,
                z_m: 0.75,
            })),
        ),
        (
            "hover_legacy",
            sp(Setpoint::HoverLegacy(Hover {
                vx_body_m_s: 0.1,
                vy_body_m_s: 0.2,
                yaw_rate_deg_s: 30.0,
                z_m: 0.5,
            })),
        ),
        (
            "hl_takeoff",
            hl(HighLevel::Takeoff(takeoff_land(3, 0.5, Some(1.5), 2.0))),
        ),
        (
            "hl_takeoff_current_yaw",
            hl(HighLevel::Takeoff(takeoff_land(0, 1.0, None, 3.0))),
        ),
        (
            "hl_land",
            hl(HighLevel::Land(takeoff_land(1, 0.0, Some(-0.5), 2.5))),
        ),
        (
            "hl_land_current_yaw",
            hl(HighLevel::Land(takeoff_land(0, 0.05, None, 1.0))),
        ),
        ("hl_stop", hl(HighLevel::Stop { group_mask: 4 })),
        (
            "hl_go_to",
            hl(HighLevel::GoTo(GoTo {
                group_mask: 2,
                relative: true,
                linear: false,
                pos_m: [1.0, 2.0, 0.5],
                yaw_rad: 0.25,
                duration_s: 3.0,
            })),
        ),
        (
            "hl_go_to_linear",
            hl(HighLevel::GoTo(GoTo {
                group_mask: 0,
                relative: false,
                linear: true,
                pos_m: [-1.0, 0.0, 1.0],
                yaw_rad: 0.0,
                duration_s: 1.5,
            })),
        ),
        (
            "hl_go_to_v1",
            hl(HighLevel::GoToV1(GoTo {
                group_mask: 0,
                relative: true,
                linear: false,
                pos_m: [1.0, 2.0, 0.5],
                yaw_rad: 0.25,
                duration_s: 3.0,
            })),
        ),
        (
            "hl_start_trajectory",
            hl(HighLevel::StartTrajectory(StartTrajectory {
                group_mask: 1,
                relative_position: true,
                relative_yaw: true,
                reversed: false,
                trajectory_id: 5,
                time_scale: 2.0,
            })),
        ),
        (
            "hl_start_trajectory_v1",
            hl(HighLevel::StartTrajectoryV1(StartTrajectory {
                group_mask: 1,
                relative_position: true,
                relative_yaw: true,
                reversed: true,
                trajectory_id: 5,
                time_scale: 2.0,
            })),
        ),
        (
            "hl_define_trajectory",
            hl(HighLevel::DefineTrajectory(DefineTrajectory {
                trajectory_id: 3,
                location: 1,
                trajectory_type: 1,
                offset: 132,
                n_pieces: 10,
            })),
        ),
        (
            "hl_spiral",
            hl(HighLevel::Spiral(Spiral {
                group_mask: 0,
                sideways: true,
                clockwise: false,
                phi_rad: 3.14,
                r0_m: 0.5,
                rf_m: 1.0,
                dz_m: 0.25,
                duration_s: 4.0,
            })),
        ),
        (
            "ext_pos",
            Uplink::Localization(Localization::ExtPosition {
                pos_m: [1.5, -2.25, 0.125],
            }),
        ),
        (
            "ext_pose",
            Uplink::Localization(Localization::ExtPose {
                pos_m: [0.5, 1.0, 1.5],
                quat_xyzw: q45,
            }),
        ),
        (
            "loc_emergency_stop",
            Uplink::Localization(Localization::EmergencyStop),
        ),
        (
            "loc_emergency_stop_watchdog",
            Uplink::Localization(Localization::EmergencyStopWatchdog),
        ),
        ("sup_arm", Uplink::Supervisor(SupervisorCommand::Arm(true))),
        (
            "sup_disarm",
            Uplink::Supervisor(SupervisorCommand::Arm(false)),
        ),
        (
            "sup_recover",
            Uplink::Supervisor(SupervisorCommand::Recover),
        ),
        (
            "sup_emergency_stop",
            Uplink::Supervisor(SupervisorCommand::EmergencyStop),
        ),
        (
            "sup_emergency_stop_watchdog",
            Uplink::Supervisor(SupervisorCommand::EmergencyStopWatchdog),
        ),
        (
            "sup_read_bitfield",
            Uplink::SupervisorQuery(SupervisorQuery::Bitfield),
        ),
        (
            "sup_arm_legacy",
            Uplink::Platform(PlatformCommand::RequestArming(true)),
        ),
        (
            "sup_recover_legacy",
            Uplink::Platform(PlatformCommand::RequestCrashRecovery),
        ),
        (
            "platform_info#0",
            Uplink::LinkSource(BoundedVec::from_slice(&[0]).unwrap()),
        ),
        (
            "platform_info#1",
            Uplink::Version(VersionRequest::ProtocolVersion),
        ),
        (
            "platform_cont_wave",
            Uplink::Platform(PlatformCommand::SetContinuousWave(true)),
        ),
        (
            "platform_notify_ok",
            Uplink::Platform(PlatformCommand::UserNotification(true)),
        ),
        (
            "platform_notify_fail",
            Uplink::Platform(PlatformCommand::UserNotification(false)),
        ),
        (
            "param_write_u8",
            Uplink::ParamWrite(ParamWrite::new(5, ParamValue::U8(2))),
        ),
        (
            "param_write_f32",
            Uplink::ParamWrite(ParamWrite::new(300, ParamValue::F32(1.5))),
        ),
        (
            "param_write_i16",
            Uplink::ParamWrite(ParamWrite::new(7, ParamValue::I16(-300))),
        ),
        (
            "param_write_u32",
            Uplink::ParamWrite(ParamWrite::new(8, ParamValue::U32(0x8000_0001))),
        ),
        ("param_read", Uplink::ParamRead { id: 300 }),
        (
            "param_set_by_name",
            Uplink::ParamMisc(ParamMiscRequest::SetByName(
                SetByName::new(name("stabilizer", "estimator"), ParamValue::U8(2)).unwrap(),
            )),
        ),
        (
            "log_create_block",
            Uplink::LogControl(LogControl::CreateBlock {
                block_id: 1,
                variables: BoundedVec::from_slice(&[
                    LogVariable::new(7, LogType::F32),
                    LogVariable::new(260, LogType::Fp16),
                ])
                .unwrap(),
            }),
        ),
        (
            "log_start_block",
            Uplink::LogControl(LogControl::StartBlock {
                block_id: 1,
                period_10ms: 10,
            }),
        ),
        (
            "log_stop_block",
            Uplink::LogControl(LogControl::StopBlock { block_id: 1 }),
        ),
        (
            "log_delete_block",
            Uplink::LogControl(LogControl::DeleteBlock { block_id: 1 }),
        ),
        ("log_reset", Uplink::LogControl(LogControl::Reset)),
    ];
    packets
        .into_iter()
        .map(|(n, p)| (n, p.encode().to_vec()))
        .collect()
}

/// Parses the script's JSON lines into name → wire bytes, and returns cflib's version.
fn parse(jsonl: &str) -> (String, BTreeMap<String, Vec<u8>>) {
    let mut version = String::new();
    let mut vectors = BTreeMap::new();
    for line in jsonl.lines().filter(|l| !l.trim().is_empty()) {
        let v: serde_json::Value =
            serde_json::from_str(line).unwrap_or_else(|e| panic!("bad line {line:?}: {e}"));
        let name = v["name"].as_str().expect("name").to_string();
        let data = hex(v["data"].as_str().expect("data"));
        if name == "cflib_version" {
            version = String::from_utf8(data).expect("version text");
            continue;
        }
        let header = u8::try_from(v["header"].as_u64().expect("header")).expect("header byte");
        let mut bytes = vec![header];
        bytes.extend(data);
        assert!(
            vectors.insert(name.clone(), bytes).is_none(),
            "duplicate vector {name}"
        );
    }
    (version, vectors)
}

fn hex(s: &str) -> Vec<u8> {
    (0..s.len() / 2)
        .map(|i| u8::from_str_radix(&s[2 * i..2 * i + 2], 16).expect("hex"))
        .collect()
}

fn compare(vectors: &BTreeMap<String, Vec<u8>>) {
    let ours = ours();
    let mut mismatches = Vec::new();
    for (name, bytes) in vectors {
        match ours.get(name.as_str()) {
            None => mismatches.push(format!("{name}: cflib vector with no counterpart here")),
            Some(o) if o != bytes => {
                mismatches.push(format!("{name}: cflib {bytes:02x?}\n   ours {o:02x?}"))
            }
            Some(o) => {
                // And the stock client's bytes decode to a packet that re-encodes to them.
                let back = Uplink::decode_bytes(bytes).map(|p| p.encode().to_vec());
                if back.as_ref() != Ok(o) {
                    mismatches.push(format!(
                        "{name}: decode/encode of cflib's bytes gives {back:02x?}"
                    ));
                }
            }
        }
    }
    for name in ours.keys() {
        if !vectors.contains_key(*name) {
            mismatches.push(format!("{name}: no cflib vector"));
        }
    }
    assert!(
        mismatches.is_empty(),
        "{} mismatches:\n{}",
        mismatches.len(),
        mismatches.join("\n")
    );
}

#[test]
fn checked_in_vectors_match_our_encoder() {
    let (version, vectors) = parse(include_str!("cflib_vectors.jsonl"));
    assert_eq!(version, CFLIB_VERSION);
    assert!(vectors.len() >= 50, "only {} vectors", vectors.len());
    compare(&vectors);
}

#[test]
fn live_cflib_vectors_match_our_encoder() {
    let Some(python) = cflib_python_or_skip() else {
        return;
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cflib_vectors.py");
    let out = Command::new(&python)
        .arg(&script)
        .output()
        .expect("run cflib_vectors.py");
    assert!(
        out.status.success(),
        "cflib_vectors.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let live = String::from_utf8(out.stdout).expect("utf-8 output");
    let (version, vectors) = parse(&live);
    assert_eq!(version, CFLIB_VERSION);
    compare(&vectors);
    // The checked-in copy must be what the script prints today.
    let (_, pinned) = parse(include_str!("cflib_vectors.jsonl"));
    assert_eq!(
        pinned, vectors,
        "cflib_vectors.jsonl is stale: regenerate it with the script"
    );
}
