//! Property tests: every packet type round-trips for arbitrary field values; arbitrary byte
//! strings never panic the decoders and, when they decode, re-encode to the same bytes;
//! quaternion compression round-trips within its resolution and treats `q` and `−q` alike.

use proptest::collection::vec;
use proptest::prelude::*;
use swarmdeck_protocol::commander::*;
use swarmdeck_protocol::high_level::*;
use swarmdeck_protocol::localization::*;
use swarmdeck_protocol::log::*;
use swarmdeck_protocol::param::*;
use swarmdeck_protocol::supervisor::*;
use swarmdeck_protocol::*;

/// Any `f32` but NaN (NaN ≠ NaN would fail the equality, not the codec: the byte-level
/// properties below cover NaN payloads).
fn f() -> impl Strategy<Value = f32> + Clone {
    any::<u32>()
        .prop_map(f32::from_bits)
        .prop_filter("not NaN", |v| !v.is_nan())
}
fn f3() -> impl Strategy<Value = [f32; 3]> + Clone {
    [f(), f(), f()]
}
fn bytes<const N: usize>() -> impl Strategy<Value = BoundedVec<u8, N>> + Clone {
    vec(any::<u8>(), 0..=N).prop_map(|v| BoundedVec::from_slice(&v).unwrap())
}
fn name(max: usize) -> impl Strategy<Value = TocName> + Clone {
    ("[a-zA-Z0-9_]{0,12}", "[a-zA-Z0-9_.]{0,12}").prop_filter_map("too long", move |(g, n)| {
        (g.len() + n.len() + 2 <= max).then(|| TocName::new(&g, &n).unwrap())
    })
}
fn log_type() -> impl Strategy<Value = LogType> + Clone {
    (1u8..=8).prop_map(|c| LogType::from_code(c).unwrap())
}
fn param_type() -> impl Strategy<Value = ParamType> + Clone {
    prop::sample::select(vec![0u8, 1, 2, 3, 5, 6, 7, 8, 9, 10, 11])
        .prop_map(|c| ParamType::from_code(c).unwrap())
}
fn param_value() -> impl Strategy<Value = ParamValue> + Clone {
    prop_oneof![
        any::<u8>().prop_map(ParamValue::U8),
        any::<u16>().prop_map(ParamValue::U16),
        any::<u32>().prop_map(ParamValue::U32),
        any::<u64>().prop_map(ParamValue::U64),
        any::<i8>().prop_map(ParamValue::I8),
        any::<i16>().prop_map(ParamValue::I16),
        any::<i32>().prop_map(ParamValue::I32),
        any::<i64>().prop_map(ParamValue::I64),
        any::<u16>().prop_map(ParamValue::Fp16),
        f().prop_map(ParamValue::F32),
        any::<u64>()
            .prop_map(f64::from_bits)
            .prop_filter("not NaN", |v| !v.is_nan())
            .prop_map(ParamValue::F64),
    ]
}

fn setpoint() -> impl Strategy<Value = Setpoint> {
    let vel = (f3(), f()).prop_map(|(vel_m_s, yaw_rate_deg_s)| VelocityWorld {
        vel_m_s,
        yaw_rate_deg_s,
    });
    let zd =
        (f(), f(), f(), f()).prop_map(|(roll_deg, pitch_deg, yaw_rate_deg_s, z_m)| ZDistance {
            roll_deg,
            pitch_deg,
            yaw_rate_deg_s,
            z_m,
        });
    let hover = (f(), f(), f(), f()).prop_map(|(a, b, c, d)| Hover {
        vx_body_m_s: a,
        vy_body_m_s: b,
        yaw_rate_deg_s: c,
        z_m: d,
    });
    prop_oneof![
        Just(Setpoint::Stop),
        vel.clone().prop_map(Setpoint::VelocityWorldLegacy),
        vel.prop_map(Setpoint::VelocityWorld),
        zd.clone().prop_map(Setpoint::ZDistanceLegacy),
        zd.prop_map(Setpoint::ZDistance),
        hover.clone().prop_map(Setpoint::HoverLegacy),
        hover.prop_map(Setpoint::Hover),
        (any::<[u16; 4]>(), vec(any::<u16>(), 0..=10)).prop_map(|([r, p, y, t], aux)| {
            Setpoint::Cppm(Cppm {
                roll_us: r,
                pitch_us: p,
                yaw_us: y,
                thrust_us: t,
                aux_us: BoundedVec::from_slice(&aux).unwrap(),
            })
        }),
        (f(), f(), f(), f()).prop_map(|(roll, pitch, yaw_rate_deg_s, vz_m_s)| Setpoint::AltHold(
            AltHold {
                roll,
                pitch,
                yaw_rate_deg_s,
                vz_m_s
            }
        )),
        (
            any::<[i16; 3]>(),
            any::<[i16; 3]>(),
            any::<[i16; 3]>(),
            any::<u32>(),
            any::<[i16; 3]>()
        )
            .prop_map(|(p, v, a, quat, r)| {
                Setpoint::FullState(FullState {
                    pos_mm: p,
                    vel_mm_s: v,
                    acc_mm_s2: a,
                    quat,
                    rate_mrad_s: r,
                })
            }),
        (f3(), f()).prop_map(|(pos_m, yaw_deg)| Setpoint::Position(Position { pos_m, yaw_deg })),
        (f(), f(), f(), any::<u16>(), any::<bool>()).prop_map(
            |(roll, pitch, yaw_rate_deg_s, thrust, rate)| Setpoint::Manual(Manual {
                roll,
                pitch,
                yaw_rate_deg_s,
                thrust,
                rate
            })
        ),
    ]
}

