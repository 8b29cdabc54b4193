//! Entity substitution: geometry we evaluate ourselves, handed to the kernel as plain IFC.
//!
//! Where the kernel evaluates an entity wrongly (see [`super::ifc_sweep`] and
//! [`super::ifc_alignment`]), we compute the result from the file and rewrite the entity
//! into a form the kernel reads exactly: a swept solid becomes an `IfcTriangulatedFaceSet`
//! with the same instance id, a linear placement gets its `CartesianPosition`. New helper
//! entities get fresh ids above the file's largest. The rewritten text is what the geometry
//! pass reads, so every reference to the substituted id keeps working.

use glam::{DMat4, DVec3};
use ifc_lite_core::{AttributeValue, DecodedEntity, EntityDecoder, EntityScanner};
use rustc_hash::FxHashMap;
use std::fmt::Write;

/// Replacement texts for entity instances, and the id allocator for helper entities.
pub(crate) struct Rewrites {
    next_id: u32,
    by_id: FxHashMap<u32, String>,
}

impl Rewrites {
    /// Starts allocating helper ids above `max_id`.
    pub(crate) fn new(max_id: u32) -> Self {
        Self {
            next_id: max_id + 1,
            by_id: FxHashMap::default(),
        }
    }

    /// A fresh instance id.
    pub(crate) fn fresh(&mut self) -> u32 {
        let id = self.next_id;
        self.next_id += 1;
        id
    }

    /// Replaces instance `id` by `text` (one or more complete `#n=...;` records, the first
    /// of which must define `#id`).
    pub(crate) fn replace(&mut self, id: u32, text: String) {
        self.by_id.insert(id, text);
    }

    /// Replaces the solid `id` by an `IfcTriangulatedFaceSet` of `vertices` (in the solid's
    /// frame, file units) placed by `position`, with a fresh helper id for its point list.
    pub(crate) fn replace_with_face_set(
        &mut self,
        id: u32,
        position: DMat4,
        vertices: &[DVec3],
        triangles: &[[u32; 3]],
    ) {
        let pid = self.fresh();
        let points: Vec<DVec3> = vertices
            .iter()
            .map(|&p| position.transform_point3(p))
            .collect();
        self.replace(id, triangulated_face_set(id, pid, &points, triangles));
    }

    /// True when nothing is substituted.
    pub(crate) fn is_empty(&self) -> bool {
        self.by_id.is_empty()
    }

    /// The text with every substituted record replaced.
    pub(crate) fn apply(&self, content: &[u8]) -> Vec<u8> {
        let extra: usize = self.by_id.values().map(String::len).sum();
        let mut out = Vec::with_capacity(content.len() + extra);
        let mut scanner = EntityScanner::new(content);
        let mut copied = 0;
        while let Some((id, _, start, end)) = scanner.next_entity() {
            if let Some(t) = self.by_id.get(&id) {
                out.extend_from_slice(&content[copied..start]);
                out.extend_from_slice(t.as_bytes());
                copied = end;
            }
        }
        out.extend_from_slice(&content[copied..]);
        out
    }
}

/// Writes `v` as a STEP real (always with a decimal point) that reads back as the same f64.
pub(crate) fn real(out: &mut String, v: f64) {
    if v == v.trunc() && v.abs() < 1e15 {
        let _ = write!(out, "{v:.1}");
        return;
    }
    let s = format!("{v:?}");
    match s.find('e') {
        Some(p) if !s[..p].contains('.') => {
            let _ = write!(out, "{}.E{}", &s[..p], &s[p + 1..]);
        }
        Some(p) => {
            let _ = write!(out, "{}E{}", &s[..p], &s[p + 1..]);
        }
        None => out.push_str(&s),
    }
}

/// Appends `(x,y,z)` as STEP reals.
pub(crate) fn real_tuple(out: &mut String, v: DVec3) {
    out.push('(');
    for (k, c) in v.to_array().into_iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        real(out, c);
    }
    out.push(')');
}

/// Appends `#id=IFCCARTESIANPOINTLIST3D(((x,y,z),...));`.
fn point_list_3d(out: &mut String, id: u32, points: &[DVec3]) {
    let _ = write!(out, "#{id}=IFCCARTESIANPOINTLIST3D((");
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        real_tuple(out, *p);
    }
    out.push_str("));");
}

