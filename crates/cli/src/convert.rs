//! `bim2scan convert`: the triangulated, labelled scene as a mesh file (PLY, OBJ or GLB).

use anyhow::{bail, Result};
use std::path::PathBuf;
use survey::mesh;

/// Arguments of `convert`.
#[derive(clap::Args)]
pub struct ConvertArgs {
    /// Model file.
    model: PathBuf,
    /// Output mesh: .ply (per-face class_l1/2/3 and instance), .obj (one object per element,
    /// material = L2 class) or .glb (one node per element, extras with its classes and GlobalId).
    #[arg(long, short = 'o')]
    out: PathBuf,
    /// Taxonomy file (TOML) replacing the built-in one.
    #[arg(long)]
    taxonomy: Option<PathBuf>,
}

/// Runs `convert`.
pub fn run(a: ConvertArgs) -> Result<()> {
    let model = import::load(&a.model, &import::ImportOptions::default())?;
    let tax = taxonomy::Taxonomy::load_or_builtin(a.taxonomy.as_deref())?;
    let l = tax.classify(&model);
    let ext = a
        .out
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let bytes: Vec<u8> = match ext.as_str() {
        "ply" => mesh::ply(&model, &l),
        "obj" => mesh::obj(&model, &l, &tax).into_bytes(),
        "glb" => mesh::glb(&model, &l),
        _ => bail!("{}: output must end in .ply, .obj or .glb", a.out.display()),
    };
    io::write_atomic(&a.out, &bytes)?;
    println!(
        "{}: {} elements, {} triangles",
        a.out.display(),
        model.elements.len(),
        model.triangle_count()
    );
    Ok(())
}
