//! Mitred sweeps of polygonal profiles along directrices on a reference surface.
//!
//! `IfcSurfaceCurveSweptAreaSolid` with an `IfcPlane` reference surface and an `IfcPolyline`
//! directrix is a profile extruded along each edge, the pieces meeting in mitre planes at the
//! vertices (and at the closing vertex of a closed directrix). The kernel sweeps these without
//! mitres (and without closing closed loops), which loses up to 80 % of the surface on
//! Homemaker/BlenderBIM walls, roofs and footings. We build the solid exactly and hand it to
//! the kernel as an `IfcTriangulatedFaceSet` with the same id ([`super::ifc_rewrite`]).
//!
//! Frame (ISO 10303-42): Axis1 = the plane's normal `n` (the profile's x), Axis3 = the edge
//! tangent `t`, Axis2 = `t × n` (the profile's y). At a vertex joining edges with Axis2 `a`
//! and `b`, the section point `(x, y)` lies at `P + x n + y (a + b) / (1 + a·b)`: the
//! intersection of the two offset lines, which is the mitre. A curved directrix (trimmed
//! circles, composite curves of lines and arcs through the kernel's curve reader, B-splines by
//! de Boor) is swept as its sampled polyline; on an `IfcCylindricalSurface` the normal (the
//! profile's x) turns with the point. Anything else (a profile with voids or curves, a
//! directrix off its plane, other surfaces) is left to the kernel.

use super::ifc_rewrite::{
    axis2_placement, coords, entity, is, optional_direction, optional_placement, ref_at, Rewrites,
};
use glam::{DMat4, DVec2, DVec3};
use ifc_lite_core::EntityDecoder;

/// Rewrites the `IfcSurfaceCurveSweptAreaSolid` `id` into a triangulated face set when it is
/// a polygonal profile on a planar polyline. `whole_range`: the exporter writes
/// StartParam/EndParam 0 .. 1 for the whole directrix (see `ifc_compat`). Returns whether
/// the solid was rewritten.
pub(crate) fn rewrite(
    dec: &mut EntityDecoder,
    id: u32,
    whole_range: bool,
    rw: &mut Rewrites,
) -> bool {
    let Some((position, vertices, triangles)) = sweep(dec, id, whole_range) else {
        return false;
    };
    rw.replace_with_face_set(id, position, &vertices, &triangles);
    true
}

/// Rewrites the `IfcExtrudedAreaSolid` `id` of a circle or hollow-circle profile into a
/// triangulated face set whose chords stay within `tolerance` (file units) of the cylinder:
/// `n = ceil(pi / acos(1 - tolerance / r))` segments. `refine_only: Some(k)`: only when that
/// is more than the kernel's `k` segments. Returns whether it did.
pub(crate) fn rewrite_circular_extrusion(
    dec: &mut EntityDecoder,
    id: u32,
    tolerance: f64,
    refine_only: Option<usize>,
    rw: &mut Rewrites,
) -> bool {
    let Some((position, vertices, triangles)) = circular_extrusion(dec, id, tolerance, refine_only)
    else {
        return false;
    };
    rw.replace_with_face_set(id, position, &vertices, &triangles);
    true
}

/// Segments for a circle of radius `r` whose chords stay within `tolerance` of it.
pub(crate) fn circle_segments(r: f64, tolerance: f64) -> usize {
    if !(tolerance < r) {
        return 8;
    }
    (std::f64::consts::PI / (1.0 - tolerance / r).acos())
        .ceil()
        .clamp(8.0, 4096.0) as usize
}

