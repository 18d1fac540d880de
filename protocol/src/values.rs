//! Log and param variable types and typed values (as documented publicly: the log service, the param service). The two services
//! number their types differently: log `7` is a float, param `0x06` is a float.

use crate::bounded::BoundedVec;
use crate::error::{CapacityError, DecodeError};

/// A log variable type (`log.h`): the low nibble of a log TOC type byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[repr(u8)]
pub enum LogType {
    /// 1: `uint8_t`.
    #[default]
    U8 = 1,
    /// 2: `uint16_t`.
    U16 = 2,
    /// 3: `uint32_t`.
    U32 = 3,
    /// 4: `int8_t`.
    I8 = 4,
    /// 5: `int16_t`.
    I16 = 5,
    /// 6: `int32_t`.
    I32 = 6,
    /// 7: `float`.
    F32 = 7,
    /// 8: IEEE half float (transmitted type only).
    Fp16 = 8,
}

impl LogType {
    /// The type for a code (1..=8).
    pub fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            1 => Self::U8,
            2 => Self::U16,
            3 => Self::U32,
            4 => Self::I8,
            5 => Self::I16,
            6 => Self::I32,
            7 => Self::F32,
            8 => Self::Fp16,
            _ => return None,
        })
    }

    /// The code.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// Size of a value on the wire [bytes].
    pub fn size(self) -> usize {
        match self {
            Self::U8 | Self::I8 => 1,
            Self::U16 | Self::I16 | Self::Fp16 => 2,
            Self::U32 | Self::I32 | Self::F32 => 4,
        }
    }
}

/// A param variable type (`param.h`): bits 0–1 size (1, 2, 4, 8 bytes), bit 2 float, bit 3
/// unsigned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[repr(u8)]
pub enum ParamType {
    /// 0x00: `int8_t`.
    I8 = 0x00,
    /// 0x01: `int16_t`.
    I16 = 0x01,
    /// 0x02: `int32_t`.
    I32 = 0x02,
    /// 0x03: `int64_t`.
    I64 = 0x03,
    /// 0x05: IEEE half float.
    Fp16 = 0x05,
    /// 0x06: `float`.
    F32 = 0x06,
    /// 0x07: `double`.
    F64 = 0x07,
    /// 0x08: `uint8_t`.
    U8 = 0x08,
    /// 0x09: `uint16_t`.
    U16 = 0x09,
    /// 0x0A: `uint32_t`.
    U32 = 0x0A,
    /// 0x0B: `uint64_t`.
    U64 = 0x0B,
}

impl ParamType {
    /// The type for a code (the low nibble of a param type byte).
    pub fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            0x00 => Self::I8,
            0x01 => Self::I16,
            0x02 => Self::I32,
            0x03 => Self::I64,
            0x05 => Self::Fp16,
            0x06 => Self::F32,
            0x07 => Self::F64,
            0x08 => Self::U8,
            0x09 => Self::U16,
            0x0A => Self::U32,
            0x0B => Self::U64,
            _ => return None,
        })
    }

    /// The code.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// Size of a value on the wire [bytes].
    pub fn size(self) -> usize {
        1 << (self.code() & 0b11)
    }
}

/// Param type-byte flag: the parameter has an extended type (persistent storage).
pub const PARAM_FLAG_EXTENDED: u8 = 0x10;
/// Param type-byte flag: a core parameter.
pub const PARAM_FLAG_CORE: u8 = 0x20;
/// Param type-byte flag: read-only.
pub const PARAM_FLAG_READ_ONLY: u8 = 0x40;
/// Log type-byte flag: a core variable.
pub const LOG_FLAG_CORE: u8 = 0x20;
/// Log type-byte flag: the value is computed by a function.
pub const LOG_FLAG_BY_FUNCTION: u8 = 0x40;
/// Log type-byte flag: a group marker (legacy TOC).
pub const LOG_FLAG_GROUP: u8 = 0x80;

