//! The typed plan a survey resolves to, and the one place where command-line overrides,
//! survey-file values and defaults are merged ([`Plan::resolve`]).

use crate::error::{bail, invalid, Result};
use crate::file::{parse_position, ModelSection, SurveyFile};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The scanner of a survey that names none.
pub const DEFAULT_SCANNER: &str = "faro-focus-s150";

/// How realistic the simulation is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Realism {
    /// No measurement errors (as `--ideal`).
    None,
    /// The scanner's measurement errors (default).
    #[default]
    Scanner,
    /// Scanner errors plus as-built deviation of the model (moved/removed elements, clutter) and
    /// per-scan registration error.
    Full,
}

geom::named!(Realism { None = "none", Scanner = "scanner", Full = "full" });

impl std::str::FromStr for Realism {
    type Err = crate::SurveyError;
    fn from_str(s: &str) -> Result<Self> {
        <Realism as geom::named::Named>::from_name(s).ok_or_else(|| {
            crate::error::invalid!("realism must be none, scanner or full, got '{s}'")
        })
    }
}

/// Registration (pose) error per scan: σ of the translation per axis and of the rotations.
#[derive(Debug, Clone, Copy, Deserialize, serde::Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct RegistrationParams {
    /// σ of the translation per axis (m); 1–3 mm target-based, 2–5 mm cloud-to-cloud.
    pub translation_sigma_m: f64,
    /// σ of the tilts about X and Y (degrees).
    pub tilt_sigma_deg: f64,
    /// σ of the heading (rotation about Z, degrees).
    pub heading_sigma_deg: f64,
}

impl Default for RegistrationParams {
    fn default() -> Self {
        RegistrationParams {
            translation_sigma_m: 0.003,
            tilt_sigma_deg: 0.005,
            heading_sigma_deg: 0.01,
        }
    }
}

/// A model input of a plan. Serialized without its path: the plan's checksum takes the
/// file's content instead ([`crate::parts::plan_checksum`]).
#[derive(Debug, Clone, serde::Serialize)]
pub struct ModelInput {
    /// File.
    #[serde(skip)]
    pub path: PathBuf,
    /// Import options.
    pub opts: import::ImportOptions,
    /// Extra file → world transform applied after import (HELIOS++ scene part filters).
    pub transform: Option<geom::DMat4>,
}

/// Scanner settings of one station when they differ from the plan's (HELIOS++ legs).
#[derive(Debug, Clone, serde::Serialize)]
pub struct LegSettings {
    /// Scanner of the leg.
    pub spec: scanner::ScannerSpec,
    /// Timing of the leg.
    pub timing: scanner::Timing,
    /// Horizontal field of view (degrees).
    pub hfov_deg: Option<f64>,
}

/// One scan of a plan: the pose, its own scanner settings if any, and ground snapping.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StationPlan {
    /// Index, name and pose.
    pub station: sim::Station,
    /// Scanner settings of this station (`None`: the plan's).
    pub leg: Option<LegSettings>,
    /// `Some(h)`: the scanner stands `h` metres above the ground below its position
    /// (HELIOS++ `onGround`).
    pub ground_snap: Option<f64>,
}