fn circular_extrusion(
    dec: &mut EntityDecoder,
    id: u32,
    tolerance: f64,
    refine_only: Option<usize>,
) -> Option<FaceSet> {
    let e = entity(dec, id)?;
    if !is(&e, "IfcExtrudedAreaSolid") {
        return None;
    }
    let prof = entity(dec, ref_at(&e, 0)?)?;
    let hollow = is(&prof, "IfcCircleHollowProfileDef");
    if !hollow && !is(&prof, "IfcCircleProfileDef") {
        return None;
    }
    let r = prof.get_float(3).filter(|r| *r > 0.0 && r.is_finite())?;
    let inner = if hollow {
        let w = prof.get_float(4).filter(|w| *w > 0.0 && *w < r)?;
        Some(r - w)
    } else {
        None
    };
    let n = circle_segments(r, tolerance);
    if refine_only.is_some_and(|k| n <= k) {
        return None;
    }
    let place2 = optional_placement(dec, &prof, 2)?;
    let position = optional_placement(dec, &e, 1)?;
    let dir = coords(dec, ref_at(&e, 2)?)?.try_normalize()?;
    let depth = e.get_float(3).filter(|d| *d > 0.0 && d.is_finite())?;
    if dir.z.abs() < 1e-9 {
        return None; // extruded within the profile plane: no solid
    }
    let (v, t) = extruded_circle(r, inner, n, place2, dir, depth);
    Some((position, v, t))
}

/// A closed mesh of the circle (or annulus, `inner`) of radius `r` placed by `place2` in the
/// xy plane, extruded by `depth` along the unit `dir`; `n` vertices per circle, on it.
fn extruded_circle(
    r: f64,
    inner: Option<f64>,
    n: usize,
    place2: DMat4,
    dir: DVec3,
    depth: f64,
) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let top = dir * depth;
    let ring = |radius: f64, lift: DVec3| -> Vec<DVec3> {
        (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                let (sn, cs) = a.sin_cos();
                place2.transform_point3(DVec3::new(radius * cs, radius * sn, 0.0)) + lift
            })
            .collect()
    };
    // Outward faces for an extrusion towards +z (profile counter-clockwise seen from +z);
    // flipped when the direction points down.
    let flip = dir.z < 0.0;
    let mut v: Vec<DVec3> = vec![];
    let mut t: Vec<[u32; 3]> = vec![];
    let push = |t: &mut Vec<[u32; 3]>, a: u32, b: u32, c: u32| {
        t.push(if flip { [a, c, b] } else { [a, b, c] })
    };
    let n32 = n as u32;
    v.extend(ring(r, DVec3::ZERO));
    v.extend(ring(r, top));
    // Outer wall: bottom ring 0..n, top ring n..2n.
    for i in 0..n32 {
        let j = (i + 1) % n32;
        push(&mut t, i, j, n32 + j);
        push(&mut t, i, n32 + j, n32 + i);
    }
    match inner {
        None => {
            let c0 = v.len() as u32;
            v.push(place2.transform_point3(DVec3::ZERO));
            v.push(place2.transform_point3(DVec3::ZERO) + top);
            for i in 0..n32 {
                let j = (i + 1) % n32;
                push(&mut t, c0, j, i);
                push(&mut t, c0 + 1, n32 + i, n32 + j);
            }
        }
        Some(ri) => {
            let b = v.len() as u32;
            v.extend(ring(ri, DVec3::ZERO));
            v.extend(ring(ri, top));
            for i in 0..n32 {
                let j = (i + 1) % n32;
                // Inner wall faces the axis.
                push(&mut t, b + i, b + n32 + j, b + j);
                push(&mut t, b + i, b + n32 + i, b + n32 + j);
                // Annular caps.
                push(&mut t, i, b + j, j);
                push(&mut t, i, b + i, b + j);
                push(&mut t, n32 + i, n32 + j, b + n32 + j);
                push(&mut t, n32 + i, b + n32 + j, b + n32 + i);
            }
        }
    }
    (v, t)
}

/// A rewritten solid: its placement, and vertices (file units, in the solid's own frame) and
/// triangles.
type FaceSet = (DMat4, Vec<DVec3>, Vec<[u32; 3]>);

