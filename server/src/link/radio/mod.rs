//! The Crazyradio link: a Crazyradio PA / 2.0 over USB (as documented publicly: the Crazyradio safelink and broadcast address, the Crazyradio USB protocol).
//!
//! Layers, bottom up:
//! - [`usb`]: the [`UsbDevice`] trait (control and bulk transfers) and its real implementation
//!   with `nusb` ([`NusbDevice`]); [`fake::FakeUsb`] records and scripts transfers for tests.
//! - [`driver`]: [`Crazyradio`], the vendor requests and packet transfers of the dongle.
//! - [`RadioEngine`]: one radio talking to many drones: per-drone safelink (the `FF 05 01`
//!   handshake, the up/down toggle bits, replaying an unacknowledged packet before the next one
//!   so that the drone's duplicate filter never eats a new packet), and broadcast.
//! - [`RadioLink`]: the engine on its own thread (USB transfers block), behind [`Link`].

pub mod driver;
pub mod fake;
pub mod usb;

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex};

use swarmdeck_protocol::RawPacket;
use tokio::sync::oneshot;

pub use driver::{AckStatus, Crazyradio, Power, RadioSettings, format_version};
pub use usb::{NusbDevice, UsbDevice, UsbError};

use super::{Delivery, Link, LinkError, RadioAddress, RadioUri, is_null_header};

/// The safelink enable request and its expected ack payload.
pub const SAFELINK_ENABLE: [u8; 3] = [0xFF, 0x05, 0x01];
/// Handshake attempts before a drone counts as absent (as cflib and crazyflie-link do).
pub const SAFELINK_ATTEMPTS: usize = 10;

/// Safelink state with one drone.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Safelink {
    /// Not enabled yet (or the drone did not answer the handshake so far).
    Unknown,
    /// The drone answered the handshake wrongly: plain delivery to it.
    Unsupported,
    /// Enabled: the next up and expected down bits, and a packet that was sent but not acked.
    On {
        up: bool,
        down: bool,
        pending: Option<Vec<u8>>,
    },
}

/// One Crazyradio talking to many drones (synchronous; [`RadioLink`] runs it on a thread).
pub struct RadioEngine<D> {
    radio: Crazyradio<D>,
    safelink: bool,
    broadcast_only: bool,
    peers: HashMap<RadioAddress, Safelink>,
    extra_downlink: Arc<Mutex<VecDeque<(RadioAddress, RawPacket)>>>,
}

impl<D: UsbDevice> RadioEngine<D> {
    /// Configures the dongle for `uri` (channel, rate, power 0 dBm, ARC 3, ARD 32-byte ack,
    /// default address, acks on).
    pub fn new(device: D, uri: &RadioUri) -> Result<Self, LinkError> {
        let radio = Crazyradio::new(device, RadioSettings::new(uri.channel, uri.rate))?;
        Ok(Self {
            radio,
            safelink: uri.safelink && !uri.broadcast,
            broadcast_only: uri.broadcast,
            peers: HashMap::new(),
            extra_downlink: Arc::default(),
        })
    }

    /// The driver, for inspection.
    pub fn radio(&self) -> &Crazyradio<D> {
        &self.radio
    }

    /// Downlink packets that arrived in the ack of a replayed packet (handed out by
    /// [`Link::try_recv`]).
    pub fn take_extra_downlink(&mut self) -> Option<(RadioAddress, RawPacket)> {
        self.extra_downlink
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop_front()
    }

