//! `metrics.json`: one typed schema for [`crate::evaluate`] (the writer), the report and every
//! reader (`bim2scan eval`'s summary, the Python package, the viewer). Written through a JSON
//! value, so keys appear in sorted order.

use crate::Stats;
use serde::{Deserialize, Serialize};

/// The run record is `io`'s ([`io::run::Run`]): the survey writes it, the report reads it.
pub use io::run::{Run, RunInput, RunPosition};

/// The whole file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Metrics {
    /// Always "bim2scan eval".
    pub tool: String,
    /// bim2scan version.
    pub version: String,
    /// Density radius (m).
    pub radius: f64,
    /// One entry per cloud.
    pub clouds: Vec<CloudMetrics>,
    /// Coverage of the model by all clouds together (with a model).
    pub coverage: Option<Coverage>,
    /// The most-scanned large pipes (with a model).
    pub pipe_sections: Vec<PipeSection>,
    /// The reference cloud's metrics and cloud-to-cloud distances (with `--reference`).
    pub reference: Option<Reference>,
    /// The survey the clouds came from (from its `manifest.json`, when known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<Run>,
}

/// The metrics of one cloud.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CloudMetrics {
    /// File.
    pub path: String,
    /// Points.
    pub points: usize,
    /// Surface density.
    pub density: Density,
    /// Points per class (levels 1–3).
    pub class_split: Vec<ClassShare>,
    /// Distance to the model (with a model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance_to_model: Option<Distance>,
    /// The survey's coverage (all clouds together), repeated per cloud.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage: Option<CloudCoverage>,
}

/// Points within a sphere of `radius` (the point itself included), per πr².
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Density {
    /// Sphere radius (m).
    pub radius: f64,
    /// Median (points/m²).
    pub median: f64,
    /// 25th percentile.
    pub p25: f64,
    /// 75th percentile.
    pub p75: f64,
    /// Mean.
    pub mean: f64,
    /// Maximum.
    pub max: f64,
    /// Per L1 class.
    pub per_class_l1: Vec<ClassStats>,
}

/// Statistics of one class.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ClassStats {
    /// Taxonomy level.
    pub level: u8,
    /// Class id.
    pub id: u16,
    /// Class name.
    pub name: String,
    /// The statistics.
    pub stats: Stats,
}

/// A class's share of the points.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ClassShare {
    /// Taxonomy level.
    pub level: u8,
    /// Class id.
    pub id: u16,
    /// Class name.
    pub name: String,
    /// Points.
    pub points: u64,
    /// Share of the cloud's points.
    pub share: f64,
}

/// Exact point-to-triangle distances (within 5 m).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Distance {
    /// Median (m).
    pub median: f64,
    /// 25th percentile.
    pub p25: f64,
    /// 75th percentile.
    pub p75: f64,
    /// Mean.
    pub mean: f64,
    /// Maximum.
    pub max: f64,
    /// Points within 5 m.
    pub n: usize,
    /// Signed distances (positive on the side a triangle's winding faces).
    pub signed: Stats,
    /// Per L1 class.
    pub per_class_l1: Vec<ClassStats>,
    /// Per L2 class.
    #[serde(default)]
    pub per_class_l2: Vec<ClassStats>,
    /// The elements whose points lie farthest from the model (by median).
    #[serde(default)]
    pub worst_elements: Vec<ElementDistance>,
    /// Points farther than 5 m from the model.
    pub beyond_5m: usize,
}

/// How far one element's points lie from the model.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ElementDistance {
    /// Instance id (labels.json).
    pub instance: u32,
    /// Element name.
    pub name: String,
    /// IFC GlobalId (or the source's id).
    pub guid: String,
    /// L2 class name.
    pub class_l2: String,
    /// Points.
    pub points: usize,
    /// Median distance (m).
    pub median: f64,
    /// 95th percentile (m).
    pub p95: f64,
}

/// The survey's coverage as listed per cloud.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CloudCoverage {
    /// Distance (m) within which a surface sample counts as covered.
    pub distance: f64,
    /// Covered share of the model's surface.
    pub share: f64,
    /// Always "all clouds together".
    pub scope: String,
}

