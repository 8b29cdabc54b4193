//! Mesh formats: STL (ascii/binary), PLY (ascii/binary; per-face/vertex labels), glTF 2.0/GLB.

use crate::{Element, ImportError, ImportOptions, Model, SceneReader, SourceFile};
use geom::{DMat4, DVec3, Mesh};
use std::collections::BTreeMap;
use std::path::Path;

fn io_err(path: &Path, e: std::io::Error) -> ImportError {
    ImportError::Io {
        path: path.to_owned(),
        source: e,
    }
}

fn syntax(path: &Path, message: String) -> ImportError {
    ImportError::Syntax {
        path: path.to_owned(),
        line: 0,
        message,
    }
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("mesh")
        .to_string()
}

fn source(path: &Path) -> SourceFile {
    SourceFile {
        path: path.display().to_string(),
        bytes: std::fs::metadata(path).map(|m| m.len()).unwrap_or(0),
    }
}

/// Reader for `.stl` (one element per file, named after the file / the ASCII solid name).
pub struct StlReader;

impl SceneReader for StlReader {
    fn extensions(&self) -> &'static [&'static str] {
        &["stl"]
    }
    fn read(&self, path: &Path, opts: &ImportOptions) -> Result<Model, ImportError> {
        let bytes = std::fs::read(path).map_err(|e| io_err(path, e))?;
        let mut cur = std::io::Cursor::new(&bytes);
        let m = stl_io::read_stl(&mut cur).map_err(|e| {
            syntax(
                path,
                format!(
                    "not a valid STL file ({e}); expected ASCII 'solid … facet …' or binary STL"
                ),
            )
        })?;
        let mut mesh = Mesh {
            positions: m
                .vertices
                .iter()
                .map(|v| opts.to_world(DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)))
                .collect(),
            ..Mesh::default()
        };
        if mesh.positions.iter().any(|p| !p.is_finite()) {
            return Err(syntax(path, "non-finite vertex coordinates".into()));
        }
        let n = mesh.positions.len();
        mesh.indices = m
            .faces
            .iter()
            .map(|f| {
                [
                    f.vertices[0] as u32,
                    f.vertices[1] as u32,
                    f.vertices[2] as u32,
                ]
            })
            .filter(|t| t.iter().all(|&i| (i as usize) < n))
            .collect();
        let removed = mesh.remove_degenerate();
        let name = if bytes.starts_with(b"solid ") {
            String::from_utf8_lossy(&bytes[6..bytes.len().min(200)])
                .lines()
                .next()
                .unwrap_or("")
                .trim()
                .to_string()
        } else {
            String::new()
        };
        let name = if name.is_empty() { stem(path) } else { name };
        let mut model = Model {
            sources: vec![source(path)],
            ..Default::default()
        };
        if removed > 0 {
            model.warnings.push(format!(
                "{}: {removed} degenerate triangles skipped",
                path.display()
            ));
        }
        model.elements.push(Element {
            label_source: name.clone(),
            source_id: name.clone(),
            name,
            source: path.display().to_string(),
            mesh,
            ..Default::default()
        });
        Ok(model)
    }
}

/// Reader for `.ply`: faces grouped into elements by a per-face label property (`label`,
/// `class`, `object_id`, `segment`, `instance`, `material_index`) or, failing that, a
/// per-vertex one; else one element.
pub struct PlyReader;

fn prop_f64(p: &ply_rs_bw::ply::Property) -> Option<f64> {
    use ply_rs_bw::ply::Property as P;
    Some(match p {
        P::Char(v) => *v as f64,
        P::UChar(v) => *v as f64,
        P::Short(v) => *v as f64,
        P::UShort(v) => *v as f64,
        P::Int(v) => *v as f64,
        P::UInt(v) => *v as f64,
        P::Float(v) => *v as f64,
        P::Double(v) => *v,
        _ => return None,
    })
}

fn prop_list(p: &ply_rs_bw::ply::Property) -> Option<Vec<i64>> {
    use ply_rs_bw::ply::Property as P;
    Some(match p {
        P::ListChar(v) => v.iter().map(|&x| x as i64).collect(),
        P::ListUChar(v) => v.iter().map(|&x| x as i64).collect(),
        P::ListShort(v) => v.iter().map(|&x| x as i64).collect(),
        P::ListUShort(v) => v.iter().map(|&x| x as i64).collect(),
        P::ListInt(v) => v.iter().map(|&x| x as i64).collect(),
        P::ListUInt(v) => v.iter().map(|&x| x as i64).collect(),
        _ => return None,
    })
}

const LABEL_KEYS: &[&str] = &[
    "label",
    "class",
    "object_id",
    "segment",
    "instance",
    "material_index",
    "scalar_label",
    "scalar_class",
];

