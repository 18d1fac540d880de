//! Geometry the renderer uploads, built on the CPU as plain floats: line lists (grid, axes,
//! wireframe boxes, arrows, trails, paths) and the low-poly meshes drawn instanced (drone,
//! cube, marker).

use crate::math::{self, Vec3};

/// Floats per line vertex: position (3), colour (4).
pub const LINE_FLOATS: usize = 7;
/// Floats per mesh vertex: position (3), normal (3), shade (1: multiplies the instance colour).
pub const MESH_FLOATS: usize = 7;
/// Floats per instance: model matrix (16), colour (4).
pub const INSTANCE_FLOATS: usize = 20;

/// A growing list of line segments.
#[derive(Debug, Default, Clone)]
pub struct Lines {
    /// Vertex floats, two vertices per segment.
    pub floats: Vec<f32>,
}

impl Lines {
    /// Empties the list, keeping its memory.
    pub fn clear(&mut self) {
        self.floats.clear();
    }

    /// Vertex count.
    pub fn vertices(&self) -> u32 {
        (self.floats.len() / LINE_FLOATS) as u32
    }

    /// Adds a segment from `a` to `b`.
    pub fn segment(&mut self, a: Vec3, b: Vec3, colour: [f32; 4]) {
        self.floats.extend_from_slice(&a);
        self.floats.extend_from_slice(&colour);
        self.floats.extend_from_slice(&b);
        self.floats.extend_from_slice(&colour);
    }

    /// A square grid on the floor, `half_m` either side of the origin every `step_m`, with
    /// the x (red) and y (green) axes and a z (blue) axis stub.
    pub fn floor_grid(&mut self, half_m: f32, step_m: f32) {
        let n = (half_m / step_m).round() as i32;
        let minor = [0.32, 0.35, 0.40, 1.0];
        let major = [0.45, 0.48, 0.55, 1.0];
        for i in -n..=n {
            let v = i as f32 * step_m;
            let c = if i % 5 == 0 { major } else { minor };
            self.segment([v, -half_m, 0.0], [v, half_m, 0.0], c);
            self.segment([-half_m, v, 0.0], [half_m, v, 0.0], c);
        }
        self.segment(
            [0.0, 0.0, 0.002],
            [1.0, 0.0, 0.002],
            [0.95, 0.25, 0.25, 1.0],
        );
        self.segment([0.0, 0.0, 0.002], [0.0, 1.0, 0.002], [0.3, 0.9, 0.3, 1.0]);
        self.segment([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.35, 0.5, 1.0, 1.0]);
    }

    /// The twelve edges of an axis-aligned box.
    pub fn box_edges(&mut self, min_m: Vec3, max_m: Vec3, colour: [f32; 4]) {
        let corner = |i: usize| {
            [
                if i & 1 == 0 { min_m[0] } else { max_m[0] },
                if i & 2 == 0 { min_m[1] } else { max_m[1] },
                if i & 4 == 0 { min_m[2] } else { max_m[2] },
            ]
        };
        for i in 0..8usize {
            for bit in [1usize, 2, 4] {
                if i & bit == 0 {
                    self.segment(corner(i), corner(i | bit), colour);
                }
            }
        }
    }

    /// An arrow from `from_m` along `vector_m`, with a four-line head.
    pub fn arrow(&mut self, from_m: Vec3, vector_m: Vec3, colour: [f32; 4]) {
        let len = math::length(vector_m);
        if !(len.is_finite() && len > 1e-4) {
            return;
        }
        let tip = math::add(from_m, vector_m);
        self.segment(from_m, tip, colour);
        let dir = math::scale(vector_m, 1.0 / len);
        let helper = if dir[2].abs() < 0.9 {
            [0.0, 0.0, 1.0]
        } else {
            [1.0, 0.0, 0.0]
        };
        let side = math::normalize_or(math::cross(dir, helper), [1.0, 0.0, 0.0]);
        let side2 = math::cross(dir, side);
        let head = (len * 0.25).min(0.08);
        let back = math::sub(tip, math::scale(dir, head));
        for s in [
            side,
            math::scale(side, -1.0),
            side2,
            math::scale(side2, -1.0),
        ] {
            self.segment(tip, math::add(back, math::scale(s, head * 0.5)), colour);
        }
    }

