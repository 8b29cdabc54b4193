//! The exact curved surfaces of IFC geometry ([`geom::analytic`] patches): what the file
//! defines by circles, so the scanner can intersect the true surface instead of its facets.
//!
//! Items are read in their own frame and file units:
//! - `IfcExtrudedAreaSolid` of a profile with arcs (circle and hollow-circle profiles, arcs in
//!   arbitrary profiles) extruded perpendicular to the profile: a cylinder per arc, plus the
//!   disk or annulus caps of circle profiles;
//! - `IfcRevolvedAreaSolid`: each line and arc of the profile revolved about the axis (a
//!   cylinder, cone, annulus, sphere or torus);
//! - `IfcSweptDiskSolid`: a cylinder per line and a torus per arc of the directrix;
//! - `IfcRightCircularCylinder`, `IfcSphere`; both operands of booleans.
//!
//! [`element_surfaces`] walks a product's representation (the items the mesh path renders,
//! mapped items included), and moves every item's patches by its placement into world metres.
//! Only similarities keep circles circles: items under a shear or a non-uniform scale keep no
//! patches (the scene then falls back to the smooth surface through corner normals).

use geom::analytic::{Frame, Meridian, Patch};
use geom::{DMat4, DVec3};
use glam::DVec2;
use ifc_lite_core::{AttributeValue, DecodedEntity, EntityDecoder, IfcType};
use ifc_lite_geometry::representation::{
    Flow, MappedLevel, NestedMaps, RepresentationWalk, Select, WalkCtx, WalkRefusal, WalkVisitor,
    MAX_WALK_LEVELS,
};
use ifc_lite_geometry::{AnalyticCurveSegment, AnalyticStatus, GeometryRouter};
use rustc_hash::FxHashMap;
use std::f64::consts::TAU;

/// More patches than this on one element are not worth tagging triangles against (a swept
/// disk along a long polyline): such elements keep the smooth fallback.
const MAX_PATCHES: usize = 256;
/// Nesting bound for boolean operand trees.
const MAX_BOOLEAN_DEPTH: u32 = 16;

/// Patches of items the geometry pass no longer sees as written (circular extrusions we
/// rewrite into face sets), by item id, in the item's frame and file units.
pub(crate) type ItemPatches = FxHashMap<u32, Vec<Patch>>;

/// The patches of an `IfcExtrudedAreaSolid` `id` (file units, the solid's frame including
/// its Position), when its profile has arcs and it is extruded perpendicular to the profile.
pub(crate) fn extrusion_patches(dec: &mut EntityDecoder, id: u32) -> Option<Vec<Patch>> {
    let e = dec.decode_by_id(id).ok()?;
    let profile = dec.decode_by_id(e.get_ref(0)?).ok()?;
    let (segments, place2) = profile_segments(dec, &profile)?;
    let position = placement3(dec, &e, 1)?;
    let axis = direction(dec, e.get_ref(2)?)?;
    let depth = e.get_float(3).filter(|d| d.is_finite() && *d > 0.0)?;
    if axis.x.abs() > 1e-9 || axis.y.abs() > 1e-9 {
        return None; // oblique: an elliptic cylinder
    }
    let height = depth * axis.z.abs();
    let mut out = vec![];
    let mut circles = vec![];
    for seg in &segments {
        let AnalyticCurveSegment::Arc {
            center,
            normal,
            x_axis,
            radius,
            start_angle,
            sweep_angle,
        } = seg
        else {
            continue;
        };
        let c = place2.transform_point3(DVec3::from_array(*center));
        let n = place2.transform_vector3(DVec3::from_array(*normal));
        let x = place2.transform_vector3(DVec3::from_array(*x_axis));
        let z = DVec3::Z * axis.z.signum();
        let frame = Frame::new(c, z, x)?;
        let (phi0, phi_sweep) = angle_range(*start_angle, *sweep_angle, n.dot(z));
        let (a, b) = (DVec2::new(*radius, 0.0), DVec2::new(*radius, height));
        out.push(Patch {
            frame,
            meridian: Meridian::Line { a, b },
            phi0,
            phi_sweep,
        });
        if sweep_angle.abs() >= TAU - 1e-9 {
            circles.push((frame, *radius));
        }
    }
    out.extend(caps(&circles, height));
    let out: Option<Vec<Patch>> = out.iter().map(|p| p.transformed(&position)).collect();
    out.filter(|v| !v.is_empty())
}

