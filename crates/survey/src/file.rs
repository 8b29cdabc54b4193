//! The survey file (TOML) as written by users: every value optional, relative paths
//! resolved against the file's folder. [`crate::Plan::merge`] merges it with command-line overrides.

use crate::error::{bail, invalid, Context, Result, SurveyError};
use crate::plan::{Realism, RegistrationParams};
use geom::DVec3;
use serde::{Deserialize, Deserializer};
use std::path::Path;
use std::str::FromStr;

/// Deserializes an optional option value through its `FromStr` (case-insensitive, with the
/// same message as on the command line).
fn parsed<'de, D, T>(d: D) -> std::result::Result<Option<T>, D::Error>
where
    D: Deserializer<'de>,
    T: FromStr,
    T::Err: std::fmt::Display,
{
    let s: Option<String> = Option::deserialize(d)?;
    s.map(|s| s.parse().map_err(serde::de::Error::custom))
        .transpose()
}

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
    #[serde(default, deserialize_with = "parsed")]
    pub up: Option<import::UpAxis>,
    /// Unit scale to metres.
    #[serde(default)]
    pub scale: Option<f64>,
    /// Curved-surface tessellation: lowest, low, medium, high, highest.
    #[serde(default, deserialize_with = "parsed")]
    pub curve_quality: Option<import::CurveQuality>,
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
    /// Output format: las, laz, ply, xyz, e57.
    #[serde(default, deserialize_with = "parsed")]
    pub format: Option<io::Format>,
    /// Output directory (relative to the survey file).
    pub out: Option<String>,
    /// Also write one merged cloud of all scans.
    pub merged: Option<bool>,
    /// Also write each scan's panoramas (PNG) beside it.
    pub pictures: Option<bool>,
    /// Voxel size (m) subsampling the merged cloud.
    pub subsample_voxel: Option<f64>,
    /// Minimum point distance (m) subsampling the merged cloud.
    pub subsample_min_distance: Option<f64>,
    /// Realism: none, scanner (default) or full.
    #[serde(default, deserialize_with = "parsed")]
    pub realism: Option<Realism>,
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
    /// CRS of the model's coordinates (as `--crs`).
    pub crs: Option<String>,
    /// Creation date of the files, YYYY-MM-DD (as `--creation-date`).
    pub creation_date: Option<String>,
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
        let mut s: SurveyFile = toml::from_str(&text).map_err(|e| SurveyError::File {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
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

/// Parses `X,Y,Z[,HEADING]`.
pub fn parse_position(s: &str) -> Result<(DVec3, f64)> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| {
            invalid!("position '{s}' must be X,Y,Z or X,Y,Z,HEADING_DEG in metres/degrees: {e}")
        })?;
    if !(v.len() == 3 || v.len() == 4) || v.iter().any(|x| !x.is_finite()) {
        bail!("position '{s}' must be X,Y,Z or X,Y,Z,HEADING_DEG (finite numbers)");
    }
    Ok((
        DVec3::new(v[0], v[1], v[2]),
        v.get(3).copied().unwrap_or(0.0),
    ))
}

/// The resolution a generated plant's survey scans at unless asked otherwise.
pub const GENERATED_SURVEY_RESOLUTION: &str = "1/10";

/// Writes a generated plant: its IFC at `ifc` and its survey (`resolution`, `seed`) beside it as
/// `<stem>.survey.toml`, naming the IFC by file name. Returns the survey's path.
pub fn write_generated_plant(
    ifc: &Path,
    plant: &plantgen::Plant,
    resolution: &str,
    seed: u64,
) -> Result<std::path::PathBuf> {
    io::write_atomic(ifc, plant.ifc.as_bytes())?;
    let stem = ifc
        .file_stem()
        .map_or("plant".into(), |s| s.to_string_lossy().to_string());
    let survey = ifc.with_file_name(format!("{stem}.survey.toml"));
    let name = ifc
        .file_name()
        .map_or("plant.ifc".into(), |s| s.to_string_lossy().to_string());
    let text = plantgen::survey_toml(plant, &name, resolution, seed);
    io::write_atomic(&survey, text.as_bytes())?;
    Ok(survey)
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
