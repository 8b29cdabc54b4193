//! IFC reader (IFC2X3, IFC4, IFC4X3) wrapping the ifc-lite kernel (MPL-2.0).
//!
//! One [`Element`] per product with geometry (`IfcOpeningElement` and `IfcSpace` are excluded
//! by default); openings are cut (`IfcRelVoidsElement`). Semantics gathered per element, in
//! `Element::attributes`: `guid`, `ifc_class`, `predefined_type`, `object_type`, `tag`,
//! `type_class`, `type_name`, `type_predefined_type`, `storey`, `systems` (`;`-separated),
//! `nominal_diameter`, `profile_name`, and every single-valued property as
//! `pset:<set>.<property>`; material names go to `Element::materials`.
//! Elements whose geometry fails are skipped with a warning naming their GlobalId and the reason.

use crate::{Element, ImportError, ImportOptions, Model, SceneReader, SourceFile};
use geom::{DVec3, Mesh};
use ifc_lite_core::{AttributeValue, DecodedEntity, EntityDecoder, EntityScanner};
use ifc_lite_geometry::GeometryRouter;
use rustc_hash::FxHashMap;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

/// Reader for `.ifc` files.
pub struct IfcReader;

impl SceneReader for IfcReader {
    fn extensions(&self) -> &'static [&'static str] {
        &["ifc"]
    }
    fn read(&self, path: &Path, opts: &ImportOptions) -> Result<Model, ImportError> {
        let bytes = std::fs::read(path).map_err(|e| ImportError::Io {
            path: path.to_owned(),
            source: e,
        })?;
        let mut m = read_bytes(&bytes, path, opts)?;
        m.sources.push(SourceFile {
            path: path.display().to_string(),
            bytes: bytes.len() as u64,
        });
        Ok(m)
    }
}

use crate::ElementFailure as Failure;

fn unquote(v: &AttributeValue) -> Option<String> {
    match v {
        AttributeValue::String(s) => Some(ifc_lite_core::decode_ifc_string(s).to_string()),
        AttributeValue::Enum(s) => Some(s.clone()),
        AttributeValue::Integer(i) => Some(i.to_string()),
        AttributeValue::Float(f) => Some(format!("{f}")),
        AttributeValue::List(l) if !l.is_empty() => unquote(&l[l.len() - 1]),
        // Typed values IFCLABEL('x'), IFCPOSITIVELENGTHMEASURE(0.1): the inner value.
        _ => typed_inner(v),
    }
}

fn typed_inner(v: &AttributeValue) -> Option<String> {
    if let Some(s) = v.as_string() {
        return Some(ifc_lite_core::decode_ifc_string(s).to_string());
    }
    if let Some(f) = v.as_float() {
        return Some(format!("{f}"));
    }
    if let Some(e) = v.as_enum() {
        return Some(e.to_string());
    }
    None
}

fn attr_str(e: &DecodedEntity, i: usize) -> Option<String> {
    e.get(i).and_then(typed_inner).filter(|s| !s.is_empty())
}

/// First enumeration attribute at or after `from` (PredefinedType in practice).
fn first_enum_from(e: &DecodedEntity, from: usize) -> Option<String> {
    e.attributes
        .iter()
        .skip(from)
        .find_map(|a| a.as_enum().map(str::to_string))
}

/// Relationship entities of pass 1: (related objects, relating entity).
#[derive(Default)]
struct Relations {
    voids: FxHashMap<u32, Vec<u32>>,
    types: Vec<(Vec<u32>, u32)>,
    groups: Vec<(Vec<u32>, u32)>,
    contained: Vec<(Vec<u32>, u32)>,
    materials: Vec<(Vec<u32>, u32)>,
    properties: Vec<(Vec<u32>, u32)>,
    aggregates: Vec<(u32, Vec<u32>)>,
}

/// What pass 1 collects: the products with geometry, their relationships and the entities
/// bim2scan evaluates itself.
#[derive(Default)]
struct Pass1 {
    /// (id, entity class) of every product with geometry, in file order.
    products: Vec<(u32, String)>,
    rels: Relations,
    max_id: u32,
    own_sweeps: Vec<u32>,
    advanced_breps: Vec<u32>,
    linear_placements: Vec<u32>,
    /// (extrusion, its profile).
    extrusions: Vec<(u32, u32)>,
    circle_profiles: rustc_hash::FxHashSet<u32>,
    undecodable: usize,
}

