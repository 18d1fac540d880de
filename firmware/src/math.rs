//! Small `f32` vector and quaternion maths for the flight code (no_std, no alloc).
//!
//! Quaternions are `[w, x, y, z]` with the Hamilton product. A quaternion named
//! `a_from_b` rotates vectors given in frame `b` into frame `a`
//! (`world_from_body.rotate(v_in_body) == v_in_world`).

use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A 3-vector of `f32`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]

pub struct Vec3 {
    /// x component.
    pub x: f32,
    /// y component.
    pub y: f32,
    /// z component.
    pub z: f32,
}

impl Vec3 {
    /// The zero vector.
    pub const ZERO: Self = Self::new(0.0, 0.0, 0.0);
    /// Unit x.
    pub const X: Self = Self::new(1.0, 0.0, 0.0);
    /// Unit y.
    pub const Y: Self = Self::new(0.0, 1.0, 0.0);
    /// Unit z (up).
    pub const Z: Self = Self::new(0.0, 0.0, 1.0);

    /// Builds a vector from its components.
    #[inline]
    pub const fn new(x: f32, y: f32, z: f32) -> Self {
        Self { x, y, z }
    }
    /// All three components set to `v`.
    #[inline]
    pub const fn splat(v: f32) -> Self {
        Self::new(v, v, v)
    }
    /// From an array `[x, y, z]`.
    #[inline]
    pub const fn from_array(a: [f32; 3]) -> Self {
        Self::new(a[0], a[1], a[2])
    }
    /// As an array `[x, y, z]`.
    #[inline]
    pub const fn to_array(self) -> [f32; 3] {
        [self.x, self.y, self.z]
    }
    /// Dot product.
    #[inline]
    pub fn dot(self, o: Self) -> f32 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Cross product `self × o`.
    #[inline]
    pub fn cross(self, o: Self) -> Self {
        Self::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    /// Squared Euclidean norm.
    #[inline]
    pub fn norm_squared(self) -> f32 {
        self.dot(self)
    }
    /// Euclidean norm.
    #[inline]
    pub fn norm(self) -> f32 {
        libm::sqrtf(self.norm_squared())
    }
    /// Component-wise product.
    #[inline]
    pub fn mul_elem(self, o: Self) -> Self {
        Self::new(self.x * o.x, self.y * o.y, self.z * o.z)
    }
    /// Unit vector in the same direction, or `None` when the norm is zero or not finite.
    #[inline]
    pub fn try_normalize(self) -> Option<Self> {
        let n = self.norm();
        if n > 1e-12 && n.is_finite() {
            Some(self / n)
        } else {
            None
        }
    }
    /// `true` when every component is finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        // `&`, not `&&`: three tests without branches (the same answer).
        self.x.is_finite() & self.y.is_finite() & self.z.is_finite()
    }
    /// Component-wise clamp to `[-limit, limit]` (NaN components stay NaN).
    #[inline]
    pub fn clamp_abs(self, limit: Self) -> Self {
        // Plain comparisons (one `minss`/`maxss` each) rather than `clamp` (a range assertion)
        // or `min`/`max` (IEEE NaN handling): a NaN component stays NaN, for the caller's
        // finiteness check to catch.
        #[inline]
        fn one(v: f32, l: f32) -> f32 {
            let v = if v > l { l } else { v };
            if v < -l { -l } else { v }
        }
        Self::new(
            one(self.x, limit.x),
            one(self.y, limit.y),
            one(self.z, limit.z),
        )
    }
    /// Scales the vector down so that its norm is at most `max_norm`.
    #[inline]
    pub fn clamp_norm(self, max_norm: f32) -> Self {
        let n = self.norm();
        if n > max_norm && n > 0.0 {
            self * (max_norm / n)
        } else {
            self
        }
    }
    /// Replaces non-finite components with zero.
    #[inline]
    pub fn finite_or_zero(self) -> Self {
        let f = |v: f32| if v.is_finite() { v } else { 0.0 };
        Self::new(f(self.x), f(self.y), f(self.z))
    }
}

