//! The Crazyradio PA / 2.0 driver (legacy USB protocol, as documented publicly: the Crazyradio USB protocol) over a
//! [`UsbDevice`]: vendor control requests for the radio settings, then one bulk OUT per packet
//! and, with acks on, one bulk IN for the ack status and payload.
//!
//! Settings are cached: a request goes out only when a value changes, so alternating unicast
//! and broadcast costs two control transfers (address, ack enable) per switch, and each
//! switch between drones one (address).
//!
//! **Inline mode** (Crazyradio 2.0 from firmware 5.1, `docs/crazyradio-inline-mode.md`): the
//! channel, data rate, ack flag and address travel in an 8-byte header in front of each
//! packet, and the ack status comes back with a 2-byte header, so a drone switch costs no
//! control transfer. [`Crazyradio::new`] turns it on when the firmware has it and the settings
//! are ones it can carry (1M or 2M, channel ≤ 100); otherwise (a Crazyradio PA, an older 2.0,
//! or the dongle refusing the request) the driver stays with the control requests above.

use std::time::Duration;

use super::usb::{EP_IN, EP_OUT, MAX_PACKET, UsbDevice};
use crate::link::{DataRate, LinkError, RadioAddress};

/// `bmRequestType` of the vendor OUT requests.
pub const REQUEST_TYPE_OUT: u8 = 0x40;
/// SET_RADIO_CHANNEL: `wValue` = channel.
pub const SET_RADIO_CHANNEL: u8 = 0x01;
/// SET_RADIO_ADDRESS: data = 5 address bytes.
pub const SET_RADIO_ADDRESS: u8 = 0x02;
/// SET_DATA_RATE: `wValue` = 0 (250K), 1 (1M), 2 (2M).
pub const SET_DATA_RATE: u8 = 0x03;
/// SET_RADIO_POWER: `wValue` = 0..=3 (−18, −12, −6, 0 dBm).
pub const SET_RADIO_POWER: u8 = 0x04;
/// SET_RADIO_ARD: `wValue` = (n+1)·250 µs for n ≤ 15, or `0x80 | ack bytes`.
pub const SET_RADIO_ARD: u8 = 0x05;
/// SET_RADIO_ARC: `wValue` = retries 0..=15.
pub const SET_RADIO_ARC: u8 = 0x06;
/// ACK_ENABLE: `wValue` = 0 (no ack: broadcast) or 1.
pub const ACK_ENABLE: u8 = 0x10;
/// SET_INLINE_MODE (Crazyradio 2.0): `wValue` = 0 (off), 1 (on), 2 (on, with RSSI).
pub const SET_INLINE_MODE: u8 = 0x23;
/// Inline mode, without the RSSI byte (the `wValue` this driver sends).
pub const INLINE_MODE_ON: u16 = 1;
/// Bytes of the inline OUT header: length, rate and ack flag, channel, 5 address bytes.
pub const INLINE_OUT_HEADER: usize = 8;
/// Bytes of the inline IN header: length, status.
pub const INLINE_IN_HEADER: usize = 2;
/// The ack flag in the second byte of the inline OUT header.
pub const INLINE_ACK_FLAG: u8 = 0x10;
/// The "invalid settings" bit of the inline IN status byte (a rate or channel the dongle
/// cannot use: nothing was sent).
pub const INLINE_INVALID_SETTINGS: u8 = 0x04;
/// Highest channel a Crazyradio 2.0 uses.
pub const INLINE_MAX_CHANNEL: u8 = 100;