/// Semantics per product id: attributes and material names.
#[derive(Default)]
struct Semantics {
    attributes: FxHashMap<u32, BTreeMap<String, String>>,
    materials: FxHashMap<u32, Vec<String>>,
}

/// Reads IFC text. `path` is used for messages and provenance.
pub fn read_bytes(bytes: &[u8], path: &Path, opts: &ImportOptions) -> Result<Model, ImportError> {
    check_header(bytes, path)?;
    let mut warnings = Vec::new();
    // Exporter compatibility patches, applied to a copy used by both passes.
    let content = super::ifc_compat::apply(bytes, path, &mut warnings);
    let content: &[u8] = &content;
    let mut decoder = EntityDecoder::new(content);
    let p1 = pass1(content, &mut decoder);
    if p1.undecodable > 0 {
        warnings.push(format!(
            "{}: {} relationship entities could not be decoded and were ignored",
            path.display(),
            p1.undecodable
        ));
    }
    let mut sem = semantics(&mut decoder, &p1.rels);
    let (mut rewrites, curved) =
        rewrite_entities(&mut decoder, content, &p1, opts, path, &mut warnings);
    let bodies =
        super::ifc_representations::choose_bodies(&mut decoder, &p1.products, &mut rewrites);
    if bodies.deduplicated > 0 {
        warnings.push(format!(
            "{}: {} products list their body more than once (a second 'Body' representation or a repeated item): meshed once",
            path.display(),
            bodies.deduplicated
        ));
    }
    for (id, rep) in bodies.used {
        add(&mut sem.attributes, id, "representation", rep);
    }
    let item_patches: super::ifc_analytic::ItemPatches = curved
        .iter()
        .filter_map(|&id| {
            Some((
                id,
                super::ifc_analytic::extrusion_patches(&mut decoder, id)?,
            ))
        })
        .collect();
    drop(decoder);
    let rewritten;
    let content: &[u8] = if !rewrites.is_empty() {
        rewritten = rewrites.apply(content);
        &rewritten
    } else {
        content
    };
    let results = pass2(content, &p1, &curved, &item_patches, path, opts);
    Ok(assemble(results, &mut sem, path, warnings))
}

/// A STEP file starts with `ISO-10303-21;` (after a byte-order mark or blanks).
fn check_header(bytes: &[u8], path: &Path) -> Result<(), ImportError> {
    let head = &bytes[..bytes.len().min(4096)];
    let head_s = String::from_utf8_lossy(head);
    if head_s
        .trim_start_matches('\u{feff}')
        .trim_start()
        .starts_with("ISO-10303-21")
    {
        return Ok(());
    }
    Err(ImportError::Syntax {
        path: path.to_owned(),
        line: 1,
        message: "not an IFC (STEP) file: it does not start with 'ISO-10303-21;'".into(),
    })
}

