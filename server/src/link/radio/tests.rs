//! The Crazyradio link down to the USB boundary: every control request and bulk transfer,
//! byte for byte, against [`FakeUsb`].

use swarmdeck_protocol::localization::{Localization, PackedPosition};
use swarmdeck_protocol::{BoundedVec, RawPacket, Uplink};

use super::driver::{
    ACK_ENABLE, SET_DATA_RATE, SET_INLINE_MODE, SET_RADIO_ADDRESS, SET_RADIO_ARC, SET_RADIO_ARD,
    SET_RADIO_CHANNEL, SET_RADIO_POWER, encode_inline, firmware_has_inline_mode,
};
use super::fake::{FakeUsb, UsbEvent};
use super::*;
use crate::link::{LinkUri, null_packet};

const E7: [u8; 5] = [0xE7; 5];
const DRONE: RadioAddress = RadioAddress(E7);

fn uri(text: &str) -> RadioUri {
    match text.parse::<LinkUri>() {
        Ok(LinkUri::Radio(r)) => r,
        other => panic!("{other:?}"),
    }
}

/// The transfers that open a dongle for `radio://0/CHANNEL/2M`.
fn open_sequence(channel: u16) -> Vec<UsbEvent> {
    vec![
        UsbEvent::vendor(SET_DATA_RATE, 2, &[]),
        UsbEvent::vendor(SET_RADIO_CHANNEL, channel, &[]),
        UsbEvent::vendor(SET_RADIO_POWER, 3, &[]),
        UsbEvent::vendor(SET_RADIO_ARC, 3, &[]),
        UsbEvent::vendor(SET_RADIO_ARD, 0xA0, &[]),
        UsbEvent::vendor(SET_RADIO_ADDRESS, 0, &E7),
        UsbEvent::vendor(ACK_ENABLE, 1, &[]),
    ]
}

fn engine(fake: &FakeUsb, text: &str) -> RadioEngine<FakeUsb> {
    let engine = RadioEngine::new(fake.clone(), &uri(text)).unwrap();
    fake.take_events();
    engine
}

/// A packed-position packet: header 0x6E (port 6, channel 2, link bits 0b11).
fn positions(id: u8) -> RawPacket {
    let items = BoundedVec::from_slice(&[PackedPosition {
        id,
        pos_mm: [1000, -2000, 300],
    }])
    .unwrap();
    Uplink::Localization(Localization::ExtPositionPacked(items)).encode()
}

fn with_header(packet: &RawPacket, header: u8) -> Vec<u8> {
    let mut bytes = packet.to_vec();
    bytes[0] = header;
    bytes
}

#[test]
fn opening_sends_rate_channel_power_arc_ard_address_and_ack_enable() {
    let fake = FakeUsb::new(0x9955);
    let engine = RadioEngine::new(fake.clone(), &uri("radio://0/80/2M/E7E7E7E7E7")).unwrap();
    assert_eq!(fake.take_events(), open_sequence(80));
    assert_eq!(engine.radio().version(), "99.55");
    assert!(engine.radio().supports_broadcast());
}

#[test]
fn data_rates_map_to_their_request_values() {
    for (rate, value) in [("250K", 0), ("1M", 1), ("2M", 2)] {
        let fake = FakeUsb::new(0x9955);
        RadioEngine::new(fake.clone(), &uri(&format!("radio://0/7/{rate}"))).unwrap();
        let events = fake.take_events();
        assert_eq!(events[0], UsbEvent::vendor(SET_DATA_RATE, value, &[]));
        assert_eq!(events[1], UsbEvent::vendor(SET_RADIO_CHANNEL, 7, &[]));
    }
}

#[test]
fn too_old_firmware_is_refused() {
    let fake = FakeUsb::new(0x0040);
    assert!(matches!(
        RadioEngine::new(fake.clone(), &uri("radio://0/80/2M")),
        Err(LinkError::Firmware { .. })
    ));
    assert!(fake.take_events().is_empty());
}