    /// A polyline through `points`, fading from `colour` at the newest point to transparent.
    pub fn fading_polyline<'a>(
        &mut self,
        points: impl ExactSizeIterator<Item = &'a Vec3>,
        colour: [f32; 4],
    ) {
        let n = points.len();
        if n < 2 {
            return;
        }
        let mut prev: Option<&Vec3> = None;
        for (i, p) in points.enumerate() {
            if let Some(q) = prev {
                let alpha = colour[3] * i as f32 / (n - 1) as f32;
                self.segment(*q, *p, [colour[0], colour[1], colour[2], alpha]);
            }
            prev = Some(p);
        }
    }
}

/// A list of mesh vertices under construction.
#[derive(Debug, Default, Clone)]
pub struct MeshBuilder {
    /// Vertex floats.
    pub floats: Vec<f32>,
}

impl MeshBuilder {
    /// Vertex count so far.
    pub fn vertices(&self) -> u32 {
        (self.floats.len() / MESH_FLOATS) as u32
    }

    fn triangle(&mut self, a: Vec3, b: Vec3, c: Vec3, shade: f32) {
        let n = math::normalize_or(
            math::cross(math::sub(b, a), math::sub(c, a)),
            [0.0, 0.0, 1.0],
        );
        for p in [a, b, c] {
            self.floats.extend_from_slice(&p);
            self.floats.extend_from_slice(&n);
            self.floats.push(shade);
        }
    }

    /// A box centred at `c` with half sizes `h`, outward-facing counter-clockwise triangles.
    pub fn cuboid(&mut self, c: Vec3, h: Vec3, shade: f32) {
        let p = |sx: f32, sy: f32, sz: f32| [c[0] + sx * h[0], c[1] + sy * h[1], c[2] + sz * h[2]];
        // Each face: four corners counter-clockwise seen from outside.
        let faces = [
            [
                p(1., -1., -1.),
                p(1., 1., -1.),
                p(1., 1., 1.),
                p(1., -1., 1.),
            ],
            [
                p(-1., 1., -1.),
                p(-1., -1., -1.),
                p(-1., -1., 1.),
                p(-1., 1., 1.),
            ],
            [
                p(1., 1., -1.),
                p(-1., 1., -1.),
                p(-1., 1., 1.),
                p(1., 1., 1.),
            ],
            [
                p(-1., -1., -1.),
                p(1., -1., -1.),
                p(1., -1., 1.),
                p(-1., -1., 1.),
            ],
            [
                p(-1., -1., 1.),
                p(1., -1., 1.),
                p(1., 1., 1.),
                p(-1., 1., 1.),
            ],
            [
                p(-1., 1., -1.),
                p(1., 1., -1.),
                p(1., -1., -1.),
                p(-1., -1., -1.),
            ],
        ];
        for [a, b, cc, d] in faces {
            self.triangle(a, b, cc, shade);
            self.triangle(a, cc, d, shade);
        }
    }

    /// A flat diamond (an octahedron with half-extents `half`), its front half (+x) shaded
    /// `front` and its back half `back`: a heading marker of few triangles.
    pub fn diamond(&mut self, half: Vec3, front: f32, back: f32) {
        let px = [half[0], 0.0, 0.0];
        let nx = [-half[0], 0.0, 0.0];
        let py = [0.0, half[1], 0.0];
        let ny = [0.0, -half[1], 0.0];
        let pz = [0.0, 0.0, half[2]];
        let nz = [0.0, 0.0, -half[2]];
        for (a, b, shade) in [
            (px, py, front),
            (py, nx, back),
            (nx, ny, back),
            (ny, px, front),
        ] {
            self.triangle(a, b, pz, shade);
            self.triangle(b, a, nz, shade);
        }
    }

