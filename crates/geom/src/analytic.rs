//! Exact curved surfaces: the surfaces IFC defines by circles, as patches of surfaces of
//! revolution, with exact ray intersection.
//!
//! Every circle-based surface a plant model uses is a surface of revolution: a straight
//! meridian gives a cylinder (parallel to the axis), a cone or an annulus (perpendicular),
//! a circular meridian gives a torus (elbows, swept disks along arcs, knuckles) or a sphere
//! (centre on the axis: spherical heads). A [`Patch`] is one such surface, bounded by its
//! meridian segment and an angular range about the axis.
//!
//! The tessellated mesh only finds candidates: a ray that hits a facet tagged with a patch
//! ([`tag_triangles`]) is intersected with the patch itself ([`Patch::intersect`]), so the
//! point lies on the true surface instead of on the facet (whose sagitta is up to the chord
//! tolerance).

use crate::{DMat4, DVec3, Mesh};
use glam::DVec2;
use std::f64::consts::TAU;

/// An orthonormal frame: the axis of revolution is `z` through `origin`, angles about it
/// are measured from `x` towards `y`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Point on the axis.
    pub origin: DVec3,
    /// Reference direction of angle 0 (unit, ⟂ `z`).
    pub x: DVec3,
    /// `z × x`.
    pub y: DVec3,
    /// Axis direction (unit).
    pub z: DVec3,
}

impl Frame {
    /// Frame with axis `z` through `origin`; `x_hint` is made orthogonal to it. `None` for a
    /// zero axis or a hint parallel to it.
    pub fn new(origin: DVec3, z: DVec3, x_hint: DVec3) -> Option<Frame> {
        let z = z.try_normalize()?;
        let x = (x_hint - z * x_hint.dot(z)).try_normalize()?;
        Some(Frame {
            origin,
            x,
            y: z.cross(x),
            z,
        })
    }

    fn local(&self, p: DVec3) -> DVec3 {
        let v = p - self.origin;
        DVec3::new(v.dot(self.x), v.dot(self.y), v.dot(self.z))
    }

    fn local_dir(&self, d: DVec3) -> DVec3 {
        DVec3::new(d.dot(self.x), d.dot(self.y), d.dot(self.z))
    }

    fn world_dir(&self, v: DVec3) -> DVec3 {
        self.x * v.x + self.y * v.y + self.z * v.z
    }

    /// The frame moved by the similarity `m` (rotation, translation, uniform scale); `None`
    /// when `m` is not one (a shear or a non-uniform scale does not keep circles circles).
    fn transformed(&self, m: &DMat4) -> Option<(Frame, f64)> {
        let s = similarity_scale(m)?;
        let f = Frame::new(
            m.transform_point3(self.origin),
            m.transform_vector3(self.z),
            m.transform_vector3(self.x),
        )?;
        // A reflection flips the angle direction; keep the frame right-handed and mirror y.
        let y = m.transform_vector3(self.y) / s;
        Some((Frame { y, ..f }, s))
    }
}

/// The uniform scale of `m` when its linear part is a scaled rotation or reflection.
pub fn similarity_scale(m: &DMat4) -> Option<f64> {
    let c = [
        m.x_axis.truncate(),
        m.y_axis.truncate(),
        m.z_axis.truncate(),
    ];
    let s = c[0].length();
    let tol = 1e-9 * s.max(1.0);
    let ortho =
        c[0].dot(c[1]).abs() < tol && c[0].dot(c[2]).abs() < tol && c[1].dot(c[2]).abs() < tol;
    let uniform = (c[1].length() - s).abs() < tol && (c[2].length() - s).abs() < tol;
    (s > 0.0 && s.is_finite() && ortho && uniform).then_some(s)
}

/// The generating curve of a patch in its meridian half-plane, coordinates `(ρ, h)`: ρ the
/// distance from the axis, h the height along it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Meridian {
    /// Segment from `a` to `b`: a cylinder (ρ constant), an annulus (h constant) or a cone.
    Line {
        /// Start point `(ρ, h)`.
        a: DVec2,
        /// End point `(ρ, h)`.
        b: DVec2,
    },
    /// Arc of the circle centred at `c` with radius `r`, from angle `a0` (measured from +ρ
    /// towards +h) sweeping `sweep` radians (negative: clockwise; ±2π: the whole circle): a
    /// torus, or a sphere when the centre lies on the axis.
    Arc {
        /// Centre `(ρ, h)`.
        c: DVec2,
        /// Radius.
        r: f64,
        /// Start angle.
        a0: f64,
        /// Signed angular extent.
        sweep: f64,
    },
}

