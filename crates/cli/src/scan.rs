//! `bim2scan scan`: build a plan from a survey file and/or the command line, then run it.

use crate::survey::{parse_position, ModelInput, Plan, Realism, SurveyFile};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Arguments of `scan`.
#[derive(clap::Args, Debug, Default, Clone)]
pub struct ScanArgs {
    /// Survey file (TOML). Command-line options override its values.
    pub survey: Option<PathBuf>,
    /// Model file (repeat for several files forming one scene).
    #[arg(long = "model", short = 'm')]
    pub models: Vec<PathBuf>,
    /// Up axis of the model files: z or y.
    #[arg(long)]
    pub up: Option<String>,
    /// Scale from model units to metres.
    #[arg(long)]
    pub scale: Option<f64>,
    /// Tessellation density of curved surfaces: lowest, low, medium, high (default), highest.
    #[arg(long)]
    pub curve_quality: Option<String>,
    /// Largest chord error (m) on circular extrusions (pipes, vessels), which bim2scan
    /// tessellates itself; default: the curve quality's density, refined to 5 mm.
    #[arg(long, value_name = "M")]
    pub chord_tolerance: Option<f64>,
    /// Scanner preset or scanner TOML file.
    #[arg(long)]
    pub scanner: Option<String>,
    /// Resolution setting as on the device (e.g. 1/5 for FARO).
    #[arg(long)]
    pub resolution: Option<String>,
    /// Pulse (measurement) rate in Hz for the resolution setting.
    #[arg(long)]
    pub pulse_rate: Option<f64>,
    /// HELIOS++-style pulse frequency (Hz); needs --scan-freq and --head-rotation.
    #[arg(long)]
    pub pulse_freq: Option<f64>,
    /// HELIOS++-style mirror scan frequency (Hz).
    #[arg(long)]
    pub scan_freq: Option<f64>,
    /// HELIOS++-style head rotation speed (deg/s).
    #[arg(long)]
    pub head_rotation: Option<f64>,
    /// Horizontal field of view (degrees) if narrower than the scanner's.
    #[arg(long)]
    pub hfov: Option<f64>,
    /// Scanner position X,Y,Z[,HEADING_DEG] (repeat for several scans).
    #[arg(long = "position", short = 'p', allow_hyphen_values = true)]
    pub positions: Vec<String>,
    /// Random seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output format: las, ply or xyz.
    #[arg(long)]
    pub format: Option<String>,
    /// Switch off every measurement error (exact first hit of the central ray).
    #[arg(long)]
    pub ideal: bool,
    /// Sub-rays per pulse sampling the beam footprint (1 = central ray only).
    #[arg(long)]
    pub subrays: Option<u32>,
    /// Also write merged.<ext> with all scans (point_source_id = scan index).
    #[arg(long)]
    pub merged: bool,
    /// Realism: none (no measurement errors), scanner (default: the scanner's errors) or full
    /// (plus as-built deviation of the model and per-scan registration error).
    #[arg(long)]
    pub realism: Option<String>,
    /// Voxel size (m) for uniform subsampling of the merged cloud (first point per voxel, in scan order).
    #[arg(long)]
    pub subsample_voxel: Option<f64>,
    /// Minimum distance (m) between points of the merged cloud (Poisson-disk-like subsampling:
    /// a point is kept when no kept point lies closer; in scan order).
    #[arg(long)]
    pub subsample_min_distance: Option<f64>,
    /// Output directory.
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
    /// Taxonomy file (TOML) replacing the built-in one.
    #[arg(long)]
    pub taxonomy: Option<PathBuf>,
    /// Taxonomy level written to LAS `classification` (1, 2 or 3).
    #[arg(long)]
    pub label_level: Option<u8>,
    /// Also write one cloud per class of this level (1, 2 or 3) into DIR/classes_l<N>/.
    #[arg(long)]
    pub split_level: Option<u8>,
    /// Surface material table (TOML; see `bim2scan materials --print-default`).
    #[arg(long)]
    pub materials: Option<PathBuf>,
    /// Returns recorded per pulse (pulsed scanners; default: the scanner file's max_returns).
    #[arg(long)]
    pub max_returns: Option<u32>,
    /// Scan the flat facets of curved elements instead of their smooth (round) surfaces.
    #[arg(long)]
    pub flat_surfaces: bool,
    /// Trace every sub-ray (no footprint shortcut; slower, differs only where an object smaller
    /// than the footprint sits inside it).
    #[arg(long)]
    pub trace_all_subrays: bool,
    /// Trace every central ray through the BVH instead of rasterising the scan grid
    /// (identical points; slower; for checking).
    #[arg(long)]
    pub trace_rays: bool,
    /// HELIOS++ asset search directory for XML surveys (repeatable; searched after the working
    /// directory).
    #[arg(long = "assets")]
    pub assets: Vec<PathBuf>,
    /// Write the scene and survey in HELIOS++ format into DIR (survey.xml, scene.xml,
    /// scanners.xml, platforms.xml, sceneparts/*.obj) instead of scanning.
    #[arg(long)]
    pub export_helios: Option<PathBuf>,
}

