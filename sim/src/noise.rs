//! Gaussian noise: a 128-layer ziggurat (Marsaglia & Tsang 2000) for `f32`, two normals from
//! each 64-bit draw (7 bits of layer, 25 signed bits of abscissa each: as fine as an `f32`).
//!
//! About twice as fast per normal as `rand_distr::StandardNormal` for `f32` (which draws an
//! `f64`), and the noise of every sensor sample goes through it. The slow paths use `libm`, so a
//! seed gives the same numbers on every platform.

use rand_core::RngCore;
use swarmdeck_firmware::math::Vec3;

const LAYERS: usize = 128;
/// Right edge of the base layer (Marsaglia & Tsang's `r` for 128 layers).
const R: f64 = 3.442_619_855_899;
/// Area of each layer.
const V: f64 = 9.912_563_035_262_17e-3;
/// Scale of the 25-bit signed abscissa.
const M: f64 = 16_777_216.0; // 2^24

/// Ziggurat tables.
#[derive(Clone, Debug)]
pub(crate) struct Ziggurat {
    k: [i32; LAYERS],
    w: [f32; LAYERS],
    f: [f32; LAYERS],
}

impl Default for Ziggurat {
    fn default() -> Self {
        Self::new()
    }
}

impl Ziggurat {
    pub fn new() -> Self {
        let mut k = [0i32; LAYERS];
        let mut w = [0f32; LAYERS];
        let mut f = [0f32; LAYERS];
        let mut dn = R;
        let mut tn = dn;
        let q = V / libm::exp(-0.5 * dn * dn);
        k[0] = ((dn / q) * M) as i32;
        k[1] = 0;
        w[0] = (q / M) as f32;
        w[LAYERS - 1] = (dn / M) as f32;
        f[0] = 1.0;
        f[LAYERS - 1] = libm::exp(-0.5 * dn * dn) as f32;
        for i in (1..LAYERS - 1).rev() {
            dn = libm::sqrt(-2.0 * libm::log(V / dn + libm::exp(-0.5 * dn * dn)));
            k[i + 1] = ((dn / tn) * M) as i32;
            tn = dn;
            f[i] = libm::exp(-0.5 * dn * dn) as f32;
            w[i] = (dn / M) as f32;
        }
        Self { k, w, f }
    }

    /// Two independent standard normals.
    #[inline]
    pub fn pair<R: RngCore>(&self, rng: &mut R) -> (f32, f32) {
        let u = rng.next_u64();
        (self.one(rng, u as u32), self.one(rng, (u >> 32) as u32))
    }

    #[inline]
    fn one<R: RngCore>(&self, rng: &mut R, bits: u32) -> f32 {
        let i = (bits & 127) as usize;
        let h = (bits as i32) >> 7;
        if h.unsigned_abs() < self.k[i] as u32 {
            return h as f32 * self.w[i];
        }
        self.slow(rng, h, i)
    }

    #[cold]
    fn slow<R: RngCore>(&self, rng: &mut R, mut h: i32, mut i: usize) -> f32 {
        loop {
            let x = h as f32 * self.w[i];
            if i == 0 {
                // The tail beyond R (Marsaglia's method).
                loop {
                    let x = -libm::log(uniform_open(rng)) / R;
                    let y = -libm::log(uniform_open(rng));
                    if y + y >= x * x {
                        let v = (R + x) as f32;
                        return if h > 0 { v } else { -v };
                    }
                }
            }
            let u = uniform_open(rng) as f32;
            if self.f[i] + u * (self.f[i - 1] - self.f[i]) < libm::expf(-0.5 * x * x) {
                return x;
            }
            let bits = rng.next_u32();
            i = (bits & 127) as usize;
            h = (bits as i32) >> 7;
            if h.unsigned_abs() < self.k[i] as u32 {
                return h as f32 * self.w[i];
            }
        }
    }
}

/// Two noise vectors, σ `s1` and `s2` (no draw when both are 0).
#[inline(always)]
pub(crate) fn normals6<R: RngCore>(rng: &mut R, zig: &Ziggurat, s1: f32, s2: f32) -> (Vec3, Vec3) {
    if s1 > 0.0 || s2 > 0.0 {
        let (a, b) = zig.pair(rng);
        let (c, d) = zig.pair(rng);
        let (e, f) = zig.pair(rng);
        (Vec3::new(a, b, c) * s1, Vec3::new(d, e, f) * s2)
    } else {
        (Vec3::ZERO, Vec3::ZERO)
    }
}

/// Uniform in (0, 1).
#[inline]
fn uniform_open<R: RngCore>(rng: &mut R) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) * (1.0 / 9_007_199_254_740_992.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::SeedableRng;

    #[test]
    fn moments_and_tails_are_standard_normal() {
        let z = Ziggurat::new();
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(42);
        let n = 1_000_000;
        let (mut s1, mut s2, mut s4, mut beyond2, mut beyond3) =
            (0.0f64, 0.0f64, 0.0f64, 0u32, 0u32);
        for _ in 0..n / 2 {
            let (a, b) = z.pair(&mut rng);
            for x in [f64::from(a), f64::from(b)] {
                s1 += x;
                s2 += x * x;
                s4 += x * x * x * x;
                beyond2 += u32::from(x.abs() > 2.0);
                beyond3 += u32::from(x.abs() > 3.0);
            }
        }
        let n = f64::from(n);
        assert!((s1 / n).abs() < 0.005, "mean {}", s1 / n);
        assert!((s2 / n - 1.0).abs() < 0.005, "var {}", s2 / n);
        assert!((s4 / n - 3.0).abs() < 0.05, "4th moment {}", s4 / n);
        // P(|x| > 2) = 0.04550, P(|x| > 3) = 0.00270.
        assert!((f64::from(beyond2) / n - 0.0455).abs() < 0.001);
        assert!((f64::from(beyond3) / n - 0.0027).abs() < 0.0002);
    }
}
