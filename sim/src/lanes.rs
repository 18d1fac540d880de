//! Four `f32` lanes, one per rotor M1..M4, for the per-rotor models (motor lag, vibration): each
//! operation is the scalar one lane by lane, so the result is the same bit for bit, but it is
//! written so that the compiler emits one 4-wide vector operation instead of four scalar ones
//! (and [`blend`] instead of a branch per rotor).

/// Four lanes, one per rotor M1..M4: each operation is the scalar one lane by lane (the same
/// result bit for bit), written so that it compiles to one 4-wide vector operation.
#[derive(Clone, Copy, Debug)]
pub(crate) struct R4(pub [f32; 4]);

impl R4 {
    /// All four lanes `x`.
    #[inline(always)]
    pub fn splat(x: f32) -> Self {
        Self([x; 4])
    }
}

impl core::ops::Add for R4 {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self(core::array::from_fn(|i| self.0[i] + o.0[i]))
    }
}

impl core::ops::Sub for R4 {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self(core::array::from_fn(|i| self.0[i] - o.0[i]))
    }
}

impl core::ops::Mul for R4 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Self(core::array::from_fn(|i| self.0[i] * o.0[i]))
    }
}

impl core::ops::Mul<f32> for R4 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, k: f32) -> Self {
        Self(self.0.map(|x| x * k))
    }
}

/// A lane mask: all ones where a condition holds, zero elsewhere (what a vector compare gives).
#[derive(Clone, Copy, Debug)]
pub(crate) struct M4(pub [u32; 4]);

impl M4 {
    /// The mask of `cond(i)` for each lane `i`.
    #[inline(always)]
    pub fn from_fn(cond: impl Fn(usize) -> bool) -> Self {
        Self(core::array::from_fn(|i| if cond(i) { u32::MAX } else { 0 }))
    }
}

impl core::ops::BitAnd for M4 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        Self(core::array::from_fn(|i| self.0[i] & o.0[i]))
    }
}

/// Lane by lane `if take[i] { new[i] } else { old[i] }`, as a blend by bit masks: both sides are
/// computed, so the compiler cannot turn it into a branch per lane.
#[inline(always)]
pub(crate) fn blend(take: M4, new: R4, old: R4) -> R4 {
    R4(core::array::from_fn(|i| {
        let m = take.0[i];
        f32::from_bits((new.0[i].to_bits() & m) | (old.0[i].to_bits() & !m))
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_compute_the_scalar_operations_bit_for_bit() {
        let a = R4([1.5, -0.0, f32::NAN, 3.0e-39]);
        let b = R4([0.1, 0.0, 2.0, -7.25]);
        let k = 0.3f32;
        for i in 0..4 {
            let (x, y) = (a.0[i], b.0[i]);
            assert_eq!((a + b).0[i].to_bits(), (x + y).to_bits());
            assert_eq!((a - b).0[i].to_bits(), (x - y).to_bits());
            assert_eq!((a * b).0[i].to_bits(), (x * y).to_bits());
            assert_eq!((a * k).0[i].to_bits(), (x * k).to_bits());
        }
    }

    #[test]
    fn blend_takes_new_where_the_mask_holds() {
        let new = R4([1.0, 2.0, -0.0, f32::NAN]);
        let old = R4([10.0, 20.0, 0.0, 40.0]);
        let take = M4::from_fn(|i| i % 2 == 0);
        let got = blend(take, new, old).0.map(f32::to_bits);
        assert_eq!(got, [1.0f32, 20.0, -0.0, 40.0].map(f32::to_bits));
        let both = M4::from_fn(|i| i < 3) & M4::from_fn(|i| i > 0);
        let got = blend(both, new, old).0.map(f32::to_bits);
        assert_eq!(got, [10.0f32, 2.0, -0.0, 40.0].map(f32::to_bits));
    }
}