/// What kind of surface a patch is (for reports).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum SurfaceKind {
    /// Straight meridian parallel to the axis.
    Cylinder,
    /// Slanted straight meridian.
    Cone,
    /// Straight meridian perpendicular to the axis (a flat ring or disk).
    Annulus,
    /// Circular meridian centred on the axis.
    Sphere,
    /// Circular meridian off the axis.
    Torus,
}

/// One bounded surface of revolution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Patch {
    /// Axis and angle reference.
    pub frame: Frame,
    /// Generating curve.
    pub meridian: Meridian,
    /// Start angle about the axis (from `frame.x` towards `frame.y`).
    pub phi0: f64,
    /// Angular extent about the axis, > 0; `TAU` for a full revolution.
    pub phi_sweep: f64,
}

/// A ray's hit on a patch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    /// Ray parameter.
    pub t: f64,
    /// Unit surface normal (sign arbitrary).
    pub normal: DVec3,
}

/// Relative and absolute tolerance for "on the patch's region" tests.
const REGION_TOL: f64 = 1e-7;

impl Patch {
    /// Full-revolution patch.
    pub fn full(frame: Frame, meridian: Meridian) -> Patch {
        Patch {
            frame,
            meridian,
            phi0: 0.0,
            phi_sweep: TAU,
        }
    }

    /// Full cylinder of `radius` around the axis from `origin` along `axis` for `length`.
    pub fn cylinder(origin: DVec3, axis: DVec3, radius: f64, length: f64) -> Option<Patch> {
        let frame = Frame::new(origin, axis, crate::model::any_perpendicular(axis))?;
        let (a, b) = (DVec2::new(radius, 0.0), DVec2::new(radius, length));
        Some(Patch::full(frame, Meridian::Line { a, b }))
    }

    /// Torus part: tube of radius `minor` around the circle of radius `major` about `frame`'s
    /// axis, from angle `phi0` sweeping `phi_sweep`.
    pub fn torus(frame: Frame, major: f64, minor: f64, phi0: f64, phi_sweep: f64) -> Patch {
        Patch {
            frame,
            meridian: Meridian::Arc {
                c: DVec2::new(major, 0.0),
                r: minor,
                a0: 0.0,
                sweep: TAU,
            },
            phi0,
            phi_sweep,
        }
    }

    /// The surface's kind.
    pub fn kind(&self) -> SurfaceKind {
        match self.meridian {
            Meridian::Line { a, b } => {
                let d = b - a;
                let tol = 1e-9 * d.length();
                if d.x.abs() <= tol {
                    SurfaceKind::Cylinder
                } else if d.y.abs() <= tol {
                    SurfaceKind::Annulus
                } else {
                    SurfaceKind::Cone
                }
            }
            Meridian::Arc { c, r, .. } if c.x.abs() <= 1e-9 * r => SurfaceKind::Sphere,
            Meridian::Arc { .. } => SurfaceKind::Torus,
        }
    }

    /// Typical size of the patch (for tolerances).
    fn size(&self) -> f64 {
        match self.meridian {
            Meridian::Line { a, b } => a.length().max(b.length()).max((b - a).length()),
            Meridian::Arc { c, r, .. } => c.length() + r,
        }
    }

    /// Meridian coordinates `(ρ, h)` and angle φ of world point `p`.
    fn meridian_coords(&self, p: DVec3) -> (DVec2, f64, DVec3) {
        let l = self.frame.local(p);
        let rho = (l.x * l.x + l.y * l.y).sqrt();
        (DVec2::new(rho, l.z), l.y.atan2(l.x), l)
    }

    /// Signed distance in the meridian plane from `q` to the meridian's full curve (the
    /// infinite line or the whole circle), and its gradient there.
    fn meridian_distance(&self, q: DVec2) -> (f64, DVec2) {
        match self.meridian {
            Meridian::Line { a, b } => {
                let u = (b - a).normalize_or_zero();
                let n = DVec2::new(-u.y, u.x);
                (n.dot(q - a), n)
            }
            Meridian::Arc { c, r, .. } => {
                let v = q - c;
                let len = v.length();
                let g = if len > 0.0 { v / len } else { DVec2::X };
                (len - r, g)
            }
        }
    }

    /// How far (metres, approximately) `q`, φ lies outside the patch's bounded region.
    fn region_excess(&self, q: DVec2, phi: f64) -> f64 {
        let along = match self.meridian {
            Meridian::Line { a, b } => {
                let d = b - a;
                let len = d.length();
                if len == 0.0 {
                    return f64::INFINITY;
                }
                let s = (q - a).dot(d) / len;
                (-s).max(s - len).max(0.0)
            }
            Meridian::Arc { c, r, a0, sweep } => {
                let v = q - c;
                r * angle_outside(v.y.atan2(v.x), a0, sweep)
            }
        };
        let around = q.x * angle_outside(phi, self.phi0, self.phi_sweep);
        along.max(around)
    }