macro_rules! typed_value {
    ($(#[$meta:meta])* $name:ident, $ty:ident, { $($variant:ident($inner:ty) = $code:ident),* $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        pub enum $name {
            $(
                #[doc = concat!("A `", stringify!($inner), "` value.")]
                $variant($inner),
            )*
            /// A half float, as its raw IEEE 754 binary16 bits (see [`f16_bits_to_f32`]).
            Fp16(u16),
        }

        impl $name {
            /// The value's type.
            pub fn value_type(&self) -> $ty {
                match self {
                    $(Self::$variant(_) => $ty::$code,)*
                    Self::Fp16(_) => $ty::Fp16,
                }
            }

            /// Reads a value of type `ty` from exactly `ty.size()` little-endian bytes.
            pub fn decode(ty: $ty, bytes: &[u8]) -> Result<Self, DecodeError> {
                if bytes.len() != ty.size() {
                    return Err(DecodeError::WrongLength { expected: ty.size(), got: bytes.len() });
                }
                let mut r = crate::wire::Reader::new(bytes);
                Ok(match ty {
                    $($ty::$code => Self::$variant(<$inner>::from_le_bytes(r.array()?)),)*
                    $ty::Fp16 => Self::Fp16(u16::from_le_bytes(r.array()?)),
                })
            }

            /// Writes the little-endian bytes into `out`; returns how many (0 if `out` is too
            /// short).
            pub fn encode_into(&self, out: &mut [u8]) -> usize {
                let bytes = self.to_bytes();
                match out.get_mut(..bytes.len()) {
                    Some(dst) => {
                        dst.copy_from_slice(&bytes);
                        bytes.len()
                    }
                    None => 0,
                }
            }

            /// The little-endian bytes.
            pub fn to_bytes(&self) -> BoundedVec<u8, 8> {
                let r = match self {
                    $(Self::$variant(v) => BoundedVec::from_slice(&v.to_le_bytes()),)*
                    Self::Fp16(v) => BoundedVec::from_slice(&v.to_le_bytes()),
                };
                r.unwrap_or_default()
            }

            /// The value as an `f64` (rounded for 64-bit integers).
            pub fn to_f64(&self) -> f64 {
                match *self {
                    $(Self::$variant(v) => v as f64,)*
                    Self::Fp16(v) => f64::from(f16_bits_to_f32(v)),
                }
            }
        }
    };
}

typed_value!(
    /// A typed log value, as sent in a log data packet.
    LogValue, LogType, {
        U8(u8) = U8, U16(u16) = U16, U32(u32) = U32, I8(i8) = I8, I16(i16) = I16,
        I32(i32) = I32, F32(f32) = F32,
    }
);

typed_value!(
    /// A typed param value, as read, written or set by name.
    ParamValue, ParamType, {
        U8(u8) = U8, U16(u16) = U16, U32(u32) = U32, U64(u64) = U64, I8(i8) = I8,
        I16(i16) = I16, I32(i32) = I32, I64(i64) = I64, F32(f32) = F32, F64(f64) = F64,
    }
);

impl LogValue {
    /// Reads the values of a log block laid out as `types` from a data packet's value bytes
    /// into `out`; returns how many were read. Fails if the bytes do not match the layout
    /// exactly or `out` is too short.
    pub fn decode_block(
        types: &[LogType],
        bytes: &[u8],
        out: &mut [LogValue],
    ) -> Result<usize, DecodeError> {
        let expected: usize = types.iter().map(|t| t.size()).sum();
        if expected != bytes.len() {
            return Err(DecodeError::WrongLength {
                expected,
                got: bytes.len(),
            });
        }
        let mut rest = bytes;
        for (i, &ty) in types.iter().enumerate() {
            let (head, tail) = rest
                .split_at_checked(ty.size())
                .ok_or(DecodeError::Truncated)?;
            let slot = out.get_mut(i).ok_or(DecodeError::Truncated)?;
            *slot = Self::decode(ty, head)?;
            rest = tail;
        }
        Ok(types.len())
    }
}

/// Converts IEEE 754 binary16 bits to an `f32` (exact).
pub fn f16_bits_to_f32(h: u16) -> f32 {
    let sign = u32::from(h >> 15) << 31;
    let exp = u32::from((h >> 10) & 0x1F);
    let man = u32::from(h & 0x3FF);
    let bits = match (exp, man) {
        (0, 0) => sign,
        (0, _) => {
            // Subnormal: value = man · 2⁻²⁴.
            let v = man as f32 * (1.0 / 16_777_216.0);
            return if sign != 0 { -v } else { v };
        }
        (0x1F, 0) => sign | 0x7F80_0000,
        (0x1F, _) => sign | 0x7FC0_0000 | (man << 13),
        _ => sign | ((exp + 112) << 23) | (man << 13),
    };
    f32::from_bits(bits)
}

/// Converts an `f32` to IEEE 754 binary16 bits, rounding to nearest even; out-of-range values
/// become ±infinity, NaN stays NaN.
pub fn f32_to_f16_bits(v: f32) -> u16 {
    let bits = v.to_bits();
    let sign = ((bits >> 16) & 0x8000) as u16;
    let exp = ((bits >> 23) & 0xFF) as i32;
    let man = bits & 0x007F_FFFF;
    if exp == 0xFF {
        return sign | 0x7C00 | if man != 0 { 0x200 } else { 0 };
    }
    let e = exp - 127 + 15;
    if e >= 0x1F {
        return sign | 0x7C00;
    }
    if e <= 0 {
        if e < -10 {
            return sign;
        }
        // Subnormal half: shift the mantissa (with its hidden bit) right, round to even.
        let m = man | 0x0080_0000;
        let shift = (14 - e) as u32;
        let half = m >> shift;
        let rem = m & ((1 << shift) - 1);
        let halfway = 1 << (shift - 1);
        let round = u32::from(rem > halfway || (rem == halfway && (half & 1) == 1));
        return sign | (half + round) as u16;
    }
    let half = ((e as u32) << 10) | (man >> 13);
    let rem = man & 0x1FFF;
    let round = u32::from(rem > 0x1000 || (rem == 0x1000 && (half & 1) == 1));
    // A carry out of the mantissa correctly bumps the exponent (up to infinity).
    sign | (half + round) as u16
}