/// Loads the taxonomy named on the command line or in a survey, or the built-in one.
pub fn load_taxonomy(path: Option<&Path>) -> Result<taxonomy::Taxonomy> {
    Ok(match path {
        Some(p) => taxonomy::Taxonomy::load(p)?,
        None => taxonomy::Taxonomy::default_taxonomy(),
    })
}

/// Builds the plan: survey file values, overridden by command-line values.
pub fn plan(a: &ScanArgs) -> Result<Plan> {
    let sf = match &a.survey {
        Some(p) => {
            if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("xml")) {
                return plan_helios(a, p);
            }
            SurveyFile::load(p)?
        }
        None => SurveyFile::default(),
    };
    let mut models: Vec<ModelInput> = Vec::new();
    let cli_up: Option<import::UpAxis> = a.up.as_deref().map(str::parse).transpose()?;
    let cli_cq: Option<import::CurveQuality> =
        a.curve_quality.as_deref().map(str::parse).transpose()?;
    if a.models.is_empty() {
        for m in &sf.model {
            let up = match (&cli_up, &m.up) {
                (Some(u), _) => *u,
                (None, Some(u)) => u.parse()?,
                _ => import::UpAxis::Z,
            };
            models.push(ModelInput {
                path: m.path.clone().into(),
                opts: import::ImportOptions {
                    up,
                    scale: a.scale.or(m.scale).unwrap_or(1.0),
                    curve_quality: match (cli_cq, &m.curve_quality) {
                        (Some(c), _) => c,
                        (None, Some(c)) => c.parse()?,
                        _ => Default::default(),
                    },
                    chord_tolerance: chord_tolerance(a.chord_tolerance.or(m.chord_tolerance))?,
                },
                transform: None,
            });
        }
    } else {
        for p in &a.models {
            models.push(ModelInput {
                path: p.clone(),
                opts: import::ImportOptions {
                    up: cli_up.unwrap_or_default(),
                    scale: a.scale.unwrap_or(1.0),
                    curve_quality: cli_cq.unwrap_or_default(),
                    chord_tolerance: chord_tolerance(a.chord_tolerance)?,
                },
                transform: None,
            });
        }
    }
    if models.is_empty() {
        bail!("no model given: use --model FILE or a survey file with [[model]] entries");
    }
    let sc = &sf.scanner;
    let scanner_name = a
        .scanner
        .clone()
        .or_else(|| sc.file.clone())
        .or_else(|| sc.preset.clone())
        .unwrap_or_else(|| "faro-focus-s150".into());
    let spec = scanner::load(&scanner_name)?;
    let pf = a.pulse_freq.or(sc.pulse_freq_hz);
    let sfq = a.scan_freq.or(sc.scan_freq_hz);
    let hr = a.head_rotation.or(sc.head_rotate_deg_s);
    let resolution = a.resolution.clone().or_else(|| {
        if a.pulse_freq.is_some() {
            None
        } else {
            sc.resolution.clone()
        }
    });
    let timing = match (resolution, pf, sfq, hr) {
        (Some(r), None, None, None) => scanner::Timing::Resolution(r),
        (None, Some(p), Some(s), Some(h)) => scanner::Timing::Rates { pulse_freq_hz: p, scan_freq_hz: s, head_rotate_deg_s: h },
        (None, None, None, None) => scanner::Timing::Resolution(spec.default_resolution.clone()),
        (Some(_), _, _, _) => bail!("give either --resolution or the rates --pulse-freq/--scan-freq/--head-rotation, not both"),
        _ => bail!("HELIOS-style timing needs all three of --pulse-freq, --scan-freq and --head-rotation"),
    };
    let subrays = a.subrays.or(sc.subrays).unwrap_or(spec.subrays);
    if subrays == 0 {
        bail!("--subrays must be at least 1");
    }
    let mut stations = Vec::new();
    if a.positions.is_empty() {
        for (i, p) in sf.position.iter().enumerate() {
            stations.push(sim::Station {
                index: i as u32,
                name: p.name.clone().unwrap_or_else(|| format!("scan_{i:03}")),
                position: geom::DVec3::from_array(p.xyz),
                heading_deg: p.heading_deg,
            });
        }
    } else {
        for (i, s) in a.positions.iter().enumerate() {
            let (pos, h) = parse_position(s)?;
            stations.push(sim::Station {
                index: i as u32,
                name: format!("scan_{i:03}"),
                position: pos,
                heading_deg: h,
            });
        }
    }
    if stations.is_empty() {
        bail!("no scan position given: use --position X,Y,Z or [[position]] entries in the survey file");
    }
    if stations.len() > u16::MAX as usize {
        bail!("at most {} positions per survey", u16::MAX);
    }
    let format: io::Format = a
        .format
        .clone()
        .or(sf.format.clone())
        .unwrap_or_else(|| "las".into())
        .parse()?;
    let out = a
        .out
        .clone()
        .or(sf.out.clone().map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("scans"));
    let tax_path = a
        .taxonomy
        .clone()
        .or(sf.taxonomy.clone().map(PathBuf::from));
    let taxonomy = load_taxonomy(tax_path.as_deref())?;
    let label_level = a.label_level.or(sf.label_level).unwrap_or(2);
    let materials = crate::materials::load_table(
        a.materials
            .clone()
            .or(sf.materials.clone().map(PathBuf::from))
            .as_deref(),
    )?;
    let max_returns = a.max_returns.or(sf.max_returns).unwrap_or(spec.max_returns);
    if !(1..=15).contains(&max_returns) {
        bail!("--max-returns must be 1 to 15, got {max_returns}");
    }
    let split_level = a.split_level.or(sf.split_level);
    for (n, v) in [
        ("label level", Some(label_level)),
        ("split level", split_level),
    ] {
        if let Some(v) = v {
            if !(1..=3).contains(&v) {
                bail!("{n} must be 1, 2 or 3, got {v}");
            }
        }
    }
    Ok(Plan {
        trace_all_subrays: a.trace_all_subrays,
        trace_rays: a.trace_rays,
        export_helios: a.export_helios.clone(),
        station_settings: vec![],
        ground_snap: vec![],
        as_built: sf.as_built.clone().unwrap_or_default(),
        registration: sf.registration.unwrap_or_default(),
        materials,
        max_returns,
        round_surfaces: !(a.flat_surfaces || sf.flat_surfaces.unwrap_or(false)),
        taxonomy,
        label_level,
        split_level,
        models,
        spec,
        timing,
        pulse_rate_hz: a.pulse_rate.or(sc.pulse_rate_hz),
        hfov_deg: a.hfov.or(sc.hfov_deg),
        subrays,
        realism: a
            .realism
            .clone()
            .or(sf.realism.clone())
            .map(|s| s.parse())
            .transpose()?
            .unwrap_or(Realism::Scanner),
        ideal: a.ideal
            || sf.ideal.unwrap_or(false)
            || a.realism
                .as_deref()
                .or(sf.realism.as_deref())
                .is_some_and(|r| r.eq_ignore_ascii_case("none")),
        seed: a.seed.or(sf.seed).unwrap_or(0),
        format,
        out,
        merged: a.merged
            || sf.merged.unwrap_or(false)
            || a.subsample_voxel.or(sf.subsample_voxel).is_some()
            || a.subsample_min_distance
                .or(sf.subsample_min_distance)
                .is_some(),
        subsample_min_distance: match a.subsample_min_distance.or(sf.subsample_min_distance) {
            Some(v) if !(v > 0.0 && v.is_finite()) => {
                bail!("--subsample-min-distance must be a positive distance in metres, got {v}")
            }
            v => v,
        },
        subsample_voxel: match a.subsample_voxel.or(sf.subsample_voxel) {
            Some(v) if !(v > 0.0 && v.is_finite()) => {
                bail!("--subsample-voxel must be a positive size in metres, got {v}")
            }
            v => v,
        },
        stations,
    })
}

