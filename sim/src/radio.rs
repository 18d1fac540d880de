//! The simulated radio medium: one Crazyradio (the ESB primary transmitter, PTX) talking to
//! drones that are reachable only through CRTP bytes (as documented publicly: the Crazyradio safelink and broadcast address, the Crazyradio USB protocol).
//!
//! The Crazyradio is the only one that transmits on its own initiative: every uplink packet is
//! a USB OUT transfer, sent on the air, and (unless it is a broadcast) answered by the drone's
//! ESB acknowledgement, whose payload is the *only* downlink. So the host has to keep sending
//! (a [`NULL_PACKET`] when it has nothing to say) to poll telemetry. A packet whose ack does not
//! come back is retransmitted up to [`RadioConfig::arc`] times, [`RadioConfig::ard_us`] apart;
//! the USB status byte reports the retry count (bits 4–7) and whether an ack came (bit 0).
//!
//! [`SimRadio`] is that dongle and its air: a FIFO send queue, per-packet airtime, loss per
//! direction, retries, latency. It is pure and deterministic: time is passed in
//! ([`SimRadio::poll`]), never read, and every loss draw comes from the radio's own RNG stream
//! (seeded by [`RadioConfig::seed`]), in a fixed order. The drones are whatever implements
//! [`RadioEndpoint`] (the firmware's CRTP side in the world); the medium never decodes what it
//! carries.
//!
//! # Airtime model (defaults at 2 Mbit/s)
//!
//! One ESB packet on the air is preamble (1 byte) + address (5 bytes) + packet control field
//! (9 bits: 6 length, 2 PID, 1 no-ack) + payload (0–32 bytes) + CRC (2 bytes) = `73 + 8·n`
//! bits ([`DataRate::air_time_us`]): 41 µs for a 1-byte null packet, 161 µs for a full CRTP
//! packet (31 bytes), 37 µs for an empty ack. Around that (nRF24L01+ datasheet timings):
//!
//! | phase | default | parameter |
//! |---|---|---|
//! | USB OUT transfer and dongle handling, before the air | 210 µs | [`RadioConfig::usb_out_us`] |
//! | PLL settling, standby → TX, before every attempt | 130 µs | [`RadioConfig::tx_settle_us`] |
//! | uplink packet | 41–161 µs | — |
//! | drone RX → TX turnaround before its ack | 130 µs | [`RadioConfig::ack_turnaround_us`] |
//! | ack packet (with payload) | 37–161 µs | — |
//! | no ack: wait before the retransmission (ARD) | 500 µs | [`RadioConfig::ard_us`] |
//! | USB IN transfer (status + ack payload), unicast only | 210 µs | [`RadioConfig::usb_in_us`] |
//! | switching the dongle to another address | 0 µs | [`RadioConfig::address_switch_us`] |
//!
//! A full-size acked exchange (31 bytes up, 31 bytes of ack payload, no retry) is
//! `210 + 130 + 161 + 130 + 161 + 210 = 1002 µs`: ≈ 1,000 packets/s, the figure quoted for a
//! Crazyradio at 2 Mbit/s (the two USB transfers, not the air, are most of it). A null poll
//! with an empty ack takes 758 µs. A broadcast has no ack and no IN transfer (the Crazyradio USB protocol: "with ack
//! disabled there is no IN transaction"): `210 + 130 + 161 = 501 µs` for a full packet. The
//! default ARD of 500 µs is what the Crazyradio's "ARD by ack length" setting (`0xA0`, 32-byte
//! ack) needs at 2 Mbit/s: turnaround + a 32-byte ack = 295 µs, rounded up to the 250 µs steps
//! of the nRF24 ([`ard_for_ack_us`]). An ack that would not fit in the ARD is never heard.
//! `address_switch_us` is 0 for a Crazyradio 2.0 in inline mode (the address rides with each
//! packet); a Crazyradio PA shared between drones needs a `SET_RADIO_ADDRESS` control transfer
//! per switch (set it to ≈ 1,000 µs to model that).
//!
//! # Loss, retries, duplicates
//!
//! Each attempt draws an uplink loss (probability [`LinkConditions::uplink_loss`]) and, if the
//! drone heard it, an ack loss ([`LinkConditions::ack_loss`]); independent Bernoulli draws. If
//! the drone heard the packet it gets the bytes ([`RadioEndpoint::deliver`]) and hands over its
//! ack payload ([`RadioEndpoint::ack_payload`]), whether or not that ack then gets through. So
//! a lost ack means the drone sees the same bytes again on the retry, and the ack payload it
//! gave away is gone unless its link layer keeps it. The medium leaves this to the ends, as the
//! real air does: **safelink** (the Crazyradio safelink and broadcast address) is the two toggle bits in the CRTP header (bit 3 uplink,
//! bit 2 downlink) that the host sets and the drone's nRF checks; the medium carries them as
//! any other bits, so a drone with safelink drops the duplicates and re-sends unconfirmed
//! downlink packets, and a drone without it sees every duplicate. [`SafelinkHost`] is the host
//! side of that protocol. Safelink is stop-and-wait: the host must have at most one packet per
//! drone in the queue. After `1 + arc` failed attempts the packet is [`RadioEvent::Lost`]; what
//! to do then (cflib resends it) is the host's business.
//!
//! # Latency
//!
//! `latency_us` of an event = time in the queue (behind other packets) + the exchange
//! (USB, air, retries) + [`RadioConfig::host_latency_us`] (a fixed delay of the host's USB
//! stack and threads that does not occupy the radio). A packet sent between two polls is
//! stamped with the time of the latest poll ([`SimRadio::now_us`]).
//!
//! # Limits
//!
//! One radio owns its channel: two `SimRadio`s on the same channel do not collide. Losses are
//! memoryless (no burst model), the same for every packet length, and every registered drone
//! listens on the radio's channel and data rate.

