//! `bim2scan materials`: the surface material table (reflectance, specular lobe, transmission)
//! and which material each element of a model gets.

use anyhow::Result;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Arguments of `materials`.
#[derive(clap::Args, Debug)]
pub struct MaterialsArgs {
    /// Model file: print how many elements get each material.
    pub model: Option<PathBuf>,
    /// Material table (TOML) replacing the built-in one.
    #[arg(long)]
    pub materials: Option<PathBuf>,
    /// Taxonomy file (class names take part in the matching).
    #[arg(long)]
    pub taxonomy: Option<PathBuf>,
    /// Print the built-in table (a starting point for your own).
    #[arg(long)]
    pub print_default: bool,
}

/// Runs `materials`.
pub fn run(a: MaterialsArgs) -> Result<()> {
    if a.print_default {
        print!("{}", sim::materials::DEFAULT_TOML);
        return Ok(());
    }
    let table = sim::MaterialTable::load_or_builtin(a.materials.as_deref())?;
    let Some(model_path) = &a.model else {
        println!(
            "{:<24} {:>11} {:>8} {:>9} {:>12}",
            "material", "reflectance", "specular", "shininess", "transmission"
        );
        for m in &table.materials {
            println!(
                "{:<24} {:>11.3} {:>8.2} {:>9.0} {:>12.2}",
                m.name, m.reflectance, m.specular, m.shininess, m.transmission
            );
        }
        return Ok(());
    };
    let model = import::load(model_path, &import::ImportOptions::default())?;
    let tax = taxonomy::Taxonomy::load_or_builtin(a.taxonomy.as_deref())?;
    let labelling = tax.classify(&model);
    let idx = table.assign_all(&labelling.material_descriptions(&model, &tax));
    let mut count: BTreeMap<&str, (usize, f64)> = BTreeMap::new();
    for (e, i) in model.elements.iter().zip(&idx) {
        let c = count
            .entry(table.materials[*i as usize].name.as_str())
            .or_default();
        c.0 += 1;
        c.1 += e.mesh.area();
    }
    println!("{:<24} {:>9} {:>12}", "material", "elements", "area m²");
    for (n, (c, a)) in count {
        println!("{n:<24} {c:>9} {a:>12.1}");
    }
    let curved = model.elements.iter().filter(|e| e.curved).count();
    println!(
        "{curved} of {} elements have curved (round) surfaces",
        model.elements.len()
    );
    Ok(())
}
