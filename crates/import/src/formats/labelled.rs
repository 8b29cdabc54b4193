//! Labelled meshes out: the triangulated model with every face's classes and instance, for
//! viewers and other engines: binary PLY (per-face `class_l1/2/3` and `instance`), OBJ (one
//! object per element, material = its tag's) and GLB (one node per element, extras with its
//! classes, instance and GlobalId). The write side of the mesh formats the readers of
//! [`crate::formats`] take in; the labels come as plain per-element tags, so this module needs
//! no taxonomy.

use crate::Model;
use std::fmt::Write as _;

/// What a labelled mesh says of one element.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ElementTag {
    /// Class ids of levels 1–3.
    pub classes: [u16; 3],
    /// Instance id (0: none).
    pub instance: u32,
    /// The OBJ material name (the L2 class name).
    pub material: String,
}

/// Binary PLY of a labelled model (per-face class_l1/2/3 and instance).
pub fn ply(m: &Model, tags: &[ElementTag]) -> Vec<u8> {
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
        let c = tags[i].classes;
        for t in &e.mesh.indices {
            out.push(3);
            for k in t {
                out.extend_from_slice(&(k + base).to_le_bytes());
            }
            for x in c {
                out.extend_from_slice(&x.to_le_bytes());
            }
            out.extend_from_slice(&tags[i].instance.to_le_bytes());
        }
        base += e.mesh.positions.len() as u32;
    }
    out
}

/// OBJ of a labelled model: one object per element (name and GlobalId), material = the tag's.
pub fn obj(m: &Model, tags: &[ElementTag]) -> String {
    let mut s = String::from("# bim2scan convert: one object per element, material = L2 class\n");
    let mut base = 1usize;
    for (i, e) in m.elements.iter().enumerate() {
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
        let _ = writeln!(s, "usemtl {}", tags[i].material);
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
pub fn glb(m: &Model, tags: &[ElementTag]) -> Vec<u8> {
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
        let (c, instance) = (tags[i].classes, tags[i].instance);
        nodes.push(json!({"name": e.name, "mesh": i, "extras": {"guid": e.attributes.get("guid"), "ifc_class": e.attributes.get("ifc_class"), "instance": instance, "class_l1": c[0], "class_l2": c[1], "class_l3": c[2]}}));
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