/// Pass 1: one scan over the entities for relationships, products and the entities we
/// evaluate ourselves (only relationships are decoded).
fn pass1(content: &[u8], decoder: &mut EntityDecoder) -> Pass1 {
    let mut scanner = EntityScanner::new(content);
    let mut p = Pass1::default();
    let r = &mut p.rels;
    while let Some((id, ty, start, end)) = scanner.next_entity() {
        p.max_id = p.max_id.max(id);
        let rel = match ty {
            "IFCSURFACECURVESWEPTAREASOLID" => {
                p.own_sweeps.push(id);
                false
            }
            "IFCADVANCEDBREP" => {
                p.advanced_breps.push(id);
                false
            }
            "IFCLINEARPLACEMENT" => {
                p.linear_placements.push(id);
                false
            }
            "IFCEXTRUDEDAREASOLID" => {
                if let Some(pr) = first_ref(&content[start..end]) {
                    p.extrusions.push((id, pr));
                }
                false
            }
            "IFCCIRCLEPROFILEDEF" | "IFCCIRCLEHOLLOWPROFILEDEF" => {
                p.circle_profiles.insert(id);
                false
            }
            "IFCRELVOIDSELEMENT"
            | "IFCRELDEFINESBYTYPE"
            | "IFCRELASSIGNSTOGROUP"
            | "IFCRELCONTAINEDINSPATIALSTRUCTURE"
            | "IFCRELASSOCIATESMATERIAL"
            | "IFCRELDEFINESBYPROPERTIES"
            | "IFCRELAGGREGATES" => true,
            "IFCOPENINGELEMENT" | "IFCOPENINGSTANDARDCASE" | "IFCSPACE" => false,
            t => {
                if ifc_lite_core::has_geometry_by_name(t) {
                    p.products.push((id, t.to_string()));
                }
                false
            }
        };
        if !rel {
            continue;
        }
        let e = match decoder.decode_at_with_id(id, start, end) {
            Ok(e) => e,
            Err(_) => {
                p.undecodable += 1;
                continue;
            }
        };
        match ty {
            "IFCRELVOIDSELEMENT" => {
                if let (Some(h), Some(o)) = (e.get_ref(4), e.get_ref(5)) {
                    r.voids.entry(h).or_default().push(o);
                }
            }
            "IFCRELDEFINESBYTYPE" => r
                .types
                .push((e.get_refs(4).unwrap_or_default(), e.get_ref(5).unwrap_or(0))),
            "IFCRELASSIGNSTOGROUP" => r
                .groups
                .push((e.get_refs(4).unwrap_or_default(), e.get_ref(6).unwrap_or(0))),
            "IFCRELCONTAINEDINSPATIALSTRUCTURE" => r
                .contained
                .push((e.get_refs(4).unwrap_or_default(), e.get_ref(5).unwrap_or(0))),
            "IFCRELASSOCIATESMATERIAL" => r
                .materials
                .push((e.get_refs(4).unwrap_or_default(), e.get_ref(5).unwrap_or(0))),
            "IFCRELDEFINESBYPROPERTIES" => r
                .properties
                .push((e.get_refs(4).unwrap_or_default(), e.get_ref(5).unwrap_or(0))),
            "IFCRELAGGREGATES" => r
                .aggregates
                .push((e.get_ref(4).unwrap_or(0), e.get_refs(5).unwrap_or_default())),
            _ => {}
        }
    }
    p
}

/// Adds attribute `k` = `v` to product `id`: the first value wins, except `systems`, which
/// collects every distinct system (`;`-separated).
fn add(sem: &mut FxHashMap<u32, BTreeMap<String, String>>, id: u32, k: &str, v: String) {
    let m = sem.entry(id).or_default();
    match m.get_mut(k) {
        Some(old) if k == "systems" => {
            if !old.split(';').any(|s| s == v) {
                old.push(';');
                old.push_str(&v);
            }
        }
        Some(_) => {}
        None => {
            m.insert(k.to_string(), v);
        }
    }
}

/// Semantics per product: type objects (class, name, PredefinedType, type property sets),
/// systems, storeys (inherited by aggregated parts), materials and property sets.
fn semantics(decoder: &mut EntityDecoder, rels: &Relations) -> Semantics {
    let mut out = Semantics::default();
    let (sem, mats) = (&mut out.attributes, &mut out.materials);
    for (objs, t) in &rels.types {
        if let Ok(te) = decoder.decode_by_id(*t) {
            let class = te.ifc_type.name().to_string();
            let name = attr_str(&te, 2);
            let pdt = first_enum_from(&te, 9);
            let tpsets = te.get_refs(5).unwrap_or_default();
            for o in objs {
                add(sem, *o, "type_class", class.clone());
                if let Some(n) = &name {
                    add(sem, *o, "type_name", n.clone());
                }
                if let Some(p) = &pdt {
                    add(sem, *o, "type_predefined_type", p.clone());
                }
            }
            for ps in tpsets {
                for (k, v) in property_set(decoder, ps) {
                    for o in objs {
                        add(sem, *o, &k, v.clone());
                    }
                }
            }
        }
    }
    for (objs, g) in &rels.groups {
        if let Ok(ge) = decoder.decode_by_id(*g) {
            if ge.ifc_type.name().to_ascii_uppercase().contains("SYSTEM") {
                let n = attr_str(&ge, 2).unwrap_or_else(|| format!("#{g}"));
                for o in objs {
                    add(sem, *o, "systems", n.clone());
                }
            }
        }
    }
    // Storeys: containment, inherited by aggregated parts.
    for (objs, s) in &rels.contained {
        if let Ok(se) = decoder.decode_by_id(*s) {
            let n = attr_str(&se, 2).unwrap_or_else(|| se.ifc_type.name().to_string());
            for o in objs {
                add(sem, *o, "storey", n.clone());
            }
        }
    }
    for _ in 0..3 {
        for (whole, parts) in &rels.aggregates {
            if let Some(st) = sem.get(whole).and_then(|m| m.get("storey")).cloned() {
                for p in parts {
                    add(sem, *p, "storey", st.clone());
                }
            }
        }
    }
    for (objs, m) in &rels.materials {
        let names = material_names(decoder, *m, 0);
        for o in objs {
            mats.entry(*o).or_default().extend(names.iter().cloned());
        }
    }
    for (objs, p) in &rels.properties {
        let props = property_set(decoder, *p);
        for o in objs {
            for (k, v) in &props {
                add(sem, *o, k, v.clone());
            }
        }
    }
    out
}

