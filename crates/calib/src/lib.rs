//! Scanner calibration from real scans (`bim2scan calibrate`).
//!
//! [`calibrate`] reads real scans (E57 with their row/column grid, several Data3D per file;
//! LAS/LAZ/PLY with a given position, their grid from bim2scan's line/sample or rebuilt from
//! the angles, [`rebuild`]) and estimates, each with its
//! method (module docs) and uncertainty: the horizontal and vertical angular steps and the
//! field of view ([`steps`]); range noise against range and intensity on flat patches found
//! automatically, roughness apart from instrument noise, and the intensity model
//! ([`patches`]); no-returns and dropouts against incidence, range and intensity, cropping
//! excluded, and mixed pixels at depth edges ([`coverage`]). [`scanner_file`] turns the
//! estimates into a scanner file `scan --scanner` accepts, from a base preset for what a scan
//! cannot tell, with a comment per calibrated value; [`report`] writes the estimates and their
//! fits as `calibration.json`, `calibration.md` and plots; [`fingerprint`] sets a synthetic
//! scan's statistics beside a real one's (`eval --reference`).
#![deny(missing_docs)]

pub mod beam;
pub mod coverage;
pub mod fingerprint;
pub mod grid;
pub mod patches;
pub mod rebuild;
pub mod report;
pub mod scanner_file;
pub mod stats;
pub mod steps;

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Errors of a calibration.
#[derive(Debug, thiserror::Error)]
pub enum CalibError {
    /// A scan could not be read.
    #[error(transparent)]
    Cloud(#[from] io::CloudError),
    /// The base scanner could not be loaded.
    #[error(transparent)]
    Scanner(#[from] scanner::ScannerError),
    /// An output could not be written.
    #[error(transparent)]
    Io(#[from] io::IoError),
    /// The input cannot be calibrated from, with what is missing.
    #[error("{0}")]
    Input(String),
}

/// Results of this crate.
pub type Result<T, E = CalibError> = std::result::Result<T, E>;

/// What to calibrate from.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CalibrationRequest {
    /// Real scans (E57, PTX, LAS, LAZ, PLY).
    pub scans: Vec<PathBuf>,
    /// The scan position (world) for files that record no pose (LAS/LAZ/PLY).
    pub position: Option<[f64; 3]>,
    /// Preset or scanner file for what the scans cannot tell (default: the survey library's).
    pub base: Option<String>,
}

/// The estimates of one scan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScanCalibration {
    /// File.
    pub file: String,
    /// Scan name in the file.
    pub scan: String,
    /// Points.
    pub points: usize,
    /// Cells holding more than one point (later returns).
    pub multiple_returns: usize,
    /// Most points in one cell (returns of one pulse; 1 without later returns).
    #[serde(default)]
    pub max_returns_per_pulse: usize,
    /// Angular steps and field of view.
    pub steps: steps::Steps,
    /// Range noise (None: no flat patch).
    pub noise: Option<patches::Noise>,
    /// Intensity model (None: no intensity or no patch).
    pub intensity: Option<patches::Intensity>,
    /// No-returns and dropouts.
    pub dropouts: coverage::Dropouts,
    /// Mixed pixels at depth edges.
    pub mixed_pixels: coverage::MixedPixels,
    /// The beam fitted to the mixed pixels (None: pulse ranging, too few edges, or a
    /// fingerprint, which does not fit one).
    #[serde(default)]
    pub beam: Option<beam::BeamFit>,
}

/// `calibration.json`: every scan's estimates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Always "bim2scan calibrate".
    pub tool: String,
    /// bim2scan version.
    pub version: String,
    /// The base scanner.
    pub base: String,
    /// One entry per scan.
    pub scans: Vec<ScanCalibration>,
}

/// Calibrates from the scans of `req`.
pub fn calibrate(req: &CalibrationRequest) -> Result<Calibration> {
    if req.scans.is_empty() {
        return Err(CalibError::Input(
            "no scan given: give at least one real scan".into(),
        ));
    }
    let base = req
        .base
        .clone()
        .unwrap_or_else(|| scanner_file::DEFAULT_BASE.to_string());
    let base = scanner_file::Base::load(&base)?;
    let mut scans = Vec::new();
    for path in &req.scans {
        let file = path.display().to_string();
        for s in read_scans(path, req.position)? {
            scans.push(calibrate_scan_with_beam(&s, &file, &base)?);
        }
    }
    Ok(Calibration {
        tool: "bim2scan calibrate".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        base: base.name,
        scans,
    })
}