    /// An octahedron of radius `r` about the origin.
    pub fn octahedron(&mut self, r: f32, shade: f32) {
        let px = [r, 0.0, 0.0];
        let nx = [-r, 0.0, 0.0];
        let py = [0.0, r, 0.0];
        let ny = [0.0, -r, 0.0];
        let pz = [0.0, 0.0, r];
        let nz = [0.0, 0.0, -r];
        for (a, b) in [(px, py), (py, nx), (nx, ny), (ny, px)] {
            self.triangle(a, b, pz, shade);
            self.triangle(b, a, nz, shade);
        }
    }
}

/// A range of vertices in the shared mesh buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MeshRange {
    /// First vertex.
    pub first: u32,
    /// Vertex count.
    pub count: u32,
}

/// The meshes drawn instanced, all in one vertex buffer.
#[derive(Debug, Clone)]
pub struct Meshes {
    /// Every vertex.
    pub floats: Vec<f32>,
    /// A quadrotor, body x forward (the front arms lighter), about 0.1 m across.
    pub drone: MeshRange,
    /// The quadrotor at low detail (big swarms): body and two crossed arms, the front arm
    /// lighter.
    pub drone_low: MeshRange,
    /// The quadrotor for the biggest swarms, a few pixels each: a flat diamond, its front
    /// half lighter (heading and attitude still show).
    pub drone_far: MeshRange,
    /// A unit cube from -0.5 to 0.5 (obstacles).
    pub cube: MeshRange,
    /// A marker of radius 1 (setpoints, waypoints, flashes).
    pub marker: MeshRange,
}

impl Meshes {
    /// Builds every mesh.
    pub fn build() -> Self {
        let mut b = MeshBuilder::default();
        let start = b.vertices();
        // Body, then an X of arms with rotor hubs; the front pair (+x) brighter.
        b.cuboid([0.0, 0.0, 0.0], [0.022, 0.016, 0.008], 1.0);
        for (sx, sy) in [(1.0f32, 1.0f32), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            let shade = if sx > 0.0 { 1.25 } else { 0.55 };
            let arm_c = [sx * 0.02, sy * 0.02, 0.0];
            b.cuboid(arm_c, [0.016, 0.016, 0.003], 0.8);
            b.cuboid(
                [sx * 0.036, sy * 0.036, 0.006],
                [0.012, 0.012, 0.002],
                shade,
            );
        }
        let drone = MeshRange {
            first: start,
            count: b.vertices() - start,
        };
        let start = b.vertices();
        b.cuboid([0.0, 0.0, 0.0], [0.02, 0.015, 0.008], 1.0);
        let (s, c) = core::f32::consts::FRAC_PI_4.sin_cos();
        for (dir, shade) in [([c, s], 1.2f32), ([c, -s], 0.6f32)] {
            // An arm along `dir` through the centre, as a box rotated about z.
            let mut arm = MeshBuilder::default();
            arm.cuboid([0.0; 3], [0.05, 0.006, 0.004], shade);
            for v in arm.floats.chunks(MESH_FLOATS) {
                let rot = |x: f32, y: f32| [x * dir[0] - y * dir[1], x * dir[1] + y * dir[0]];
                let p = rot(v[0], v[1]);
                let n = rot(v[3], v[4]);
                b.floats
                    .extend_from_slice(&[p[0], p[1], v[2], n[0], n[1], v[5], v[6]]);
            }
        }
        let drone_low = MeshRange {
            first: start,
            count: b.vertices() - start,
        };
        let start = b.vertices();
        b.diamond([0.05, 0.035, 0.012], 1.25, 0.6);
        let drone_far = MeshRange {
            first: start,
            count: b.vertices() - start,
        };
        let start = b.vertices();
        b.cuboid([0.0; 3], [0.5; 3], 1.0);
        let cube = MeshRange {
            first: start,
            count: b.vertices() - start,
        };
        let start = b.vertices();
        b.octahedron(1.0, 1.0);
        let marker = MeshRange {
            first: start,
            count: b.vertices() - start,
        };
        Self {
            floats: b.floats,
            drone,
            drone_low,
            drone_far,
            cube,
            marker,
        }
    }
}

