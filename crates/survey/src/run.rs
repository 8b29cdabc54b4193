//! Running a plan, in named stages: load the model, classify it, apply the as-built deviation,
//! build the scene, snap stations to the ground, assign materials, scan every station into its
//! sink chain, then write the labels, the manifest and the class split chart.

use crate::error::{Context, Result};
use crate::manifest::{self, Manifest};
use crate::{Plan, Realism, StationPlan};
use io::filters::{MinDistance, RigidTransform, SplitBy, Tee, Transform, VoxelSubsample};
use io::PointSink;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// What a running survey reports. Called from the survey's thread, except
/// [`Progress::pulses_done`], which worker threads call.
pub trait Progress: Sync {
    /// A line of information (what was loaded, the scene's size …).
    fn info(&self, _text: &str) {}
    /// A warning (a position outside the model, unclassified elements …).
    fn warning(&self, _text: &str) {}
    /// A scan starts.
    fn scan_started(&self, _scan: &ScanStart) {}
    /// `n` more pulses of the current scan are done.
    fn pulses_done(&self, _n: u64) {}
    /// The current scan is done (its file is being completed).
    fn scan_finished(&self, _scan: &ScanSummary) {}
    /// A sink that receives the points of `station`'s scan file too: the same points in the
    /// same order (after any registration error), finished when the file is; `header` is the
    /// file's. For callers that keep the points in memory (the Python package).
    fn scan_tap(
        &self,
        _station: &sim::Station,
        _header: &io::SinkHeader,
    ) -> Option<Box<dyn io::PointSink>> {
        None
    }
    /// Set to stop the run: unfinished files are removed and the run returns
    /// [`sim::SimError::Interrupted`].
    fn cancel_flag(&self) -> &AtomicBool;
}

/// A [`Progress`] that reports nothing and is never cancelled.
#[derive(Default)]
pub struct Quiet(AtomicBool);

impl Progress for Quiet {
    fn cancel_flag(&self) -> &AtomicBool {
        &self.0
    }
}

/// A scan about to run, and where the survey stands.
#[derive(Clone, Debug)]
pub struct ScanStart<'a> {
    /// Station name.
    pub name: &'a str,
    /// 1-based number of this scan in the survey.
    pub number: usize,
    /// Scans in the survey.
    pub of: usize,
    /// Pulses of this scan.
    pub pulses: u64,
    /// Pulses of the scans already done.
    pub pulses_before: u64,
    /// Pulses of the whole survey.
    pub survey_pulses: u64,
}

/// One scan file written.
#[derive(Clone, Debug)]
pub struct ScanSummary {
    /// Station name.
    pub name: String,
    /// File written.
    pub file: PathBuf,
    /// Points written.
    pub points: u64,
    /// Pulses fired.
    pub pulses: u64,
    /// Wall-clock seconds of the simulation.
    pub seconds: f64,
}

/// What a survey produced.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    /// Output directory.
    pub out: PathBuf,
    /// The scans, in station order.
    pub scans: Vec<ScanSummary>,
    /// Points per L1 class name.
    pub class_points: BTreeMap<String, u64>,
    /// Total points.
    pub points: u64,
    /// How the hits on curved elements were measured, over every scan.
    pub surface_hits: sim::SurfaceHits,
}

/// Loads and runs a plan.
pub fn run(plan: &Plan, progress: &mut dyn Progress) -> Result<Summary> {
    check_parted(plan)?;
    let model = load_model(plan, &*progress)?;
    run_on_model(plan, &model, progress)
}

/// Stage 1: every model file of the plan, with its transform, as one model.
pub fn load_model(plan: &Plan, progress: &dyn Progress) -> Result<import::Model> {
    let t0 = Instant::now();
    let mut model = import::Model::default();
    for m in &plan.models {
        let mut part = import::load(&m.path, &m.opts)?;
        if let Some(t) = m.transform {
            for e in &mut part.elements {
                e.mesh.transform(|q| t.transform_point3(q));
            }
        }
        model.extend(part);
    }
    for w in model.warnings.iter().take(20) {
        progress.warning(w);
    }
    if model.warnings.len() > 20 {
        progress.warning(&format!("… {} more warnings", model.warnings.len() - 20));
    }
    progress.info(&format!(
        "loaded {} elements, {} triangles in {:.2} s",
        model.elements.len(),
        model.triangle_count(),
        t0.elapsed().as_secs_f64()
    ));
    Ok(model)
}

/// A station's scanner and grid, resolved before any work starts.
struct StationSetup<'p> {
    plan: &'p StationPlan,
    spec: &'p scanner::ScannerSpec,
    grid: scanner::ScanGrid,
}

