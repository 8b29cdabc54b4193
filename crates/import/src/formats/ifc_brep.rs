//! `IfcAdvancedBrep` faces trimmed by their bounds (issue 17, pattern 4).
//!
//! The kernel tessellates a B-spline face over its surface's whole knot domain and a surface
//! of revolution over its profile's whole length, ignoring the face's bounds. Where every face
//! of a B-rep is one we read (planes, B-spline surfaces, rational or not, surfaces of
//! revolution; edges on polylines, lines, circles and B-spline curves), we tessellate it
//! ourselves in its surface's parameter space and hand the kernel the result as an
//! `IfcTriangulatedFaceSet` with the B-rep's id:
//! - each bound's edges are sampled in 3D and projected to (u, v) (closed form for planes and
//!   revolutions, Gauss–Newton for B-splines), and unwrapped across a revolution's seam;
//! - the trimmed region (even-odd over the bounds, so inner bounds are holes) is triangulated
//!   by a constrained Delaunay triangulation (spade) of the bounds and a grid of interior
//!   points fine enough for the chord tolerance;
//! - the vertices are mapped back through the surface, the triangles turned to the face's
//!   side.
//!
//! B-reps with any other surface or edge curve stay with the kernel.

use super::ifc_rewrite::{axis2_placement, coords, entity, is, ref_at, Rewrites};
use super::ifc_sweep::{bspline_points, curve_points, de_boor_homogeneous, knot_vector};
use glam::{DMat4, DVec2, DVec3};
use ifc_lite_core::{DecodedEntity, EntityDecoder};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
use std::f64::consts::TAU;

/// Rewrites the `IfcAdvancedBrep` `id` into a triangulated face set when it has a curved face
/// the kernel would not trim and every face is one we read. `tolerance`: chord tolerance in
/// file units. Returns whether it did.
pub(crate) fn rewrite(dec: &mut EntityDecoder, id: u32, tolerance: f64, rw: &mut Rewrites) -> bool {
    let Some((vertices, triangles)) = brep(dec, id, tolerance) else {
        return false;
    };
    rw.replace_with_face_set(id, DMat4::IDENTITY, &vertices, &triangles);
    true
}

/// Vertices and triangles of all the B-rep's faces.
type FaceSet = (Vec<DVec3>, Vec<[u32; 3]>);

fn brep(dec: &mut EntityDecoder, id: u32, tolerance: f64) -> Option<FaceSet> {
    let b = entity(dec, id)?;
    if !is(&b, "IfcAdvancedBrep") {
        return None;
    }
    let shell = entity(dec, ref_at(&b, 0)?)?;
    let faces = shell.get_refs(0)?;
    let mut surfaces = Vec::with_capacity(faces.len());
    for &f in &faces {
        let face = entity(dec, f)?;
        if !is(&face, "IfcAdvancedFace") {
            return None;
        }
        surfaces.push((face.clone(), Surface::read(dec, ref_at(&face, 1)?)?));
    }
    if !surfaces.iter().any(|(_, s)| s.is_curved()) {
        return None;
    }
    let mut out: FaceSet = (vec![], vec![]);
    for (face, surface) in &surfaces {
        let same_sense = face.get(2).and_then(|a| a.as_bool()).unwrap_or(true);
        let loops = face_loops(dec, face, tolerance)?;
        tessellate(surface, &loops, same_sense, tolerance, &mut out)?;
    }
    (!out.1.is_empty()).then_some(out)
}

/// A face's surface, evaluated at (u, v).
enum Surface {
    /// u, v along the plane's x and y from its origin.
    Plane(DMat4),
    /// A (rational) B-spline surface.
    BSpline(BSplineSurface),
    /// u: the angle about the axis (radians); v: the profile polyline's parameter (vertex
    /// index plus fraction).
    Revolution(Revolution),
}