/// A fully resolved survey. Serialized, it is what decides the scans' bytes (the resume
/// checksum hashes it with the models' contents): every field counts unless it is marked
/// `skip` with the reason, so a new setting cannot be forgotten.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Plan {
    /// Model files.
    pub models: Vec<ModelInput>,
    /// Scanner.
    pub spec: scanner::ScannerSpec,
    /// Timing.
    pub timing: scanner::Timing,
    /// Pulse rate for resolution timing.
    pub pulse_rate_hz: Option<f64>,
    /// Horizontal FOV override.
    pub hfov_deg: Option<f64>,
    /// Sub-rays.
    pub subrays: u32,
    /// Ideal mode.
    pub ideal: bool,
    /// Seed.
    pub seed: u64,
    /// Output format.
    pub format: io::Format,
    /// Output directory (where, not what).
    #[serde(skip)]
    pub out: PathBuf,
    /// Write merged cloud.
    pub merged: bool,
    /// Write each scan's panoramas (`scan_NNN.panorama_{l1,l2,intensity,range}.png`).
    pub pictures: bool,
    /// Voxel subsampling of the merged cloud.
    pub subsample_voxel: Option<f64>,
    /// Minimum-distance subsampling of the merged cloud.
    pub subsample_min_distance: Option<f64>,
    /// Realism level.
    pub realism: Realism,
    /// Stations.
    pub stations: Vec<StationPlan>,
    /// Taxonomy.
    pub taxonomy: taxonomy::Taxonomy,
    /// Level written to LAS classification.
    pub label_level: u8,
    /// Per-class split outputs at this level.
    pub split_level: Option<u8>,
    /// Surface materials.
    pub materials: sim::MaterialTable,
    /// Returns per pulse.
    pub max_returns: u32,
    /// Intersect smooth surfaces of curved elements.
    pub round_surfaces: bool,
    /// Trace every sub-ray (no footprint shortcut).
    pub trace_all_subrays: bool,
    /// Trace central rays through the BVH (no angular rasterisation; identical points).
    #[serde(skip)]
    pub trace_rays: bool,
    /// Write a HELIOS++ export here instead of scanning (never in parts).
    #[serde(skip)]
    pub export_helios: Option<PathBuf>,
    /// As-built deviation (realism full).
    pub as_built: taxonomy::asbuilt::AsBuiltParams,
    /// Registration error (realism full).
    pub registration: RegistrationParams,
    /// What resolving the survey could not reproduce (HELIOS++ features), for the caller to show.
    #[serde(skip)]
    pub warnings: Vec<String>,
    /// The CRS written into the files (LAS WKT VLR, E57 coordinate metadata).
    pub crs: io::meta::Crs,
    /// The files' creation date.
    pub created: io::meta::CreationDate,
    /// This task's share of the scans (None: every scan; which scans, not how).
    #[serde(skip)]
    pub task: Option<crate::parts::TaskShare>,
    /// Reuse the scans whose part manifests are valid.
    #[serde(skip)]
    pub resume: bool,
    /// Reuse every scan, scanning none (`survey merge`): a missing or damaged scan is an error.
    #[serde(skip)]
    pub merge_only: bool,
    /// The survey file and overrides it was resolved from ([`Plan::resolve`]), recorded in
    /// `parts/plan.json` for `survey merge` (how it was said, not what).
    #[serde(skip)]
    pub origin: Option<crate::parts::PlanOrigin>,
}

