//! CRC-32 for the log and param TOC info replies (the TOC CRC of Bitcraze's CRTP documentation, log and param services).
//!
//! The standard IEEE 802.3 CRC-32 (reflected polynomial `0xEDB88320`, initial value and final
//! XOR `0xFFFFFFFF`; `crc32(b"123456789") == 0xCBF43926`), the one the stock firmware uses.
//! Clients use the value only as a cache key for the TOC, so what it covers is ours to fix:
//! [`TocCrc`] feeds, for each entry in id order, the entry's GET_ITEM_V2 reply payload after
//! the id: `[type byte, group, 0, name, 0]`. Any change of type, name or order changes it.

/// CRC-32 (IEEE) of `bytes`.
pub fn crc32(bytes: &[u8]) -> u32 {
    Crc32::new().update(bytes).finish()
}

/// Incremental CRC-32 (IEEE), bit by bit: no table, tiny code, fast enough for a TOC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Crc32 {
    state: u32,
}

impl Crc32 {
    /// A fresh CRC.
    pub fn new() -> Self {
        Self { state: 0xFFFF_FFFF }
    }

    /// Feeds `bytes`.
    pub fn update(mut self, bytes: &[u8]) -> Self {
        for &b in bytes {
            self.state ^= u32::from(b);
            for _ in 0..8 {
                let mask = (self.state & 1).wrapping_neg();
                self.state = (self.state >> 1) ^ (0xEDB8_8320 & mask);
            }
        }
        self
    }

    /// The CRC of everything fed so far.
    pub fn finish(self) -> u32 {
        !self.state
    }
}

impl Default for Crc32 {
    fn default() -> Self {
        Self::new()
    }
}

/// The TOC CRC of a log or param table: feed the entries in id order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TocCrc {
    crc: Crc32,
}

impl TocCrc {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one entry: its type byte (with flags, as in the item reply), group and name.
    pub fn entry(mut self, type_byte: u8, group: &[u8], name: &[u8]) -> Self {
        self.crc = self
            .crc
            .update(&[type_byte])
            .update(group)
            .update(&[0])
            .update(name)
            .update(&[0]);
        self
    }

    /// The CRC to put in the GET_INFO_V2 reply.
    pub fn finish(self) -> u32 {
        self.crc.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_value_of_the_ieee_crc() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    #[test]
    fn incremental_equals_one_shot() {
        assert_eq!(
            Crc32::new().update(b"1234").update(b"56789").finish(),
            crc32(b"123456789")
        );
    }

    #[test]
    fn toc_crc_is_the_crc_of_the_item_payloads() {
        let crc = TocCrc::new()
            .entry(0x07, b"stateEstimate", b"x")
            .entry(0x02, b"pm", b"vbatMV")
            .finish();
        assert_eq!(crc, crc32(b"\x07stateEstimate\0x\0\x02pm\0vbatMV\0"));
    }
}
