//! Reading E57 point clouds (cartesian; ours with the `bim2scan` label extension).

use crate::read::{bad, Cloud, CloudError};
use geom::DVec3;
use std::path::Path;

/// One point of an E57 file: world position, the scan's origin and every field we know
/// (0 where the file has none).
struct E57Point {
    world: DVec3,
    origin: DVec3,
    scan: u16,
    intensity: f64,
    row: f64,
    column: f64,
    time: f64,
    classes: [f64; 3],
    instance: f64,
}

/// Fields of a Data3D prototype, by position.
struct Fields {
    xyz: [usize; 3],
    intensity: Option<usize>,
    row: Option<usize>,
    column: Option<usize>,
    time: Option<usize>,
    invalid: Option<usize>,
    /// class_l1, class_l2, class_l3, instance of the `bim2scan` extension.
    ext: [Option<usize>; 4],
}

impl Fields {
    fn of(path: &Path, proto: &[e57::Record]) -> Result<Fields, CloudError> {
        let idx = |n: e57::RecordName| proto.iter().position(|rec| rec.name == n);
        let ext = |n: &str| {
            proto.iter().position(
                |rec| matches!(&rec.name, e57::RecordName::Unknown { name, .. } if name == n),
            )
        };
        let (Some(x), Some(y), Some(z)) = (
            idx(e57::RecordName::CartesianX),
            idx(e57::RecordName::CartesianY),
            idx(e57::RecordName::CartesianZ),
        ) else {
            return Err(bad(path, "only cartesian E57 point clouds are read"));
        };
        Ok(Fields {
            xyz: [x, y, z],
            intensity: idx(e57::RecordName::Intensity),
            row: idx(e57::RecordName::RowIndex),
            column: idx(e57::RecordName::ColumnIndex),
            time: idx(e57::RecordName::TimeStamp),
            invalid: idx(e57::RecordName::CartesianInvalidState),
            ext: [
                ext("class_l1"),
                ext("class_l2"),
                ext("class_l3"),
                ext("instance"),
            ],
        })
    }
}

/// A record value as a number (scaled integers scaled).
fn num(v: &e57::RecordValue, rec: &e57::Record) -> f64 {
    match v {
        e57::RecordValue::Single(x) => *x as f64,
        e57::RecordValue::Double(x) => *x,
        e57::RecordValue::Integer(x) => *x as f64,
        e57::RecordValue::ScaledInteger(x) => match rec.data_type {
            e57::RecordDataType::ScaledInteger { scale, offset, .. } => *x as f64 * scale + offset,
            _ => *x as f64,
        },
    }
}