/// Values given on the command line (or by a caller such as the Python package); each
/// overrides the survey file's, which override the defaults.
// The field docs are also `bim2scan scan --help` (the command line's copy), for a terminal.
#[allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]
#[derive(Debug, Default, Clone, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Overrides {
    /// Model file (repeat for several files forming one scene).
    pub models: Vec<PathBuf>,
    /// Up axis of the model files.
    pub up: Option<import::UpAxis>,
    /// Scale from model units to metres.
    pub scale: Option<f64>,
    /// Tessellation density of curved surfaces (default: high).
    pub curve_quality: Option<import::CurveQuality>,
    /// Largest chord error (m) on circular extrusions (pipes, vessels), which bim2scan
    /// tessellates itself; default: the curve quality's density, refined to 5 mm.
    pub chord_tolerance: Option<f64>,
    /// Scanner preset or scanner TOML file.
    pub scanner: Option<String>,
    /// Resolution setting as on the device (e.g. 1/5 for FARO).
    pub resolution: Option<String>,
    /// Pulse (measurement) rate in Hz for the resolution setting.
    pub pulse_rate: Option<f64>,
    /// HELIOS++-style pulse frequency (Hz); needs --scan-freq and --head-rotation.
    pub pulse_freq: Option<f64>,
    /// HELIOS++-style mirror scan frequency (Hz).
    pub scan_freq: Option<f64>,
    /// HELIOS++-style head rotation speed (deg/s).
    pub head_rotation: Option<f64>,
    /// Horizontal field of view (degrees) if narrower than the scanner's.
    pub hfov: Option<f64>,
    /// Scanner position X,Y,Z[,HEADING_DEG] (repeat for several scans).
    pub positions: Vec<String>,
    /// Random seed.
    pub seed: Option<u64>,
    /// Output format.
    pub format: Option<io::Format>,
    /// Switch off every measurement error (exact first hit of the central ray).
    pub ideal: bool,
    /// Sub-rays per pulse sampling the beam footprint (1 = central ray only).
    pub subrays: Option<u32>,
    /// Also write merged.<ext> with all scans (point_source_id = scan index).
    pub merged: bool,
    /// Also write each scan's panoramas beside it (scan_NNN.panorama_l1/l2/intensity/range.png:
    /// one pixel per pulse of the grid, coloured by L1 and L2 class, intensity and range; black:
    /// no return).
    pub pictures: bool,
    /// Realism: none (no measurement errors), scanner (default: the scanner's errors) or full
    /// (plus as-built deviation of the model and per-scan registration error).
    pub realism: Option<Realism>,
    /// Voxel size (m) for uniform subsampling of the merged cloud (first point per voxel, in scan order).
    pub subsample_voxel: Option<f64>,
    /// Minimum distance (m) between points of the merged cloud (Poisson-disk-like subsampling:
    /// a point is kept when no kept point lies closer; in scan order).
    pub subsample_min_distance: Option<f64>,
    /// Output directory.
    pub out: Option<PathBuf>,
    /// Taxonomy file (TOML) replacing the built-in one.
    pub taxonomy: Option<PathBuf>,
    /// Taxonomy level written to LAS `classification` (1, 2 or 3).
    pub label_level: Option<u8>,
    /// Also write one cloud per class of this level (1, 2 or 3) into DIR/classes_l<N>/.
    pub split_level: Option<u8>,
    /// Surface material table (TOML; see `bim2scan materials --print-default`).
    pub materials: Option<PathBuf>,
    /// Returns recorded per pulse (pulsed scanners; default: the scanner file's max_returns).
    pub max_returns: Option<u32>,
    /// Scan the flat facets of curved elements instead of their smooth (round) surfaces.
    pub flat_surfaces: bool,
    /// CRS of the model's coordinates, written into LAS (WKT VLR) and E57: EPSG:<code> (the
    /// UTM zones of WGS 84 and ETRS89, 4326), a WKT string or @<file with WKT>; default: a
    /// local engineering CRS (the model's frame in metres).
    pub crs: Option<String>,
    /// Creation date written into the files (YYYY-MM-DD); default: SOURCE_DATE_EPOCH when set,
    /// else 2000-01-01, so runs stay reproducible.
    pub creation_date: Option<String>,
    /// Trace every sub-ray (no footprint shortcut; slower, differs only where an object smaller
    /// than the footprint sits inside it).
    pub trace_all_subrays: bool,
    /// Trace every central ray through the BVH instead of rasterising the scan grid
    /// (identical points; slower; for checking).
    pub trace_rays: bool,
    /// HELIOS++ asset search directory for XML surveys (repeatable; searched after the working
    /// directory).
    pub assets: Vec<PathBuf>,
    /// Write the scene and survey in HELIOS++ format into DIR (survey.xml, scene.xml,
    /// scanners.xml, platforms.xml, sceneparts/*.obj) instead of scanning.
    pub export_helios: Option<PathBuf>,
    /// --task, --tasks, --resume: a task's share of the scans, reusing finished ones.
    #[serde(flatten)]
    pub share: crate::parts::TaskRequest,
}

/// A value that must be a positive, finite number of metres when given.
fn positive_m(v: Option<f64>, what: &str) -> Result<Option<f64>> {
    match v {
        Some(v) if !(v > 0.0 && v.is_finite()) => {
            bail!("{what} must be a positive distance in metres, got {v}")
        }
        v => Ok(v),
    }
}

impl Plan {
    /// Resolves a survey: the file at `survey` (TOML, or HELIOS++ XML by its extension; none:
    /// the overrides alone), overridden by `o`.
    pub fn resolve(survey: Option<&Path>, o: &Overrides) -> Result<Plan> {
        let mut plan = Plan::resolve_unrecorded(survey, o)?;
        plan.origin = Some(crate::parts::PlanOrigin::here(survey, o));
        Ok(plan)
    }