/// Instance data: model matrices and colours.
#[derive(Debug, Default, Clone)]
pub struct Instances {
    /// Floats, [`INSTANCE_FLOATS`] per instance.
    pub floats: Vec<f32>,
}

impl Instances {
    /// Empties the list, keeping its memory.
    pub fn clear(&mut self) {
        self.floats.clear();
    }

    /// Instance count.
    pub fn len(&self) -> u32 {
        (self.floats.len() / INSTANCE_FLOATS) as u32
    }

    /// `true` when empty.
    pub fn is_empty(&self) -> bool {
        self.floats.is_empty()
    }

    /// Adds an instance.
    pub fn push(&mut self, position_m: Vec3, q_wxyz: [f32; 4], scale: Vec3, colour: [f32; 4]) {
        self.floats
            .extend_from_slice(&math::model_matrix(position_m, q_wxyz, scale));
        self.floats.extend_from_slice(&colour);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_has_twelve_edges() {
        let mut l = Lines::default();
        l.box_edges([0.0; 3], [1.0; 3], [1.0; 4]);
        assert_eq!(l.vertices(), 24);
        // Every edge is axis-aligned with length 1.
        for seg in l.floats.chunks(2 * LINE_FLOATS) {
            let a = [seg[0], seg[1], seg[2]];
            let b = [seg[7], seg[8], seg[9]];
            assert!((math::length(math::sub(a, b)) - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn zero_arrows_draw_nothing_and_others_have_a_head() {
        let mut l = Lines::default();
        l.arrow([0.0; 3], [0.0; 3], [1.0; 4]);
        l.arrow([0.0; 3], [f32::NAN, 0.0, 0.0], [1.0; 4]);
        assert_eq!(l.vertices(), 0);
        l.arrow([0.0; 3], [0.0, 0.0, 1.0], [1.0; 4]);
        assert_eq!(l.vertices(), 10);
    }

    #[test]
    fn meshes_are_whole_triangles_with_unit_normals() {
        let m = Meshes::build();
        assert_eq!(m.cube.count, 36);
        assert_eq!(m.drone_low.count, 3 * 36);
        assert!(m.drone_low.count * 3 <= m.drone.count);
        assert_eq!(m.drone_far.count, 24);
        assert_eq!(m.marker.count, 24);
        assert_eq!(m.drone.first, 0);
        assert_eq!(
            m.floats.len() as u32 / MESH_FLOATS as u32,
            m.marker.first + m.marker.count
        );
        for v in m.floats.chunks(MESH_FLOATS) {
            let n = [v[3], v[4], v[5]];
            assert!((math::length(n) - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn cube_normals_point_outwards() {
        let mut b = MeshBuilder::default();
        b.cuboid([0.0; 3], [0.5; 3], 1.0);
        for v in b.floats.chunks(MESH_FLOATS) {
            let p = [v[0], v[1], v[2]];
            let n = [v[3], v[4], v[5]];
            assert!(math::dot(p, n) > 0.0);
        }
    }

    #[test]
    fn trails_fade_towards_the_oldest_point() {
        let mut l = Lines::default();
        let pts = [[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        l.fading_polyline(pts.iter(), [1.0, 1.0, 1.0, 1.0]);
        assert_eq!(l.vertices(), 4);
        let alpha_first = l.floats[6];
        let alpha_last = l.floats[3 * LINE_FLOATS + 6];
        assert!(alpha_first < alpha_last);
    }

    #[test]
    fn instances_hold_a_matrix_and_a_colour() {
        let mut i = Instances::default();
        i.push(
            [1.0, 2.0, 3.0],
            [1.0, 0.0, 0.0, 0.0],
            [1.0; 3],
            [0.1, 0.2, 0.3, 1.0],
        );
        assert_eq!(i.len(), 1);
        assert_eq!(&i.floats[12..15], &[1.0, 2.0, 3.0]);
        assert_eq!(&i.floats[16..20], &[0.1, 0.2, 0.3, 1.0]);
    }
}
