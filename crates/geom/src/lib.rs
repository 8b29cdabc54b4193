//! Geometry primitives shared by every bim2scan crate.
//!
//! World coordinates are `f64` ([`DVec3`]); the acceleration structure stores
//! triangles in `f32` relative to a local origin. This crate has no knowledge
//! of files, scanners or points.
//!
//! ```
//! use geom::{Aabb, DVec3};
//! let mut b = Aabb::empty();
//! b.grow(DVec3::new(1.0, 2.0, 3.0));
//! b.grow(DVec3::ZERO);
//! assert_eq!(b.extent(), DVec3::new(1.0, 2.0, 3.0));
//! ```
#![deny(missing_docs)]

pub use glam::{DMat3, DMat4, DQuat, DVec3, Vec3};

mod aabb;
pub mod analytic;
pub mod curved;
pub mod eigen;
mod mesh;
pub mod model;
pub mod named;
mod ray;
mod rng;

pub use aabb::Aabb;
pub use mesh::{box_corner, triangle_area, Mesh, BOX_FACES};
pub use model::{Element, Model};
pub use ray::{intersect_triangle_watertight, PreparedRay, TriHit};
pub use rng::{mix64, Rng};

/// Unit direction of a beam at head angle `head` (azimuth of the mirror plane, rad) and
/// mirror angle `mirror` (elevation within that plane; beyond ±90° the beam points to the
/// other side), Z up. Every ray of a scan grid is this direction rounded to `f32`, so the
/// simulator and the angular rasteriser of `scene` compute bit-identical rays.
#[inline]
pub fn direction_from_angles(head: f64, mirror: f64) -> DVec3 {
    let (sm, cm) = mirror.sin_cos();
    let (sh, ch) = head.sin_cos();
    DVec3::new(cm * ch, cm * sh, sm)
}

/// Builds an orthonormal basis `(t, b)` around the unit vector `n` (Duff et al. 2017).
pub fn orthonormal_basis(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// arccos of `x` in [0, 1] (clamped) to within 2·10⁻⁸ rad, without the libm call: the
/// polynomial of Abramowitz & Stegun 4.4.46, `√(1−x)·Σ aᵢxⁱ`. For incidence angles, which are
/// stored to 0.01° at best.
#[inline]
pub fn acos_unit(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    let p = -0.001_262_491_1;
    let p = p * x + 0.006_670_090_1;
    let p = p * x - 0.017_088_125_6;
    let p = p * x + 0.030_891_881_0;
    let p = p * x - 0.050_174_304_6;
    let p = p * x + 0.088_978_987_4;
    let p = p * x - 0.214_598_801_6;
    let p = p * x + 1.570_796_305_0;
    (1.0 - x).sqrt() * p
}

#[cfg(test)]
mod tests {
    #[test]
    fn acos_unit_is_within_its_bound() {
        let mut worst = 0.0f64;
        for i in 0..=1_000_000 {
            let x = i as f64 / 1e6;
            worst = worst.max((super::acos_unit(x) - x.acos()).abs());
        }
        assert!(worst < 2.5e-8, "{worst}");
        assert_eq!(super::acos_unit(1.0), 0.0);
        assert_eq!(super::acos_unit(2.0), 0.0);
        assert!((super::acos_unit(-1.0) - std::f64::consts::FRAC_PI_2).abs() < 2.5e-8);
    }

    use super::*;
    #[test]
    fn basis_is_orthonormal() {
        for n in [
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            -DVec3::Z,
            DVec3::new(1.0, -2.0, 0.3).normalize(),
        ] {
            let (t, b) = orthonormal_basis(n);
            assert!((t.length() - 1.0).abs() < 1e-12);
            assert!((b.length() - 1.0).abs() < 1e-12);
            assert!(t.dot(n).abs() < 1e-12 && b.dot(n).abs() < 1e-12 && t.dot(b).abs() < 1e-12);
        }
    }
}