/// Entities we evaluate ourselves, substituted into the text the kernel reads: mitred
/// surface-curve sweeps, circular extrusions to the chord tolerance, linear placements.
/// Returns the rewrites and the extrusions that became curved face sets.
fn rewrite_entities(
    decoder: &mut EntityDecoder,
    content: &[u8],
    p1: &Pass1,
    opts: &ImportOptions,
    path: &Path,
    warnings: &mut Vec<String>,
) -> (super::ifc_rewrite::Rewrites, rustc_hash::FxHashSet<u32>) {
    let mut rewrites = super::ifc_rewrite::Rewrites::new(p1.max_id);
    let whole_range = super::ifc_compat::params_zero_one_mean_whole(content);
    let swept = p1
        .own_sweeps
        .iter()
        .filter(|&&id| super::ifc_sweep::rewrite(decoder, id, whole_range, &mut rewrites))
        .count();
    if swept > 0 {
        warnings.push(format!(
            "{}: {swept} IfcSurfaceCurveSweptAreaSolid swept by bim2scan (mitred along polylines, arcs, composite curves and B-splines on planes and cylinders){}",
            path.display(),
            if whole_range {
                " (StartParam 0 / EndParam 1 read as the whole directrix, as this exporter means)"
            } else {
                ""
            }
        ));
    }
    // Circular extrusions tessellated to the chord tolerance (file units).
    let unit = decoder.length_unit_scale() * opts.scale;
    let (tolerance, refine_only) = match opts.chord_tolerance {
        Some(t) => (t, None),
        None => (
            crate::DEFAULT_CHORD_TOLERANCE,
            Some(quality(opts.curve_quality).circle_profile_segments(36)),
        ),
    };
    let mut curved_rewrites: rustc_hash::FxHashSet<u32> = Default::default();
    if unit > 0.0 && unit.is_finite() {
        for &(id, profile) in &p1.extrusions {
            if p1.circle_profiles.contains(&profile)
                && super::ifc_sweep::rewrite_circular_extrusion(
                    decoder,
                    id,
                    tolerance / unit,
                    refine_only,
                    &mut rewrites,
                )
            {
                curved_rewrites.insert(id);
            }
        }
    }
    if !curved_rewrites.is_empty() {
        warnings.push(format!(
            "{}: {} circular extrusions tessellated to a {} mm chord tolerance",
            path.display(),
            curved_rewrites.len(),
            tolerance * 1000.0
        ));
    }
    if unit > 0.0 && unit.is_finite() {
        let trimmed = p1
            .advanced_breps
            .iter()
            .filter(|&&id| super::ifc_brep::rewrite(decoder, id, tolerance / unit, &mut rewrites))
            .count();
        if trimmed > 0 {
            warnings.push(format!(
                "{}: {trimmed} of {} IfcAdvancedBrep tessellated by bim2scan (curved faces trimmed by their bounds)",
                path.display(),
                p1.advanced_breps.len()
            ));
        }
    }
    let mut lp = super::ifc_alignment::LinearPlacements::default();
    let placed = p1
        .linear_placements
        .iter()
        .filter(|&&id| lp.rewrite(decoder, id, &mut rewrites))
        .count();
    if placed > 0 {
        warnings.push(format!(
            "{}: {placed} of {} IfcLinearPlacement evaluated on their alignment curves by bim2scan",
            path.display(),
            p1.linear_placements.len()
        ));
    }
    (rewrites, curved_rewrites)
}

