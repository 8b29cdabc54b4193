//! FBX binary 7.x reader (fbxcel-dom): one element per mesh model, named after the model, with
//! its material names; world transforms from the node hierarchy (translation, rotation with
//! rotation order, pre/post rotation, pivots and offsets, scaling, geometric transform), the
//! file's unit scale (UnitScaleFactor, cm) and up axis.

use crate::{Element, ImportError, ImportOptions, Model, SceneReader, SourceFile};
use fbxcel_dom::any::AnyDocument;
use fbxcel_dom::fbxcel::low::v7400::AttributeValue;
use fbxcel_dom::v7400::object::model::TypedModelHandle;
use fbxcel_dom::v7400::object::{ObjectHandle, TypedObjectHandle};
use geom::{DMat4, DVec3, Mesh};
use std::collections::BTreeMap;
use std::path::Path;

/// Reads `.fbx` (binary FBX 7.x).
pub struct FbxReader;

fn syntax(path: &Path, message: String) -> ImportError {
    ImportError::Syntax {
        path: path.to_owned(),
        line: 0,
        message,
    }
}

fn num(v: &AttributeValue) -> Option<f64> {
    match v {
        AttributeValue::F64(x) => Some(*x),
        AttributeValue::F32(x) => Some(*x as f64),
        AttributeValue::I32(x) => Some(*x as f64),
        AttributeValue::I64(x) => Some(*x as f64),
        AttributeValue::I16(x) => Some(*x as f64),
        _ => None,
    }
}

/// A node property as numbers (the value part after the type names).
fn prop(obj: &ObjectHandle, name: &str) -> Option<Vec<f64>> {
    let props = obj.properties_by_native_typename("FbxNode");
    let p = props.get_property(name)?;
    let v: Vec<f64> = p.value_part().iter().filter_map(num).collect();
    (!v.is_empty()).then_some(v)
}

fn vec3(obj: &ObjectHandle, name: &str, default: DVec3) -> DVec3 {
    match prop(obj, name) {
        Some(v) if v.len() >= 3 => DVec3::new(v[0], v[1], v[2]),
        _ => default,
    }
}

/// Euler rotation (degrees) in FBX rotation order `order` (0 = XYZ: X applied first).
fn euler(r: DVec3, order: i32) -> DMat4 {
    let (x, y, z) = (
        DMat4::from_rotation_x(r.x.to_radians()),
        DMat4::from_rotation_y(r.y.to_radians()),
        DMat4::from_rotation_z(r.z.to_radians()),
    );
    match order {
        1 => y * z * x, // XZY
        2 => x * z * y, // YZX
        3 => z * x * y, // YXZ
        4 => y * x * z, // ZXY
        5 => x * y * z, // ZYX
        _ => z * y * x, // XYZ
    }
}

/// Local transform of a model node (Autodesk FBX SDK transform chain).
fn local(obj: &ObjectHandle) -> DMat4 {
    let t = vec3(obj, "Lcl Translation", DVec3::ZERO);
    let r = vec3(obj, "Lcl Rotation", DVec3::ZERO);
    let s = vec3(obj, "Lcl Scaling", DVec3::ONE);
    let order = prop(obj, "RotationOrder").map_or(0, |v| v[0] as i32);
    let active = prop(obj, "RotationActive").is_some_and(|v| v[0] != 0.0);
    let (pre, post) = if active {
        (
            vec3(obj, "PreRotation", DVec3::ZERO),
            vec3(obj, "PostRotation", DVec3::ZERO),
        )
    } else {
        (DVec3::ZERO, DVec3::ZERO)
    };
    let roff = vec3(obj, "RotationOffset", DVec3::ZERO);
    let rp = vec3(obj, "RotationPivot", DVec3::ZERO);
    let soff = vec3(obj, "ScalingOffset", DVec3::ZERO);
    let sp = vec3(obj, "ScalingPivot", DVec3::ZERO);
    DMat4::from_translation(t)
        * DMat4::from_translation(roff)
        * DMat4::from_translation(rp)
        * euler(pre, 0)
        * euler(r, order)
        * euler(post, 0).inverse()
        * DMat4::from_translation(-rp)
        * DMat4::from_translation(soff)
        * DMat4::from_translation(sp)
        * DMat4::from_scale(s)
        * DMat4::from_translation(-sp)
}