use std::collections::{BTreeMap, VecDeque};

use rand_core::{RngCore, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use swarmdeck_protocol::{DecodeError, Payload, RawPacket, Uplink};

/// Most bytes in one ESB payload (the radio's limit; a CRTP packet uses at most 31).
pub const ESB_MAX_PAYLOAD: usize = 32;
/// The 1-byte null packet (`0xFF`: port 15, channel 3) the host sends to poll for ack payloads.
pub const NULL_PACKET: u8 = 0xFF;
/// Length of the cflib link-quality window, in packets.
pub const LINK_QUALITY_WINDOW: usize = 100;
/// The nRF24's retransmit-delay step [µs] (ARD is `(n + 1)·250 µs`, n = 0..=15).
pub const ARD_STEP_US: u32 = 250;
/// Largest ARD the nRF24 supports [µs].
pub const MAX_ARD_US: u32 = 4000;
/// Largest ARC (automatic retransmit count) the nRF24 supports.
pub const MAX_ARC: u8 = 15;
/// Highest Crazyradio PA channel (2400 + 125 MHz).
pub const MAX_CHANNEL: u8 = 125;
/// Bits of an ESB packet besides its payload: preamble 8, address 40, PCF 9, CRC 16.
pub const ESB_OVERHEAD_BITS: u32 = 8 + 40 + 9 + 16;
/// Margin [µs] for the drone's processing in [`ard_for_ack_us`].
pub const ARD_MARGIN_US: u32 = 20;

/// A 5-byte (40-bit) ESB address, as in the URI `radio://0/80/2M/E7E7E7E7E7` (first hex byte
/// = first address byte given to the dongle).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RadioAddress(u64);

impl RadioAddress {
    /// The Crazyflie's default address `E7E7E7E7E7` (`RADIO_ADDRESS`, `config.h`).
    pub const DEFAULT: Self = Self(0xE7_E7E7_E7E7);
    /// The broadcast address `FFE7E7E7E7` every Crazyflie also listens on (its pipe 1).
    pub const BROADCAST: Self = Self(0xFF_E7E7_E7E7);

    /// An address from its 40-bit value; fails for anything wider.
    pub fn new(value: u64) -> Result<Self, RadioError> {
        if value >> 40 == 0 {
            Ok(Self(value))
        } else {
            Err(RadioError::InvalidAddress(value))
        }
    }

    /// The 40-bit value.
    pub fn value(self) -> u64 {
        self.0
    }

    /// The address from its 5 bytes in URI order (`[0xE7; 5]`).
    pub fn from_bytes(bytes: [u8; 5]) -> Self {
        Self(bytes.iter().fold(0, |v, &b| (v << 8) | u64::from(b)))
    }

    /// The 5 bytes in URI order (the order sent to the dongle).
    pub fn to_bytes(self) -> [u8; 5] {
        let b = self.0.to_be_bytes();
        [b[3], b[4], b[5], b[6], b[7]]
    }
}

impl core::fmt::Display for RadioAddress {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{:010X}", self.0)
    }
}

/// The ESB data rate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum DataRate {
    /// 250 kbit/s (Crazyradio PA only).
    Kbps250,
    /// 1 Mbit/s.
    Mbps1,
    /// 2 Mbit/s (the Crazyflie's default).
    #[default]
    Mbps2,
}

impl DataRate {
    /// Bits per second.
    pub fn bits_per_s(self) -> u32 {
        match self {
            Self::Kbps250 => 250_000,
            Self::Mbps1 => 1_000_000,
            Self::Mbps2 => 2_000_000,
        }
    }

    /// Time on the air [µs, rounded up] of one ESB packet with `payload_len` payload bytes:
    /// `(73 + 8·payload_len)` bits at this rate.
    pub fn air_time_us(self, payload_len: usize) -> u32 {
        let bits = u64::from(ESB_OVERHEAD_BITS) + 8 * payload_len as u64;
        let rate = u64::from(self.bits_per_s());
        (bits * 1_000_000).div_ceil(rate) as u32
    }
}

/// The ARD [µs] the Crazyradio's "ARD by ack length" mode needs for acks of up to
/// `ack_len` payload bytes: turnaround (130 µs) + the ack's airtime + [`ARD_MARGIN_US`],
/// rounded up to the nRF24's 250 µs steps (500 µs for a 32-byte ack at 2 Mbit/s).
pub fn ard_for_ack_us(rate: DataRate, ack_len: usize) -> u32 {
    let need = 130 + rate.air_time_us(ack_len) + ARD_MARGIN_US;
    need.div_ceil(ARD_STEP_US)
        .clamp(1, MAX_ARD_US / ARD_STEP_US)
        * ARD_STEP_US
}

/// Radio parameters. All times in µs; losses are probabilities in `0..=1` per attempt.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadioConfig {
    /// RF channel, 0..=125 (2400 + channel MHz). Informational: one radio owns its channel.
    pub channel: u8,
    /// Data rate; sets every packet's airtime.
    pub data_rate: DataRate,
    /// Automatic retransmit count (ARC), 0..=15: retries after the first attempt (Crazyradio
    /// default 3).
    pub arc: u8,
    /// Automatic retransmit delay (ARD) [µs], from the end of an uplink packet to the next
    /// attempt: 250..=4000 in steps of 250. An ack longer than this is never heard.
    pub ard_us: u32,
    /// PLL settling before each transmission [µs] (nRF24 `Tstby2a`, 130 µs).
    pub tx_settle_us: u32,
    /// Drone's RX → TX turnaround before its ack goes out [µs] (130 µs).
    pub ack_turnaround_us: u32,
    /// USB OUT transfer and dongle handling before a packet goes on the air [µs].
    pub usb_out_us: u32,
    /// USB IN transfer of the status and ack payload after an acked exchange [µs]
    /// (broadcasts have none).
    pub usb_in_us: u32,
    /// Cost [µs] of pointing the dongle at another address (0 with Crazyradio 2.0 inline
    /// mode; ≈ 1000 for a `SET_RADIO_ADDRESS` control transfer on a Crazyradio PA).
    pub address_switch_us: u32,
    /// Fixed host-side latency [µs] added to every event, not occupying the radio.
    pub host_latency_us: u32,
    /// Default [`LinkConditions`] of a newly added drone.
    pub link: LinkConditions,
    /// Most packets waiting in the send queue (not counting the one on the air).
    pub queue_capacity: usize,
    /// Seed of the radio's RNG stream (loss draws).
    pub seed: u64,
}

