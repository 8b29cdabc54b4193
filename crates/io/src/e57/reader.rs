//! Reading E57 point clouds (cartesian; ours with the `bim2scan` label extension).

use crate::read::{bad, Cloud, CloudError};
use geom::DVec3;
use std::path::Path;

/// Reads every Data3D of an E57 file in world coordinates (each scan's pose applied), with
/// the `bim2scan` extension's labels when present.
pub fn read_cloud(path: &Path) -> Result<Cloud, CloudError> {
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
