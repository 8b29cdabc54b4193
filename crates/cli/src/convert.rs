//! `bim2scan convert`: the triangulated, labelled scene as a mesh file (PLY, OBJ or GLB).

use anyhow::Result;
use std::path::PathBuf;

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
    let c = survey::mesh::convert(&a.model, &a.out, a.taxonomy.as_deref())?;
    println!(
        "{}: {} elements, {} triangles",
        a.out.display(),
        c.elements,
        c.triangles
    );
    Ok(())
}