fn localization() -> impl Strategy<Value = Localization> {
    let pose = (any::<u8>(), any::<[i16; 3]>(), any::<u32>())
        .prop_map(|(id, pos_mm, quat)| PackedPose { id, pos_mm, quat });
    let pos =
        (any::<u8>(), any::<[i16; 3]>()).prop_map(|(id, pos_mm)| PackedPosition { id, pos_mm });
    prop_oneof![
        f3().prop_map(|pos_m| Localization::ExtPosition { pos_m }),
        Just(Localization::EmergencyStop),
        Just(Localization::EmergencyStopWatchdog),
        (f3(), [f(), f(), f(), f()])
            .prop_map(|(pos_m, quat_xyzw)| Localization::ExtPose { pos_m, quat_xyzw }),
        vec(pose, 0..=2)
            .prop_map(|v| Localization::ExtPosePacked(BoundedVec::from_slice(&v).unwrap())),
        vec(pos, 0..=4)
            .prop_map(|v| Localization::ExtPositionPacked(BoundedVec::from_slice(&v).unwrap())),
    ]
}

fn high_level() -> impl Strategy<Value = HighLevel> {
    let tl = (any::<u8>(), f(), f(), any::<bool>(), f()).prop_map(
        |(group_mask, height_m, yaw_rad, use_current_yaw, duration_s)| TakeoffLand {
            group_mask,
            height_m,
            yaw_rad,
            use_current_yaw,
            duration_s,
        },
    );
    let tlv = (any::<u8>(), f(), any::<bool>(), f(), any::<bool>(), f()).prop_map(
        |(g, h, rel, y, cur, v)| TakeoffLandVelocity {
            group_mask: g,
            height_m: h,
            height_is_relative: rel,
            yaw_rad: y,
            use_current_yaw: cur,
            velocity_m_s: v,
        },
    );
    let goto = (any::<u8>(), any::<bool>(), any::<bool>(), f3(), f(), f()).prop_map(
        |(group_mask, relative, linear, pos_m, yaw_rad, duration_s)| GoTo {
            group_mask,
            relative,
            linear,
            pos_m,
            yaw_rad,
            duration_s,
        },
    );
    let traj = (any::<u8>(), any::<[bool; 3]>(), any::<u8>(), f()).prop_map(
        |(group_mask, [rp, ry, rev], trajectory_id, time_scale)| StartTrajectory {
            group_mask,
            relative_position: rp,
            relative_yaw: ry,
            reversed: rev,
            trajectory_id,
            time_scale,
        },
    );
    prop_oneof![
        any::<u8>().prop_map(|group_mask| HighLevel::SetGroupMask { group_mask }),
        any::<u8>().prop_map(|group_mask| HighLevel::Stop { group_mask }),
        goto.clone()
            .prop_map(|g| HighLevel::GoToV1(GoTo { linear: false, ..g })),
        goto.prop_map(HighLevel::GoTo),
        traj.clone()
            .prop_map(|t| HighLevel::StartTrajectoryV1(StartTrajectory {
                relative_yaw: t.relative_position,
                ..t
            })),
        traj.prop_map(HighLevel::StartTrajectory),
        (any::<[u8; 3]>(), any::<u32>(), any::<u8>()).prop_map(|([id, loc, ty], offset, n)| {
            HighLevel::DefineTrajectory(DefineTrajectory {
                trajectory_id: id,
                location: loc,
                trajectory_type: ty,
                offset,
                n_pieces: n,
            })
        }),
        tl.clone().prop_map(HighLevel::Takeoff),
        tl.prop_map(HighLevel::Land),
        tlv.clone().prop_map(HighLevel::TakeoffWithVelocity),
        tlv.prop_map(HighLevel::LandWithVelocity),
        (any::<u8>(), any::<[bool; 2]>(), [f(), f(), f(), f(), f()]).prop_map(
            |(group_mask, [sideways, clockwise], [a, b, c, d, e])| HighLevel::Spiral(Spiral {
                group_mask,
                sideways,
                clockwise,
                phi_rad: a,
                r0_m: b,
                rf_m: c,
                dz_m: d,
                duration_s: e
            })
        ),
    ]
}

