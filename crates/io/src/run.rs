//! The run record: what produced a set of clouds (scanner, timing, seed, positions, inputs).
//! The survey writes it into its manifest and every report reads it back, so it lives here,
//! upstream of both.

use serde::{Deserialize, Serialize};

/// The survey a report is about: what produced the clouds.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Run {
    /// bim2scan version that scanned.
    pub version: String,
    /// Scanner name.
    pub scanner: String,
    /// Resolution or rates, as the user set them.
    pub timing: String,
    /// Pulses per scan.
    pub pulses_per_scan: u64,
    /// Realism mode.
    pub realism: String,
    /// Ideal (noise-free) scans.
    pub ideal: bool,
    /// Survey seed.
    pub seed: u64,
    /// Scanner positions.
    pub positions: Vec<RunPosition>,
    /// Input files with their checksums.
    pub inputs: Vec<RunInput>,
}

/// One scanner position of a [`Run`].
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct RunPosition {
    /// Position name.
    pub name: String,
    /// Optical centre (world metres).
    pub position: [f64; 3],
}

/// One input file of a [`Run`].
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct RunInput {
    /// Path as given.
    pub path: String,
    /// Size (bytes).
    pub bytes: u64,
    /// SHA-256 (hex).
    pub sha256: String,
}