/// Pass 2: geometry of every product, in parallel, results in product order.
fn pass2(
    content: &[u8],
    p1: &Pass1,
    curved_rewrites: &rustc_hash::FxHashSet<u32>,
    item_patches: &super::ifc_analytic::ItemPatches,
    path: &Path,
    opts: &ImportOptions,
) -> Vec<Result<Element, Failure>> {
    let index = Arc::new(ifc_lite_core::build_entity_index(content));
    // Georeferenced models (coordinates of hundreds of km): the kernel narrows positions to
    // f32, so have it subtract an anchor first (its own detector) and add it back in f64.
    let rtc = {
        let mut dec = EntityDecoder::with_arc_index(content, index.clone());
        let router = GeometryRouter::with_units(content, &mut dec);
        match router.detect_rtc_offset_for_file(content, &mut dec) {
            Some(ifc_lite_core::RtcVerdict::Large { anchor }) => anchor,
            _ => (0.0, 0.0, 0.0),
        }
    };
    let src = path.display().to_string();
    // Elements are handed out one at a time from a shared counter (a single wall's exact CSG
    // can take seconds), each worker keeping its decoder and router (and their caches);
    // results are put back in product order whatever the thread count.
    {
        let rtc3 = DVec3::new(rtc.0, rtc.1, rtc.2);
        let next = std::sync::atomic::AtomicUsize::new(0);
        let workers = rayon::current_num_threads().clamp(1, p1.products.len().max(1));
        // Plain scoped threads: the caller may itself be a rayon worker, and the workers
        // must not wait on each other inside the pool.
        let (index, voids, curved, products) =
            (&index, &p1.rels.voids, curved_rewrites, &p1.products);
        let src = &src;
        let next = &next;
        let work = move || {
            let mut dec = EntityDecoder::with_arc_index(content, index.clone());
            let mut router = GeometryRouter::with_units(content, &mut dec);
            router.set_tessellation_quality(quality(opts.curve_quality));
            router.set_rtc_offset(rtc);
            let mut out = Vec::new();
            loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((id, ty)) = products.get(i) else {
                    break;
                };
                out.push((
                    i,
                    build_element(
                        &router,
                        &mut dec,
                        *id,
                        ty,
                        voids,
                        src,
                        opts,
                        rtc3,
                        (curved, item_patches),
                    ),
                ));
            }
            out
        };
        let parts: Vec<Vec<(usize, Result<Element, Failure>)>> = std::thread::scope(|sc| {
            // A roomy stack: exact CSG on deep boolean trees recurses. A thread the system
            // refuses leaves its share to the others (or to this thread).
            let handles: Vec<_> = (0..workers)
                .filter_map(|_| {
                    std::thread::Builder::new()
                        .name("ifc-geometry".into())
                        .stack_size(32 << 20)
                        .spawn_scoped(sc, work)
                        .ok()
                })
                .collect();
            let mut parts: Vec<_> = handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                .collect();
            parts.push(work());
            parts
        });
        let mut all: Vec<(usize, Result<Element, Failure>)> = parts.into_iter().flatten().collect();
        all.sort_unstable_by_key(|(i, _)| *i);
        all.into_iter().map(|(_, r)| r).collect()
    }
}

/// The elements with their semantics, the failures and the warnings about them.
fn assemble(
    results: Vec<Result<Element, Failure>>,
    sem: &mut Semantics,
    path: &Path,
    mut warnings: Vec<String>,
) -> Model {
    let mut elements = Vec::new();
    let mut failures = Vec::new();
    for r in results {
        match r {
            Ok(mut e) => {
                let id: u32 = e.source_id.parse().unwrap_or(0);
                if let Some(s) = sem.attributes.remove(&id) {
                    for (k, v) in s {
                        e.attributes.entry(k).or_insert(v);
                    }
                }
                if let Some(m) = sem.materials.remove(&id) {
                    let mut seen = std::collections::BTreeSet::new();
                    e.materials = m.into_iter().filter(|x| seen.insert(x.clone())).collect();
                }
                derive_common(&mut e);
                e.source_id = e.attributes.get("guid").cloned().unwrap_or(e.source_id);
                e.label_source = e.attributes.get("ifc_class").cloned().unwrap_or_default();
                elements.push(e);
            }
            Err(f) => failures.push(f),
        }
    }
    let no_geom = failures.iter().filter(|f| f.reason == NO_GEOMETRY).count();
    for f in failures.iter().filter(|f| f.reason != NO_GEOMETRY).take(50) {
        warnings.push(format!(
            "{}: {} {} skipped: {}",
            path.display(),
            f.ifc_class,
            f.guid,
            f.reason
        ));
    }
    let failed = failures.len() - no_geom;
    if failed > 50 {
        warnings.push(format!(
            "{}: … {} more elements failed",
            path.display(),
            failed - 50
        ));
    }
    Model {
        elements,
        sources: vec![],
        warnings,
        failures,
    }
}

