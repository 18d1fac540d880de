//! Small vector, quaternion and matrix helpers on plain arrays (world z up, column-major
//! matrices as WGSL reads them, clip depth 0..1 as wgpu wants).

/// A 3-vector.
pub type Vec3 = [f32; 3];
/// A column-major 4×4 matrix.
pub type Mat4 = [f32; 16];

/// `a + b`.
pub fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a − b`.
pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a · s`.
pub fn scale(a: Vec3, s: f32) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Dot product.
pub fn dot(a: Vec3, b: Vec3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product.
pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Euclidean length.
pub fn length(a: Vec3) -> f32 {
    dot(a, a).sqrt()
}

/// `a / |a|`, or `fallback` when `a` is (nearly) zero or not finite: never NaN.
pub fn normalize_or(a: Vec3, fallback: Vec3) -> Vec3 {
    let len = length(a);
    if len.is_finite() && len > 1e-9 {
        scale(a, 1.0 / len)
    } else {
        fallback
    }
}

/// `a·b` for column-major matrices.
pub fn mat_mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut out = [0.0; 16];
    for col in 0..4 {
        for row in 0..4 {
            out[col * 4 + row] = (0..4).map(|k| a[k * 4 + row] * b[col * 4 + k]).sum();
        }
    }
    out
}

/// `m · [p, 1]`, returned as homogeneous `[x, y, z, w]`.
pub fn transform_point(m: &Mat4, p: Vec3) -> [f32; 4] {
    let mut out = [0.0; 4];
    for (row, o) in out.iter_mut().enumerate() {
        *o = m[row] * p[0] + m[4 + row] * p[1] + m[8 + row] * p[2] + m[12 + row];
    }
    out
}

/// A right-handed view matrix looking from `eye` at `target` with `up`.
pub fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Mat4 {
    let f = normalize_or(sub(target, eye), [0.0, 1.0, 0.0]);
    let s = normalize_or(cross(f, up), [1.0, 0.0, 0.0]);
    let u = cross(s, f);
    [
        s[0],
        u[0],
        -f[0],
        0.0,
        s[1],
        u[1],
        -f[1],
        0.0,
        s[2],
        u[2],
        -f[2],
        0.0,
        -dot(s, eye),
        -dot(u, eye),
        dot(f, eye),
        1.0,
    ]
}

/// A right-handed perspective projection with clip depth in 0..1.
pub fn perspective(fov_y_rad: f32, aspect: f32, near_m: f32, far_m: f32) -> Mat4 {
    let f = 1.0 / (fov_y_rad / 2.0).tan();
    let range = near_m - far_m;
    [
        f / aspect,
        0.0,
        0.0,
        0.0,
        0.0,
        f,
        0.0,
        0.0,
        0.0,
        0.0,
        far_m / range,
        -1.0,
        0.0,
        0.0,
        near_m * far_m / range,
        0.0,
    ]
}

/// The rotation matrix (row-major 3×3 rows) of a unit quaternion `[w, x, y, z]`; a zero or
/// non-finite quaternion gives the identity.
pub fn quat_to_rows(q: [f32; 4]) -> [Vec3; 3] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if !n.is_finite() || n < 1e-9 {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    let [w, x, y, z] = [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// Roll, pitch, yaw (ZYX Euler angles) of a quaternion `[w, x, y, z]` [rad].
pub fn quat_to_euler_rad(q: [f32; 4]) -> Vec3 {
    let r = quat_to_rows(q);
    let roll = r[2][1].atan2(r[2][2]);
    let pitch = (-r[2][0]).clamp(-1.0, 1.0).asin();
    let yaw = r[1][0].atan2(r[0][0]);
    [roll, pitch, yaw]
}

/// A model matrix: rotation `q` (`world_from_body`), uniform scale, then translation.
pub fn model_matrix(position: Vec3, q: [f32; 4], scale_factor: Vec3) -> Mat4 {
    let r = quat_to_rows(q);
    [
        r[0][0] * scale_factor[0],
        r[1][0] * scale_factor[0],
        r[2][0] * scale_factor[0],
        0.0,
        r[0][1] * scale_factor[1],
        r[1][1] * scale_factor[1],
        r[2][1] * scale_factor[1],
        0.0,
        r[0][2] * scale_factor[2],
        r[1][2] * scale_factor[2],
        r[2][2] * scale_factor[2],
        0.0,
        position[0],
        position[1],
        position[2],
        1.0,
    ]
}

/// The unit quaternion of a rotation by `yaw_rad` about world z.
pub fn quat_from_yaw(yaw_rad: f32) -> [f32; 4] {
    [(yaw_rad / 2.0).cos(), 0.0, 0.0, (yaw_rad / 2.0).sin()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-4
    }

    #[test]
    fn normalize_never_returns_nan() {
        assert_eq!(normalize_or([0.0; 3], [0.0, 0.0, 1.0]), [0.0, 0.0, 1.0]);
        assert_eq!(
            normalize_or([f32::NAN, 0.0, 0.0], [1.0, 0.0, 0.0]),
            [1.0, 0.0, 0.0]
        );
        let n = normalize_or([3.0, 4.0, 0.0], [0.0; 3]);
        assert!(close(n[0], 0.6) && close(n[1], 0.8));
    }

    #[test]
    fn look_at_puts_the_target_in_front_of_the_camera() {
        let view = look_at([0.0, -5.0, 2.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
        let p = transform_point(&view, [0.0, 0.0, 0.0]);
        // Right-handed view space: in front is negative z.
        assert!(close(p[0], 0.0) && close(p[1], 0.0));
        assert!(close(p[2], -(29.0f32).sqrt()));
    }

    #[test]
    fn perspective_maps_near_and_far_to_zero_and_one() {
        let proj = perspective(1.0, 1.5, 0.1, 100.0);
        let near = transform_point(&proj, [0.0, 0.0, -0.1]);
        let far = transform_point(&proj, [0.0, 0.0, -100.0]);
        assert!(close(near[2] / near[3], 0.0));
        assert!(close(far[2] / far[3], 1.0));
    }

    #[test]
    fn yaw_quaternion_round_trips_through_euler() {
        let e = quat_to_euler_rad(quat_from_yaw(0.7));
        assert!(close(e[0], 0.0) && close(e[1], 0.0) && close(e[2], 0.7));
        let rows = quat_to_rows(quat_from_yaw(core::f32::consts::FRAC_PI_2));
        // Body x points to world y after a quarter turn.
        assert!(close(rows[1][0], 1.0) && close(rows[0][0], 0.0));
    }

    #[test]
    fn model_matrix_translates_and_rotates() {
        let m = model_matrix(
            [1.0, 2.0, 3.0],
            quat_from_yaw(core::f32::consts::FRAC_PI_2),
            [2.0; 3],
        );
        let p = transform_point(&m, [1.0, 0.0, 0.0]);
        assert!(close(p[0], 1.0) && close(p[1], 4.0) && close(p[2], 3.0));
    }

    #[test]
    fn mat_mul_with_identity_is_identity() {
        let id: Mat4 = [
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ];
        let v = look_at([1.0, 2.0, 3.0], [0.0; 3], [0.0, 0.0, 1.0]);
        assert_eq!(mat_mul(&id, &v), v);
    }
}
