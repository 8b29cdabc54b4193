//! Reading point clouds (LAS written by bim2scan or others; our PLY and XYZ).

use geom::DVec3;
use std::io::{Read, Seek};
use std::path::Path;

/// A cloud in memory: f32 coordinates relative to `origin`, plus labels.
#[derive(Clone, Debug, Default)]
pub struct Cloud {
    /// Path read.
    pub path: String,
    /// Local origin (world).
    pub origin: DVec3,
    /// Coordinates relative to `origin`.
    pub xyz: Vec<[f32; 3]>,
    /// Classes (L1, L2, L3); zeros when the file has none.
    pub classes: Vec<[u16; 3]>,
    /// Instance ids; zeros when the file has none.
    pub instance: Vec<u32>,
    /// True when the file carried bim2scan's class_l1..3 extra bytes (else `classes[1]` = LAS classification).
    pub has_taxonomy: bool,
}

impl Cloud {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.xyz.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.xyz.is_empty()
    }
    /// World position of point `i`.
    pub fn world(&self, i: usize) -> DVec3 {
        let p = self.xyz[i];
        self.origin + DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
    }
}

/// Errors reading clouds.
#[derive(Debug, thiserror::Error)]
pub enum CloudError {
    /// Unreadable or malformed.
    #[error("{path}: {message}")]
    Bad {
        /// File.
        path: String,
        /// What is wrong.
        message: String,
    },
}

fn bad(path: &Path, m: impl std::fmt::Display) -> CloudError {
    CloudError::Bad {
        path: path.display().to_string(),
        message: m.to_string(),
    }
}

/// Reads a cloud by extension: .las/.laz, .ply (binary little endian, ours or any with x y z), .xyz/.txt.
pub fn read_cloud(path: &Path) -> Result<Cloud, CloudError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "las" | "laz" => read_las(path),
        "ply" => read_ply(path),
        "xyz" | "txt" => read_xyz(path),
        "e57" => read_e57(path),
        _ => Err(bad(
            path,
            format!("unsupported cloud format '{ext}' (las, laz, ply, xyz, e57)"),
        )),
    }
}

