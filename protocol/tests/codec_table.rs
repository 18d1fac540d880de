//! Both directions of the codec, driven by the one table in `common/cases.rs`.

mod common;

use common::cases::{Case, cases};
use swarmdeck_protocol::{Downlink, RawPacket, Uplink};

#[test]
fn every_value_encodes_to_its_bytes() {
    for (name, case, bytes) in cases() {
        assert_eq!(case.encode().to_vec(), bytes, "{name}");
    }
}

#[test]
fn every_byte_vector_decodes_to_its_value() {
    for (name, case, bytes) in cases() {
        let raw = RawPacket::from_bytes(&bytes).unwrap();
        let decoded = match case {
            Case::Up(_) => Case::Up(Uplink::decode(&raw).unwrap_or_else(|e| panic!("{name}: {e}"))),
            Case::Down(_) => {
                Case::Down(Downlink::decode(&raw).unwrap_or_else(|e| panic!("{name}: {e}")))
            }
        };
        assert_eq!(decoded, case, "{name}");
    }
}

#[test]
fn decoding_ignores_the_link_bits() {
    for (name, case, bytes) in cases() {
        for link in 0..4 {
            let raw = RawPacket::from_bytes(&bytes).unwrap().with_link_bits(link);
            let ok = match &case {
                Case::Up(v) => Uplink::decode(&raw).as_ref() == Ok(v),
                Case::Down(v) => Downlink::decode(&raw).as_ref() == Ok(v),
            };
            assert!(ok, "{name} with link bits {link}");
        }
    }
}

#[test]
fn the_table_covers_every_port_that_has_packets() {
    let ports: std::collections::BTreeSet<u8> = cases().iter().map(|(_, _, b)| b[0] >> 4).collect();
    assert_eq!(
        ports.into_iter().collect::<Vec<_>>(),
        vec![0, 2, 3, 5, 6, 7, 8, 9, 13, 15]
    );
}