/// Reason recorded for products without a body representation.
pub const NO_GEOMETRY: &str = "no geometry";

fn derive_common(e: &mut Element) {
    let a = &mut e.attributes;
    let keys: Vec<(String, String)> = a
        .iter()
        .filter(|(k, _)| k.starts_with("pset:"))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    for (k, v) in keys {
        let prop = k.rsplit('.').next().unwrap_or("").to_ascii_lowercase();
        if !a.contains_key("nominal_diameter")
            && (prop == "nominaldiameter"
                || prop == "nominal diameter"
                || prop == "diameter"
                || prop == "outsidediameter"
                || prop == "size")
        {
            a.insert("nominal_diameter".into(), v.clone());
        }
        if !a.contains_key("profile_name")
            && (prop == "profilename"
                || prop == "profile"
                || prop == "section"
                || prop == "reference")
        {
            a.insert("profile_name".into(), v);
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn build_element(
    router: &GeometryRouter,
    dec: &mut EntityDecoder,
    id: u32,
    ty: &str,
    voids: &FxHashMap<u32, Vec<u32>>,
    src: &str,
    opts: &ImportOptions,
    rtc: DVec3,
    (curved_rewrites, item_patches): (
        &rustc_hash::FxHashSet<u32>,
        &super::ifc_analytic::ItemPatches,
    ),
) -> Result<Element, Failure> {
    if std::env::var_os("BIM2SCAN_IFC_TRACE").is_some() {
        eprintln!("ifc: #{id} {ty}");
    }
    let ent = dec.decode_by_id(id).map_err(|e| Failure {
        guid: format!("#{id}"),
        ifc_class: ty.to_string(),
        reason: format!("cannot decode: {e}"),
    })?;
    let guid = attr_str(&ent, 0).unwrap_or_else(|| format!("#{id}"));
    let class = ent.ifc_type.name().to_string();
    let class = if class.is_empty() || class == "Unknown" {
        ty.to_string()
    } else {
        class
    };
    let fail = |reason: String| Failure {
        guid: guid.clone(),
        ifc_class: class.clone(),
        reason,
    };
    if ent.get(6).is_none_or(|r| r.as_entity_ref().is_none()) {
        return Err(fail(NO_GEOMETRY.into()));
    }
    // Bound pathological boolean cascades per element (ifc-lite's deterministic budget).
    ifc_lite_geometry::kernel::budget::begin_element();
    let mesh = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        router.process_element_with_voids(&ent, dec, voids)
    }))
    .map_err(|_| fail("the geometry kernel panicked on this element".into()))?
    .map_err(|e| fail(format!("{e}")))?;
    if mesh.indices.is_empty() {
        return Err(fail(empty_body(dec, &ent)));
    }
    let o = rtc + DVec3::from_array(mesh.origin);
    let positions: Vec<DVec3> = mesh
        .positions
        .chunks_exact(3)
        .map(|p| opts.to_world(o + DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)))
        .collect();
    if positions.iter().any(|p| !p.is_finite()) {
        return Err(fail("non-finite coordinates".into()));
    }
    let n = positions.len() as u32;
    let indices: Vec<[u32; 3]> = mesh
        .indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .filter(|t| t.iter().all(|&i| i < n))
        .collect();
    let mut m = Mesh { positions, indices };
    m.remove_degenerate();
    if m.indices.is_empty() {
        return Err(fail(format!(
            "{} (only degenerate triangles)",
            empty_body(dec, &ent)
        )));
    }
    let mut attributes = BTreeMap::new();
    attributes.insert("guid".to_string(), guid.clone());
    attributes.insert("ifc_class".to_string(), class.clone());
    if let Some(p) = first_enum_from(&ent, 8) {
        attributes.insert("predefined_type".into(), p);
    }
    if let Some(s) = attr_str(&ent, 4) {
        attributes.insert("object_type".into(), s);
    }
    if let Some(s) = attr_str(&ent, 7) {
        attributes.insert("tag".into(), s);
    }
    attributes.insert("step_id".into(), format!("#{id}"));
    let curved = ent
        .get(6)
        .and_then(|r| r.as_entity_ref())
        .is_some_and(|rep| has_curved_geometry(dec, rep, curved_rewrites));
    let surfaces = if curved {
        super::ifc_analytic::element_surfaces(router, dec, &ent, item_patches, opts.world_matrix())
    } else {
        vec![]
    };
    Ok(Element {
        curved,
        surfaces,
        name: attr_str(&ent, 2).unwrap_or_default(),
        label_source: class,
        source: src.to_string(),
        source_id: id.to_string(),
        materials: vec![],
        attributes,
        mesh: m,
    })
}

