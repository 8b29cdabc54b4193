//! `calibrate`'s flags, into a [`calib::CalibrationRequest`].

use anyhow::{Context, Result};
use std::path::PathBuf;

/// Arguments of `calibrate`.
#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// Real scans: E57 (its row/column grid and poses; several Data3D per file), PTX (its grid
    /// and registration; several scans per file), or LAS/LAZ/PLY with --position (the grid
    /// from bim2scan's line/sample, else rebuilt from the angles).
    #[arg(required = true)]
    pub scans: Vec<PathBuf>,
    /// The scanner file to write (TOML, for `scan --scanner`).
    #[arg(long, short = 'o')]
    pub out: PathBuf,
    /// Preset or scanner file for what a scan cannot tell (wavelength, beam …).
    #[arg(long)]
    pub base: Option<String>,
    /// Also write the report here (calibration.json, calibration.md, plots).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Scan position X,Y,Z (world) for files that record no pose.
    #[arg(long, allow_hyphen_values = true)]
    pub position: Option<String>,
}

impl CalibrateArgs {
    /// The request these flags say.
    pub fn request(&self) -> Result<calib::CalibrationRequest> {
        let position = match &self.position {
            Some(p) => Some(
                survey::parse_position(p)
                    .context("--position")?
                    .0
                    .to_array(),
            ),
            None => None,
        };
        Ok(calib::CalibrationRequest {
            scans: self.scans.clone(),
            position,
            base: self.base.clone(),
        })
    }
}
