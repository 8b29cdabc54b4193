//! Reading binary little-endian PLY clouds (ours, or any with x y z vertices).

use crate::read::{bad, Cloud, CloudError};
use geom::DVec3;
use std::path::Path;

/// A binary little-endian PLY's vertex records: where they start, how many, their layout.
struct Vertices {
    bytes: Vec<u8>,
    /// Offset of the first record.
    start: usize,
    /// Records.
    n: usize,
    /// Record length.
    rec: usize,
    /// Property type and name, with its size, in record order.
    props: Vec<(String, String, usize)>,
}

/// A property's offset in the record and its type.
type Field = Option<(usize, String)>;

impl Vertices {
    fn read(path: &Path) -> Result<Vertices, CloudError> {
        let bytes = std::fs::read(path).map_err(|e| bad(path, e))?;
        let start = bytes
            .windows(11)
            .position(|w| w == b"end_header\n")
            .ok_or_else(|| bad(path, "no end_header"))?
            + 11;
        let head = String::from_utf8_lossy(&bytes[..start]).to_string();
        if !head.contains("binary_little_endian") {
            return Err(bad(path, "only binary little-endian PLY is read"));
        }
        let mut n = 0usize;
        let mut props = vec![];
        let mut in_vertex = false;
        for l in head.lines() {
            let t: Vec<&str> = l.split_whitespace().collect();
            match t.as_slice() {
                ["element", "vertex", c] => {
                    n = c.parse().map_err(|_| bad(path, "bad vertex count"))?;
                    in_vertex = true;
                }
                ["element", ..] => in_vertex = false,
                ["property", ty, name] if in_vertex => {
                    let sz = match *ty {
                        "char" | "uchar" | "int8" | "uint8" => 1,
                        "short" | "ushort" | "int16" | "uint16" => 2,
                        "int" | "uint" | "float" | "int32" | "uint32" | "float32" => 4,
                        "double" | "float64" => 8,
                        _ => return Err(bad(path, format!("unsupported property type {ty}"))),
                    };
                    props.push((ty.to_string(), name.to_string(), sz));
                }
                _ => {}
            }
        }
        let rec: usize = props.iter().map(|p| p.2).sum();
        if bytes.len() < start + n * rec {
            return Err(bad(path, "file is shorter than its header says"));
        }
        Ok(Vertices {
            bytes,
            start,
            n,
            rec,
            props,
        })
    }

    /// The property `name` (or `scalar_<name>`, as CloudCompare names scalar fields).
    fn field(&self, name: &str) -> Field {
        let mut o = 0;
        for (ty, nm, s) in &self.props {
            if nm == name || nm.strip_prefix("scalar_") == Some(name) {
                return Some((o, ty.clone()));
            }
            o += s;
        }
        None
    }

    /// Record `i`.
    fn record(&self, i: usize) -> &[u8] {
        &self.bytes[self.start + i * self.rec..self.start + (i + 1) * self.rec]
    }
}

/// Field `f` of record `r` as a number (0 when absent).
fn get(r: &[u8], f: &Field) -> f64 {
    let Some((o, ty)) = f else { return 0.0 };
    let b = &r[*o..];
    match ty.as_str() {
        "double" | "float64" => f64::from_le_bytes(b[..8].try_into().expect("8")),
        "float" | "float32" => f32::from_le_bytes(b[..4].try_into().expect("4")) as f64,
        "uint" | "uint32" => u32::from_le_bytes(b[..4].try_into().expect("4")) as f64,
        "int" | "int32" => i32::from_le_bytes(b[..4].try_into().expect("4")) as f64,
        "ushort" | "uint16" => u16::from_le_bytes(b[..2].try_into().expect("2")) as f64,
        "short" | "int16" => i16::from_le_bytes(b[..2].try_into().expect("2")) as f64,
        "char" | "int8" => b[0] as i8 as f64,
        _ => b[0] as f64,
    }
}

/// Reads a binary little-endian PLY's vertices: x, y, z and our label properties.
pub fn read_cloud(path: &Path) -> Result<Cloud, CloudError> {
    let v = Vertices::read(path)?;
    let (ox, oy, oz) = (v.field("x"), v.field("y"), v.field("z"));
    let (c1, c2, c3, ins, lab) = (
        v.field("class_l1"),
        v.field("class_l2"),
        v.field("class_l3"),
        v.field("instance"),
        v.field("label"),
    );
    let mut c = Cloud {
        path: path.display().to_string(),
        has_taxonomy: c1.is_some(),
        ..Default::default()
    };
    for i in 0..v.n {
        let r = v.record(i);
        let p = DVec3::new(get(r, &ox), get(r, &oy), get(r, &oz));
        if i == 0 {
            c.origin = p.round();
        }
        let q = p - c.origin;
        c.xyz.push([q.x as f32, q.y as f32, q.z as f32]);
        let l2 = if c2.is_some() {
            get(r, &c2)
        } else {
            get(r, &lab)
        };
        c.classes
            .push([get(r, &c1) as u16, l2 as u16, get(r, &c3) as u16]);
        c.instance.push(get(r, &ins) as u32);
    }
    Ok(c)
}

/// Reads every field of a PLY cloud (ours, with its `scalar_*` properties) into columns.
pub fn read_points(path: &Path) -> Result<crate::read::PointColumns, CloudError> {
    let v = Vertices::read(path)?;
    let f = |n: &str| v.field(n);
    let (x, y, z) = (f("x"), f("y"), f("z"));
    let (int, gps, c1, c2, c3, ins) = (
        f("intensity"),
        f("gps_time"),
        f("class_l1"),
        f("class_l2"),
        f("class_l3"),
        f("instance"),
    );
    let (range, inc, scan, line, sample, ret, lab) = (
        f("range"),
        f("incidence_angle"),
        f("scan"),
        f("line"),
        f("sample"),
        f("return_number"),
        f("label"),
    );
    let mut c = crate::read::PointColumns::default();
    for i in 0..v.n {
        let r = v.record(i);
        c.xyz.extend([get(r, &x), get(r, &y), get(r, &z)]);
        c.intensity.push(get(r, &int) as u16);
        c.gps_time.push(get(r, &gps));
        c.classification.push(get(r, &lab) as u8);
        c.class_l1.push(get(r, &c1) as u16);
        c.class_l2.push(get(r, &c2) as u16);
        c.class_l3.push(get(r, &c3) as u16);
        c.instance.push(get(r, &ins) as u32);
        c.range.push(get(r, &range) as f32);
        c.incidence.push(get(r, &inc) as f32);
        c.line.push(get(r, &line) as u32);
        c.sample.push(get(r, &sample) as u32);
        c.return_number.push(get(r, &ret) as u8);
        c.scan_id.push(get(r, &scan) as u16);
    }
    Ok(c)
}