/// Runs a plan on a loaded model: scans every station and writes the outputs (or, with
/// `export_helios`, writes the HELIOS++ survey instead).
pub fn run_on_model(
    plan: &Plan,
    model: &import::Model,
    progress: &mut dyn Progress,
) -> Result<Summary> {
    let progress: &dyn Progress = progress;
    let grid = plan.grid()?;
    let setups = station_setups(plan, &grid)?;
    // The manifest's bounds are the as-planned model's (elements and triangles are the
    // scanned, possibly as-built, model's).
    let planned_bounds = model.bounds();
    warn_outside_bounds(plan, planned_bounds, progress);
    let labelled = classify(plan, model, progress);
    let model = labelled.model.as_ref();
    let tb = Instant::now();
    let scene = scene::Scene::build(model);
    describe_scene(&scene, tb, progress);
    progress.info(&grid.describe(&plan.spec));
    let stations = snap_to_ground(plan, &scene, progress);
    let placement = position_warnings(&scene, model, &stations);
    for w in &placement {
        progress.warning(w);
    }
    std::fs::create_dir_all(&plan.out)
        .with_context(|| format!("cannot create output directory {}", plan.out.display()))?;
    if plan.realism == Realism::Full {
        io::write_atomic(
            &plan.out.join("as_built.ply"),
            &crate::mesh::ply(model, &labelled.labelling),
        )?;
    }
    let cfg = scan_config(plan, &grid, model, &labelled.labelling);
    if let Some(dir) = &plan.export_helios {
        return export_helios(plan, dir, &labelled, &cfg, &stations, &setups, progress);
    }
    let mut scans = scan_stations(plan, &scene, &labelled, &cfg, &stations, &setups, progress)?;
    scans.warnings.splice(0..0, placement);
    io::write_json(&plan.out.join("labels.json"), &labelled.labelling)?;
    if plan.task.is_some() {
        // A task's share: its scans and their parts; `survey merge` writes the rest.
        if scans.interrupted {
            return Err(sim::SimError::Interrupted.into());
        }
        return Ok(summary_of(plan, &labelled, scans));
    }
    let manifest = manifest(
        plan,
        model,
        planned_bounds,
        &grid,
        &labelled,
        &cfg,
        &scene,
        &stations,
        &setups,
        &scans,
    )?;
    manifest.write(&plan.out.join("manifest.json"))?;
    if scans.interrupted {
        return Err(sim::SimError::Interrupted.into());
    }
    class_split_chart(plan, &scans.class_counts, progress);
    Ok(summary_of(plan, &labelled, scans))
}

/// What the run reports of its scans.
fn summary_of(plan: &Plan, labelled: &Labelled, scans: Scans) -> Summary {
    Summary {
        out: plan.out.clone(),
        class_points: scans
            .class_counts
            .iter()
            .map(|(&id, &n)| {
                (
                    labelled
                        .labelling
                        .class_name(1, id)
                        .unwrap_or("unlabelled")
                        .to_string(),
                    n,
                )
            })
            .collect(),
        points: scans.entries.iter().map(|e| e.points).sum(),
        surface_hits: scans
            .entries
            .iter()
            .fold(sim::SurfaceHits::default(), |mut a, e| {
                a += e.surface_hits;
                a
            }),
        scans: scans.summaries,
    }
}

/// Tasks, resumed runs and merges scan in parts: a HELIOS++ export, which scans nothing, is
/// refused there.
fn check_parted(plan: &Plan) -> Result<()> {
    let parted = plan.task.is_some() || plan.resume || plan.merge_only;
    if parted && plan.export_helios.is_some() {
        crate::error::bail!(
            "a HELIOS++ export writes a survey and scans nothing: it cannot be a task's share or resume"
        );
    }
    Ok(())
}