fn query() -> impl Strategy<Value = SupervisorQuery> {
    (1u8..=12).prop_map(|c| SupervisorQuery::from_code(c).unwrap())
}

fn toc_request() -> impl Strategy<Value = TocRequest> {
    prop_oneof![
        Just(TocRequest::GetInfo),
        any::<u16>().prop_map(|id| TocRequest::GetItem { id })
    ]
}

fn log_control() -> impl Strategy<Value = LogControl> {
    let var = (0u8..16, log_type(), 0u16..0xFFFF).prop_map(|(storage, fetch_as, id)| LogVariable {
        storage,
        fetch_as,
        id,
    });
    let vars = vec(var, 0..=9).prop_map(|v| BoundedVec::from_slice(&v).unwrap());
    prop_oneof![
        any::<u8>().prop_map(|block_id| LogControl::DeleteBlock { block_id }),
        any::<u8>().prop_map(|block_id| LogControl::StopBlock { block_id }),
        any::<[u8; 2]>().prop_map(|[block_id, period_10ms]| LogControl::StartBlock {
            block_id,
            period_10ms
        }),
        (any::<u8>(), any::<u16>()).prop_map(|(block_id, period_ms)| LogControl::StartBlockMs {
            block_id,
            period_ms
        }),
        Just(LogControl::Reset),
        (any::<u8>(), vars.clone()).prop_map(|(block_id, variables)| LogControl::CreateBlock {
            block_id,
            variables
        }),
        (any::<u8>(), vars).prop_map(|(block_id, variables)| LogControl::AppendBlock {
            block_id,
            variables
        }),
    ]
}

fn uplink() -> impl Strategy<Value = Uplink> {
    prop_oneof![
        (f(), f(), f(), any::<u16>()).prop_map(|(r, p, y, t)| Uplink::Rpyt(Rpyt {
            roll_deg: r,
            pitch_deg: p,
            yaw_rate_deg_s: y,
            thrust: t
        })),
        setpoint().prop_map(Uplink::Setpoint),
        any::<u32>().prop_map(|ms| Uplink::Meta(MetaCommand::NotifySetpointsStop {
            remain_valid_ms: ms
        })),
        localization().prop_map(Uplink::Localization),
        high_level().prop_map(Uplink::HighLevel),
        query().prop_map(Uplink::SupervisorQuery),
        prop_oneof![
            any::<bool>().prop_map(SupervisorCommand::Arm),
            Just(SupervisorCommand::Recover),
            Just(SupervisorCommand::EmergencyStop),
            Just(SupervisorCommand::EmergencyStopWatchdog),
        ]
        .prop_map(Uplink::Supervisor),
        prop_oneof![
            any::<bool>().prop_map(PlatformCommand::SetContinuousWave),
            any::<bool>().prop_map(PlatformCommand::RequestArming),
            Just(PlatformCommand::RequestCrashRecovery),
            any::<bool>().prop_map(PlatformCommand::UserNotification),
        ]
        .prop_map(Uplink::Platform),
        prop_oneof![
            Just(VersionRequest::ProtocolVersion),
            Just(VersionRequest::FirmwareVersion),
            Just(VersionRequest::DeviceType)
        ]
        .prop_map(Uplink::Version),
        bytes().prop_map(Uplink::AppChannel),
        toc_request().prop_map(Uplink::LogToc),
        log_control().prop_map(Uplink::LogControl),
        toc_request().prop_map(Uplink::ParamToc),
        any::<u16>().prop_map(|id| Uplink::ParamRead { id }),
        (any::<u16>(), bytes())
            .prop_map(|(id, value)| Uplink::ParamWrite(ParamWrite { id, value })),
        (name(28), param_value())
            .prop_filter_map("too long", |(n, v)| SetByName::new(n, v).ok())
            .prop_map(|s| Uplink::ParamMisc(ParamMiscRequest::SetByName(s))),
        bytes().prop_map(Uplink::LinkEcho),
        bytes().prop_map(Uplink::LinkSource),
        bytes().prop_map(Uplink::LinkSink),
        bytes().prop_map(Uplink::Null),
    ]
}

