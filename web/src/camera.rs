//! The orbit camera (orbit, pan, zoom about a target point) and ray picking: screen point to
//! world ray, ray against drones (spheres), the floor or any horizontal plane, and box selection.

use crate::math::{self, Mat4, Vec3};

/// Closest the camera may come to its target [m].
pub const MIN_DISTANCE_M: f32 = 0.5;
/// Farthest the camera may go from its target [m].
pub const MAX_DISTANCE_M: f32 = 200.0;
/// Steepest look down or up [rad] (short of the poles, where `up` is undefined).
pub const MAX_PITCH_RAD: f32 = 1.55;
/// Orbit speed [rad per pixel dragged].
pub const ORBIT_RAD_PER_PX: f32 = 0.008;

/// An orbit camera about `target_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    /// The point looked at (world) [m].
    pub target_m: Vec3,
    /// Heading of the eye around the target, from world x, counter-clockwise [rad].
    pub yaw_rad: f32,
    /// Elevation of the eye above the target's horizontal plane [rad].
    pub pitch_rad: f32,
    /// Eye-to-target distance [m].
    pub distance_m: f32,
    /// Vertical field of view [rad].
    pub fov_y_rad: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self {
            target_m: [0.0, 0.0, 0.5],
            yaw_rad: -1.9,
            pitch_rad: 0.6,
            distance_m: 7.0,
            fov_y_rad: 50f32.to_radians(),
        }
    }
}

/// A ray: `origin + t · dir`, `dir` of unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Start (world) [m].
    pub origin_m: Vec3,
    /// Unit direction (world).
    pub dir: Vec3,
}

impl Ray {
    /// The point at distance `t_m` along the ray.
    pub fn at(&self, t_m: f32) -> Vec3 {
        math::add(self.origin_m, math::scale(self.dir, t_m))
    }
}

impl OrbitCamera {
    /// Where the eye is (world) [m].
    pub fn eye_m(&self) -> Vec3 {
        let (sp, cp) = self.pitch_rad.sin_cos();
        let (sy, cy) = self.yaw_rad.sin_cos();
        math::add(
            self.target_m,
            math::scale([cp * cy, cp * sy, sp], self.distance_m),
        )
    }

    /// Unit vectors of the view: forward, right, up (world).
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let forward = math::normalize_or(math::sub(self.target_m, self.eye_m()), [0.0, 1.0, 0.0]);
        let right = math::normalize_or(math::cross(forward, [0.0, 0.0, 1.0]), [1.0, 0.0, 0.0]);
        let up = math::cross(right, forward);
        (forward, right, up)
    }

    /// Rotates the eye about the target by a drag of `(dx_px, dy_px)`.
    pub fn orbit(&mut self, dx_px: f32, dy_px: f32) {
        self.yaw_rad -= dx_px * ORBIT_RAD_PER_PX;
        self.pitch_rad =
            (self.pitch_rad + dy_px * ORBIT_RAD_PER_PX).clamp(-MAX_PITCH_RAD, MAX_PITCH_RAD);
    }

    /// Moves the target so that the point under the cursor follows a drag of `(dx_px, dy_px)`
    /// in a viewport `height_px` tall.
    pub fn pan(&mut self, dx_px: f32, dy_px: f32, height_px: f32) {
        let m_per_px = 2.0 * self.distance_m * (self.fov_y_rad / 2.0).tan() / height_px.max(1.0);
        let (_, right, up) = self.basis();
        let delta = math::add(
            math::scale(right, -dx_px * m_per_px),
            math::scale(up, dy_px * m_per_px),
        );
        self.target_m = math::add(self.target_m, delta);
    }

    /// Multiplies the distance by `factor` (< 1 zooms in), within the limits.
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance_m = (self.distance_m * factor).clamp(MIN_DISTANCE_M, MAX_DISTANCE_M);
        }
    }

    /// The view matrix.
    pub fn view(&self) -> Mat4 {
        math::look_at(self.eye_m(), self.target_m, [0.0, 0.0, 1.0])
    }

    /// Projection times view for a viewport of `aspect` = width / height.
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let far_m = (self.distance_m * 4.0).max(60.0);
        let proj = math::perspective(self.fov_y_rad, aspect.max(1e-3), 0.05, far_m);
        math::mat_mul(&proj, &self.view())
    }

    /// The world ray through pixel `(x_px, y_px)` of a `width_px × height_px` viewport
    /// (origin top left).
    pub fn ray(&self, x_px: f32, y_px: f32, width_px: f32, height_px: f32) -> Ray {
        let (forward, right, up) = self.basis();
        let w = width_px.max(1.0);
        let h = height_px.max(1.0);
        let ndc_x = 2.0 * x_px / w - 1.0;
        let ndc_y = 1.0 - 2.0 * y_px / h;
        let tan = (self.fov_y_rad / 2.0).tan();
        let dir = math::add(
            forward,
            math::add(
                math::scale(right, ndc_x * tan * w / h),
                math::scale(up, ndc_y * tan),
            ),
        );
        Ray {
            origin_m: self.eye_m(),
            dir: math::normalize_or(dir, forward),
        }
    }

    /// Where world point `p` lands in the viewport [px], or `None` behind the camera.
    pub fn project(&self, p: Vec3, width_px: f32, height_px: f32) -> Option<[f32; 2]> {
        let clip = math::transform_point(&self.view_proj(width_px / height_px.max(1.0)), p);
        if clip[3] <= 1e-6 {
            return None;
        }
        let ndc_x = clip[0] / clip[3];
        let ndc_y = clip[1] / clip[3];
        Some([
            (ndc_x + 1.0) / 2.0 * width_px,
            (1.0 - ndc_y) / 2.0 * height_px,
        ])
    }
}

