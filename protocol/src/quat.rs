//! Quaternion compression into 32 bits, as the stock firmware's `quatcompress.h` does it
//! (the stock firmware's `quatcompress` layout, cross-checked against cflib). Used by the full-state setpoint and the packed external pose.
//!
//! Quaternion order here is the firmware's `[x, y, z, w]`. Bits 31..30 hold the index of the
//! component with the largest magnitude; the other three follow in increasing index order,
//! 10 bits each: a sign bit (the component's sign XOR the largest one's, so that the largest is
//! positive after decoding: `q ≡ −q`) and a 9-bit magnitude `⌊511·|q_i|/(1/√2) + 0.5⌋`,
//! computed in `f32` like the firmware.

/// `1/√2` as an `f32`: the largest magnitude the second-largest component of a unit
/// quaternion can have.
const SMALL_MAX: f32 = core::f32::consts::FRAC_1_SQRT_2;
/// 9 bits of magnitude.
const MASK: u32 = (1 << 9) - 1;

/// Compresses a unit quaternion `[x, y, z, w]`.
///
/// Bit for bit what the firmware's `quatcompress` gives for a normalised input. For input that
/// is not normalised the firmware's magnitudes overflow into the neighbouring field; here they
/// saturate at 511 instead. NaN components compress as 0.
pub fn compress_quat(q: [f32; 4]) -> u32 {
    let mut largest = 0;
    for i in 1..4 {
        if libm::fabsf(q[i]) > libm::fabsf(q[largest]) {
            largest = i;
        }
    }
    let negate = q[largest] < 0.0;
    let mut comp = largest as u32;
    for (i, &qi) in q.iter().enumerate() {
        if i != largest {
            let negbit = u32::from((qi < 0.0) ^ negate);
            // `as` saturates (and maps NaN to 0), like the C conversion for in-range values.
            let mag = ((MASK as f32) * (libm::fabsf(qi) / SMALL_MAX) + 0.5) as u32;
            comp = (comp << 10) | (negbit << 9) | mag.min(MASK);
        }
    }
    comp
}

/// Decompresses to `[x, y, z, w]`; the largest component comes back non-negative.
///
/// As the firmware's `quatdecompress`, except that a code whose three small components square
/// to more than 1 (no unit quaternion compresses to it) gives 0 for the largest component
/// where the firmware would compute `sqrtf` of a negative number (NaN).
pub fn decompress_quat(comp: u32) -> [f32; 4] {
    let largest = (comp >> 30) as usize;
    let mut q = [0.0f32; 4];
    let mut bits = comp;
    let mut sum_squares = 0.0f32;
    for i in (0..4).rev() {
        if i != largest {
            let mag = bits & MASK;
            let negbit = (bits >> 9) & 1;
            bits >>= 10;
            let mut v = SMALL_MAX * (mag as f32) / (MASK as f32);
            if negbit == 1 {
                v = -v;
            }
            q[i] = v;
            sum_squares += v * v;
        }
    }
    q[largest] = libm::sqrtf((1.0 - sum_squares).max(0.0));
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_compresses_to_index_of_w_only() {
        assert_eq!(compress_quat([0.0, 0.0, 0.0, 1.0]), 3 << 30);
        assert_eq!(decompress_quat(3 << 30), [0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn negated_quaternion_compresses_the_same() {
        let q = [0.1, -0.2, 0.3, 0.927_361_85];
        let neg = q.map(|v| -v);
        assert_eq!(compress_quat(q), compress_quat(neg));
    }

    #[test]
    fn yaw_45_degrees_known_code() {
        // [0, 0, sin(22.5°), cos(22.5°)]: largest w (3), z magnitude round(511·0.38268/0.70711) = 277.
        let c = compress_quat([0.0, 0.0, 0.382_683_43, 0.923_879_5]);
        assert_eq!(c, (3 << 30) | 277);
    }

    #[test]
    fn ties_pick_the_first_largest_component() {
        let h = core::f32::consts::FRAC_1_SQRT_2;
        assert_eq!(compress_quat([h, 0.0, 0.0, h]) >> 30, 0);
    }

    #[test]
    fn invalid_codes_do_not_produce_nan() {
        let q = decompress_quat(u32::MAX);
        assert!(q.iter().all(|v| v.is_finite()));
    }
}
