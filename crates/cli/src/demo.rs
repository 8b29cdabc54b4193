//! `bim2scan demo`: the whole job on a built-in scene, no files needed.

use crate::scan::{execute, print_summary};
use crate::survey::Plan;
use anyhow::Result;
use geom::{DVec3, Mesh};
use std::path::PathBuf;
use std::time::Instant;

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

fn element(name: String, class: &str, mesh: Mesh) -> import::Element {
    import::Element {
        source_id: name.clone(),
        name,
        label_source: class.to_string(),
        source: "<built-in demo plant>".into(),
        materials: vec![],
        attributes: Default::default(),
        mesh,
    }
}

/// An I-section member between two points on an axis-parallel line.
fn i_section(a: DVec3, b: DVec3, h: f64, w: f64, tf: f64, tw: f64) -> Mesh {
    let mut m = Mesh::default();
    let d = b - a;
    let axis = if d.x.abs() > d.y.abs() && d.x.abs() > d.z.abs() { 0 } else if d.y.abs() > d.z.abs() { 1 } else { 2 };
    let (lo, hi) = (a.min(b), a.max(b));
    // Local frame: "up" of the section is Z for horizontal members, Y for columns.
    let ext = |du: f64, dv: f64, su: f64, sv: f64| -> (DVec3, DVec3) {
        let mut mn = lo;
        let mut mx = hi;
        let (u, v) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        mn[u] = lo[u] + du - su / 2.0;
        mx[u] = lo[u] + du + su / 2.0;
        mn[v] = lo[v] + dv - sv / 2.0;
        mx[v] = lo[v] + dv + sv / 2.0;
        (mn, mx)
    };
    for (du, dv, su, sv) in [(0.0, (h - tf) / 2.0, w, tf), (0.0, -(h - tf) / 2.0, w, tf), (0.0, 0.0, tw, h - 2.0 * tf)] {
        let (mn, mx) = ext(du, dv, su, sv);
        m.push_box(mn, mx);
    }
    m
}