fn geometric(obj: &ObjectHandle) -> DMat4 {
    DMat4::from_translation(vec3(obj, "GeometricTranslation", DVec3::ZERO))
        * euler(vec3(obj, "GeometricRotation", DVec3::ZERO), 0)
        * DMat4::from_scale(vec3(obj, "GeometricScaling", DVec3::ONE))
}

impl SceneReader for FbxReader {
    fn extensions(&self) -> &'static [&'static str] {
        &["fbx"]
    }

    fn read(&self, path: &Path, opts: &ImportOptions) -> Result<Model, ImportError> {
        let (doc, bytes) = open_document(path)?;
        let base = units_and_axes(&doc);
        let mut model = Model {
            sources: vec![SourceFile {
                path: path.display().to_string(),
                bytes,
            }],
            ..Default::default()
        };
        // Objects by id (the DOM's object map has no stable order; outputs must not vary).
        let mut objs: Vec<ObjectHandle> = doc.objects().collect();
        objs.sort_by_key(|o| o.object_id().raw());
        for obj in objs {
            let TypedObjectHandle::Model(TypedModelHandle::Mesh(m)) = obj.get_typed() else {
                continue;
            };
            if let Some(e) = mesh_element(&obj, &m, base, opts, path, &mut model.warnings)? {
                model.elements.push(e);
            }
        }
        Ok(model)
    }
}

/// Opens a binary (7.x) or ASCII FBX file as one DOM; also returns the file size.
fn open_document(path: &Path) -> Result<(Box<fbxcel_dom::v7400::Document>, u64), ImportError> {
    let io_err = |e: std::io::Error| ImportError::Io {
        path: path.to_owned(),
        source: e,
    };
    use std::io::{Read, Seek};
    let mut f = std::fs::File::open(path).map_err(io_err)?;
    let bytes = f.metadata().map_err(io_err)?.len();
    // The magic decides binary vs ASCII; then the same handle reads from the start.
    let mut head = Vec::with_capacity(20);
    (&mut f).take(20).read_to_end(&mut head).map_err(io_err)?;
    f.rewind().map_err(io_err)?;
    let doc = if head.starts_with(b"Kaydara FBX Binary") {
        match AnyDocument::from_seekable_reader(std::io::BufReader::new(f))
            .map_err(|e| syntax(path, format!("cannot parse FBX: {e}")))?
        {
            AnyDocument::V7400(_, doc) => doc,
            _ => {
                return Err(syntax(
                    path,
                    "unsupported FBX version (7.x binary is read)".into(),
                ))
            }
        }
    } else {
        let mut text = String::new();
        f.read_to_string(&mut text)
            .map_err(|_| syntax(path, "neither binary FBX nor UTF-8 text (ASCII FBX)".into()))?;
        if !text.trim_start().starts_with(';') && !text.contains("FBXHeaderExtension") {
            return Err(syntax(
                path,
                "not an FBX file (no binary magic, no ASCII FBX header)".into(),
            ));
        }
        let tree = ascii::parse(&text).map_err(|m| syntax(path, format!("ASCII FBX: {m}")))?;
        Box::new(
            fbxcel_dom::v7400::Loader::new()
                .load_from_tree(tree)
                .map_err(|e| syntax(path, format!("ASCII FBX: {e}")))?,
        )
    };
    Ok((doc, bytes))
}