/// Most bytes in one radio packet (CRTP header + 31; CRTP itself uses ≤ 31).
pub const MAX_RADIO_PACKET: usize = 32;
/// ARD "wait for a 32-byte ack payload" (the default).
pub const ARD_32_BYTE_ACK: u16 = 0x80 | 32;
/// Timeout of the bulk IN that reads an ack status: ARC 15 × ARD 4 ms is 64 ms at worst.
const ACK_TIMEOUT: Duration = Duration::from_millis(100);
/// Oldest firmware the driver accepts (crazyradio-rs refuses below 0.5).
const MIN_VERSION: u16 = 0x0050;
/// First firmware that sends packets with acks off (PA 99.55, Crazyradio 2.0 3.2).
const MIN_BROADCAST_VERSION: u16 = 0x0302;
/// First Crazyradio 2.0 firmware with inline mode (5.1). Crazyradio PA firmware is numbered
/// 0.x and 99.x (the 99.55 broadcast build), so the 2.0's releases are `0x0100..0x9900`.
pub const MIN_INLINE_VERSION: u16 = 0x0501;
const CRAZYRADIO_PA_VERSIONS: u16 = 0x9900;

/// Whether firmware `bcd` (`bcdDevice`) has inline mode: a Crazyradio 2.0 at 5.1 or newer.
pub fn firmware_has_inline_mode(bcd: u16) -> bool {
    (MIN_INLINE_VERSION..CRAZYRADIO_PA_VERSIONS).contains(&bcd)
}

/// Transmit power.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Power {
    /// −18 dBm.
    Minus18Dbm = 0,
    /// −12 dBm.
    Minus12Dbm = 1,
    /// −6 dBm.
    Minus6Dbm = 2,
    /// 0 dBm (the default).
    Dbm0 = 3,
}

/// Radio settings of one dongle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RadioSettings {
    /// RF channel 0..=125 (0..=100 on a Crazyradio 2.0).
    pub channel: u8,
    /// Data rate.
    pub rate: DataRate,
    /// Transmit power.
    pub power: Power,
    /// Automatic retransmissions of an unacked packet, 0..=15.
    pub arc: u8,
    /// Raw ARD value (see [`SET_RADIO_ARD`]).
    pub ard: u16,
}

impl RadioSettings {
    /// The settings crazyflie-link-cpp uses (power 0 dBm, ARC 3, ARD for 32-byte acks).
    pub fn new(channel: u8, rate: DataRate) -> Self {
        Self {
            channel,
            rate,
            power: Power::Dbm0,
            arc: 3,
            ard: ARD_32_BYTE_ACK,
        }
    }
}

/// The answer to one packet sent with acks on (the status byte and the ack payload).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AckStatus {
    /// The drone acknowledged.
    pub acked: bool,
    /// The power detector saw a signal above −64 dBm.
    pub power_detector: bool,
    /// Retransmissions made (status bits 7..4).
    pub retries: u8,
    /// The ack payload (0..=32 bytes).
    pub payload: Vec<u8>,
}

impl AckStatus {
    /// Parses an inline-mode IN report: total length, status (bit 0 acked, bit 1 power
    /// detector, bit 2 invalid settings, bits 7..4 retries), then the payload.
    pub fn parse_inline(bytes: &[u8]) -> Result<Self, LinkError> {
        let bad = |why: String| LinkError::from(super::UsbError::Other(why));
        let [length, status, ..] = *bytes else {
            return Err(bad(format!(
                "inline ack report of {} bytes, under its 2-byte header",
                bytes.len()
            )));
        };
        let length = usize::from(length);
        if !(INLINE_IN_HEADER..=bytes.len()).contains(&length) {
            return Err(bad(format!(
                "inline ack report says {length} bytes, {} arrived",
                bytes.len()
            )));
        }
        if status & INLINE_INVALID_SETTINGS != 0 {
            return Err(LinkError::InvalidSetting(
                "the Crazyradio refused the inline settings (rate or channel)".into(),
            ));
        }
        Ok(Self {
            acked: status & 0x01 != 0,
            power_detector: status & 0x02 != 0,
            retries: status >> 4,
            payload: bytes[INLINE_IN_HEADER..length].to_vec(),
        })
    }

    /// Parses what the bulk IN returned: status byte, then payload.
    pub fn parse(bytes: &[u8]) -> Result<Self, LinkError> {
        let (&status, payload) = bytes
            .split_first()
            .ok_or(super::UsbError::Other("empty ack status".into()))?;
        Ok(Self {
            acked: status & 0x01 != 0,
            power_detector: status & 0x02 != 0,
            retries: status >> 4,
            payload: payload.to_vec(),
        })
    }
}

