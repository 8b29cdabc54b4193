//! The stages before scanning: every station's scanner and grid, classification (and the
//! as-built model), the scene, ground snapping, placement warnings and the scan configuration
//! with the elements' materials.

use super::*;

/// A station's scanner and grid, resolved before any work starts.
pub(super) struct StationSetup<'p> {
    pub(super) plan: &'p StationPlan,
    pub(super) spec: &'p scanner::ScannerSpec,
    pub(super) grid: scanner::ScanGrid,
}

/// Every station's scanner and grid (a HELIOS++ leg's own, else the plan's).
pub(super) fn station_setups<'p>(
    plan: &'p Plan,
    grid: &scanner::ScanGrid,
) -> Result<Vec<StationSetup<'p>>> {
    plan.stations
        .iter()
        .map(|s| {
            Ok(match &s.leg {
                Some(l) => StationSetup {
                    plan: s,
                    spec: &l.spec,
                    grid: scanner::ScanGrid::resolve_fov(&l.spec, &l.timing, None, l.hfov_deg)?,
                },
                None => StationSetup {
                    plan: s,
                    spec: &plan.spec,
                    grid: grid.clone(),
                },
            })
        })
        .collect()
}

/// Positions the scanner could not really stand at: inside a closed element (every probe ray
/// meets the inside of the same element) or under the model (nothing below, something above).
pub(super) fn position_warnings(
    scene: &scene::Scene,
    model: &import::Model,
    stations: &[sim::Station],
) -> Vec<String> {
    let mut dirs = vec![];
    for x in [-1.0, 0.0, 1.0] {
        for y in [-1.0, 0.0, 1.0] {
            for z in [-1.0, 0.0, 1.0] {
                let d = geom::DVec3::new(x, y, z);
                if d != geom::DVec3::ZERO {
                    dirs.push(d.normalize());
                }
            }
        }
    }
    let mut out = vec![];
    for s in stations {
        let o = scene.to_local(s.position);
        let probe = |d: geom::DVec3| {
            let (h, _) = scene.cast_ref(o, d.as_vec3(), 1e4)?;
            let t = scene.prim_triangle(h.prim).map(|v| v.as_dvec3());
            let back = (t[1] - t[0]).cross(t[2] - t[0]).dot(d) > 0.0;
            Some((h.element, back))
        };
        let hits: Vec<Option<(u32, bool)>> = dirs.iter().map(|&d| probe(d)).collect();
        let first = hits[0];
        let name = |e: u32| {
            let el = &model.elements[e as usize];
            let id = el.attributes.get("guid").unwrap_or(&el.source_id);
            format!("'{}' ({id})", el.name)
        };
        if let Some((e, true)) = first {
            if hits.iter().all(|h| *h == Some((e, true))) {
                out.push(format!(
                    "position {} lies inside element {}: every direction meets its inside, so \
                     the scan sees only that element",
                    s.name,
                    name(e)
                ));
                continue;
            }
        }
        let down = probe(geom::DVec3::NEG_Z);
        if let (None, Some((e, _))) = (down, probe(geom::DVec3::Z)) {
            out.push(format!(
                "position {} has nothing below it but {} above: is it under the ground?",
                s.name,
                name(e)
            ));
        }
    }
    out
}

pub(super) fn warn_outside_bounds(plan: &Plan, b: geom::Aabb, progress: &dyn Progress) {
    for s in plan.stations.iter().map(|s| &s.station) {
        if !b.contains(s.position) {
            progress.warning(&format!(
                "position {} ({:.3}, {:.3}, {:.3}) lies outside the model's bounding box [{:.2}, {:.2}, {:.2}]-[{:.2}, {:.2}, {:.2}]",
                s.name, s.position.x, s.position.y, s.position.z, b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
            ));
        }
    }
}

/// The model that is scanned (the as-built one with realism full) and its labels.
pub struct Labelled<'m> {
    /// The scanned model.
    pub model: Cow<'m, import::Model>,
    /// Its classification.
    pub labelling: taxonomy::Labelling,
    /// Per element: label, instance, classes.
    pub labels: sim::ElementLabels,
    /// What the as-built deviation did (realism full).
    pub as_built: Option<manifest::AsBuiltSection>,
}