/// The boundary segments of a profile in its own coordinates, and its Position. Circle and
/// hollow-circle profiles are read here (full circles); other profiles through the kernel's
/// exact profile reader.
fn profile_segments(
    dec: &mut EntityDecoder,
    profile: &DecodedEntity,
) -> Option<(Vec<AnalyticCurveSegment>, DMat4)> {
    let circle = |radius: f64| AnalyticCurveSegment::Arc {
        center: [0.0; 3],
        normal: [0.0, 0.0, 1.0],
        x_axis: [1.0, 0.0, 0.0],
        radius,
        start_angle: 0.0,
        sweep_angle: TAU,
    };
    match profile.ifc_type {
        IfcType::IfcCircleProfileDef | IfcType::IfcCircleHollowProfileDef => {
            let place2 = placement2(dec, profile, 2)?;
            let r = profile.get_float(3).filter(|r| r.is_finite() && *r > 0.0)?;
            let mut segs = vec![circle(r)];
            if profile.ifc_type == IfcType::IfcCircleHollowProfileDef {
                let w = profile.get_float(4).filter(|w| *w > 0.0 && *w < r)?;
                segs.push(circle(r - w));
            }
            Some((segs, place2))
        }
        IfcType::IfcRectangleProfileDef | IfcType::IfcRectangleHollowProfileDef => {
            let place2 = placement2(dec, profile, 2)?;
            let (x, y) = (profile.get_float(3)? / 2.0, profile.get_float(4)? / 2.0);
            let mut segs = rectangle(x, y);
            if profile.ifc_type == IfcType::IfcRectangleHollowProfileDef {
                let w = profile.get_float(5).filter(|w| *w > 0.0 && *w < x.min(y))?;
                let rounded = [6, 7]
                    .iter()
                    .any(|&k| profile.get_float(k).is_some_and(|r| r > 0.0));
                if rounded {
                    return None; // fillets: quarter circles the kernel may place differently
                }
                segs.extend(rectangle(x - w, y - w));
            }
            Some((segs, place2))
        }
        IfcType::IfcIShapeProfileDef => {
            let place2 = placement2(dec, profile, 2)?;
            let f = |k: usize| profile.get_float(k).filter(|v| v.is_finite());
            let (b, d) = (f(3)? / 2.0, f(4)? / 2.0);
            let (tw, tf) = (f(5)?, f(6)?);
            let r = f(7).unwrap_or(0.0);
            if f(8).is_some_and(|v| v != 0.0) || f(9).is_some_and(|v| v != 0.0) {
                return None; // flange edge radii and slopes: not read here
            }
            Some((i_shape(b, d, tw / 2.0, tf, r), place2))
        }
        _ => {
            let p = ifc_lite_geometry::extract_analytic_profile(profile, dec);
            if p.status != AnalyticStatus::Complete {
                return None;
            }
            let place2 = p
                .profile_position
                .map_or(DMat4::IDENTITY, |m| DMat4::from_cols_array(&m));
            Some((
                p.loops.into_iter().flat_map(|l| l.segments).collect(),
                place2,
            ))
        }
    }
}

/// The four sides of the rectangle `[-x, x] × [-y, y]`.
fn rectangle(x: f64, y: f64) -> Vec<AnalyticCurveSegment> {
    let c = [[-x, -y, 0.0], [x, -y, 0.0], [x, y, 0.0], [-x, y, 0.0]];
    (0..4)
        .map(|i| AnalyticCurveSegment::Line {
            start: c[i],
            end: c[(i + 1) % 4],
        })
        .collect()
}