fn sweep(dec: &mut EntityDecoder, id: u32, whole_range: bool) -> Option<FaceSet> {
    let e = entity(dec, id)?;
    if !is(&e, "IfcSurfaceCurveSweptAreaSolid") {
        return None;
    }
    let profile = profile_polygon(dec, ref_at(&e, 0)?, 0)?;
    let position = optional_placement(dec, &e, 1)?;
    let directrix = entity(dec, ref_at(&e, 2)?)?;
    let (start, end) = if whole_range {
        (None, None)
    } else {
        (e.get_float(3), e.get_float(4))
    };
    let pts = if is(&directrix, "IfcPolyline") {
        let mut pts = vec![];
        for r in directrix.get_refs(0)? {
            pts.push(coords(dec, r)?);
        }
        trim_polyline(&pts, start, end)?
    } else {
        curve_points(dec, &directrix, start, end)?
    };
    let surface = ReferenceSurface::read(dec, ref_at(&e, 5)?)?;
    let normals: Vec<DVec3> = pts
        .iter()
        .map(|&p| surface.normal(p))
        .collect::<Option<_>>()?;
    let (vertices, triangles) = mitred_sweep(&profile, &pts, &normals)?;
    Some((position, vertices, triangles))
}

/// The reference surface of a sweep: its normal is the profile's x axis along the directrix.
enum ReferenceSurface {
    /// `IfcPlane`: one normal.
    Plane(DVec3),
    /// `IfcCylindricalSurface`: the radial direction from the axis (origin, unit axis).
    Cylinder(DVec3, DVec3),
}

impl ReferenceSurface {
    fn read(dec: &mut EntityDecoder, id: u32) -> Option<ReferenceSurface> {
        let s = entity(dec, id)?;
        let frame = axis2_placement(dec, ref_at(&s, 0)?)?;
        if is(&s, "IfcPlane") {
            Some(ReferenceSurface::Plane(frame.z_axis.truncate()))
        } else if is(&s, "IfcCylindricalSurface") {
            Some(ReferenceSurface::Cylinder(
                frame.w_axis.truncate(),
                frame.z_axis.truncate().normalize(),
            ))
        } else {
            None
        }
    }
    /// Unit normal at directrix point `p` (which lies on the surface).
    fn normal(&self, p: DVec3) -> Option<DVec3> {
        match *self {
            ReferenceSurface::Plane(n) => Some(n),
            ReferenceSurface::Cylinder(o, axis) => {
                let d = p - o;
                let radial = d - axis * d.dot(axis);
                (radial.length() > 1e-12).then(|| radial.normalize())
            }
        }
    }
}

/// A curved directrix (trimmed circles, composite curves of lines and arcs, B-splines)
/// sampled by the kernel's curve reader at its finest quality, trimmed by the sweep's
/// parameters where the curve's parametrisation is known (composite curves); other curves
/// with parameters are left to the kernel.
pub(crate) fn curve_points(
    dec: &mut EntityDecoder,
    curve: &ifc_lite_core::DecodedEntity,
    start: Option<f64>,
    end: Option<f64>,
) -> Option<Vec<DVec3>> {
    use ifc_lite_geometry::{ProfileProcessor, TessellationQuality};
    let pp = ProfileProcessor::new(ifc_lite_core::IfcSchema::new());
    let name = curve.ifc_type.name().to_ascii_uppercase();
    let pts = if name.starts_with("IFCBSPLINECURVEWITHKNOTS")
        || name.starts_with("IFCRATIONALBSPLINECURVEWITHKNOTS")
    {
        if start.is_some() || end.is_some() {
            return None;
        }
        return bspline_points(dec, curve);
    } else if is(curve, "IfcCompositeCurve") && (start.is_some() || end.is_some()) {
        pp.get_composite_curve_points_trimmed(curve, dec, start, end)
            .ok()?
    } else if start.is_none() && end.is_none() {
        pp.get_curve_points(curve, dec, TessellationQuality::Highest)
            .ok()?
    } else {
        return None;
    };
    let pts: Vec<DVec3> = pts.iter().map(|p| DVec3::new(p.x, p.y, p.z)).collect();
    (pts.len() >= 2 && pts.iter().all(|p| p.is_finite())).then_some(pts)
}

/// Samples per knot span of a B-spline directrix.
const BSPLINE_SAMPLES_PER_SPAN: usize = 32;

