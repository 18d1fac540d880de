//! The CRTP decoder fed garbage: random bytes on every port and channel, truncated and
//! extended valid packets. Nothing panics, and a refused packet changes neither the
//! firmware's state nor its parameters (nor the drone's log blocks and settings).

mod crtp_util;

use crtp_util::*;
use proptest::prelude::*;
use swarmdeck_firmware::crtp::CrtpDrone;
use swarmdeck_firmware::{Params, PowerSample};
use swarmdeck_protocol::Uplink;
use swarmdeck_protocol::commander::{FullState, MetaCommand, Position, Rpyt, Setpoint};
use swarmdeck_protocol::high_level::{HighLevel, TakeoffLand};
use swarmdeck_protocol::localization::{Localization, PackedPose};
use swarmdeck_protocol::log::{LogControl, LogVariable, TocRequest};
use swarmdeck_protocol::supervisor::{SupervisorCommand, SupervisorQuery, VersionRequest};
use swarmdeck_protocol::{BoundedVec, LogType};

/// A drone in flight (taking off, with poses), with a log block, so that refusals have
/// something to disturb.
fn flying() -> CrtpDrone {
    let mut d = CrtpDrone::new(Params::full(), ID);
    ticks_with_pose(&mut d, 50, [0.0, 0.0, 0.0]);
    let t = HighLevel::Takeoff(TakeoffLand {
        group_mask: 0,
        height_m: 0.5,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s: 1.0,
    });
    d.receive(&up(Uplink::HighLevel(t))).unwrap();
    let create = LogControl::CreateBlock {
        block_id: 1,
        variables: BoundedVec::from_slice(&[LogVariable::new(2, LogType::F32)]).unwrap(),
    };
    d.receive(&up(Uplink::LogControl(create))).unwrap();
    ticks_with_pose(&mut d, 20, [0.0, 0.0, 0.0]);
    drain(&mut d);
    d
}

/// Everything but the downlink queue, to compare before and after a refused packet.
fn snapshot(d: &CrtpDrone) -> String {
    let s = format!("{d:?}");
    // The queue is allowed to gain the answer to a refused command: cut it out.
    match (s.find("queue: "), s.find("group_mask: ")) {
        (Some(a), Some(b)) if a < b => format!("{}{}", &s[..a], &s[b..]),
        _ => s,
    }
}

fn check(d: &mut CrtpDrone, bytes: &[u8]) {
    let fw_before = format!("{:?}", d.firmware());
    let params_before = *d.firmware().params();
    let before = snapshot(d);
    if d.receive(bytes).is_err() {
        assert_eq!(
            format!("{:?}", d.firmware()),
            fw_before,
            "refused {bytes:02x?} changed the firmware"
        );
        assert_eq!(*d.firmware().params(), params_before);
        assert_eq!(
            snapshot(d),
            before,
            "refused {bytes:02x?} changed the drone"
        );
    }
    // Ticking afterwards never panics either.
    d.tick(at_rest(), PowerSample::default());
    drain(d);
}

/// Valid packets of every service (what the truncation test cuts down).
fn valid_packets() -> Vec<Vec<u8>> {
    let qc = swarmdeck_protocol::compress_quat([0.0, 0.0, 0.0, 1.0]);
    vec![
        up(Uplink::Rpyt(Rpyt::from_client(1.0, 2.0, 3.0, 0))),
        up(Uplink::Setpoint(Setpoint::Position(Position {
            pos_m: [0.0, 0.0, 0.5],
            yaw_deg: 0.0,
        }))),
        up(Uplink::Setpoint(Setpoint::FullState(FullState {
            pos_mm: [0, 0, 500],
            vel_mm_s: [0; 3],
            acc_mm_s2: [0; 3],
            quat: qc,
            rate_mrad_s: [0; 3],
        }))),
        up(Uplink::Meta(MetaCommand::NotifySetpointsStop {
            remain_valid_ms: 0,
        })),
        up(Uplink::Localization(Localization::ExtPosePacked(
            BoundedVec::from_slice(&[PackedPose {
                id: ID,
                pos_mm: [0; 3],
                quat: qc,
            }])
            .unwrap(),
        ))),
        pose_packet([0.0, 0.0, 0.0]),
        up(Uplink::HighLevel(HighLevel::Land(TakeoffLand {
            group_mask: 0,
            height_m: 0.0,
            yaw_rad: 0.0,
            use_current_yaw: true,
            duration_s: 1.0,
        }))),
        up(Uplink::SupervisorQuery(SupervisorQuery::Bitfield)),
        up(Uplink::Supervisor(SupervisorCommand::Arm(true))),
        up(Uplink::Version(VersionRequest::ProtocolVersion)),
        up(Uplink::LogToc(TocRequest::GetItem { id: 3 })),
        up(Uplink::LogControl(LogControl::StartBlockMs {
            block_id: 1,
            period_ms: 10,
        })),
        up(Uplink::ParamRead { id: 3 }),
        vec![0x2E, 3, 0, 0, 0, 0x40, 0x40],
        vec![0x8C, 1, 0, 0, 0, 0, 0x3F, 0, 0, 0x80, 0x3F],
    ]
}

#[test]
fn truncated_and_extended_valid_packets_are_refused_without_effect() {
    for p in valid_packets() {
        let mut d = flying();
        for len in 0..p.len() {
            check(&mut d, &p[..len]);
        }
        let mut longer = p.clone();
        longer.push(0xAA);
        check(&mut d, &longer);
    }
}

#[test]
fn every_header_byte_with_every_length_never_panics_nor_changes_state_on_refusal() {
    let mut d = flying();
    let mut seed = 0x1234_5678u32;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        seed
    };
    for header in 0..=255u8 {
        for len in 0..=31usize {
            for _ in 0..2 {
                let mut bytes = vec![header];
                bytes.extend((0..len).map(|_| next() as u8));
                check(&mut d, &bytes);
                // Also with a plausible command/type byte first.
                if len > 0 {
                    bytes[1] = (next() % 16) as u8;
                    check(&mut d, &bytes);
                }
            }
        }
        if header % 32 == 0 {
            d = flying();
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    #[test]
    fn random_byte_strings_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..40)) {
        let mut d = flying();
        check(&mut d, &bytes);
    }

    #[test]
    fn random_sequences_keep_the_drone_sane(
        packets in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 1..32), 1..30)
    ) {
        let mut d = flying();
        for p in &packets {
            check(&mut d, p);
        }
        for o in d.tick(at_rest(), PowerSample::default()).pwm {
            let _ = o;
        }
        prop_assert!(d.downlink_len() <= swarmdeck_firmware::crtp::DOWNLINK_CAPACITY);
    }
}