/// The outline of an I shape (half width `b`, half depth `d`, half web `w`, flange `tf`,
/// fillet radius `r`): per quadrant the flange's outer, edge and inner lines, the web line
/// and the fillet arc.
fn i_shape(b: f64, d: f64, w: f64, tf: f64, r: f64) -> Vec<AnalyticCurveSegment> {
    let inner = d - tf;
    let mut out = vec![];
    for (sx, sy) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)] {
        let p = |x: f64, y: f64| [sx * x, sy * y, 0.0];
        let line = |a: [f64; 3], e: [f64; 3]| AnalyticCurveSegment::Line { start: a, end: e };
        out.push(line(p(0.0, d), p(b, d)));
        out.push(line(p(b, d), p(b, inner)));
        out.push(line(p(b, inner), p(w + r, inner)));
        out.push(line(p(w, inner - r), p(w, 0.0)));
        if r > 0.0 {
            // The fillet spans the quadrant facing the web-flange corner: from the flange
            // (angle 90° in the first quadrant) to the web (180°), mirrored.
            let a = |deg: f64| {
                let (c, s) = (deg.to_radians().cos() * sx, deg.to_radians().sin() * sy);
                s.atan2(c)
            };
            let (a0, a1) = (a(90.0), a(180.0));
            let sweep = (a1 - a0 + std::f64::consts::PI).rem_euclid(TAU) - std::f64::consts::PI;
            out.push(AnalyticCurveSegment::Arc {
                center: p(w + r, inner - r),
                normal: [0.0, 0.0, 1.0],
                x_axis: [1.0, 0.0, 0.0],
                radius: r,
                start_angle: a0,
                sweep_angle: sweep,
            });
        }
    }
    out
}

/// An `IfcDirection`'s unit vector.
fn direction(dec: &mut EntityDecoder, id: u32) -> Option<DVec3> {
    let d = dec.decode_by_id(id).ok()?;
    let AttributeValue::List(v) = d.get(0)? else {
        return None;
    };
    let c: Vec<f64> = v.iter().filter_map(|x| x.as_float()).collect();
    let v = match c.as_slice() {
        [x, y] => DVec3::new(*x, *y, 0.0),
        [x, y, z] => DVec3::new(*x, *y, *z),
        _ => return None,
    };
    v.try_normalize()
}

/// Disk caps of one full circle, annulus caps of two concentric ones, at both ends.
fn caps(circles: &[(Frame, f64)], height: f64) -> Vec<Patch> {
    let (lo, hi) = match circles {
        [(_, r)] => (0.0, *r),
        [(f1, r1), (f2, r2)] if (f1.origin - f2.origin).length() <= 1e-9 * r1.max(*r2) => {
            (r1.min(*r2), r1.max(*r2))
        }
        _ => return vec![],
    };
    let frame = circles[0].0;
    [0.0, height]
        .map(|h| {
            let (a, b) = (DVec2::new(lo, h), DVec2::new(hi, h));
            Patch::full(frame, Meridian::Line { a, b })
        })
        .to_vec()
}

/// An arc's angle range `(start, sweep > 0)` about an axis, from its own start and signed
/// sweep about its normal; `orientation` < 0 when the normal points against the axis.
fn angle_range(start: f64, sweep: f64, orientation: f64) -> (f64, f64) {
    let s = if orientation < 0.0 { -1.0 } else { 1.0 };
    let (a, w) = (s * start, s * sweep);
    if w < 0.0 {
        (a + w, -w)
    } else {
        (a, w)
    }
}

/// The patches of one representation item (file units, the item's frame). `rewritten`:
/// patches of items replaced before the geometry pass.
fn item_patches(
    dec: &mut EntityDecoder,
    item: &DecodedEntity,
    rewritten: &ItemPatches,
    depth: u32,
) -> Option<Vec<Patch>> {
    if let Some(p) = rewritten.get(&item.id) {
        return Some(p.clone());
    }
    match item.ifc_type {
        IfcType::IfcExtrudedAreaSolid => extrusion_patches(dec, item.id),
        IfcType::IfcRevolvedAreaSolid => revolved_patches(dec, item),
        IfcType::IfcSweptDiskSolid => swept_disk_patches(dec, item),
        IfcType::IfcRightCircularCylinder => cylinder_primitive(dec, item),
        IfcType::IfcSphere => sphere_primitive(dec, item),
        IfcType::IfcBooleanResult | IfcType::IfcBooleanClippingResult
            if depth < MAX_BOOLEAN_DEPTH =>
        {
            let mut out = vec![];
            for k in [1, 2] {
                let Some(op) = item.get_ref(k).and_then(|id| dec.decode_by_id(id).ok()) else {
                    continue;
                };
                out.extend(item_patches(dec, &op, rewritten, depth + 1).unwrap_or_default());
            }
            Some(out)
        }
        _ => None,
    }
}