fn read_las(path: &Path) -> Result<Cloud, CloudError> {
    let h = las::Reader::from_path(path)
        .map_err(|e| bad(path, e))?
        .header()
        .clone();
    let n = h.number_of_points() as usize;
    // Extra bytes layout from the VLR: per field, its offset and its width if it is an
    // integer (LAS data types 1–8; 0 otherwise).
    let mut offsets: std::collections::HashMap<String, (usize, usize)> = Default::default();
    if let Some(v) = h
        .vlrs()
        .iter()
        .find(|v| v.user_id == "LASF_Spec" && v.record_id == 4)
    {
        let mut off = 0usize;
        for rec in v.data.chunks_exact(192) {
            let ty = rec[2];
            let name = String::from_utf8_lossy(&rec[4..36])
                .trim_end_matches('\0')
                .to_string();
            let size = match ty {
                1 | 2 => 1,
                3 | 4 => 2,
                5 | 6 | 9 => 4,
                7 | 8 | 10 => 8,
                0 => rec[3] as usize,
                _ => 0,
            };
            let int_width = if (1..=8).contains(&ty) { size } else { 0 };
            offsets.insert(name, (off, int_width));
            off += size;
        }
    }
    let base = h.point_format().len() as usize - h.point_format().extra_bytes as usize;
    let origin = {
        let b = h.bounds();
        DVec3::new(
            ((b.min.x + b.max.x) / 2.0).round(),
            ((b.min.y + b.max.y) / 2.0).round(),
            ((b.min.z + b.max.z) / 2.0).round(),
        )
    };
    let mut c = Cloud {
        path: path.display().to_string(),
        origin,
        ..Default::default()
    };
    c.xyz.reserve(n);
    c.classes.reserve(n);
    c.instance.reserve(n);
    let cl = ["class_l1", "class_l2", "class_l3"].map(|k| offsets.get(k).copied());
    let inst = offsets.get("instance").copied();
    c.has_taxonomy = cl.iter().all(|x| x.is_some());
    // Raw records, parsed here: LAZ decompressed in parallel (laz's ParLasZipDecompressor,
    // only the layers the cloud keeps), LAS read as it is.
    let mut f = std::fs::File::open(path).map_err(|e| bad(path, e))?;
    let mut head = [0u8; 100];
    f.read_exact(&mut head).map_err(|e| bad(path, e))?;
    let data_off = u32::from_le_bytes([head[96], head[97], head[98], head[99]]) as u64;
    f.seek(std::io::SeekFrom::Start(data_off))
        .map_err(|e| bad(path, e))?;
    let laz_vlr = h
        .vlrs()
        .iter()
        .find(|v| v.user_id == laz::LazVlr::USER_ID && v.record_id == laz::LazVlr::RECORD_ID);
    enum Records {
        Laz(Box<laz::ParLasZipDecompressor<std::io::BufReader<std::fs::File>>>),
        Plain(std::fs::File),
    }
    let threads = rayon::current_num_threads().max(1);
    let (mut src, per_call) = match laz_vlr {
        Some(v) => {
            let vlr = laz::LazVlr::read_from(v.data.as_slice()).map_err(|e| bad(path, e))?;
            // x, y, z, classification and the extra bytes; intensity, times, angles and
            // flags stay compressed.
            let selection = laz::DecompressionSelection(
                laz::DecompressionSelection::XY_RETURNS_CHANNEL
                    | laz::DecompressionSelection::Z
                    | laz::DecompressionSelection::CLASSIFICATION
                    | laz::DecompressionSelection::ALL_EXTRA_BYTES,
            );
            // Whole chunks, a multiple of the thread count per call: the decompressor works a
            // chunk per thread, so 5 chunks on 2 threads would leave one idle a third of the
            // time.
            let per_call = (vlr.chunk_size() as usize).clamp(1, 262_144) * threads * 4;
            let dec =
                laz::ParLasZipDecompressor::selective(std::io::BufReader::new(f), vlr, selection)
                    .map_err(|e| bad(path, e))?;
            (Records::Laz(Box::new(dec)), per_call)
        }
        None => (Records::Plain(f), 1 << 20),
    };
    let rl = h.point_format().len() as usize;
    let t = h.transforms();
    let pf6 = h.point_format().to_u8().map_err(|e| bad(path, e))? >= 6;
    let mut left = n;
    let mut buf = vec![];
    while left > 0 {
        let k = left.min(per_call);
        buf.resize(k * rl, 0);
        match &mut src {
            Records::Laz(dec) => dec.decompress_many(&mut buf).map_err(|e| bad(path, e))?,
            Records::Plain(f) => f
                .read_exact(&mut buf)
                .map_err(|e| bad(path, format!("point records end early: {e}")))?,
        }
        for rec in buf.chunks_exact(rl) {
            let i32at = |o: usize| i32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]);
            let x = t.x.direct(i32at(0));
            let y = t.y.direct(i32at(4));
            let z = t.z.direct(i32at(8));
            let cls = if pf6 { rec[16] } else { rec[15] & 0x1f };
            push_point(
                &mut c,
                origin,
                [x, y, z],
                &rec[base.min(rec.len())..],
                cl,
                inst,
                cls,
            );
        }
        left -= k;
    }
    Ok(c)
}

fn push_point(
    c: &mut Cloud,
    origin: DVec3,
    p: [f64; 3],
    eb: &[u8],
    cl: [Option<(usize, usize)>; 3],
    inst: Option<(usize, usize)>,
    las_class: u8,
) {
    c.xyz.push([
        (p[0] - origin.x) as f32,
        (p[1] - origin.y) as f32,
        (p[2] - origin.z) as f32,
    ]);
    // An integer extra-bytes field (offset, width) as its VLR declares; 0 if absent or not
    // an integer.
    let int_at = |o: Option<(usize, usize)>| -> u64 {
        let Some((off, n)) = o.filter(|&(_, n)| n > 0) else {
            return 0;
        };
        eb.get(off..off + n)
            .map(|b| b.iter().rev().fold(0u64, |v, &x| v << 8 | x as u64))
            .unwrap_or(0)
    };
    if c.has_taxonomy {
        c.classes.push([
            int_at(cl[0]) as u16,
            int_at(cl[1]) as u16,
            int_at(cl[2]) as u16,
        ]);
    } else {
        c.classes.push([0, las_class as u16, 0]);
    }
    c.instance.push(int_at(inst) as u32);
}

