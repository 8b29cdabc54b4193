//! E57 writer: one Data3D per scan, points in the scanner's own frame (as scanners store them)
//! with the scan pose (position + heading) as the Data3D transform; cartesian XYZ, intensity
//! (0–1), row/column index (sample/line of the scan pattern), time stamp, and the labels as the
//! documented extension `bim2scan` (`bim2scan:class_l1`, `class_l2`, `class_l3`, `instance`).
//!
//! Points are spooled to a temporary file while the scan runs (memory stays flat) and the E57
//! is assembled on `finish`, under a temporary name, then renamed.

use crate::{IoError, PointSink, ScanPoint, SinkSummary};
use e57::{
    Extension, Quaternion, Record, RecordDataType, RecordName, RecordValue, Transform, Translation,
};
use geom::DVec3;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

/// Namespace and URL of the label extension.
pub const EXTENSION: (&str, &str) = (
    "bim2scan",
    "https://github.com/bim2scan/bim2scan/blob/main/README.md#e57-extension",
);

/// GPS seconds (since 1980-01-06, no leap seconds) of a Unix time: the leap seconds
/// announced since 1980 added.
fn gps_time(unix: i64) -> f64 {
    // Unix times at which a leap second had been inserted (1981-07-01 … 2017-01-01).
    const LEAPS: [i64; 18] = [
        362_793_600,
        394_329_600,
        425_865_600,
        489_024_000,
        567_993_600,
        631_152_000,
        662_688_000,
        709_948_800,
        741_484_800,
        773_020_800,
        820_454_400,
        867_715_200,
        915_148_800,
        1_136_073_600,
        1_230_768_000,
        1_341_100_800,
        1_435_708_800,
        1_483_228_800,
    ];
    let leaps = LEAPS.iter().filter(|&&t| unix >= t).count() as i64;
    (unix - 315_964_800 + leaps) as f64
}

const REC: usize = 8 * 3 + 2 + 4 + 4 + 8 + 6 + 4 + 2;

/// Streaming E57 writer.
pub struct E57Writer {
    dest: PathBuf,
    spool_path: PathBuf,
    spool: Option<BufWriter<File>>,
    pose: Option<(DVec3, f64)>,
    count: u64,
    scans: std::collections::BTreeSet<u16>,
    meta: std::sync::Arc<crate::meta::FileMeta>,
}

impl E57Writer {
    /// Creates the writer. `pose` = (scanner position, heading in degrees) for a single-scan
    /// file (points stored in the scanner frame); `None` stores world coordinates with one Data3D
    /// per scan index (merged clouds).
    pub fn create(path: &Path, pose: Option<(DVec3, f64)>) -> Result<Self, IoError> {
        Self::create_with(path, pose, Default::default())
    }

    /// As [`E57Writer::create`], with the file's metadata: GUIDs derived from the survey's
    /// identity, Data3D names from the scan positions, sensor fields, CRS and creation date.
    pub fn create_with(
        path: &Path,
        pose: Option<(DVec3, f64)>,
        meta: std::sync::Arc<crate::meta::FileMeta>,
    ) -> Result<Self, IoError> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_else(|| "out.e57".into());
        let spool_path = path.with_file_name(format!(".{name}.{}.spool", std::process::id()));
        let f = File::create(&spool_path).map_err(|e| IoError::Write {
            path: path.into(),
            source: e,
        })?;
        Ok(E57Writer {
            dest: path.into(),
            spool_path,
            spool: Some(BufWriter::with_capacity(1 << 20, f)),
            pose,
            count: 0,
            scans: Default::default(),
            meta,
        })
    }

    fn err(&self, e: impl std::fmt::Display) -> IoError {
        IoError::Write {
            path: self.dest.clone(),
            source: std::io::Error::other(e.to_string()),
        }
    }
}

impl Drop for E57Writer {
    fn drop(&mut self) {
        self.spool = None;
        let _ = std::fs::remove_file(&self.spool_path);
    }
}