/// The file → world transform of the global settings: unit scale (UnitScaleFactor:
/// centimetres per file unit) to metres, and the up axis (with its sign) to Z.
fn units_and_axes(doc: &fbxcel_dom::v7400::Document) -> DMat4 {
    let (mut unit, mut up, mut up_sign) = (1.0, 1i32, 1.0);
    if let Some(gs) = doc.global_settings() {
        let rp = gs.raw_properties();
        let get = |n: &str| {
            rp.get_property(n)
                .and_then(|p| p.value_part().iter().find_map(num))
        };
        unit = get("UnitScaleFactor").unwrap_or(1.0);
        up = get("UpAxis").map_or(1, |v| v as i32);
        up_sign = get("UpAxisSign").unwrap_or(1.0).signum();
    }
    let to_m = unit / 100.0;
    let axis = match up {
        2 => DMat4::IDENTITY,
        0 => DMat4::from_cols_array(&[
            0., 0., 1., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 0., 1.,
        ]),
        // Y up → Z up: (x, y, z) → (x, −z, y).
        _ => DMat4::from_cols_array(&[
            1., 0., 0., 0., 0., 0., 1., 0., 0., -1., 0., 0., 0., 0., 0., 1.,
        ]),
    };
    let axis = if up_sign < 0.0 {
        DMat4::from_scale(DVec3::new(1.0, 1.0, -1.0))
            * axis
            * DMat4::from_scale(DVec3::new(1.0, -1.0, 1.0))
    } else {
        axis
    };
    DMat4::from_scale(DVec3::splat(to_m)) * axis
}

/// Fan-triangulates FBX polygon vertices (a negative index, bitwise-negated, ends a polygon);
/// returns the triangles and the count of polygons with an index beyond `n` (skipped).
fn triangulate(raw_polygon_vertices: &[i32], n: u32) -> (Vec<[u32; 3]>, usize) {
    let mut indices = Vec::new();
    let mut poly: Vec<u32> = Vec::new();
    let mut bad = 0usize;
    for &raw in raw_polygon_vertices {
        let (i, end) = if raw < 0 { (!raw, true) } else { (raw, false) };
        poly.push(i as u32);
        if end {
            if poly.iter().all(|&k| k < n) {
                for k in 1..poly.len().saturating_sub(1) {
                    indices.push([poly[0], poly[k], poly[k + 1]]);
                }
            } else {
                bad += 1;
            }
            poly.clear();
        }
    }
    (indices, bad)
}