/// Every station's scanner and grid (a HELIOS++ leg's own, else the plan's).
fn station_setups<'p>(plan: &'p Plan, grid: &scanner::ScanGrid) -> Result<Vec<StationSetup<'p>>> {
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
fn position_warnings(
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

fn warn_outside_bounds(plan: &Plan, b: geom::Aabb, progress: &dyn Progress) {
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
fn classify<'m>(plan: &Plan, model: &'m import::Model, progress: &dyn Progress) -> Labelled<'m> {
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

fn describe_scene(scene: &scene::Scene, built: Instant, progress: &dyn Progress) {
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
fn snap_to_ground(plan: &Plan, scene: &scene::Scene, progress: &dyn Progress) -> Vec<sim::Station> {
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
fn ground_below(scene: &scene::Scene, p: geom::DVec3) -> Option<f64> {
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
fn scan_config(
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
    cfg.element_material =
        crate::materials::assign(model, labelling, &plan.taxonomy, &plan.materials);
    cfg
}

fn export_helios(
    plan: &Plan,
    dir: &Path,
    labelled: &Labelled,
    cfg: &sim::ScanConfig,
    stations: &[sim::Station],
    setups: &[StationSetup],
    progress: &dyn Progress,
) -> Result<Summary> {
    let legs = stations
        .iter()
        .zip(setups)
        .map(|(s, x)| (s, x.spec, &x.grid))
        .collect();
    let files = crate::helios::export(
        dir,
        &crate::helios::ExportInput {
            model: &labelled.model,
            labelling: &labelled.labelling,
            taxonomy: &plan.taxonomy,
            materials: &cfg.materials,
            element_material: &cfg.element_material,
            stations: legs,
            subrays: if plan.ideal { 1 } else { plan.subrays },
        },
    )?;
    progress.info(&format!(
        "HELIOS++ export: {} files in {} (run there: helios++ survey.xml; or bim2scan scan {}/survey.xml)",
        files.len(),
        dir.display(),
        dir.display()
    ));
    Ok(Summary {
        out: dir.to_owned(),
        ..Summary::default()
    })
}

/// What scanning the stations produced.
#[derive(Default)]
struct Scans {
    entries: Vec<manifest::ScanEntry>,
    summaries: Vec<ScanSummary>,
    registration: Vec<manifest::RegistrationError>,
    merged: Option<manifest::MergedOutput>,
    split: Vec<manifest::SplitFile>,
    class_counts: BTreeMap<u16, u64>,
    /// Problems worth a line in the manifest (positions inside solids, empty scans).
    warnings: Vec<String>,
    /// Ctrl-C stopped the survey after `entries`.
    interrupted: bool,
}

/// Sink header bounds shared by every file of the survey.
#[derive(Clone, Copy)]
struct Limits {
    class: [u32; 3],
    index: u32,
}

impl Limits {
    fn of(labels: &sim::ElementLabels, setups: &[StationSetup]) -> Limits {
        // Bound of the class ids points carry (LAS stores them as u8 when it allows).
        let class = [0, 1, 2].map(|k| {
            labels
                .classes
                .iter()
                .map(|c| c[k] as u32 + 1)
                .max()
                .unwrap_or(1)
        });
        // Bound of the line/sample indices of every scan (u16 in LAS when it allows).
        let index = setups
            .iter()
            .map(|s| s.grid.lines.max(s.grid.samples))
            .max()
            .unwrap_or(u32::MAX);
        Limits { class, index }
    }
    /// Header of a multi-scan file (merged, per class) in world coordinates near `origin`.
    fn shared_header(
        self,
        origin: geom::DVec3,
        meta: &std::sync::Arc<io::meta::FileMeta>,
    ) -> io::SinkHeader {
        io::SinkHeader {
            offset: origin.round(),
            scale: 1e-5,
            source_id: 0,
            pose: None,
            index_limit: self.index,
            class_limit: self.class,
            meta: meta.clone(),
        }
    }
}

/// Counts points per L1 class id (a flat table: a map look-up per point shows in profiles).
struct ClassCount<'a, S> {
    table: &'a mut [u64],
    inner: S,
}

impl<S: PointSink> PointSink for ClassCount<'_, S> {
    fn write(&mut self, points: &[io::ScanPoint]) -> Result<(), io::IoError> {
        for q in points {
            self.table[q.classes[0] as usize] += 1;
        }
        self.inner.write(points)
    }
    fn finish(self: Box<Self>) -> Result<io::SinkSummary, io::IoError> {
        Box::new(self.inner).finish()
    }
}

/// What the files say about themselves: the plan's CRS and date, the station names, the
/// scanner, and the survey's identity (its inputs and settings) from which GUIDs derive.
fn file_meta(plan: &Plan, stations: &[sim::Station]) -> io::meta::FileMeta {
    let mut identity = String::new();
    for m in &plan.models {
        let name = m
            .path
            .file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default();
        let bytes = std::fs::metadata(&m.path).map(|md| md.len()).unwrap_or(0);
        identity += &format!("model {name} {bytes}\n");
    }
    identity += &format!(
        "scanner {} {:?} seed {} realism {:?} ideal {}\n",
        plan.spec.name, plan.timing, plan.seed, plan.realism, plan.ideal
    );
    for s in stations {
        identity += &format!(
            "station {} {} {:?} {}\n",
            s.index, s.name, s.position, s.heading_deg
        );
    }
    let mut scan_names = vec![];
    for s in stations {
        let i = s.index as usize;
        if scan_names.len() <= i {
            scan_names.resize(i + 1, String::new());
        }
        scan_names[i] = s.name.clone();
    }
    // "FARO Focus S 150 (phase-based, …)": vendor FARO, model Focus S 150.
    let product = plan
        .spec
        .description
        .split(" (")
        .next()
        .unwrap_or("")
        .trim();
    let (vendor, model) = match product.split_once(' ') {
        Some((v, m)) => (v.to_string(), m.to_string()),
        None => (product.to_string(), String::new()),
    };
    io::meta::FileMeta {
        crs: plan.crs.clone(),
        created: plan.created,
        identity,
        scan_names,
        sensor: io::meta::Sensor {
            vendor,
            model,
            serial: format!("bim2scan simulated {}", plan.spec.name),
        },
    }
}

/// The sinks that live for the whole survey: the merged cloud (subsampled as asked) and the
/// per-class split, in that order.
fn survey_sinks<'a>(
    plan: &'a Plan,
    limits: Limits,
    origin: geom::DVec3,
    meta: &std::sync::Arc<io::meta::FileMeta>,
) -> Result<Vec<Box<dyn PointSink + 'a>>> {
    let ext = plan.format.extension();
    let mut sinks: Vec<Box<dyn PointSink + 'a>> = Vec::new();
    if !plan.writes_survey_clouds() {
        return Ok(sinks);
    }
    if plan.merged {
        let m = io::create_sink(
            plan.format,
            &plan.out.join(format!("merged.{ext}")),
            &limits.shared_header(origin, meta),
        )?;
        sinks.push(match (plan.subsample_min_distance, plan.subsample_voxel) {
            (Some(d), _) => Box::new(MinDistance::new(m, d)),
            (None, Some(v)) => Box::new(VoxelSubsample::new(m, v)),
            (None, None) => m,
        });
    }
    if let Some(level) = plan.split_level {
        let dir = plan.out.join(format!("classes_l{level}"));
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let header = limits.shared_header(origin, meta);
        let open = move |c: u16| -> Result<Box<dyn PointSink + 'a>, io::IoError> {
            let name = plan.taxonomy.class_name(level, c).unwrap_or("unlabelled");
            io::create_sink(plan.format, &dir.join(format!("{name}.{ext}")), &header)
        };
        sinks.push(Box::new(SplitBy::new(level, Box::new(open))));
    }
    Ok(sinks)
}