impl SceneReader for PlyReader {
    fn extensions(&self) -> &'static [&'static str] {
        &["ply"]
    }
    fn read(&self, path: &Path, opts: &ImportOptions) -> Result<Model, ImportError> {
        let f = std::fs::File::open(path).map_err(|e| io_err(path, e))?;
        let mut r = std::io::BufReader::new(f);
        let p = ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new();
        let ply = p
            .read_ply(&mut r)
            .map_err(|e| syntax(path, format!("not a valid PLY file: {e}")))?;
        let verts = ply
            .payload
            .get("vertex")
            .ok_or_else(|| syntax(path, "no 'vertex' element".into()))?;
        let mut positions = Vec::with_capacity(verts.len());
        let mut vlabel = Vec::new();
        let vkey = verts
            .first()
            .and_then(|v| LABEL_KEYS.iter().find(|k| v.contains_key(**k)).copied());
        for (i, v) in verts.iter().enumerate() {
            let c = |k: &str| v.get(k).and_then(prop_f64);
            let (Some(x), Some(y), Some(z)) = (c("x"), c("y"), c("z")) else {
                return Err(syntax(path, format!("vertex {i} lacks numeric x/y/z")));
            };
            let w = opts.to_world(DVec3::new(x, y, z));
            if !w.is_finite() {
                return Err(syntax(
                    path,
                    format!("vertex {i} has non-finite coordinates"),
                ));
            }
            positions.push(w);
            if let Some(k) = vkey {
                vlabel.push(v.get(k).and_then(prop_f64).unwrap_or(0.0) as i64);
            }
        }
        let faces = ply.payload.get("face").map(|f| f.as_slice()).unwrap_or(&[]);
        let fkey = faces
            .first()
            .and_then(|f| LABEL_KEYS.iter().find(|k| f.contains_key(**k)).copied());
        let n = positions.len() as i64;
        let mut groups: BTreeMap<i64, Vec<[u32; 3]>> = BTreeMap::new();
        let mut bad = 0usize;
        for f in faces {
            let Some(idx) = f
                .get("vertex_indices")
                .or_else(|| f.get("vertex_index"))
                .and_then(prop_list)
            else {
                bad += 1;
                continue;
            };
            if idx.len() < 3 || idx.iter().any(|&i| i < 0 || i >= n) {
                bad += 1;
                continue;
            }
            let label = match (fkey, vkey) {
                (Some(k), _) => f.get(k).and_then(prop_f64).unwrap_or(0.0) as i64,
                (None, Some(_)) => vlabel[idx[0] as usize],
                _ => 0,
            };
            let g = groups.entry(label).or_default();
            for k in 1..idx.len() - 1 {
                g.push([idx[0] as u32, idx[k] as u32, idx[k + 1] as u32]);
            }
        }
        let mut model = Model {
            sources: vec![source(path)],
            ..Default::default()
        };
        if bad > 0 {
            model.warnings.push(format!(
                "{}: {bad} faces with invalid vertex indices skipped",
                path.display()
            ));
        }
        let name = stem(path);
        let key = fkey.or(vkey);
        let mut map = vec![u32::MAX; positions.len()];
        for (label, tris) in groups {
            // Only this group's vertices (copying every position per group made files with
            // many labels quadratic).
            let mut local = Vec::new();
            let mut indices = tris;
            for t in &mut indices {
                for i in t.iter_mut() {
                    let k = *i as usize;
                    if map[k] == u32::MAX {
                        map[k] = local.len() as u32;
                        local.push(k);
                    }
                    *i = map[k];
                }
            }
            let mut mesh = Mesh {
                positions: local.iter().map(|&k| positions[k]).collect(),
                indices,
            };
            for &k in &local {
                map[k] = u32::MAX;
            }
            mesh.remove_degenerate();
            compact(&mut mesh);
            let (nm, ls) = match key {
                Some(k) => (format!("{name} {k} {label}"), format!("{k} {label}")),
                None => (name.clone(), name.clone()),
            };
            let mut e = Element {
                name: nm.clone(),
                label_source: ls,
                source: path.display().to_string(),
                source_id: nm,
                mesh,
                ..Default::default()
            };
            if let Some(k) = key {
                e.attributes.insert(k.to_string(), label.to_string());
            }
            model.elements.push(e);
        }
        Ok(model)
    }
}

/// Drops unreferenced vertices.
fn compact(m: &mut Mesh) {
    let mut map = vec![u32::MAX; m.positions.len()];
    let mut pos = Vec::new();
    for t in &mut m.indices {
        for i in t.iter_mut() {
            let k = *i as usize;
            if map[k] == u32::MAX {
                map[k] = pos.len() as u32;
                pos.push(m.positions[k]);
            }
            *i = map[k];
        }
    }
    m.positions = pos;
}