/// An optional `IfcAxis2Placement3D` attribute as a matrix (identity when absent).
fn placement3(dec: &mut EntityDecoder, e: &DecodedEntity, attr: usize) -> Option<DMat4> {
    placement(dec, e, attr)
}

/// An optional `IfcAxis2Placement2D` attribute as a matrix (identity when absent).
fn placement2(dec: &mut EntityDecoder, e: &DecodedEntity, attr: usize) -> Option<DMat4> {
    placement(dec, e, attr)
}

fn placement(dec: &mut EntityDecoder, e: &DecodedEntity, attr: usize) -> Option<DMat4> {
    match e.get(attr) {
        None | Some(AttributeValue::Null) | Some(AttributeValue::Derived) => Some(DMat4::IDENTITY),
        Some(v) => {
            let p = dec.resolve_ref(v).ok()??;
            let m = ifc_lite_geometry::placement::Axis2Placement::read(&p, dec).ok()?;
            Some(DMat4::from_cols_slice(m.matrix().as_slice()))
        }
    }
}

/// Each line and arc of the profile revolved about the solid's axis.
fn revolved_patches(dec: &mut EntityDecoder, e: &DecodedEntity) -> Option<Vec<Patch>> {
    let profile = dec.decode_by_id(e.get_ref(0)?).ok()?;
    let (segs, place2) = profile_segments(dec, &profile)?;
    let position = placement3(dec, e, 1)?;
    let axis_e = dec.decode_by_id(e.get_ref(2)?).ok()?;
    let axis1 = ifc_lite_geometry::placement::Axis1Placement::read(&axis_e, dec).ok()?;
    let angle = e.get_float(3)? * dec.plane_angle_to_radians();
    let loc = DVec3::from_array(axis1.location);
    let a = DVec3::from_array(axis1.axis?).try_normalize()?;
    // The meridian's ρ direction: in the profile plane, perpendicular to the axis, on the
    // profile's side.
    // The profile lies on one side of the axis; take the side of its farthest point.
    let mut x = DVec3::Z.cross(a);
    let side = segs
        .iter()
        .map(|seg| match seg {
            AnalyticCurveSegment::Line { start, .. } => DVec3::from_array(*start),
            AnalyticCurveSegment::Arc { center, .. } => DVec3::from_array(*center),
        })
        .map(|p| (place2.transform_point3(p) - loc).dot(x))
        .max_by(|u, v| u.abs().total_cmp(&v.abs()))?;
    if side < 0.0 {
        x = -x;
    }
    let frame = Frame::new(loc, a, x)?;
    let to_m = |p: DVec3| DVec2::new((p - loc).dot(frame.x), (p - loc).dot(a));
    let (phi0, phi_sweep) = angle_range(0.0, angle, 1.0);
    let mut out = vec![];
    for seg in &segs {
        let meridian = match seg {
            AnalyticCurveSegment::Line { start, end } => Meridian::Line {
                a: to_m(place2.transform_point3(DVec3::from_array(*start))),
                b: to_m(place2.transform_point3(DVec3::from_array(*end))),
            },
            AnalyticCurveSegment::Arc {
                center,
                normal,
                x_axis,
                radius,
                start_angle,
                sweep_angle,
            } => {
                let c3 = place2.transform_point3(DVec3::from_array(*center));
                let xa = place2.transform_vector3(DVec3::from_array(*x_axis));
                let n = place2.transform_vector3(DVec3::from_array(*normal));
                let ya = n.cross(xa);
                let start = xa * start_angle.cos() + ya * start_angle.sin();
                let m = |v: DVec3| DVec2::new(v.dot(frame.x), v.dot(a));
                let (mx, my) = (m(xa), m(ya));
                let orient = mx.x * my.y - mx.y * my.x;
                let s = m(start);
                Meridian::Arc {
                    c: to_m(c3),
                    r: *radius,
                    a0: s.y.atan2(s.x),
                    sweep: sweep_angle * orient.signum(),
                }
            }
        };
        out.push(Patch {
            frame,
            meridian,
            phi0,
            phi_sweep,
        });
    }
    merge_collinear(&mut out);
    out.iter().map(|p| p.transformed(&position)).collect()
}