impl PointSink for E57Writer {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        let (o, h) = self.pose.unwrap_or((DVec3::ZERO, 0.0));
        let (s, c) = (-h.to_radians()).sin_cos();
        let mut buf = Vec::with_capacity(points.len() * REC);
        for p in points {
            let d = p.position - o;
            let local = DVec3::new(c * d.x - s * d.y, s * d.x + c * d.y, d.z);
            for v in local.to_array() {
                buf.extend_from_slice(&v.to_le_bytes());
            }
            buf.extend_from_slice(&p.intensity.to_le_bytes());
            buf.extend_from_slice(&p.sample.to_le_bytes());
            buf.extend_from_slice(&p.line.to_le_bytes());
            buf.extend_from_slice(&p.gps_time.to_le_bytes());
            for k in p.classes {
                buf.extend_from_slice(&k.to_le_bytes());
            }
            buf.extend_from_slice(&p.instance.to_le_bytes());
            buf.extend_from_slice(&p.scan.to_le_bytes());
            self.scans.insert(p.scan);
        }
        self.count += points.len() as u64;
        let r = self
            .spool
            .as_mut()
            .expect("open until finish")
            .write_all(&buf);
        r.map_err(|e| IoError::Write {
            path: self.dest.clone(),
            source: e,
        })
    }

    fn finish(mut self: Box<Self>) -> Result<SinkSummary, IoError> {
        let spool = self.spool.take().expect("open until finish");
        spool
            .into_inner()
            .map_err(|e| self.err(e))?
            .sync_all()
            .map_err(|e| self.err(e))?;
        let name = self
            .dest
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let tmp = self
            .dest
            .with_file_name(format!(".{name}.{}.tmp", std::process::id()));
        let r = (|| -> Result<(), IoError> {
            let file_guid = self.meta.uuid(&format!("e57 file {name}"));
            let mut w = e57::E57Writer::from_file(&tmp, &file_guid).map_err(|e| self.err(e))?;
            w.set_coordinate_metadata(Some(self.meta.crs.wkt()));
            let created = gps_time(self.meta.created.unix_seconds());
            w.set_creation(Some(e57::DateTime {
                gps_time: created,
                atomic_reference: false,
            }));
            w.register_extension(Extension::new(EXTENSION.0, EXTENSION.1))
                .map_err(|e| self.err(e))?;
            let proto = prototype();
            let scans: Vec<u16> = if self.scans.is_empty() {
                vec![0]
            } else {
                self.scans.iter().copied().collect()
            };
            for (k, scan) in scans.iter().enumerate() {
                let guid = self.meta.uuid(&format!("e57 {name} scan {scan} part {k}"));
                let mut pc = w
                    .add_pointcloud(&guid, proto.clone())
                    .map_err(|e| self.err(e))?;
                pc.set_name(Some(self.meta.scan_name(*scan as usize)));
                pc.set_description(Some(format!("scan_{scan:03}, simulated by bim2scan")));
                let sensor = &self.meta.sensor;
                let some = |s: &str| (!s.is_empty()).then(|| s.to_string());
                pc.set_sensor_vendor(some(&sensor.vendor));
                pc.set_sensor_model(some(&sensor.model));
                pc.set_sensor_serial(some(&sensor.serial));
                pc.set_sensor_sw_version(Some(format!("bim2scan {}", env!("CARGO_PKG_VERSION"))));
                pc.set_acquisition_start(Some(e57::DateTime {
                    gps_time: created,
                    atomic_reference: false,
                }));
                if let Some((o, h)) = self.pose {
                    let half = h.to_radians() / 2.0;
                    pc.set_transform(Some(Transform {
                        rotation: Quaternion {
                            w: half.cos(),
                            x: 0.0,
                            y: 0.0,
                            z: half.sin(),
                        },
                        translation: Translation {
                            x: o.x,
                            y: o.y,
                            z: o.z,
                        },
                    }));
                }
                let mut rd = BufReader::with_capacity(
                    1 << 20,
                    File::open(&self.spool_path).map_err(|e| self.err(e))?,
                );
                let mut rec = [0u8; REC];
                for _ in 0..self.count {
                    rd.read_exact(&mut rec).map_err(|e| self.err(e))?;
                    if u16::from_le_bytes([rec[REC - 2], rec[REC - 1]]) != *scan
                        && self.scans.len() > 1
                    {
                        continue;
                    }
                    pc.add_point(spooled_values(&rec))
                        .map_err(|e| self.err(e))?;
                }
                pc.finalize().map_err(|e| self.err(e))?;
            }
            w.finalize().map_err(|e| self.err(e))?;
            Ok(())
        })();
        if let Err(e) = r {
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
        std::fs::rename(&tmp, &self.dest).map_err(|e| IoError::Write {
            path: self.dest.clone(),
            source: e,
        })?;
        Ok(SinkSummary {
            path: self.dest.clone(),
            points: self.count,
            parts: vec![],
            class: None,
        })
    }
}