/// A Crazyradio. Each setter sends its control request only when the value changes.
pub struct Crazyradio<D> {
    device: D,
    channel: Option<u8>,
    rate: Option<DataRate>,
    address: Option<RadioAddress>,
    power: Option<Power>,
    arc: Option<u8>,
    ard: Option<u16>,
    ack_enabled: Option<bool>,
    /// Inline mode is on: channel, rate, address and ack flag go in each packet's header
    /// (the cached values above are then what the next header carries).
    inline: bool,
}

impl<D: UsbDevice> Crazyradio<D> {
    /// Takes an opened device, checks its firmware version and applies `settings` and the
    /// default address `E7E7E7E7E7` with acks on.
    pub fn new(device: D, settings: RadioSettings) -> Result<Self, LinkError> {
        let version = device.device_version();
        if version < MIN_VERSION {
            return Err(LinkError::Firmware {
                version: format_version(version),
                needed: "the driver needs 0.50 or newer",
            });
        }
        let mut radio = Self {
            device,
            channel: None,
            rate: None,
            address: None,
            power: None,
            arc: None,
            ard: None,
            ack_enabled: None,
            inline: false,
        };
        radio.apply(settings)?;
        radio.set_address(crate::link::DEFAULT_ADDRESS)?;
        radio.set_ack_enabled(true)?;
        radio.try_inline_mode()?;
        Ok(radio)
    }

    /// Turns inline mode on when the firmware has it and the settings fit it (after the
    /// control requests above, each of which turns it off on the dongle). A dongle that
    /// refuses the request (STALL) keeps the legacy protocol.
    fn try_inline_mode(&mut self) -> Result<(), LinkError> {
        let fits = self.rate.is_some_and(|r| r != DataRate::Kbps250)
            && self.channel.is_some_and(|c| c <= INLINE_MAX_CHANNEL);
        if !firmware_has_inline_mode(self.device.device_version()) || !fits {
            return Ok(());
        }
        match self
            .device
            .control_out(REQUEST_TYPE_OUT, SET_INLINE_MODE, INLINE_MODE_ON, 0, &[])
        {
            Ok(()) => {
                self.inline = true;
                Ok(())
            }
            Err(super::UsbError::Stall) => Ok(()),
            Err(e) => Err(e.into()),
        }
    }

    /// Inline mode is on (radio settings travel with each packet).
    pub fn inline_mode(&self) -> bool {
        self.inline
    }

    /// The firmware version as `major.minor` (from `bcdDevice`).
    pub fn version(&self) -> String {
        format_version(self.device.device_version())
    }

    /// True if the firmware can send without acks (broadcast).
    pub fn supports_broadcast(&self) -> bool {
        self.device.device_version() >= MIN_BROADCAST_VERSION
    }

    /// The device, for tests that inspect what was sent.
    pub fn device(&self) -> &D {
        &self.device
    }

    /// Applies channel, rate, power, ARC and ARD (rate first: the firmware resets the channel
    /// and ARD timing on a rate change).
    pub fn apply(&mut self, settings: RadioSettings) -> Result<(), LinkError> {
        self.set_data_rate(settings.rate)?;
        self.set_channel(settings.channel)?;
        self.set_power(settings.power)?;
        self.set_arc(settings.arc)?;
        self.set_ard(settings.ard)
    }

    fn control(&mut self, request: u8, value: u16, data: &[u8]) -> Result<(), LinkError> {
        self.device
            .control_out(REQUEST_TYPE_OUT, request, value, 0, data)
            .map_err(LinkError::from)
    }

