//! `bim2scan demo`: the whole job on a built-in scene, no files needed.

use crate::scan::{print_summary, Terminal};
use anyhow::Result;
use std::path::PathBuf;
use std::time::Instant;
use survey::{Plan, StationPlan};

/// Arguments of `demo`.
#[derive(clap::Args)]
pub struct DemoArgs {
    /// Output directory.
    #[arg(long, short = 'o', default_value = "demo_out")]
    out: PathBuf,
    /// Resolution setting of the FARO preset.
    #[arg(long, default_value = "1/16")]
    resolution: String,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// Runs `demo`.
pub fn run(a: DemoArgs) -> Result<()> {
    let t0 = Instant::now();
    std::fs::create_dir_all(&a.out)?;
    // 1. Generate a medium plant (IFC4) and read it back through the IFC importer.
    let mut params = crate::generate::params("medium", a.seed, None)?;
    params.positions = 6;
    let plant = plantgen::generate(&params);
    let ifc_path = a.out.join("plant.ifc");
    io::write_atomic(&ifc_path, plant.ifc.as_bytes())?;
    io::write_atomic(
        &a.out.join("plant.survey.toml"),
        plantgen::survey_toml(&plant, "plant.ifc", &a.resolution, a.seed).as_bytes(),
    )?;
    let model = import::load(&ifc_path, &import::ImportOptions::default())?;
    println!(
        "bim2scan demo: generated plant {} ({} elements, {} triangles), FARO Focus S 150 at {}, {} positions",
        ifc_path.display(),
        model.elements.len(),
        model.triangle_count(),
        a.resolution,
        plant.positions.len()
    );
    let spec = scanner::preset("faro-focus-s150")?;
    let stations = plant
        .positions
        .iter()
        .enumerate()
        .map(|(i, p)| StationPlan {
            station: sim::Station {
                index: i as u32,
                name: p.name.clone(),
                position: p.xyz,
                heading_deg: 0.0,
            },
            leg: None,
            ground_snap: None,
        })
        .collect();
    let scans = a.out.join("scans");
    let mut plan = Plan::new(
        spec,
        scanner::Timing::Resolution(a.resolution.clone()),
        stations,
        scans.clone(),
    );
    (plan.seed, plan.subrays, plan.max_returns, plan.pictures) = (a.seed, 1, 1, true);
    let s = survey::run_on_model(&plan, &model, &mut Terminal::new())?;
    print_summary(&s);
    // 2. Evaluate the clouds against the model.
    let clouds: Vec<PathBuf> = s.scans.iter().map(|x| x.file.clone()).collect();
    let report = crate::eval::evaluate(&crate::eval::EvalRequest {
        clouds: clouds.clone(),
        model: Some(model),
        reference: None,
        radius: 0.05,
        coverage_distance: None,
        out: a.out.join("report"),
        labels: Some(scans.join("labels.json")),
        run: survey::manifest::Manifest::run_beside(&scans.join("labels.json")),
        view: None,
    })?;
    println!("evaluation: {}", report.display());
    // 3. The labelled clouds and the model in the browser.
    let view =
        view::run(&view::ViewRequest::new(clouds, a.out.join("viewer.html")).model(&ifc_path))?;
    println!("viewer: {}", view.describe());
    println!(
        "done in {:.1} s. Scans: {}, labels: {}/labels.json, report: {}",
        t0.elapsed().as_secs_f64(),
        scans.display(),
        scans.display(),
        report.display()
    );
    Ok(())
}