/// Stages 2–3: classify, apply the as-built deviation (realism full) and classify that.
pub(super) fn classify<'m>(
    plan: &Plan,
    model: &'m import::Model,
    progress: &dyn Progress,
) -> Labelled<'m> {
    let mut labelling = plan.taxonomy.classify_level(model, plan.label_level);
    let mut as_built = None;
    let model = if plan.realism == Realism::Full {
        let clear: Vec<geom::DVec3> = plan.stations.iter().map(|s| s.station.position).collect();
        let (m2, kept, rep) = taxonomy::asbuilt::as_built(
            model,
            &labelling,
            &plan.taxonomy,
            &plan.as_built,
            plan.seed,
            &clear,
        );
        progress.info(&format!(
            "as-built deviation: {} elements moved (RMS {:.1} mm), {} removed, {} clutter objects added",
            rep.moved,
            rep.rms_translation_m * 1e3,
            rep.removed,
            rep.clutter
        ));
        as_built = Some(manifest::AsBuiltSection {
            report: rep,
            params: plan.as_built.clone(),
            kept_elements: kept.len(),
            model: "as_built.ply".into(),
        });
        labelling = plan.taxonomy.classify_level(&m2, plan.label_level);
        Cow::Owned(m2)
    } else {
        Cow::Borrowed(model)
    };
    if !labelling.decisions.is_empty() {
        progress.warning(&format!(
            "{} elements matched no rule and were classified by their shape (see `bim2scan classify`):",
            labelling.decisions.len()
        ));
        for d in labelling.decisions.iter().take(10) {
            progress.warning(&format!("  {} -> {} ({:?})", d.name, d.class, d.guess));
        }
    }
    let n = model.elements.len();
    let labels = sim::ElementLabels {
        label: (0..n).map(|i| labelling.element_label(i)).collect(),
        instance: (0..n).map(|i| labelling.element_instance(i)).collect(),
        classes: (0..n).map(|i| labelling.element_classes(i)).collect(),
    };
    Labelled {
        model,
        labelling,
        labels,
        as_built,
    }
}

pub(super) fn describe_scene(scene: &scene::Scene, built: Instant, progress: &dyn Progress) {
    let st = scene.stats();
    progress.info(&format!(
        "scene: {} triangles, {} references, {} nodes, {:.1} bytes/triangle, built in {:.2} s",
        st.triangles,
        st.references,
        st.nodes,
        scene.memory_bytes() as f64 / st.triangles.max(1) as f64,
        built.elapsed().as_secs_f64()
    ));
}

/// Stage 4: stations placed on the ground (HELIOS++ `onGround`) stand on the first surface
/// below them, failing that on the lowest surface; the others as planned.
pub(super) fn snap_to_ground(
    plan: &Plan,
    scene: &scene::Scene,
    progress: &dyn Progress,
) -> Vec<sim::Station> {
    plan.stations
        .iter()
        .map(|sp| {
            let mut s = sp.station.clone();
            if let Some(h) = sp.ground_snap {
                match ground_below(scene, s.position) {
                    Some(g) => s.position.z = g + h,
                    None => progress.warning(&format!(
                        "{}: no ground below ({:.2}, {:.2}); kept z = {:.2}",
                        s.name, s.position.x, s.position.y, s.position.z
                    )),
                }
            }
            s
        })
        .collect()
}

/// Height of the surface below `p` (downwards from just above it), else of the lowest surface
/// at its x, y.
pub(super) fn ground_below(scene: &scene::Scene, p: geom::DVec3) -> Option<f64> {
    let b = scene.bounds();
    let o = geom::DVec3::new(p.x, p.y, p.z + 0.5);
    let down = scene
        .cast_ref(
            scene.to_local(o),
            geom::Vec3::NEG_Z,
            (o.z - b.min.z + 1.0).max(0.0) as f32,
        )
        .map(|(h0, _)| o.z - h0.t as f64);
    down.or_else(|| {
        let u = geom::DVec3::new(p.x, p.y, b.min.z - 1.0);
        scene
            .cast_ref(
                scene.to_local(u),
                geom::Vec3::Z,
                (b.max.z - u.z + 1.0) as f32,
            )
            .map(|(h0, _)| u.z + h0.t as f64)
    })
}

/// Stage 5: the simulation settings, with every element's surface material.
pub(super) fn scan_config(
    plan: &Plan,
    grid: &scanner::ScanGrid,
    model: &import::Model,
    labelling: &taxonomy::Labelling,
) -> sim::ScanConfig {
    let mut cfg = sim::ScanConfig::new(plan.spec.clone(), grid.clone(), plan.seed);
    cfg.ideal = plan.ideal;
    cfg.subrays = plan.subrays;
    cfg.max_returns = plan.max_returns;
    cfg.round_surfaces = plan.round_surfaces;
    cfg.adaptive_footprint = !plan.trace_all_subrays;
    cfg.raster = if plan.trace_rays {
        sim::RasterUse::Never
    } else {
        sim::RasterUse::Auto
    };
    cfg.materials = plan.materials.materials.clone();
    cfg.element_material = plan
        .materials
        .assign_all(&labelling.material_descriptions(model, &plan.taxonomy));
    cfg
}