/// An `IfcBSplineCurveWithKnots` (or its rational subtype) sampled uniformly in each knot
/// span by de Boor's algorithm (the kernel's curve reader does not read them in 3D).
pub(crate) fn bspline_points(
    dec: &mut EntityDecoder,
    curve: &ifc_lite_core::DecodedEntity,
) -> Option<Vec<DVec3>> {
    let degree = curve.get_float(0)? as usize;
    let mut ctrl = vec![];
    for r in curve.get_refs(1)? {
        ctrl.push(coords(dec, r)?);
    }
    let list = |i: usize| -> Option<Vec<f64>> {
        curve.get_list(i)?.iter().map(|v| v.as_float()).collect()
    };
    let mults = list(5)?;
    let knots_distinct = list(6)?;
    let weights = if curve
        .ifc_type
        .name()
        .to_ascii_uppercase()
        .starts_with("IFCRATIONAL")
    {
        list(8)?
    } else {
        vec![1.0; ctrl.len()]
    };
    if degree == 0 || ctrl.len() <= degree || weights.len() != ctrl.len() {
        return None;
    }
    let knots = knot_vector(&mults, &knots_distinct, ctrl.len() + degree + 1)?;
    let (u0, u1) = (knots[degree], knots[ctrl.len()]);
    let mut out = vec![];
    for span in degree..ctrl.len() {
        let (a, b) = (knots[span], knots[span + 1]);
        if !(b > a) {
            continue;
        }
        for j in 0..BSPLINE_SAMPLES_PER_SPAN {
            let u = a + (b - a) * j as f64 / BSPLINE_SAMPLES_PER_SPAN as f64;
            out.push(de_boor(degree, &knots, &ctrl, &weights, span, u));
        }
    }
    out.push(de_boor(
        degree,
        &knots,
        &ctrl,
        &weights,
        (ctrl.len() - 1).max(degree),
        u1.max(u0),
    ));
    (out.len() >= 2 && out.iter().all(|p| p.is_finite())).then_some(out)
}

/// The knot vector of distinct `knots` with their multiplicities `mults`, when it has `len`
/// knots (the control points plus the degree plus one); `None` otherwise, checked before a
/// file's multiplicities can ask for more memory than that.
pub(crate) fn knot_vector(mults: &[f64], knots: &[f64], len: usize) -> Option<Vec<f64>> {
    let mut out = Vec::with_capacity(len);
    for (k, m) in knots.iter().zip(mults) {
        let m = *m as usize;
        if out.len() + m > len {
            return None;
        }
        out.extend(std::iter::repeat_n(*k, m));
    }
    (out.len() == len).then_some(out)
}

/// Point of a (rational) B-spline at `u` in knot span `span` (homogeneous de Boor).
pub(crate) fn de_boor(p: usize, t: &[f64], c: &[DVec3], w: &[f64], span: usize, u: f64) -> DVec3 {
    let (point, weight) = de_boor_homogeneous(p, t, |i| (c[i] * w[i], w[i]), span, u);
    point / weight
}

/// De Boor's algorithm on homogeneous control points (`c(i)`: the weighted point and its
/// weight): the weighted point of the curve at `u` in knot span `span`, and its weight.
pub(crate) fn de_boor_homogeneous(
    p: usize,
    t: &[f64],
    c: impl Fn(usize) -> (DVec3, f64),
    span: usize,
    u: f64,
) -> (DVec3, f64) {
    let mut d: Vec<(DVec3, f64)> = (0..=p).map(|j| c(span + j - p)).collect();
    for r in 1..=p {
        for j in (r..=p).rev() {
            let i = span + j - p;
            let den = t[i + p + 1 - r] - t[i];
            let a = if den > 0.0 { (u - t[i]) / den } else { 0.0 };
            d[j] = (
                d[j - 1].0 * (1.0 - a) + d[j].0 * a,
                d[j - 1].1 * (1.0 - a) + d[j].1 * a,
            );
        }
    }
    d[p]
}