impl Default for RadioConfig {
    fn default() -> Self {
        Self {
            channel: 80,
            data_rate: DataRate::Mbps2,
            arc: 3,
            ard_us: ard_for_ack_us(DataRate::Mbps2, ESB_MAX_PAYLOAD),
            tx_settle_us: 130,
            ack_turnaround_us: 130,
            usb_out_us: 210,
            usb_in_us: 210,
            address_switch_us: 0,
            host_latency_us: 0,
            link: LinkConditions::default(),
            queue_capacity: 1024,
            seed: 1,
        }
    }
}

impl RadioConfig {
    /// Checks every field; a bad value is a [`RadioError::Config`].
    pub fn validate(&self) -> Result<(), RadioError> {
        let bad = |field: &'static str, value: f64| Err(RadioError::Config { field, value });
        if self.channel > MAX_CHANNEL {
            return bad("channel", f64::from(self.channel));
        }
        if self.arc > MAX_ARC {
            return bad("arc", f64::from(self.arc));
        }
        if self.ard_us < ARD_STEP_US
            || self.ard_us > MAX_ARD_US
            || !self.ard_us.is_multiple_of(ARD_STEP_US)
        {
            return bad("ard_us", f64::from(self.ard_us));
        }
        if self.queue_capacity == 0 {
            return bad("queue_capacity", 0.0);
        }
        self.link.validate()
    }

    /// Duration [µs] of an acked exchange without retries: `uplink_len` bytes up (header
    /// included), `ack_len` bytes of ack payload.
    pub fn exchange_us(&self, uplink_len: usize, ack_len: usize) -> u32 {
        self.usb_out_us
            + self.tx_settle_us
            + self.data_rate.air_time_us(uplink_len)
            + self.ack_turnaround_us
            + self.data_rate.air_time_us(ack_len)
            + self.usb_in_us
    }

    /// Duration [µs] of a broadcast of `len` bytes.
    pub fn broadcast_us(&self, len: usize) -> u32 {
        self.usb_out_us + self.tx_settle_us + self.data_rate.air_time_us(len)
    }

    /// Duration [µs] of one unanswered attempt (settle, packet, ARD).
    pub fn failed_attempt_us(&self, uplink_len: usize) -> u32 {
        self.tx_settle_us + self.data_rate.air_time_us(uplink_len) + self.ard_us
    }
}

/// The link between the radio and one drone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkConditions {
    /// Probability that an uplink attempt does not reach the drone.
    pub uplink_loss: f64,
    /// Probability that the drone's ack (sent because it heard the packet) does not reach the
    /// radio.
    pub ack_loss: f64,
    /// False: the drone hears nothing (out of range, powered off).
    pub in_range: bool,
}

impl Default for LinkConditions {
    fn default() -> Self {
        Self {
            uplink_loss: 0.0,
            ack_loss: 0.0,
            in_range: true,
        }
    }
}

impl LinkConditions {
    /// Checks that both losses are probabilities.
    pub fn validate(&self) -> Result<(), RadioError> {
        for (field, value) in [
            ("uplink_loss", self.uplink_loss),
            ("ack_loss", self.ack_loss),
        ] {
            if !(0.0..=1.0).contains(&value) {
                return Err(RadioError::Config { field, value });
            }
        }
        Ok(())
    }
}

/// A drone's radio as the medium sees it: bytes in, ack payloads out.
pub trait RadioEndpoint {
    /// The bytes (1..=31) of one uplink packet arrived intact, unicast or broadcast. After a
    /// lost ack the same bytes arrive again: removing such duplicates (safelink) is the
    /// endpoint's job.
    fn deliver(&mut self, bytes: &[u8]);

    /// The ack payload the drone's radio attaches to the ack of the packet just delivered (one
    /// queued downlink packet), or `None` for an empty ack. Called right after each unicast
    /// [`deliver`](Self::deliver), never for broadcasts. What is returned may then be lost on
    /// the air. A reply to the packet just delivered should not appear here: the drone's radio
    /// chip has its ack ready before the flight processor sees the packet.
    fn ack_payload(&mut self) -> Option<RawPacket>;
}

/// The drones, by the index given to [`SimRadio::add_drone`]. A missing index is a drone
/// that hears nothing.
pub trait Endpoints {
    /// Drone `index`'s endpoint, if there is one.
    fn endpoint(&mut self, index: usize) -> Option<&mut dyn RadioEndpoint>;
}

impl<E: RadioEndpoint> Endpoints for [E] {
    fn endpoint(&mut self, index: usize) -> Option<&mut dyn RadioEndpoint> {
        self.get_mut(index).map(|e| e as &mut dyn RadioEndpoint)
    }
}

impl<E: RadioEndpoint> Endpoints for Vec<E> {
    fn endpoint(&mut self, index: usize) -> Option<&mut dyn RadioEndpoint> {
        self.as_mut_slice().endpoint(index)
    }
}

/// Identifies one sent packet in the events.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TicketId(pub u64);

