//! Wavefront OBJ reader.
//!
//! One [`Element`] per object/group (`o`/`g`; a group named again adds to the same element).
//! The label source is the material (`usemtl`) covering most of the element's faces, falling
//! back to the group/object name. Polygons are fan-triangulated. Every syntax error names the
//! file and line. The parser is our own (not tobj) because it must report line numbers and keep
//! `usemtl` names when the material library is missing; tests check it against tobj.

use crate::{Element, ImportError, ImportOptions, Model, SceneReader, SourceFile};
use geom::{DVec3, Mesh};
use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::Path;

/// Reader for `.obj` files.
pub struct ObjReader;

impl SceneReader for ObjReader {
    fn extensions(&self) -> &'static [&'static str] {
        &["obj"]
    }
    fn read(&self, path: &Path, opts: &ImportOptions) -> Result<Model, ImportError> {
        let f = std::fs::File::open(path).map_err(|e| ImportError::Io {
            path: path.to_owned(),
            source: e,
        })?;
        let bytes = f.metadata().map(|m| m.len()).unwrap_or(0);
        let mut m = parse(BufReader::with_capacity(1 << 20, f), path, opts)?;
        m.sources.push(SourceFile {
            path: path.display().to_string(),
            bytes,
        });
        Ok(m)
    }
}

struct Group {
    name: String,
    faces: Vec<[u32; 3]>,
    mat_faces: Vec<(String, usize)>,
}

/// Parser state: the vertices so far, the groups and the current group and material.
struct Parser<'p> {
    path: &'p Path,
    opts: &'p ImportOptions,
    positions: Vec<DVec3>,
    groups: Vec<Group>,
    by_name: HashMap<String, usize>,
    current: Option<usize>,
    material: String,
    warnings: Vec<String>,
    poly: Vec<u32>,
    default_name: String,
    degenerate: usize,
}

/// Parses OBJ text from `r`; `path` is used for messages and provenance only.
pub fn parse(mut r: impl BufRead, path: &Path, opts: &ImportOptions) -> Result<Model, ImportError> {
    let mut p = Parser {
        path,
        opts,
        positions: Vec::new(),
        groups: Vec::new(),
        by_name: HashMap::new(),
        current: None,
        material: String::new(),
        warnings: Vec::new(),
        poly: Vec::with_capacity(8),
        default_name: path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("default")
            .to_string(),
        degenerate: 0,
    };
    let mut buf = String::new();
    let mut line_no = 0usize;
    loop {
        let start_line = line_no + 1;
        if !p.read_logical_line(&mut r, &mut buf, &mut line_no)? {
            break;
        }
        let line = buf.split('#').next().unwrap_or("").trim();
        if !line.is_empty() {
            p.statement(line, start_line)?;
        }
    }
    if p.degenerate > 0 {
        p.warnings.push(format!(
            "{}: {} degenerate (zero-area) triangles skipped",
            path.display(),
            p.degenerate
        ));
    }
    Ok(Model {
        elements: build_elements(p.groups, &p.positions, path),
        sources: vec![],
        warnings: p.warnings,
        failures: vec![],
    })
}

