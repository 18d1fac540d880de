//! The simulated link: the server's side of the in-process radio medium.
//!
//! The medium itself (airtime, loss, retries, the drones' radio chips and their downlink
//! queues) belongs to the simulator; it plugs in through [`SimMedium`]. [`SimLink`] turns it
//! into a [`Link`]. [`LoopbackRadio`] is a minimal in-memory medium for tests: every drone is
//! in range, every packet arrives, drones' replies are queued by the test.
//!
//! The medium answers with the same bytes a Crazyradio would (ack flag, retries, raw ack
//! payload), so the null-ack filtering is shared with the real radio. Safelink is not run on
//! the simulated link: a simulated medium delivers each packet at most once.

use std::collections::{HashMap, VecDeque};

use swarmdeck_protocol::RawPacket;

use super::{DataRate, Delivery, Link, LinkError, RadioAddress, is_null_header};

/// Where a simulated radio transmits: channel and data rate (a drone hears only its own).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SimChannel {
    /// RF channel, 0..=125.
    pub channel: u8,
    /// Data rate.
    pub rate: DataRate,
}

/// What the medium answered to a unicast packet, as a Crazyradio reports it.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SimAck {
    /// The drone's radio acknowledged.
    pub acked: bool,
    /// Retransmissions made, 0..=15.
    pub retries: u8,
    /// The ack payload: the drone's next downlink packet (header + payload), or empty.
    pub payload: Vec<u8>,
}

/// What the server needs from the simulator's radio medium. The simulator runs in lock-step
/// with a virtual clock: each call happens at the simulator's current time, and the medium
/// accounts the airtime and delivers the bytes to the firmware of the drones in range.
pub trait SimMedium: Send {
    /// Transmits one packet (1..=32 bytes, CRTP header first) to the drone listening on
    /// `address`, with acknowledgements and automatic retries, and returns its ack.
    fn unicast(&mut self, on: SimChannel, address: RadioAddress, bytes: &[u8]) -> SimAck;
    /// Transmits one packet to the broadcast address `FF E7 E7 E7 E7`: every drone on the
    /// channel may receive it (each with its own loss), none acknowledges it.
    fn broadcast(&mut self, on: SimChannel, bytes: &[u8]);
}

/// A [`Link`] over a simulated medium.
#[derive(Debug)]
pub struct SimLink<R> {
    radio: R,
    on: SimChannel,
}

impl<R: SimMedium> SimLink<R> {
    /// A link transmitting on `on` through `radio`.
    pub fn new(radio: R, on: SimChannel) -> Self {
        Self { radio, on }
    }

    /// The medium (its clock, statistics).
    pub fn radio(&self) -> &R {
        &self.radio
    }

    /// The medium, for tests and for stepping the simulator.
    pub fn radio_mut(&mut self) -> &mut R {
        &mut self.radio
    }
}

impl<R: SimMedium> Link for SimLink<R> {
    async fn send(&mut self, to: RadioAddress, packet: RawPacket) -> Result<Delivery, LinkError> {
        let ack = self.radio.unicast(self.on, to, &packet.to_vec());
        Ok(if ack.acked {
            let downlink = match ack.payload.first() {
                Some(&h) if !is_null_header(h) => RawPacket::from_bytes(&ack.payload).ok(),
                _ => None,
            };
            Delivery::Acked {
                retries: ack.retries,
                downlink,
            }
        } else {
            Delivery::Lost {
                retries: ack.retries,
            }
        })
    }

    async fn broadcast(&mut self, packet: RawPacket) -> Result<(), LinkError> {
        self.radio.broadcast(self.on, &packet.to_vec());
        Ok(())
    }

    fn try_recv(&mut self) -> Result<Option<(RadioAddress, RawPacket)>, LinkError> {
        Ok(None)
    }
}

/// A drone of the loopback medium.
#[derive(Debug, Default)]
pub struct LoopbackDrone {
    /// Every packet the drone received (unicast and broadcast), in order.
    pub received: Vec<Vec<u8>>,
    /// Packets the drone will send back, one per ack.
    pub downlink: VecDeque<Vec<u8>>,
}

/// An in-memory medium: every drone on the channel is reached, every packet is acked.
#[derive(Debug, Default)]
pub struct LoopbackRadio {
    drones: HashMap<(SimChannel, RadioAddress), LoopbackDrone>,
}

impl LoopbackRadio {
    /// An empty medium.
    pub fn new() -> Self {
        Self::default()
    }

    /// Puts a drone at `address` on `on` (or returns the one there).
    pub fn drone(&mut self, on: SimChannel, address: RadioAddress) -> &mut LoopbackDrone {
        self.drones.entry((on, address)).or_default()
    }
}

impl SimMedium for LoopbackRadio {
    fn unicast(&mut self, on: SimChannel, address: RadioAddress, bytes: &[u8]) -> SimAck {
        match self.drones.get_mut(&(on, address)) {
            Some(drone) => {
                drone.received.push(bytes.to_vec());
                SimAck {
                    acked: true,
                    retries: 0,
                    payload: drone.downlink.pop_front().unwrap_or_default(),
                }
            }
            None => SimAck {
                acked: false,
                retries: 3,
                payload: Vec::new(),
            },
        }
    }

    fn broadcast(&mut self, on: SimChannel, bytes: &[u8]) {
        for ((channel, _), drone) in &mut self.drones {
            if *channel == on {
                drone.received.push(bytes.to_vec());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::null_packet;

    const ON: SimChannel = SimChannel {
        channel: 80,
        rate: DataRate::Mbps2,
    };

    #[tokio::test]
    async fn loopback_acks_with_queued_downlink_and_broadcasts_reach_the_channel() {
        let a = RadioAddress::from_u64(0xE7E7E7E701);
        let b = RadioAddress::from_u64(0xE7E7E7E702);
        let mut radio = LoopbackRadio::new();
        radio
            .drone(ON, a)
            .downlink
            .push_back(vec![0x00, b'o', b'k']);
        radio
            .drone(ON, b)
            .downlink
            .push_back(vec![0xF3, 0x01, 0x30]);
        let other = SimChannel { channel: 10, ..ON };
        radio.drone(other, a);
        let mut link = SimLink::new(radio, ON);

        assert_eq!(
            link.poll(a).await.unwrap(),
            Delivery::Acked {
                retries: 0,
                downlink: Some(RawPacket::new(0x00, b"ok").unwrap())
            }
        );
        // A null ack (RSSI report) is not data.
        assert_eq!(
            link.poll(b).await.unwrap(),
            Delivery::Acked {
                retries: 0,
                downlink: None
            }
        );
        let absent = RadioAddress::from_u64(0xE7E7E7E703);
        assert_eq!(
            link.poll(absent).await.unwrap(),
            Delivery::Lost { retries: 3 }
        );
        link.broadcast(null_packet()).await.unwrap();
        let radio = link.radio_mut();
        assert_eq!(radio.drone(ON, a).received, vec![vec![0xFF], vec![0xFF]]);
        assert_eq!(radio.drone(ON, b).received.len(), 2);
        assert!(radio.drone(other, a).received.is_empty());
    }
}