    /// Distance from `p` to the patch (exact inside its region; outside it the distance to
    /// the full surface combined with how far the point lies beyond the region's border).
    pub fn distance(&self, p: DVec3) -> f64 {
        let (q, phi, _) = self.meridian_coords(p);
        let (g, _) = self.meridian_distance(q);
        g.hypot(self.region_excess(q, phi))
    }

    /// `g(t) = G(o + t·d)` (signed meridian distance along the ray) and `dg/dt`.
    fn along_ray(&self, o: DVec3, d: DVec3, t: f64) -> (f64, f64) {
        let (q, _, l) = self.meridian_coords(o + d * t);
        let (g, m) = self.meridian_distance(q);
        let dl = self.frame.local_dir(d);
        let drho = if q.x > 0.0 {
            (l.x * dl.x + l.y * dl.y) / q.x
        } else {
            0.0
        };
        (g, m.x * drho + m.y * dl.z)
    }

    /// Unit normal of the patch's surface at world point `p`.
    pub fn normal_at(&self, p: DVec3) -> DVec3 {
        let (q, _, l) = self.meridian_coords(p);
        let (_, m) = self.meridian_distance(q);
        let radial = if q.x > 0.0 {
            DVec3::new(l.x / q.x, l.y / q.x, 0.0)
        } else {
            DVec3::ZERO
        };
        self.frame
            .world_dir(radial * m.x + DVec3::Z * m.y)
            .normalize_or_zero()
    }

    /// The hit of the ray `o + t·d` with the patch nearest to `t0` within `t0 ± window`, on
    /// the patch's bounded region. Newton's method on the signed meridian distance (a true
    /// distance, so steps are well scaled) from `t0`, with a bracketing search for grazing
    /// rays where Newton does not settle.
    pub fn intersect(&self, o: DVec3, d: DVec3, t0: f64, window: f64) -> Option<SurfaceHit> {
        let t = self
            .newton(o, d, t0, window)
            .or_else(|| self.bracket(o, d, t0, window))?;
        let p = o + d * t;
        let (q, phi, _) = self.meridian_coords(p);
        let tol = REGION_TOL * self.size().max(1.0);
        (self.region_excess(q, phi) <= tol).then(|| SurfaceHit {
            t,
            normal: self.normal_at(p),
        })
    }

    fn newton(&self, o: DVec3, d: DVec3, t0: f64, window: f64) -> Option<f64> {
        let tol = 1e-12 * self.size().max(1.0);
        let mut t = t0;
        for _ in 0..16 {
            let (g, dg) = self.along_ray(o, d, t);
            if g.abs() <= tol {
                return ((t - t0).abs() <= window).then_some(t);
            }
            if dg.abs() < 1e-3 {
                return None;
            }
            t -= g / dg;
            if (t - t0).abs() > window {
                return None;
            }
        }
        None
    }