/// The registration error of a scan (realism full): a seeded pose perturbation.
fn registration_error(
    plan: &Plan,
    s: &sim::Station,
) -> (RigidTransform, manifest::RegistrationError) {
    let mut r = geom::Rng::new(geom::mix64(plan.seed ^ 0x4E6_1571 ^ s.index as u64));
    let rp = &plan.registration;
    let t = geom::DVec3::new(r.normal(), r.normal(), r.normal()) * rp.translation_sigma_m;
    let ax = (r.normal() * rp.tilt_sigma_deg).to_radians();
    let ay = (r.normal() * rp.tilt_sigma_deg).to_radians();
    let az = (r.normal() * rp.heading_sigma_deg).to_radians();
    let motion = RigidTransform {
        centre: s.position,
        rotation: geom::DMat3::from_rotation_z(az)
            * geom::DMat3::from_rotation_y(ay)
            * geom::DMat3::from_rotation_x(ax),
        translation: t,
    };
    let record = manifest::RegistrationError {
        scan: s.index,
        translation_m: t.to_array(),
        rotation_deg: [ax.to_degrees(), ay.to_degrees(), az.to_degrees()],
    };
    (motion, record)
}

/// Stage 6: every station scanned into its chain — registration error (realism full) →
/// class count → tee of the scan file and the survey-long sinks (merged, split).
fn scan_stations(
    plan: &Plan,
    scene: &scene::Scene,
    labelled: &Labelled,
    cfg: &sim::ScanConfig,
    stations: &[sim::Station],
    setups: &[StationSetup],
    progress: &dyn Progress,
) -> Result<Scans> {
    let limits = Limits::of(&labelled.labels, setups);
    let colours = plan
        .pictures
        .then(|| pictures::ClassColours::of(&labelled.labelling));
    let ext = plan.format.extension();
    let meta = std::sync::Arc::new(file_meta(plan, stations));
    let mut shared = survey_sinks(plan, limits, stations[0].position, &meta)?;
    let files = ScanFiles {
        limits,
        meta: &meta,
        colours: colours.as_ref(),
    };
    let mut class_table = vec![0u64; 1 << 16];
    let checksum = write_plan_file(plan)?;
    // A merge checks (hashes) every part first, so nothing is written for a survey with a
    // missing or damaged scan, and reuses the checked parts.
    let mut checked = match plan.merge_only {
        true => crate::parts::check_all(plan)?,
        false => BTreeMap::new(),
    };
    // A scan file is completed (the last LAZ chunks compressed, renamed into place) on its own
    // thread while the next scan runs; the scope waits for it even on an error or an interrupt
    // in the next scan, so no file is left half-written.
    std::thread::scope(|scope| {
        let mut finishing: Option<std::thread::ScopedJoinHandle<Result<()>>> = None;
        let mut out = Scans::default();
        let mut time_offset = 0.0;
        for (s, setup) in stations.iter().zip(setups) {
            match station_action(plan, s, &checksum, &mut checked, progress)? {
                Action::Scan => {}
                Action::Skip => {
                    time_offset += setup.grid.duration_s();
                    continue;
                }
                Action::Reuse(part) => {
                    shared = feed_spool(plan, &part, shared)?;
                    reuse_part(&mut out, &mut class_table, *part, &plan.out, progress);
                    time_offset += setup.grid.duration_s();
                    continue;
                }
            }
            let counts_before = class_table.clone();
            let cfg = station_config(cfg, setup);
            let grid = &setup.grid;
            let file = plan.out.join(format!("scan_{:03}.{ext}", s.index));
            let sink = open_scan_file(plan, s, &file, grid, &files, progress)?;
            let mut sinks = vec![sink];
            let spooled = plan.spools();
            if spooled {
                sinks.push(open_spool(plan, s)?);
            }
            sinks.append(&mut shared);
            let mut chain = ClassCount {
                table: &mut class_table,
                inner: Tee::new(sinks),
            };
            progress.scan_started(&ScanStart {
                name: &s.name,
                number: out.entries.len() + 1,
                of: stations.len(),
                pulses: grid.pulses(),
                pulses_before: setups[..out.entries.len()]
                    .iter()
                    .map(|x| x.grid.pulses())
                    .sum(),
                survey_pulses: setups.iter().map(|x| x.grid.pulses()).sum(),
            });
            let station = StationRun {
                plan,
                scene,
                labelled,
                cfg: &cfg,
                station: s,
                time_offset,
            };
            let (back, stats) = station.run(chain, &mut out, progress);
            chain = back;
            let stats = match stats {
                Ok(st) => st,
                Err(e) => {
                    progress.scan_finished(&ScanSummary {
                        name: s.name.clone(),
                        file: file.clone(),
                        points: 0,
                        pulses: 0,
                        seconds: 0.0,
                    });
                    if !matches!(e, sim::SimError::Interrupted) {
                        return Err(e.into());
                    }
                    // Interrupted: the scans already done stay (their files are completed),
                    // this one and the survey-long outputs are dropped (their temporary files
                    // removed); the caller records what was done.
                    drop(chain);
                    drop(shared);
                    if let Some(h) = finishing.take() {
                        h.join().expect("finishing a scan file does not panic")?;
                    }
                    out.interrupted = true;
                    return Ok(out);
                }
            };
            let mut sinks = chain.inner.into_sinks();
            shared = sinks.split_off(1 + spooled as usize);
            let spool = spooled.then(|| sinks.pop().expect("the spool follows the scan file"));
            let sink = sinks.pop().expect("the scan file is the tee's first sink");
            if let Some(h) = finishing.take() {
                h.join().expect("finishing a scan file does not panic")?;
            }
            let warnings_before = out.warnings.len();
            record_scan(&mut out, s, file, &stats, progress);
            let part = part_of(
                &out,
                warnings_before,
                &counts_before,
                &class_table,
                plan,
                &checksum,
            );
            let dir = &plan.out;
            finishing = Some(scope.spawn(move || {
                sink.finish()?;
                let spooled = spool.is_some();
                if let Some(spool) = spool {
                    spool.finish()?;
                }
                write_part(part, dir, spooled)
            }));
            time_offset += grid.duration_s();
        }
        if let Some(h) = finishing.take() {
            h.join().expect("finishing a scan file does not panic")?;
        }
        finish_survey_sinks(plan, shared, &mut out)?;
        out.class_counts = (0..=u16::MAX)
            .zip(class_table)
            .filter(|&(_, n)| n > 0)
            .collect();
        Ok(out)
    })
}