/// Checks a chord tolerance given on the command line or in a survey file.
pub(crate) fn chord_tolerance(t: Option<f64>) -> Result<Option<f64>> {
    match t {
        Some(t) if !(t > 0.0 && t.is_finite()) => {
            bail!("chord tolerance must be a positive length in metres, got {t}")
        }
        t => Ok(t),
    }
}

/// Builds the plan of a HELIOS++ survey: its scene parts, and one scan per active leg with
/// the leg's scanner settings. Command-line options override as for TOML surveys.
fn plan_helios(a: &ScanArgs, path: &Path) -> Result<Plan> {
    let hs = crate::helios::read(path, &a.assets)?;
    for w in &hs.warnings {
        eprintln!("helios: {w}");
    }
    // Reuse the TOML path for everything not in the XML (format, realism, taxonomy …): plan with
    // a placeholder model and position, then replace models and stations.
    let mut b = ScanArgs {
        survey: None,
        models: vec![hs.parts[0].path.clone()],
        positions: vec!["0,0,0".into()],
        ..a.clone()
    };
    if b.out.is_none() {
        b.out = Some(PathBuf::from("output").join(&hs.name));
    }
    let mut p = plan(&b)?;
    // Scale and curve quality as `plan` parsed them; the up axis from each scene part.
    let base = p.models[0].opts.clone();
    p.models = hs
        .parts
        .iter()
        .map(|part| ModelInput {
            path: part.path.clone(),
            opts: import::ImportOptions {
                up: part.up,
                ..base.clone()
            },
            transform: Some(part.transform),
        })
        .collect();
    p.stations = hs
        .legs
        .iter()
        .enumerate()
        .map(|(i, l)| sim::Station {
            index: i as u32,
            name: format!("leg{i:03}"),
            position: l.position + geom::DVec3::Z * if l.on_ground { 0.0 } else { l.mount_z },
            heading_deg: l.heading_deg,
        })
        .collect();
    p.ground_snap = hs
        .legs
        .iter()
        .map(|l| l.on_ground.then_some(l.mount_z))
        .collect();
    p.station_settings = hs
        .legs
        .iter()
        .map(|l| (l.spec.clone(), l.timing.clone(), Some(l.hfov_deg)))
        .collect();
    p.spec = hs.legs[0].spec.clone();
    p.timing = hs.legs[0].timing.clone();
    p.hfov_deg = Some(hs.legs[0].hfov_deg);
    p.pulse_rate_hz = None;
    if a.subrays.is_none() {
        p.subrays = p.spec.subrays;
    }
    p.max_returns = a.max_returns.unwrap_or(p.spec.max_returns);
    Ok(p)
}