/// The Data3D prototype: cartesian x/y/z (f64), intensity, row/column index, time stamp and
/// the `bim2scan` extension's class and instance fields.
fn prototype() -> Vec<Record> {
    let int = |n: &str, max: i64| Record {
        name: RecordName::Unknown {
            namespace: EXTENSION.0.into(),
            name: n.into(),
        },
        data_type: RecordDataType::Integer { min: 0, max },
    };
    vec![
        Record {
            name: RecordName::CartesianX,
            data_type: RecordDataType::Double {
                min: None,
                max: None,
            },
        },
        Record {
            name: RecordName::CartesianY,
            data_type: RecordDataType::Double {
                min: None,
                max: None,
            },
        },
        Record {
            name: RecordName::CartesianZ,
            data_type: RecordDataType::Double {
                min: None,
                max: None,
            },
        },
        Record {
            name: RecordName::Intensity,
            data_type: RecordDataType::Single {
                min: Some(0.0),
                max: Some(1.0),
            },
        },
        Record {
            name: RecordName::RowIndex,
            data_type: RecordDataType::Integer {
                min: 0,
                max: u32::MAX as i64,
            },
        },
        Record {
            name: RecordName::ColumnIndex,
            data_type: RecordDataType::Integer {
                min: 0,
                max: u32::MAX as i64,
            },
        },
        Record {
            name: RecordName::TimeStamp,
            data_type: RecordDataType::Double {
                min: None,
                max: None,
            },
        },
        int("class_l1", 65535),
        int("class_l2", 65535),
        int("class_l3", 65535),
        int("instance", u32::MAX as i64),
    ]
}

/// The E57 values of one spooled record (layout of the spool: x, y, z f64; intensity u16; row,
/// column u32; time f64; classes 3 × u16; instance u32; scan u16).
fn spooled_values(rec: &[u8; REC]) -> Vec<RecordValue> {
    let f64at = |o: usize| f64::from_le_bytes(rec[o..o + 8].try_into().expect("8 bytes"));
    let u16at = |o: usize| u16::from_le_bytes([rec[o], rec[o + 1]]);
    let u32at = |o: usize| u32::from_le_bytes(rec[o..o + 4].try_into().expect("4 bytes"));
    vec![
        RecordValue::Double(f64at(0)),
        RecordValue::Double(f64at(8)),
        RecordValue::Double(f64at(16)),
        RecordValue::Single(u16at(24) as f32 / 65535.0),
        RecordValue::Integer(u32at(26) as i64),
        RecordValue::Integer(u32at(30) as i64),
        RecordValue::Double(f64at(34)),
        RecordValue::Integer(u16at(42) as i64),
        RecordValue::Integer(u16at(44) as i64),
        RecordValue::Integer(u16at(46) as i64),
        RecordValue::Integer(u32at(48) as i64),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn e57_roundtrip_pose_and_fields() {
        let dir = std::env::temp_dir().join(format!("e57-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.e57");
        let pose = (DVec3::new(100.0, 200.0, 1.5), 90.0);
        let mut w: Box<dyn PointSink> = Box::new(E57Writer::create(&path, Some(pose)).unwrap());
        let pts: Vec<ScanPoint> = (0..1000u32)
            .map(|i| ScanPoint {
                position: pose.0 + DVec3::new(i as f64 * 0.01, 2.0, 0.5),
                intensity: 65535,
                classes: [1, 20 + (i % 3) as u16, 200],
                instance: i,
                line: i / 10,
                sample: i % 10,
                gps_time: i as f64,
                ..Default::default()
            })
            .collect();
        w.write(&pts).unwrap();
        w.finish().unwrap();
        let mut r = e57::E57Reader::from_file(&path).unwrap();
        let pcs = r.pointclouds();
        assert_eq!(pcs.len(), 1);
        assert_eq!(pcs[0].records, 1000);
        let t = pcs[0].transform.clone().expect("pose");
        assert!(
            (t.translation.x - 100.0).abs() < 1e-12
                && (t.rotation.z - (45f64).to_radians().sin()).abs() < 1e-12
        );
        let mut reader = r.pointcloud_simple(&pcs[0]).unwrap();
        reader.apply_pose(true);
        let mut n = 0;
        for (i, p) in reader.enumerate() {
            let p = p.unwrap();
            if let e57::CartesianCoordinate::Valid { x, y, z } = p.cartesian {
                let w = pts[i].position;
                assert!(
                    (x - w.x).abs() < 1e-9 && (y - w.y).abs() < 1e-9 && (z - w.z).abs() < 1e-9,
                    "{x} {y} {z} vs {w:?}"
                );
            } else {
                panic!("invalid point");
            }
            n += 1;
        }
        assert_eq!(n, 1000);
        let raw = e57::E57Reader::from_file(&path).unwrap();
        let pc = raw.pointclouds()[0].clone();
        let names: Vec<String> = pc
            .prototype
            .iter()
            .map(|r| format!("{:?}", r.name))
            .collect();
        assert!(names.iter().any(|n| n.contains("class_l2")), "{names:?}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
