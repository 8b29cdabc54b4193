use glam::Vec3;

/// A ray prepared for the watertight triangle test of Woop, Benthin & Wald (JCGT 2013).
///
/// The ray direction is permuted so that its largest component is `z`; the shear constants
/// map it to the +z axis. The same prepared ray gives consistent results on edges shared by
/// two triangles, so rays cannot leak between them and are not reported twice.
#[derive(Clone, Copy, Debug)]
pub struct PreparedRay {
    /// Origin (local scene coordinates).
    pub origin: Vec3,
    /// Direction (not necessarily unit length).
    pub dir: Vec3,
    /// Reciprocal direction for slab tests.
    pub inv_dir: Vec3,
    /// (kx, ky, kz) as one of six permutations, for monomorphised tests.
    perm: u8,
    sx: f64,
    sy: f64,
    sz: f64,
}

/// A ray/triangle hit: distance along the ray and barycentrics of vertices 1 and 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriHit {
    /// Ray parameter of the hit (distance when the direction has unit length).
    pub t: f32,
    /// Barycentric weight of vertex 1.
    pub u: f32,
    /// Barycentric weight of vertex 2.
    pub v: f32,
}

impl PreparedRay {
    /// Prepares a ray. `dir` must not be zero.
    #[inline(always)]
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        let a = dir.abs();
        let kz = if a.x > a.y {
            if a.x > a.z {
                0
            } else {
                2
            }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let sz = 1.0 / dir[kz] as f64;
        let perm = match (kx, ky, kz) {
            (1, 2, 0) => 0,
            (2, 1, 0) => 1,
            (2, 0, 1) => 2,
            (0, 2, 1) => 3,
            (0, 1, 2) => 4,
            _ => 5, // (1, 0, 2)
        };
        PreparedRay {
            perm,
            origin,
            dir,
            inv_dir: dir.recip(),
            sx: dir[kx] as f64 * sz,
            sy: dir[ky] as f64 * sz,
            sz,
        }
    }
}

/// Watertight ray/triangle intersection in `(t_min, t_max)`; both faces count.
///
/// The `f32` inputs are evaluated in `f64` (as fast as `f32` in scalar code): the edge
/// functions are then accurate to ~10⁻¹⁵ of the ray's distance to the vertices, so a hit is
/// reported only for rays that pass through the triangle up to that error. That bound is
/// what lets [`crate`] users predict exactly which rays can hit a triangle (the angular
/// rasteriser of `scene` relies on it). Rays whose edge functions are below the rounding
/// noise of their own evaluation — a triangle seen exactly edge-on, or a degenerate
/// (collinear) triangle — are reported as misses, so no hit can appear far from the triangle.
#[inline(always)]
pub fn intersect_triangle_watertight(
    r: &PreparedRay,
    p0: Vec3,
    p1: Vec3,
    p2: Vec3,
    t_min: f32,
    t_max: f32,
) -> Option<TriHit> {
    // The axis permutation as constants: coordinates are then read without indexing.
    match r.perm {
        0 => watertight::<1, 2, 0>(r, p0, p1, p2, t_min, t_max),
        1 => watertight::<2, 1, 0>(r, p0, p1, p2, t_min, t_max),
        2 => watertight::<2, 0, 1>(r, p0, p1, p2, t_min, t_max),
        3 => watertight::<0, 2, 1>(r, p0, p1, p2, t_min, t_max),
        4 => watertight::<0, 1, 2>(r, p0, p1, p2, t_min, t_max),
        _ => watertight::<1, 0, 2>(r, p0, p1, p2, t_min, t_max),
    }
}

#[inline(always)]
fn watertight<const KX: usize, const KY: usize, const KZ: usize>(
    r: &PreparedRay,
    p0: Vec3,
    p1: Vec3,
    p2: Vec3,
    t_min: f32,
    t_max: f32,
) -> Option<TriHit> {
    let (kx, ky, kz) = (KX, KY, KZ);
    let o = [r.origin.x as f64, r.origin.y as f64, r.origin.z as f64];
    // Differences of two f32 are exact in f64 unless their exponents differ by > 29.
    let rel = |p: Vec3| [p.x as f64 - o[0], p.y as f64 - o[1], p.z as f64 - o[2]];
    let (a, b, c) = (rel(p0), rel(p1), rel(p2));
    let ax = a[kx] - r.sx * a[kz];
    let ay = a[ky] - r.sy * a[kz];
    let bx = b[kx] - r.sx * b[kz];
    let by = b[ky] - r.sy * b[kz];
    let cx = c[kx] - r.sx * c[kz];
    let cy = c[ky] - r.sy * c[kz];
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    // Rounding noise of u + v + w: every sheared coordinate is within a few ulps of the
    // vertex's L1 norm, every product within a few ulps of its size.
    let n1 = |p: &[f64; 3]| p[0].abs() + p[1].abs() + p[2].abs();
    let (ma, mb, mc) = (n1(&a), n1(&b), n1(&c));
    let noise = 16.0 * f64::EPSILON * (ma * mb + mb * mc + mc * ma);
    if !(det.abs() > noise) {
        return None;
    }
    let az = r.sz * a[kz];
    let bz = r.sz * b[kz];
    let cz = r.sz * c[kz];
    let t_scaled = u * az + v * bz + w * cz;
    let inv = 1.0 / det;
    let t = (t_scaled * inv) as f32;
    if !(t > t_min && t < t_max) {
        return None;
    }
    Some(TriHit {
        t,
        u: (v * inv) as f32,
        v: (w * inv) as f32,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_centre_and_misses_outside() {
        let r = PreparedRay::new(Vec3::new(0.2, 0.2, -1.0), Vec3::Z);
        let h = intersect_triangle_watertight(&r, Vec3::ZERO, Vec3::X, Vec3::Y, 0.0, f32::INFINITY)
            .unwrap();
        assert!((h.t - 1.0).abs() < 1e-6);
        assert!((h.u - 0.2).abs() < 1e-6 && (h.v - 0.2).abs() < 1e-6);
        let r = PreparedRay::new(Vec3::new(0.7, 0.7, -1.0), Vec3::Z);
        assert!(intersect_triangle_watertight(
            &r,
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            0.0,
            f32::INFINITY
        )
        .is_none());
        // Behind the origin: no hit.
        let r = PreparedRay::new(Vec3::new(0.2, 0.2, 1.0), Vec3::Z);
        assert!(intersect_triangle_watertight(
            &r,
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            0.0,
            f32::INFINITY
        )
        .is_none());
    }

    /// Rays through a shared edge hit exactly one of two triangles forming a quad
    /// (or both, only when the ray passes exactly through the edge: never zero).
    #[test]
    fn shared_edge_never_leaks() {
        let p = [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.3),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, -0.2),
        ];
        let mut s = 12345u64;
        for _ in 0..200_000 {
            s = crate::mix64(s);
            let f = (s >> 11) as f32 / (1u64 << 53) as f32;
            // Points on the diagonal p0-p2, where the two triangles meet.
            let q = p[0] + (p[2] - p[0]) * f;
            let o = Vec3::new(0.37, -0.21, 5.0);
            let r = PreparedRay::new(o, q - o);
            let a =
                intersect_triangle_watertight(&r, p[0], p[1], p[2], 0.0, f32::INFINITY).is_some();
            let b =
                intersect_triangle_watertight(&r, p[0], p[2], p[3], 0.0, f32::INFINITY).is_some();
            assert!(a || b, "ray leaked through the shared edge at f={f}");
        }
    }
}