/// Minimum-distance subsampling: a hash grid of cell size d over the kept points.
pub struct MinDistance {
    d: f64,
    cells: std::collections::HashMap<(i64, i64, i64), Vec<geom::DVec3>>,
}

impl MinDistance {
    /// A filter keeping points at least `d` apart.
    pub fn new(d: f64) -> Self {
        MinDistance {
            d,
            cells: Default::default(),
        }
    }
    /// Keeps `p` (returns true) when no kept point lies closer than `d`.
    pub fn insert(&mut self, p: geom::DVec3) -> bool {
        let c = (p / self.d).floor();
        let (cx, cy, cz) = (c.x as i64, c.y as i64, c.z as i64);
        let d2 = self.d * self.d;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(v) = self.cells.get(&(cx + dx, cy + dy, cz + dz)) {
                        if v.iter().any(|q| (*q - p).length_squared() < d2) {
                            return false;
                        }
                    }
                }
            }
        }
        self.cells.entry((cx, cy, cz)).or_default().push(p);
        true
    }
}

/// Runs `scan`.
pub fn run(a: ScanArgs) -> Result<()> {
    let p = plan(&a)?;
    let t0 = Instant::now();
    let mut model = import::Model::default();
    for m in &p.models {
        let mut part = import::load(&m.path, &m.opts)?;
        if let Some(t) = m.transform {
            for e in &mut part.elements {
                e.mesh.transform(|q| t.transform_point3(q));
            }
        }
        model.extend(part);
    }
    for w in model.warnings.iter().take(20) {
        eprintln!("warning: {w}");
    }
    if model.warnings.len() > 20 {
        eprintln!("warning: … {} more warnings", model.warnings.len() - 20);
    }
    eprintln!(
        "loaded {} elements, {} triangles in {:.2} s",
        model.elements.len(),
        model.triangle_count(),
        t0.elapsed().as_secs_f64()
    );
    let summary = execute(&p, &model)?;
    if p.export_helios.is_none() {
        print_summary(&summary);
    }
    Ok(())
}

/// What a survey produced.
pub struct Summary {
    /// Output directory.
    pub out: PathBuf,
    /// (station name, file, points, pulses, seconds).
    pub scans: Vec<(String, PathBuf, u64, u64, f64)>,
    /// Points per class name.
    pub class_points: BTreeMap<String, u64>,
    /// Total points.
    pub points: u64,
}

/// A scan file being completed on its own thread; dropping it (an error or an interrupt in
/// the next scan) still waits, so no file is left half-written.
struct Finishing(Option<std::thread::JoinHandle<Result<io::SinkSummary, io::IoError>>>);

impl Finishing {
    fn wait(&mut self) -> Result<(), io::IoError> {
        match self.0.take() {
            Some(h) => h
                .join()
                .expect("finishing a scan file does not panic")
                .map(|_| ()),
            None => Ok(()),
        }
    }
}

impl Drop for Finishing {
    fn drop(&mut self) {
        let _ = self.wait();
    }
}

/// Prints a short summary.
pub fn print_summary(s: &Summary) {
    for (name, file, pts, pulses, secs) in &s.scans {
        println!(
            "{name}: {pts} points of {pulses} pulses -> {} ({:.2} s, {:.2} M pulses/s)",
            file.display(),
            secs,
            *pulses as f64 / secs.max(1e-9) / 1e6
        );
    }
    println!("class split by L1 craft ({} points):", s.points);
    let mut v: Vec<_> = s.class_points.iter().collect();
    v.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    for (name, n) in v {
        println!(
            "  {:<32} {:>12} {:>6.2} %",
            name,
            n,
            100.0 * *n as f64 / s.points.max(1) as f64
        );
    }
    println!("outputs in {}", s.out.display());
}

