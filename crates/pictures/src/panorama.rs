//! Per-scan panoramas: the scan grid as a picture (one pixel per pulse, azimuth across,
//! elevation down: [`scanner::ScanGrid::panorama_pixel`]), coloured by the first return's L1
//! and L2 class (taxonomy colours), intensity (grey) and range (colour ramp); pulses without a
//! return stay [`NO_RETURN`] black, a colour no return is drawn in.

use crate::{ramp, ClassColours, Picture, Rgb, NO_RETURN};
use io::{IoError, PointSink, ScanPoint, SinkSummary};
use std::path::{Path, PathBuf};

/// The pictures of a panorama, by file suffix.
pub const KINDS: [&str; 4] = ["l1", "l2", "intensity", "range"];

/// `scan_000.las` → `scan_000.panorama_KIND.png` beside it.
pub fn picture_path(scan_file: &Path, kind: &str) -> PathBuf {
    let stem = scan_file
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    scan_file.with_file_name(format!("{stem}.panorama_{kind}.png"))
}

/// The first return of every pulse of a scan, on its grid.
pub struct Panorama {
    grid: scanner::ScanGrid,
    width: u32,
    height: u32,
    classes: Vec<[u16; 2]>,
    intensity: Vec<u16>,
    /// Range of the first return; NaN: no return.
    range: Vec<f32>,
}

impl Panorama {
    /// An empty panorama of `grid`.
    pub fn new(grid: &scanner::ScanGrid) -> Panorama {
        let (width, height) = (grid.panorama_columns(), grid.panorama_rows());
        let n = width as usize * height as usize;
        Panorama {
            grid: grid.clone(),
            width,
            height,
            classes: vec![[0, 0]; n],
            intensity: vec![0; n],
            range: vec![f32::NAN; n],
        }
    }

    /// Adds a point (only first returns are drawn).
    pub fn add(&mut self, p: &ScanPoint) {
        if p.return_number > 1 {
            return;
        }
        if let Some((c, r)) = self.grid.panorama_pixel(p.line, p.sample) {
            let i = r as usize * self.width as usize + c as usize;
            self.classes[i] = [p.classes[0], p.classes[1]];
            self.intensity[i] = p.intensity;
            self.range[i] = p.range;
        }
    }

    /// Pixels with a return.
    pub fn returns(&self) -> usize {
        self.range.iter().filter(|r| !r.is_nan()).count()
    }

    /// The picture of one of [`KINDS`].
    pub fn picture(&self, kind: &str, colours: &ClassColours) -> Picture {
        let max_i = self.intensity.iter().copied().max().unwrap_or(0).max(1) as f64;
        let max_r = self.range.iter().copied().fold(0.0f32, f32::max).max(1e-3) as f64;
        let colour = |i: usize| -> Rgb {
            match kind {
                "l1" => colours.get(1, self.classes[i][0]),
                "l2" => colours.get(2, self.classes[i][1]),
                "intensity" => {
                    let g = (16.0 + 239.0 * self.intensity[i] as f64 / max_i).round() as u8;
                    [g, g, g]
                }
                _ => ramp(self.range[i] as f64 / max_r),
            }
        };
        Picture {
            width: self.width,
            height: self.height,
            pixels: (0..self.range.len())
                .map(|i| match self.range[i].is_nan() {
                    true => NO_RETURN,
                    false => colour(i),
                })
                .collect(),
        }
    }
}

/// A [`PointSink`] drawing a scan's panorama, which writes its pictures beside the scan file
/// when finished.
pub struct PanoramaSink {
    panorama: Panorama,
    colours: ClassColours,
    scan_file: PathBuf,
}

impl PanoramaSink {
    /// The panorama of the scan written to `scan_file` on `grid`.
    pub fn new(grid: &scanner::ScanGrid, colours: ClassColours, scan_file: &Path) -> Self {
        PanoramaSink {
            panorama: Panorama::new(grid),
            colours,
            scan_file: scan_file.to_owned(),
        }
    }
}

impl PointSink for PanoramaSink {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        for p in points {
            self.panorama.add(p);
        }
        Ok(())
    }
    fn finish(self: Box<Self>) -> Result<SinkSummary, IoError> {
        let mut parts = vec![];
        for kind in KINDS {
            let path = picture_path(&self.scan_file, kind);
            self.panorama
                .picture(kind, &self.colours)
                .write_png(&path)?;
            parts.push(SinkSummary {
                path,
                points: 0,
                parts: vec![],
                class: None,
            });
        }
        Ok(SinkSummary {
            path: PathBuf::new(),
            points: self.panorama.returns() as u64,
            parts,
            class: None,
        })
    }
}