/// The scan index of a Data3D: ours are described as `scan_NNN, …`; others count from 0.
fn scan_index(pc: &e57::PointCloud, k: usize) -> u16 {
    pc.description
        .as_deref()
        .and_then(|d| d.strip_prefix("scan_"))
        .and_then(|d| d.split(',').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(k as u16)
}

/// Calls `each` for every point of every Data3D in world coordinates (each scan's pose
/// applied); returns whether the `bim2scan` class extension was present.
fn for_each_point(path: &Path, mut each: impl FnMut(&E57Point)) -> Result<bool, CloudError> {
    let mut r = e57::E57Reader::from_file(path).map_err(|e| bad(path, e))?;
    let mut has_taxonomy = false;
    for (k, pc) in r.pointclouds().into_iter().enumerate() {
        let f = Fields::of(path, &pc.prototype)?;
        has_taxonomy = f.ext[..3].iter().all(|x| x.is_some());
        let (rot, origin) = match &pc.transform {
            Some(t) => (
                geom::DQuat::from_xyzw(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w),
                DVec3::new(t.translation.x, t.translation.y, t.translation.z),
            ),
            None => (geom::DQuat::IDENTITY, DVec3::ZERO),
        };
        let scan = scan_index(&pc, k);
        let proto = pc.prototype.clone();
        let rd = r.pointcloud_raw(&pc).map_err(|e| bad(path, e))?;
        for p in rd {
            let p = p.map_err(|e| bad(path, e))?;
            let g = |i: Option<usize>| i.map_or(0.0, |i| num(&p[i], &proto[i]));
            let local = DVec3::new(g(Some(f.xyz[0])), g(Some(f.xyz[1])), g(Some(f.xyz[2])));
            each(&E57Point {
                world: rot * local + origin,
                origin,
                scan,
                intensity: g(f.intensity),
                row: g(f.row),
                column: g(f.column),
                time: g(f.time),
                classes: [g(f.ext[0]), g(f.ext[1]), g(f.ext[2])],
                instance: g(f.ext[3]),
            });
        }
    }
    Ok(has_taxonomy)
}

/// Reads every Data3D of an E57 file as the scanner saw it: its pose, and per point the
/// position in the scanner's own frame, the intensity as stored (0–1) and the grid indices
/// where the file has them. Points whose `cartesianInvalidState` is not 0 are left out.
pub fn read_scans(path: &Path) -> Result<Vec<crate::read::ScannerScan>, CloudError> {
    let mut r = e57::E57Reader::from_file(path).map_err(|e| bad(path, e))?;
    let mut out = Vec::new();
    for (k, pc) in r.pointclouds().into_iter().enumerate() {
        let f = Fields::of(path, &pc.prototype)?;
        let (rotation, origin) = match &pc.transform {
            Some(t) => (
                geom::DQuat::from_xyzw(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w),
                DVec3::new(t.translation.x, t.translation.y, t.translation.z),
            ),
            None => (geom::DQuat::IDENTITY, DVec3::ZERO),
        };
        let mut scan = crate::read::ScannerScan {
            name: pc.name.clone().unwrap_or_else(|| format!("scan {k}")),
            origin,
            rotation,
            has_grid: f.row.is_some() && f.column.is_some(),
            has_intensity: f.intensity.is_some(),
            ..Default::default()
        };
        let proto = pc.prototype.clone();
        let rd = r.pointcloud_raw(&pc).map_err(|e| bad(path, e))?;
        for p in rd {
            let p = p.map_err(|e| bad(path, e))?;
            let g = |i: Option<usize>| i.map_or(0.0, |i| num(&p[i], &proto[i]));
            if g(f.invalid) != 0.0 {
                continue;
            }
            scan.local
                .push([g(Some(f.xyz[0])), g(Some(f.xyz[1])), g(Some(f.xyz[2]))]);
            scan.intensity.push(g(f.intensity) as f32);
            scan.row.push(g(f.row) as i64);
            scan.column.push(g(f.column) as i64);
        }
        out.push(scan);
    }
    Ok(out)
}

/// Reads every Data3D of an E57 file in world coordinates (each scan's pose applied), with
/// the `bim2scan` extension's labels when present.
pub fn read_cloud(path: &Path) -> Result<Cloud, CloudError> {
    let mut c = Cloud {
        path: path.display().to_string(),
        ..Default::default()
    };
    let mut first = true;
    c.has_taxonomy = for_each_point(path, |p| {
        if first {
            c.origin = p.world.round();
            first = false;
        }
        let q = p.world - c.origin;
        c.xyz.push([q.x as f32, q.y as f32, q.z as f32]);
        c.classes.push([
            p.classes[0] as u16,
            p.classes[1] as u16,
            p.classes[2] as u16,
        ]);
        c.instance.push(p.instance as u32);
    })?;
    Ok(c)
}

/// Reads every field an E57 file carries into columns: intensity (0–1 scaled to 0–65535), row
/// index (our sample), column index (our line), time stamp, the `bim2scan` labels, the scan
/// index, and the range as the distance from the scan's origin. Return number and incidence
/// are not stored in E57 (0).
pub fn read_points(path: &Path) -> Result<crate::read::PointColumns, CloudError> {
    let mut c = crate::read::PointColumns::default();
    for_each_point(path, |p| {
        c.xyz.extend_from_slice(&p.world.to_array());
        c.intensity
            .push((p.intensity * 65535.0).round().clamp(0.0, 65535.0) as u16);
        c.gps_time.push(p.time);
        c.classification.push(0);
        c.class_l1.push(p.classes[0] as u16);
        c.class_l2.push(p.classes[1] as u16);
        c.class_l3.push(p.classes[2] as u16);
        c.instance.push(p.instance as u32);
        c.range.push((p.world - p.origin).length() as f32);
        c.incidence.push(0.0);
        c.line.push(p.column as u32);
        c.sample.push(p.row as u32);
        c.return_number.push(0);
        c.scan_id.push(p.scan);
    })?;
    Ok(c)
}