/// Outer boundary of a polygonal profile in its own xy, without the closing duplicate.
fn profile_polygon(dec: &mut EntityDecoder, id: u32, depth: u32) -> Option<Vec<DVec2>> {
    if depth > 8 {
        return None;
    }
    let e = entity(dec, id)?;
    let name = e.ifc_type.name().to_ascii_uppercase();
    let mut poly = match name.as_str() {
        "IFCARBITRARYCLOSEDPROFILEDEF" => {
            let c = entity(dec, ref_at(&e, 2)?)?;
            if !is(&c, "IfcPolyline") {
                return None;
            }
            let mut v = vec![];
            for r in c.get_refs(0)? {
                v.push(coords(dec, r)?.truncate());
            }
            v
        }
        "IFCRECTANGLEPROFILEDEF" => {
            let (x, y) = (e.get_float(3)? / 2.0, e.get_float(4)? / 2.0);
            let m = optional_placement(dec, &e, 2)?;
            [(-x, -y), (x, -y), (x, y), (-x, y)]
                .into_iter()
                .map(|(a, b)| m.transform_point3(DVec3::new(a, b, 0.0)).truncate())
                .collect()
        }
        "IFCDERIVEDPROFILEDEF" => {
            let parent = profile_polygon(dec, ref_at(&e, 2)?, depth + 1)?;
            let op = entity(dec, ref_at(&e, 3)?)?;
            let op_name = op.ifc_type.name().to_ascii_uppercase();
            if !op_name.starts_with("IFCCARTESIANTRANSFORMATIONOPERATOR2D") {
                return None;
            }
            let a1 = optional_direction(dec, &op, 0)?.map_or(DVec2::X, |d| d.truncate());
            let a2 = optional_direction(dec, &op, 1)?.map_or(a1.perp(), |d| d.truncate());
            let o = coords(dec, ref_at(&op, 2)?)?;
            let s1 = op.get_float(3).unwrap_or(1.0);
            let s2 = if op_name.ends_with("NONUNIFORM") {
                op.get_float(4).unwrap_or(s1)
            } else {
                s1
            };
            parent
                .into_iter()
                .map(|p| o.truncate() + a1 * (s1 * p.x) + a2 * (s2 * p.y))
                .collect()
        }
        _ => return None,
    };
    if poly.len() > 1 && poly[0].distance(poly[poly.len() - 1]) < 1e-12 {
        poly.pop();
    }
    poly.dedup_by(|a, b| a.distance(*b) < 1e-12);
    (poly.len() >= 3 && poly.iter().all(|p| p.is_finite())).then_some(poly)
}

/// The part of a polyline between IFC parameters `start` and `end` (one unit per edge).
fn trim_polyline(pts: &[DVec3], start: Option<f64>, end: Option<f64>) -> Option<Vec<DVec3>> {
    let edges = pts.len().checked_sub(1)? as f64;
    let s = start.unwrap_or(0.0).clamp(0.0, edges);
    let t = end.unwrap_or(edges).clamp(0.0, edges);
    if !(t > s) {
        return None;
    }
    let at = |u: f64| {
        let k = (u.floor() as usize).min(pts.len() - 2);
        pts[k].lerp(pts[k + 1], u - k as f64)
    };
    let mut out = vec![at(s)];
    let mut k = s.floor() as usize + 1;
    while (k as f64) < t {
        out.push(pts[k]);
        k += 1;
    }
    out.push(at(t));
    Some(out)
}