/// Writes `parts/plan.json` (when the plan was resolved from a survey and overrides);
/// returns the plan's checksum.
fn write_plan_file(plan: &Plan) -> Result<String> {
    let checksum = crate::parts::plan_checksum(plan)?;
    if let Some(origin) = &plan.origin {
        crate::parts::PlanFile {
            origin: origin.clone(),
            plan_checksum: checksum.clone(),
        }
        .write(&plan.out)?;
    }
    Ok(checksum)
}

/// The scan configuration of a station: a HELIOS++ leg's own scanner and grid, else the plan's.
fn station_config<'c>(cfg: &'c sim::ScanConfig, setup: &StationSetup) -> Cow<'c, sim::ScanConfig> {
    match &setup.plan.leg {
        Some(_) => {
            let mut c = cfg.clone();
            c.spec = setup.spec.clone();
            c.grid = setup.grid.clone();
            Cow::Owned(c)
        }
        None => Cow::Borrowed(cfg),
    }
}

/// What every scan file of a survey shares.
struct ScanFiles<'a> {
    limits: Limits,
    meta: &'a std::sync::Arc<io::meta::FileMeta>,
    /// The class colours of the panoramas (`--pictures`).
    colours: Option<&'a pictures::ClassColours>,
}

/// A station's scan file sink, tee'd with its panorama (`--pictures`) and the caller's tap,
/// if any.
fn open_scan_file(
    plan: &Plan,
    s: &sim::Station,
    file: &Path,
    grid: &scanner::ScanGrid,
    files: &ScanFiles,
    progress: &dyn Progress,
) -> Result<Box<dyn PointSink>> {
    let (limits, meta) = (files.limits, files.meta);
    remove_stale_temporaries(&plan.out, s.index);
    let header = io::SinkHeader {
        offset: s.position.round(),
        scale: 1e-5,
        source_id: s.index as u16,
        pose: Some((s.position, s.heading_deg)),
        index_limit: grid.lines.max(grid.samples),
        class_limit: limits.class,
        meta: meta.clone(),
    };
    let mut sink = io::create_sink(plan.format, file, &header)?;
    if let Some(colours) = files.colours {
        let panorama = pictures::panorama::PanoramaSink::new(grid, colours.clone(), file);
        sink = Box::new(Tee::new(vec![sink, Box::new(panorama)]));
    }
    if let Some(tap) = progress.scan_tap(s, &header) {
        sink = Box::new(Tee::new(vec![sink, tap]));
    }
    Ok(sink)
}

