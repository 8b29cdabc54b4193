//! CSV, for spreadsheets and `pandas.read_csv`: a header row naming every field of
//! [`ScanPoint`], then one point per row; the writer and the reader side by side.

use crate::read::{bad, Cloud, CloudError};
use crate::{AtomicFile, IoError, PointSink, ScanPoint, SinkSummary};
use geom::DVec3;
use std::fmt::Write as _;
use std::path::Path;

/// The header row.
pub const HEADER: &str = "x,y,z,intensity,gps_time,label,class_l1,class_l2,class_l3,instance,range,incidence_angle,scan_angle,scan,line,sample,return_number,number_of_returns\n";

/// Streaming CSV writer.
pub struct CsvWriter {
    file: AtomicFile,
    count: u64,
    buf: String,
}

impl CsvWriter {
    /// Creates the file and writes the header row.
    pub fn create(path: &Path) -> Result<Self, IoError> {
        let mut file = AtomicFile::create(path)?;
        file.write_all(HEADER.as_bytes())?;
        Ok(CsvWriter {
            file,
            count: 0,
            buf: String::with_capacity(1 << 20),
        })
    }
}

impl PointSink for CsvWriter {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        self.buf.clear();
        for p in points {
            let _ = writeln!(
                self.buf,
                "{:.5},{:.5},{:.5},{},{:.9},{},{},{},{},{},{:.4},{:.2},{:.3},{},{},{},{},{}",
                p.position.x,
                p.position.y,
                p.position.z,
                p.intensity,
                p.gps_time,
                p.label,
                p.classes[0],
                p.classes[1],
                p.classes[2],
                p.instance,
                p.range,
                p.incidence_deg,
                p.elevation_deg,
                p.scan,
                p.line,
                p.sample,
                p.return_number,
                p.returns
            );
        }
        self.count += points.len() as u64;
        self.file.write_all(self.buf.as_bytes())
    }
    fn finish(self: Box<Self>) -> Result<SinkSummary, IoError> {
        let path = self.file.dest().to_owned();
        let points = self.count;
        self.file.commit()?;
        Ok(SinkSummary {
            path,
            points,
            ..SinkSummary::default()
        })
    }
}

/// Reads a CSV cloud with a header row: `x`, `y`, `z` and, when present, the label columns.
pub fn read_cloud(path: &Path) -> Result<Cloud, CloudError> {
    let text = std::fs::read_to_string(path).map_err(|e| bad(path, e))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, head) = lines.next().ok_or_else(|| bad(path, "empty file"))?;
    let names: Vec<&str> = head.split(',').map(str::trim).collect();
    let col = |n: &str| names.iter().position(|h| *h == n);
    let (Some(ix), Some(iy), Some(iz)) = (col("x"), col("y"), col("z")) else {
        return Err(bad(path, "line 1: the header row needs x, y and z columns"));
    };
    let labels = [
        col("class_l1"),
        col("class_l2"),
        col("class_l3"),
        col("instance"),
    ];
    let mut c = Cloud {
        path: path.display().to_string(),
        has_taxonomy: labels[..3].iter().all(Option::is_some),
        ..Default::default()
    };
    for (ln, line) in lines {
        let v: Vec<&str> = line.split(',').map(str::trim).collect();
        let num = |i: usize| -> Result<f64, CloudError> {
            v.get(i).and_then(|s| s.parse::<f64>().ok()).ok_or_else(|| {
                bad(
                    path,
                    format!("line {}: column {} is not a number", ln + 1, i + 1),
                )
            })
        };
        let p = DVec3::new(num(ix)?, num(iy)?, num(iz)?);
        if c.xyz.is_empty() {
            c.origin = p.round();
        }
        let q = p - c.origin;
        c.xyz.push([q.x as f32, q.y as f32, q.z as f32]);
        let label = |k: usize| labels[k].map(&num).transpose().map(|x| x.unwrap_or(0.0));
        c.classes
            .push([label(0)? as u16, label(1)? as u16, label(2)? as u16]);
        c.instance.push(label(3)? as u32);
    }
    Ok(c)
}