    /// Sets the RF channel.
    pub fn set_channel(&mut self, channel: u8) -> Result<(), LinkError> {
        if channel > crate::link::MAX_CHANNEL {
            return Err(LinkError::InvalidSetting(format!(
                "channel {channel} > 125"
            )));
        }
        if self.inline && channel > INLINE_MAX_CHANNEL {
            return Err(LinkError::InvalidSetting(format!(
                "channel {channel} > {INLINE_MAX_CHANNEL} on a Crazyradio 2.0"
            )));
        }
        if self.inline {
            // Carried by the next packet's header.
            self.channel = Some(channel);
        } else if self.channel != Some(channel) {
            self.channel = None;
            self.control(SET_RADIO_CHANNEL, u16::from(channel), &[])?;
            self.channel = Some(channel);
        }
        Ok(())
    }

    /// Sets the data rate.
    pub fn set_data_rate(&mut self, rate: DataRate) -> Result<(), LinkError> {
        if self.inline && rate == DataRate::Kbps250 {
            return Err(LinkError::InvalidSetting(
                "250K is not a Crazyradio 2.0 data rate".into(),
            ));
        }
        if self.inline {
            self.rate = Some(rate);
        } else if self.rate != Some(rate) {
            self.rate = None;
            self.control(SET_DATA_RATE, rate.wire_value(), &[])?;
            self.rate = Some(rate);
        }
        Ok(())
    }

    /// Sets the address packets go to (and acks come from).
    pub fn set_address(&mut self, address: RadioAddress) -> Result<(), LinkError> {
        if self.inline {
            self.address = Some(address);
        } else if self.address != Some(address) {
            self.address = None;
            self.control(SET_RADIO_ADDRESS, 0, &address.0)?;
            self.address = Some(address);
        }
        Ok(())
    }

    /// Sets the transmit power.
    pub fn set_power(&mut self, power: Power) -> Result<(), LinkError> {
        if self.power != Some(power) {
            self.power = None;
            self.control(SET_RADIO_POWER, power as u16, &[])?;
            self.power = Some(power);
        }
        Ok(())
    }

    /// Sets the automatic retransmit count.
    pub fn set_arc(&mut self, arc: u8) -> Result<(), LinkError> {
        if arc > 15 {
            return Err(LinkError::InvalidSetting(format!("ARC {arc} > 15")));
        }
        if self.arc != Some(arc) {
            self.arc = None;
            self.control(SET_RADIO_ARC, u16::from(arc), &[])?;
            self.arc = Some(arc);
        }
        Ok(())
    }

    /// Sets the automatic retransmit delay (raw value, see [`SET_RADIO_ARD`]).
    pub fn set_ard(&mut self, ard: u16) -> Result<(), LinkError> {
        if !(ard <= 0x0F || (0x80..=0xA0).contains(&ard)) {
            return Err(LinkError::InvalidSetting(format!("ARD {ard:#04x}")));
        }
        if self.ard != Some(ard) {
            self.ard = None;
            self.control(SET_RADIO_ARD, ard, &[])?;
            self.ard = Some(ard);
        }
        Ok(())
    }

    /// Turns acknowledgements on (unicast) or off (broadcast).
    pub fn set_ack_enabled(&mut self, enabled: bool) -> Result<(), LinkError> {
        if self.inline {
            self.ack_enabled = Some(enabled);
        } else if self.ack_enabled != Some(enabled) {
            self.ack_enabled = None;
            self.control(ACK_ENABLE, u16::from(enabled), &[])?;
            self.ack_enabled = Some(enabled);
        }
        Ok(())
    }

    /// Sends one packet to `address` with acks on and returns the ack status and payload.
    pub fn send_acked(
        &mut self,
        address: RadioAddress,
        bytes: &[u8],
    ) -> Result<AckStatus, LinkError> {
        check_len(bytes)?;
        self.set_address(address)?;
        self.set_ack_enabled(true)?;
        if self.inline {
            return self.send_inline(bytes);
        }
        self.device.bulk_out(EP_OUT, bytes)?;
        let mut buf = [0u8; MAX_PACKET];
        let n = self.device.bulk_in(EP_IN, &mut buf, ACK_TIMEOUT)?;
        AckStatus::parse(&buf[..n])
    }

