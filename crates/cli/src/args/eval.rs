//! `eval`'s flags (the evaluation's request is built in `crate::eval`, which loads the model).

use std::path::PathBuf;

/// Arguments of `eval`.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// Point clouds (LAS/LAZ, PLY, XYZ, E57).
    #[arg(required = true)]
    pub clouds: Vec<PathBuf>,
    /// The model the clouds were scanned from (distance to model, coverage, pipe sections).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// A real scan of the same plant to compare with.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Density radius (m).
    #[arg(long, default_value_t = eval::DEFAULT_DENSITY_RADIUS_M)]
    pub radius: f64,
    /// Coverage distance (m) [default: 1.5 × the point spacing of the densest cloud's median
    /// density, 5 mm – 20 cm].
    #[arg(long)]
    pub coverage_distance: Option<f64>,
    /// labels.json of the scans (class names and colours); default: beside the first cloud.
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Viewpoint of the perspective render: EX,EY,EZ,TX,TY,TZ (eye and target, metres)
    /// [default: a three-quarter view of the model's box].
    #[arg(long)]
    pub view: Option<eval::figures::View>,
    /// Output directory.
    #[arg(long, short = 'o')]
    pub out: PathBuf,
}