/// `#id=IFCTRIANGULATEDFACESET(...)` over `points` (written as helper `#pid`), 1-based indices.
fn triangulated_face_set(id: u32, pid: u32, points: &[DVec3], triangles: &[[u32; 3]]) -> String {
    let mut s = String::with_capacity(48 * points.len() + 24 * triangles.len());
    let _ = write!(s, "#{id}=IFCTRIANGULATEDFACESET(#{pid},$,.T.,(");
    for (i, t) in triangles.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        let _ = write!(s, "({},{},{})", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s.push_str("),$);\n");
    point_list_3d(&mut s, pid, points);
    s
}

/// Decodes `id`, or `None` when it does not decode.
pub(crate) fn entity(dec: &mut EntityDecoder, id: u32) -> Option<DecodedEntity> {
    dec.decode_by_id(id).ok()
}

/// True when `e` is of IFC type `name` (case-insensitive, e.g. `"IfcPolyline"`).
pub(crate) fn is(e: &DecodedEntity, name: &str) -> bool {
    e.ifc_type.name().eq_ignore_ascii_case(name)
}

/// Coordinates of an `IfcCartesianPoint` or the ratios of an `IfcDirection` (2 or 3 values;
/// a missing z is 0).
pub(crate) fn coords(dec: &mut EntityDecoder, id: u32) -> Option<DVec3> {
    let e = entity(dec, id)?;
    let l = e.get_list(0)?;
    if !(2..=3).contains(&l.len()) {
        return None;
    }
    let mut c = [0.0; 3];
    for (k, v) in l.iter().enumerate() {
        c[k] = v.as_float().filter(|x| x.is_finite())?;
    }
    Some(DVec3::from_array(c))
}

/// The optional direction at attribute `i` of `e`, normalised: `Some(None)` when absent or
/// of (near) zero length, so that the default applies; `None` when unreadable.
pub(crate) fn optional_direction(
    dec: &mut EntityDecoder,
    e: &DecodedEntity,
    i: usize,
) -> Option<Option<DVec3>> {
    match ref_at(e, i) {
        None => Some(None),
        Some(r) => {
            let v = coords(dec, r)?;
            Some((v.length() > 1e-12).then(|| v.normalize()))
        }
    }
}

/// The optional `IfcAxis2Placement` at attribute `i` of `e`: identity when absent, `None`
/// when unreadable.
pub(crate) fn optional_placement(
    dec: &mut EntityDecoder,
    e: &DecodedEntity,
    i: usize,
) -> Option<DMat4> {
    match e.get(i) {
        Some(a) if !a.is_null() => axis2_placement(dec, a.as_entity_ref()?),
        _ => Some(DMat4::IDENTITY),
    }
}

/// The attribute at `i` as a reference, when it is one.
pub(crate) fn ref_at(e: &DecodedEntity, i: usize) -> Option<u32> {
    e.get(i).and_then(AttributeValue::as_entity_ref)
}

/// Matrix of an `IfcAxis2Placement3D` (or 2D, in its plane): columns x, y, z, origin.
/// `None` for anything else or unreadable data.
pub(crate) fn axis2_placement(dec: &mut EntityDecoder, id: u32) -> Option<DMat4> {
    use glam::DVec4;
    let e = entity(dec, id)?;
    let three = is(&e, "IfcAxis2Placement3D");
    if !three && !is(&e, "IfcAxis2Placement2D") {
        return None;
    }
    let o = coords(dec, ref_at(&e, 0)?)?;
    let (z, xr) = if three {
        (
            optional_direction(dec, &e, 1)?.unwrap_or(DVec3::Z),
            optional_direction(dec, &e, 2)?,
        )
    } else {
        (DVec3::Z, optional_direction(dec, &e, 1)?)
    };
    let xr = xr.unwrap_or(if z.x.abs() < 0.9 { DVec3::X } else { DVec3::Y });
    let x = (xr - z * xr.dot(z)).try_normalize()?;
    let y = z.cross(x);
    Some(DMat4::from_cols(
        x.extend(0.0),
        y.extend(0.0),
        z.extend(0.0),
        DVec4::new(o.x, o.y, o.z, 1.0),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_are_replaced_by_id_and_reals_read_back() {
        let src = b"DATA;\n#1=IFCA(1.);\n#2=IFCB(#1);\n#3=IFCC(#2);\nENDSEC;\n";
        let mut r = Rewrites::new(3);
        let id = r.fresh();
        assert_eq!(id, 4);
        r.replace(2, format!("#2=IFCD(#{id});#{id}=IFCE();"));
        let out = String::from_utf8(r.apply(src)).unwrap();
        assert_eq!(
            out,
            "DATA;\n#1=IFCA(1.);\n#2=IFCD(#4);#4=IFCE();\n#3=IFCC(#2);\nENDSEC;\n"
        );
        for v in [0.1, -3.0, 1e-7, 451296.69924353, 2.0f64.sqrt()] {
            let mut s = String::new();
            real(&mut s, v);
            assert_eq!(s.parse::<f64>().unwrap(), v, "{s}");
            assert!(s.contains('.') || s.contains('e'), "{s} is a STEP real");
        }
    }
}