/// Removes what a killed run left of station `index`'s files (`.scan_NNN.*.tmp` beside the
/// scans and in `parts/`, from another process): the scan is made again now, under this
/// process's temporary names. A run stopped cleanly leaves none.
fn remove_stale_temporaries(out: &Path, index: u32) {
    let prefix = format!(".scan_{index:03}.");
    let ours = format!(".{}.tmp", std::process::id());
    for dir in [out.to_owned(), out.join(crate::parts::PARTS_DIR)] {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with(&prefix) && name.ends_with(".tmp") && !name.ends_with(&ours) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// One station's simulation.
struct StationRun<'r> {
    plan: &'r Plan,
    scene: &'r scene::Scene,
    labelled: &'r Labelled<'r>,
    cfg: &'r sim::ScanConfig,
    station: &'r sim::Station,
    time_offset: f64,
}

impl StationRun<'_> {
    /// Scans into `chain` (moved by the station's registration error with realism full, which
    /// is recorded in `out`); gives the chain back with the result.
    fn run<'c, S: PointSink>(
        &self,
        mut chain: ClassCount<'c, S>,
        out: &mut Scans,
        progress: &dyn Progress,
    ) -> (
        ClassCount<'c, S>,
        std::result::Result<sim::ScanStats, sim::SimError>,
    ) {
        let cancel = progress.cancel_flag();
        let on_pulses = |n| progress.pulses_done(n);
        let scan = |sink: &mut dyn PointSink| {
            sim::scan_station(
                self.scene,
                &self.labelled.labels,
                self.cfg,
                self.station,
                self.time_offset,
                sink,
                &on_pulses,
                cancel,
            )
        };
        if self.plan.realism != Realism::Full {
            let stats = scan(&mut chain);
            return (chain, stats);
        }
        let (motion, record) = registration_error(self.plan, self.station);
        out.registration.push(record);
        let mut moved = Transform::new(chain, motion);
        let stats = scan(&mut moved);
        (moved.into_inner(), stats)
    }
}

/// What to do with a station.
enum Action {
    /// Scan it.
    Scan,
    /// Another task's.
    Skip,
    /// Done already: its part manifest and file are valid.
    Reuse(Box<crate::parts::PartManifest>),
}

/// Whether to scan a station: another task's is skipped; with `--resume` a station whose
/// part manifest and file checksums are valid is reused; a merge reuses the parts it checked.
fn station_action(
    plan: &Plan,
    s: &sim::Station,
    checksum: &str,
    checked: &mut BTreeMap<u32, crate::parts::PartManifest>,
    progress: &dyn Progress,
) -> Result<Action> {
    if plan.task.is_some_and(|t| !t.owns(s.index)) {
        return Ok(Action::Skip);
    }
    if plan.merge_only {
        let part = checked
            .remove(&s.index)
            .expect("a merge checked every station's part");
        return Ok(Action::Reuse(Box::new(part)));
    }
    if !plan.resume {
        return Ok(Action::Scan);
    }
    match crate::parts::PartManifest::check(&plan.out, s.index, checksum, plan.needs_points()) {
        Ok(p) => Ok(Action::Reuse(Box::new(p))),
        Err(why) => {
            progress.info(&format!("{}: scanning again: {why}", s.name));
            Ok(Action::Scan)
        }
    }
}

/// A station's spool: its exact points as the survey-long sinks receive them. With only the
/// voxel-subsampled merged cloud asked, only the first point of each voxel within the scan is
/// kept: the survey's first point per voxel (in scan order) is always one of those.
fn open_spool(plan: &Plan, s: &sim::Station) -> Result<Box<dyn PointSink>> {
    let spool = io::spool::SpoolWriter::create(&crate::parts::PartManifest::spool_path(
        &plan.out, s.index,
    ))?;
    Ok(
        match (
            plan.subsample_voxel,
            plan.subsample_min_distance,
            plan.split_level,
        ) {
            (Some(v), None, None) => Box::new(VoxelSubsample::new(spool, v)),
            _ => Box::new(spool),
        },
    )
}

