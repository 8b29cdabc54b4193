//! Reading LAS 1.2–1.4 and LAZ point clouds (ours with their extra bytes, or any other).

use crate::read::{bad, Cloud, CloudError};
use geom::DVec3;
use std::io::{Read, Seek};
use std::path::Path;

/// Reads a LAS or LAZ file (LAZ decompressed in parallel): coordinates, and the classes and
/// instance from bim2scan's extra bytes (else the LAS classification as L2).
pub fn read_cloud(path: &Path) -> Result<Cloud, CloudError> {
    let h = las::Reader::from_path(path)
        .map_err(|e| bad(path, e))?
        .header()
        .clone();
    let n = h.number_of_points() as usize;
    // Extra bytes layout from the VLR: per field, its offset and its width if it is an
    // integer (0 otherwise).
    let offsets: std::collections::HashMap<String, (usize, usize)> = extra_fields(&h)
        .into_iter()
        .map(|f| (f.name, (f.offset, f.int_width)))
        .collect();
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
    let t = h.transforms();
    let pf6 = h.point_format().to_u8().map_err(|e| bad(path, e))? >= 6;
    // x, y, z, classification and the extra bytes; intensity, times, angles and flags stay
    // compressed.
    let selection = laz::DecompressionSelection(
        laz::DecompressionSelection::XY_RETURNS_CHANNEL
            | laz::DecompressionSelection::Z
            | laz::DecompressionSelection::CLASSIFICATION
            | laz::DecompressionSelection::ALL_EXTRA_BYTES,
    );
    for_each_record(path, &h, selection, |rec| {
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
    })?;
    Ok(c)
}

/// The extra-bytes fields the header's Extra Bytes VLR declares (none without one).
fn extra_fields(h: &las::Header) -> Vec<super::DeclaredField> {
    h.vlrs()
        .iter()
        .find(|v| v.user_id == "LASF_Spec" && v.record_id == 4)
        .map(|v| super::declared_fields(&v.data))
        .unwrap_or_default()
}

/// Calls `f` with every raw point record of `path` (header `h`): LAZ decompressed in parallel
/// (laz's ParLasZipDecompressor, only the `selection` layers), LAS read as it is.
fn for_each_record(
    path: &Path,
    h: &las::Header,
    selection: laz::DecompressionSelection,
    mut f: impl FnMut(&[u8]),
) -> Result<(), CloudError> {
    let n = h.number_of_points() as usize;
    let mut file = std::fs::File::open(path).map_err(|e| bad(path, e))?;
    let mut head = [0u8; 100];
    file.read_exact(&mut head).map_err(|e| bad(path, e))?;
    let data_off = u32::from_le_bytes([head[96], head[97], head[98], head[99]]) as u64;
    file.seek(std::io::SeekFrom::Start(data_off))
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
            // Whole chunks, a multiple of the thread count per call: the decompressor works a
            // chunk per thread, so 5 chunks on 2 threads would leave one idle a third of the
            // time.
            let per_call = (vlr.chunk_size() as usize).clamp(1, 262_144) * threads * 4;
            let dec = laz::ParLasZipDecompressor::selective(
                std::io::BufReader::new(file),
                vlr,
                selection,
            )
            .map_err(|e| bad(path, e))?;
            (Records::Laz(Box::new(dec)), per_call)
        }
        None => (Records::Plain(file), 1 << 20),
    };
    let rl = h.point_format().len() as usize;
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
        buf.chunks_exact(rl).for_each(&mut f);
        left -= k;
    }
    Ok(())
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

/// Reads every field of a LAS/LAZ file into columns (the extra bytes bim2scan writes by their
/// declared names and scales).
pub fn read_points(path: &Path) -> Result<crate::read::PointColumns, CloudError> {
    let h = las::Reader::from_path(path)
        .map_err(|e| bad(path, e))?
        .header()
        .clone();
    let fields: std::collections::HashMap<String, super::DeclaredField> = extra_fields(&h)
        .into_iter()
        .map(|f| (f.name.clone(), f))
        .collect();
    let base = h.point_format().len() as usize - h.point_format().extra_bytes as usize;
    let pf6 = h.point_format().to_u8().map_err(|e| bad(path, e))? >= 6;
    let has_gps = pf6 || h.point_format().has_gps_time;
    let t = h.transforms();
    let mut c = crate::read::PointColumns::default();
    // Each field looked up once, not per point.
    let field = |name: &str| fields.get(name).filter(|f| f.int_width > 0).cloned();
    let [l1, l2, l3, inst, range, inc, line, sample] = [
        "class_l1",
        "class_l2",
        "class_l3",
        "instance",
        "range",
        "incidence_angle",
        "line",
        "sample",
    ]
    .map(field);
    let extra = |rec: &[u8], f: &Option<super::DeclaredField>| -> f64 {
        let Some(f) = f else {
            return 0.0;
        };
        let raw = rec
            .get(base + f.offset..base + f.offset + f.int_width)
            .map_or(0, |b| b.iter().rev().fold(0u64, |v, &x| v << 8 | x as u64));
        raw as f64 * f.scale.unwrap_or(1.0)
    };
    let all = laz::DecompressionSelection(u32::MAX);
    for_each_record(path, &h, all, |rec| {
        let i32at = |o: usize| i32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]);
        let u16at = |o: usize| u16::from_le_bytes([rec[o], rec[o + 1]]);
        c.xyz.extend([
            t.x.direct(i32at(0)),
            t.y.direct(i32at(4)),
            t.z.direct(i32at(8)),
        ]);
        c.intensity.push(u16at(12));
        let (ret, class, psid, gps) = if pf6 {
            (rec[14] & 0x0f, rec[16], u16at(20), 22)
        } else {
            (rec[14] & 0x07, rec[15] & 0x1f, u16at(18), 20)
        };
        c.return_number.push(ret);
        c.classification.push(class);
        c.scan_id.push(psid);
        c.gps_time.push(if has_gps {
            f64::from_le_bytes(rec[gps..gps + 8].try_into().expect("8 bytes"))
        } else {
            0.0
        });
        c.class_l1.push(extra(rec, &l1) as u16);
        c.class_l2.push(extra(rec, &l2) as u16);
        c.class_l3.push(extra(rec, &l3) as u16);
        c.instance.push(extra(rec, &inst) as u32);
        c.range.push(extra(rec, &range) as f32);
        c.incidence.push(extra(rec, &inc) as f32);
        c.line.push(extra(rec, &line) as u32);
        c.sample.push(extra(rec, &sample) as u32);
    })?;
    Ok(c)
}