/// Profile `profile` swept along `pts`, mitred at vertices: at vertex `i` the profile's x runs
/// along the reference surface's normal `normals[i]` and its y along `t × n` of the edges
/// meeting there (ISO 10303-42 surface curve swept area). With one normal (a plane) the
/// solid is exact for a polyline; a curved directrix is its sampled polyline.
fn mitred_sweep(
    profile: &[DVec2],
    pts: &[DVec3],
    normals: &[DVec3],
) -> Option<(Vec<DVec3>, Vec<[u32; 3]>)> {
    let mut pn: Vec<(DVec3, DVec3)> = pts.iter().copied().zip(normals.iter().copied()).collect();
    let length: f64 = pts.windows(2).map(|w| w[0].distance(w[1])).sum();
    if !(length > 0.0) {
        return None;
    }
    let eps = 1e-9 * length;
    pn.dedup_by(|a, b| a.0.distance(b.0) <= eps);
    let closed = pn.len() >= 4 && pn[0].0.distance(pn[pn.len() - 1].0) <= eps;
    if closed {
        pn.pop();
    }
    if pn.len() < 2 {
        return None;
    }
    let (p, nv): (Vec<DVec3>, Vec<DVec3>) = pn.into_iter().unzip();
    let planar = nv.iter().all(|n| n.distance(nv[0]) < 1e-12);
    let edges = if closed { p.len() } else { p.len() - 1 };
    // Axis2 of each edge at each of its two ends (the normals there).
    let mut axis2 = Vec::with_capacity(edges);
    for k in 0..edges {
        let t = (p[(k + 1) % p.len()] - p[k]).normalize();
        let at = |n: DVec3| -> Option<DVec3> {
            // A chord of a curve on a curved surface leaves the tangent plane by half its
            // turning angle; a plane's directrix must lie in the plane.
            if planar {
                return (t.dot(n).abs() <= 1e-6).then(|| t.cross(n).normalize());
            }
            let tt = t - n * t.dot(n);
            (tt.length() >= 0.5).then(|| tt.normalize().cross(n).normalize())
        };
        axis2.push([at(nv[k])?, at(nv[(k + 1) % p.len()])?]);
    }
    // Section direction for the profile's y at each vertex.
    let mitre = |a: DVec3, b: DVec3| -> Option<DVec3> {
        let d = 1.0 + a.dot(b);
        (d > 1e-6).then(|| (a + b) / d)
    };
    let sections = p.len();
    let mut m = Vec::with_capacity(sections);
    for i in 0..sections {
        let v = if closed {
            mitre(axis2[(i + edges - 1) % edges][1], axis2[i][0])?
        } else if i == 0 {
            axis2[0][0]
        } else if i == sections - 1 {
            axis2[edges - 1][1]
        } else {
            mitre(axis2[i - 1][1], axis2[i][0])?
        };
        m.push(v);
    }
    // Counter-clockwise sections (x, y, t right-handed) give outward faces throughout.
    let mut profile = profile.to_vec();
    let area2: f64 = (0..profile.len())
        .map(|i| profile[i].perp_dot(profile[(i + 1) % profile.len()]))
        .sum();
    if area2 < 0.0 {
        profile.reverse();
    }
    let np = profile.len();
    let mut verts = Vec::with_capacity(sections * np);
    for i in 0..sections {
        for q in &profile {
            verts.push(p[i] + nv[i] * q.x + m[i] * q.y);
        }
    }
    let mut tris = Vec::with_capacity(2 * edges * np + 2 * np);
    let v = |i: usize, j: usize| (i * np + j) as u32;
    for k in 0..edges {
        let k1 = (k + 1) % sections;
        for j in 0..np {
            let j1 = (j + 1) % np;
            tris.push([v(k, j), v(k1, j1), v(k1, j)]);
            tris.push([v(k, j), v(k, j1), v(k1, j1)]);
        }
    }
    if !closed {
        let cap = ear_clip(&profile)?;
        let last = sections - 1;
        for t in cap {
            tris.push([v(0, t[0]), v(0, t[2]), v(0, t[1])]);
            tris.push([v(last, t[0]), v(last, t[1]), v(last, t[2])]);
        }
    }
    Some((verts, tris))
}