    /// Sends `packet` to the drone at `to` and returns what its radio answered.
    pub fn send(&mut self, to: RadioAddress, packet: &RawPacket) -> Result<Delivery, LinkError> {
        if self.broadcast_only {
            return Err(LinkError::Unsupported("unicast on a broadcast link"));
        }
        let bytes = packet.to_vec();
        if !self.safelink {
            let status = self.radio.send_acked(to, &bytes)?;
            return Ok(plain_delivery(&status));
        }
        let state = self.peers.entry(to).or_insert(Safelink::Unknown).clone();
        match state {
            Safelink::Unsupported => {
                let status = self.radio.send_acked(to, &bytes)?;
                Ok(plain_delivery(&status))
            }
            Safelink::Unknown => match self.handshake(to)? {
                Some(retries) => Ok(Delivery::Lost { retries }),
                None => self.send(to, packet),
            },
            Safelink::On { pending, .. } => {
                if let Some(old) = pending {
                    match self.send_safe(to, &old)? {
                        Delivery::Lost { retries } => return Ok(Delivery::Lost { retries }),
                        Delivery::Acked {
                            downlink: Some(d), ..
                        } => self
                            .extra_downlink
                            .lock()
                            .unwrap_or_else(|e| e.into_inner())
                            .push_back((to, d)),
                        _ => {}
                    }
                }
                self.send_safe(to, &bytes)
            }
        }
    }

    /// Runs the safelink handshake with `to`. `Ok(None)`: the drone answered (safelink on, or
    /// marked unsupported); `Ok(Some(retries))`: no ack at all, try again later.
    fn handshake(&mut self, to: RadioAddress) -> Result<Option<u8>, LinkError> {
        let mut answered = false;
        let mut retries = 0u8;
        for _ in 0..SAFELINK_ATTEMPTS {
            let status = self.radio.send_acked(to, &SAFELINK_ENABLE)?;
            retries = retries.saturating_add(status.retries);
            if status.acked {
                answered = true;
                if status.payload == SAFELINK_ENABLE {
                    self.peers.insert(
                        to,
                        Safelink::On {
                            up: false,
                            down: false,
                            pending: None,
                        },
                    );
                    return Ok(None);
                }
            }
        }
        if answered {
            self.peers.insert(to, Safelink::Unsupported);
            Ok(None)
        } else {
            Ok(Some(retries))
        }
    }

    /// One safelink transmission of `bytes` (header link bits replaced).
    fn send_safe(&mut self, to: RadioAddress, bytes: &[u8]) -> Result<Delivery, LinkError> {
        let Some(Safelink::On { up, down, .. }) = self.peers.get(&to).cloned() else {
            return Err(LinkError::Closed);
        };
        let mut out = bytes.to_vec();
        out[0] = (out[0] & 0xF3) | (u8::from(up) << 3) | (u8::from(down) << 2);
        let status = self.radio.send_acked(to, &out)?;
        let (new_up, mut new_down, pending, delivery);
        if status.acked {
            new_up = !up;
            new_down = down;
            pending = None;
            let mut downlink = None;
            if let Some(&first) = status.payload.first()
                && (first & 0x04 != 0) == down
            {
                new_down = !down;
                downlink = crtp_downlink(&status.payload);
            }
            delivery = Delivery::Acked {
                retries: status.retries,
                downlink,
            };
        } else {
            new_up = up;
            new_down = down;
            pending = Some(bytes.to_vec());
            delivery = Delivery::Lost {
                retries: status.retries,
            };
        }
        self.peers.insert(
            to,
            Safelink::On {
                up: new_up,
                down: new_down,
                pending,
            },
        );
        Ok(delivery)
    }

    /// Sends `packet` to every drone on the channel, without acknowledgement.
    pub fn broadcast(&mut self, packet: &RawPacket) -> Result<(), LinkError> {
        self.radio.send_broadcast(&packet.to_vec())
    }

    /// Sends two broadcast packets, in one USB transfer when they have the same length.
    pub fn broadcast_pair(
        &mut self,
        first: &RawPacket,
        second: &RawPacket,
    ) -> Result<(), LinkError> {
        self.radio
            .send_broadcast_pair(&first.to_vec(), &second.to_vec())
    }
}

/// The downlink of a plain (non-safelink) ack.
fn plain_delivery(status: &AckStatus) -> Delivery {
    if status.acked {
        Delivery::Acked {
            retries: status.retries,
            downlink: crtp_downlink(&status.payload),
        }
    } else {
        Delivery::Lost {
            retries: status.retries,
        }
    }
}

