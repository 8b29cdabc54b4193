//! Reading binary little-endian PLY clouds (ours, or any with x y z vertices).

use crate::read::{bad, Cloud, CloudError};
use geom::DVec3;
use std::path::Path;

/// Reads a binary little-endian PLY's vertices: x, y, z and our label properties.
pub fn read_cloud(path: &Path) -> Result<Cloud, CloudError> {
    let bytes = std::fs::read(path).map_err(|e| bad(path, e))?;
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .ok_or_else(|| bad(path, "no end_header"))?
        + 11;
    let head = String::from_utf8_lossy(&bytes[..end]).to_string();
    if !head.contains("binary_little_endian") {
        return Err(bad(path, "only binary little-endian PLY is read"));
    }
    let mut n = 0usize;
    let mut props: Vec<(String, usize)> = vec![];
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
                props.push((format!("{ty}:{name}"), sz));
            }
            _ => {}
        }
    }
    let rec: usize = props.iter().map(|p| p.1).sum();
    if bytes.len() < end + n * rec {
        return Err(bad(path, "file is shorter than its header says"));
    }
    let off = |name: &str| -> Option<(usize, String)> {
        let mut o = 0;
        for (p, s) in &props {
            let (ty, nm) = p.split_once(':').expect("ty:name");
            if nm == name || nm.strip_prefix("scalar_") == Some(name) {
                return Some((o, ty.to_string()));
            }
            o += s;
        }
        None
    };
    let get = |r: &[u8], o: &Option<(usize, String)>| -> f64 {
        let Some((o, ty)) = o else { return 0.0 };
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
    };
    let (ox, oy, oz) = (off("x"), off("y"), off("z"));
    let (c1, c2, c3, ins, lab) = (
        off("class_l1"),
        off("class_l2"),
        off("class_l3"),
        off("instance"),
        off("label"),
    );
    let mut c = Cloud {
        path: path.display().to_string(),
        has_taxonomy: c1.is_some(),
        ..Default::default()
    };
    for i in 0..n {
        let r = &bytes[end + i * rec..end + (i + 1) * rec];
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
