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

/// Where a record's label came from: its index in [`LABEL_KEYS`] (lower wins) and value.
#[derive(Clone, Copy)]
struct RecordLabel {
    key: u8,
    value: i64,
}

impl RecordLabel {
    const NONE: RecordLabel = RecordLabel {
        key: u8::MAX,
        value: 0,
    };
    /// Takes `p` when `name` is a label key of higher priority than the one held.
    fn offer(&mut self, name: &str, p: &ply_rs_bw::ply::Property) {
        if let Some(k) = LABEL_KEYS.iter().position(|k| *k == name) {
            if (k as u8) < self.key {
                if let Some(v) = prop_f64(p) {
                    *self = RecordLabel {
                        key: k as u8,
                        value: v as i64,
                    };
                }
            }
        }
    }
}

/// A PLY vertex as read: only the position and a label (the parser streams records into
/// these compact structs instead of a map per record).
struct PlyVertex {
    xyz: [f64; 3],
    set: u8,
    label: RecordLabel,
}

impl ply_rs_bw::ply::PropertyAccess for PlyVertex {
    fn new() -> Self {
        PlyVertex {
            xyz: [0.0; 3],
            set: 0,
            label: RecordLabel::NONE,
        }
    }
    fn set_property(
        &mut self,
        name: &str,
        p: ply_rs_bw::ply::Property,
    ) -> ply_rs_bw::ply::PropertyAccessResult {
        let axis = match name {
            "x" => Some(0),
            "y" => Some(1),
            "z" => Some(2),
            _ => None,
        };
        match (axis, prop_f64(&p)) {
            (Some(i), Some(v)) => {
                self.xyz[i] = v;
                self.set |= 1 << i;
            }
            _ => self.label.offer(name, &p),
        }
        ply_rs_bw::ply::PropertyAccessResult::Set
    }
}

/// A PLY face as read: its vertex indices (`None` when absent or not integers) and a label.
struct PlyFace {
    indices: Option<Vec<i64>>,
    label: RecordLabel,
}

impl ply_rs_bw::ply::PropertyAccess for PlyFace {
    fn new() -> Self {
        PlyFace {
            indices: None,
            label: RecordLabel::NONE,
        }
    }
    fn set_property(
        &mut self,
        name: &str,
        p: ply_rs_bw::ply::Property,
    ) -> ply_rs_bw::ply::PropertyAccessResult {
        if name == "vertex_indices" || name == "vertex_index" {
            self.indices = prop_list(&p);
        } else {
            self.label.offer(name, &p);
        }
        ply_rs_bw::ply::PropertyAccessResult::Set
    }
}

/// Vertices (world) and their labels, read from `path`'s vertex records.
fn ply_positions(
    path: &Path,
    verts: Vec<PlyVertex>,
    opts: &ImportOptions,
) -> Result<(Vec<DVec3>, Vec<RecordLabel>), ImportError> {
    let mut positions = Vec::with_capacity(verts.len());
    let mut labels = Vec::with_capacity(verts.len());
    for (i, v) in verts.into_iter().enumerate() {
        if v.set != 0b111 {
            return Err(syntax(path, format!("vertex {i} lacks numeric x/y/z")));
        }
        let w = opts.to_world(DVec3::from_array(v.xyz));
        if !w.is_finite() {
            return Err(syntax(
                path,
                format!("vertex {i} has non-finite coordinates"),
            ));
        }
        positions.push(w);
        labels.push(v.label);
    }
    Ok((positions, labels))
}

/// Reads the header and the vertex and face records (other elements skipped).
fn ply_records(path: &Path) -> Result<(Vec<PlyVertex>, Vec<PlyFace>), ImportError> {
    use ply_rs_bw::parser::{Parser, Reader};
    let f = std::fs::File::open(path).map_err(|e| io_err(path, e))?;
    let mut r = Reader::new(std::io::BufReader::with_capacity(1 << 20, f));
    let invalid =
        |e: ply_rs_bw::parser::ParseError| syntax(path, format!("not a valid PLY file: {e}"));
    let header = Parser::<PlyVertex>::new()
        .read_header(&mut r)
        .map_err(invalid)?;
    let (mut verts, mut faces) = (None, vec![]);
    for (name, def) in &header.elements {
        match name.as_str() {
            "vertex" => {
                let p = Parser::<PlyVertex>::new();
                verts = Some(
                    p.read_payload_for_element(&mut r, def, &header)
                        .map_err(invalid)?,
                );
            }
            "face" => {
                let p = Parser::<PlyFace>::new();
                faces = p
                    .read_payload_for_element(&mut r, def, &header)
                    .map_err(invalid)?;
            }
            _ => {
                // Skipped, but read through: later elements follow it.
                let p = Parser::<PlyFace>::new();
                drop(
                    p.read_payload_for_element(&mut r, def, &header)
                        .map_err(invalid)?,
                );
            }
        }
    }
    let verts = verts.ok_or_else(|| syntax(path, "no 'vertex' element".into()))?;
    Ok((verts, faces))
}

impl SceneReader for PlyReader {
    fn extensions(&self) -> &'static [&'static str] {
        &["ply"]
    }
    fn read(&self, path: &Path, opts: &ImportOptions) -> Result<Model, ImportError> {
        let (verts, faces) = ply_records(path)?;
        let vkey = verts.first().map(|v| v.label.key).filter(|k| *k != u8::MAX);
        let (positions, vlabel) = ply_positions(path, verts, opts)?;
        let fkey = faces.first().map(|f| f.label.key).filter(|k| *k != u8::MAX);
        let n = positions.len() as i64;
        let mut groups: BTreeMap<i64, Vec<[u32; 3]>> = BTreeMap::new();
        let mut bad = 0usize;
        for f in faces {
            let Some(idx) = f.indices else {
                bad += 1;
                continue;
            };
            if idx.len() < 3 || idx.iter().any(|&i| i < 0 || i >= n) {
                bad += 1;
                continue;
            }
            let label = match (fkey, vkey) {
                (Some(_), _) => f.label.value,
                (None, Some(_)) => vlabel[idx[0] as usize].value,
                _ => 0,
            };
            let g = groups.entry(label).or_default();
            for k in 1..idx.len() - 1 {
                g.push([idx[0] as u32, idx[k] as u32, idx[k + 1] as u32]);
            }
        }
        drop(vlabel);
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
        let key = fkey.or(vkey).map(|k| LABEL_KEYS[k as usize]);
        model.elements = ply_elements(path, &positions, groups, key);
        Ok(model)
    }
}

/// One element per label group, each with only its own vertices.
fn ply_elements(
    path: &Path,
    positions: &[DVec3],
    groups: BTreeMap<i64, Vec<[u32; 3]>>,
    key: Option<&str>,
) -> Vec<Element> {
    let name = stem(path);
    let mut map = vec![u32::MAX; positions.len()];
    let mut out = vec![];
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
        out.push(e);
    }
    out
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