fn read_e57(path: &Path) -> Result<Cloud, CloudError> {
    let mut r = e57::E57Reader::from_file(path).map_err(|e| bad(path, e))?;
    let mut c = Cloud {
        path: path.display().to_string(),
        ..Default::default()
    };
    let mut first = true;
    for pc in r.pointclouds() {
        let ext: Vec<Option<usize>> = ["class_l1", "class_l2", "class_l3", "instance"]
            .iter()
            .map(|n| {
                pc.prototype.iter().position(
                    |rec| matches!(&rec.name, e57::RecordName::Unknown { name, .. } if name == n),
                )
            })
            .collect();
        c.has_taxonomy = ext[..3].iter().all(|x| x.is_some());
        let idx = |n: e57::RecordName| pc.prototype.iter().position(|rec| rec.name == n);
        let (ix, iy, iz) = (
            idx(e57::RecordName::CartesianX),
            idx(e57::RecordName::CartesianY),
            idx(e57::RecordName::CartesianZ),
        );
        let (Some(ix), Some(iy), Some(iz)) = (ix, iy, iz) else {
            return Err(bad(path, "only cartesian E57 point clouds are read"));
        };
        let t = pc.transform.clone();
        let mut rd = r.pointcloud_raw(&pc).map_err(|e| bad(path, e))?;
        let num = |v: &e57::RecordValue, rec: &e57::Record| -> f64 {
            match v {
                e57::RecordValue::Single(x) => *x as f64,
                e57::RecordValue::Double(x) => *x,
                e57::RecordValue::Integer(x) => *x as f64,
                e57::RecordValue::ScaledInteger(x) => match rec.data_type {
                    e57::RecordDataType::ScaledInteger { scale, offset, .. } => {
                        *x as f64 * scale + offset
                    }
                    _ => *x as f64,
                },
            }
        };
        for p in rd.by_ref() {
            let p = p.map_err(|e| bad(path, e))?;
            let mut w = DVec3::new(
                num(&p[ix], &pc.prototype[ix]),
                num(&p[iy], &pc.prototype[iy]),
                num(&p[iz], &pc.prototype[iz]),
            );
            if let Some(t) = &t {
                let q =
                    geom::DQuat::from_xyzw(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w);
                w = q * w + DVec3::new(t.translation.x, t.translation.y, t.translation.z);
            }
            if first {
                c.origin = w.round();
                first = false;
            }
            let q = w - c.origin;
            c.xyz.push([q.x as f32, q.y as f32, q.z as f32]);
            let g = |k: usize| ext[k].map(|i| num(&p[i], &pc.prototype[i])).unwrap_or(0.0);
            c.classes.push([g(0) as u16, g(1) as u16, g(2) as u16]);
            c.instance.push(g(3) as u32);
        }
    }
    Ok(c)
}

fn read_xyz(path: &Path) -> Result<Cloud, CloudError> {
    let text = std::fs::read_to_string(path).map_err(|e| bad(path, e))?;
    let mut c = Cloud {
        path: path.display().to_string(),
        ..Default::default()
    };
    let mut header: Vec<String> = vec![];
    let mut first = true;
    for (ln, line) in text.lines().enumerate() {
        let t: Vec<&str> = line.split_whitespace().collect();
        if t.is_empty() || line.starts_with('#') || line.starts_with("//") {
            continue;
        }
        let nums: Option<Vec<f64>> = t.iter().map(|v| v.parse().ok()).collect();
        let Some(v) = nums else {
            if first {
                header = t.iter().map(|s| s.to_string()).collect();
                first = false;
                continue;
            }
            return Err(bad(path, format!("line {}: not numbers", ln + 1)));
        };
        first = false;
        if v.len() < 3 {
            return Err(bad(path, format!("line {}: needs x y z", ln + 1)));
        }
        if c.xyz.is_empty() {
            c.origin = DVec3::new(v[0].round(), v[1].round(), v[2].round());
        }
        c.xyz.push([
            (v[0] - c.origin.x) as f32,
            (v[1] - c.origin.y) as f32,
            (v[2] - c.origin.z) as f32,
        ]);
        let col = |name: &str| {
            header
                .iter()
                .position(|h| h == name)
                .and_then(|i| v.get(i))
                .map(|x| *x as u32)
                .unwrap_or(0)
        };
        c.classes.push([
            col("class_l1") as u16,
            if header.is_empty() {
                0
            } else {
                col("class_l2").max(if header.iter().any(|h| h == "class_l2") {
                    0
                } else {
                    col("label")
                }) as u16
            },
            col("class_l3") as u16,
        ]);
        c.instance.push(col("instance"));
    }
    c.has_taxonomy = header.iter().any(|h| h == "class_l1");
    Ok(c)
}

fn read_ply(path: &Path) -> Result<Cloud, CloudError> {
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
            if nm == name {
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