impl Add for Vec3 {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl AddAssign for Vec3 {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl Sub for Vec3 {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl SubAssign for Vec3 {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl Mul<f32> for Vec3 {
    type Output = Self;
    #[inline]
    fn mul(self, s: f32) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }
}
impl Mul<Vec3> for f32 {
    type Output = Vec3;
    #[inline]
    fn mul(self, v: Vec3) -> Vec3 {
        v * self
    }
}
impl MulAssign<f32> for Vec3 {
    #[inline]
    fn mul_assign(&mut self, s: f32) {
        *self = *self * s;
    }
}
impl Div<f32> for Vec3 {
    type Output = Self;
    #[inline]
    fn div(self, s: f32) -> Self {
        Self::new(self.x / s, self.y / s, self.z / s)
    }
}
impl Neg for Vec3 {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y, -self.z)
    }
}

/// A quaternion `[w, x, y, z]`; unit quaternions represent rotations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quat {
    /// Scalar part.
    pub w: f32,
    /// Vector part, x.
    pub x: f32,
    /// Vector part, y.
    pub y: f32,
    /// Vector part, z.
    pub z: f32,
}

impl Default for Quat {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Quat {
    /// The identity rotation.
    pub const IDENTITY: Self = Self::new(1.0, 0.0, 0.0, 0.0);