/// Why a product with a representation has no mesh: what its representations hold (mapped
/// items followed to their source representation), so that nothing is dropped silently.
fn empty_body(dec: &mut EntityDecoder, product: &DecodedEntity) -> String {
    use super::ifc_rewrite::{entity, ref_at};
    fn items(dec: &mut EntityDecoder, rep: u32, depth: u32) -> Vec<String> {
        let Some(r) = entity(dec, rep) else {
            return vec![format!("#{rep} (unreadable)")];
        };
        let kind = r
            .get(2)
            .and_then(AttributeValue::as_string)
            .unwrap_or("")
            .to_string();
        let ids: Vec<u32> = r.get_refs(3).unwrap_or_default();
        let mut out = vec![];
        for id in ids {
            let Some(it) = entity(dec, id) else { continue };
            let name = it.ifc_type.name().to_string();
            let source = ref_at(&it, 0)
                .and_then(|m| entity(dec, m))
                .and_then(|m| ref_at(&m, 1));
            match source.filter(|_| name.eq_ignore_ascii_case("IfcMappedItem") && depth < 4) {
                Some(src) => out.push(format!(
                    "{name} of #{src} [{}]",
                    items(dec, src, depth + 1).join(", ")
                )),
                None => out.push(format!("{name} #{id} in a '{kind}' representation")),
            }
        }
        out
    }
    let reps: Vec<u32> = ref_at(product, 6)
        .and_then(|s| entity(dec, s))
        .and_then(|s| s.get_refs(2))
        .unwrap_or_default();
    let what: Vec<String> = reps.into_iter().flat_map(|r| items(dec, r, 0)).collect();
    format!(
        "its representation gave no triangles: {}",
        if what.is_empty() {
            "no items".to_string()
        } else {
            what.join("; ")
        }
    )
}

/// The first entity reference in a record's text (`#12=IFCX(#34,...)` -> 34).
fn first_ref(rec: &[u8]) -> Option<u32> {
    let open = rec.iter().position(|&c| c == b'(')?;
    let rest = &rec[open + 1..];
    let start = rest.iter().position(|c| !c.is_ascii_whitespace())?;
    let rest = &rest[start..];
    if rest.first() != Some(&b'#') {
        return None;
    }
    let digits = rest[1..].iter().take_while(|c| c.is_ascii_digit()).count();
    std::str::from_utf8(&rest[1..1 + digits]).ok()?.parse().ok()
}

/// Entities whose tessellation approximates a curved (circular) surface.
const CURVED_ENTITIES: &[&str] = &[
    "IFCCIRCLEPROFILEDEF",
    "IFCCIRCLEHOLLOWPROFILEDEF",
    "IFCELLIPSEPROFILEDEF",
    "IFCSWEPTDISKSOLID",
    "IFCSWEPTDISKSOLIDPOLYGONAL",
    "IFCREVOLVEDAREASOLID",
    "IFCREVOLVEDAREASOLIDTAPERED",
    "IFCCYLINDRICALSURFACE",
    "IFCSPHERICALSURFACE",
    "IFCTOROIDALSURFACE",
    "IFCRIGHTCIRCULARCYLINDER",
    "IFCRIGHTCIRCULARCONE",
    "IFCSPHERE",
];