/// Streams a reused scan's spool into the survey-long sinks (none in a task), as its scan
/// would have; gives the sinks back.
fn feed_spool<'a>(
    plan: &Plan,
    part: &crate::parts::PartManifest,
    shared: Vec<Box<dyn PointSink + 'a>>,
) -> Result<Vec<Box<dyn PointSink + 'a>>> {
    if shared.is_empty() {
        return Ok(shared);
    }
    let spool = part
        .spool
        .as_ref()
        .expect("a reused part of a plan with survey-long clouds has a checked spool");
    let mut tee = Tee::new(shared);
    io::spool::SpoolReader::open(&plan.out.join(&spool.name))?.copy_to(&mut tee)?;
    Ok(tee.into_sinks())
}

/// Records a reused scan as if it had run now.
fn reuse_part(
    out: &mut Scans,
    class_table: &mut [u64],
    part: crate::parts::PartManifest,
    dir: &Path,
    progress: &dyn Progress,
) {
    for (&c, &n) in &part.class_counts {
        class_table[c as usize] += n;
    }
    out.registration.extend(part.registration);
    out.warnings.extend(part.warnings);
    progress.info(&format!(
        "{}: reused ({}, checksum valid)",
        part.entry.name, part.file.name
    ));
    out.summaries.push(ScanSummary {
        name: part.entry.name.clone(),
        file: dir.join(&part.file.name),
        points: part.entry.points,
        pulses: part.entry.pulses,
        seconds: 0.0,
    });
    out.entries.push(part.entry);
}

/// The part manifest of the scan just recorded (its file is described once complete).
fn part_of(
    out: &Scans,
    warnings_before: usize,
    counts_before: &[u64],
    class_table: &[u64],
    plan: &Plan,
    checksum: &str,
) -> crate::parts::PartManifest {
    let entry = out.entries.last().expect("the scan was recorded").clone();
    crate::parts::PartManifest {
        plan_checksum: checksum.to_string(),
        file: crate::parts::PartFile {
            name: entry.file.clone().unwrap_or_default(),
            bytes: 0,
            sha256: String::new(),
        },
        class_counts: (0..=u16::MAX)
            .zip(class_table.iter().zip(counts_before))
            .filter(|&(_, (a, b))| a > b)
            .map(|(c, (a, b))| (c, a - b))
            .collect(),
        registration: (plan.realism == Realism::Full)
            .then(|| out.registration.last().cloned())
            .flatten(),
        warnings: out.warnings[warnings_before..].to_vec(),
        spool: None,
        entry,
    }
}

/// Describes the completed scan file (and spool) in its part manifest and writes it.
fn write_part(mut part: crate::parts::PartManifest, dir: &Path, spooled: bool) -> Result<()> {
    part.file = crate::parts::PartFile::of(dir, &part.file.name)?;
    if spooled {
        let index = part.entry.index;
        let spool = crate::parts::PartManifest::spool_path(Path::new(""), index);
        part.spool = Some(crate::parts::PartFile::of(dir, &spool.to_string_lossy())?);
    }
    part.write(dir)
}

/// Records a finished scan: its manifest entry, its summary (reported), a warning when it
/// has no points.
fn record_scan(
    out: &mut Scans,
    s: &sim::Station,
    file: PathBuf,
    stats: &sim::ScanStats,
    progress: &dyn Progress,
) {
    if stats.points == 0 {
        let w = format!(
            "scan {} ({}) returned no points: nothing within range in its field of view",
            s.index, s.name
        );
        progress.warning(&w);
        out.warnings.push(w);
    }
    out.entries.push(manifest::ScanEntry {
        index: s.index,
        name: s.name.clone(),
        file: file.file_name().map(|f| f.to_string_lossy().to_string()),
        position: s.position.to_array(),
        heading_deg: s.heading_deg,
        pulses: stats.pulses,
        points: stats.points,
        rays: stats.rays,
        surface_hits: stats.surface_hits,
    });
    let summary = ScanSummary {
        name: s.name.clone(),
        file,
        points: stats.points,
        pulses: stats.pulses,
        seconds: stats.seconds,
    };
    progress.scan_finished(&summary);
    out.summaries.push(summary);
}

