//! The USB boundary of the Crazyradio driver: a small trait ([`UsbDevice`]) with the four
//! transfers the dongle needs, and its implementation for real hardware with `nusb` (pure
//! Rust, no libusb: nothing to install).
//!
//! Tests put [`super::fake::FakeUsb`] behind the same trait.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Duration;

use nusb::MaybeFuture as _;
use nusb::transfer::{Buffer, Bulk, ControlIn, ControlOut, ControlType, In, Out, Recipient};

use crate::link::{Dongle, LinkError};

/// The Crazyradio PA / 2.0 (legacy USB protocol) vendor id.
pub const CRAZYRADIO_VID: u16 = 0x1915;
/// The Crazyradio PA / 2.0 (legacy USB protocol) product id.
pub const CRAZYRADIO_PID: u16 = 0x7777;
/// Bulk OUT endpoint: packets to send.
pub const EP_OUT: u8 = 0x01;
/// Bulk IN endpoint: ack status and payload.
pub const EP_IN: u8 = 0x81;
/// Max packet size of both bulk endpoints [bytes].
pub const MAX_PACKET: usize = 64;

/// A failed USB transfer.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum UsbError {
    /// No answer in time.
    #[error("timed out")]
    Timeout,
    /// The device went away.
    #[error("device disconnected")]
    Disconnected,
    /// The device refused the request (STALL).
    #[error("request stalled by the device")]
    Stall,
    /// Anything else the OS reported.
    #[error("{0}")]
    Other(String),
}

/// The transfers the Crazyradio driver makes. `request_type` is the raw `bmRequestType`
/// (0x40 vendor OUT to the device, 0xC0 vendor IN).
pub trait UsbDevice: Send {
    /// The device's `bcdDevice`: the Crazyradio's firmware version (`0x9955` = 99.55).
    fn device_version(&self) -> u16;
    /// A control transfer to the device, with `data` in the data stage.
    fn control_out(
        &mut self,
        request_type: u8,
        request: u8,
        value: u16,
        index: u16,
        data: &[u8],
    ) -> Result<(), UsbError>;
    /// A control transfer from the device; returns the bytes read into `buf`.
    fn control_in(
        &mut self,
        request_type: u8,
        request: u8,
        value: u16,
        index: u16,
        buf: &mut [u8],
    ) -> Result<usize, UsbError>;
    /// A bulk OUT transfer.
    fn bulk_out(&mut self, endpoint: u8, data: &[u8]) -> Result<(), UsbError>;
    /// A bulk IN transfer of at most `buf.len()` bytes; returns how many arrived.
    fn bulk_in(
        &mut self,
        endpoint: u8,
        buf: &mut [u8],
        timeout: Duration,
    ) -> Result<usize, UsbError>;
}

/// Timeout of control and bulk OUT transfers.
const TRANSFER_TIMEOUT: Duration = Duration::from_millis(100);

/// A Crazyradio opened with `nusb`.
pub struct NusbDevice {
    interface: nusb::Interface,
    ep_out: nusb::Endpoint<Bulk, Out>,
    ep_in: nusb::Endpoint<Bulk, In>,
    version: u16,
    serial: Option<String>,
}

impl std::fmt::Debug for NusbDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NusbDevice")
            .field("version", &format_args!("{:#06x}", self.version))
            .field("serial", &self.serial)
            .finish_non_exhaustive()
    }
}

impl NusbDevice {
    /// Opens the Crazyradio a URI names. No USB subsystem, no dongle or not that one:
    /// [`LinkError::NoDongle`]; no permission: [`LinkError::Access`]. Never panics (a panic
    /// inside the USB stack is caught and reported as `NoDongle`).
    pub fn open(dongle: &Dongle) -> Result<Self, LinkError> {
        match catch_unwind(AssertUnwindSafe(|| Self::open_inner(dongle))) {
            Ok(result) => result,
            Err(_) => Err(LinkError::NoDongle {
                dongle: Some(dongle.clone()),
                reason: "the USB stack failed to start (no USB subsystem?)".into(),
            }),
        }
    }

    /// The dongle's USB serial number, if it has one.
    pub fn serial(&self) -> Option<&str> {
        self.serial.as_deref()
    }

    fn open_inner(dongle: &Dongle) -> Result<Self, LinkError> {
        let no_dongle = |reason: String| LinkError::NoDongle {
            dongle: Some(dongle.clone()),
            reason,
        };
        let devices = nusb::list_devices()
            .wait()
            .map_err(|e| no_dongle(format!("cannot list USB devices ({e}); no USB subsystem?")))?;
        let radios: Vec<nusb::DeviceInfo> = devices
            .filter(|d| d.vendor_id() == CRAZYRADIO_VID && d.product_id() == CRAZYRADIO_PID)
            .collect();
        let count = radios.len();
        let info = match dongle {
            Dongle::Index(n) => radios.into_iter().nth(*n),
            Dongle::Serial(s) => radios.into_iter().find(|d| {
                d.serial_number()
                    .is_some_and(|ser| ser.eq_ignore_ascii_case(s))
            }),
        }
        .ok_or_else(|| {
            no_dongle(format!(
                "{count} USB device(s) {CRAZYRADIO_VID:04x}:{CRAZYRADIO_PID:04x} present"
            ))
        })?;
        let access = |what: &str, e: nusb::Error| {
            LinkError::Access(format!(
                "{what}: {e} (on Linux, install Bitcraze's udev rule for 1915:7777)"
            ))
        };
        let device = info.open().wait().map_err(|e| access("open", e))?;
        let interface = device
            .claim_interface(0)
            .wait()
            .map_err(|e| access("claim interface 0", e))?;
        let ep_out = interface
            .endpoint::<Bulk, Out>(EP_OUT)
            .map_err(|e| access("bulk OUT endpoint", e))?;
        let ep_in = interface
            .endpoint::<Bulk, In>(EP_IN)
            .map_err(|e| access("bulk IN endpoint", e))?;
        Ok(Self {
            interface,
            ep_out,
            ep_in,
            version: info.device_version(),
            serial: info.serial_number().map(str::to_owned),
        })
    }
}

