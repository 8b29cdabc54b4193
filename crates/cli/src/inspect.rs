//! `bim2scan inspect`: per-class table of a model, optional per-element JSON.

use anyhow::Result;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `inspect`.
#[derive(clap::Args)]
pub struct InspectArgs {
    /// Model file.
    model: PathBuf,
    /// Write per-element JSON (`{"elements": [...]}`, world metres).
    #[arg(long)]
    elements: Option<PathBuf>,
    /// Up axis: z or y.
    #[arg(long, default_value = "z")]
    up: String,
    /// Unit scale to metres.
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Tessellation density of curved surfaces: lowest, low, medium, high, highest.
    #[arg(long, default_value = "high")]
    curve_quality: String,
    /// Largest chord error (m) on circular extrusions (pipes, vessels), which bim2scan
    /// tessellates itself; default: the curve quality's density, refined to 5 mm.
    #[arg(long, value_name = "M")]
    chord_tolerance: Option<f64>,
}

/// Per-element JSON in the schema of `shared/data/reference/*.json`, plus semantics.
pub fn element_json(e: &import::Element) -> serde_json::Value {
    let b = e.mesh.bounds();
    let mut v = json!({
        "guid": e.attributes.get("guid").cloned().unwrap_or_else(|| e.source_id.clone()),
        "ifc_class": e.attributes.get("ifc_class").cloned().unwrap_or_default(),
        "name": e.name,
        "triangles": e.mesh.triangle_count(),
        "area_m2": e.mesh.area(),
        "bbox_min": b.min.to_array(),
        "bbox_max": b.max.to_array(),
        "materials": e.materials,
        "label_source": e.label_source,
        "source": e.source,
    });
    let obj = v.as_object_mut().expect("object");
    for (k, val) in &e.attributes {
        if k == "guid" || k == "ifc_class" {
            continue;
        }
        if k == "systems" {
            obj.insert(k.clone(), json!(val.split(';').collect::<Vec<_>>()));
        } else {
            obj.insert(k.clone(), json!(val));
        }
    }
    v
}

/// Runs `inspect`.
pub fn run(a: InspectArgs) -> Result<()> {
    let t0 = Instant::now();
    let opts = import::ImportOptions {
        up: a.up.parse()?,
        scale: a.scale,
        curve_quality: a.curve_quality.parse()?,
        chord_tolerance: import::check_chord_tolerance(a.chord_tolerance)?,
    };
    let model = import::load_allow_empty(&a.model, &opts)?;
    let secs = t0.elapsed().as_secs_f64();
    let mut table: BTreeMap<String, (usize, usize, f64, usize)> = BTreeMap::new();
    for e in &model.elements {
        let c = e
            .attributes
            .get("ifc_class")
            .cloned()
            .unwrap_or_else(|| e.label_source.clone());
        let r = table.entry(c).or_default();
        r.0 += 1;
        r.1 += e.mesh.triangle_count();
        r.2 += e.mesh.area();
    }
    for f in &model.failures {
        table.entry(f.ifc_class.clone()).or_default().3 += 1;
    }
    println!(
        "{}: {} elements, {} triangles, loaded in {:.2} s",
        a.model.display(),
        model.elements.len(),
        model.triangle_count(),
        secs
    );
    println!(
        "{:<36} {:>8} {:>10} {:>12} {:>8}",
        "class", "count", "triangles", "area m2", "skipped"
    );
    for (c, (n, t, ar, f)) in &table {
        println!("{:<36} {:>8} {:>10} {:>12.2} {:>8}", c, n, t, ar, f);
    }
    let mut reasons: BTreeMap<&str, usize> = BTreeMap::new();
    for f in &model.failures {
        *reasons.entry(f.reason.as_str()).or_default() += 1;
    }
    if !reasons.is_empty() {
        println!("skipped elements by reason:");
        for (r, n) in reasons {
            println!("  {n:>6}  {r}");
        }
    }
    for w in model.warnings.iter().take(30) {
        eprintln!("warning: {w}");
    }
    if let Some(p) = a.elements {
        let els: Vec<_> = model.elements.iter().map(element_json).collect();
        let fails: Vec<_> = model
            .failures
            .iter()
            .map(|f| json!({"guid": f.guid, "ifc_class": f.ifc_class, "reason": f.reason}))
            .collect();
        io::write_json(
            &p,
            &json!({"source": a.model.display().to_string(), "seconds": secs, "elements": els, "failed": fails}),
        )?;
        println!("elements written to {}", p.display());
    }
    Ok(())
}