    /// Builds a quaternion from `[w, x, y, z]` components (not normalised).
    #[inline]
    pub const fn new(w: f32, x: f32, y: f32, z: f32) -> Self {
        Self { w, x, y, z }
    }
    /// From `[w, x, y, z]`.
    #[inline]
    pub const fn from_array(a: [f32; 4]) -> Self {
        Self::new(a[0], a[1], a[2], a[3])
    }
    /// As `[w, x, y, z]`.
    #[inline]
    pub const fn to_array(self) -> [f32; 4] {
        [self.w, self.x, self.y, self.z]
    }
    /// The vector part `[x, y, z]`.
    #[inline]
    pub const fn vector(self) -> Vec3 {
        Vec3::new(self.x, self.y, self.z)
    }
    /// Rotation of `angle_rad` [rad] about the unit `axis`.
    #[inline]
    pub fn from_axis_angle(axis: Vec3, angle_rad: f32) -> Self {
        let (s, c) = libm::sincosf(0.5 * angle_rad);
        Self::new(c, axis.x * s, axis.y * s, axis.z * s)
    }
    /// Rotation about z by `yaw_rad` [rad].
    #[inline]
    pub fn from_yaw(yaw_rad: f32) -> Self {
        Self::from_axis_angle(Vec3::Z, yaw_rad)
    }
    /// From intrinsic Z-Y-X Euler angles (yaw, then pitch, then roll) [rad].
    pub fn from_euler_zyx(roll_rad: f32, pitch_rad: f32, yaw_rad: f32) -> Self {
        let (sr, cr) = libm::sincosf(0.5 * roll_rad);
        let (sp, cp) = libm::sincosf(0.5 * pitch_rad);
        let (sy, cy) = libm::sincosf(0.5 * yaw_rad);
        Self::new(
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        )
    }
    /// Z-Y-X Euler angles `(roll, pitch, yaw)` [rad] of a unit quaternion.
    pub fn to_euler_zyx(self) -> (f32, f32, f32) {
        let Self { w, x, y, z } = self;
        let roll = libm::atan2f(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
        let sin_pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0);
        let pitch = libm::asinf(sin_pitch);
        let yaw = libm::atan2f(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
        (roll, pitch, yaw)
    }
    /// Conjugate (the inverse of a unit quaternion).
    #[inline]
    pub fn conjugate(self) -> Self {
        Self::new(self.w, -self.x, -self.y, -self.z)
    }
    /// Squared norm.
    #[inline]
    pub fn norm_squared(self) -> f32 {
        self.w * self.w + self.x * self.x + self.y * self.y + self.z * self.z
    }
    /// Unit quaternion in the same direction, or `None` for a zero or non-finite input.
    #[inline]
    pub fn try_normalize(self) -> Option<Self> {
        let n2 = self.norm_squared();
        if n2 > 1e-20 && n2.is_finite() {
            let inv = 1.0 / libm::sqrtf(n2);
            Some(Self::new(
                self.w * inv,
                self.x * inv,
                self.y * inv,
                self.z * inv,
            ))
        } else {
            None
        }
    }
    /// Normalised, falling back to the identity when that is impossible.
    #[inline]
    pub fn normalize_or_identity(self) -> Self {
        self.try_normalize().unwrap_or(Self::IDENTITY)
    }
    /// `true` when every component is finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        // `&`, not `&&`: four tests without branches (the same answer).
        self.w.is_finite() & self.x.is_finite() & self.y.is_finite() & self.z.is_finite()
    }
    /// The same rotation with a non-negative scalar part (`q ≡ −q`).
    #[inline]
    pub fn canonical(self) -> Self {
        if self.w < 0.0 { -self } else { self }
    }
    /// Rotates a vector: `q ⊗ [0, v] ⊗ q*` (for a unit quaternion).
    #[inline]
    pub fn rotate(self, v: Vec3) -> Vec3 {
        // t = 2 q_v × v; v' = v + w t + q_v × t
        let qv = self.vector();
        let t = 2.0 * qv.cross(v);
        v + self.w * t + qv.cross(t)
    }
    /// Rotates a vector by the inverse rotation.
    #[inline]
    pub fn inverse_rotate(self, v: Vec3) -> Vec3 {
        self.conjugate().rotate(v)
    }
    /// The body z axis expressed in the outer frame: `rotate(e3)`.
    #[inline]
    pub fn z_axis(self) -> Vec3 {
        let Self { w, x, y, z } = self;
        Vec3::new(
            2.0 * (x * z + w * y),
            2.0 * (y * z - w * x),
            1.0 - 2.0 * (x * x + y * y),
        )
    }
    /// Quaternion derivative `½ q ⊗ [0, ω]` for a body rate `omega_rad_s` [rad/s].
    #[inline]
    pub fn derivative(self, omega_rad_s: Vec3) -> Self {
        let p = self * Self::new(0.0, omega_rad_s.x, omega_rad_s.y, omega_rad_s.z);
        Self::new(0.5 * p.w, 0.5 * p.x, 0.5 * p.y, 0.5 * p.z)
    }
    /// Integrates a constant body rate over `dt_s` exactly (`q ⊗ exp(ω dt / 2)`), then renormalises.
    #[inline]
    pub fn integrate_body_rate(self, omega_rad_s: Vec3, dt_s: f32) -> Self {
        let half = omega_rad_s * (0.5 * dt_s);
        let a2 = half.norm_squared();
        if a2 < 1e-4 {
            // |ω dt| < 0.02 rad (10 rad/s at 500 Hz): `normalize([1, ω dt/2])` is the exact
            // rotation to within a relative angle error of (ω dt)²/12 < 4e-5; the Newton
            // renormalisation below does the normalising.
            let dq = Self::new(1.0, half.x, half.y, half.z);
            return (self * dq).renormalize();
        }
        // Taylor series of cos(a) and sin(a)/a; exact to f32 for |a| < 0.1 rad per step.
        let (c, s) = if a2 < 1e-2 {
            (
                1.0 - a2 * (0.5 - a2 / 24.0),
                1.0 - a2 * (1.0 / 6.0 - a2 / 120.0),
            )
        } else {
            let a = libm::sqrtf(a2);
            let (sa, ca) = libm::sincosf(a);
            (ca, sa / a)
        };
        let dq = Self::new(c, half.x * s, half.y * s, half.z * s);
        (self * dq).renormalize()
    }

