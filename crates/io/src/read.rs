//! Reading point clouds into memory for evaluation and viewing: [`read_cloud`] picks the
//! format's reader by extension (`las::reader`, `ply::reader`, `xyz::reader`, `e57::reader`),
//! the counterparts of the writers. Files of other tools are read too (x, y, z at least).

use geom::DVec3;
use std::path::Path;

/// A cloud in memory: f32 coordinates relative to `origin`, plus labels.
#[derive(Clone, Debug, Default)]
pub struct Cloud {
    /// Path read.
    pub path: String,
    /// Local origin (world).
    pub origin: DVec3,
    /// Coordinates relative to `origin`.
    pub xyz: Vec<[f32; 3]>,
    /// Classes (L1, L2, L3); zeros when the file has none.
    pub classes: Vec<[u16; 3]>,
    /// Instance ids; zeros when the file has none.
    pub instance: Vec<u32>,
    /// True when the file carried bim2scan's class_l1..3 extra bytes (else `classes[1]` = LAS classification).
    pub has_taxonomy: bool,
}

impl Cloud {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.xyz.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.xyz.is_empty()
    }
    /// World position of point `i`.
    pub fn world(&self, i: usize) -> DVec3 {
        let p = self.xyz[i];
        self.origin + DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
    }
}

/// Errors reading clouds.
#[derive(Debug, thiserror::Error)]
pub enum CloudError {
    /// Unreadable or malformed.
    #[error("{path}: {message}")]
    Bad {
        /// File.
        path: String,
        /// What is wrong.
        message: String,
    },
}

pub(crate) fn bad(path: &Path, m: impl std::fmt::Display) -> CloudError {
    CloudError::Bad {
        path: path.display().to_string(),
        message: m.to_string(),
    }
}

/// One scan as its scanner saw it ([`crate::e57::reader::read_scans`]): the pose (world from
/// scanner: `world = rotation · local + origin`) and per point its position in the scanner's
/// frame, the intensity as stored and its grid cell (row: along a mirror line, column: the
/// line) where the file records one.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScannerScan {
    /// The scan's name in its file.
    pub name: String,
    /// Optical centre (world).
    pub origin: DVec3,
    /// Orientation (world from scanner).
    pub rotation: geom::DQuat,
    /// Positions in the scanner's frame (m).
    pub local: Vec<[f64; 3]>,
    /// Intensity as stored (E57: 0–1 of the file's intensity limits).
    pub intensity: Vec<f32>,
    /// Row index (0 without a grid).
    pub row: Vec<i64>,
    /// Column index (0 without a grid).
    pub column: Vec<i64>,
    /// Return number of each point (1 = first; empty when the file records none).
    pub return_number: Vec<u8>,
    /// Whether the file records the grid.
    pub has_grid: bool,
    /// Whether the file records intensity.
    pub has_intensity: bool,
}

/// Every field of a point cloud, column by column ([`read_points`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointColumns {
    /// World coordinates, x y z per point.
    pub xyz: Vec<f64>,
    /// Intensity.
    pub intensity: Vec<u16>,
    /// GPS time (s).
    pub gps_time: Vec<f64>,
    /// LAS classification.
    pub classification: Vec<u8>,
    /// Class ids at levels 1, 2, 3 (bim2scan's extra bytes; 0 without them).
    pub class_l1: Vec<u16>,
    /// Level 2.
    pub class_l2: Vec<u16>,
    /// Level 3.
    pub class_l3: Vec<u16>,
    /// Instance id (0 = none).
    pub instance: Vec<u32>,
    /// Measured range (m; 0 without the field).
    pub range: Vec<f32>,
    /// Incidence angle (degrees; 0 without the field).
    pub incidence: Vec<f32>,
    /// Mirror line of the pulse.
    pub line: Vec<u32>,
    /// Sample within the line.
    pub sample: Vec<u32>,
    /// Return number (1-based).
    pub return_number: Vec<u8>,
    /// Point source id (bim2scan: the scan index).
    pub scan_id: Vec<u16>,
}

impl PointColumns {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.intensity.len()
    }
    /// True without points.
    pub fn is_empty(&self) -> bool {
        self.intensity.is_empty()
    }
}

/// Reads every field of a LAS/LAZ, PLY or E57 cloud (ours: every attribute bim2scan writes) into
/// columns; fields a file lacks are 0.
pub fn read_points(path: &Path) -> Result<PointColumns, CloudError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "las" | "laz" => crate::las::reader::read_points(path),
        "ply" => crate::ply::reader::read_points(path),
        "e57" => crate::e57::reader::read_points(path),
        _ => Err(bad(
            path,
            "every field is read from LAS, LAZ, PLY and E57 (XYZ text: use read_cloud for coordinates and labels)",
        )),
    }
}

/// Reads a cloud by extension: .las/.laz, .ply (binary little endian, ours or any with x y z), .xyz/.txt.
pub fn read_cloud(path: &Path) -> Result<Cloud, CloudError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match crate::Format::from_extension(&ext) {
        Some(f) => (f.entry().read)(path),
        None => {
            let known: Vec<&str> = crate::FORMATS.iter().map(|f| f.extension).collect();
            Err(bad(
                path,
                format!("unsupported cloud format '{ext}' ({})", known.join(", ")),
            ))
        }
    }
}