/// The CRTP packet in an ack payload; empty and null acks carry none.
fn crtp_downlink(payload: &[u8]) -> Option<RawPacket> {
    let &first = payload.first()?;
    if is_null_header(first) {
        return None;
    }
    RawPacket::from_bytes(payload).ok()
}

enum Request {
    Send(
        RadioAddress,
        RawPacket,
        oneshot::Sender<Result<Delivery, LinkError>>,
    ),
    Broadcast(RawPacket, oneshot::Sender<Result<(), LinkError>>),
}

/// A Crazyradio behind [`Link`]. The engine runs on its own thread (USB transfers block for
/// about a millisecond each); requests go to it one at a time through a bounded channel, so a
/// dropped future loses its answer but never the radio's safelink state.
pub struct RadioLink {
    requests: tokio::sync::mpsc::Sender<Request>,
    extra_downlink: Arc<Mutex<VecDeque<(RadioAddress, RawPacket)>>>,
    description: String,
}

impl RadioLink {
    /// Opens the Crazyradio `uri` names. No dongle (or no USB at all): [`LinkError::NoDongle`].
    pub async fn open(uri: &RadioUri) -> Result<Self, LinkError> {
        let uri = uri.clone();
        let opened = tokio::task::spawn_blocking(move || {
            let device = NusbDevice::open(&uri.dongle)?;
            let serial = device.serial().unwrap_or("no serial").to_owned();
            let description = format!(
                "Crazyradio (firmware {}, serial {serial}) on channel {} at {}",
                format_version(device.device_version()),
                uri.channel,
                uri.rate
            );
            Self::with_device(device, &uri, description)
        })
        .await;
        opened.unwrap_or_else(|_| {
            Err(LinkError::NoDongle {
                dongle: None,
                reason: "the USB stack failed while opening the dongle".into(),
            })
        })
    }

    /// A link over any [`UsbDevice`] (tests pass a [`fake::FakeUsb`]). Configures the dongle
    /// on the calling thread, then starts the worker thread.
    pub fn with_device<D: UsbDevice + 'static>(
        device: D,
        uri: &RadioUri,
        description: String,
    ) -> Result<Self, LinkError> {
        let mut engine = RadioEngine::new(device, uri)?;
        let extra_downlink = Arc::clone(&engine.extra_downlink);
        let (requests, mut inbox) = tokio::sync::mpsc::channel::<Request>(1);
        std::thread::Builder::new()
            .name("crazyradio".into())
            .spawn(move || {
                while let Some(request) = inbox.blocking_recv() {
                    match request {
                        Request::Send(to, packet, reply) => {
                            let _ = reply.send(engine.send(to, &packet));
                        }
                        Request::Broadcast(packet, reply) => {
                            let _ = reply.send(engine.broadcast(&packet));
                        }
                    }
                }
            })?;
        Ok(Self {
            requests,
            extra_downlink,
            description,
        })
    }

    /// What this link is, for a human.
    pub fn describe(&self) -> String {
        self.description.clone()
    }

    async fn call<T>(
        &self,
        make: impl FnOnce(oneshot::Sender<Result<T, LinkError>>) -> Request,
    ) -> Result<T, LinkError> {
        let (tx, rx) = oneshot::channel();
        self.requests
            .send(make(tx))
            .await
            .map_err(|_| LinkError::Closed)?;
        rx.await.map_err(|_| LinkError::Closed)?
    }
}

impl Link for RadioLink {
    async fn send(&mut self, to: RadioAddress, packet: RawPacket) -> Result<Delivery, LinkError> {
        self.call(|tx| Request::Send(to, packet, tx)).await
    }

    async fn broadcast(&mut self, packet: RawPacket) -> Result<(), LinkError> {
        self.call(|tx| Request::Broadcast(packet, tx)).await
    }

    fn try_recv(&mut self) -> Result<Option<(RadioAddress, RawPacket)>, LinkError> {
        Ok(self
            .extra_downlink
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop_front())
    }
}

#[cfg(test)]
mod tests;
