//! `bim2scan eval`.

use anyhow::Result;
pub use eval::{evaluate, EvalRequest};
use std::path::PathBuf;

/// Arguments of `eval`.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// Point clouds (LAS/LAZ, PLY, XYZ, E57).
    #[arg(required = true)]
    clouds: Vec<PathBuf>,
    /// The model the clouds were scanned from (distance to model, coverage, pipe sections).
    #[arg(long)]
    model: Option<PathBuf>,
    /// A real scan of the same plant to compare with.
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Density radius (m).
    #[arg(long, default_value_t = eval::DEFAULT_DENSITY_RADIUS_M)]
    radius: f64,
    /// Coverage distance (m) [default: 1.5 × the point spacing of the densest cloud's median
    /// density, 5 mm – 20 cm].
    #[arg(long)]
    coverage_distance: Option<f64>,
    /// labels.json of the scans (class names and colours); default: beside the first cloud.
    #[arg(long)]
    labels: Option<PathBuf>,
    /// Viewpoint of the perspective render: EX,EY,EZ,TX,TY,TZ (eye and target, metres)
    /// [default: a three-quarter view of the model's box].
    #[arg(long)]
    view: Option<eval::figures::View>,
    /// Output directory.
    #[arg(long, short = 'o')]
    out: PathBuf,
}

/// Runs `eval`.
pub fn run(a: EvalArgs) -> Result<()> {
    let distance_ok = a.coverage_distance.is_none_or(|d| d > 0.0 && d.is_finite());
    if !(a.radius > 0.0 && a.radius.is_finite() && distance_ok) {
        anyhow::bail!("--radius and --coverage-distance must be positive");
    }
    for c in &a.clouds {
        if !c.exists() {
            anyhow::bail!("cloud file {} not found", c.display());
        }
    }
    let model = match &a.model {
        Some(m) => Some(import::load(m, &import::ImportOptions::default())?),
        None => None,
    };
    let labels = a.labels.clone().or_else(|| {
        a.clouds[0]
            .parent()
            .map(|d| d.join("labels.json"))
            .filter(|p| p.exists())
    });
    let t0 = std::time::Instant::now();
    let report = evaluate(&EvalRequest {
        clouds: a.clouds.clone(),
        model,
        reference: a.reference.clone(),
        radius: a.radius,
        coverage_distance: a.coverage_distance,
        out: a.out.clone(),
        labels,
        run: survey::manifest::Manifest::run_beside(&a.clouds[0]),
        view: a.view,
    })?;
    let m = eval::metrics::Metrics::read(&a.out.join("metrics.json"))?;
    for c in &m.clouds {
        println!(
            "{}: {} points, density median {:.0} pts/m² (r = {} m), distance to model median {}",
            c.path,
            c.points,
            c.density.median,
            a.radius,
            c.distance_to_model
                .as_ref()
                .map(|d| format!("{:.2e} m", d.median))
                .unwrap_or_else(|| "-".into())
        );
    }
    if let Some(c) = &m.coverage {
        println!(
            "coverage: {:.1} % of the model surface within {} m",
            100.0 * c.share,
            c.distance
        );
    }
    println!(
        "report: {} (metrics.json, report.md beside it), {:.1} s",
        report.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
