//! Labelled meshes: the triangulated scene with every face's classes and instance, for
//! viewers and other engines (PLY, OBJ, GLB), and the as-built model of a survey.

use std::fmt::Write as _;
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
    let bytes: Vec<u8> = match ext.as_str() {
        "ply" => ply(&m, &l),
        "obj" => obj(&m, &l, &tax).into_bytes(),
        "glb" => glb(&m, &l),
        _ => crate::error::bail!("{}: output must end in .ply, .obj or .glb", out.display()),
    };
    io::write_atomic(out, &bytes)?;
    Ok(Converted {
        elements: m.elements.len(),
        triangles: m.triangle_count(),
    })
}

/// Binary PLY of a labelled model (per-face class_l1/2/3 and instance).
pub fn ply(m: &import::Model, l: &taxonomy::Labelling) -> Vec<u8> {
    let nv: usize = m.elements.iter().map(|e| e.mesh.positions.len()).sum();
    let nf = m.triangle_count();
    let mut out = format!(
        "ply\nformat binary_little_endian 1.0\ncomment bim2scan convert\nelement vertex {nv}\nproperty double x\nproperty double y\nproperty double z\nelement face {nf}\nproperty list uchar uint vertex_indices\nproperty ushort class_l1\nproperty ushort class_l2\nproperty ushort class_l3\nproperty uint instance\nend_header\n"
    )
    .into_bytes();
    for e in &m.elements {
        for p in &e.mesh.positions {
            for v in p.to_array() {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    let mut base = 0u32;
    for (i, e) in m.elements.iter().enumerate() {
        let c = l.element_classes(i);
        for t in &e.mesh.indices {
            out.push(3);
            for k in t {
                out.extend_from_slice(&(k + base).to_le_bytes());
            }
            for x in c {
                out.extend_from_slice(&x.to_le_bytes());
            }
            out.extend_from_slice(&l.element_instance(i).to_le_bytes());
        }
        base += e.mesh.positions.len() as u32;
    }
    out
}

/// OBJ of a labelled model: one object per element (name and GlobalId), material = L2 class.
pub fn obj(m: &import::Model, l: &taxonomy::Labelling, tax: &taxonomy::Taxonomy) -> String {
    let mut s = String::from("# bim2scan convert: one object per element, material = L2 class\n");
    let mut base = 1usize;
    for (i, e) in m.elements.iter().enumerate() {
        let c = l.element_classes(i);
        let name = format!(
            "{} [{}]",
            e.name,
            e.attributes.get("guid").unwrap_or(&e.source_id)
        )
        .replace(['\n', '\r'], " ");
        let _ = writeln!(s, "o {name}");
        for p in &e.mesh.positions {
            let _ = writeln!(s, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z);
        }
        let _ = writeln!(
            s,
            "usemtl {}",
            tax.class_name(2, c[1]).unwrap_or("unlabelled")
        );
        for t in &e.mesh.indices {
            let _ = writeln!(
                s,
                "f {} {} {}",
                t[0] as usize + base,
                t[1] as usize + base,
                t[2] as usize + base
            );
        }
        base += e.mesh.positions.len();
    }
    s
}

/// GLB of a labelled model: one node per element, its classes, instance and GlobalId as extras.
pub fn glb(m: &import::Model, l: &taxonomy::Labelling) -> Vec<u8> {
    use serde_json::json;
    // glTF is Y-up: (x, y, z)_ours -> (x, z, -y).
    let mut bin: Vec<u8> = vec![];
    let (mut accessors, mut views, mut meshes, mut nodes) = (vec![], vec![], vec![], vec![]);
    for (i, e) in m.elements.iter().enumerate() {
        let off = bin.len();
        let (mut mn, mut mx) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for p in &e.mesh.positions {
            let q = [p.x as f32, p.z as f32, -p.y as f32];
            for k in 0..3 {
                mn[k] = mn[k].min(q[k]);
                mx[k] = mx[k].max(q[k]);
                bin.extend_from_slice(&q[k].to_le_bytes());
            }
        }
        views.push(
            json!({"buffer": 0, "byteOffset": off, "byteLength": bin.len() - off, "target": 34962}),
        );
        accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5126, "count": e.mesh.positions.len(), "type": "VEC3", "min": mn, "max": mx}));
        let ioff = bin.len();
        for t in &e.mesh.indices {
            for k in t {
                bin.extend_from_slice(&k.to_le_bytes());
            }
        }
        views.push(json!({"buffer": 0, "byteOffset": ioff, "byteLength": bin.len() - ioff, "target": 34963}));
        accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5125, "count": e.mesh.indices.len() * 3, "type": "SCALAR"}));
        meshes.push(json!({"name": e.name, "primitives": [{"attributes": {"POSITION": accessors.len() - 2}, "indices": accessors.len() - 1}]}));
        let c = l.element_classes(i);
        nodes.push(json!({"name": e.name, "mesh": i, "extras": {"guid": e.attributes.get("guid"), "ifc_class": e.attributes.get("ifc_class"), "instance": l.element_instance(i), "class_l1": c[0], "class_l2": c[1], "class_l3": c[2]}}));
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": "bim2scan convert"},
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes, "meshes": meshes, "accessors": accessors, "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    let json = serde_json::to_vec(&doc).expect("a JSON value serialises");
    gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            // to_vec writes the real length.
            length: 0,
        },
        json: std::borrow::Cow::Owned(json),
        bin: Some(std::borrow::Cow::Owned(bin)),
    }
    .to_vec()
    .expect("an in-memory GLB is always written")
}
