//! The survey file (TOML) and its resolution into a runnable plan.

use anyhow::{bail, Context, Result};
use geom::DVec3;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// `[scanner]` table of a survey file.
#[derive(Debug, Default, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ScannerSection {
    /// Preset name.
    pub preset: Option<String>,
    /// Scanner TOML file (relative to the survey file).
    pub file: Option<String>,
    /// Vendor-style resolution setting.
    pub resolution: Option<String>,
    /// Pulse rate for the resolution setting.
    pub pulse_rate_hz: Option<f64>,
    /// HELIOS++-style pulse frequency.
    pub pulse_freq_hz: Option<f64>,
    /// HELIOS++-style scan frequency.
    pub scan_freq_hz: Option<f64>,
    /// HELIOS++-style head rotation speed.
    pub head_rotate_deg_s: Option<f64>,
    /// Horizontal FOV override (degrees).
    pub hfov_deg: Option<f64>,
    /// Sub-rays per pulse.
    pub subrays: Option<u32>,
}

/// `[[model]]` entries.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ModelSection {
    /// Model file (relative to the survey file).
    pub path: String,
    /// Up axis: "z" (default) or "y".
    #[serde(default)]
    pub up: Option<String>,
    /// Unit scale to metres.
    #[serde(default)]
    pub scale: Option<f64>,
    /// Curved-surface tessellation: lowest, low, medium, high, highest.
    #[serde(default)]
    pub curve_quality: Option<String>,
    /// Largest chord error (m) on circular extrusions (see `--chord-tolerance`).
    #[serde(default)]
    pub chord_tolerance: Option<f64>,
}

/// `[[position]]` entries.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct PositionSection {
    /// Optional name.
    pub name: Option<String>,
    /// Scanner centre (m).
    pub xyz: [f64; 3],
    /// Heading (degrees).
    #[serde(default)]
    pub heading_deg: f64,
}

/// A survey file.
#[derive(Debug, Default, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct SurveyFile {
    /// Seed of all random effects.
    pub seed: Option<u64>,
    /// Output format: las, ply, xyz.
    pub format: Option<String>,
    /// Output directory (relative to the survey file).
    pub out: Option<String>,
    /// Also write one merged cloud of all scans.
    pub merged: Option<bool>,
    /// Voxel size (m) subsampling the merged cloud.
    pub subsample_voxel: Option<f64>,
    /// Minimum point distance (m) subsampling the merged cloud.
    pub subsample_min_distance: Option<f64>,
    /// Realism: none, scanner (default) or full.
    pub realism: Option<String>,
    /// Switch measurement errors off.
    pub ideal: Option<bool>,
    /// Taxonomy file (relative to the survey file); default: the built-in one.
    pub taxonomy: Option<String>,
    /// Taxonomy level written to LAS classification (1-3, default 2).
    pub label_level: Option<u8>,
    /// Also write one cloud per class of this level (1-3).
    pub split_level: Option<u8>,
    /// Surface material table (relative to the survey file); default: the built-in one.
    pub materials: Option<String>,
    /// Returns per pulse (pulsed scanners).
    pub max_returns: Option<u32>,
    /// Scan flat facets instead of the smooth surfaces of curved elements.
    pub flat_surfaces: Option<bool>,
    /// As-built deviation magnitudes used by `realism = "full"`.
    #[serde(default)]
    pub as_built: Option<taxonomy::asbuilt::AsBuiltParams>,
    /// Registration error per scan used by `realism = "full"`.
    #[serde(default)]
    pub registration: Option<RegistrationParams>,
    /// Scanner settings.
    #[serde(default)]
    pub scanner: ScannerSection,
    /// Models (one scene).
    #[serde(default)]
    pub model: Vec<ModelSection>,
    /// Scan positions.
    #[serde(default)]
    pub position: Vec<PositionSection>,
}

