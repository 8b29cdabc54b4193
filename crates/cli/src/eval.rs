//! `bim2scan eval`.

use anyhow::Result;
pub use eval::{evaluate, EvalRequest};

/// Runs `eval`.
pub fn run(a: crate::args::eval::EvalArgs) -> Result<()> {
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