impl Surface {
    fn read(dec: &mut EntityDecoder, id: u32) -> Option<Surface> {
        let s = entity(dec, id)?;
        let name = s.ifc_type.name().to_ascii_uppercase();
        match name.as_str() {
            "IFCPLANE" => Some(Surface::Plane(axis2_placement(dec, ref_at(&s, 0)?)?)),
            "IFCBSPLINESURFACEWITHKNOTS" | "IFCRATIONALBSPLINESURFACEWITHKNOTS" => {
                BSplineSurface::read(dec, &s).map(Surface::BSpline)
            }
            "IFCSURFACEOFREVOLUTION" => Revolution::read(dec, &s).map(Surface::Revolution),
            _ => None,
        }
    }
    fn is_curved(&self) -> bool {
        !matches!(self, Surface::Plane(_))
    }
    fn eval(&self, uv: DVec2) -> DVec3 {
        match self {
            Surface::Plane(m) => m.transform_point3(DVec3::new(uv.x, uv.y, 0.0)),
            Surface::BSpline(b) => b.eval(uv),
            Surface::Revolution(r) => r.eval(uv),
        }
    }
    /// (u, v) of `p` on the surface (its nearest point), near `near` where given.
    fn invert(&self, p: DVec3, near: Option<DVec2>) -> DVec2 {
        match self {
            Surface::Plane(m) => {
                let l = m.inverse().transform_point3(p);
                DVec2::new(l.x, l.y)
            }
            Surface::BSpline(b) => b.invert(p, near),
            Surface::Revolution(r) => r.invert(p),
        }
    }
    /// The period in u (revolutions).
    fn u_period(&self) -> Option<f64> {
        matches!(self, Surface::Revolution(_)).then_some(TAU)
    }
    /// Grid steps in (u, v) whose chords stay within `tolerance` over `lo`..`hi`.
    fn steps(&self, lo: DVec2, hi: DVec2, tolerance: f64) -> DVec2 {
        match self {
            Surface::Plane(_) => hi - lo,
            Surface::Revolution(r) => DVec2::new(
                r.angle_step(tolerance),
                1.0, // the profile's own vertices
            ),
            Surface::BSpline(_) => {
                let span = hi - lo;
                // A twisted patch (a hyperbolic paraboloid) has straight iso-lines but curves
                // across its cells: both directions are refined for that too.
                let twist = self.twist_segments(lo, hi, tolerance);
                let nu = self.segments(lo, hi, true, tolerance).max(twist);
                let nv = self.segments(lo, hi, false, tolerance).max(twist);
                DVec2::new(span.x / nu as f64, span.y / nv as f64)
            }
        }
    }
    /// Segments per direction for cells whose triangles stay within `tolerance` of the
    /// surface at their centres: the largest deviation of 8 × 8 cells, which falls with the
    /// square of the refinement.
    fn twist_segments(&self, lo: DVec2, hi: DVec2, tolerance: f64) -> usize {
        let at = |a: f64, b: f64| self.eval(lo + (hi - lo) * DVec2::new(a, b));
        let mut worst: f64 = 0.0;
        for i in 0..8 {
            for j in 0..8 {
                let (a0, a1) = (i as f64 / 8.0, (i + 1) as f64 / 8.0);
                let (b0, b1) = (j as f64 / 8.0, (j + 1) as f64 / 8.0);
                let centre = at(0.5 * (a0 + a1), 0.5 * (b0 + b1));
                // A cell becomes two triangles split along a diagonal: the diagonal's midpoint
                // against the surface.
                for (p, q) in [(at(a0, b0), at(a1, b1)), (at(a1, b0), at(a0, b1))] {
                    worst = worst.max((centre - 0.5 * (p + q)).length());
                }
            }
        }
        ((8.0 * (worst / tolerance).sqrt()).ceil() as usize).clamp(1, 256)
    }

    /// Segments along u (`along_u`) or v for chords within `tolerance`: the sagitta of 8
    /// segments, measured on three lines across the range, scaled as the square root.
    fn segments(&self, lo: DVec2, hi: DVec2, along_u: bool, tolerance: f64) -> usize {
        let at = |s: f64, t: f64| {
            let (a, b) = if along_u { (s, t) } else { (t, s) };
            self.eval(DVec2::new(
                lo.x + (hi.x - lo.x) * a,
                lo.y + (hi.y - lo.y) * b,
            ))
        };
        let mut sagitta: f64 = 0.0;
        for t in [0.0, 0.5, 1.0] {
            for k in 0..8 {
                let (s0, s1) = (k as f64 / 8.0, (k + 1) as f64 / 8.0);
                let (a, b, m) = (at(s0, t), at(s1, t), at(0.5 * (s0 + s1), t));
                sagitta = sagitta.max((m - 0.5 * (a + b)).length());
            }
        }
        ((8.0 * (sagitta / tolerance).sqrt()).ceil() as usize).clamp(1, 256)
    }
}