/// Reader for glTF 2.0 (`.gltf` + buffers, `.glb`): one element per mesh node (its world
/// transform applied), named after the node (or mesh); label source: the material of most of its
/// triangles, else the node/mesh name; node extras kept as `attributes["extras"]`. glTF is Y-up
/// by specification and is always converted to Z-up.
pub struct GltfReader;

impl SceneReader for GltfReader {
    fn extensions(&self) -> &'static [&'static str] {
        &["gltf", "glb"]
    }
    fn read(&self, path: &Path, opts: &ImportOptions) -> Result<Model, ImportError> {
        let (doc, buffers, _) = gltf::import(path).map_err(|e| match e {
            gltf::Error::Io(io) => io_err(path, io),
            e => syntax(path, format!("not a valid glTF/GLB file: {e}")),
        })?;
        let mut model = Model {
            sources: vec![source(path)],
            ..Default::default()
        };
        let yup = ImportOptions {
            up: crate::UpAxis::Y,
            ..opts.clone()
        };
        let scenes: Vec<gltf::Scene> = match doc.default_scene() {
            Some(s) => vec![s],
            None => doc.scenes().collect(),
        };
        let mut stack: Vec<(gltf::Node, DMat4, String)> = vec![];
        for s in scenes {
            for n in s.nodes() {
                stack.push((n, DMat4::IDENTITY, String::new()));
            }
        }
        let mut count = 0usize;
        while let Some((node, parent, path_name)) = stack.pop() {
            let m = parent
                * DMat4::from_cols_array_2d(
                    &node.transform().matrix().map(|c| c.map(|v| v as f64)),
                );
            let nname = node
                .name()
                .map(str::to_string)
                .unwrap_or_else(|| format!("node{}", node.index()));
            let full = if path_name.is_empty() {
                nname.clone()
            } else {
                format!("{path_name}/{nname}")
            };
            for c in node.children() {
                stack.push((c, m, full.clone()));
            }
            let Some(mesh) = node.mesh() else { continue };
            let mut out = Mesh::default();
            let mut mats: BTreeMap<String, usize> = BTreeMap::new();
            for prim in mesh.primitives() {
                let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
                let Some(pos) = reader.read_positions() else {
                    continue;
                };
                let base = out.positions.len() as u32;
                out.positions.extend(pos.map(|p| {
                    yup.to_world(m.transform_point3(DVec3::new(
                        p[0] as f64,
                        p[1] as f64,
                        p[2] as f64,
                    )))
                }));
                let nv = out.positions.len() as u32 - base;
                let idx: Vec<u32> = match reader.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..nv).collect(),
                };
                let tris: Vec<[u32; 3]> = match prim.mode() {
                    gltf::mesh::Mode::Triangles => {
                        idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
                    }
                    gltf::mesh::Mode::TriangleStrip => (2..idx.len())
                        .map(|k| {
                            if k % 2 == 0 {
                                [idx[k - 2], idx[k - 1], idx[k]]
                            } else {
                                [idx[k - 1], idx[k - 2], idx[k]]
                            }
                        })
                        .collect(),
                    gltf::mesh::Mode::TriangleFan => (2..idx.len())
                        .map(|k| [idx[0], idx[k - 1], idx[k]])
                        .collect(),
                    _ => vec![],
                };
                let tris: Vec<[u32; 3]> = tris
                    .into_iter()
                    .filter(|t| t.iter().all(|&i| i < nv))
                    .map(|t| [t[0] + base, t[1] + base, t[2] + base])
                    .collect();
                if let Some(mn) = prim.material().name() {
                    *mats.entry(mn.to_string()).or_default() += tris.len();
                }
                out.indices.extend(tris);
            }
            out.remove_degenerate();
            if out.indices.is_empty() {
                continue;
            }
            let name = node
                .name()
                .or(mesh.name())
                .map(str::to_string)
                .unwrap_or_else(|| format!("mesh{}", mesh.index()));
            let main = mats.iter().max_by_key(|(_, n)| **n).map(|(k, _)| k.clone());
            let mut e = Element {
                label_source: main.clone().unwrap_or_else(|| name.clone()),
                source_id: format!("{full}#{count}"),
                name,
                source: path.display().to_string(),
                materials: mats.keys().cloned().collect(),
                mesh: out,
                ..Default::default()
            };
            if let Some(x) = node.extras() {
                e.attributes.insert("extras".into(), x.get().to_string());
            }
            e.attributes.insert("node_path".into(), full);
            model.elements.push(e);
            count += 1;
        }
        model.elements.reverse();
        Ok(model)
    }
}