fn install_ctrlc() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let f = Arc::new(AtomicBool::new(false));
        let g = f.clone();
        let _ = ctrlc::set_handler(move || {
            if g.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
        f
    })
    .clone()
}

/// Runs a plan on a loaded model: scans every station and writes the outputs.
pub fn execute(p: &Plan, model: &import::Model) -> Result<Summary> {
    let grid = scanner::ScanGrid::resolve_fov(&p.spec, &p.timing, p.pulse_rate_hz, p.hfov_deg)?;
    // Per-station scanner settings (HELIOS++ legs), resolved before any work starts.
    let mut leg_grids: Vec<(scanner::ScannerSpec, scanner::ScanGrid)> = Vec::new();
    for (spec, timing, hfov) in &p.station_settings {
        leg_grids.push((
            spec.clone(),
            scanner::ScanGrid::resolve_fov(spec, timing, None, *hfov)?,
        ));
    }
    let bounds = model.bounds();
    for s in &p.stations {
        if !bounds.contains(s.position) {
            eprintln!(
                "warning: position {} ({:.3}, {:.3}, {:.3}) lies outside the model's bounding box [{:.2}, {:.2}, {:.2}]-[{:.2}, {:.2}, {:.2}]",
                s.name, s.position.x, s.position.y, s.position.z, bounds.min.x, bounds.min.y, bounds.min.z, bounds.max.x, bounds.max.y, bounds.max.z
            );
        }
    }
    let mut labelling = p.taxonomy.classify_level(model, p.label_level);
    let as_built_model;
    let mut realism_json = json!({"mode": p.realism});
    if p.realism == Realism::Full {
        realism_json["registration_params"] = json!(p.registration);
    }
    let model = if p.realism == Realism::Full {
        let clear: Vec<geom::DVec3> = p.stations.iter().map(|s| s.position).collect();
        let (m2, kept, rep) = taxonomy::asbuilt::as_built(
            model,
            &labelling,
            &p.taxonomy,
            &p.as_built,
            p.seed,
            &clear,
        );
        eprintln!("as-built deviation: {} elements moved (RMS {:.1} mm), {} removed, {} clutter objects added", rep.moved, rep.rms_translation_m * 1e3, rep.removed, rep.clutter);
        realism_json["as_built"] = json!({"report": rep, "params": p.as_built, "kept_elements": kept.len(), "model": "as_built.ply"});
        as_built_model = m2;
        labelling = p.taxonomy.classify_level(&as_built_model, p.label_level);
        &as_built_model
    } else {
        model
    };
    if !labelling.decisions.is_empty() {
        eprintln!("{} elements matched no rule and were classified by their shape (see `bim2scan classify`):", labelling.decisions.len());
        for d in labelling.decisions.iter().take(10) {
            eprintln!("  {} -> {} ({:?})", d.name, d.class, d.guess);
        }
    }
    let labels = sim::ElementLabels {
        label: (0..model.elements.len())
            .map(|i| labelling.element_label(i))
            .collect(),
        instance: (0..model.elements.len())
            .map(|i| labelling.element_instance(i))
            .collect(),
        classes: (0..model.elements.len())
            .map(|i| labelling.element_classes(i))
            .collect(),
    };
    let tb = Instant::now();
    let scene = scene::Scene::build(model);
    let st = scene.stats();
    eprintln!(
        "scene: {} triangles, {} references, {} nodes, {:.1} bytes/triangle, built in {:.2} s",
        st.triangles,
        st.references,
        st.nodes,
        scene.memory_bytes() as f64 / st.triangles.max(1) as f64,
        tb.elapsed().as_secs_f64()
    );
    eprintln!("{}", crate::scanners::describe_grid(&p.spec, &grid));
    // Scanners placed on the ground (HELIOS++ onGround): the first surface below them.
    let mut stations = p.stations.clone();
    for (s, snap) in stations.iter_mut().zip(&p.ground_snap) {
        if let Some(h) = snap {
            // Downwards from just above the given position; failing that, the lowest surface.
            let b = scene.bounds();
            let o = geom::DVec3::new(s.position.x, s.position.y, s.position.z + 0.5);
            let down = scene
                .cast_ref(
                    scene.to_local(o),
                    geom::Vec3::NEG_Z,
                    (o.z - b.min.z + 1.0).max(0.0) as f32,
                )
                .map(|(h0, _)| o.z - h0.t as f64);
            let ground = down.or_else(|| {
                let u = geom::DVec3::new(s.position.x, s.position.y, b.min.z - 1.0);
                scene
                    .cast_ref(
                        scene.to_local(u),
                        geom::Vec3::Z,
                        (b.max.z - u.z + 1.0) as f32,
                    )
                    .map(|(h0, _)| u.z + h0.t as f64)
            });
            match ground {
                Some(g) => s.position.z = g + h,
                None => eprintln!(
                    "warning: {}: no ground below ({:.2}, {:.2}); kept z = {:.2}",
                    s.name, s.position.x, s.position.y, s.position.z
                ),
            }
        }
    }
    let stations = &stations;
    std::fs::create_dir_all(&p.out)
        .with_context(|| format!("cannot create output directory {}", p.out.display()))?;
    if p.realism == Realism::Full {
        io::write_atomic(
            &p.out.join("as_built.ply"),
            &crate::convert::ply(model, &labelling),
        )?;
    }
    let mut registration = vec![];
    let mut cfg = sim::ScanConfig::new(p.spec.clone(), grid.clone(), p.seed);
    cfg.ideal = p.ideal;
    cfg.subrays = p.subrays;
    cfg.max_returns = p.max_returns;
    cfg.round_surfaces = p.round_surfaces;
    cfg.adaptive_footprint = !p.trace_all_subrays;
    cfg.raster = if p.trace_rays {
        sim::RasterUse::Never
    } else {
        sim::RasterUse::Auto
    };
    cfg.materials = p.materials.materials.clone();
    cfg.element_material = crate::materials::assign(model, &labelling, &p.taxonomy, &p.materials);
    let mut material_use: BTreeMap<&str, usize> = BTreeMap::new();
    for &m in &cfg.element_material {
        *material_use
            .entry(cfg.materials[m as usize].name.as_str())
            .or_default() += 1;
    }
    realism_json["materials"] =
        json!({"table": cfg.materials, "elements_per_material": material_use});
    realism_json["round_surfaces"] =
        json!({"enabled": p.round_surfaces, "curved_triangles": scene.curved_triangle_count()});
    realism_json["max_returns"] = json!(p.max_returns);
    if let Some(dir) = &p.export_helios {
        let legs: Vec<(&sim::Station, &scanner::ScannerSpec, &scanner::ScanGrid)> = stations
            .iter()
            .enumerate()
            .map(|(i, s)| match leg_grids.get(i) {
                Some((sp, g)) => (s, sp, g),
                None => (s, &p.spec, &grid),
            })
            .collect();
        let files = crate::helios::export(
            dir,
            &crate::helios::ExportInput {
                model,
                labelling: &labelling,
                taxonomy: &p.taxonomy,
                materials: &cfg.materials,
                element_material: &cfg.element_material,
                stations: legs,
                subrays: if p.ideal { 1 } else { p.subrays },
            },
        )?;
        eprintln!(
            "HELIOS++ export: {} files in {} (run there: helios++ survey.xml; or bim2scan scan {}/survey.xml)",
            files.len(),
            dir.display(),
            dir.display()
        );
        return Ok(Summary {
            out: dir.clone(),
            scans: vec![],
            class_points: Default::default(),
            points: 0,
        });
    }
    let cancel = install_ctrlc();
    let ext = p.format.extension();
    let mut voxels: std::collections::HashSet<(i64, i64, i64)> = Default::default();
    let mut min_dist = p.subsample_min_distance.map(MinDistance::new);
    // Bound of the class ids points carry (LAS stores them as u8 when it allows).
    let class_limit = [0, 1, 2].map(|k| {
        labels
            .classes
            .iter()
            .map(|c| c[k] as u32 + 1)
            .max()
            .unwrap_or(1)
    });
    // Bound of the line/sample indices of every scan (LAS stores them as u16 when it allows).
    let index_limit = leg_grids
        .iter()
        .map(|(_, g)| g)
        .chain([&grid])
        .map(|g| g.lines.max(g.samples))
        .max()
        .unwrap_or(u32::MAX);
    let mut merged = if p.merged {
        let first = stations[0].position;
        Some(io::create_sink(
            p.format,
            &p.out.join(format!("merged.{ext}")),
            &io::SinkHeader {
                offset: first.round(),
                scale: 1e-5,
                source_id: 0,
                pose: None,
                index_limit,
                class_limit,
            },
        )?)
    } else {
        None
    };
    let mut scans = Vec::new();
    let mut finishing = Finishing(None);
    let mut scan_json = Vec::new();
    // Points per L1 class id (a flat table: a map look-up per point shows in profiles).
    let mut class_table = vec![0u64; 1 << 16];
    let mut split: BTreeMap<u16, Box<dyn io::PointSink>> = BTreeMap::new();
    let split_dir = p.split_level.map(|l| p.out.join(format!("classes_l{l}")));
    if let Some(d) = &split_dir {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    let mut split_err: Option<io::IoError> = None;
    let mut time_offset = 0.0;
    let mut total = 0u64;
    for (si, s) in stations.iter().enumerate() {
        let (cfg, grid) = match leg_grids.get(si) {
            Some((spec, g)) => {
                let mut c = cfg.clone();
                c.spec = spec.clone();
                c.grid = g.clone();
                (std::borrow::Cow::Owned(c), g)
            }
            None => (std::borrow::Cow::Borrowed(&cfg), &grid),
        };
        let cfg: &sim::ScanConfig = &cfg;
        let file = p.out.join(format!("scan_{:03}.{ext}", s.index));
        let mut sink = io::create_sink(
            p.format,
            &file,
            &io::SinkHeader {
                offset: s.position.round(),
                scale: 1e-5,
                source_id: s.index as u16,
                pose: Some((s.position, s.heading_deg)),
                index_limit: grid.lines.max(grid.samples),
                class_limit,
            },
        )?;
        let pb = ProgressBar::new(grid.pulses());
        pb.set_style(
            ProgressStyle::with_template(
                "{prefix} [{bar:30}] {percent}% {human_pos}/{human_len} pulses {per_sec} ETA {eta}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        pb.set_prefix(s.name.clone());
        let mut merr: Option<io::IoError> = None;
        // Registration error of this scan (pose noise), applied to its points.
        let reg = if p.realism == Realism::Full {
            let mut r = geom::Rng::new(geom::mix64(p.seed ^ 0x4E6_1571 ^ s.index as u64));
            let rp = &p.registration;
            let t = geom::DVec3::new(r.normal(), r.normal(), r.normal()) * rp.translation_sigma_m;
            let (ax, ay, az) = (
                (r.normal() * rp.tilt_sigma_deg).to_radians(),
                (r.normal() * rp.tilt_sigma_deg).to_radians(),
                (r.normal() * rp.heading_sigma_deg).to_radians(),
            );
            registration.push(json!({"scan": s.index, "translation_m": t.to_array(), "rotation_deg": [ax.to_degrees(), ay.to_degrees(), az.to_degrees()]}));
            Some((
                geom::DMat3::from_rotation_z(az)
                    * geom::DMat3::from_rotation_y(ay)
                    * geom::DMat3::from_rotation_x(ax),
                t,
            ))
        } else {
            None
        };
        let stats = sim::scan_station(
            &scene,
            &labels,
            &cfg,
            s,
            time_offset,
            &mut |pts| {
                if let Some((rot, t)) = reg {
                    for q in pts.iter_mut() {
                        q.position = s.position + rot * (q.position - s.position) + t;
                    }
                }
                let pts: &[io::ScanPoint] = pts;
                for q in pts {
                    class_table[q.classes[0] as usize] += 1;
                }
                if let (Some(level), Some(dir)) = (p.split_level, &split_dir) {
                    let mut groups: BTreeMap<u16, Vec<io::ScanPoint>> = BTreeMap::new();
                    for q in pts {
                        groups
                            .entry(q.classes[(level - 1) as usize])
                            .or_default()
                            .push(*q);
                    }
                    for (c, g) in groups {
                        if !split.contains_key(&c) {
                            let name = p.taxonomy.class_name(level, c).unwrap_or("unlabelled");
                            match io::create_sink(
                                p.format,
                                &dir.join(format!("{name}.{ext}")),
                                &io::SinkHeader {
                                    offset: stations[0].position.round(),
                                    scale: 1e-5,
                                    source_id: 0,
                                    pose: None,
                                    index_limit,
                                    class_limit,
                                },
                            ) {
                                Ok(sk) => {
                                    split.insert(c, sk);
                                }
                                Err(e) => {
                                    split_err = Some(e);
                                    continue;
                                }
                            }
                        }
                        if let Err(e) = split.get_mut(&c).expect("inserted").write(&g) {
                            split_err = Some(e);
                        }
                    }
                }
                sink.write(pts)?;
                if let Some(m) = merged.as_mut() {
                    let r = match (p.subsample_voxel, min_dist.as_mut()) {
                        (_, Some(md)) => {
                            let kept: Vec<io::ScanPoint> = pts
                                .iter()
                                .filter(|q| md.insert(q.position))
                                .copied()
                                .collect();
                            m.write(&kept)
                        }
                        (None, None) => m.write(pts),
                        (Some(v), None) => {
                            let kept: Vec<io::ScanPoint> = pts
                                .iter()
                                .filter(|q| {
                                    voxels.insert((
                                        (q.position.x / v).floor() as i64,
                                        (q.position.y / v).floor() as i64,
                                        (q.position.z / v).floor() as i64,
                                    ))
                                })
                                .copied()
                                .collect();
                            m.write(&kept)
                        }
                    };
                    if let Err(e) = r {
                        merr = Some(e);
                    }
                }
                Ok(())
            },
            &|n| pb.inc(n),
            &cancel,
        );
        pb.finish_and_clear();
        let stats = stats?;
        if let Some(e) = merr.or(split_err.take()) {
            return Err(e.into());
        }
        // The file is completed (the last LAZ chunks compressed, renamed into place) on its
        // own thread while the next scan runs; every point sent was written to it.
        let points = stats.points;
        finishing.wait()?;
        finishing.0 = Some(std::thread::spawn(move || sink.finish()));
        total += points;
        time_offset += grid.duration_s();
        scan_json.push(json!({
            "index": s.index,
            "name": s.name,
            "file": file.file_name().map(|f| f.to_string_lossy().to_string()),
            "position": [s.position.x, s.position.y, s.position.z],
            "heading_deg": s.heading_deg,
            "pulses": stats.pulses,
            "points": points,
            "rays": stats.rays,
        }));
        scans.push((s.name.clone(), file, points, stats.pulses, stats.seconds));
    }
    finishing.wait()?;
    let class_counts: BTreeMap<u16, u64> = (0..=u16::MAX)
        .zip(class_table)
        .filter(|&(_, n)| n > 0)
        .collect();
    let merged_json = match merged {
        Some(m) => {
            let s = m.finish()?;
            json!({"file": s.path.file_name().map(|f| f.to_string_lossy().to_string()), "points": s.points, "subsample_voxel_m": p.subsample_voxel, "subsample_min_distance_m": p.subsample_min_distance})
        }
        None => serde_json::Value::Null,
    };
    let mut split_json = vec![];
    for (c, s) in split {
        let sum = s.finish()?;
        split_json.push(json!({"class": c, "name": p.split_level.and_then(|l| p.taxonomy.class_name(l, c)), "file": sum.path.strip_prefix(&p.out).unwrap_or(&sum.path).display().to_string(), "points": sum.points}));
    }
    // labels.json
    io::write_json(&p.out.join("labels.json"), &labelling)?;
    // manifest.json (no timings or dates: identical inputs give identical bytes)
    let mut inputs = Vec::new();
    for src in &model.sources {
        let path = Path::new(&src.path);
        let sha = if path.exists() {
            Some(io::sha256_file(path)?)
        } else {
            None
        };
        inputs.push(json!({"path": src.path, "bytes": src.bytes, "sha256": sha}));
    }
    let (sv, sh) = grid.spacing_at(10.0);
    let manifest = json!({
        "tool": "bim2scan",
        "version": env!("CARGO_PKG_VERSION"),
        "inputs": inputs,
        "model": {"elements": model.elements.len(), "triangles": model.triangle_count(),
                   "bounds_min": bounds.min.to_array(), "bounds_max": bounds.max.to_array()},
        "scanner": {
            "spec": p.spec,
            "timing": p.timing,
            "grid": grid,
            "derived": {"columns": grid.panorama_columns(), "rows": grid.panorama_rows(), "pulses": grid.pulses(),
                        "duration_s": grid.duration_s(), "spacing_at_10m_m": [sv, sh], "scan_freq_hz": grid.scan_freq_hz()},
            "subrays": if p.ideal { 1 } else { p.subrays },
        },
        "seed": p.seed,
        "ideal": p.ideal,
        "format": p.format,
        "positions": stations,
        "legs": leg_grids.iter().map(|(sp, g)| json!({"spec": sp, "grid": g})).collect::<Vec<_>>(),
        "scans": scan_json,
        "merged": merged_json,
        "taxonomy": p.taxonomy.source,
        "realism": realism_json,
        "registration": registration,
        "label_level": p.label_level,
        "split": {"level": p.split_level, "files": split_json},
        "points": total,
    });
    io::write_json(&p.out.join("manifest.json"), &manifest)?;
    let total_pts = class_counts.values().sum::<u64>().max(1) as f64;
    let bars: Vec<(String, f64, String)> = class_counts
        .iter()
        .map(|(&id, &n)| {
            let c = p.taxonomy.class(1, id);
            (
                c.map(|c| c.name.clone())
                    .unwrap_or_else(|| "unlabelled".into()),
                100.0 * n as f64 / total_pts,
                c.map(|c| c.color.clone())
                    .unwrap_or_else(|| "#808080".into()),
            )
        })
        .collect();
    if let Err(e) = eval::plot::bars(
        &p.out.join("class_split_l1.png"),
        "Class split of the scans (L1 craft)",
        "% of points",
        &bars,
    ) {
        eprintln!("warning: could not draw class_split_l1.png: {e}");
    }
    let class_points = class_counts
        .into_iter()
        .map(|(id, n)| {
            (
                labelling
                    .class_name(1, id)
                    .unwrap_or("unlabelled")
                    .to_string(),
                n,
            )
        })
        .collect();
    Ok(Summary {
        out: p.out.clone(),
        scans,
        class_points,
        points: total,
    })
}