/// A tensor-product (rational) B-spline surface.
struct BSplineSurface {
    degree: [usize; 2],
    /// Control points, row-major: `u` index major.
    control: Vec<Vec<DVec3>>,
    weights: Vec<Vec<f64>>,
    knots: [Vec<f64>; 2],
    /// A coarse grid of (uv, point) for the inversion's first guess.
    samples: Vec<(DVec2, DVec3)>,
}

impl BSplineSurface {
    fn read(dec: &mut EntityDecoder, s: &DecodedEntity) -> Option<BSplineSurface> {
        let degree = [s.get_float(0)? as usize, s.get_float(1)? as usize];
        let mut control = vec![];
        for row in s.get_list(2)? {
            let mut r = vec![];
            for p in row.as_list()? {
                r.push(coords(dec, p.as_entity_ref()?)?);
            }
            control.push(r);
        }
        let floats = |i: usize| -> Option<Vec<f64>> {
            s.get_list(i)?.iter().map(|v| v.as_float()).collect()
        };
        let (nu, nv) = (control.len(), control.first()?.len());
        if !(degree[0] >= 1 && degree[1] >= 1 && nu > degree[0] && nv > degree[1]) {
            return None;
        }
        let knots = [
            knot_vector(&floats(7)?, &floats(9)?, nu + degree[0] + 1)?,
            knot_vector(&floats(8)?, &floats(10)?, nv + degree[1] + 1)?,
        ];
        let weights = if s
            .ifc_type
            .name()
            .to_ascii_uppercase()
            .starts_with("IFCRATIONAL")
        {
            let mut w = vec![];
            for row in s.get_list(12)? {
                w.push(
                    row.as_list()?
                        .iter()
                        .map(|v| v.as_float())
                        .collect::<Option<Vec<f64>>>()?,
                );
            }
            w
        } else {
            vec![vec![1.0; nv]; nu]
        };
        let ok = control.iter().all(|r| r.len() == nv)
            && weights.len() == nu
            && weights
                .iter()
                .all(|r| r.len() == nv && r.iter().all(|w| *w > 0.0));
        if !ok {
            return None;
        }
        let mut b = BSplineSurface {
            degree,
            control,
            weights,
            knots,
            samples: vec![],
        };
        let (lo, hi) = b.domain();
        for i in 0..=16 {
            for j in 0..=16 {
                let uv = lo + (hi - lo) * DVec2::new(i as f64, j as f64) / 16.0;
                b.samples.push((uv, b.eval(uv)));
            }
        }
        Some(b)
    }
    fn domain(&self) -> (DVec2, DVec2) {
        let [p, q] = self.degree;
        let (nu, nv) = (self.control.len(), self.control[0].len());
        (
            DVec2::new(self.knots[0][p], self.knots[1][q]),
            DVec2::new(self.knots[0][nu], self.knots[1][nv]),
        )
    }
    fn span(knots: &[f64], degree: usize, n: usize, t: f64) -> usize {
        let mut s = degree;
        while s + 1 < n && knots[s + 1] <= t {
            s += 1;
        }
        s
    }
    fn eval(&self, uv: DVec2) -> DVec3 {
        let (lo, hi) = self.domain();
        let uv = uv.clamp(lo, hi);
        let [p, q] = self.degree;
        let (nu, nv) = (self.control.len(), self.control[0].len());
        let su = Self::span(&self.knots[0], p, nu, uv.x);
        let sv = Self::span(&self.knots[1], q, nv, uv.y);
        // Along v in each of the p + 1 rows that matter, then along u, all homogeneous.
        let rows: Vec<(DVec3, f64)> = (su - p..=su)
            .map(|i| {
                let (c, w) = (&self.control[i], &self.weights[i]);
                de_boor_homogeneous(q, &self.knots[1], |j| (c[j] * w[j], w[j]), sv, uv.y)
            })
            .collect();
        let (point, weight) =
            de_boor_homogeneous(p, &self.knots[0], |i| rows[i + p - su], su, uv.x);
        point / weight
    }
    fn invert(&self, p: DVec3, near: Option<DVec2>) -> DVec2 {
        let (lo, hi) = self.domain();
        let mut uv = near.unwrap_or_else(|| {
            self.samples
                .iter()
                .min_by(|a, b| {
                    (a.1 - p)
                        .length_squared()
                        .total_cmp(&(b.1 - p).length_squared())
                })
                .map_or(lo, |s| s.0)
        });
        let h = (hi - lo) * 1e-6;
        for _ in 0..20 {
            let s = self.eval(uv);
            // Differences into the domain (the surface is clamped outside it).
            let hx = if uv.x + h.x > hi.x { -h.x } else { h.x };
            let hy = if uv.y + h.y > hi.y { -h.y } else { h.y };
            let du = (self.eval(uv + DVec2::new(hx, 0.0)) - s) / hx;
            let dv = (self.eval(uv + DVec2::new(0.0, hy)) - s) / hy;
            let r = p - s;
            let (a, b, c) = (du.dot(du), du.dot(dv), dv.dot(dv));
            let det = a * c - b * b;
            if !(det.abs() > 1e-300) {
                break;
            }
            let (gu, gv) = (du.dot(r), dv.dot(r));
            let step = DVec2::new((c * gu - b * gv) / det, (a * gv - b * gu) / det);
            uv = (uv + step).clamp(lo, hi);
            if step.abs().cmple((hi - lo) * 1e-12).all() {
                break;
            }
        }
        uv
    }
}