/// The estimates of one scan (without a beam fit).
pub fn calibrate_scan(s: &io::read::ScannerScan, file: &str) -> Result<ScanCalibration> {
    Ok(measure(s, file)?.cal)
}

/// The estimates of one scan with its beam fitted on the scanner `base` (its footprint's
/// shape; the scan's own steps and noise).
pub fn calibrate_scan_with_beam(
    s: &io::read::ScannerScan,
    file: &str,
    base: &scanner_file::Base,
) -> Result<ScanCalibration> {
    let mut m = measure(s, file)?;
    let spec = scanner_file::measured_spec(base, &m.cal, "beam fit");
    let steps = beam::CrossingSteps {
        along_line_rad: m.cal.steps.vertical_step_deg.value.to_radians(),
        across_lines_rad: m.cal.steps.horizontal_step_deg.value.to_radians(),
    };
    m.cal.beam = beam::fit(&spec, &m.edges, steps, &m.patches);
    Ok(m.cal)
}

/// A scan's estimates with the grid and the flat patches they came from.
struct Measured {
    cal: ScanCalibration,
    edges: Vec<coverage::Edge>,
    patches: Vec<patches::Patch>,
}

/// The estimates of one scan.
fn measure(s: &io::read::ScannerScan, file: &str) -> Result<Measured> {
    let rebuilt;
    let s = if s.has_grid {
        s
    } else {
        rebuilt = rebuild::rebuild(s, file)?;
        &rebuilt
    };
    let g = grid::Grid::of(s, file)?;
    let steps = steps::estimate(&g).ok_or_else(|| {
        CalibError::Input(format!(
            "{file}: scan '{}' has no two neighbouring cells with points: no grid to measure",
            g.name
        ))
    })?;
    let found = patches::find(&g);
    let (mixed_pixels, edges) = coverage::depth_edges(&g);
    let cal = ScanCalibration {
        file: file.to_string(),
        scan: g.name.clone(),
        points: g.samples.len(),
        multiple_returns: g.multiple,
        max_returns_per_pulse: g.max_per_cell,
        noise: patches::noise(&found),
        intensity: patches::intensity(&g, &found),
        dropouts: coverage::dropouts(&g, &found),
        mixed_pixels,
        beam: None,
        steps,
    };
    Ok(Measured {
        cal,
        edges,
        patches: found,
    })
}

/// The first scan of a file calibrated, its beam fitted on the default base scanner (for a
/// fingerprint, where both clouds' footprints are then scales of the same beam: `position`
/// for files without a pose).
pub fn calibrate_first(path: &Path, position: Option<[f64; 3]>) -> Result<ScanCalibration> {
    let file = path.display().to_string();
    let scans = read_scans(path, position)?;
    let first = scans
        .first()
        .ok_or_else(|| CalibError::Input(format!("{file}: no scan in the file")))?;
    calibrate_scan_with_beam(
        first,
        &file,
        &scanner_file::Base::load(scanner_file::DEFAULT_BASE)?,
    )
}

/// The scans of a file in their scanners' frames: E57 and PTX by their poses, other formats
/// by `position` (one scan per point source id).
pub fn read_scans(path: &Path, position: Option<[f64; 3]>) -> Result<Vec<io::read::ScannerScan>> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if ext == "e57" {
        return Ok(io::e57::reader::read_scans(path)?);
    }
    if ext == "ptx" {
        return Ok(io::ptx::read_scans(path)?);
    }
    let cols = io::read_points(path)?;
    let Some(origin) = position else {
        return Err(CalibError::Input(format!(
            "{}: a {ext} file records no scan position: give the position the scan was made from",
            path.display()
        )));
    };
    let origin = geom::DVec3::from_array(origin);
    let mut by_scan: std::collections::BTreeMap<u16, io::read::ScannerScan> = Default::default();
    let has_grid = cols.line.iter().chain(&cols.sample).any(|&x| x != 0);
    for k in 0..cols.len() {
        let s = by_scan
            .entry(cols.scan_id[k])
            .or_insert_with(|| io::read::ScannerScan {
                name: format!("scan {}", cols.scan_id[k]),
                origin,
                rotation: geom::DQuat::IDENTITY,
                has_grid,
                has_intensity: true,
                ..Default::default()
            });
        let w = geom::DVec3::new(cols.xyz[3 * k], cols.xyz[3 * k + 1], cols.xyz[3 * k + 2]);
        s.local.push((w - origin).to_array());
        s.intensity.push(cols.intensity[k] as f32 / 65535.0);
        s.row.push(cols.sample[k] as i64);
        s.column.push(cols.line[k] as i64);
        s.return_number.push(cols.return_number[k]);
    }
    Ok(by_scan.into_values().collect())
}
