//! `manifest.json`: what a survey read, which settings it used and what it wrote. One typed
//! schema for the writer ([`crate::run`]) and every reader (cluster merge, Python, viewer).
//!
//! Holds no timings or dates: identical inputs give identical bytes. Written through a JSON
//! value, so keys appear in sorted order.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The whole manifest.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    /// Always "bim2scan".
    pub tool: String,
    /// bim2scan version.
    pub version: String,
    /// Model files read, with their checksums.
    pub inputs: Vec<InputFile>,
    /// The scanned model.
    pub model: ModelSummary,
    /// The survey's scanner settings (legs may differ: `legs`).
    pub scanner: ScannerSection,
    /// Seed of all random effects.
    pub seed: u64,
    /// No measurement errors.
    pub ideal: bool,
    /// Point format of the scans.
    pub format: io::Format,
    /// Scan stations (after ground snapping).
    pub positions: Vec<sim::Station>,
    /// Per-station scanner settings of HELIOS++ legs.
    pub legs: Vec<Leg>,
    /// One entry per scan file.
    pub scans: Vec<ScanEntry>,
    /// False when the survey was interrupted: `scans` lists the scans that were completed.
    #[serde(default = "yes")]
    pub complete: bool,
    /// What went wrong without stopping the survey: positions inside solids or under the
    /// model, scans without points.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// The merged cloud, if written.
    pub merged: Option<MergedOutput>,
    /// Where the taxonomy came from.
    pub taxonomy: String,
    /// Realism settings and what they did.
    pub realism: RealismSection,
    /// Registration error applied to each scan (realism full).
    pub registration: Vec<RegistrationError>,
    /// Taxonomy level of LAS `classification`.
    pub label_level: u8,
    /// Per-class clouds.
    pub split: SplitSection,
    /// Points of all scans.
    pub points: u64,
}

/// A model file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct InputFile {
    /// Path as given.
    pub path: String,
    /// Size.
    pub bytes: u64,
    /// SHA-256 (hex) when the file exists.
    pub sha256: Option<String>,
}

/// Size and extent of the scanned model.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ModelSummary {
    /// Elements.
    pub elements: usize,
    /// Triangles.
    pub triangles: usize,
    /// Bounding box minimum (m).
    pub bounds_min: [f64; 3],
    /// Bounding box maximum (m).
    pub bounds_max: [f64; 3],
}

/// The scanner, its timing and the grid they give.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ScannerSection {
    /// Scanner description.
    pub spec: scanner::ScannerSpec,
    /// Timing as given.
    pub timing: scanner::Timing,
    /// Resolved grid.
    pub grid: scanner::ScanGrid,
    /// Derived numbers of the grid.
    pub derived: GridDerived,
    /// Sub-rays per pulse (1 when ideal).
    pub subrays: u32,
}

/// Numbers derived from a grid.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct GridDerived {
    /// Panorama columns.
    pub columns: u32,
    /// Panorama rows.
    pub rows: u32,
    /// Pulses.
    pub pulses: u64,
    /// Scan duration (s).
    pub duration_s: f64,
    /// Point spacing at 10 m (vertical, horizontal; m).
    pub spacing_at_10m_m: [f64; 2],
    /// Mirror frequency (Hz).
    pub scan_freq_hz: f64,
}

impl GridDerived {
    /// The derived numbers of `grid`.
    pub fn of(grid: &scanner::ScanGrid) -> Self {
        let (sv, sh) = grid.spacing_at(10.0);
        GridDerived {
            columns: grid.panorama_columns(),
            rows: grid.panorama_rows(),
            pulses: grid.pulses(),
            duration_s: grid.duration_s(),
            spacing_at_10m_m: [sv, sh],
            scan_freq_hz: grid.scan_freq_hz(),
        }
    }
}

/// A HELIOS++ leg's own scanner.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Leg {
    /// Scanner.
    pub spec: scanner::ScannerSpec,
    /// Grid.
    pub grid: scanner::ScanGrid,
}

/// One scan file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ScanEntry {
    /// Station index.
    pub index: u32,
    /// Station name.
    pub name: String,
    /// File name in the output folder.
    pub file: Option<String>,
    /// Scanner position (m).
    pub position: [f64; 3],
    /// Heading (degrees).
    pub heading_deg: f64,
    /// Pulses fired.
    pub pulses: u64,
    /// Points written.
    pub points: u64,
    /// Rays cast.
    pub rays: u64,
    /// Hits on curved elements by how they were measured: on the exact surface, on the
    /// smooth fallback (elements without a known exact surface) or left on a facet.
    pub surface_hits: sim::SurfaceHits,
}