    fn bracket(&self, o: DVec3, d: DVec3, t0: f64, window: f64) -> Option<f64> {
        const STEPS: i32 = 32;
        let g = |t: f64| self.along_ray(o, d, t).0;
        let mut best: Option<(f64, f64)> = None; // (lo, hi) of the bracket nearest to t0
        let step = window / STEPS as f64;
        for k in -STEPS..STEPS {
            let (a, b) = (t0 + k as f64 * step, t0 + (k + 1) as f64 * step);
            if g(a) * g(b) <= 0.0 {
                let dist = (a - t0).abs().min((b - t0).abs());
                if best.is_none_or(|(lo, hi)| dist < (lo - t0).abs().min((hi - t0).abs())) {
                    best = Some((a, b));
                }
            }
        }
        let (mut lo, mut hi) = best?;
        let mut glo = g(lo);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            let gm = g(mid);
            if (gm <= 0.0) == (glo <= 0.0) {
                lo = mid;
                glo = gm;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    }

    /// True when the triangle lies on the patch: its corners on the surface and inside the
    /// region within `tol`, and its facet normal close to the surface normal (so a cap whose
    /// corners all sit on a cylinder's rim is not taken for the cylinder).
    pub fn holds_triangle(&self, tri: &[DVec3; 3], tol: f64) -> bool {
        for &p in tri {
            let (q, phi, _) = self.meridian_coords(p);
            if self.meridian_distance(q).0.abs() > tol || self.region_excess(q, phi) > tol {
                return false;
            }
        }
        let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize_or_zero();
        let c = (tri[0] + tri[1] + tri[2]) / 3.0;
        n.dot(self.normal_at(c)).abs() > 0.7
    }

    /// The patch moved by the similarity `m`; `None` when `m` is not a similarity.
    pub fn transformed(&self, m: &DMat4) -> Option<Patch> {
        let (frame, s) = self.frame.transformed(m)?;
        let meridian = match self.meridian {
            Meridian::Line { a, b } => Meridian::Line { a: a * s, b: b * s },
            Meridian::Arc { c, r, a0, sweep } => Meridian::Arc {
                c: c * s,
                r: r * s,
                a0,
                sweep,
            },
        };
        Some(Patch {
            frame,
            meridian,
            ..*self
        })
    }
}

/// How far (radians) angle `a` lies outside the range `a0 + [0, sweep]` (sweep may be
/// negative); 0 inside. Full turns cover everything.
fn angle_outside(a: f64, a0: f64, sweep: f64) -> f64 {
    if sweep.abs() >= TAU - 1e-12 {
        return 0.0;
    }
    let (start, len) = if sweep >= 0.0 {
        (a0, sweep)
    } else {
        (a0 + sweep, -sweep)
    };
    let rel = (a - start).rem_euclid(TAU);
    if rel <= len {
        0.0
    } else {
        (rel - len).min(TAU - rel)
    }
}

/// No patch holds the triangle.
pub const NO_PATCH: u32 = u32::MAX;

/// The patch of each triangle of `mesh` (index into `patches`, or [`NO_PATCH`]): the first
/// patch that holds it. `tol` bounds how far corners may lie off a surface (the importer's
/// coordinate precision).
pub fn tag_triangles(mesh: &Mesh, patches: &[Patch], tol: f64) -> Vec<u32> {
    (0..mesh.triangle_count())
        .map(|i| {
            let t = mesh.triangle(i);
            patches
                .iter()
                .position(|p| p.holds_triangle(&t, tol))
                .map_or(NO_PATCH, |k| k as u32)
        })
        .collect()
}

/// Distance from `p` to the nearest of `patches` (infinity for none).
pub fn distance_to_patches(patches: &[Patch], p: DVec3) -> f64 {
    patches
        .iter()
        .map(|s| s.distance(p))
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn ray_hits(p: &Patch, o: DVec3, d: DVec3, t0: f64) -> Option<f64> {
        p.intersect(o, d.normalize(), t0, 1.0).map(|h| h.t)
    }

    #[test]
    fn cylinder_hit_is_the_closed_form_root() {
        let c = Patch::cylinder(DVec3::ZERO, DVec3::Z, 0.3, 2.0).unwrap();
        // Ray from (3, 0.1, 1) towards -x: hits x = sqrt(0.09 - 0.01).
        let o = DVec3::new(3.0, 0.1, 1.0);
        let t = ray_hits(&c, o, -DVec3::X, 2.72).unwrap();
        assert!((t - (3.0 - 0.08f64.sqrt())).abs() < 1e-12, "{t}");
        // Beyond the length: no hit on the bounded patch.
        assert!(ray_hits(&c, DVec3::new(3.0, 0.0, 2.5), -DVec3::X, 2.7).is_none());
        assert_eq!(c.kind(), SurfaceKind::Cylinder);
    }

    #[test]
    fn torus_hit_lies_on_the_tube() {
        let f = Frame::new(DVec3::new(1.0, 2.0, 3.0), DVec3::Z, DVec3::X).unwrap();
        let t = Patch::torus(f, 1.0, 0.2, 0.0, FRAC_PI_2);
        assert_eq!(t.kind(), SurfaceKind::Torus);
        // A ray down onto the tube at 45°: closed form z = 3 + 0.2.
        let a = PI / 4.0;
        let top = f.origin + DVec3::new(a.cos(), a.sin(), 0.0);
        let o = top + DVec3::new(0.0, 0.0, 5.0);
        let h = t.intersect(o, -DVec3::Z, 4.81, 0.5).unwrap();
        assert!((h.t - 4.8).abs() < 1e-12, "{}", h.t);
        assert!(h.normal.dot(DVec3::Z).abs() > 1.0 - 1e-12);
        // Oblique rays: the hit point is on the torus (implicit equation).
        for k in 0..50 {
            let phi = 0.05 + 1.4 * k as f64 / 50.0;
            let aim = f.origin + 1.0 * DVec3::new(phi.cos(), phi.sin(), 0.0);
            let o = aim + DVec3::new(0.3, -2.0, 1.5) * (1.0 + k as f64 * 0.01);
            let d = (aim - o).normalize();
            let t0 = (aim - o).length() - 0.2;
            if let Some(h) = t.intersect(o, d, t0, 0.3) {
                let l = o + d * h.t - f.origin;
                let rho = l.truncate().length();
                let err = ((rho - 1.0).powi(2) + l.z * l.z).sqrt() - 0.2;
                assert!(err.abs() < 1e-10, "{err}");
            }
        }
        // Outside the swept angle: nothing.
        let back = f.origin + DVec3::new(-1.0, 0.0, 5.0);
        assert!(t.intersect(back, -DVec3::Z, 4.8, 0.5).is_none());
    }

    #[test]
    fn sphere_and_cone_and_annulus() {
        let f = Frame::new(DVec3::ZERO, DVec3::Z, DVec3::X).unwrap();
        let s = Patch::full(
            f,
            Meridian::Arc {
                c: DVec2::ZERO,
                r: 2.0,
                a0: 0.0,
                sweep: FRAC_PI_2,
            },
        );
        assert_eq!(s.kind(), SurfaceKind::Sphere);
        let d = DVec3::new(-1.0, -1.0, -1.0).normalize();
        let h = s
            .intersect(DVec3::splat(5.0), d, 75f64.sqrt() - 2.1, 0.5)
            .unwrap();
        assert!((h.t - (75f64.sqrt() - 2.0)).abs() < 1e-12);
        // Lower hemisphere is outside the meridian arc.
        assert!(s
            .intersect(DVec3::new(0.0, 0.0, -5.0), DVec3::Z, 3.0, 0.5)
            .is_none());
        let cone = Patch::full(
            f,
            Meridian::Line {
                a: DVec2::new(1.0, 0.0),
                b: DVec2::new(0.0, 1.0),
            },
        );
        assert_eq!(cone.kind(), SurfaceKind::Cone);
        let h = cone
            .intersect(DVec3::new(5.0, 0.0, 0.5), -DVec3::X, 4.4, 0.5)
            .unwrap();
        assert!((h.t - 4.5).abs() < 1e-12);
        let ann = Patch::full(
            f,
            Meridian::Line {
                a: DVec2::new(0.5, 1.0),
                b: DVec2::new(1.0, 1.0),
            },
        );
        assert_eq!(ann.kind(), SurfaceKind::Annulus);
        assert!(ann
            .intersect(DVec3::new(0.7, 0.0, 3.0), -DVec3::Z, 2.0, 0.5)
            .is_some());
        assert!(ann
            .intersect(DVec3::new(0.2, 0.0, 3.0), -DVec3::Z, 2.0, 0.5)
            .is_none());
    }

    #[test]
    fn tagging_keeps_caps_off_the_cylinder() {
        let c = Patch::cylinder(DVec3::ZERO, DVec3::Z, 0.5, 1.0).unwrap();
        let n = 16;
        let ring = |k: usize, z: f64| {
            let a = TAU * k as f64 / n as f64;
            DVec3::new(0.5 * a.cos(), 0.5 * a.sin(), z)
        };
        let mut m = Mesh::default();
        for k in 0..n {
            m.push_triangle([ring(k, 0.0), ring(k + 1, 0.0), ring(k + 1, 1.0)]);
            // Cap fan whose corners all lie on the rim.
            if k > 1 {
                m.push_triangle([ring(0, 1.0), ring(k - 1, 1.0), ring(k, 1.0)]);
            }
        }
        let tags = tag_triangles(&m, &[c], 1e-9);
        let side = tags.iter().filter(|&&t| t == 0).count();
        assert_eq!(side, n);
        assert_eq!(tags.len() - side, n - 2);
    }

    #[test]
    fn similarity_transform_moves_the_surface() {
        let c = Patch::cylinder(DVec3::ZERO, DVec3::Z, 0.5, 1.0).unwrap();
        let m = DMat4::from_scale_rotation_translation(
            DVec3::splat(2.0),
            glam::DQuat::from_rotation_x(0.7),
            DVec3::new(1.0, 2.0, 3.0),
        );
        let c2 = c.transformed(&m).unwrap();
        let p = DVec3::new(0.5, 0.0, 0.3);
        assert!(c2.distance(m.transform_point3(p)) < 1e-12);
        let shear = DMat4::from_scale(DVec3::new(1.0, 2.0, 1.0));
        assert!(c.transformed(&shear).is_none());
        // A mirror keeps the surface too.
        let mirror = DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0));
        let c3 = c.transformed(&mirror).unwrap();
        assert!(c3.distance(DVec3::new(-0.5, 0.0, 0.3)) < 1e-12);
    }
}