    fn resolve_unrecorded(survey: Option<&Path>, o: &Overrides) -> Result<Plan> {
        let file = match survey {
            Some(p) if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("xml")) => {
                return crate::helios::plan(p, o);
            }
            Some(p) if is_model_file(p) => bail!(
                "{} is a model, not a survey: give it as a model with scan positions, or name it \
                 in a survey file's [[model]] entries",
                p.display()
            ),
            Some(p) => SurveyFile::load(p)?,
            None => SurveyFile::default(),
        };
        Plan::merge(&file, o)
    }

    /// Merges a parsed survey file with the overrides.
    pub fn merge(sf: &SurveyFile, o: &Overrides) -> Result<Plan> {
        let stations = stations(sf, o);
        let mut plan = Plan::merge_settings(sf, o, vec![])?;
        plan.stations = stations?;
        Ok(plan)
    }

    /// Merges everything but the positions, which the caller gives (HELIOS++ legs).
    pub fn merge_settings(
        sf: &SurveyFile,
        o: &Overrides,
        stations: Vec<StationPlan>,
    ) -> Result<Plan> {
        let models = models(sf, o)?;
        if models.is_empty() {
            bail!("no model given: give a model file or a survey file with [[model]] entries");
        }
        let sc = &sf.scanner;
        let scanner_name = o
            .scanner
            .clone()
            .or_else(|| sc.file.clone())
            .or_else(|| sc.preset.clone())
            .unwrap_or_else(|| DEFAULT_SCANNER.into());
        let spec = scanner::load(&scanner_name)?;
        let timing = timing(sf, o, &spec)?;
        // Checked now, before a model is loaded: a wrong resolution fails at once.
        scanner::ScanGrid::resolve_fov(
            &spec,
            &timing,
            o.pulse_rate.or(sc.pulse_rate_hz),
            o.hfov.or(sc.hfov_deg),
        )?;
        let subrays = o.subrays.or(sc.subrays).unwrap_or(spec.subrays);
        if subrays == 0 {
            bail!("subrays must be at least 1");
        }
        let tax_path = o
            .taxonomy
            .clone()
            .or(sf.taxonomy.clone().map(PathBuf::from));
        let taxonomy = taxonomy::Taxonomy::load_or_builtin(tax_path.as_deref())?;
        let mat_path = o
            .materials
            .clone()
            .or(sf.materials.clone().map(PathBuf::from));
        let materials = sim::MaterialTable::load_or_builtin(mat_path.as_deref())?;
        let max_returns = o.max_returns.or(sf.max_returns).unwrap_or(spec.max_returns);
        if !(1..=15).contains(&max_returns) {
            bail!("max_returns must be 1 to 15, got {max_returns}");
        }
        let label_level = o.label_level.or(sf.label_level).unwrap_or(2);
        let split_level = o.split_level.or(sf.split_level);
        for (n, v) in [
            ("label level", Some(label_level)),
            ("split level", split_level),
        ] {
            if let Some(v) = v.filter(|v| !(1..=3).contains(v)) {
                bail!("{n} must be 1, 2 or 3, got {v}");
            }
        }
        let realism = o.realism.or(sf.realism).unwrap_or(Realism::Scanner);
        let subsample_voxel =
            positive_m(o.subsample_voxel.or(sf.subsample_voxel), "subsample_voxel")?;
        let subsample_min_distance = positive_m(
            o.subsample_min_distance.or(sf.subsample_min_distance),
            "subsample_min_distance",
        )?;
        Ok(Plan {
            trace_all_subrays: o.trace_all_subrays,
            trace_rays: o.trace_rays,
            export_helios: o.export_helios.clone(),
            as_built: sf.as_built.clone().unwrap_or_default(),
            registration: sf.registration.unwrap_or_default(),
            materials,
            max_returns,
            round_surfaces: !(o.flat_surfaces || sf.flat_surfaces.unwrap_or(false)),
            taxonomy,
            label_level,
            split_level,
            models,
            pulse_rate_hz: o.pulse_rate.or(sc.pulse_rate_hz),
            hfov_deg: o.hfov.or(sc.hfov_deg),
            spec,
            timing,
            subrays,
            ideal: o.ideal || sf.ideal.unwrap_or(false) || realism == Realism::None,
            realism,
            seed: o.seed.or(sf.seed).unwrap_or(0),
            format: o.format.or(sf.format).unwrap_or(io::Format::Las),
            out: o
                .out
                .clone()
                .or(sf.out.clone().map(PathBuf::from))
                .unwrap_or_else(|| PathBuf::from("scans")),
            pictures: o.pictures || sf.pictures.unwrap_or(false),
            merged: o.merged
                || sf.merged.unwrap_or(false)
                || subsample_voxel.is_some()
                || subsample_min_distance.is_some(),
            subsample_min_distance,
            subsample_voxel,
            stations,
            warnings: vec![],
            crs: crs(o.crs.as_deref().or(sf.crs.as_deref()))?,
            created: creation_date(o.creation_date.as_deref().or(sf.creation_date.as_deref()))?,
            task: o.share.task_share()?,
            resume: o.share.resume,
            merge_only: false,
            origin: None,
        })
    }

    /// A plan of the given stations with every other setting at its default (as a survey file
    /// that names only the scanner and positions): no model files (for
    /// [`crate::run_on_model`]), the scanner's own sub-rays and returns, seed 0, LAS, scanner
    /// realism, the built-in taxonomy and materials.
    pub fn new(
        spec: scanner::ScannerSpec,
        timing: scanner::Timing,
        stations: Vec<StationPlan>,
        out: PathBuf,
    ) -> Plan {
        Plan {
            crs: io::meta::Crs::Local,
            created: creation_date(None).unwrap_or_default(),
            models: vec![],
            subrays: spec.subrays,
            max_returns: spec.max_returns,
            spec,
            timing,
            pulse_rate_hz: None,
            hfov_deg: None,
            ideal: false,
            seed: 0,
            format: io::Format::Las,
            out,
            merged: false,
            pictures: false,
            subsample_voxel: None,
            subsample_min_distance: None,
            realism: Realism::Scanner,
            stations,
            taxonomy: taxonomy::Taxonomy::default_taxonomy(),
            label_level: 2,
            split_level: None,
            materials: sim::MaterialTable::default_table(),
            round_surfaces: true,
            trace_all_subrays: false,
            trace_rays: false,
            export_helios: None,
            as_built: Default::default(),
            registration: Default::default(),
            warnings: vec![],
            task: None,
            resume: false,
            merge_only: false,
            origin: None,
        }
    }

    /// The grid of the plan's own scanner settings.
    pub fn grid(&self) -> Result<scanner::ScanGrid> {
        Ok(scanner::ScanGrid::resolve_fov(
            &self.spec,
            &self.timing,
            self.pulse_rate_hz,
            self.hfov_deg,
        )?)
    }

    /// True when the plan asks for the survey-long clouds (merged, per class), which need
    /// every scan's exact points.
    pub fn needs_points(&self) -> bool {
        self.merged || self.split_level.is_some()
    }

    /// True when each scan keeps its exact points in a spool (`parts/scan_NNN.points`): the
    /// plan needs them and the run is in parts (a task, or resumable), so `survey merge` or a
    /// later `--resume` can build the survey-long clouds byte-identical to one run.
    pub fn spools(&self) -> bool {
        self.needs_points() && (self.task.is_some() || self.resume)
    }

    /// True when this run writes the survey-long clouds itself: it is not a task (a task's
    /// scans go to their spools, and `survey merge` makes these clouds).
    pub fn writes_survey_clouds(&self) -> bool {
        self.task.is_none()
    }
}

