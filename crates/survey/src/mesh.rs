//! Labelled meshes: a model classified by the taxonomy, written by the mesh writers of
//! [`import::formats::labelled`] (PLY, OBJ, GLB) for `bim2scan convert` and as the as-built
//! model of a survey.

use import::formats::labelled::{self, ElementTag};
use std::path::Path;

/// What [`convert`] wrote.
#[derive(Clone, Debug)]
pub struct Converted {
    /// Elements of the model.
    pub elements: usize,
    /// Triangles written.
    pub triangles: usize,
}

/// `bim2scan convert`: the model at `model`, classified with the taxonomy file (else the
/// built-in one), written to `out` as a labelled mesh chosen by its extension: .ply (per-face
/// class_l1/2/3 and instance), .obj (one object per element, material = L2 class) or .glb (one
/// node per element, extras with its classes and GlobalId).
pub fn convert(model: &Path, out: &Path, taxonomy: Option<&Path>) -> crate::Result<Converted> {
    let m = import::load(model, &import::ImportOptions::default())?;
    let tax = taxonomy::Taxonomy::load_or_builtin(taxonomy)?;
    let l = tax.classify(&m);
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let tags = tags(&m, &l, &tax);
    let bytes: Vec<u8> = match ext.as_str() {
        "ply" => labelled::ply(&m, &tags),
        "obj" => labelled::obj(&m, &tags).into_bytes(),
        "glb" => labelled::glb(&m, &tags),
        _ => crate::error::bail!("{}: output must end in .ply, .obj or .glb", out.display()),
    };
    io::write_atomic(out, &bytes)?;
    Ok(Converted {
        elements: m.elements.len(),
        triangles: m.triangle_count(),
    })
}

/// Every element's tag: its classes, instance and L2 class name.
pub fn tags(
    m: &import::Model,
    l: &taxonomy::Labelling,
    tax: &taxonomy::Taxonomy,
) -> Vec<ElementTag> {
    (0..m.elements.len())
        .map(|i| {
            let classes = l.element_classes(i);
            ElementTag {
                classes,
                instance: l.element_instance(i),
                material: tax
                    .class_name(2, classes[1])
                    .unwrap_or("unlabelled")
                    .to_string(),
            }
        })
        .collect()
}