/// Completes the merged cloud and the per-class clouds and records them.
fn finish_survey_sinks<'a>(
    plan: &Plan,
    shared: Vec<Box<dyn PointSink + 'a>>,
    out: &mut Scans,
) -> Result<()> {
    if !plan.writes_survey_clouds() {
        return Ok(());
    }
    let mut shared = shared.into_iter();
    if plan.merged {
        let s = shared
            .next()
            .expect("the merged sink comes first")
            .finish()?;
        out.merged = Some(manifest::MergedOutput {
            file: s.path.file_name().map(|f| f.to_string_lossy().to_string()),
            points: s.points,
            subsample_voxel_m: plan.subsample_voxel,
            subsample_min_distance_m: plan.subsample_min_distance,
        });
    }
    if let Some(level) = plan.split_level {
        let split = shared.next().expect("the split sink comes last").finish()?;
        for part in split.parts {
            let class = part.class.expect("split parts name their class");
            out.split.push(manifest::SplitFile {
                class,
                name: plan.taxonomy.class_name(level, class).map(str::to_string),
                file: part
                    .path
                    .strip_prefix(&plan.out)
                    .unwrap_or(&part.path)
                    .display()
                    .to_string(),
                points: part.points,
            });
        }
    }
    Ok(())
}

/// Stage 7: the manifest.
#[allow(clippy::too_many_arguments)]
fn manifest(
    plan: &Plan,
    model: &import::Model,
    bounds: geom::Aabb,
    grid: &scanner::ScanGrid,
    labelled: &Labelled,
    cfg: &sim::ScanConfig,
    scene: &scene::Scene,
    stations: &[sim::Station],
    setups: &[StationSetup],
    scans: &Scans,
) -> Result<Manifest> {
    let inputs = model
        .sources
        .iter()
        .map(|src| {
            let path = Path::new(&src.path);
            let sha256 = if path.exists() {
                Some(io::sha256_file(path)?)
            } else {
                None
            };
            Ok(manifest::InputFile {
                path: src.path.clone(),
                bytes: src.bytes,
                sha256,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let mut elements_per_material = BTreeMap::new();
    for &m in &cfg.element_material {
        *elements_per_material
            .entry(cfg.materials[m as usize].name.clone())
            .or_default() += 1;
    }
    Ok(Manifest {
        tool: "bim2scan".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        inputs,
        model: manifest::ModelSummary {
            elements: model.elements.len(),
            triangles: model.triangle_count(),
            bounds_min: bounds.min.to_array(),
            bounds_max: bounds.max.to_array(),
        },
        scanner: manifest::ScannerSection {
            spec: plan.spec.clone(),
            timing: plan.timing.clone(),
            grid: grid.clone(),
            derived: manifest::GridDerived::of(grid),
            subrays: if plan.ideal { 1 } else { plan.subrays },
        },
        seed: plan.seed,
        ideal: plan.ideal,
        format: plan.format,
        positions: stations.to_vec(),
        legs: setups
            .iter()
            .filter(|s| s.plan.leg.is_some())
            .map(|s| manifest::Leg {
                spec: s.spec.clone(),
                grid: s.grid.clone(),
            })
            .collect(),
        scans: scans.entries.clone(),
        complete: !scans.interrupted,
        warnings: scans.warnings.clone(),
        merged: scans.merged.clone(),
        taxonomy: plan.taxonomy.source.clone(),
        realism: manifest::RealismSection {
            mode: plan.realism,
            registration_params: (plan.realism == Realism::Full).then_some(plan.registration),
            as_built: labelled.as_built.clone(),
            materials: manifest::MaterialsSection {
                table: cfg.materials.clone(),
                elements_per_material,
            },
            round_surfaces: manifest::RoundSurfaces {
                enabled: plan.round_surfaces,
                curved_triangles: scene.curved_triangle_count(),
            },
            max_returns: plan.max_returns,
        },
        registration: scans.registration.clone(),
        label_level: plan.label_level,
        split: manifest::SplitSection {
            level: plan.split_level,
            files: scans.split.clone(),
        },
        points: scans.entries.iter().map(|e| e.points).sum(),
    })
}

/// Stage 8: the L1 class split as a bar chart (taxonomy colours); a failure is a warning.
fn class_split_chart(plan: &Plan, counts: &BTreeMap<u16, u64>, progress: &dyn Progress) {
    let total = counts.values().sum::<u64>().max(1) as f64;
    let bars: Vec<(String, f64, String)> = counts
        .iter()
        .map(|(&id, &n)| {
            let c = plan.taxonomy.class(1, id);
            (
                c.map(|c| c.name.clone())
                    .unwrap_or_else(|| "unlabelled".into()),
                100.0 * n as f64 / total,
                c.map(|c| c.color.clone())
                    .unwrap_or_else(|| "#808080".into()),
            )
        })
        .collect();
    if let Err(e) = pictures::chart::bars(
        &plan.out.join("class_split_l1.png"),
        "Class split of the scans (L1 craft)",
        "% of points",
        &bars,
    ) {
        progress.warning(&format!("could not draw class_split_l1.png: {e}"));
    }
}