#[test]
fn safelink_handshake_then_toggle_bits_and_ack_payloads() {
    let fake = FakeUsb::new(0x9955);
    let mut engine = engine(&fake, "radio://0/80/2M/E7E7E7E7E7");
    let packet = positions(0xE7);

    // Handshake answered on the second try, then the packet with up = 0, down = 0; its ack
    // carries a console packet with down bit 0: new data.
    fake.no_ack(3)
        .ack(0, &SAFELINK_ENABLE)
        .ack(1, &[0x00, b'h', b'i']);
    let delivery = engine.send(DRONE, &packet).unwrap();
    assert_eq!(
        fake.take_events(),
        vec![
            UsbEvent::out(&SAFELINK_ENABLE),
            UsbEvent::read(),
            UsbEvent::out(&SAFELINK_ENABLE),
            UsbEvent::read(),
            UsbEvent::out(&with_header(&packet, 0x62)),
            UsbEvent::read(),
        ]
    );
    assert_eq!(
        delivery,
        Delivery::Acked {
            retries: 1,
            downlink: Some(RawPacket::new(0x00, b"hi").unwrap()),
        }
    );

    // Next: up = 1, down = 1. The ack repeats the old down bit (0): a repeat, dropped.
    fake.ack(0, &[0x00, b'h', b'i']);
    let delivery = engine.send(DRONE, &packet).unwrap();
    assert_eq!(
        fake.take_events(),
        vec![UsbEvent::out(&with_header(&packet, 0x6E)), UsbEvent::read()]
    );
    assert_eq!(
        delivery,
        Delivery::Acked {
            retries: 0,
            downlink: None
        }
    );

    // Then up = 0, down = 1; a null ack with the right down bit toggles down but is not data.
    fake.ack(0, &[0xF7, 0x01, 0x40]);
    let delivery = engine.send(DRONE, &null_packet()).unwrap();
    assert_eq!(
        fake.take_events(),
        vec![UsbEvent::out(&[0xF7]), UsbEvent::read()]
    );
    assert_eq!(
        delivery,
        Delivery::Acked {
            retries: 0,
            downlink: None
        }
    );

    // up = 1, down = 0.
    fake.ack(0, &[]);
    engine.send(DRONE, &null_packet()).unwrap();
    assert_eq!(
        fake.take_events(),
        vec![UsbEvent::out(&[0xFB]), UsbEvent::read()]
    );
    assert_eq!(fake.pending_replies(), 0);
}

#[test]
fn an_unacked_safelink_packet_is_replayed_before_the_next_one() {
    let fake = FakeUsb::new(0x9955);
    let mut engine = engine(&fake, "radio://0/80/2M");
    fake.ack(0, &SAFELINK_ENABLE).no_ack(3);
    let first = positions(1);
    assert_eq!(
        engine.send(DRONE, &first).unwrap(),
        Delivery::Lost { retries: 3 }
    );
    fake.take_events();

    // The replay keeps its bits (up 0); the new packet follows with up 1. The replay's ack
    // payload (a console packet) comes out of try_recv.
    fake.ack(2, &[0x00, b'x']).ack(0, &[]);
    let second = positions(2);
    assert_eq!(
        engine.send(DRONE, &second).unwrap(),
        Delivery::Acked {
            retries: 0,
            downlink: None
        }
    );
    assert_eq!(
        fake.take_events(),
        vec![
            UsbEvent::out(&with_header(&first, 0x62)),
            UsbEvent::read(),
            UsbEvent::out(&with_header(&second, 0x6E)),
            UsbEvent::read(),
        ]
    );
    assert_eq!(
        engine.take_extra_downlink(),
        Some((DRONE, RawPacket::new(0x00, b"x").unwrap()))
    );
}

#[test]
fn a_drone_that_never_answers_the_handshake_is_lost_and_retried_later() {
    let fake = FakeUsb::new(0x9955);
    let mut engine = engine(&fake, "radio://0/80/2M");
    for _ in 0..SAFELINK_ATTEMPTS {
        fake.no_ack(3);
    }
    assert_eq!(
        engine.send(DRONE, &positions(1)).unwrap(),
        Delivery::Lost { retries: 30 }
    );
    let events = fake.take_events();
    assert_eq!(events.len(), 2 * SAFELINK_ATTEMPTS);
    assert!(
        events
            .chunks(2)
            .all(|pair| pair == [UsbEvent::out(&SAFELINK_ENABLE), UsbEvent::read()])
    );
    // Next time the handshake runs again.
    fake.ack(0, &SAFELINK_ENABLE).ack(0, &[]);
    engine.send(DRONE, &positions(1)).unwrap();
    assert_eq!(fake.take_events()[0], UsbEvent::out(&SAFELINK_ENABLE));
}