impl Parser<'_> {
    fn err(&self, line: usize, message: String) -> ImportError {
        ImportError::Syntax {
            path: self.path.to_owned(),
            line,
            message,
        }
    }

    /// Reads one logical line into `buf` (joining '\' continuations); false at the end.
    fn read_logical_line(
        &self,
        r: &mut impl BufRead,
        buf: &mut String,
        line_no: &mut usize,
    ) -> Result<bool, ImportError> {
        buf.clear();
        let start_line = *line_no + 1;
        loop {
            let mut part = String::new();
            let n = r.read_line(&mut part).map_err(|e| match e.kind() {
                std::io::ErrorKind::InvalidData => self.err(
                    *line_no + 1,
                    "the file is not valid UTF-8 text; is it really an OBJ file?".into(),
                ),
                _ => ImportError::Io {
                    path: self.path.to_owned(),
                    source: e,
                },
            })?;
            if n == 0 {
                break;
            }
            *line_no += 1;
            let t = part.trim_end_matches(['\n', '\r']);
            if let Some(stripped) = t.strip_suffix('\\') {
                buf.push_str(stripped);
                buf.push(' ');
                continue;
            }
            buf.push_str(t);
            break;
        }
        Ok(!(buf.is_empty() && start_line > *line_no))
    }

    /// One statement (comment and blanks stripped).
    fn statement(&mut self, line: &str, start_line: usize) -> Result<(), ImportError> {
        let mut it = line.split_ascii_whitespace();
        let kw = it.next().unwrap_or("");
        match kw {
            "v" => self.vertex(it, start_line)?,
            "f" => self.face(it, start_line)?,
            "o" | "g" => {
                let name = it.collect::<Vec<_>>().join(" ");
                let name = if name.is_empty() {
                    self.default_name.clone()
                } else {
                    name
                };
                self.current = Some(open_group(&mut self.groups, &mut self.by_name, &name));
            }
            "usemtl" => self.material = it.collect::<Vec<_>>().join(" "),
            "vt" | "vn" | "vp" | "s" | "mtllib" | "l" | "p" | "cstype" | "deg" | "curv"
            | "surf" | "parm" | "end" | "mg" | "lod" | "usemap" | "maplib" | "shadow_obj"
            | "trace_obj" | "bevel" | "c_interp" | "d_interp" => {}
            other => {
                if other.bytes().any(|b| b.is_ascii_control() || b >= 0x80) {
                    return Err(self.err(
                        start_line,
                        "unexpected binary data; is this really an OBJ file?".into(),
                    ));
                }
                if self.warnings.len() < 20 {
                    self.warnings.push(format!(
                        "{}:{}: unknown statement '{}' ignored",
                        self.path.display(),
                        start_line,
                        other
                    ));
                }
            }
        }
        Ok(())
    }

    /// `v x y z`.
    fn vertex<'a>(
        &mut self,
        mut it: impl Iterator<Item = &'a str>,
        start_line: usize,
    ) -> Result<(), ImportError> {
        let mut c = [0f64; 3];
        for (i, ci) in c.iter_mut().enumerate() {
            let s = it.next().ok_or_else(|| {
                self.err(start_line, format!("vertex needs 3 coordinates, found {i}"))
            })?;
            *ci = s
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    self.err(
                        start_line,
                        format!("vertex coordinate '{s}' is not a finite number"),
                    )
                })?;
        }
        self.positions
            .push(self.opts.to_world(DVec3::from_array(c)));
        Ok(())
    }

    /// `f v1 v2 v3 …` (1-based or negative indices, `v/vt/vn` forms): fan-triangulated into
    /// the current group, zero-area triangles counted and skipped.
    fn face<'a>(
        &mut self,
        it: impl Iterator<Item = &'a str>,
        start_line: usize,
    ) -> Result<(), ImportError> {
        let mut poly = std::mem::take(&mut self.poly);
        poly.clear();
        for tok in it {
            let vs = tok.split('/').next().unwrap_or("");
            let idx: i64 = vs.parse().map_err(|_| {
                self.err(
                    start_line,
                    format!(
                        "face vertex '{tok}' is not an index (expected v, v/vt, v/vt/vn or v//vn)"
                    ),
                )
            })?;
            let n = self.positions.len() as i64;
            let abs = if idx > 0 {
                idx - 1
            } else if idx < 0 {
                n + idx
            } else {
                -1
            };
            if abs < 0 || abs >= n {
                return Err(self.err(
                    start_line,
                    format!("face refers to vertex {idx}, but {n} vertices are defined so far"),
                ));
            }
            poly.push(abs as u32);
        }
        if poly.len() < 3 {
            return Err(self.err(
                start_line,
                format!("face has {} vertices; at least 3 are needed", poly.len()),
            ));
        }
        let gi = match self.current {
            Some(g) => g,
            None => {
                let g = open_group(&mut self.groups, &mut self.by_name, &self.default_name);
                self.current = Some(g);
                g
            }
        };
        let positions = &self.positions;
        let g = &mut self.groups[gi];
        let before = g.faces.len();
        for k in 1..poly.len() - 1 {
            let t = [poly[0], poly[k], poly[k + 1]];
            let (a, b, c) = (
                positions[t[0] as usize],
                positions[t[1] as usize],
                positions[t[2] as usize],
            );
            if (b - a).cross(c - a).length_squared() > 0.0 {
                g.faces.push(t);
            } else {
                self.degenerate += 1;
            }
        }
        let added = g.faces.len() - before;
        match g.mat_faces.iter_mut().find(|(m, _)| *m == self.material) {
            Some(e) => e.1 += added,
            None => g.mat_faces.push((self.material.clone(), added)),
        }
        self.poly = poly;
        Ok(())
    }
}