/// What happened to a packet, reported by [`SimRadio::poll`] once the host would know.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RadioEvent {
    /// A unicast packet was acknowledged.
    Acked {
        /// The packet.
        ticket: TicketId,
        /// Its destination.
        address: RadioAddress,
        /// The ack payload (`None`: an empty ack).
        payload: Option<RawPacket>,
        /// Retransmissions before the ack came (0..=arc).
        retries: u8,
        /// From the send to this event [µs]: queueing, exchange, host latency.
        latency_us: u64,
    },
    /// A unicast packet got no ack in `1 + arc` attempts (the drone may still have heard it).
    Lost {
        /// The packet.
        ticket: TicketId,
        /// Its destination.
        address: RadioAddress,
        /// Retransmissions made (= arc).
        retries: u8,
    },
    /// A broadcast went out (no ack: nobody knows who heard it).
    Broadcast {
        /// The packet.
        ticket: TicketId,
        /// From the send to this event [µs].
        latency_us: u64,
    },
}

impl RadioEvent {
    /// The ticket of the packet this event is about.
    pub fn ticket(&self) -> TicketId {
        match *self {
            Self::Acked { ticket, .. }
            | Self::Lost { ticket, .. }
            | Self::Broadcast { ticket, .. } => ticket,
        }
    }

    /// The Crazyradio's USB status byte for a unicast (the Crazyradio USB protocol): bit 0 ack received, bits 4–7
    /// retry count; `None` for a broadcast (no IN transfer).
    pub fn status_byte(&self) -> Option<u8> {
        match *self {
            Self::Acked { retries, .. } => Some(1 | (retries.min(MAX_ARC) << 4)),
            Self::Lost { retries, .. } => Some(retries.min(MAX_ARC) << 4),
            Self::Broadcast { .. } => None,
        }
    }
}

/// Why the radio refused something. Nothing in this module panics on bad input.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum RadioError {
    /// An address wider than 40 bits.
    #[error("radio address {0:#x} is wider than 40 bits")]
    InvalidAddress(u64),
    /// The broadcast address used for a unicast or as a drone's own address.
    #[error("the broadcast address is not a drone's address")]
    BroadcastAddress,
    /// No drone was added with this address.
    #[error("no drone with address {0}")]
    UnknownAddress(RadioAddress),
    /// A drone with this address was already added.
    #[error("a drone with address {0} was already added")]
    DuplicateAddress(RadioAddress),
    /// The bytes are not one CRTP packet (empty, or over 31 bytes).
    #[error("not a CRTP packet: {0}")]
    Packet(DecodeError),
    /// The send queue is full.
    #[error("send queue full ({capacity} packets)")]
    QueueFull {
        /// The queue's capacity.
        capacity: usize,
    },
    /// [`SimRadio::poll`] was given a time before the previous one.
    #[error("time went backwards: {now_us} µs after {last_us} µs")]
    TimeWentBackwards {
        /// The time given [µs].
        now_us: u64,
        /// The previous time [µs].
        last_us: u64,
    },
    /// A blocking call found nothing left to run before its packet's event (cannot happen;
    /// reported instead of looping).
    #[error("the radio stopped before the packet's event")]
    NoProgress,
    /// A parameter out of range.
    #[error("{field} = {value} is out of range")]
    Config {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
}

/// Counters of one drone's link, since it was added (or since [`SimRadio::reset_stats`]).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LinkStats {
    /// Unicast packets finished (acked + lost).
    pub sent: u64,
    /// Of those, acked.
    pub acked: u64,
    /// Of those, lost (no ack after all retries).
    pub lost: u64,
    /// Retransmissions, all packets together.
    pub retries: u64,
    /// Uplink packets the drone heard (unicast, duplicates included, and broadcasts).
    pub delivered: u64,
    /// Unicast deliveries that were repeats of a packet the drone had already heard (its ack
    /// was lost).
    pub duplicates: u64,
    /// Acks with a payload that reached the host.
    pub ack_payloads: u64,
    /// cflib's link quality [%]: the mean of `(10 − retries)·10` (clamped to 0..=100) over the
    /// last 100 packets, a lost packet counting 0; 100 before any packet.
    pub link_quality_pct: f32,
    /// Mean latency of the acked packets [µs] (0 before any).
    pub mean_latency_us: f64,
    /// Largest latency of an acked packet [µs].
    pub max_latency_us: u64,
}

/// Counters of the radio since it was built (or since [`SimRadio::reset_stats`]).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RadioStats {
    /// Time covered [µs] (the airtime budget): up to the latest poll, or to the end of the
    /// latest exchange the radio has committed to if that is later.
    pub elapsed_us: u64,
    /// Time the dongle was busy [µs]: USB transfers, air, retries, address switches.
    pub busy_us: u64,
    /// Time some packet (uplink or ack) was on the air [µs].
    pub on_air_us: u64,
    /// `busy_us / elapsed_us` (0 before any time passed).
    pub utilisation: f64,
    /// Unicast exchanges finished (acked or lost).
    pub exchanges: u64,
    /// Broadcasts sent.
    pub broadcasts: u64,
    /// `(exchanges + broadcasts)` per second of `elapsed_us`.
    pub packets_per_s: f64,
    /// Packets in the queue now (not counting the one on the air).
    pub queued: usize,
}

/// Host side of safelink (the Crazyradio safelink and broadcast address): the two toggle bits that let both ends drop the duplicates
/// retries make. Stop-and-wait: frame one packet, send it, wait for its event, call
/// [`on_acked`](Self::on_acked) or re-send the same framed bytes after a loss.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SafelinkHost {
    up: bool,
    down: bool,
}