/// The merged cloud.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MergedOutput {
    /// File name.
    pub file: Option<String>,
    /// Points.
    pub points: u64,
    /// Voxel subsampling (m).
    pub subsample_voxel_m: Option<f64>,
    /// Minimum-distance subsampling (m).
    pub subsample_min_distance_m: Option<f64>,
}

/// Realism settings and their effect.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RealismSection {
    /// Realism level.
    pub mode: crate::Realism,
    /// Registration error magnitudes (realism full).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub registration_params: Option<crate::RegistrationParams>,
    /// As-built deviation (realism full).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub as_built: Option<AsBuiltSection>,
    /// Surface materials.
    pub materials: MaterialsSection,
    /// Smooth-surface intersection of curved elements.
    pub round_surfaces: RoundSurfaces,
    /// Returns per pulse.
    pub max_returns: u32,
}

/// What the as-built deviation did.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct AsBuiltSection {
    /// Moved, removed, clutter.
    pub report: taxonomy::asbuilt::AsBuiltReport,
    /// Magnitudes.
    pub params: taxonomy::asbuilt::AsBuiltParams,
    /// Elements of the original model kept.
    pub kept_elements: usize,
    /// The perturbed model's file.
    pub model: String,
}

/// The material table and its use.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MaterialsSection {
    /// The table.
    pub table: Vec<sim::SurfaceMaterial>,
    /// Elements per material name.
    pub elements_per_material: BTreeMap<String, usize>,
}

/// Smooth-surface intersection.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RoundSurfaces {
    /// On (not `--flat-surfaces`).
    pub enabled: bool,
    /// Triangles with corner normals.
    pub curved_triangles: usize,
}

/// The registration error of one scan.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RegistrationError {
    /// Scan index.
    pub scan: u32,
    /// Translation (m).
    pub translation_m: [f64; 3],
    /// Rotations about X, Y, Z (degrees).
    pub rotation_deg: [f64; 3],
}

/// The per-class clouds.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SplitSection {
    /// Taxonomy level split by.
    pub level: Option<u8>,
    /// One file per class.
    pub files: Vec<SplitFile>,
}

/// One per-class cloud.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SplitFile {
    /// Class id.
    pub class: u16,
    /// Class name.
    pub name: Option<String>,
    /// Path relative to the output folder.
    pub file: String,
    /// Points.
    pub points: u64,
}

impl Manifest {
    /// Writes `path` atomically (sorted keys, pretty, trailing newline).
    pub fn write(&self, path: &std::path::Path) -> Result<(), io::IoError> {
        let value = serde_json::to_value(self).expect("the manifest serialises");
        io::write_json(path, &value)
    }

    /// What an evaluation report shows of this survey ([`io::run::Run`]).
    pub fn run_info(&self) -> io::run::Run {
        let timing = match &self.scanner.timing {
            scanner::Timing::Resolution(r) => format!("resolution {r}"),
            scanner::Timing::Rates {
                pulse_freq_hz,
                scan_freq_hz,
                head_rotate_deg_s,
            } => format!(
                "{pulse_freq_hz} Hz pulses, {scan_freq_hz} Hz mirror, {head_rotate_deg_s} °/s head"
            ),
        };
        io::run::Run {
            version: self.version.clone(),
            scanner: self.scanner.spec.name.clone(),
            timing,
            pulses_per_scan: self.scanner.derived.pulses,
            realism: format!("{:?}", self.realism.mode).to_lowercase(),
            ideal: self.ideal,
            seed: self.seed,
            positions: self
                .positions
                .iter()
                .map(|p| io::run::RunPosition {
                    name: p.name.clone(),
                    position: p.position.to_array(),
                })
                .collect(),
            inputs: self
                .inputs
                .iter()
                .map(|i| io::run::RunInput {
                    path: i.path.clone(),
                    bytes: i.bytes,
                    sha256: i.sha256.clone().unwrap_or_default(),
                })
                .collect(),
        }
    }

    /// What a report shows of the survey behind a cloud: from the `manifest.json` beside
    /// `cloud`, when there is a readable one.
    pub fn run_beside(cloud: &std::path::Path) -> Option<io::run::Run> {
        let path = cloud.parent()?.join("manifest.json");
        Manifest::read(&path).ok().map(|m| m.run_info())
    }

    /// Reads a manifest.
    pub fn read(path: &std::path::Path) -> Result<Manifest, crate::SurveyError> {
        let text = std::fs::read_to_string(path).map_err(|e| io::IoError::Read {
            path: path.into(),
            source: e,
        })?;
        serde_json::from_str(&text).map_err(|e| crate::SurveyError::File {
            path: path.into(),
            message: format!("not a bim2scan manifest: {e}"),
        })
    }
}

fn yes() -> bool {
    true
}