/// The models: the command line's files (with its options), else the survey file's entries
/// (each with its own options, overridden by the command line's).
fn models(sf: &SurveyFile, o: &Overrides) -> Result<Vec<ModelInput>> {
    let input = |path: PathBuf, m: Option<&ModelSection>| -> Result<ModelInput> {
        Ok(ModelInput {
            path,
            opts: import::ImportOptions {
                up: o.up.or(m.and_then(|m| m.up)).unwrap_or_default(),
                scale: o.scale.or(m.and_then(|m| m.scale)).unwrap_or(1.0),
                curve_quality: o
                    .curve_quality
                    .or(m.and_then(|m| m.curve_quality))
                    .unwrap_or_default(),
                chord_tolerance: import::check_chord_tolerance(
                    o.chord_tolerance.or(m.and_then(|m| m.chord_tolerance)),
                )?,
            },
            transform: None,
        })
    };
    if o.models.is_empty() {
        sf.model
            .iter()
            .map(|m| input(m.path.clone().into(), Some(m)))
            .collect()
    } else {
        o.models.iter().map(|p| input(p.clone(), None)).collect()
    }
}

/// Vendor-style (resolution) or HELIOS++-style (rates) timing; the command line's resolution
/// wins over the file's unless rates are given on the command line.
fn timing(sf: &SurveyFile, o: &Overrides, spec: &scanner::ScannerSpec) -> Result<scanner::Timing> {
    let sc = &sf.scanner;
    let pf = o.pulse_freq.or(sc.pulse_freq_hz);
    let sfq = o.scan_freq.or(sc.scan_freq_hz);
    let hr = o.head_rotation.or(sc.head_rotate_deg_s);
    let resolution = o.resolution.clone().or_else(|| {
        if o.pulse_freq.is_some() {
            None
        } else {
            sc.resolution.clone()
        }
    });
    Ok(match (resolution, pf, sfq, hr) {
        (Some(r), None, None, None) => scanner::Timing::Resolution(r),
        (None, Some(p), Some(s), Some(h)) => scanner::Timing::Rates { pulse_freq_hz: p, scan_freq_hz: s, head_rotate_deg_s: h },
        (None, None, None, None) => scanner::Timing::Resolution(spec.default_resolution.clone()),
        (Some(_), _, _, _) => bail!("give either a resolution or the rates pulse_freq, scan_freq and head_rotation, not both"),
        _ => bail!("HELIOS-style timing needs all three of pulse_freq, scan_freq and head_rotation"),
    })
}