impl SafelinkHost {
    /// The packet that turns safelink on (`FF 05 01`); the drone answers with the same bytes.
    pub fn enable_packet() -> RawPacket {
        let mut p = Payload::new();
        // Two bytes always fit in a 30-byte payload.
        let _ = p.push(0x05);
        let _ = p.push(0x01);
        Uplink::Null(p).encode()
    }

    /// Whether an ack payload is the drone's yes to [`enable_packet`](Self::enable_packet).
    pub fn is_enable_reply(payload: Option<&RawPacket>) -> bool {
        payload.is_some_and(|p| p.header_byte() == 0xFF && p.payload() == [0x05, 0x01])
    }

    /// Fresh toggles (`up = down = 0`), as after a successful enable.
    pub fn new() -> Self {
        Self::default()
    }

    /// `packet` with the current toggles in its header's link bits (bit 3 up, bit 2 down).
    pub fn frame(&self, packet: RawPacket) -> RawPacket {
        packet.with_link_bits((u8::from(self.up) << 1) | u8::from(self.down))
    }

    /// The framed packet was acked with `payload`: flips the up toggle and returns the payload
    /// if it is new data (not empty, not a null packet, and carrying the expected down toggle),
    /// `None` for a repeat or an empty ack.
    pub fn on_acked(&mut self, payload: Option<RawPacket>) -> Option<RawPacket> {
        self.up = !self.up;
        let p = payload?;
        let h = p.header_byte();
        if h & 0xF3 == 0xF3 || ((h >> 2) & 1 == 1) != self.down {
            return None;
        }
        self.down = !self.down;
        Some(p)
    }
}

/// One packet in the queue.
#[derive(Clone, Copy, Debug)]
struct Job {
    ticket: TicketId,
    /// `None` for a broadcast.
    address: Option<RadioAddress>,
    packet: RawPacket,
    sent_us: u64,
}

/// The unicast exchange on the air.
#[derive(Clone, Copy, Debug)]
struct InFlight {
    job: Job,
    /// Attempts made so far.
    attempts: u8,
    /// When the current attempt's packet has fully arrived at the drone [µs].
    arrival_us: u64,
    /// When the exchange began (after the address switch) [µs].
    start_us: u64,
    /// When the dongle took the packet up (before the address switch) [µs].
    busy_from_us: u64,
    /// Whether the drone heard an earlier attempt of this packet.
    heard: bool,
}

#[derive(Clone, Debug)]
struct Link {
    index: usize,
    conditions: LinkConditions,
    counters: Counters,
}

#[derive(Clone, Debug, Default)]
struct Counters {
    sent: u64,
    acked: u64,
    lost: u64,
    retries: u64,
    delivered: u64,
    duplicates: u64,
    ack_payloads: u64,
    quality: VecDeque<u8>,
    latency_sum_us: u64,
    max_latency_us: u64,
}

impl Counters {
    fn record_quality(&mut self, value: u8) {
        if self.quality.len() == LINK_QUALITY_WINDOW {
            self.quality.pop_front();
        }
        self.quality.push_back(value);
    }

    fn snapshot(&self) -> LinkStats {
        let link_quality_pct = if self.quality.is_empty() {
            100.0
        } else {
            self.quality.iter().map(|&q| f32::from(q)).sum::<f32>() / self.quality.len() as f32
        };
        LinkStats {
            sent: self.sent,
            acked: self.acked,
            lost: self.lost,
            retries: self.retries,
            delivered: self.delivered,
            duplicates: self.duplicates,
            ack_payloads: self.ack_payloads,
            link_quality_pct,
            mean_latency_us: if self.acked == 0 {
                0.0
            } else {
                self.latency_sum_us as f64 / self.acked as f64
            },
            max_latency_us: self.max_latency_us,
        }
    }
}

/// One simulated Crazyradio and the air around it. See the [module docs](self).
#[derive(Clone, Debug)]
pub struct SimRadio {
    config: RadioConfig,
    rng: Xoshiro256PlusPlus,
    links: BTreeMap<RadioAddress, Link>,
    queue: VecDeque<Job>,
    in_flight: Option<InFlight>,
    /// Events not yet visible to the host, with the time they become visible [µs].
    pending: VecDeque<(u64, RadioEvent)>,
    /// Visible events that a blocking call passed over, for the next poll.
    held: Vec<RadioEvent>,
    now_us: u64,
    /// When the dongle is free again [µs].
    free_us: u64,
    /// The address the dongle points at (`BROADCAST` for broadcasts).
    current_address: Option<RadioAddress>,
    next_ticket: u64,
    stats_from_us: u64,
    busy_us: u64,
    on_air_us: u64,
    exchanges: u64,
    broadcasts: u64,
}

/// The radio's RNG stream for `seed`: SplitMix-style mixing with a tag so that it differs from
/// the drones' streams under the same seed.
fn radio_rng(seed: u64) -> Xoshiro256PlusPlus {
    let mut z = seed ^ 0x5241_4449_4F5F_4D45; // "RADIO_ME"
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    Xoshiro256PlusPlus::seed_from_u64(z ^ (z >> 31))
}

/// The outcome of one unicast attempt.
enum Attempt {
    Acked(Option<RawPacket>),
    Failed,
}