fn control_type(request_type: u8) -> (ControlType, Recipient) {
    let ty = match (request_type >> 5) & 0b11 {
        0 => ControlType::Standard,
        1 => ControlType::Class,
        _ => ControlType::Vendor,
    };
    let recipient = match request_type & 0b1_1111 {
        0 => Recipient::Device,
        1 => Recipient::Interface,
        2 => Recipient::Endpoint,
        _ => Recipient::Other,
    };
    (ty, recipient)
}

fn map_err(e: nusb::transfer::TransferError) -> UsbError {
    use nusb::transfer::TransferError as E;
    match e {
        E::Cancelled => UsbError::Timeout,
        E::Stall => UsbError::Stall,
        E::Disconnected => UsbError::Disconnected,
        other => UsbError::Other(other.to_string()),
    }
}

impl UsbDevice for NusbDevice {
    fn device_version(&self) -> u16 {
        self.version
    }

    fn control_out(
        &mut self,
        request_type: u8,
        request: u8,
        value: u16,
        index: u16,
        data: &[u8],
    ) -> Result<(), UsbError> {
        let (control_type, recipient) = control_type(request_type);
        let req = ControlOut {
            control_type,
            recipient,
            request,
            value,
            index,
            data,
        };
        self.interface
            .control_out(req, TRANSFER_TIMEOUT)
            .wait()
            .map_err(map_err)
    }

    fn control_in(
        &mut self,
        request_type: u8,
        request: u8,
        value: u16,
        index: u16,
        buf: &mut [u8],
    ) -> Result<usize, UsbError> {
        let (control_type, recipient) = control_type(request_type);
        let req = ControlIn {
            control_type,
            recipient,
            request,
            value,
            index,
            length: u16::try_from(buf.len()).unwrap_or(u16::MAX),
        };
        let data = self
            .interface
            .control_in(req, TRANSFER_TIMEOUT)
            .wait()
            .map_err(map_err)?;
        let n = data.len().min(buf.len());
        buf[..n].copy_from_slice(&data[..n]);
        Ok(n)
    }

    fn bulk_out(&mut self, endpoint: u8, data: &[u8]) -> Result<(), UsbError> {
        if endpoint != EP_OUT {
            return Err(UsbError::Other(format!("no OUT endpoint {endpoint:#04x}")));
        }
        let completion = self
            .ep_out
            .transfer_blocking(Buffer::from(data), TRANSFER_TIMEOUT);
        completion.status.map_err(map_err)
    }

    fn bulk_in(
        &mut self,
        endpoint: u8,
        buf: &mut [u8],
        timeout: Duration,
    ) -> Result<usize, UsbError> {
        if endpoint != EP_IN {
            return Err(UsbError::Other(format!("no IN endpoint {endpoint:#04x}")));
        }
        // nusb wants IN lengths in whole max-size packets; a short packet ends the transfer.
        let len = buf.len().div_ceil(MAX_PACKET).max(1) * MAX_PACKET;
        let completion = self.ep_in.transfer_blocking(Buffer::new(len), timeout);
        completion.status.map_err(map_err)?;
        let n = completion.actual_len.min(buf.len());
        buf[..n].copy_from_slice(&completion.buffer[..n]);
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_types_map_to_nusb() {
        assert!(matches!(
            control_type(0x40),
            (ControlType::Vendor, Recipient::Device)
        ));
        assert!(matches!(
            control_type(0xC0),
            (ControlType::Vendor, Recipient::Device)
        ));
        assert!(matches!(
            control_type(0x21),
            (ControlType::Class, Recipient::Interface)
        ));
    }

    #[test]
    fn opening_without_a_dongle_is_an_error_not_a_panic() {
        // This container has no USB at all; a machine with a Crazyradio plugged in skips this.
        match NusbDevice::open(&Dongle::Index(0)) {
            Err(LinkError::NoDongle { reason, .. }) => assert!(!reason.is_empty()),
            Err(LinkError::Access(_)) | Ok(_) => {} // a real dongle is present
            Err(other) => panic!("unexpected error {other}"),
        }
        match NusbDevice::open(&Dongle::Index(1000)) {
            Err(LinkError::NoDongle { .. }) => {}
            other => panic!("unexpected {other:?}"),
        }
    }
}