/// An `IfcSurfaceOfRevolution`: its profile (a polyline in the file's frame) about an axis.
struct Revolution {
    origin: DVec3,
    /// Axis, then two directions across it.
    axis: DVec3,
    x: DVec3,
    y: DVec3,
    profile: Vec<DVec3>,
    /// Each profile vertex as (height along the axis, distance from it).
    profile_hr: Vec<DVec2>,
    /// The profile's angle about the axis (at its farthest vertex).
    profile_angle: f64,
}

impl Revolution {
    fn read(dec: &mut EntityDecoder, s: &DecodedEntity) -> Option<Revolution> {
        let swept = entity(dec, ref_at(s, 0)?)?;
        let curve = if is(&swept, "IfcArbitraryOpenProfileDef") {
            entity(dec, ref_at(&swept, 2)?)?
        } else {
            return None;
        };
        let mut profile = sample_curve(dec, &curve)?;
        let frame = match s.get(1) {
            Some(a) if !a.is_null() => axis2_placement(dec, a.as_entity_ref()?)?,
            _ => DMat4::IDENTITY,
        };
        let ax = entity(dec, ref_at(s, 2)?)?;
        if !is(&ax, "IfcAxis1Placement") {
            return None;
        }
        let origin = frame.transform_point3(coords(dec, ref_at(&ax, 0)?)?);
        let axis = match ref_at(&ax, 1) {
            Some(d) => coords(dec, d)?,
            None => DVec3::Z,
        };
        let axis = frame.transform_vector3(axis).try_normalize()?;
        for p in &mut profile {
            *p = frame.transform_point3(*p);
        }
        let reference = if axis.x.abs() < 0.9 {
            DVec3::X
        } else {
            DVec3::Y
        };
        let x = (reference - axis * reference.dot(axis)).normalize();
        let y = axis.cross(x);
        let mut r = Revolution {
            origin,
            axis,
            x,
            y,
            profile_hr: vec![],
            profile,
            profile_angle: 0.0,
        };
        let cyl: Vec<(f64, f64, f64)> = r.profile.iter().map(|&p| r.cylindrical(p)).collect();
        r.profile_hr = cyl.iter().map(|c| DVec2::new(c.0, c.1)).collect();
        let far = cyl.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
        if !(far.1 > 0.0) {
            return None;
        }
        r.profile_angle = far.2;
        // The profile must lie in one half-plane through the axis.
        let tilt = cyl
            .iter()
            .filter(|c| c.1 > 1e-9 * far.1)
            .map(|c| wrap(c.2 - far.2).abs())
            .fold(0.0, f64::max);
        (tilt < 1e-6).then_some(r)
    }
    /// (height along the axis, distance from it, angle about it) of `p`.
    fn cylindrical(&self, p: DVec3) -> (f64, f64, f64) {
        let d = p - self.origin;
        let h = d.dot(self.axis);
        let radial = d - self.axis * h;
        (
            h,
            radial.length(),
            radial.dot(self.y).atan2(radial.dot(self.x)),
        )
    }
    fn profile_at(&self, v: f64) -> DVec3 {
        let n = self.profile.len();
        let v = v.clamp(0.0, (n - 1) as f64);
        let i = (v.floor() as usize).min(n - 2);
        self.profile[i].lerp(self.profile[i + 1], v - i as f64)
    }
    fn eval(&self, uv: DVec2) -> DVec3 {
        let p = self.profile_at(uv.y) - self.origin;
        let rot = glam::DQuat::from_axis_angle(self.axis, uv.x);
        self.origin + rot * p
    }
    fn invert(&self, p: DVec3) -> DVec2 {
        let (h, r, angle) = self.cylindrical(p);
        let q = DVec2::new(h, r);
        let mut best = (f64::INFINITY, 0.0);
        for i in 0..self.profile_hr.len() - 1 {
            let (a, b) = (self.profile_hr[i], self.profile_hr[i + 1]);
            let ab = b - a;
            let t = if ab.length_squared() > 0.0 {
                ((q - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (a + ab * t - q).length_squared();
            if d < best.0 {
                best = (d, i as f64 + t);
            }
        }
        let theta = if r > 0.0 {
            wrap(angle - self.profile_angle)
        } else {
            0.0
        };
        DVec2::new(theta, best.1)
    }
    /// The angle whose chord at the largest radius stays within `tolerance`.
    fn angle_step(&self, tolerance: f64) -> f64 {
        let r = self.profile_hr.iter().map(|c| c.y).fold(0.0, f64::max);
        let n = super::ifc_sweep::circle_segments(r, tolerance).max(8);
        TAU / n as f64
    }
}

/// `a` in (−π, π].
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > std::f64::consts::PI {
        w - TAU
    } else {
        w
    }
}

/// A profile or edge curve sampled in 3D (B-splines by de Boor, other curves by the kernel's
/// curve reader).
fn sample_curve(dec: &mut EntityDecoder, curve: &DecodedEntity) -> Option<Vec<DVec3>> {
    let name = curve.ifc_type.name().to_ascii_uppercase();
    if name.starts_with("IFCBSPLINECURVEWITHKNOTS")
        || name.starts_with("IFCRATIONALBSPLINECURVEWITHKNOTS")
    {
        bspline_points(dec, curve)
    } else {
        curve_points(dec, curve, None, None)
    }
}

/// One bound of a face: its points in 3D, in order, not closed.
type Loop = Vec<DVec3>;

/// The face's bounds as point loops.
fn face_loops(dec: &mut EntityDecoder, face: &DecodedEntity, tolerance: f64) -> Option<Vec<Loop>> {
    let mut loops = vec![];
    for b in face.get_refs(0)? {
        let bound = entity(dec, b)?;
        let lp = entity(dec, ref_at(&bound, 0)?)?;
        if !is(&lp, "IfcEdgeLoop") {
            return None;
        }
        let mut pts: Loop = vec![];
        for e in lp.get_refs(0)? {
            let edge = edge_points(dec, e, tolerance)?;
            for p in edge {
                if pts
                    .last()
                    .is_none_or(|q: &DVec3| (*q - p).length() > 1e-9 * (1.0 + p.length()))
                {
                    pts.push(p);
                }
            }
        }
        while pts.len() > 1
            && (pts[0] - pts[pts.len() - 1]).length() <= 1e-9 * (1.0 + pts[0].length())
        {
            pts.pop();
        }
        if pts.len() < 2 {
            return None;
        }
        loops.push(pts);
    }
    (!loops.is_empty()).then_some(loops)
}

/// The points of an `IfcOrientedEdge` from its start to its end.
fn edge_points(dec: &mut EntityDecoder, id: u32, tolerance: f64) -> Option<Vec<DVec3>> {
    let oriented = entity(dec, id)?;
    if !is(&oriented, "IfcOrientedEdge") {
        return None;
    }
    let forward = oriented.get(3).and_then(|a| a.as_bool()).unwrap_or(true);
    let edge = entity(dec, ref_at(&oriented, 2)?)?;
    if !is(&edge, "IfcEdgeCurve") {
        return None;
    }
    let vertex = |dec: &mut EntityDecoder, i: usize| -> Option<DVec3> {
        let v = entity(dec, ref_at(&edge, i)?)?;
        coords(dec, ref_at(&v, 0)?)
    };
    let (start, end) = (vertex(dec, 0)?, vertex(dec, 1)?);
    let same_sense = edge.get(3).and_then(|a| a.as_bool()).unwrap_or(true);
    let curve = entity(dec, ref_at(&edge, 2)?)?;
    let mut pts = if is(&curve, "IfcLine") {
        vec![start, end]
    } else if is(&curve, "IfcCircle") {
        arc(dec, &curve, start, end, same_sense, tolerance)?
    } else if is(&curve, "IfcPolyline")
        || curve
            .ifc_type
            .name()
            .to_ascii_uppercase()
            .contains("BSPLINECURVEWITHKNOTS")
    {
        let mut p = sample_curve(dec, &curve)?;
        if !same_sense {
            p.reverse();
        }
        // The curve runs from the edge's start to its end.
        let n = p.len();
        if (p[0] - start).length() > (p[n - 1] - start).length() {
            p.reverse();
        }
        p[0] = start;
        p[n - 1] = end;
        p
    } else {
        return None;
    };
    if !forward {
        pts.reverse();
    }
    Some(pts)
}

/// The arc of an `IfcCircle` from `start` to `end` (the whole circle when they coincide),
/// counter-clockwise about the circle's axis when `same_sense`.
fn arc(
    dec: &mut EntityDecoder,
    circle: &DecodedEntity,
    start: DVec3,
    end: DVec3,
    same_sense: bool,
    tolerance: f64,
) -> Option<Vec<DVec3>> {
    let m = axis2_placement(dec, ref_at(circle, 0)?)?;
    let r = circle.get_float(1).filter(|r| *r > 0.0 && r.is_finite())?;
    let inv = m.inverse();
    let angle = |p: DVec3| {
        let l = inv.transform_point3(p);
        l.y.atan2(l.x)
    };
    let (a0, a1) = (angle(start), angle(end));
    let mut sweep = if same_sense {
        (a1 - a0).rem_euclid(TAU)
    } else {
        -(a0 - a1).rem_euclid(TAU)
    };
    if sweep.abs() < 1e-12 {
        sweep = if same_sense { TAU } else { -TAU };
    }
    let n = ((super::ifc_sweep::circle_segments(r, tolerance) as f64 * sweep.abs() / TAU).ceil()
        as usize)
        .max(2);
    let mut pts: Vec<DVec3> = (0..=n)
        .map(|k| {
            let a = a0 + sweep * k as f64 / n as f64;
            m.transform_point3(DVec3::new(r * a.cos(), r * a.sin(), 0.0))
        })
        .collect();
    pts[0] = start;
    pts[n] = end;
    Some(pts)
}

/// A bound in parameter space: its (u, v) points and the 3D points they came from.
struct UvLoop {
    uv: Vec<DVec2>,
    xyz: Vec<Option<DVec3>>,
}

/// Projects the loops to (u, v), unwrapped along each loop; a pair of loops that each go
/// once round a periodic surface become the one band between them.
fn uv_loops(surface: &Surface, loops: &[Loop]) -> Option<Vec<UvLoop>> {
    let mut out = vec![];
    let mut winding = vec![];
    for l in loops {
        let mut uv: Vec<DVec2> = Vec::with_capacity(l.len() + 1);
        for &p in l {
            let mut q = surface.invert(p, uv.last().copied());
            if let (Some(period), Some(prev)) = (surface.u_period(), uv.last()) {
                q.x += ((prev.x - q.x) / period).round() * period;
            }
            uv.push(q);
        }
        let turns = match surface.u_period() {
            Some(period) => {
                let close = surface.invert(l[0], uv.last().copied());
                let mut end = close.x;
                end += ((uv[uv.len() - 1].x - end) / period).round() * period;
                ((end - uv[0].x) / period).round() as i64
            }
            None => 0,
        };
        winding.push(turns);
        out.push(UvLoop {
            uv,
            xyz: l.iter().map(|&p| Some(p)).collect(),
        });
    }
    let winders: Vec<usize> = (0..out.len()).filter(|&i| winding[i] != 0).collect();
    match winders.len() {
        0 => Some(out),
        2 if winding[winders[0]].abs() == 1 && winding[winders[1]].abs() == 1 => {
            let period = surface.u_period()?;
            let (a, b) = (winders[0], winders[1]);
            let band = band(&out[a], winding[a], &out[b], winding[b], period)?;
            let mut rest: Vec<UvLoop> = out
                .into_iter()
                .enumerate()
                .filter(|(i, _)| *i != a && *i != b)
                .map(|(_, l)| l)
                .collect();
            rest.push(band);
            Some(rest)
        }
        _ => None,
    }
}

/// The region between two loops that each wind once round a periodic direction: both cut at
/// one seam u0, the first from u0 to u0 + period, the second back.
fn band(a: &UvLoop, wa: i64, b: &UvLoop, wb: i64, period: f64) -> Option<UvLoop> {
    let u0 =
        a.uv.iter()
            .chain(&b.uv)
            .map(|p| p.x)
            .fold(f64::INFINITY, f64::min);
    let a = cut(a, wa, u0, period)?;
    let mut b = cut(b, wb, u0, period)?;
    b.uv.reverse();
    b.xyz.reverse();
    Some(UvLoop {
        uv: a.uv.into_iter().chain(b.uv).collect(),
        xyz: a.xyz.into_iter().chain(b.xyz).collect(),
    })
}

/// A loop winding once round u, as an open polyline from its crossing of `u0` to its next
/// crossing of `u0` + `period` (both interpolated).
fn cut(l: &UvLoop, winding: i64, u0: f64, period: f64) -> Option<UvLoop> {
    // The closed loop traversed so that u grows by one period per turn, over five turns.
    let mut pts: Vec<(DVec2, Option<DVec3>)> =
        l.uv.iter().copied().zip(l.xyz.iter().copied()).collect();
    if winding < 0 {
        pts.reverse();
    }
    let lap: Vec<(DVec2, Option<DVec3>)> = (-2..=2)
        .flat_map(|turn| {
            pts.iter()
                .map(move |p| (DVec2::new(p.0.x + turn as f64 * period, p.0.y), p.1))
        })
        .collect();
    let (lo, hi) = (u0, u0 + period);
    let at = |p: DVec2, q: DVec2, u: f64| p.lerp(q, (u - p.x) / (q.x - p.x));
    let first = lap
        .windows(2)
        .position(|w| w[0].0.x <= lo && lo < w[1].0.x)?;
    let mut out = UvLoop {
        uv: vec![at(lap[first].0, lap[first + 1].0, lo)],
        xyz: vec![None],
    };
    for w in lap[first..].windows(2) {
        let (p, q) = (w[0].0, w[1].0);
        if p.x < hi && hi <= q.x {
            out.uv.push(at(p, q, hi));
            out.xyz.push(None);
            return Some(out);
        }
        out.uv.push(q);
        out.xyz.push(w[1].1);
    }
    None
}

/// The region bounded by some loops in (u, v) (even-odd, so inner loops are holes), with
/// its edges bucketed by v for fast point tests.
struct Region {
    /// Edges (a, b) per bucket of v.
    buckets: Vec<Vec<(DVec2, DVec2)>>,
    v0: f64,
    dv: f64,
}

impl Region {
    fn new(loops: &[UvLoop]) -> Region {
        let edges: Vec<(DVec2, DVec2)> = loops
            .iter()
            .flat_map(|l| (0..l.uv.len()).map(|i| (l.uv[i], l.uv[(i + 1) % l.uv.len()])))
            .collect();
        let (lo, hi) = edges
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), e| {
                (lo.min(e.0.y).min(e.1.y), hi.max(e.0.y).max(e.1.y))
            });
        let n = (edges.len() / 4).clamp(1, 1024);
        let dv = ((hi - lo) / n as f64).max(f64::MIN_POSITIVE);
        let mut buckets = vec![vec![]; n];
        for e in edges {
            let (a, b) = (e.0.y.min(e.1.y), e.0.y.max(e.1.y));
            let (i, j) = (((a - lo) / dv) as usize, ((b - lo) / dv) as usize);
            for bucket in &mut buckets[i.min(n - 1)..=j.min(n - 1)] {
                bucket.push(e);
            }
        }
        Region {
            buckets,
            v0: lo,
            dv,
        }
    }
    /// True when `p` is inside: an odd number of edges cross the ray from `p` towards +u.
    fn contains(&self, p: DVec2) -> bool {
        let i = (p.y - self.v0) / self.dv;
        if !(i >= 0.0) || i as usize >= self.buckets.len() {
            return false;
        }
        let mut odd = false;
        for &(a, b) in &self.buckets[i as usize] {
            if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
                odd = !odd;
            }
        }
        odd
    }
}