/// A variable's full name as it travels in TOC replies and SET_BY_NAME: `group\0name\0`.
/// Group and name hold no NUL; together with their two NULs they take at most 28 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TocName {
    /// `group\0name\0`.
    bytes: BoundedVec<u8, 28>,
    /// Length of the group (index of the first NUL).
    group_len: u8,
}

impl TocName {
    /// A name from its group and variable name; fails if either holds a NUL or they are too
    /// long together.
    pub fn new(group: &str, name: &str) -> Result<Self, CapacityError> {
        Self::from_parts(group.as_bytes(), name.as_bytes())
    }

    /// As [`TocName::new`], from bytes.
    pub fn from_parts(group: &[u8], name: &[u8]) -> Result<Self, CapacityError> {
        if group.contains(&0) || name.contains(&0) {
            return Err(CapacityError);
        }
        let mut bytes = BoundedVec::new();
        for &b in group.iter().chain(&[0]).chain(name).chain(&[0]) {
            bytes.push(b)?;
        }
        Ok(Self {
            bytes,
            group_len: group.len() as u8,
        })
    }

    /// The group.
    pub fn group(&self) -> &[u8] {
        self.bytes.get(..usize::from(self.group_len)).unwrap_or(&[])
    }

    /// The variable name within the group.
    pub fn name(&self) -> &[u8] {
        let start = usize::from(self.group_len) + 1;
        self.bytes
            .get(start..self.bytes.len().saturating_sub(1))
            .unwrap_or(&[])
    }

    /// `group\0name\0`, as on the wire.
    pub fn wire_bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// Reads `group\0name\0` from a reader.
    pub(crate) fn read(r: &mut crate::wire::Reader<'_>) -> Result<Self, DecodeError> {
        let group = r.cstr()?;
        let name = r.cstr()?;
        Self::from_parts(group, name).map_err(|_| DecodeError::InvalidValue { field: "name" })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_floats_convert_both_ways() {
        for (bits, v) in [
            (0x3C00u16, 1.0f32),
            (0xC000, -2.0),
            (0x7BFF, 65504.0),
            (0x0001, 5.960_464_5e-8),
            (0x0000, 0.0),
        ] {
            assert_eq!(f16_bits_to_f32(bits), v);
            assert_eq!(f32_to_f16_bits(v), bits);
        }
        assert_eq!(f32_to_f16_bits(1.0e6), 0x7C00);
        assert!(f16_bits_to_f32(f32_to_f16_bits(f32::NAN)).is_nan());
        for bits in 0..=u16::MAX {
            let v = f16_bits_to_f32(bits);
            if !v.is_nan() {
                assert_eq!(f32_to_f16_bits(v), bits, "{bits:#06x}");
            }
        }
    }

    #[test]
    fn param_and_log_type_codes_differ() {
        assert_eq!(LogType::F32.code(), 7);
        assert_eq!(ParamType::F32.code(), 6);
        assert_eq!(ParamType::U64.size(), 8);
        assert_eq!(ParamType::Fp16.size(), 2);
        assert_eq!(ParamType::U8.size(), 1);
    }

    #[test]
    fn toc_name_splits_group_and_name() {
        let n = TocName::new("stabilizer", "estimator").unwrap();
        assert_eq!(n.group(), b"stabilizer");
        assert_eq!(n.name(), b"estimator");
        assert_eq!(n.wire_bytes(), b"stabilizer\0estimator\0");
        assert!(TocName::new("a\0", "b").is_err());
        assert!(TocName::new("a-very-long-group-name", "and-a-long-name").is_err());
    }

    #[test]
    fn log_block_values_decode_in_order() {
        let mut out = [LogValue::U8(0); 2];
        let n = LogValue::decode_block(
            &[LogType::F32, LogType::U16],
            &[0, 0, 0x80, 0x3F, 0x10, 0x27],
            &mut out,
        )
        .unwrap();
        assert_eq!(n, 2);
        assert_eq!(out, [LogValue::F32(1.0), LogValue::U16(10_000)]);
        assert!(LogValue::decode_block(&[LogType::F32], &[0, 0], &mut out).is_err());
    }
}