/// True when the product representation `rep` uses a circular profile, a swept disk, a
/// revolution or a quadric surface anywhere (bounded breadth-first walk over its references).
/// `rewritten`: ids of curved solids we replaced by face sets.
fn has_curved_geometry(
    dec: &mut EntityDecoder,
    rep: u32,
    rewritten: &rustc_hash::FxHashSet<u32>,
) -> bool {
    let mut queue = std::collections::VecDeque::from([rep]);
    let mut seen = rustc_hash::FxHashSet::default();
    while let Some(id) = queue.pop_front() {
        if !seen.insert(id) {
            continue;
        }
        if seen.len() > 2000 {
            return false;
        }
        if rewritten.contains(&id) {
            return true;
        }
        let Ok(e) = dec.decode_by_id(id) else {
            continue;
        };
        let name = e.ifc_type.name().to_ascii_uppercase();
        if CURVED_ENTITIES.contains(&name.as_str()) {
            return true;
        }
        if matches!(
            name.as_str(),
            "IFCCARTESIANPOINT"
                | "IFCDIRECTION"
                | "IFCCARTESIANPOINTLIST3D"
                | "IFCCARTESIANPOINTLIST2D"
        ) {
            continue;
        }
        fn refs(v: &AttributeValue, out: &mut Vec<u32>) {
            match v {
                AttributeValue::EntityRef(r) => out.push(*r),
                AttributeValue::List(l) => l.iter().for_each(|x| refs(x, out)),
                AttributeValue::Typed { value, .. } => refs(value, out),
                _ => {}
            }
        }
        let mut out = Vec::new();
        for a in e.attributes.iter() {
            refs(a, &mut out);
        }
        queue.extend(out);
    }
    false
}

fn material_names(dec: &mut EntityDecoder, id: u32, depth: u32) -> Vec<String> {
    if depth > 6 || id == 0 {
        return vec![];
    }
    let Ok(e) = dec.decode_by_id(id) else {
        return vec![];
    };
    let t = e.ifc_type.name().to_ascii_uppercase();
    let refs = |e: &DecodedEntity, i: usize| e.get_refs(i).unwrap_or_default();
    match t.as_str() {
        "IFCMATERIAL" => attr_str(&e, 0).into_iter().collect(),
        "IFCMATERIALLIST" => refs(&e, 0)
            .into_iter()
            .flat_map(|r| material_names(dec, r, depth + 1))
            .collect(),
        "IFCMATERIALLAYERSETUSAGE"
        | "IFCMATERIALPROFILESETUSAGE"
        | "IFCMATERIALPROFILESETUSAGETAPERING" => e
            .get_ref(0)
            .map(|r| material_names(dec, r, depth + 1))
            .unwrap_or_default(),
        "IFCMATERIALLAYERSET" | "IFCMATERIALPROFILESET" | "IFCMATERIALCONSTITUENTSET" => {
            let i = if t == "IFCMATERIALLAYERSET" { 0 } else { 2 };
            refs(&e, i)
                .into_iter()
                .flat_map(|r| material_names(dec, r, depth + 1))
                .collect()
        }
        "IFCMATERIALLAYER" | "IFCMATERIALLAYERWITHOFFSETS" => e
            .get_ref(0)
            .map(|r| material_names(dec, r, depth + 1))
            .unwrap_or_default(),
        "IFCMATERIALPROFILE" | "IFCMATERIALPROFILEWITHOFFSETS" | "IFCMATERIALCONSTITUENT" => e
            .get_ref(2)
            .map(|r| material_names(dec, r, depth + 1))
            .unwrap_or_default(),
        _ => vec![],
    }
}

/// Single-valued properties of a property set (or element quantities) as `pset:<set>.<name>` → value.
fn property_set(dec: &mut EntityDecoder, id: u32) -> Vec<(String, String)> {
    let Ok(ps) = dec.decode_by_id(id) else {
        return vec![];
    };
    let t = ps.ifc_type.name().to_ascii_uppercase();
    if t != "IFCPROPERTYSET" {
        return vec![];
    }
    let set = attr_str(&ps, 2).unwrap_or_else(|| format!("#{id}"));
    let mut out = Vec::new();
    for r in ps.get_refs(4).unwrap_or_default().into_iter().take(200) {
        let Ok(p) = dec.decode_by_id(r) else { continue };
        if !p
            .ifc_type
            .name()
            .eq_ignore_ascii_case("IfcPropertySingleValue")
        {
            continue;
        }
        let (Some(name), Some(v)) = (attr_str(&p, 0), p.get(2).and_then(unquote)) else {
            continue;
        };
        if v.len() <= 200 {
            out.push((format!("pset:{set}.{name}"), v));
        }
    }
    out
}

fn quality(q: crate::CurveQuality) -> ifc_lite_geometry::TessellationQuality {
    use crate::CurveQuality as C;
    use ifc_lite_geometry::TessellationQuality as T;
    match q {
        C::Lowest => T::Lowest,
        C::Low => T::Low,
        C::Medium => T::Medium,
        C::High => T::High,
        C::Highest => T::Highest,
    }
}