/// Joins straight meridians that continue each other (a face the kernel meshes whole may be
/// drawn as several collinear profile edges: an I shape's flange across its web).
fn merge_collinear(patches: &mut Vec<Patch>) {
    let line = |p: &Patch| match p.meridian {
        Meridian::Line { a, b } => Some((a, b)),
        Meridian::Arc { .. } => None,
    };
    let mut i = 0;
    while i < patches.len() {
        let mut merged = false;
        for j in (i + 1)..patches.len() {
            let (Some((a1, b1)), Some((a2, b2))) = (line(&patches[i]), line(&patches[j])) else {
                continue;
            };
            let tol = 1e-9 * (a1.length() + b1.length() + a2.length() + b2.length()).max(1.0);
            let d = (b1 - a1).normalize_or_zero();
            let off = |q: DVec2| (q - a1).perp_dot(d).abs();
            if off(a2) > tol || off(b2) > tol {
                continue;
            }
            let shared = [a2, b2]
                .iter()
                .any(|q| (*q - a1).length() <= tol || (*q - b1).length() <= tol);
            if !shared {
                continue;
            }
            let ends = [a1, b1, a2, b2];
            let s = |q: &DVec2| (*q - a1).dot(d);
            let lo = *ends
                .iter()
                .min_by(|x, y| s(x).total_cmp(&s(y)))
                .expect("four ends");
            let hi = *ends
                .iter()
                .max_by(|x, y| s(x).total_cmp(&s(y)))
                .expect("four ends");
            patches[i].meridian = Meridian::Line { a: lo, b: hi };
            patches.remove(j);
            merged = true;
            break;
        }
        if !merged {
            i += 1;
        }
    }
}

/// A cylinder per line and a torus per arc of the directrix (outer and inner walls).
fn swept_disk_patches(dec: &mut EntityDecoder, e: &DecodedEntity) -> Option<Vec<Patch>> {
    let disk = ifc_lite_geometry::extract_swept_disk(e, dec).ok()?;
    if disk.status != AnalyticStatus::Complete {
        return None;
    }
    let radii: Vec<f64> = std::iter::once(disk.radius)
        .chain(disk.inner_radius)
        .collect();
    let mut out = vec![];
    for seg in &disk.segments {
        for &r in &radii {
            match seg {
                AnalyticCurveSegment::Line { start, end } => {
                    let (s, e) = (DVec3::from_array(*start), DVec3::from_array(*end));
                    out.push(Patch::cylinder(s, e - s, r, (e - s).length())?);
                }
                AnalyticCurveSegment::Arc {
                    center,
                    normal,
                    x_axis,
                    radius,
                    start_angle,
                    sweep_angle,
                } => {
                    let f = Frame::new(
                        DVec3::from_array(*center),
                        DVec3::from_array(*normal),
                        DVec3::from_array(*x_axis),
                    )?;
                    let (phi0, sweep) = angle_range(*start_angle, *sweep_angle, 1.0);
                    out.push(Patch::torus(f, *radius, r, phi0, sweep));
                }
            }
        }
    }
    Some(out)
}

/// `IfcRightCircularCylinder`: Position, Height, Radius; side and caps.
fn cylinder_primitive(dec: &mut EntityDecoder, e: &DecodedEntity) -> Option<Vec<Patch>> {
    let position = placement3(dec, e, 0)?;
    let (h, r) = (e.get_float(1)?, e.get_float(2)?);
    let side = Patch::cylinder(DVec3::ZERO, DVec3::Z, r, h)?;
    let mut out = vec![side];
    out.extend(caps(&[(side.frame, r)], h));
    out.iter().map(|p| p.transformed(&position)).collect()
}

