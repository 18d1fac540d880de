//! The Crazyradio link down to the USB boundary: every control request and bulk transfer,
//! byte for byte, against [`FakeUsb`].

use swarmdeck_protocol::localization::{Localization, PackedPosition};
use swarmdeck_protocol::{BoundedVec, RawPacket, Uplink};

use super::driver::{
    ACK_ENABLE, SET_DATA_RATE, SET_RADIO_ADDRESS, SET_RADIO_ARC, SET_RADIO_ARD, SET_RADIO_CHANNEL,
    SET_RADIO_POWER,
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