/// The element of one mesh model: its control points through the ancestors' transforms,
/// triangulated; `None` (with a warning where something is wrong) when it has no triangles.
fn mesh_element(
    obj: &ObjectHandle,
    m: &fbxcel_dom::v7400::object::model::MeshHandle,
    base: DMat4,
    opts: &ImportOptions,
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Option<Element>, ImportError> {
    let name = obj.name().unwrap_or("").to_string();
    let geo = match m.geometry() {
        Ok(g) => g,
        Err(e) => {
            warnings.push(format!(
                "{}: mesh '{name}' has no geometry ({e}); skipped",
                path.display()
            ));
            return Ok(None);
        }
    };
    let pv = match geo.polygon_vertices() {
        Ok(p) => p,
        Err(e) => {
            warnings.push(format!("{}: mesh '{name}': {e}; skipped", path.display()));
            return Ok(None);
        }
    };
    let cps: Vec<DVec3> = match pv.raw_control_points() {
        Ok(it) => it.map(|p| DVec3::new(p.x, p.y, p.z)).collect(),
        Err(e) => {
            warnings.push(format!("{}: mesh '{name}': {e}; skipped", path.display()));
            return Ok(None);
        }
    };
    // World transform: the model's ancestors, then the geometric transform.
    let mut world = local(obj);
    let mut parent = m.parent_model();
    let mut depth = 0;
    while let Some(p) = parent {
        world = local(&p) * world;
        parent = p.parent_model();
        depth += 1;
        if depth > 256 {
            return Err(syntax(
                path,
                format!("model '{name}': parent chain does not end (cycle?)"),
            ));
        }
    }
    let full = base * world * geometric(obj);
    let positions: Vec<DVec3> = cps
        .iter()
        .map(|p| opts.to_world(full.transform_point3(*p)))
        .collect();
    let n = positions.len() as u32;
    let (indices, bad) = triangulate(pv.raw_polygon_vertices(), n);
    if bad > 0 {
        warnings.push(format!(
            "{}: mesh '{name}': {bad} polygons with out-of-range vertex indices skipped",
            path.display()
        ));
    }
    let mut mesh = Mesh { positions, indices };
    // A mirroring transform (negative determinant) flips the winding back.
    if full.determinant() < 0.0 {
        for t in &mut mesh.indices {
            t.swap(1, 2);
        }
    }
    mesh.remove_degenerate();
    if mesh.indices.is_empty() {
        return Ok(None);
    }
    let materials: Vec<String> = m
        .materials()
        .filter_map(|x| x.name().map(str::to_string))
        .collect();
    let mut attributes = BTreeMap::new();
    attributes.insert("fbx_id".into(), format!("{:?}", obj.object_id().raw()));
    Ok(Some(Element {
        label_source: materials.first().cloned().unwrap_or_else(|| name.clone()),
        source_id: format!("{}#{}", name, obj.object_id().raw()),
        name,
        source: path.display().to_string(),
        materials,
        attributes,
        mesh,
        curved: false,
        surfaces: vec![],
    }))
}

/// Parses an ASCII FBX 7.x file into the node tree a binary file would give (arrays as typed
/// array attributes, object ids as i64, `Class::Name` as `Name\0\x01Class`, property values
/// typed by their declared property type), so the same DOM reads both.
pub mod ascii {
    use fbxcel_dom::fbxcel::low::v7400::AttributeValue;
    use fbxcel_dom::fbxcel::tree::v7400::{NodeId, Tree};

    #[derive(Debug, Clone, PartialEq)]
    enum Tok {
        Name(String), // `Key:`
        Str(String),  // "…"
        Num(String),  // 1, -0.5, 1e-3
        Word(String), // bare T, Y, *24
        Open,
        Close,
        Comma,
    }

    fn lex(text: &str) -> Result<Vec<(Tok, usize)>, String> {
        let b = text.as_bytes();
        let mut i = 0;
        let mut line = 1;
        let mut out = Vec::new();
        while i < b.len() {
            let c = b[i];
            match c {
                b'\n' => {
                    line += 1;
                    i += 1;
                }
                b' ' | b'\t' | b'\r' => i += 1,
                b';' => {
                    while i < b.len() && b[i] != b'\n' {
                        i += 1;
                    }
                }
                b'{' => {
                    out.push((Tok::Open, line));
                    i += 1;
                }
                b'}' => {
                    out.push((Tok::Close, line));
                    i += 1;
                }
                b',' => {
                    out.push((Tok::Comma, line));
                    i += 1;
                }
                b'"' => {
                    let s = i + 1;
                    i += 1;
                    while i < b.len() && b[i] != b'"' {
                        if b[i] == b'\n' {
                            line += 1;
                        }
                        i += 1;
                    }
                    if i >= b.len() {
                        return Err(format!("line {line}: unterminated string"));
                    }
                    out.push((Tok::Str(text[s..i].to_string()), line));
                    i += 1;
                }
                _ => {
                    let s = i;
                    while i < b.len()
                        && !matches!(
                            b[i],
                            b' ' | b'\t' | b'\r' | b'\n' | b',' | b'{' | b'}' | b'"' | b';'
                        )
                    {
                        if b[i] == b':' {
                            break;
                        }
                        i += 1;
                    }
                    let w = &text[s..i];
                    if i < b.len() && b[i] == b':' {
                        out.push((Tok::Name(w.to_string()), line));
                        i += 1;
                    } else if w.is_empty() {
                        return Err(format!("line {line}: unexpected character '{}'", c as char));
                    } else if w.starts_with(|ch: char| {
                        ch.is_ascii_digit() || ch == '-' || ch == '+' || ch == '.'
                    }) {
                        out.push((Tok::Num(w.to_string()), line));
                    } else {
                        out.push((Tok::Word(w.to_string()), line));
                    }
                }
            }
        }
        Ok(out)
    }

    fn is_int(s: &str) -> bool {
        !s.contains(['.', 'e', 'E']) && s.parse::<i64>().is_ok()
    }

    fn array_value(node: &str, nums: &[String], line: usize) -> Result<AttributeValue, String> {
        let f64s = || -> Result<Vec<f64>, String> {
            nums.iter()
                .map(|x| {
                    x.parse::<f64>()
                        .map_err(|_| format!("line {line}: bad number '{x}' in {node}"))
                })
                .collect()
        };
        let int_node = matches!(
            node,
            "PolygonVertexIndex"
                | "Edges"
                | "UVIndex"
                | "Materials"
                | "Smoothing"
                | "NormalsIndex"
                | "BinormalsIndex"
                | "TangentsIndex"
                | "ColorIndex"
                | "Indexes"
                | "KeyAttrFlags"
                | "KeyAttrRefCount"
                | "Visibility"
                | "TextureId"
        );
        fn ints<T: std::str::FromStr>(
            nums: &[String],
            node: &str,
            line: usize,
        ) -> Result<Vec<T>, String> {
            nums.iter()
                .map(|x| {
                    x.parse::<T>()
                        .map_err(|_| format!("line {line}: bad integer '{x}' in {node}"))
                })
                .collect()
        }
        if node == "KeyTime" {
            return ints(nums, node, line).map(AttributeValue::ArrI64);
        }
        if int_node {
            return ints(nums, node, line).map(AttributeValue::ArrI32);
        }
        if node == "KeyValueFloat" {
            return f64s()
                .map(|v| AttributeValue::ArrF32(v.into_iter().map(|x| x as f32).collect()));
        }
        f64s().map(AttributeValue::ArrF64)
    }

    /// The typed value of attribute `k` of node `name` (the types a binary file would carry:
    /// object ids i64, `Class::Name` as `Name\0\x01Class`, property values by their type).
    fn attribute_value(
        a: &Tok,
        al: usize,
        k: usize,
        name: &str,
        in_objects: bool,
        ptype: Option<&str>,
    ) -> Result<AttributeValue, String> {
        Ok(match a {
            Tok::Str(s) => {
                if in_objects && k == 1 {
                    match s.split_once("::") {
                        Some((class, n)) => AttributeValue::String(format!("{n}\u{0}\u{1}{class}")),
                        None => AttributeValue::String(s.clone()),
                    }
                } else {
                    AttributeValue::String(s.clone())
                }
            }
            Tok::Word(w) => match w.as_str() {
                "T" | "Y" => AttributeValue::Bool(true),
                "F" | "N" => AttributeValue::Bool(false),
                _ => AttributeValue::String(w.clone()),
            },
            Tok::Num(n) => {
                let want_i64 = (in_objects && k == 0)
                    || (name == "C" && k > 0)
                    || matches!(ptype, Some("KTime" | "ULongLong" | "DateTime"));
                let want_i32 = matches!(
                    ptype,
                    Some("int" | "Integer" | "enum" | "bool" | "Bool" | "Visibility Inheritance")
                );
                let want_f64 = ptype.is_some() && !want_i32 && !want_i64;
                if want_i64 {
                    AttributeValue::I64(
                        n.parse::<f64>()
                            .map_err(|_| format!("line {al}: bad number '{n}'"))?
                            as i64,
                    )
                } else if want_i32 {
                    AttributeValue::I32(
                        n.parse::<f64>()
                            .map_err(|_| format!("line {al}: bad number '{n}'"))?
                            as i32,
                    )
                } else if want_f64 || !is_int(n) {
                    AttributeValue::F64(
                        n.parse()
                            .map_err(|_| format!("line {al}: bad number '{n}'"))?,
                    )
                } else {
                    let v: i64 = n
                        .parse()
                        .map_err(|_| format!("line {al}: bad number '{n}'"))?;
                    if let Ok(x) = i32::try_from(v) {
                        AttributeValue::I32(x)
                    } else {
                        AttributeValue::I64(v)
                    }
                }
            }
            _ => unreachable!("only values are collected"),
        })
    }

    /// The numbers of an array node's body `{ a: n, n, … }` starting after its `{` at token
    /// `i`; also the index after the closing `}`.
    fn array_numbers(
        toks: &[(Tok, usize)],
        mut i: usize,
        name: &str,
        line: usize,
    ) -> Result<(Vec<String>, usize), String> {
        if !matches!(toks.get(i), Some((Tok::Name(a), _)) if a == "a") {
            return Err(format!("line {line}: array {name} without 'a:' values"));
        }
        i += 1;
        let mut nums = Vec::new();
        while i < toks.len() {
            match &toks[i].0 {
                Tok::Num(n) => nums.push(n.clone()),
                Tok::Comma => {}
                Tok::Close => break,
                other => {
                    return Err(format!(
                        "line {}: unexpected {other:?} in array {name}",
                        toks[i].1
                    ))
                }
            }
            i += 1;
        }
        i += 1; // `}`
        Ok((nums, i))
    }

    /// Converts ASCII FBX text to a tree; errors name the line.
    pub fn parse(text: &str) -> Result<Tree, String> {
        let toks = lex(text)?;
        let mut tree = Tree::default();
        let root = tree.root().node_id();
        // Stack of open nodes: (node id, node name).
        let mut stack: Vec<(NodeId, String)> = vec![(root, String::new())];
        let mut i = 0;
        while i < toks.len() {
            let (t, line) = &toks[i];
            match t {
                Tok::Name(name) => {
                    let (parent, parent_name) = stack.last().cloned().expect("root stays");
                    let id = tree.append_new(parent, name);
                    i += 1;
                    // Attributes until `{` or the next name/close.
                    let mut attrs: Vec<(Tok, usize)> = Vec::new();
                    while i < toks.len() {
                        match &toks[i].0 {
                            Tok::Str(_) | Tok::Num(_) | Tok::Word(_) => attrs.push(toks[i].clone()),
                            Tok::Comma => {}
                            _ => break,
                        }
                        i += 1;
                    }
                    // Array node: `*N { a: … }`.
                    if matches!(attrs.first(), Some((Tok::Word(w), _)) if w.starts_with('*')) {
                        if !matches!(toks.get(i), Some((Tok::Open, _))) {
                            return Err(format!("line {line}: array {name} without body"));
                        }
                        let (nums, next) = array_numbers(&toks, i + 1, name, *line)?;
                        i = next;
                        tree.append_attribute(id, array_value(name, &nums, *line)?);
                        continue;
                    }
                    let in_objects = parent_name == "Objects";
                    let ptype = if name == "P" {
                        attrs.get(1).and_then(|a| match &a.0 {
                            Tok::Str(s) => Some(s.clone()),
                            _ => None,
                        })
                    } else {
                        None
                    };
                    for (k, (a, al)) in attrs.iter().enumerate() {
                        let v = attribute_value(a, *al, k, name, in_objects, ptype.as_deref())?;
                        tree.append_attribute(id, v);
                    }
                    if matches!(toks.get(i), Some((Tok::Open, _))) {
                        i += 1;
                        stack.push((id, name.clone()));
                    }
                }
                Tok::Close => {
                    if stack.len() <= 1 {
                        return Err(format!("line {line}: unbalanced '}}'"));
                    }
                    stack.pop();
                    i += 1;
                }
                other => {
                    return Err(format!(
                        "line {line}: expected a node name, found {other:?}"
                    ))
                }
            }
        }
        if stack.len() != 1 {
            return Err("unexpected end of file: a '{' is not closed".into());
        }
        Ok(tree)
    }
}