/// Triangulates one face into `out`.
fn tessellate(
    surface: &Surface,
    loops: &[Loop],
    same_sense: bool,
    tolerance: f64,
    out: &mut FaceSet,
) -> Option<()> {
    let mut uv = uv_loops(surface, loops)?;
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for l in &uv {
        for p in &l.uv {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
    }
    let span = hi - lo;
    if !(span.x > 0.0 && span.y > 0.0) {
        return None;
    }
    let step = surface.steps(lo, hi, tolerance).min(span).max(span / 256.0);
    for l in &mut uv {
        subdivide(l, step);
    }
    let mut cdt: ConstrainedDelaunayTriangulation<Point2<f64>> =
        ConstrainedDelaunayTriangulation::new();
    let mut xyz: Vec<Option<DVec3>> = vec![];
    let mut handle_of =
        |cdt: &mut ConstrainedDelaunayTriangulation<Point2<f64>>, p: DVec2, x: Option<DVec3>| {
            let h = cdt.insert(Point2::new(p.x, p.y)).ok()?;
            if h.index() >= xyz.len() {
                xyz.resize(h.index() + 1, None);
                xyz[h.index()] = x;
            }
            Some(h)
        };
    for l in &uv {
        let handles: Vec<_> =
            l.uv.iter()
                .zip(&l.xyz)
                .map(|(p, x)| handle_of(&mut cdt, *p, *x))
                .collect::<Option<_>>()?;
        for i in 0..handles.len() {
            let (a, b) = (handles[i], handles[(i + 1) % handles.len()]);
            if a != b && cdt.try_add_constraint(a, b).is_empty() {
                return None;
            }
        }
    }
    let region = Region::new(&uv);
    let nu = (span.x / step.x).ceil() as usize;
    let vs: Vec<f64> = match surface {
        // Through the profile's vertices (at most 256 of them).
        Surface::Revolution(_) => {
            let every = (span.y / 256.0).ceil().max(1.0) as i64;
            (lo.y.floor() as i64 + 1..)
                .step_by(every as usize)
                .map(|v| v as f64)
                .take_while(|v| *v < hi.y)
                .collect()
        }
        _ => {
            let nv = (span.y / step.y).ceil() as usize;
            (1..nv)
                .map(|j| lo.y + span.y * j as f64 / nv as f64)
                .collect()
        }
    };
    for i in 1..nu {
        for &v in &vs {
            let p = DVec2::new(lo.x + span.x * i as f64 / nu as f64, v);
            if region.contains(p) {
                handle_of(&mut cdt, p, None)?;
            }
        }
    }
    let min_area = 1e-9 * span.x * span.y;
    emit(surface, &cdt, &region, &xyz, same_sense, min_area, out);
    Some(())
}

/// Inserts points along each loop edge so no edge is longer than `step` in u or v.
fn subdivide(l: &mut UvLoop, step: DVec2) {
    let n = l.uv.len();
    let (mut uv, mut xyz) = (vec![], vec![]);
    for i in 0..n {
        let (a, b) = (l.uv[i], l.uv[(i + 1) % n]);
        let d = ((b - a).abs() / step).max_element().ceil().max(1.0) as usize;
        uv.push(a);
        xyz.push(l.xyz[i]);
        for k in 1..d {
            uv.push(a.lerp(b, k as f64 / d as f64));
            xyz.push(None);
        }
    }
    l.uv = uv;
    l.xyz = xyz;
}

/// The triangles of `cdt` inside the region, through the surface into `out`, turned to the
/// face's side (the surface normal, reversed when not `same_sense`).
fn emit(
    surface: &Surface,
    cdt: &ConstrainedDelaunayTriangulation<Point2<f64>>,
    region: &Region,
    xyz: &[Option<DVec3>],
    same_sense: bool,
    min_area: f64,
    out: &mut FaceSet,
) {
    let base = out.0.len() as u32;
    for v in cdt.vertices() {
        let p = v.position();
        let uv = DVec2::new(p.x, p.y);
        out.0.push(
            xyz.get(v.index())
                .copied()
                .flatten()
                .unwrap_or_else(|| surface.eval(uv)),
        );
    }
    for f in cdt.inner_faces() {
        let vs = f.vertices();
        let q = vs
            .each_ref()
            .map(|v| DVec2::new(v.position().x, v.position().y));
        let c = (q[0] + q[1] + q[2]) / 3.0;
        // Triangles of (nearly) collinear points along a bound have no area in (u, v) but
        // would span its chords in space.
        if (q[1] - q[0]).perp_dot(q[2] - q[0]).abs() <= min_area || !region.contains(c) {
            continue;
        }
        let idx = vs.map(|v| base + v.index() as u32);
        // The surface's normal at the centroid, by differences.
        let h = 1e-6 * (1.0 + c.abs().max_element());
        let s = surface.eval(c);
        let n = (surface.eval(c + DVec2::new(h, 0.0)) - s)
            .cross(surface.eval(c + DVec2::new(0.0, h)) - s);
        let [a, b, d] = idx.map(|i| out.0[i as usize]);
        let t = (b - a).cross(d - a);
        let flip = (t.dot(n) < 0.0) == same_sense;
        out.1
            .push(if flip { [idx[0], idx[2], idx[1]] } else { idx });
    }
}