impl SurveyFile {
    /// Reads and parses a survey file, resolving relative paths against its directory.
    pub fn load(path: &Path) -> Result<SurveyFile> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read survey file {}", path.display()))?;
        let mut s: SurveyFile =
            toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e))?;
        let base = path.parent().unwrap_or(Path::new(""));
        let rel = |p: &str| -> String {
            let pp = Path::new(p);
            if pp.is_absolute() {
                p.to_string()
            } else {
                base.join(pp).display().to_string()
            }
        };
        for m in &mut s.model {
            m.path = rel(&m.path);
        }
        if let Some(f) = &s.scanner.file {
            s.scanner.file = Some(rel(f));
        }
        if let Some(o) = &s.out {
            s.out = Some(rel(o));
        }
        if let Some(t) = &s.taxonomy {
            s.taxonomy = Some(rel(t));
        }
        if let Some(t) = &s.materials {
            s.materials = Some(rel(t));
        }
        Ok(s)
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

/// A model input of a plan.
#[derive(Debug, Clone)]
pub struct ModelInput {
    /// File.
    pub path: PathBuf,
    /// Import options.
    pub opts: import::ImportOptions,
    /// Extra file → world transform applied after import (HELIOS++ scene part filters).
    pub transform: Option<geom::DMat4>,
}

/// A fully resolved survey.
#[derive(Debug, Clone)]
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
    /// Output directory.
    pub out: PathBuf,
    /// Write merged cloud.
    pub merged: bool,
    /// Voxel subsampling of the merged cloud.
    pub subsample_voxel: Option<f64>,
    /// Minimum-distance subsampling of the merged cloud.
    pub subsample_min_distance: Option<f64>,
    /// Realism level.
    pub realism: Realism,
    /// Stations.
    pub stations: Vec<sim::Station>,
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
    /// Trace central rays through the BVH (no angular rasterisation).
    pub trace_rays: bool,
    /// Write a HELIOS++ export here instead of scanning.
    pub export_helios: Option<PathBuf>,
    /// Per-station scanner settings (HELIOS++ legs); empty: every station uses `spec`,
    /// `timing`, `pulse_rate_hz` and `hfov_deg`.
    pub station_settings: Vec<(scanner::ScannerSpec, scanner::Timing, Option<f64>)>,
    /// Per station: `Some(h)` places the scanner `h` metres above the ground below it.
    pub ground_snap: Vec<Option<f64>>,
    /// As-built deviation (realism full).
    pub as_built: taxonomy::asbuilt::AsBuiltParams,
    /// Registration error (realism full).
    pub registration: RegistrationParams,
}

/// Parses `X,Y,Z[,HEADING]`.
pub fn parse_position(s: &str) -> Result<(DVec3, f64)> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| {
            format!("position '{s}' must be X,Y,Z or X,Y,Z,HEADING_DEG in metres/degrees")
        })?;
    if !(v.len() == 3 || v.len() == 4) || v.iter().any(|x| !x.is_finite()) {
        bail!("position '{s}' must be X,Y,Z or X,Y,Z,HEADING_DEG (finite numbers)");
    }
    Ok((
        DVec3::new(v[0], v[1], v[2]),
        v.get(3).copied().unwrap_or(0.0),
    ))
}

/// How realistic the simulation is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Realism {
    /// No measurement errors (as `--ideal`).
    None,
    /// The scanner's measurement errors (default).
    Scanner,
    /// Scanner errors plus as-built deviation of the model (moved/removed elements, clutter) and
    /// per-scan registration error.
    Full,
}

impl std::str::FromStr for Realism {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "none" => Realism::None,
            "scanner" => Realism::Scanner,
            "full" => Realism::Full,
            _ => bail!("realism must be none, scanner or full, got '{s}'"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn realism_sections_parse_and_reject_typos() {
        let s: SurveyFile = toml::from_str(
            "realism = \"full\"\n[as_built]\nsmall_items_sigma_m = 0.05\n[registration]\ntranslation_sigma_m = 0.001\n",
        )
        .unwrap();
        let ab = s.as_built.unwrap();
        assert_eq!(ab.small_items_sigma_m, 0.05);
        assert_eq!(
            ab.slab_sigma_m,
            taxonomy::asbuilt::AsBuiltParams::default().slab_sigma_m
        );
        let r = s.registration.unwrap();
        assert_eq!(r.translation_sigma_m, 0.001);
        assert_eq!(
            r.heading_sigma_deg,
            RegistrationParams::default().heading_sigma_deg
        );
        let e = toml::from_str::<SurveyFile>("[as_built]\nslab_sigma = 1.0\n").unwrap_err();
        assert!(e.to_string().contains("slab_sigma"), "{e}");
    }
}