/// Share of the model's surface with a point within `distance`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Coverage {
    /// Distance (m).
    pub distance: f64,
    /// How `distance` was chosen: "given" or "from the point spacing".
    #[serde(default)]
    pub distance_source: String,
    /// Covered share of the whole surface.
    pub share: f64,
    /// Surface area (m²).
    pub area_m2: f64,
    /// Covered area (m²).
    pub covered_m2: f64,
    /// The scannable surface: the part an unobstructed line of sight reaches from at least
    /// one scanner position (known when the positions are).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scannable: Option<Scannable>,
    /// Per class (levels 1 and 2).
    pub per_class: Vec<ClassCoverage>,
    /// The least covered elements (of more than 0.5 m²).
    pub least_covered: Vec<ElementCoverage>,
}

/// Coverage of the scannable part of the surface.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Scannable {
    /// Scannable area (m²).
    pub area_m2: f64,
    /// Scannable share of the whole surface.
    pub share_of_surface: f64,
    /// Covered share of the scannable surface.
    pub covered_share: f64,
    /// Scanner positions the lines of sight were cast from.
    pub positions: usize,
}

/// Coverage of one class.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ClassCoverage {
    /// Taxonomy level.
    pub level: u8,
    /// Class id.
    pub id: u16,
    /// Class name.
    pub name: String,
    /// Surface area (m²).
    pub area_m2: f64,
    /// Covered share.
    pub share: f64,
}

/// Coverage of one element.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ElementCoverage {
    /// Element index.
    pub element: usize,
    /// Instance id (element index + 1).
    pub instance: usize,
    /// Name.
    pub name: String,
    /// IFC GlobalId.
    pub guid: Option<String>,
    /// IFC class.
    pub ifc_class: Option<String>,
    /// Surface area (m²).
    pub area_m2: f64,
    /// Covered share.
    pub share: f64,
}

/// Radial residuals of one pipe's points.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PipeSection {
    /// Element index.
    pub element: usize,
    /// Instance id.
    pub instance: usize,
    /// Name.
    pub name: String,
    /// IFC GlobalId.
    pub guid: Option<String>,
    /// Radius of the mesh about its principal axis (m).
    pub radius: f64,
    /// Points on the pipe.
    pub points: usize,
    /// Points taken for mixed pixels (beyond the robust band around the median residual
    /// against the circle) and left out of the robust figures.
    #[serde(default)]
    pub mixed_pixels: usize,
    /// Against the ideal circle.
    pub residual_circle: Residual,
    /// Against the model (signed distance, to the exact surface where known).
    pub residual_mesh: Residual,
}

/// A residual distribution.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Residual {
    /// Root mean square (m) of every point.
    pub rms: f64,
    /// Statistics of every point.
    pub stats: Stats,
    /// Median of the points that are not mixed pixels (m).
    #[serde(default)]
    pub robust_median: f64,
    /// Median absolute deviation from it, unscaled (m).
    #[serde(default)]
    pub robust_mad: f64,
    /// 95th percentile of the absolute residual of the points that are not mixed pixels (m).
    #[serde(default)]
    pub robust_p95_abs: f64,
}

/// A real (reference) cloud against the first synthetic one.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Reference {
    /// The reference's own metrics.
    pub metrics: CloudMetrics,
    /// Distances from the synthetic cloud to the reference.
    pub cloud_to_reference: Stats,
    /// Distances from the reference to the synthetic cloud.
    pub reference_to_cloud: Stats,
    /// The realism fingerprint of the first cloud against the reference (both on their grids).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fingerprint: Option<calib::fingerprint::Fingerprint>,
    /// Why there is no fingerprint (a cloud without a grid or a position …).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fingerprint_note: Option<String>,
}

impl Metrics {
    /// Writes `path` atomically (sorted keys, pretty, trailing newline).
    pub fn write(&self, path: &std::path::Path) -> Result<(), io::IoError> {
        io::write_json(
            path,
            &serde_json::to_value(self).expect("metrics serialise"),
        )
    }
    /// Reads a `metrics.json`.
    pub fn read(path: &std::path::Path) -> Result<Metrics, crate::EvalError> {
        let text = std::fs::read_to_string(path).map_err(|e| io::IoError::Read {
            path: path.into(),
            source: e,
        })?;
        serde_json::from_str(&text).map_err(|e| {
            crate::EvalError::Other(format!(
                "{}: not a bim2scan metrics.json: {e}",
                path.display()
            ))
        })
    }
}
