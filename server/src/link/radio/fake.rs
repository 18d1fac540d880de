//! A fake Crazyradio for tests: it records every control request and bulk transfer, and
//! answers bulk IN transfers from a script of ack replies.
//!
//! The fake is shareable ([`FakeUsb::clone`] shares the record and the script), so a test can
//! hand one clone to the driver (even into the link's worker thread) and inspect the other.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use super::usb::{UsbDevice, UsbError};

/// One transfer the driver made.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum UsbEvent {
    /// A control OUT: `(bmRequestType, bRequest, wValue, wIndex, data)`.
    ControlOut {
        /// `bmRequestType`.
        request_type: u8,
        /// `bRequest`.
        request: u8,
        /// `wValue`.
        value: u16,
        /// `wIndex`.
        index: u16,
        /// The data stage.
        data: Vec<u8>,
    },
    /// A control IN of `length` bytes.
    ControlIn {
        /// `bmRequestType`.
        request_type: u8,
        /// `bRequest`.
        request: u8,
        /// `wValue`.
        value: u16,
        /// `wIndex`.
        index: u16,
        /// `wLength`.
        length: usize,
    },
    /// A bulk OUT on `endpoint`.
    BulkOut {
        /// Endpoint address.
        endpoint: u8,
        /// The bytes sent.
        data: Vec<u8>,
    },
    /// A bulk IN on `endpoint` (what it returned is in the script).
    BulkIn {
        /// Endpoint address.
        endpoint: u8,
    },
}

impl UsbEvent {
    /// Shorthand for a vendor OUT request to the device (`bmRequestType` 0x40, `wIndex` 0).
    pub fn vendor(request: u8, value: u16, data: &[u8]) -> Self {
        Self::ControlOut {
            request_type: 0x40,
            request,
            value,
            index: 0,
            data: data.to_vec(),
        }
    }

    /// Shorthand for a bulk OUT on EP 0x01.
    pub fn out(data: &[u8]) -> Self {
        Self::BulkOut {
            endpoint: 0x01,
            data: data.to_vec(),
        }
    }

    /// Shorthand for a bulk IN on EP 0x81.
    pub fn read() -> Self {
        Self::BulkIn { endpoint: 0x81 }
    }
}

#[derive(Debug, Default)]
struct State {
    events: Vec<UsbEvent>,
    replies: VecDeque<Result<Vec<u8>, UsbError>>,
    fail_next_control: Option<UsbError>,
    /// `bRequest`s every control OUT of which stalls (a firmware without that request).
    refused: Vec<u8>,
}

/// The fake device. `version` is what `bcdDevice` reports.
#[derive(Debug, Clone)]
pub struct FakeUsb {
    version: u16,
    state: Arc<Mutex<State>>,
}

impl FakeUsb {
    /// A fake with firmware `version` (`0x9955` for a Crazyradio PA on current firmware).
    pub fn new(version: u16) -> Self {
        Self {
            version,
            state: Arc::default(),
        }
    }

    fn state(&self) -> MutexGuard<'_, State> {
        // A test that panicked while holding the lock has failed already; keep its data.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Queues the bytes the next bulk IN returns (status byte, then ack payload).
    pub fn reply(&self, bytes: &[u8]) -> &Self {
        self.state().replies.push_back(Ok(bytes.to_vec()));
        self
    }

    /// Queues an acked reply: status `0x01 | retries << 4`, then `payload`.
    pub fn ack(&self, retries: u8, payload: &[u8]) -> &Self {
        let mut bytes = vec![0x01 | (retries << 4)];
        bytes.extend_from_slice(payload);
        self.reply(&bytes)
    }

    /// Queues an inline-mode report (Crazyradio 2.0): total length, status `0x01 | retries
    /// << 4` (or `retries << 4` when not `acked`), then `payload`.
    pub fn inline_ack(&self, acked: bool, retries: u8, payload: &[u8]) -> &Self {
        let mut bytes = vec![(2 + payload.len()) as u8, u8::from(acked) | (retries << 4)];
        bytes.extend_from_slice(payload);
        self.reply(&bytes)
    }

    /// Makes every control OUT with this `bRequest` stall, as a firmware without it does.
    pub fn refuse_request(&self, request: u8) {
        self.state().refused.push(request);
    }

    /// Queues an un-acked reply after `retries` retransmissions.
    pub fn no_ack(&self, retries: u8) -> &Self {
        self.reply(&[retries << 4])
    }

    /// Queues an error for the next bulk IN.
    pub fn fail_read(&self, error: UsbError) -> &Self {
        self.state().replies.push_back(Err(error));
        self
    }

    /// Makes the next control OUT fail.
    pub fn fail_next_control(&self, error: UsbError) {
        self.state().fail_next_control = Some(error);
    }

    /// Takes the transfers recorded so far.
    pub fn take_events(&self) -> Vec<UsbEvent> {
        std::mem::take(&mut self.state().events)
    }

    /// How many scripted replies are still unread.
    pub fn pending_replies(&self) -> usize {
        self.state().replies.len()
    }
}

impl UsbDevice for FakeUsb {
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
        let mut s = self.state();
        s.events.push(UsbEvent::ControlOut {
            request_type,
            request,
            value,
            index,
            data: data.to_vec(),
        });
        if s.refused.contains(&request) {
            return Err(UsbError::Stall);
        }
        s.fail_next_control.take().map_or(Ok(()), Err)
    }

    fn control_in(
        &mut self,
        request_type: u8,
        request: u8,
        value: u16,
        index: u16,
        buf: &mut [u8],
    ) -> Result<usize, UsbError> {
        self.state().events.push(UsbEvent::ControlIn {
            request_type,
            request,
            value,
            index,
            length: buf.len(),
        });
        Ok(0)
    }

    fn bulk_out(&mut self, endpoint: u8, data: &[u8]) -> Result<(), UsbError> {
        self.state().events.push(UsbEvent::BulkOut {
            endpoint,
            data: data.to_vec(),
        });
        Ok(())
    }

    fn bulk_in(
        &mut self,
        endpoint: u8,
        buf: &mut [u8],
        _timeout: Duration,
    ) -> Result<usize, UsbError> {
        let mut s = self.state();
        s.events.push(UsbEvent::BulkIn { endpoint });
        let reply = s.replies.pop_front().unwrap_or(Err(UsbError::Timeout))?;
        let n = reply.len().min(buf.len());
        buf[..n].copy_from_slice(&reply[..n]);
        Ok(n)
    }
}
