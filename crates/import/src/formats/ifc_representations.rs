//! Which representations of a product are meshed: one body per product, as IfcOpenShell does.
//!
//! The kernel meshes every representation of a body *type* (`MappedRepresentation`,
//! `SweptSolid`, `Brep` …). Some exporters list the same body twice: two `'Body'`
//! `IfcShapeRepresentation`s of one product whose items are the same `IfcMappedItem` (a
//! heating-system export: every fitting's area doubled, every triangle twice in the BVH), or
//! one item twice in a representation. Before meshing, each product's
//! `IfcProductDefinitionShape` is rewritten to keep its first `'Body'` representation and drop
//! the other `'Body'` ones and any other representation repeating items already kept; within a
//! representation, repeated items (the same instance, or mapped items with the same source and
//! target) are listed once. The representation used is recorded per product.

use super::ifc_rewrite::{entity, ref_at, Rewrites};
use ifc_lite_core::{AttributeValue, DecodedEntity, EntityDecoder};
use rustc_hash::{FxHashMap, FxHashSet};
use std::fmt::Write;

/// One `IfcShapeRepresentation` as listed by a product.
struct Representation {
    id: u32,
    context: Option<u32>,
    identifier: String,
    kind: String,
    items: Vec<u32>,
}

impl Representation {
    fn read(dec: &mut EntityDecoder, id: u32) -> Option<Representation> {
        let e = entity(dec, id)?;
        let text = |i: usize| {
            e.get(i)
                .and_then(AttributeValue::as_string)
                .unwrap_or("")
                .to_string()
        };
        Some(Representation {
            id,
            context: ref_at(&e, 0),
            identifier: text(1),
            kind: text(2),
            items: refs(&e, 3),
        })
    }
    fn is_body(&self) -> bool {
        self.identifier.eq_ignore_ascii_case("body")
    }
    /// `#id Body MappedRepresentation`: how `inspect` names it.
    fn label(&self) -> String {
        format!("#{} {} {}", self.id, self.identifier, self.kind)
    }
    fn record(&self) -> String {
        let mut s = format!("#{}=IFCSHAPEREPRESENTATION(", self.id);
        match self.context {
            Some(c) => {
                let _ = write!(s, "#{c}");
            }
            None => s.push('$'),
        }
        let _ = write!(s, ",'{}','{}',", self.identifier, self.kind);
        list(&mut s, &self.items);
        s + ");"
    }
}

fn refs(e: &DecodedEntity, i: usize) -> Vec<u32> {
    e.get_list(i)
        .map(|l| l.iter().filter_map(AttributeValue::as_entity_ref).collect())
        .unwrap_or_default()
}

fn list(s: &mut String, ids: &[u32]) {
    s.push('(');
    for (k, id) in ids.iter().enumerate() {
        if k > 0 {
            s.push(',');
        }
        let _ = write!(s, "#{id}");
    }
    s.push(')');
}

/// What identifies an item's geometry: a mapped item by its source and target, else itself.
fn item_key(dec: &mut EntityDecoder, id: u32) -> (u32, u32) {
    match entity(dec, id) {
        Some(e) if super::ifc_rewrite::is(&e, "IfcMappedItem") => {
            (ref_at(&e, 0).unwrap_or(id), ref_at(&e, 1).unwrap_or(0))
        }
        _ => (id, u32::MAX),
    }
}

/// What [`choose_bodies`] did.
#[derive(Default)]
pub(crate) struct BodyChoice {
    /// The representation used, per product id (`#id Body MappedRepresentation`).
    pub(crate) used: FxHashMap<u32, String>,
    /// Products whose representations were reduced.
    pub(crate) deduplicated: usize,
}

/// Chooses each product's body and rewrites the shapes listing it more than once.
pub(crate) fn choose_bodies(
    dec: &mut EntityDecoder,
    products: &[(u32, String)],
    rewrites: &mut Rewrites,
) -> BodyChoice {
    let mut out = BodyChoice::default();
    let mut done: FxHashSet<u32> = FxHashSet::default();
    for &(pid, _) in products {
        let Some(shape) = entity(dec, pid).and_then(|p| ref_at(&p, 6)) else {
            continue;
        };
        let Some(pds) = entity(dec, shape) else {
            continue;
        };
        let reps: Vec<Representation> = refs(&pds, 2)
            .into_iter()
            .filter_map(|r| Representation::read(dec, r))
            .collect();
        let (kept, changed) = keep(dec, reps);
        if let Some(first) = kept.iter().find(|r| r.is_body()).or(kept.first()) {
            out.used.insert(pid, first.label());
        }
        if changed && done.insert(shape) {
            out.deduplicated += 1;
            let mut s = format!("#{shape}=IFCPRODUCTDEFINITIONSHAPE($,$,");
            list(&mut s, &kept.iter().map(|r| r.id).collect::<Vec<_>>());
            rewrites.replace(shape, s + ");");
            for r in &kept {
                rewrites.replace(r.id, r.record());
            }
        }
    }
    out
}

/// The representations to keep (each with its items listed once) and whether anything changed.
fn keep(dec: &mut EntityDecoder, reps: Vec<Representation>) -> (Vec<Representation>, bool) {
    let mut seen: FxHashSet<(u32, u32)> = FxHashSet::default();
    let mut have_body = false;
    let mut changed = false;
    let mut kept = vec![];
    for mut r in reps {
        let before = r.items.len();
        r.items.retain(|&i| seen.insert(item_key(dec, i)));
        let repeats = r.items.len() < before;
        if (r.is_body() && have_body) || (r.items.is_empty() && before > 0) {
            changed = true;
            continue;
        }
        changed |= repeats;
        have_body |= r.is_body();
        kept.push(r);
    }
    (kept, changed)
}