#[test]
fn a_drone_without_safelink_gets_plain_packets() {
    let fake = FakeUsb::new(0x9955);
    let mut engine = engine(&fake, "radio://0/80/2M");
    for _ in 0..SAFELINK_ATTEMPTS {
        fake.ack(0, &[]);
    }
    fake.ack(0, &[]);
    let packet = positions(1);
    engine.send(DRONE, &packet).unwrap();
    let events = fake.take_events();
    assert_eq!(events.len(), 2 * SAFELINK_ATTEMPTS + 2);
    assert_eq!(
        events[2 * SAFELINK_ATTEMPTS],
        UsbEvent::out(&packet.to_vec())
    );
}

#[test]
fn safelink_off_sends_the_header_as_given_and_reports_every_ack_payload() {
    let fake = FakeUsb::new(0x9955);
    let mut engine = engine(&fake, "radio://0/80/2M/E7E7E7E701?safelink=0");
    let address = RadioAddress([0xE7, 0xE7, 0xE7, 0xE7, 0x01]);
    fake.ack(5, &[0x0C, b'a']).ack(0, &[0x0C, b'a']).no_ack(3);
    let packet = positions(1);
    let console = RawPacket::new(0x0C, b"a").unwrap();
    for expected in [
        Delivery::Acked {
            retries: 5,
            downlink: Some(console),
        },
        Delivery::Acked {
            retries: 0,
            downlink: Some(console),
        },
        Delivery::Lost { retries: 3 },
    ] {
        assert_eq!(engine.send(address, &packet).unwrap(), expected);
    }
    let mut expected = vec![UsbEvent::vendor(SET_RADIO_ADDRESS, 0, &address.0)];
    for _ in 0..3 {
        expected.extend([UsbEvent::out(&packet.to_vec()), UsbEvent::read()]);
    }
    assert_eq!(fake.take_events(), expected);
}

#[test]
fn broadcast_switches_address_and_acks_off_and_back_for_unicast() {
    let fake = FakeUsb::new(0x9955);
    let mut engine = engine(&fake, "radio://0/80/2M?safelink=0");
    let packet = positions(3);
    engine.broadcast(&packet).unwrap();
    engine.broadcast(&packet).unwrap();
    fake.ack(0, &[]);
    engine.send(DRONE, &packet).unwrap();
    assert_eq!(
        fake.take_events(),
        vec![
            UsbEvent::vendor(SET_RADIO_ADDRESS, 0, &[0xFF, 0xE7, 0xE7, 0xE7, 0xE7]),
            UsbEvent::vendor(ACK_ENABLE, 0, &[]),
            UsbEvent::out(&packet.to_vec()),
            // No bulk IN with acks off; the second broadcast needs no control request.
            UsbEvent::out(&packet.to_vec()),
            UsbEvent::vendor(SET_RADIO_ADDRESS, 0, &E7),
            UsbEvent::vendor(ACK_ENABLE, 1, &[]),
            UsbEvent::out(&packet.to_vec()),
            UsbEvent::read(),
        ]
    );
}

#[test]
fn two_equal_broadcasts_go_in_one_transfer() {
    let fake = FakeUsb::new(0x9955);
    let mut engine = engine(&fake, "radiobroadcast://0/80/2M");
    let items: Vec<PackedPosition> = (0..4)
        .map(|id| PackedPosition {
            id,
            pos_mm: [id.into(), 0, 0],
        })
        .collect();
    let full = |slice: &[PackedPosition]| {
        Uplink::Localization(Localization::ExtPositionPacked(
            BoundedVec::from_slice(slice).unwrap(),
        ))
        .encode()
    };
    let (a, b) = (full(&items), full(&items[..4]));
    engine.broadcast_pair(&a, &b).unwrap();
    let mut both = a.to_vec();
    both.extend(b.to_vec());
    assert_eq!(both.len(), 58);
    assert_eq!(
        fake.take_events(),
        vec![
            UsbEvent::vendor(SET_RADIO_ADDRESS, 0, &[0xFF, 0xE7, 0xE7, 0xE7, 0xE7]),
            UsbEvent::vendor(ACK_ENABLE, 0, &[]),
            UsbEvent::out(&both),
        ]
    );
    // Short packets would not be split by the firmware: they go one by one.
    let short = full(&items[..1]);
    engine.broadcast_pair(&short, &short).unwrap();
    assert_eq!(
        fake.take_events(),
        vec![
            UsbEvent::out(&short.to_vec()),
            UsbEvent::out(&short.to_vec())
        ]
    );
}