    /// One packet in inline mode with the cached settings in its header; the dongle answers
    /// every packet (acks on or off) with an IN report, which is read here.
    fn send_inline(&mut self, bytes: &[u8]) -> Result<AckStatus, LinkError> {
        let (Some(rate), Some(channel), Some(address), Some(ack)) =
            (self.rate, self.channel, self.address, self.ack_enabled)
        else {
            return Err(LinkError::InvalidSetting(
                "inline packet before the radio settings were applied".into(),
            ));
        };
        let out = encode_inline(rate, channel, address, ack, bytes)?;
        self.device.bulk_out(EP_OUT, &out)?;
        let mut buf = [0u8; MAX_PACKET];
        let n = self.device.bulk_in(EP_IN, &mut buf, ACK_TIMEOUT)?;
        AckStatus::parse_inline(&buf[..n])
    }

    /// Sends one packet to the broadcast address with acks off (no IN transfer follows).
    pub fn send_broadcast(&mut self, bytes: &[u8]) -> Result<(), LinkError> {
        check_len(bytes)?;
        self.prepare_broadcast()?;
        if self.inline {
            return self.send_inline(bytes).map(|_| ());
        }
        self.device.bulk_out(EP_OUT, bytes).map_err(LinkError::from)
    }

    /// Sends two broadcast packets of the same length in one USB transfer: with acks off the
    /// firmware splits an OUT of more than 32 bytes into two equal halves (the Crazyradio USB protocol).
    pub fn send_broadcast_pair(&mut self, first: &[u8], second: &[u8]) -> Result<(), LinkError> {
        check_len(first)?;
        // Inline mode has no two-packet transfer: one packet (and its report) each.
        if self.inline || first.len() != second.len() || first.len() * 2 <= MAX_RADIO_PACKET {
            // Unequal or short packets would not be split: send them one by one.
            self.send_broadcast(first)?;
            return self.send_broadcast(second);
        }
        self.prepare_broadcast()?;
        let mut both = Vec::with_capacity(first.len() * 2);
        both.extend_from_slice(first);
        both.extend_from_slice(second);
        self.device.bulk_out(EP_OUT, &both).map_err(LinkError::from)
    }

    fn prepare_broadcast(&mut self) -> Result<(), LinkError> {
        if !self.supports_broadcast() {
            return Err(LinkError::Firmware {
                version: self.version(),
                needed: "broadcast needs Crazyradio PA 99.55 or Crazyradio 2.0 3.2",
            });
        }
        self.set_address(RadioAddress::BROADCAST)?;
        self.set_ack_enabled(false)
    }
}

/// The bulk OUT of one inline-mode packet: total length (header included), the data rate in
/// bits 1..0 with the ack flag in bit 4, the channel, the 5 address bytes, then the packet.
pub fn encode_inline(
    rate: DataRate,
    channel: u8,
    address: RadioAddress,
    ack: bool,
    packet: &[u8],
) -> Result<Vec<u8>, LinkError> {
    check_len(packet)?;
    if rate == DataRate::Kbps250 || channel > INLINE_MAX_CHANNEL {
        return Err(LinkError::InvalidSetting(format!(
            "{rate} on channel {channel}: inline mode carries 1M or 2M on channels 0..={INLINE_MAX_CHANNEL}"
        )));
    }
    let mut out = Vec::with_capacity(INLINE_OUT_HEADER + packet.len());
    out.push((INLINE_OUT_HEADER + packet.len()) as u8);
    out.push(rate.wire_value() as u8 | if ack { INLINE_ACK_FLAG } else { 0 });
    out.push(channel);
    out.extend_from_slice(&address.0);
    out.extend_from_slice(packet);
    Ok(out)
}

fn check_len(bytes: &[u8]) -> Result<(), LinkError> {
    if bytes.is_empty() || bytes.len() > MAX_RADIO_PACKET {
        return Err(LinkError::InvalidSetting(format!(
            "a radio packet is 1..=32 bytes, not {}",
            bytes.len()
        )));
    }
    Ok(())
}

/// `bcdDevice` as `major.minor` (`0x9955` → "99.55").
pub fn format_version(bcd: u16) -> String {
    format!("{:x}.{:02x}", bcd >> 8, bcd & 0xFF)
}