impl SimRadio {
    /// A radio with a validated `config` and no drones, at time 0.
    pub fn new(config: RadioConfig) -> Result<Self, RadioError> {
        config.validate()?;
        Ok(Self {
            rng: radio_rng(config.seed),
            config,
            links: BTreeMap::new(),
            queue: VecDeque::new(),
            in_flight: None,
            pending: VecDeque::new(),
            held: Vec::new(),
            now_us: 0,
            free_us: 0,
            current_address: None,
            next_ticket: 0,
            stats_from_us: 0,
            busy_us: 0,
            on_air_us: 0,
            exchanges: 0,
            broadcasts: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &RadioConfig {
        &self.config
    }

    /// The time of the latest [`poll`](Self::poll) [µs]; packets sent now are stamped with it.
    pub fn now_us(&self) -> u64 {
        self.now_us
    }

    /// Registers drone `index` (its index in the [`Endpoints`] given to `poll`) at `address`,
    /// with the default [`LinkConditions`] of the config.
    pub fn add_drone(&mut self, address: RadioAddress, index: usize) -> Result<(), RadioError> {
        if address == RadioAddress::BROADCAST {
            return Err(RadioError::BroadcastAddress);
        }
        if self.links.contains_key(&address) {
            return Err(RadioError::DuplicateAddress(address));
        }
        self.links.insert(
            address,
            Link {
                index,
                conditions: self.config.link,
                counters: Counters::default(),
            },
        );
        Ok(())
    }

    /// Removes a drone; its queued packets will be lost (no one answers).
    pub fn remove_drone(&mut self, address: RadioAddress) -> Result<(), RadioError> {
        self.links
            .remove(&address)
            .map(|_| ())
            .ok_or(RadioError::UnknownAddress(address))
    }

    /// The registered addresses with their drone indices, in address order.
    pub fn drones(&self) -> impl Iterator<Item = (RadioAddress, usize)> + '_ {
        self.links.iter().map(|(a, l)| (*a, l.index))
    }

    /// Sets the link conditions of one drone.
    pub fn set_link(
        &mut self,
        address: RadioAddress,
        conditions: LinkConditions,
    ) -> Result<(), RadioError> {
        conditions.validate()?;
        self.link_mut(address)?.conditions = conditions;
        Ok(())
    }

    /// The link conditions of one drone.
    pub fn link(&self, address: RadioAddress) -> Option<LinkConditions> {
        self.links.get(&address).map(|l| l.conditions)
    }

    fn link_mut(&mut self, address: RadioAddress) -> Result<&mut Link, RadioError> {
        self.links
            .get_mut(&address)
            .ok_or(RadioError::UnknownAddress(address))
    }

    fn enqueue(
        &mut self,
        address: Option<RadioAddress>,
        packet: RawPacket,
    ) -> Result<TicketId, RadioError> {
        if self.queue.len() >= self.config.queue_capacity {
            return Err(RadioError::QueueFull {
                capacity: self.config.queue_capacity,
            });
        }
        let ticket = TicketId(self.next_ticket);
        self.next_ticket += 1;
        self.queue.push_back(Job {
            ticket,
            address,
            packet,
            sent_us: self.now_us,
        });
        Ok(ticket)
    }

    /// Queues a unicast packet to a registered drone.
    pub fn send_unicast(
        &mut self,
        address: RadioAddress,
        packet: RawPacket,
    ) -> Result<TicketId, RadioError> {
        if address == RadioAddress::BROADCAST {
            return Err(RadioError::BroadcastAddress);
        }
        if !self.links.contains_key(&address) {
            return Err(RadioError::UnknownAddress(address));
        }
        self.enqueue(Some(address), packet)
    }

    /// Queues a unicast packet given as wire bytes (1..=31 of them).
    pub fn send_unicast_bytes(
        &mut self,
        address: RadioAddress,
        bytes: &[u8],
    ) -> Result<TicketId, RadioError> {
        let packet = RawPacket::from_bytes(bytes).map_err(RadioError::Packet)?;
        self.send_unicast(address, packet)
    }

    /// Queues a broadcast (to [`RadioAddress::BROADCAST`], no ack, no retries): every drone in
    /// range hears it, each with its own uplink loss.
    pub fn send_broadcast(&mut self, packet: RawPacket) -> Result<TicketId, RadioError> {
        self.enqueue(None, packet)
    }

    /// Queues a broadcast given as wire bytes (1..=31 of them).
    pub fn send_broadcast_bytes(&mut self, bytes: &[u8]) -> Result<TicketId, RadioError> {
        let packet = RawPacket::from_bytes(bytes).map_err(RadioError::Packet)?;
        self.send_broadcast(packet)
    }

    /// Whether a unicast to `address` is queued or on the air.
    pub fn is_busy_with(&self, address: RadioAddress) -> bool {
        self.in_flight
            .is_some_and(|f| f.job.address == Some(address))
            || self.queue.iter().any(|j| j.address == Some(address))
    }

    /// Null-packet polling: queues a [`NULL_PACKET`] to `address` if nothing for it is queued
    /// or on the air, so that its ack payloads keep coming. Returns the ticket if it queued one.
    /// (With safelink the host frames its nulls itself and sends them with `send_unicast`.)
    pub fn poll_drone_if_idle(
        &mut self,
        address: RadioAddress,
    ) -> Result<Option<TicketId>, RadioError> {
        if self.is_busy_with(address) {
            return Ok(None);
        }
        self.send_unicast(address, null_packet()).map(Some)
    }

    /// Packets in the queue (not counting the one on the air).
    pub fn queued(&self) -> usize {
        self.queue.len()
    }

    /// Advances the medium to `now_us` [µs] (never before the previous call): runs every
    /// attempt whose packet reaches the drones by then (calling [`RadioEndpoint::deliver`] and
    /// [`RadioEndpoint::ack_payload`] on `endpoints`), and returns the events the host would
    /// have seen by then, oldest first.
    pub fn poll(
        &mut self,
        now_us: u64,
        endpoints: &mut (impl Endpoints + ?Sized),
    ) -> Result<Vec<RadioEvent>, RadioError> {
        let mut events = Vec::new();
        self.poll_into(now_us, endpoints, &mut events)?;
        Ok(events)
    }

    /// [`poll`](Self::poll) appending to `events` instead of allocating.
    pub fn poll_into(
        &mut self,
        now_us: u64,
        endpoints: &mut (impl Endpoints + ?Sized),
        events: &mut Vec<RadioEvent>,
    ) -> Result<(), RadioError> {
        if now_us < self.now_us {
            return Err(RadioError::TimeWentBackwards {
                now_us,
                last_us: self.now_us,
            });
        }
        events.append(&mut self.held);
        loop {
            if let Some(f) = self.in_flight {
                if f.arrival_us > now_us {
                    break;
                }
                self.run_attempt(f, endpoints);
            } else if let Some(job) = self.queue.front().copied() {
                let target = job.address.unwrap_or(RadioAddress::BROADCAST);
                let (start, arrival) = self.first_arrival(&job);
                if arrival > now_us {
                    break;
                }
                self.queue.pop_front();
                self.current_address = Some(target);
                let flight = InFlight {
                    job,
                    attempts: 0,
                    arrival_us: arrival,
                    busy_from_us: self.free_us.max(job.sent_us),
                    start_us: start,
                    heard: false,
                };
                if job.address.is_some() {
                    self.in_flight = Some(flight);
                } else {
                    self.run_broadcast(flight, endpoints);
                }
            } else {
                break;
            }
        }
        while let Some(&(at, event)) = self.pending.front() {
            if at > now_us {
                break;
            }
            self.pending.pop_front();
            events.push(event);
        }
        self.now_us = now_us;
        Ok(())
    }

    /// When `job`, next in the queue, would start (after any address switch) and when its
    /// first attempt would reach the drones [µs]: after the USB OUT transfer, the PLL settling
    /// and its airtime.
    fn first_arrival(&self, job: &Job) -> (u64, u64) {
        let mut start = self.free_us.max(job.sent_us);
        let target = job.address.unwrap_or(RadioAddress::BROADCAST);
        if self.current_address.is_some_and(|a| a != target) {
            start += u64::from(self.config.address_switch_us);
        }
        let len = job.packet.payload().len() + 1;
        let arrival = start
            + u64::from(
                self.config.usb_out_us
                    + self.config.tx_settle_us
                    + self.config.data_rate.air_time_us(len),
            );
        (start, arrival)
    }

    /// The next time [µs] at which [`poll`](Self::poll) would do or report something (a
    /// packet reaching the drones, an event becoming visible), or `None` when the radio is
    /// idle with nothing to report.
    pub fn next_wakeup_us(&self) -> Option<u64> {
        let work = match (self.in_flight, self.queue.front()) {
            (Some(f), _) => Some(f.arrival_us),
            (None, Some(job)) => Some(self.first_arrival(job).1),
            (None, None) => None,
        };
        let report = self.pending.front().map(|&(at, _)| at);
        let held = (!self.held.is_empty()).then_some(self.now_us);
        [work, report, held].into_iter().flatten().min()
    }

    /// Blocking mode, for a host that waits on each USB transfer (the server's `SimMedium`):
    /// queues a unicast, advances the radio's time until its event is visible and returns
    /// that event. The drones get their deliveries on the way; other events seen meanwhile
    /// are kept for the next [`poll`](Self::poll). Afterwards [`now_us`](Self::now_us) is
    /// the time the host has its answer: the caller steps the world to there.
    pub fn transmit_unicast(
        &mut self,
        address: RadioAddress,
        packet: RawPacket,
        endpoints: &mut (impl Endpoints + ?Sized),
    ) -> Result<RadioEvent, RadioError> {
        let ticket = self.send_unicast(address, packet)?;
        self.run_until(ticket, endpoints)
    }

    /// Blocking mode for a broadcast: like [`transmit_unicast`](Self::transmit_unicast),
    /// returning the [`RadioEvent::Broadcast`].
    pub fn transmit_broadcast(
        &mut self,
        packet: RawPacket,
        endpoints: &mut (impl Endpoints + ?Sized),
    ) -> Result<RadioEvent, RadioError> {
        let ticket = self.send_broadcast(packet)?;
        self.run_until(ticket, endpoints)
    }

    fn run_until(
        &mut self,
        ticket: TicketId,
        endpoints: &mut (impl Endpoints + ?Sized),
    ) -> Result<RadioEvent, RadioError> {
        let mut seen = Vec::new();
        let mut kept = core::mem::take(&mut self.held);
        while let Some(t) = self.next_wakeup_us() {
            self.poll_into(t.max(self.now_us), endpoints, &mut seen)?;
            let mut found = None;
            for e in seen.drain(..) {
                if e.ticket() == ticket {
                    found = Some(e);
                } else {
                    kept.push(e);
                }
            }
            if let Some(e) = found {
                self.held = kept;
                return Ok(e);
            }
        }
        self.held = kept;
        Err(RadioError::NoProgress)
    }

    /// Bernoulli draw with probability `p` from the radio's stream.
    fn draw(&mut self, p: f64) -> bool {
        let u = (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        u < p
    }

    fn run_broadcast(&mut self, f: InFlight, endpoints: &mut (impl Endpoints + ?Sized)) {
        let (bytes, len) = f.job.packet.to_bytes();
        let bytes = bytes.get(..len).unwrap_or(&[]);
        let addresses: Vec<RadioAddress> = self.links.keys().copied().collect();
        for address in addresses {
            let Some(link) = self.links.get(&address) else {
                continue;
            };
            let (index, cond) = (link.index, link.conditions);
            if !cond.in_range {
                continue;
            }
            let lost = self.draw(cond.uplink_loss);
            if lost {
                continue;
            }
            if let Some(e) = endpoints.endpoint(index) {
                e.deliver(bytes);
                if let Some(link) = self.links.get_mut(&address) {
                    link.counters.delivered += 1;
                }
            }
        }
        let end = f.start_us + u64::from(self.config.broadcast_us(len));
        self.finish(
            f.busy_from_us,
            end,
            RadioEvent::Broadcast {
                ticket: f.job.ticket,
                latency_us: end + u64::from(self.config.host_latency_us) - f.job.sent_us,
            },
        );
        self.on_air_us += u64::from(self.config.data_rate.air_time_us(len));
        self.broadcasts += 1;
    }

    fn run_attempt(&mut self, mut f: InFlight, endpoints: &mut (impl Endpoints + ?Sized)) {
        let Some(address) = f.job.address else {
            self.in_flight = None;
            return;
        };
        let cfg = self.config;
        let rate = cfg.data_rate;
        let (bytes, len) = f.job.packet.to_bytes();
        let bytes = bytes.get(..len).unwrap_or(&[]);
        self.on_air_us += u64::from(rate.air_time_us(len));
        let link = self.links.get(&address).map(|l| (l.index, l.conditions));
        let outcome = match link {
            Some((index, cond)) if cond.in_range && !self.draw(cond.uplink_loss) => {
                match endpoints.endpoint(index) {
                    Some(e) => {
                        e.deliver(bytes);
                        let payload = e.ack_payload();
                        if let Some(l) = self.links.get_mut(&address) {
                            l.counters.delivered += 1;
                            if f.heard {
                                l.counters.duplicates += 1;
                            }
                        }
                        f.heard = true;
                        let ack_len = payload.map_or(0, |p| p.payload().len() + 1);
                        let ack_air = rate.air_time_us(ack_len);
                        // The ack goes out either way; it counts as air even when lost.
                        self.on_air_us += u64::from(ack_air);
                        let fits = cfg.ack_turnaround_us + ack_air <= cfg.ard_us;
                        if fits && !self.draw(cond.ack_loss) {
                            Attempt::Acked(payload)
                        } else {
                            Attempt::Failed
                        }
                    }
                    None => Attempt::Failed,
                }
            }
            _ => Attempt::Failed,
        };
        let retries = f.attempts;
        match outcome {
            Attempt::Acked(payload) => {
                let ack_len = payload.map_or(0, |p| p.payload().len() + 1);
                let end = f.arrival_us
                    + u64::from(cfg.ack_turnaround_us + rate.air_time_us(ack_len) + cfg.usb_in_us);
                let latency_us = end + u64::from(cfg.host_latency_us) - f.job.sent_us;
                if let Some(l) = self.links.get_mut(&address) {
                    let c = &mut l.counters;
                    c.sent += 1;
                    c.acked += 1;
                    c.retries += u64::from(retries);
                    c.ack_payloads += u64::from(payload.is_some());
                    c.latency_sum_us += latency_us;
                    c.max_latency_us = c.max_latency_us.max(latency_us);
                    c.record_quality(10u8.saturating_sub(retries) * 10);
                }
                self.exchanges += 1;
                self.in_flight = None;
                self.finish(
                    f.busy_from_us,
                    end,
                    RadioEvent::Acked {
                        ticket: f.job.ticket,
                        address,
                        payload,
                        retries,
                        latency_us,
                    },
                );
            }
            Attempt::Failed if f.attempts < cfg.arc => {
                f.attempts += 1;
                f.arrival_us += u64::from(cfg.ard_us + cfg.tx_settle_us + rate.air_time_us(len));
                self.in_flight = Some(f);
            }
            Attempt::Failed => {
                let end = f.arrival_us + u64::from(cfg.ard_us + cfg.usb_in_us);
                if let Some(l) = self.links.get_mut(&address) {
                    let c = &mut l.counters;
                    c.sent += 1;
                    c.lost += 1;
                    c.retries += u64::from(retries);
                    c.record_quality(0);
                }
                self.exchanges += 1;
                self.in_flight = None;
                self.finish(
                    f.busy_from_us,
                    end,
                    RadioEvent::Lost {
                        ticket: f.job.ticket,
                        address,
                        retries,
                    },
                );
            }
        }
    }

    /// The exchange that occupied the dongle from `busy_from_us` ends at `end_us`; its event
    /// becomes visible after the host latency.
    fn finish(&mut self, busy_from_us: u64, end_us: u64, event: RadioEvent) {
        self.busy_us += end_us.saturating_sub(busy_from_us);
        self.free_us = end_us;
        self.pending
            .push_back((end_us + u64::from(self.config.host_latency_us), event));
    }

    /// One drone's link counters.
    pub fn link_stats(&self, address: RadioAddress) -> Option<LinkStats> {
        self.links.get(&address).map(|l| l.counters.snapshot())
    }

    /// The radio's counters, with the time up to the latest poll as the budget.
    pub fn radio_stats(&self) -> RadioStats {
        let elapsed_us = self.now_us.max(self.free_us) - self.stats_from_us;
        let secs = elapsed_us as f64 * 1e-6;
        RadioStats {
            elapsed_us,
            busy_us: self.busy_us,
            on_air_us: self.on_air_us,
            utilisation: if elapsed_us == 0 {
                0.0
            } else {
                self.busy_us as f64 / elapsed_us as f64
            },
            exchanges: self.exchanges,
            broadcasts: self.broadcasts,
            packets_per_s: if elapsed_us == 0 {
                0.0
            } else {
                (self.exchanges + self.broadcasts) as f64 / secs
            },
            queued: self.queue.len(),
        }
    }

    /// Zeroes every counter (radio and links); the budget restarts at the latest poll.
    pub fn reset_stats(&mut self) {
        self.stats_from_us = self.now_us;
        self.busy_us = 0;
        self.on_air_us = 0;
        self.exchanges = 0;
        self.broadcasts = 0;
        for l in self.links.values_mut() {
            l.counters = Counters::default();
        }
    }
}

/// The 1-byte null packet `0xFF` (port 15, channel 3, link bits `0b11`).
pub fn null_packet() -> RawPacket {
    Uplink::Null(Payload::new()).encode()
}