#[test]
fn a_broadcast_link_refuses_unicast_and_old_firmware_refuses_broadcast() {
    let fake = FakeUsb::new(0x9955);
    let mut engine = engine(&fake, "radiobroadcast://0/80/2M");
    assert!(matches!(
        engine.send(DRONE, &positions(1)),
        Err(LinkError::Unsupported(_))
    ));
    let old = FakeUsb::new(0x0054);
    let mut engine = RadioEngine::new(old.clone(), &uri("radio://0/80/2M")).unwrap();
    old.take_events();
    assert!(matches!(
        engine.broadcast(&positions(1)),
        Err(LinkError::Firmware { .. })
    ));
    assert!(old.take_events().is_empty());
}

#[test]
fn usb_errors_surface_as_link_errors_and_settings_are_resent_after_a_failure() {
    let fake = FakeUsb::new(0x9955);
    let mut engine = engine(&fake, "radio://0/80/2M?safelink=0");
    fake.fail_read(UsbError::Disconnected);
    assert!(matches!(
        engine.send(DRONE, &positions(1)),
        Err(LinkError::Usb(UsbError::Disconnected))
    ));
    fake.take_events();
    fake.fail_next_control(UsbError::Stall);
    assert!(engine.broadcast(&positions(1)).is_err());
    // The address request failed, so the next broadcast sends it again.
    engine.broadcast(&positions(1)).unwrap();
    let events = fake.take_events();
    let address_requests = events
        .iter()
        .filter(
            |e| matches!(e, UsbEvent::ControlOut { request, .. } if *request == SET_RADIO_ADDRESS),
        )
        .count();
    assert_eq!(address_requests, 2);
}

#[tokio::test]
async fn the_radio_link_runs_the_engine_on_its_thread() {
    let fake = FakeUsb::new(0x9955);
    let mut link =
        RadioLink::with_device(fake.clone(), &uri("radio://0/80/2M"), "fake".into()).unwrap();
    assert_eq!(fake.take_events(), open_sequence(80));
    fake.ack(0, &SAFELINK_ENABLE).ack(0, &[0x00, b'k']);
    let delivery = link.poll(DRONE).await.unwrap();
    assert_eq!(
        delivery,
        Delivery::Acked {
            retries: 0,
            downlink: Some(RawPacket::new(0x00, b"k").unwrap())
        }
    );
    link.broadcast(positions(9)).await.unwrap();
    assert_eq!(
        fake.take_events(),
        vec![
            UsbEvent::out(&SAFELINK_ENABLE),
            UsbEvent::read(),
            UsbEvent::out(&[0xF3]),
            UsbEvent::read(),
            UsbEvent::vendor(SET_RADIO_ADDRESS, 0, &[0xFF, 0xE7, 0xE7, 0xE7, 0xE7]),
            UsbEvent::vendor(ACK_ENABLE, 0, &[]),
            UsbEvent::out(&positions(9).to_vec()),
        ]
    );
    assert_eq!(link.try_recv().unwrap(), None);
}

// --- Crazyradio 2.0 inline mode (docs/crazyradio-inline-mode.md) ------------------------------

const DRONE_B: RadioAddress = RadioAddress([0xE7, 0xE7, 0xE7, 0xE7, 0x02]);

fn radio(fake: &FakeUsb, channel: u8, rate: crate::link::DataRate) -> Crazyradio<FakeUsb> {
    Crazyradio::new(fake.clone(), RadioSettings::new(channel, rate)).unwrap()
}