/// `IfcSphere`: Position, Radius.
fn sphere_primitive(dec: &mut EntityDecoder, e: &DecodedEntity) -> Option<Vec<Patch>> {
    let position = placement3(dec, e, 0)?;
    let r = e.get_float(1)?;
    let frame = Frame::new(DVec3::ZERO, DVec3::Z, DVec3::X)?;
    let half = std::f64::consts::PI;
    let meridian = Meridian::Arc {
        c: DVec2::ZERO,
        r,
        a0: -half / 2.0,
        sweep: half,
    };
    Patch::full(frame, meridian)
        .transformed(&position)
        .map(|p| vec![p])
}

/// Collects the patches of a product's rendered items in world metres.
struct Collector<'a> {
    router: &'a GeometryRouter,
    element: &'a DecodedEntity,
    rewritten: &'a ItemPatches,
    /// File units → world metres after the item frames (the unit scale, the importer's axis
    /// convention).
    to_world: DMat4,
    placement: Option<DMat4>,
    /// Mapped-item frames entered (product placement composed in).
    frames: Vec<Option<DMat4>>,
    out: Vec<Patch>,
    /// An item whose patches could not be placed: the element keeps none (a partial set
    /// would tag some facets and leave their neighbours).
    failed: bool,
}

impl Collector<'_> {
    fn frame(&mut self, dec: &mut EntityDecoder) -> Option<DMat4> {
        if let Some(f) = self.frames.last() {
            return *f;
        }
        if self.placement.is_none() {
            let m = self
                .router
                .resolve_scaled_placement(self.element, dec)
                .ok()?;
            self.placement = Some(DMat4::from_cols_array(&m));
        }
        self.placement
    }
}

impl WalkVisitor for Collector<'_> {
    fn item(&mut self, item: &DecodedEntity, _at: &WalkCtx<'_>, dec: &mut EntityDecoder) -> Flow {
        let Some(patches) = item_patches(dec, item, self.rewritten, 0) else {
            return Flow::Continue;
        };
        let Some(frame) = self.frame(dec) else {
            self.failed = true;
            return Flow::Stop;
        };
        let scale = DMat4::from_scale(DVec3::splat(self.router.unit_scale()));
        let m = self.to_world * frame * scale;
        for p in patches {
            match p.transformed(&m) {
                Some(p) => self.out.push(p),
                None => {
                    self.failed = true;
                    return Flow::Stop;
                }
            }
        }
        if self.out.len() > MAX_PATCHES {
            self.failed = true;
            return Flow::Stop;
        }
        Flow::Continue
    }

    fn enter_map(
        &mut self,
        level: &MappedLevel,
        _at: &WalkCtx<'_>,
        dec: &mut EntityDecoder,
    ) -> Flow {
        let parent = self.frame(dec);
        let m = self
            .router
            .resolve_scaled_mapped_item_transform(&level.item, &level.map, dec);
        let frame = match (parent, m) {
            (Some(p), Ok(Some(m))) => Some(p * DMat4::from_cols_array(&m)),
            (Some(p), Ok(None)) => Some(p),
            _ => None,
        };
        self.frames.push(frame);
        Flow::Continue
    }

    fn leave_map(&mut self, _level: &MappedLevel) {
        self.frames.pop();
    }

    fn refused(&mut self, _item: &DecodedEntity, _why: WalkRefusal, _ctx: &WalkCtx<'_>) {}
}

/// The exact curved surfaces of `product` in world metres (`to_world`: the importer's unit
/// scale and axis convention); empty when it has none or any could not be placed.
pub(crate) fn element_surfaces(
    router: &GeometryRouter,
    dec: &mut EntityDecoder,
    product: &DecodedEntity,
    rewritten: &ItemPatches,
    to_world: DMat4,
) -> Vec<Patch> {
    let walk = RepresentationWalk {
        select: Select::Meshed,
        nested: NestedMaps::Expand {
            max_depth: ifc_lite_core::MAX_MAPPED_ITEM_DEPTH,
            max_levels: MAX_WALK_LEVELS,
        },
    };
    let mut c = Collector {
        router,
        element: product,
        rewritten,
        to_world,
        placement: None,
        frames: vec![],
        out: vec![],
        failed: false,
    };
    if walk.product(product, dec, &mut c).is_err() || c.failed {
        return vec![];
    }
    c.out
}