/// The built-in demo scene: a small process hall with a steel frame, a pipe rack, tanks,
/// pumps, a duct and a cable tray.
pub fn demo_model() -> import::Model {
    let mut els = Vec::new();
    let (lx, ly) = (30.0, 20.0);
    let mut floor = Mesh::default();
    floor.push_box(DVec3::new(-2.0, -2.0, -0.3), DVec3::new(lx + 2.0, ly + 2.0, 0.0));
    els.push(element("Floor slab".into(), "floor", floor));
    let mut k = 0;
    for ix in 0..=5 {
        for iy in [0.0, 10.0, 20.0] {
            let x = ix as f64 * 6.0;
            k += 1;
            els.push(element(format!("Column C{k}"), "column", i_section(DVec3::new(x, iy, 0.0), DVec3::new(x, iy, 8.0), 0.3, 0.3, 0.02, 0.012)));
        }
    }
    for iy in [0.0, 10.0, 20.0] {
        for z in [4.0, 8.0] {
            for ix in 0..5 {
                let x = ix as f64 * 6.0;
                els.push(element(format!("Beam y{iy} z{z} x{x}"), "beam", i_section(DVec3::new(x + 0.15, iy, z), DVec3::new(x + 5.85, iy, z), 0.4, 0.18, 0.016, 0.01)));
            }
        }
    }
    for ix in 0..=5 {
        let x = ix as f64 * 6.0;
        els.push(element(format!("Rack beam x{x}"), "beam", i_section(DVec3::new(x, 0.15, 4.0), DVec3::new(x, 9.85, 4.0), 0.3, 0.15, 0.012, 0.008)));
    }
    // Pipes on the rack (z ≈ 4.2 … 4.6).
    let radii = [0.1683 / 2.0, 0.1143 / 2.0, 0.2191 / 2.0, 0.0603 / 2.0, 0.273 / 2.0, 0.0889 / 2.0];
    let mut y = 1.0;
    for (i, r) in radii.iter().enumerate() {
        let z = 4.2 + r;
        let mut m = Mesh::default();
        m.push_cylinder(DVec3::new(-1.0, y, z), DVec3::new(lx + 1.0, y, z), *r, 24);
        els.push(element(format!("Pipe P{} DN{:.0}", i + 1, r * 2000.0), "pipe", m));
        y += 2.0 * r + 0.5;
    }
    // Tanks and pumps.
    for (i, (x, yy)) in [(6.0, 15.0), (13.0, 15.0), (20.0, 15.0)].iter().enumerate() {
        let mut m = Mesh::default();
        m.push_cylinder(DVec3::new(*x, *yy, 0.0), DVec3::new(*x, *yy, 5.0), 1.5, 48);
        els.push(element(format!("Tank T{}", i + 1), "tank", m));
        let mut p = Mesh::default();
        p.push_box(DVec3::new(x - 0.4, yy - 3.2, 0.0), DVec3::new(x + 0.4, yy - 2.2, 0.8));
        p.push_cylinder(DVec3::new(x + 0.4, yy - 2.7, 0.4), DVec3::new(x + 1.2, yy - 2.7, 0.4), 0.25, 24);
        els.push(element(format!("Pump PU{}", i + 1), "pump", p));
        // A riser from each pump up to the rack.
        let mut r = Mesh::default();
        r.push_cylinder(DVec3::new(*x, yy - 2.7, 0.8), DVec3::new(*x, yy - 2.7, 4.3), 0.06, 20);
        els.push(element(format!("Pipe riser R{}", i + 1), "pipe", r));
    }
    let mut duct = Mesh::default();
    duct.push_box(DVec3::new(0.0, 18.0, 6.5), DVec3::new(lx, 18.8, 7.1));
    els.push(element("Duct D1".into(), "duct", duct));
    let mut tray = Mesh::default();
    tray.push_box(DVec3::new(0.0, 9.0, 5.5), DVec3::new(lx, 9.6, 5.52));
    tray.push_box(DVec3::new(0.0, 9.0, 5.52), DVec3::new(lx, 9.01, 5.62));
    tray.push_box(DVec3::new(0.0, 9.59, 5.52), DVec3::new(lx, 9.6, 5.62));
    els.push(element("Cable tray CT1".into(), "cable tray", tray));
    import::Model { elements: els, ..Default::default() }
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
    io::write_atomic(&a.out.join("plant.survey.toml"), plantgen::survey_toml(&plant, "plant.ifc", &a.resolution, a.seed).as_bytes())?;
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
        .map(|(i, p)| sim::Station { index: i as u32, name: p.name.clone(), position: p.xyz, heading_deg: 0.0 })
        .collect();
    let scans = a.out.join("scans");
    let plan = Plan {
        models: vec![],
        subrays: 1,
        spec,
        timing: scanner::Timing::Resolution(a.resolution.clone()),
        pulse_rate_hz: None,
        hfov_deg: None,
        ideal: false,
        seed: a.seed,
        format: io::Format::Las,
        out: scans.clone(),
        merged: false,
        stations,
        taxonomy: taxonomy::Taxonomy::default_taxonomy(),
        label_level: 2,
        split_level: None,
    };
    let s = execute(&plan, &model)?;
    print_summary(&s);
    // 2. Evaluate the clouds against the model.
    let clouds: Vec<PathBuf> = s.scans.iter().map(|x| x.1.clone()).collect();
    let report = crate::eval::evaluate(&crate::eval::EvalRequest { clouds, model: Some(model), reference: None, radius: 0.05, coverage_distance: 0.01, out: a.out.join("report"), labels: Some(scans.join("labels.json")) })?;
    println!("evaluation: {}", report.display());
    println!("done in {:.1} s. Scans: {}, labels: {}/labels.json, report: {}", t0.elapsed().as_secs_f64(), scans.display(), scans.display(), report.display());
    Ok(())
}