#[test]
fn inline_mode_needs_a_crazyradio_2_at_5_1_or_newer() {
    for (bcd, has) in [
        (0x0050, false), // Crazyradio PA 0.50
        (0x0054, false),
        (0x9955, false), // Crazyradio PA broadcast build
        (0x0302, false), // Crazyradio 2.0 3.2
        (0x0500, false),
        (0x0501, true),
        (0x0504, true),
        (0x0610, true),
    ] {
        assert_eq!(firmware_has_inline_mode(bcd), has, "{bcd:#06x}");
    }
}

#[test]
fn a_crazyradio_2_turns_inline_mode_on_after_the_settings() {
    let fake = FakeUsb::new(0x0504);
    let engine = RadioEngine::new(fake.clone(), &uri("radio://0/80/2M/E7E7E7E7E7")).unwrap();
    let mut want = open_sequence(80);
    // Last: each of the requests before it turns inline mode off on the dongle.
    want.push(UsbEvent::vendor(SET_INLINE_MODE, 1, &[]));
    assert_eq!(fake.take_events(), want);
    assert!(engine.radio().inline_mode());
}

#[test]
fn the_inline_header_carries_length_rate_ack_channel_and_address() {
    use crate::link::DataRate;
    let packet = [0x3C, 1, 2, 3];
    assert_eq!(
        encode_inline(DataRate::Mbps2, 80, DRONE_B, true, &packet).unwrap(),
        [12, 0x12, 80, 0xE7, 0xE7, 0xE7, 0xE7, 0x02, 0x3C, 1, 2, 3]
    );
    assert_eq!(
        encode_inline(DataRate::Mbps1, 0, RadioAddress::BROADCAST, false, &[0xFF]).unwrap()[..3],
        [9, 0x01, 0]
    );
    // What the dongle cannot carry is refused before it goes out.
    for (rate, channel) in [(DataRate::Kbps250, 80), (DataRate::Mbps2, 101)] {
        assert!(matches!(
            encode_inline(rate, channel, DRONE, true, &packet),
            Err(LinkError::InvalidSetting(_))
        ));
    }
    assert!(encode_inline(DataRate::Mbps2, 80, DRONE, true, &[]).is_err());
    assert!(encode_inline(DataRate::Mbps2, 80, DRONE, true, &[0; 33]).is_err());
}

#[test]
fn inline_mode_switches_drones_and_broadcasts_without_a_control_transfer() {
    use crate::link::DataRate;
    let fake = FakeUsb::new(0x0504);
    let mut r = radio(&fake, 80, DataRate::Mbps2);
    fake.take_events();
    fake.inline_ack(true, 2, &[0x0C, 7]);
    fake.inline_ack(false, 3, &[]);
    fake.inline_ack(false, 0, &[]);
    let a = r.send_acked(DRONE, &[0x3C, 1]).unwrap();
    assert_eq!(
        (a.acked, a.retries, a.payload.as_slice()),
        (true, 2, &[0x0C, 7][..])
    );
    let b = r.send_acked(DRONE_B, &[0x3C, 2]).unwrap();
    assert_eq!((b.acked, b.retries), (false, 3));
    r.send_broadcast(&[0xFF, 9]).unwrap();
    let out = |address: RadioAddress, ack: bool, packet: &[u8]| {
        UsbEvent::out(&encode_inline(DataRate::Mbps2, 80, address, ack, packet).unwrap())
    };
    assert_eq!(
        fake.take_events(),
        vec![
            out(DRONE, true, &[0x3C, 1]),
            UsbEvent::read(),
            out(DRONE_B, true, &[0x3C, 2]),
            UsbEvent::read(),
            // Broadcast: acks off in the header; the dongle still reports, and it is read.
            out(RadioAddress::BROADCAST, false, &[0xFF, 9]),
            UsbEvent::read(),
        ]
    );
    assert_eq!(fake.pending_replies(), 0);
}

#[test]
fn inline_mode_sends_a_broadcast_pair_as_two_packets() {
    use crate::link::DataRate;
    let fake = FakeUsb::new(0x0504);
    let mut r = radio(&fake, 80, DataRate::Mbps2);
    fake.take_events();
    fake.inline_ack(false, 0, &[]).inline_ack(false, 0, &[]);
    r.send_broadcast_pair(&[0x6E; 20], &[0x6F; 20]).unwrap();
    let events = fake.take_events();
    assert_eq!(events.len(), 4, "{events:?}");
    assert!(
        events
            .iter()
            .all(|e| !matches!(e, UsbEvent::ControlOut { .. }))
    );
}