fn downlink() -> impl Strategy<Value = Downlink> {
    prop_oneof![
        bytes().prop_map(Downlink::Console),
        prop_oneof![
            Just(LogTocReply::NoItem),
            (any::<u16>(), any::<u32>(), any::<u8>(), any::<u8>()).prop_map(
                |(count, crc, max_blocks, max_ops)| LogTocReply::Info {
                    count,
                    crc,
                    max_blocks,
                    max_ops
                }
            ),
            (any::<u16>(), log_type(), 0u8..16, name(26)).prop_map(|(id, t, fl, n)| {
                LogTocReply::Item {
                    id,
                    entry: LogTocEntry::new(t, fl << 4, n).unwrap(),
                }
            }),
        ]
        .prop_map(Downlink::LogToc),
        any::<[u8; 3]>().prop_map(|[command, block_id, errno]| Downlink::LogControl(
            LogControlReply {
                command,
                block_id,
                errno
            }
        )),
        (any::<u8>(), 0u32..(1 << 24), bytes()).prop_map(|(block_id, timestamp_ms, values)| {
            Downlink::LogData(LogData {
                block_id,
                timestamp_ms,
                values,
            })
        }),
        prop_oneof![
            Just(ParamTocReply::NoItem),
            (any::<u16>(), any::<u32>())
                .prop_map(|(count, crc)| ParamTocReply::Info { count, crc }),
            (any::<u16>(), param_type(), 0u8..16, name(26)).prop_map(|(id, t, fl, n)| {
                ParamTocReply::Item {
                    id,
                    entry: ParamTocEntry::new(t, fl << 4, n).unwrap(),
                }
            }),
        ]
        .prop_map(Downlink::ParamToc),
        (any::<u16>(), any::<u8>(), bytes()).prop_map(|(id, status, value)| Downlink::ParamRead(
            ParamReadReply { id, status, value }
        )),
        (any::<u16>(), bytes())
            .prop_map(|(id, value)| Downlink::ParamWrite(ParamWrite { id, value })),
        prop_oneof![
            (name(28), any::<u8>())
                .prop_map(|(name, errno)| ParamMiscReply::SetByName { name, errno }),
            (any::<u16>(), bytes())
                .prop_map(|(id, value)| ParamMiscReply::ValueUpdated { id, value }),
        ]
        .prop_map(Downlink::ParamMisc),
        (any::<u8>(), any::<[u8; 2]>(), any::<u8>()).prop_map(|(command, echo, errno)| {
            Downlink::HighLevel(HighLevelReply {
                command,
                echo,
                errno,
            })
        }),
        prop_oneof![
            (1u8..=11, any::<bool>()).prop_map(|(c, value)| SupervisorQueryReply::Flag {
                query: SupervisorQuery::from_code(c).unwrap(),
                value
            }),
            any::<u16>().prop_map(SupervisorQueryReply::Bitfield),
        ]
        .prop_map(Downlink::SupervisorQuery),
        prop_oneof![
            any::<[bool; 2]>()
                .prop_map(|[success, is_armed]| SupervisorCommandReply::Arm { success, is_armed }),
            any::<[bool; 2]>().prop_map(|[success, is_recovered]| {
                SupervisorCommandReply::Recover {
                    success,
                    is_recovered,
                }
            }),
        ]
        .prop_map(Downlink::Supervisor),
        prop_oneof![
            any::<u8>().prop_map(VersionReply::ProtocolVersion),
            bytes().prop_map(VersionReply::FirmwareVersion),
            bytes().prop_map(VersionReply::DeviceType),
        ]
        .prop_map(Downlink::Version),
        bytes().prop_map(Downlink::AppChannel),
        bytes().prop_map(Downlink::LinkEcho),
        bytes().prop_map(Downlink::LinkSource),
        bytes().prop_map(Downlink::Null),
    ]
}

