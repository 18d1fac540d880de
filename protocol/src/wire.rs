//! Little-endian reading and writing of packed payloads (crate-internal). Nothing here can
//! panic: reads past the end give `DecodeError::Truncated`, writes past 30 bytes are dropped
//! (the packet types are sized so that they never are).

use crate::bounded::BoundedVec;
use crate::error::DecodeError;
use crate::header::{MAX_PAYLOAD, RawPacket};

/// A cursor over a payload.
pub(crate) struct Reader<'a> {
    data: &'a [u8],
}

impl<'a> Reader<'a> {
    pub(crate) fn new(data: &'a [u8]) -> Self {
        Self { data }
    }

    /// A reader over a payload that must be exactly `len` bytes long.
    pub(crate) fn exact(data: &'a [u8], len: usize) -> Result<Self, DecodeError> {
        if data.len() == len {
            Ok(Self { data })
        } else {
            Err(DecodeError::WrongLength {
                expected: len,
                got: data.len(),
            })
        }
    }

    pub(crate) fn array<const K: usize>(&mut self) -> Result<[u8; K], DecodeError> {
        let (head, rest) = self
            .data
            .split_first_chunk::<K>()
            .ok_or(DecodeError::Truncated)?;
        self.data = rest;
        Ok(*head)
    }

    pub(crate) fn u8(&mut self) -> Result<u8, DecodeError> {
        Ok(self.array::<1>()?[0])
    }
    pub(crate) fn u16(&mut self) -> Result<u16, DecodeError> {
        Ok(u16::from_le_bytes(self.array()?))
    }
    pub(crate) fn i16(&mut self) -> Result<i16, DecodeError> {
        Ok(i16::from_le_bytes(self.array()?))
    }
    pub(crate) fn u32(&mut self) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.array()?))
    }
    pub(crate) fn u24(&mut self) -> Result<u32, DecodeError> {
        let [a, b, c] = self.array()?;
        Ok(u32::from_le_bytes([a, b, c, 0]))
    }
    pub(crate) fn f32(&mut self) -> Result<f32, DecodeError> {
        Ok(f32::from_le_bytes(self.array()?))
    }
    pub(crate) fn f32x3(&mut self) -> Result<[f32; 3], DecodeError> {
        Ok([self.f32()?, self.f32()?, self.f32()?])
    }
    pub(crate) fn i16x3(&mut self) -> Result<[i16; 3], DecodeError> {
        Ok([self.i16()?, self.i16()?, self.i16()?])
    }
    /// A C `bool`: strictly 0 or 1, so that decoding then encoding gives the same bytes.
    pub(crate) fn bool(&mut self, field: &'static str) -> Result<bool, DecodeError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(DecodeError::InvalidValue { field }),
        }
    }
    /// Bytes up to (not including) the next NUL; the NUL is consumed.
    pub(crate) fn cstr(&mut self) -> Result<&'a [u8], DecodeError> {
        let nul = self
            .data
            .iter()
            .position(|&b| b == 0)
            .ok_or(DecodeError::Truncated)?;
        let (s, rest) = self
            .data
            .split_at_checked(nul)
            .ok_or(DecodeError::Truncated)?;
        self.data = rest.get(1..).unwrap_or(&[]);
        Ok(s)
    }
    /// Everything not read yet.
    pub(crate) fn rest(&mut self) -> &'a [u8] {
        core::mem::take(&mut self.data)
    }
    /// The rest as a bounded byte list.
    pub(crate) fn rest_bounded<const N: usize>(
        &mut self,
    ) -> Result<BoundedVec<u8, N>, DecodeError> {
        let rest = self.rest();
        BoundedVec::from_slice(rest).map_err(|_| DecodeError::WrongLength {
            expected: N,
            got: rest.len(),
        })
    }
    pub(crate) fn remaining(&self) -> usize {
        self.data.len()
    }
    /// Succeeds when everything was read.
    pub(crate) fn end(&self) -> Result<(), DecodeError> {
        if self.data.is_empty() {
            Ok(())
        } else {
            Err(DecodeError::TrailingBytes)
        }
    }
}

/// Builds a payload of at most 30 bytes.
pub(crate) struct Writer {
    buf: [u8; MAX_PAYLOAD],
    len: usize,
}

impl Writer {
    pub(crate) fn new() -> Self {
        Self {
            buf: [0; MAX_PAYLOAD],
            len: 0,
        }
    }
    pub(crate) fn bytes(&mut self, bytes: &[u8]) -> &mut Self {
        for &b in bytes {
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = b;
                self.len += 1;
            }
        }
        self
    }
    pub(crate) fn u8(&mut self, v: u8) -> &mut Self {
        self.bytes(&[v])
    }
    pub(crate) fn bool(&mut self, v: bool) -> &mut Self {
        self.u8(u8::from(v))
    }
    pub(crate) fn u16(&mut self, v: u16) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }
    pub(crate) fn i16(&mut self, v: i16) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }
    pub(crate) fn u24(&mut self, v: u32) -> &mut Self {
        let [a, b, c, _] = v.to_le_bytes();
        self.bytes(&[a, b, c])
    }
    pub(crate) fn u32(&mut self, v: u32) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }
    pub(crate) fn f32(&mut self, v: f32) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }
    pub(crate) fn f32x3(&mut self, v: [f32; 3]) -> &mut Self {
        self.f32(v[0]).f32(v[1]).f32(v[2])
    }
    pub(crate) fn i16x3(&mut self, v: [i16; 3]) -> &mut Self {
        self.i16(v[0]).i16(v[1]).i16(v[2])
    }
    pub(crate) fn packet(&self, header: u8) -> RawPacket {
        RawPacket::from_parts(header, self.buf, self.len)
    }
}