/// One element per non-empty group, with a compact vertex array; the label source is the
/// material covering most faces, else the group name.
fn build_elements(groups: Vec<Group>, positions: &[DVec3], path: &Path) -> Vec<Element> {
    let mut remap = vec![u32::MAX; positions.len()];
    let mut stamp = vec![u32::MAX; positions.len()];
    let mut elements = Vec::new();
    let src = path.display().to_string();
    for (gi, g) in groups.into_iter().enumerate() {
        if g.faces.is_empty() {
            continue;
        }
        let mut mesh = Mesh::default();
        for f in &g.faces {
            let mut t = [0u32; 3];
            for k in 0..3 {
                let v = f[k] as usize;
                if stamp[v] != gi as u32 {
                    stamp[v] = gi as u32;
                    remap[v] = mesh.positions.len() as u32;
                    mesh.positions.push(positions[v]);
                }
                t[k] = remap[v];
            }
            mesh.indices.push(t);
        }
        let main_mat = g
            .mat_faces
            .iter()
            .filter(|(m, n)| !m.is_empty() && *n > 0)
            .max_by_key(|(_, n)| *n)
            .map(|(m, _)| m.clone());
        let materials: Vec<String> = g
            .mat_faces
            .iter()
            .filter(|(m, n)| !m.is_empty() && *n > 0)
            .map(|(m, _)| m.clone())
            .collect();
        elements.push(Element {
            curved: false,
            surfaces: vec![],
            label_source: main_mat.unwrap_or_else(|| g.name.clone()),
            source_id: g.name.clone(),
            name: g.name,
            source: src.clone(),
            materials,
            attributes: Default::default(),
            mesh,
        });
    }
    elements
}

fn open_group(groups: &mut Vec<Group>, by_name: &mut HashMap<String, usize>, name: &str) -> usize {
    *by_name.entry(name.to_string()).or_insert_with(|| {
        groups.push(Group {
            name: name.to_string(),
            faces: vec![],
            mat_faces: vec![],
        });
        groups.len() - 1
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> Result<Model, ImportError> {
        parse(s.as_bytes(), Path::new("t.obj"), &ImportOptions::default())
    }

    #[test]
    fn groups_materials_and_quads() {
        let m = p("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\ng floor\nusemtl concrete\nf 1 2 3 4\ng wall\nf -4/1/1 -3//2 -2\n").unwrap();
        assert_eq!(m.elements.len(), 2);
        assert_eq!(m.elements[0].name, "floor");
        assert_eq!(m.elements[0].label_source, "concrete");
        assert_eq!(m.elements[0].mesh.triangle_count(), 2);
        assert!((m.elements[0].mesh.area() - 1.0).abs() < 1e-12);
        // 'wall' has faces under the still-active material.
        assert_eq!(m.elements[1].label_source, "concrete");
        let m = p("v 0 0 0\nv 1 0 0\nv 1 1 0\no thing\nf 1 2 3\n").unwrap();
        assert_eq!(m.elements[0].label_source, "thing");
    }

    #[test]
    fn y_up_and_scale() {
        let o = ImportOptions {
            up: crate::UpAxis::Y,
            scale: 0.001,
            ..Default::default()
        };
        let m = parse(
            "v 0 0 0\nv 1000 0 0\nv 0 1000 0\nf 1 2 3\n".as_bytes(),
            Path::new("t.obj"),
            &o,
        )
        .unwrap();
        let b = m.elements[0].mesh.bounds();
        assert!((b.max.z - 1.0).abs() < 1e-12 && b.max.y.abs() < 1e-12);
    }

    #[test]
    fn errors_name_the_line() {
        for (src, line) in [
            ("v 0 0 0\nv 1 0\n", 2),
            ("v 0 0 0\nv 1 0 0\nv 1 1 0\n\nf 1 2 9\n", 5),
            ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2\n", 4),
            ("v 0 0 nan\n", 1),
            ("v 0 0 0\nf a b c\n", 2),
        ] {
            match p(src) {
                Err(ImportError::Syntax { line: l, .. }) => assert_eq!(l, line, "{src}"),
                other => panic!("expected a syntax error for {src:?}, got {other:?}"),
            }
        }
    }
}