#[test]
fn old_dongles_and_settings_inline_mode_cannot_carry_keep_the_control_requests() {
    use crate::link::DataRate;
    for (bcd, channel, rate) in [
        (0x9955, 80, DataRate::Mbps2),   // Crazyradio PA
        (0x0500, 80, DataRate::Mbps2),   // Crazyradio 2.0 before 5.1
        (0x0504, 80, DataRate::Kbps250), // 250K: not a 2.0 rate
        (0x0504, 110, DataRate::Mbps2),  // above channel 100
    ] {
        let fake = FakeUsb::new(bcd);
        let mut r = radio(&fake, channel, rate);
        let opened = fake.take_events();
        assert!(
            !opened.contains(&UsbEvent::vendor(SET_INLINE_MODE, 1, &[])),
            "{bcd:#06x} {channel} {rate}: {opened:?}"
        );
        assert!(!r.inline_mode());
        fake.ack(0, &[]).ack(0, &[]);
        r.send_acked(DRONE, &[0x3C]).unwrap();
        r.send_acked(DRONE_B, &[0x3C]).unwrap();
        assert_eq!(
            fake.take_events(),
            vec![
                UsbEvent::out(&[0x3C]),
                UsbEvent::read(),
                UsbEvent::vendor(SET_RADIO_ADDRESS, 0, &DRONE_B.0),
                UsbEvent::out(&[0x3C]),
                UsbEvent::read(),
            ],
            "{bcd:#06x}: a drone switch costs a control transfer"
        );
    }
}

#[test]
fn a_dongle_that_stalls_the_inline_request_stays_with_the_control_requests() {
    use crate::link::DataRate;
    let fake = FakeUsb::new(0x0504);
    fake.refuse_request(SET_INLINE_MODE);
    let mut r = radio(&fake, 80, DataRate::Mbps2);
    assert!(!r.inline_mode());
    fake.take_events();
    fake.ack(0, &[]);
    r.send_acked(DRONE_B, &[0x3C]).unwrap();
    assert_eq!(
        fake.take_events()[0],
        UsbEvent::vendor(SET_RADIO_ADDRESS, 0, &DRONE_B.0)
    );
}

#[test]
fn inline_reports_are_checked() {
    use super::driver::AckStatus;
    let ok = AckStatus::parse_inline(&[4, 0x21, 9, 8]).unwrap();
    assert_eq!((ok.acked, ok.retries, ok.payload), (true, 2, vec![9, 8]));
    // Extra bytes past the stated length are not payload.
    assert_eq!(
        AckStatus::parse_inline(&[3, 0x01, 9, 8]).unwrap().payload,
        [9]
    );
    assert!(matches!(
        AckStatus::parse_inline(&[2, 0x04]),
        Err(LinkError::InvalidSetting(_))
    ));
    for bad in [&[][..], &[2][..], &[5, 0x01, 1][..], &[1, 0x01][..]] {
        assert!(AckStatus::parse_inline(bad).is_err(), "{bad:?}");
    }
}

#[test]
fn in_inline_mode_channel_and_rate_changes_travel_with_the_next_packet() {
    use crate::link::DataRate;
    let fake = FakeUsb::new(0x0504);
    let mut r = radio(&fake, 80, DataRate::Mbps2);
    fake.take_events();
    r.set_channel(20).unwrap();
    r.set_data_rate(DataRate::Mbps1).unwrap();
    assert!(r.set_channel(101).is_err());
    assert!(r.set_data_rate(DataRate::Kbps250).is_err());
    fake.inline_ack(true, 0, &[]);
    r.send_acked(DRONE, &[0x3C]).unwrap();
    assert_eq!(
        fake.take_events(),
        vec![
            UsbEvent::out(&encode_inline(DataRate::Mbps1, 20, DRONE, true, &[0x3C]).unwrap()),
            UsbEvent::read(),
        ]
    );
}