/// Where `ray` meets the horizontal plane `z = z_m`, if ahead of its origin.
pub fn hit_plane_z(ray: &Ray, z_m: f32) -> Option<Vec3> {
    if ray.dir[2].abs() < 1e-6 {
        return None;
    }
    let t = (z_m - ray.origin_m[2]) / ray.dir[2];
    (t > 0.0 && t.is_finite()).then(|| ray.at(t))
}

/// Distance along `ray` to the sphere at `center_m` of `radius_m`, if it is hit ahead.
pub fn hit_sphere(ray: &Ray, center_m: Vec3, radius_m: f32) -> Option<f32> {
    let oc = math::sub(ray.origin_m, center_m);
    let b = math::dot(oc, ray.dir);
    let c = math::dot(oc, oc) - radius_m * radius_m;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let sqrt = disc.sqrt();
    let t = if -b - sqrt > 0.0 {
        -b - sqrt
    } else {
        -b + sqrt
    };
    (t > 0.0).then_some(t)
}

/// The index of the nearest sphere (centre, common radius) hit by `ray`.
pub fn pick_nearest(ray: &Ray, centers_m: &[Vec3], radius_m: f32) -> Option<usize> {
    centers_m
        .iter()
        .enumerate()
        .filter_map(|(i, c)| hit_sphere(ray, *c, radius_m).map(|t| (i, t)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// The indices of the points whose projection lies in the screen rectangle between corners
/// `a_px` and `b_px` (any two opposite corners).
pub fn select_in_rect(
    camera: &OrbitCamera,
    points_m: &[Vec3],
    a_px: [f32; 2],
    b_px: [f32; 2],
    width_px: f32,
    height_px: f32,
) -> Vec<usize> {
    let (x0, x1) = (a_px[0].min(b_px[0]), a_px[0].max(b_px[0]));
    let (y0, y1) = (a_px[1].min(b_px[1]), a_px[1].max(b_px[1]));
    points_m
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let s = camera.project(*p, width_px, height_px)?;
            (s[0] >= x0 && s[0] <= x1 && s[1] >= y0 && s[1] <= y1).then_some(i)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_through_the_centre_hits_the_target() {
        let cam = OrbitCamera::default();
        let ray = cam.ray(400.0, 300.0, 800.0, 600.0);
        let to_target = math::normalize_or(math::sub(cam.target_m, ray.origin_m), [0.0; 3]);
        assert!(math::dot(ray.dir, to_target) > 0.9999);
    }

    #[test]
    fn floor_hit_round_trips_through_projection() {
        let cam = OrbitCamera::default();
        let (w, h) = (1024.0, 700.0);
        let p = [1.2, -0.7, 0.0];
        let s = cam.project(p, w, h).expect("in front");
        let hit = hit_plane_z(&cam.ray(s[0], s[1], w, h), 0.0).expect("floor ahead");
        assert!(math::length(math::sub(hit, p)) < 1e-3, "{hit:?}");
    }

    #[test]
    fn looking_up_never_hits_the_floor() {
        let cam = OrbitCamera {
            pitch_rad: -0.3,
            target_m: [0.0, 0.0, 5.0],
            ..OrbitCamera::default()
        };
        // The top of the view looks above the horizon.
        assert_eq!(hit_plane_z(&cam.ray(400.0, 0.0, 800.0, 600.0), 0.0), None);
    }

    #[test]
    fn picking_takes_the_nearest_sphere_on_the_ray() {
        let ray = Ray {
            origin_m: [0.0, -10.0, 1.0],
            dir: [0.0, 1.0, 0.0],
        };
        let centers = [[0.0, 5.0, 1.0], [0.05, 1.0, 1.0], [3.0, 0.0, 1.0]];
        assert_eq!(pick_nearest(&ray, &centers, 0.1), Some(1));
        assert_eq!(pick_nearest(&ray, &centers[2..], 0.1), None);
    }

    #[test]
    fn orbit_clamps_pitch_and_zoom_clamps_distance() {
        let mut cam = OrbitCamera::default();
        cam.orbit(0.0, 1e6);
        assert_eq!(cam.pitch_rad, MAX_PITCH_RAD);
        cam.zoom(1e-6);
        assert_eq!(cam.distance_m, MIN_DISTANCE_M);
        cam.zoom(f32::NAN);
        assert_eq!(cam.distance_m, MIN_DISTANCE_M);
        cam.zoom(1e9);
        assert_eq!(cam.distance_m, MAX_DISTANCE_M);
    }

    #[test]
    fn pan_moves_the_point_under_the_cursor_with_it() {
        let mut cam = OrbitCamera {
            pitch_rad: 0.0,
            ..OrbitCamera::default()
        };
        let (w, h) = (800.0, 600.0);
        let before = cam.project(cam.target_m, w, h).expect("visible");
        let target = cam.target_m;
        cam.pan(50.0, 0.0, h);
        let after = cam.project(target, w, h).expect("visible");
        assert!(
            (after[0] - before[0] - 50.0).abs() < 0.5,
            "{before:?} {after:?}"
        );
    }

    #[test]
    fn box_selection_takes_only_points_inside() {
        let cam = OrbitCamera::default();
        let (w, h) = (800.0, 600.0);
        let pts = [[0.0, 0.0, 0.5], [4.0, 4.0, 0.0]];
        let c = cam.project(pts[0], w, h).expect("visible");
        let sel = select_in_rect(
            &cam,
            &pts,
            [c[0] - 10.0, c[1] - 10.0],
            [c[0] + 10.0, c[1] + 10.0],
            w,
            h,
        );
        assert_eq!(sel, vec![0]);
    }
}