/// A unit quaternion `[x, y, z, w]` from a random direction (uniform enough for the test).
fn unit_quaternion() -> impl Strategy<Value = [f32; 4]> {
    [-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0].prop_filter_map("degenerate", |q| {
        let n = q.iter().map(|v| v * v).sum::<f32>().sqrt();
        (n > 0.1).then(|| q.map(|v| v / n))
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]

    #[test]
    fn uplink_round_trips(p in uplink()) {
        let raw = p.encode();
        prop_assert!(raw.payload().len() <= MAX_PAYLOAD);
        prop_assert_eq!(Uplink::decode(&raw), Ok(p));
    }

    #[test]
    fn downlink_round_trips(p in downlink()) {
        let raw = p.encode();
        prop_assert_eq!(Downlink::decode(&raw), Ok(p));
    }

    #[test]
    fn arbitrary_bytes_never_panic_and_accepted_ones_re_encode_exactly(bytes in vec(any::<u8>(), 0..40)) {
        let normalised = |b: &[u8]| {
            let mut v = b.to_vec();
            if let Some(h) = v.first_mut() { *h |= LINK_BITS_DEFAULT << 2; }
            v
        };
        if let Ok(p) = Uplink::decode_bytes(&bytes) {
            prop_assert_eq!(p.encode().to_vec(), normalised(&bytes));
        }
        if let Ok(p) = Downlink::decode_bytes(&bytes) {
            prop_assert_eq!(p.encode().to_vec(), normalised(&bytes));
        }
    }

    #[test]
    fn raw_packet_accepts_1_to_31_bytes(bytes in vec(any::<u8>(), 0..40)) {
        let r = RawPacket::from_bytes(&bytes);
        prop_assert_eq!(r.is_ok(), (1..=31).contains(&bytes.len()));
        if let Ok(r) = r {
            prop_assert_eq!(r.to_vec(), bytes);
        }
    }

    #[test]
    fn quaternion_compression_round_trips_within_resolution(q in unit_quaternion()) {
        let back = decompress_quat(compress_quat(q));
        // q and -q are the same rotation: compare up to sign.
        let dot: f32 = q.iter().zip(&back).map(|(a, b)| a * b).sum();
        let sign = if dot < 0.0 { -1.0 } else { 1.0 };
        for (a, b) in q.iter().zip(&back) {
            prop_assert!((a - sign * b).abs() < 2e-3, "{:?} -> {:?}", q, back);
        }
        let n: f32 = back.iter().map(|v| v * v).sum();
        prop_assert!((n - 1.0).abs() < 3e-3);
    }

    #[test]
    fn q_and_minus_q_compress_alike(q in unit_quaternion()) {
        prop_assert_eq!(compress_quat(q), compress_quat(q.map(|v| -v)));
    }

    #[test]
    fn decompressing_any_code_gives_finite_values(code in any::<u32>()) {
        prop_assert!(decompress_quat(code).iter().all(|v| v.is_finite()));
    }

    #[test]
    fn typed_values_round_trip(v in param_value()) {
        let bytes = v.to_bytes();
        prop_assert_eq!(ParamValue::decode(v.value_type(), &bytes), Ok(v));
    }

    #[test]
    fn serde_json_round_trips(p in uplink()) {
        // serde_json (without its float_roundtrip feature) may parse an f64 one ulp off.
        if let Uplink::ParamMisc(ParamMiscRequest::SetByName(s)) = &p {
            prop_assume!(!matches!(s.value(), ParamValue::F64(_)));
        }
        // JSON cannot hold infinities: keep to packets whose JSON parses back.
        let json = serde_json::to_string(&p).unwrap();
        if let Ok(back) = serde_json::from_str::<Uplink>(&json) {
            prop_assert_eq!(back.encode(), p.encode());
        }
    }
}