/// The stations: the command line's positions, else the survey file's.
fn stations(sf: &SurveyFile, o: &Overrides) -> Result<Vec<StationPlan>> {
    let plain = |index: usize, name: String, position, heading_deg| StationPlan {
        station: sim::Station {
            index: index as u32,
            name,
            position,
            heading_deg,
        },
        leg: None,
        ground_snap: None,
    };
    let stations: Vec<StationPlan> = if o.positions.is_empty() {
        sf.position
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let name = p.name.clone().unwrap_or_else(|| format!("scan_{i:03}"));
                plain(i, name, geom::DVec3::from_array(p.xyz), p.heading_deg)
            })
            .collect()
    } else {
        o.positions
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let (pos, h) = parse_position(s)?;
                Ok(plain(i, format!("scan_{i:03}"), pos, h))
            })
            .collect::<Result<_>>()?
    };
    if stations.is_empty() {
        bail!("no scan position given: give positions X,Y,Z or [[position]] entries in the survey file");
    }
    if stations.len() > u16::MAX as usize {
        bail!("at most {} positions per survey", u16::MAX);
    }
    Ok(stations)
}

/// The CRS setting: EPSG code, WKT or @file; local when not given.
fn crs(s: Option<&str>) -> Result<io::meta::Crs> {
    match s {
        None => Ok(io::meta::Crs::Local),
        Some(s) => io::meta::Crs::parse(s).map_err(|e| invalid!("crs: {e}")),
    }
}

/// The creation date: given (YYYY-MM-DD), else `SOURCE_DATE_EPOCH`, else the fixed default.
fn creation_date(s: Option<&str>) -> Result<io::meta::CreationDate> {
    if let Some(s) = s {
        return io::meta::CreationDate::parse(s)
            .ok_or_else(|| invalid!("creation date '{s}' is not a date: use YYYY-MM-DD"));
    }
    match std::env::var("SOURCE_DATE_EPOCH") {
        Ok(v) => v
            .trim()
            .parse::<i64>()
            .map(io::meta::CreationDate::from_unix)
            .map_err(|_| invalid!("SOURCE_DATE_EPOCH '{v}' is not a number of seconds")),
        Err(_) => Ok(io::meta::CreationDate::default()),
    }
}

/// True for files the importers read as models (by extension), which a survey never is.
fn is_model_file(p: &Path) -> bool {
    let ext = p
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    matches!(
        ext.as_str(),
        "ifc" | "ifczip" | "obj" | "gltf" | "glb" | "ply" | "stl" | "fbx"
    )
}