/// Triangles of a simple polygon (either orientation), by ear clipping.
fn ear_clip(poly: &[DVec2]) -> Option<Vec<[usize; 3]>> {
    let area2: f64 = (0..poly.len())
        .map(|i| poly[i].perp_dot(poly[(i + 1) % poly.len()]))
        .sum();
    let mut idx: Vec<usize> = (0..poly.len()).collect();
    if area2 < 0.0 {
        idx.reverse();
    }
    let cross = |a: DVec2, b: DVec2, c: DVec2| (b - a).perp_dot(c - a);
    let mut out = Vec::with_capacity(poly.len().saturating_sub(2));
    let mut guard = 0;
    while idx.len() > 3 {
        guard += 1;
        if guard > 4 * poly.len() * poly.len() + 16 {
            return None;
        }
        let n = idx.len();
        let mut clipped = false;
        for i in 0..n {
            let (ia, ib, ic) = (idx[(i + n - 1) % n], idx[i], idx[(i + 1) % n]);
            let (a, b, c) = (poly[ia], poly[ib], poly[ic]);
            if cross(a, b, c) <= 0.0 {
                continue; // reflex or flat
            }
            let inside = idx.iter().any(|&j| {
                if j == ia || j == ib || j == ic {
                    return false;
                }
                let q = poly[j];
                cross(a, b, q) >= 0.0 && cross(b, c, q) >= 0.0 && cross(c, a, q) >= 0.0
            });
            if inside {
                continue;
            }
            out.push([ia, ib, ic]);
            idx.remove(i);
            clipped = true;
            break;
        }
        if !clipped {
            // Only collinear vertices left to clip: drop one flat vertex.
            let flat = (0..n).find(|&i| {
                let (a, b, c) = (
                    poly[idx[(i + n - 1) % n]],
                    poly[idx[i]],
                    poly[idx[(i + 1) % n]],
                );
                cross(a, b, c).abs() <= 1e-15
            })?;
            idx.remove(flat);
        }
    }
    if idx.len() == 3 {
        out.push([idx[0], idx[1], idx[2]]);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knot_vectors_expand_to_their_length_or_are_refused() {
        assert_eq!(
            knot_vector(&[3.0, 1.0, 3.0], &[0.0, 0.5, 1.0], 7),
            Some(vec![0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0])
        );
        assert_eq!(knot_vector(&[3.0, 3.0], &[0.0, 1.0], 7), None);
        // A multiplicity far beyond the length is refused before anything is allocated.
        assert_eq!(knot_vector(&[2.0, 1e18], &[0.0, 1.0], 6), None);
    }

    fn area(v: &[DVec3], t: &[[u32; 3]]) -> f64 {
        t.iter()
            .map(|t| {
                let (a, b, c) = (v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    fn volume(v: &[DVec3], t: &[[u32; 3]]) -> f64 {
        t.iter()
            .map(|t| {
                let (a, b, c) = (v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn square_tube_around_a_closed_rectangle_is_a_frame() {
        // A 0.2 x 0.2 section centred on a 4 x 2 rectangle: a frame 4.2 x 2.2 outside,
        // 3.8 x 1.8 inside, 0.2 high.
        let prof =
            [(-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.1)].map(|(x, y)| DVec2::new(x, y));
        let path =
            [(0., 0.), (4., 0.), (4., 2.), (0., 2.), (0., 0.)].map(|(x, y)| DVec3::new(x, y, 0.0));
        let (v, t) = mitred_sweep(&prof, &path, &vec![DVec3::Z; path.len()]).unwrap();
        let top = 4.2 * 2.2 - 3.8 * 1.8;
        let sides = 0.2 * 2.0 * (4.2 + 2.2) + 0.2 * 2.0 * (3.8 + 1.8);
        assert!(
            (area(&v, &t) - (2.0 * top + sides)).abs() < 1e-9,
            "{}",
            area(&v, &t)
        );
        assert!((volume(&v, &t) - 0.2 * top).abs() < 1e-9);
        let (lo, hi) = v
            .iter()
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(l, h), p| {
                (l.min(*p), h.max(*p))
            });
        assert!(
            lo.abs_diff_eq(DVec3::new(-0.1, -0.1, -0.1), 1e-12)
                && hi.abs_diff_eq(DVec3::new(4.1, 2.1, 0.1), 1e-12)
        );
    }

    #[test]
    fn open_l_with_an_l_shaped_section_has_caps_and_a_mitre() {
        // A concave section (an L: 0.3 x 0.3 minus 0.2 x 0.2) along an open path turning
        // left, legs 3 and 2. Axis2 = t x n is the right of travel, the outside of the turn,
        // so a section point at offset y runs along legs 3 + y and 2 + y (caps square, mitre
        // exact): V = 5 A + 2 Sy with Sy the first moment of the section about its x axis.
        let prof = [
            (0., 0.),
            (0.3, 0.),
            (0.3, 0.1),
            (0.1, 0.1),
            (0.1, 0.3),
            (0., 0.3),
        ]
        .map(|(x, y)| DVec2::new(x, y));
        let a = 0.3 * 0.3 - 0.2 * 0.2;
        let path = [(0., 0.), (3., 0.), (3., 2.)].map(|(x, y)| DVec3::new(x, y, 0.0));
        let (v, t) = mitred_sweep(&prof, &path, &vec![DVec3::Z; path.len()]).unwrap();
        let sy = 0.3 * 0.1 * 0.05 + 0.1 * 0.2 * 0.2;
        let want = a * 5.0 + 2.0 * sy;
        assert!(
            (volume(&v, &t) - want).abs() < 1e-9,
            "{} vs {want}",
            volume(&v, &t)
        );
    }

    #[test]
    fn circular_extrusions_are_closed_polygonal_prisms() {
        let n = 40;
        let poly = |r: f64| 0.5 * n as f64 * r * r * (std::f64::consts::TAU / n as f64).sin();
        let side = |r: f64| n as f64 * 2.0 * r * (std::f64::consts::PI / n as f64).sin();
        let place = DMat4::from_translation(DVec3::new(1.0, 2.0, 0.0));
        // Upright solid: volume = polygon area x depth; area = 2 caps + walls.
        let (v, t) = extruded_circle(0.5, None, n, place, DVec3::Z, 3.0);
        assert!((volume(&v, &t) - poly(0.5) * 3.0).abs() < 1e-12);
        assert!((area(&v, &t) - (2.0 * poly(0.5) + side(0.5) * 3.0)).abs() < 1e-12);
        // Oblique and downwards, hollow: volume = annulus x depth x |cos|, still outward.
        let d = DVec3::new(0.6, 0.0, -0.8);
        let (v, t) = extruded_circle(0.5, Some(0.4), n, place, d, 2.0);
        let want = (poly(0.5) - poly(0.4)) * 2.0 * 0.8;
        assert!(
            (volume(&v, &t) - want).abs() < 1e-12,
            "{} vs {want}",
            volume(&v, &t)
        );
        // Chord rule: sagitta r (1 - cos(pi / n)) within the tolerance, n - 1 not.
        for (r, tol) in [(3.0, 0.005), (0.05, 0.001), (10.0, 0.002)] {
            let k = circle_segments(r, tol);
            let sag = |k: usize| r * (1.0 - (std::f64::consts::PI / k as f64).cos());
            assert!(
                sag(k) <= tol && (k == 8 || sag(k - 1) > tol),
                "{r} {tol} {k}"
            );
        }
    }

    #[test]
    fn trims_by_edge_parameter_and_ear_clips_concave_polygons() {
        let pts = [(0., 0.), (1., 0.), (1., 1.), (0., 1.)].map(|(x, y)| DVec3::new(x, y, 0.0));
        let t = trim_polyline(&pts, Some(0.5), Some(2.0)).unwrap();
        assert_eq!(
            t,
            vec![
                DVec3::new(0.5, 0., 0.),
                DVec3::new(1., 0., 0.),
                DVec3::new(1., 1., 0.)
            ]
        );
        assert!(trim_polyline(&pts, Some(2.0), Some(1.0)).is_none());
        let star: Vec<DVec2> = (0..10)
            .map(|i| {
                let r = if i % 2 == 0 { 1.0 } else { 0.4 };
                let a = i as f64 * std::f64::consts::PI / 5.0;
                DVec2::new(r * a.cos(), r * a.sin())
            })
            .collect();
        let tris = ear_clip(&star).unwrap();
        assert_eq!(tris.len(), 8);
        let sum: f64 = tris
            .iter()
            .map(|t| {
                0.5 * (star[t[1]] - star[t[0]])
                    .perp_dot(star[t[2]] - star[t[0]])
                    .abs()
            })
            .sum();
        let want: f64 = 0.5
            * (0..10)
                .map(|i| star[i].perp_dot(star[(i + 1) % 10]))
                .sum::<f64>();
        assert!((sum - want).abs() < 1e-12);
    }
}