    /// Normalises a quaternion that is already close to unit length with one Newton step
    /// (`q (3 − |q|²) / 2`, no square root or division); falls back to a full normalisation,
    /// or the identity, when it is not close.
    #[inline]
    pub fn renormalize(self) -> Self {
        let n2 = self.norm_squared();
        if (n2 - 1.0).abs() < 1e-3 {
            self * (1.5 - 0.5 * n2)
        } else {
            self.normalize_or_identity()
        }
    }
    /// Rotation angle [rad] in `[0, π]` between `self` and `other`.
    pub fn angle_to(self, other: Self) -> f32 {
        let d = (self.conjugate() * other).canonical();
        2.0 * libm::atan2f(d.vector().norm(), d.w)
    }
}

impl Mul for Quat {
    type Output = Self;
    /// Hamilton product.
    #[inline]
    fn mul(self, o: Self) -> Self {
        Self::new(
            self.w * o.w - self.x * o.x - self.y * o.y - self.z * o.z,
            self.w * o.x + self.x * o.w + self.y * o.z - self.z * o.y,
            self.w * o.y - self.x * o.z + self.y * o.w + self.z * o.x,
            self.w * o.z + self.x * o.y - self.y * o.x + self.z * o.w,
        )
    }
}
impl Add for Quat {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self::new(self.w + o.w, self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl Mul<f32> for Quat {
    type Output = Self;
    #[inline]
    fn mul(self, s: f32) -> Self {
        Self::new(self.w * s, self.x * s, self.y * s, self.z * s)
    }
}
impl Neg for Quat {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::new(-self.w, -self.x, -self.y, -self.z)
    }
}

/// Wraps an angle [rad] into `(-π, π]`.
#[inline]
pub fn wrap_pi(angle_rad: f32) -> f32 {
    let pi = core::f32::consts::PI;
    let two_pi = 2.0 * pi;
    // Fast path for the usual case of an angle within one turn of the range.
    if angle_rad > -pi && angle_rad <= pi {
        return angle_rad;
    }
    if angle_rad > pi && angle_rad <= 3.0 * pi {
        return angle_rad - two_pi;
    }
    if angle_rad > -3.0 * pi && angle_rad <= -pi {
        return angle_rad + two_pi;
    }
    let mut a = libm::remainderf(angle_rad, two_pi);
    if a <= -core::f32::consts::PI {
        a += two_pi;
    }
    a
}

/// `v` if finite, else `fallback`.
#[inline]
pub fn finite_or(v: f32, fallback: f32) -> f32 {
    if v.is_finite() { v } else { fallback }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A strategy for unit quaternions, uniform enough for property tests.
    pub(crate) fn unit_quaternion() -> impl Strategy<Value = Quat> {
        (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)
            .prop_filter_map("non-degenerate", |(w, x, y, z)| {
                Quat::new(w, x, y, z).try_normalize()
            })
    }

    fn vec3() -> impl Strategy<Value = Vec3> {
        (-10.0f32..10.0, -10.0f32..10.0, -10.0f32..10.0).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    #[test]
    fn euler_round_trip() {
        let q = Quat::from_euler_zyx(0.3, -0.2, 1.1);
        let (r, p, y) = q.to_euler_zyx();
        assert!((r - 0.3).abs() < 1e-5 && (p + 0.2).abs() < 1e-5 && (y - 1.1).abs() < 1e-5);
    }

    #[test]
    fn wrap_pi_lands_in_range() {
        for a in [
            0.0f32,
            3.0,
            3.2,
            -3.2,
            7.0,
            -7.0,
            100.0,
            -100.0,
            core::f32::consts::PI,
            -core::f32::consts::PI,
        ] {
            let w = wrap_pi(a);
            assert!(
                w > -core::f32::consts::PI - 1e-6 && w <= core::f32::consts::PI + 1e-6,
                "{a} → {w}"
            );
            assert!(
                (libm::sinf(w) - libm::sinf(a)).abs() < 1e-4
                    && (libm::cosf(w) - libm::cosf(a)).abs() < 1e-4
            );
        }
        assert!(wrap_pi(f32::NAN).is_nan());
    }

    #[test]
    fn yaw_rotates_x_onto_y() {
        let v = Quat::from_yaw(core::f32::consts::FRAC_PI_2).rotate(Vec3::X);
        assert!((v - Vec3::Y).norm() < 1e-6);
    }

    proptest! {
        #[test]
        fn rotation_preserves_norm(q in unit_quaternion(), v in vec3()) {
            prop_assert!((q.rotate(v).norm() - v.norm()).abs() < 1e-4 * (1.0 + v.norm()));
        }

        #[test]
        fn rotate_then_inverse_is_identity(q in unit_quaternion(), v in vec3()) {
            prop_assert!((q.inverse_rotate(q.rotate(v)) - v).norm() < 1e-4 * (1.0 + v.norm()));
        }

        #[test]
        fn product_composes_rotations(a in unit_quaternion(), b in unit_quaternion(), v in vec3()) {
            let lhs = (a * b).rotate(v);
            let rhs = a.rotate(b.rotate(v));
            prop_assert!((lhs - rhs).norm() < 1e-4 * (1.0 + v.norm()));
        }

        #[test]
        fn q_and_minus_q_rotate_alike(q in unit_quaternion(), v in vec3()) {
            prop_assert!((q.rotate(v) - (-q).rotate(v)).norm() < 1e-4 * (1.0 + v.norm()));
        }

        #[test]
        fn z_axis_matches_rotate(q in unit_quaternion()) {
            prop_assert!((q.z_axis() - q.rotate(Vec3::Z)).norm() < 1e-5);
        }

        #[test]
        fn integration_keeps_unit_norm(q in unit_quaternion(), w in vec3(), steps in 1usize..200) {
            let mut q = q;
            for _ in 0..steps {
                q = q.integrate_body_rate(w * 3.0, 0.002);
            }
            prop_assert!((q.norm_squared() - 1.0).abs() < 1e-5);
        }

        #[test]
        fn integration_matches_axis_angle(axis in vec3(), rate in 0.1f32..20.0) {
            if let Some(axis) = axis.try_normalize() {
                let mut q = Quat::IDENTITY;
                for _ in 0..100 {
                    q = q.integrate_body_rate(axis * rate, 0.001);
                }
                let expected = Quat::from_axis_angle(axis, rate * 0.1);
                prop_assert!(q.angle_to(expected) < 1e-3);
            }
        }
    }
}

/// Shared test fixtures.
#[cfg(test)]
pub(crate) mod tests_support {
    use super::{Quat, Vec3};

    /// 8 fixed attitudes spread over SO(3): identity, quarter turns, near-half turns (an exact
    /// half turn is the one unstable equilibrium of any such law) and generic ones.
    pub(crate) fn unit_quaternions() -> [Quat; 8] {
        let pi = core::f32::consts::PI;
        [
            Quat::IDENTITY,
            Quat::from_axis_angle(Vec3::X, 0.5 * pi),
            Quat::from_axis_angle(Vec3::Y, -0.5 * pi),
            Quat::from_axis_angle(Vec3::Z, 0.99 * pi),
            Quat::from_axis_angle(Vec3::X, 0.9 * pi),
            Quat::from_axis_angle(Vec3::new(0.577, 0.577, 0.577), 2.0),
            Quat::from_euler_zyx(0.4, -0.3, 2.5),
            Quat::from_axis_angle(Vec3::new(0.0, -0.8, 0.6), -2.8),
        ]
    }
}
