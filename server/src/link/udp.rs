//! CRTP over UDP: one CRTP packet (header byte + 0..=30 payload bytes) per datagram, nothing
//! else: no framing, no checksum, no connect message. This is what cflib 0.1.34's UDP driver
//! sends and accepts (observed against a local socket: `cflib.crtp.udpdriver` sends
//! `CRTPPacket(port 6, channel 2)` as `6e 01 02 …` and a null packet as `ff`, and parses a
//! reply datagram `00 68 69` as a port-0 packet "hi"). A peer (simulator or SITL) answers
//! on the same socket.
//!
//! UDP has no acknowledgements: [`Link::send`] gives [`Delivery::Sent`] and the drone's packets
//! come out of [`Link::try_recv`]. One socket reaches one drone, so the address argument is
//! not used and a broadcast is a plain datagram to that drone.

use std::net::SocketAddr;

use swarmdeck_protocol::RawPacket;
use tokio::net::UdpSocket;

use super::{Delivery, Link, LinkError, RadioAddress};

/// Largest datagram that carries a CRTP packet [bytes].
const MAX_DATAGRAM: usize = 32;

/// A UDP link to one drone (or simulator endpoint).
#[derive(Debug)]
pub struct UdpLink {
    socket: UdpSocket,
    peer: SocketAddr,
    /// Datagrams that were not CRTP packets (empty or too long), dropped.
    malformed: u64,
}

impl UdpLink {
    /// Binds an ephemeral local port and connects it to `peer`.
    pub async fn connect(peer: SocketAddr) -> Result<Self, LinkError> {
        let local: SocketAddr = if peer.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
        };
        let socket = UdpSocket::bind(local).await?;
        socket.connect(peer).await?;
        Ok(Self {
            socket,
            peer,
            malformed: 0,
        })
    }

    /// What this link is, for a human.
    pub fn describe(&self) -> String {
        match self.socket.local_addr() {
            Ok(local) => format!("CRTP over UDP from {local} to {}", self.peer),
            Err(_) => format!("CRTP over UDP to {}", self.peer),
        }
    }

    /// The local address of the socket.
    pub fn local_addr(&self) -> Result<SocketAddr, LinkError> {
        Ok(self.socket.local_addr()?)
    }

    /// Datagrams dropped because they were not CRTP packets.
    pub fn malformed(&self) -> u64 {
        self.malformed
    }

    /// Waits for the next downlink packet.
    pub async fn recv(&mut self) -> Result<RawPacket, LinkError> {
        let mut buf = [0u8; MAX_DATAGRAM + 1];
        loop {
            let n = self.socket.recv(&mut buf).await?;
            match buf.get(..n).map(RawPacket::from_bytes) {
                Some(Ok(packet)) if n <= MAX_DATAGRAM => return Ok(packet),
                _ => self.malformed += 1,
            }
        }
    }

    async fn send_datagram(&self, packet: &RawPacket) -> Result<(), LinkError> {
        let (bytes, len) = packet.to_bytes();
        self.socket.send(&bytes[..len]).await?;
        Ok(())
    }
}

impl Link for UdpLink {
    async fn send(&mut self, _to: RadioAddress, packet: RawPacket) -> Result<Delivery, LinkError> {
        self.send_datagram(&packet).await?;
        Ok(Delivery::Sent)
    }

    async fn broadcast(&mut self, packet: RawPacket) -> Result<(), LinkError> {
        self.send_datagram(&packet).await
    }

    fn try_recv(&mut self) -> Result<Option<(RadioAddress, RawPacket)>, LinkError> {
        let mut buf = [0u8; MAX_DATAGRAM + 1];
        loop {
            match self.socket.try_recv(&mut buf) {
                Ok(n) => match buf.get(..n).map(RawPacket::from_bytes) {
                    Some(Ok(packet)) if n <= MAX_DATAGRAM => {
                        return Ok(Some((super::DEFAULT_ADDRESS, packet)));
                    }
                    _ => self.malformed += 1,
                },
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(None),
                Err(e) => return Err(e.into()),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use swarmdeck_protocol::localization::{Localization, PackedPosition};
    use swarmdeck_protocol::{BoundedVec, Uplink};

    use super::*;
    use crate::link::{DEFAULT_ADDRESS, null_packet};

    async fn peer() -> (UdpSocket, UdpLink) {
        let drone = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let link = UdpLink::connect(drone.local_addr().unwrap()).await.unwrap();
        (drone, link)
    }

    async fn recv_from(socket: &UdpSocket) -> (Vec<u8>, SocketAddr) {
        let mut buf = [0u8; 64];
        let (n, from) = tokio::time::timeout(Duration::from_secs(5), socket.recv_from(&mut buf))
            .await
            .unwrap()
            .unwrap();
        (buf[..n].to_vec(), from)
    }

    #[tokio::test]
    async fn each_packet_is_one_datagram_of_header_and_payload() {
        let (drone, mut link) = peer().await;
        let items = BoundedVec::from_slice(&[PackedPosition {
            id: 1,
            pos_mm: [0x0302, 0x0504, 0x0706],
        }])
        .unwrap();
        let packet = Uplink::Localization(Localization::ExtPositionPacked(items)).encode();
        assert_eq!(
            link.send(DEFAULT_ADDRESS, packet).await.unwrap(),
            Delivery::Sent
        );
        link.poll(DEFAULT_ADDRESS).await.unwrap();
        link.broadcast(null_packet()).await.unwrap();
        let (first, from) = recv_from(&drone).await;
        // The bytes cflib 0.1.34 sends for the same packet: header 0x6E, then the payload.
        assert_eq!(first, vec![0x6E, 1, 2, 3, 4, 5, 6, 7]);
        assert_eq!(from, link.local_addr().unwrap());
        assert_eq!(recv_from(&drone).await.0, vec![0xFF]);
        assert_eq!(recv_from(&drone).await.0, vec![0xFF]);
    }

    #[tokio::test]
    async fn reply_datagrams_are_downlink_packets_and_junk_is_dropped() {
        let (drone, mut link) = peer().await;
        link.poll(DEFAULT_ADDRESS).await.unwrap();
        let (_, client) = recv_from(&drone).await;
        drone.send_to(&[], client).await.unwrap();
        drone.send_to(&[0u8; 40], client).await.unwrap();
        drone.send_to(&[0x00, b'h', b'i'], client).await.unwrap();
        let packet = tokio::time::timeout(Duration::from_secs(5), link.recv())
            .await
            .unwrap()
            .unwrap();
        assert_eq!(packet, RawPacket::new(0x00, b"hi").unwrap());
        assert_eq!(link.malformed(), 2);
        drone.send_to(&[0x5C, 1, 2], client).await.unwrap();
        // try_recv does not wait: spin until the datagram is there.
        let got = tokio::time::timeout(Duration::from_secs(5), async {
            loop {
                if let Some(got) = link.try_recv().unwrap() {
                    return got;
                }
                tokio::time::sleep(Duration::from_millis(1)).await;
            }
        })
        .await
        .unwrap();
        assert_eq!(
            got,
            (DEFAULT_ADDRESS, RawPacket::new(0x5C, &[1, 2]).unwrap())
        );
        assert_eq!(link.try_recv().unwrap(), None);
    }
}
