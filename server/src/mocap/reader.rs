//! A bounds-checked little-endian byte reader for the datagram parsers: every read either
//! returns a value or a [`MocapParseError::Truncated`] naming what was being read, never a panic.

use super::MocapParseError;

/// A cursor over a byte slice. All reads are little-endian.
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, pos: 0 }
    }

    /// The offset of the next byte to read [bytes from the start].
    pub(crate) fn pos(&self) -> usize {
        self.pos
    }

    /// How many bytes are left.
    pub(crate) fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    /// The next `n` bytes.
    pub(crate) fn take(
        &mut self,
        n: usize,
        what: &'static str,
    ) -> Result<&'a [u8], MocapParseError> {
        if n > self.remaining() {
            return Err(MocapParseError::Truncated {
                what,
                offset: self.pos,
                needed: n,
                available: self.remaining(),
            });
        }
        let out = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }

    /// Skips `n` bytes.
    pub(crate) fn skip(&mut self, n: usize, what: &'static str) -> Result<(), MocapParseError> {
        self.take(n, what).map(|_| ())
    }

    fn array<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], MocapParseError> {
        let mut out = [0; N];
        out.copy_from_slice(self.take(N, what)?);
        Ok(out)
    }

    pub(crate) fn u8(&mut self, what: &'static str) -> Result<u8, MocapParseError> {
        Ok(self.array::<1>(what)?[0])
    }

    pub(crate) fn u16(&mut self, what: &'static str) -> Result<u16, MocapParseError> {
        self.array(what).map(u16::from_le_bytes)
    }

    pub(crate) fn i16(&mut self, what: &'static str) -> Result<i16, MocapParseError> {
        self.array(what).map(i16::from_le_bytes)
    }

    pub(crate) fn u32(&mut self, what: &'static str) -> Result<u32, MocapParseError> {
        self.array(what).map(u32::from_le_bytes)
    }

    pub(crate) fn i32(&mut self, what: &'static str) -> Result<i32, MocapParseError> {
        self.array(what).map(i32::from_le_bytes)
    }

    pub(crate) fn f32(&mut self, what: &'static str) -> Result<f32, MocapParseError> {
        self.array(what).map(f32::from_le_bytes)
    }

    pub(crate) fn f64(&mut self, what: &'static str) -> Result<f64, MocapParseError> {
        self.array(what).map(f64::from_le_bytes)
    }

    /// A count field: an `i32` that must be in `0..=max`.
    pub(crate) fn count(
        &mut self,
        what: &'static str,
        max: usize,
    ) -> Result<usize, MocapParseError> {
        let offset = self.pos;
        let value = self.i32(what)?;
        usize::try_from(value)
            .ok()
            .filter(|&n| n <= max)
            .ok_or(MocapParseError::BadCount {
                what,
                offset,
                value: i64::from(value),
            })
    }

    /// A NUL-terminated string (the NUL is consumed, not returned); invalid UTF-8 is replaced.
    pub(crate) fn cstr(&mut self, what: &'static str) -> Result<String, MocapParseError> {
        let rest = &self.bytes[self.pos..];
        let Some(len) = rest.iter().position(|&b| b == 0) else {
            return Err(MocapParseError::Unterminated {
                what,
                offset: self.pos,
            });
        };
        let text = String::from_utf8_lossy(&rest[..len]).into_owned();
        self.pos += len + 1;
        Ok(text)
    }
}
