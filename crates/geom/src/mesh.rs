use crate::Aabb;
use glam::DVec3;

/// An indexed triangle mesh in world coordinates (metres).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<DVec3>,
    /// Triangles as indices into `positions`.
    pub indices: Vec<[u32; 3]>,
}

/// Area of the triangle `a b c`.
pub fn triangle_area(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    0.5 * (b - a).cross(c - a).length()
}

/// Corner `i` (0–7) of the box `[min, max]`: bit 0 picks max x, bit 1 max y, bit 2 max z.
pub fn box_corner(min: DVec3, max: DVec3, i: u32) -> DVec3 {
    DVec3::new(
        if i & 1 == 0 { min.x } else { max.x },
        if i & 2 == 0 { min.y } else { max.y },
        if i & 4 == 0 { min.z } else { max.z },
    )
}

/// The six faces of a box as corner quads ([`box_corner`] numbering), counter-clockwise seen
/// from outside.
pub const BOX_FACES: [[u32; 4]; 6] = [
    [0, 2, 3, 1],
    [4, 5, 7, 6],
    [0, 1, 5, 4],
    [2, 6, 7, 3],
    [0, 4, 6, 2],
    [1, 3, 7, 5],
];

impl Mesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len()
    }
    /// The three corners of triangle `i`.
    pub fn triangle(&self, i: usize) -> [DVec3; 3] {
        let [a, b, c] = self.indices[i];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }
    /// Total surface area.
    pub fn area(&self) -> f64 {
        (0..self.indices.len())
            .map(|i| {
                let [a, b, c] = self.triangle(i);
                triangle_area(a, b, c)
            })
            .sum()
    }
    /// Bounding box of the referenced vertices.
    pub fn bounds(&self) -> Aabb {
        let mut b = Aabb::empty();
        for t in &self.indices {
            for &i in t {
                b.grow(self.positions[i as usize]);
            }
        }
        b
    }
    /// Appends one triangle with its own three vertices.
    pub fn push_triangle(&mut self, t: [DVec3; 3]) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&t);
        self.indices.push([base, base + 1, base + 2]);
    }
    /// Appends another mesh.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.indices.extend(
            other
                .indices
                .iter()
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
    }
    /// Applies `f` to every vertex.
    pub fn transform(&mut self, f: impl Fn(DVec3) -> DVec3) {
        for p in &mut self.positions {
            *p = f(*p);
        }
    }
    /// Splits every triangle into four at its edge midpoints (same surface, 4× the triangles).
    pub fn split4(&self) -> Mesh {
        let mut out = Mesh::default();
        for i in 0..self.triangle_count() {
            let [a, b, c] = self.triangle(i);
            let (ab, bc, ca) = ((a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5);
            for t in [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]] {
                let k = out.positions.len() as u32;
                out.positions.extend_from_slice(&t);
                out.indices.push([k, k + 1, k + 2]);
            }
        }
        out
    }

    /// Removes triangles with zero area or repeated indices; returns how many were removed.
    pub fn remove_degenerate(&mut self) -> usize {
        let before = self.indices.len();
        let pos = &self.positions;
        self.indices.retain(|t| {
            t[0] != t[1]
                && t[1] != t[2]
                && t[0] != t[2]
                && (pos[t[1] as usize] - pos[t[0] as usize])
                    .cross(pos[t[2] as usize] - pos[t[0] as usize])
                    .length_squared()
                    > 0.0
        });
        before - self.indices.len()
    }
    /// Appends an axis-aligned box (outward-facing triangles).
    pub fn push_box(&mut self, min: DVec3, max: DVec3) {
        let base = self.positions.len() as u32;
        for i in 0..8u32 {
            self.positions.push(box_corner(min, max, i));
        }
        for q in BOX_FACES {
            self.indices.push([base + q[0], base + q[1], base + q[2]]);
            self.indices.push([base + q[0], base + q[2], base + q[3]]);
        }
    }
    /// Appends a UV sphere with `seg` segments and `rings` rings.
    pub fn push_sphere(&mut self, c: DVec3, r: f64, seg: u32, rings: u32) {
        let base = self.positions.len() as u32;
        for i in 0..=rings {
            let th = std::f64::consts::PI * i as f64 / rings as f64;
            for j in 0..seg {
                let ph = std::f64::consts::TAU * j as f64 / seg as f64;
                self.positions
                    .push(c + r * DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()));
            }
        }
        for i in 0..rings {
            for j in 0..seg {
                let a = base + i * seg + j;
                let b = base + i * seg + (j + 1) % seg;
                let c2 = a + seg;
                let d = b + seg;
                if i != 0 {
                    self.indices.push([a, c2, b]);
                }
                if i != rings - 1 {
                    self.indices.push([b, c2, d]);
                }
            }
        }
    }
    /// Appends a closed cylinder from `a` to `b` with radius `r` and `seg` sides.
    pub fn push_cylinder(&mut self, a: DVec3, b: DVec3, r: f64, seg: u32) {
        let axis = (b - a).normalize();
        let (u, v) = crate::orthonormal_basis(axis);
        let base = self.positions.len() as u32;
        for j in 0..seg {
            let ph = std::f64::consts::TAU * j as f64 / seg as f64;
            let off = r * (u * ph.cos() + v * ph.sin());
            self.positions.push(a + off);
            self.positions.push(b + off);
        }
        self.positions.push(a);
        self.positions.push(b);
        let ca = base + 2 * seg;
        let cb = ca + 1;
        for j in 0..seg {
            let k = (j + 1) % seg;
            let (a0, b0, a1, b1) = (
                base + 2 * j,
                base + 2 * j + 1,
                base + 2 * k,
                base + 2 * k + 1,
            );
            self.indices.push([a0, a1, b1]);
            self.indices.push([a0, b1, b0]);
            self.indices.push([ca, a1, a0]);
            self.indices.push([cb, b0, b1]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn box_area_and_bounds() {
        let mut m = Mesh::default();
        m.push_box(DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0));
        assert_eq!(m.triangle_count(), 12);
        assert!((m.area() - 2.0 * (2.0 + 3.0 + 6.0)).abs() < 1e-12);
        assert_eq!(m.bounds().max, DVec3::new(1.0, 2.0, 3.0));
        // outward normals
        let c = DVec3::new(0.5, 1.0, 1.5);
        for i in 0..12 {
            let [a, b, cc] = m.triangle(i);
            let n = (b - a).cross(cc - a);
            assert!(n.dot(a - c) > 0.0, "face {i} points inward");
        }
    }
    #[test]
    fn cylinder_area_converges() {
        let mut m = Mesh::default();
        m.push_cylinder(DVec3::ZERO, DVec3::new(0.0, 0.0, 2.0), 0.5, 256);
        let exact = std::f64::consts::TAU * 0.5 * 2.0 + 2.0 * std::f64::consts::PI * 0.25;
        assert!((m.area() - exact).abs() / exact < 1e-3);
    }
}
