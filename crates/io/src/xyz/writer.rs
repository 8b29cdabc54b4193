//! ASCII XYZ writer: `x y z intensity label instance class_l1 class_l2 class_l3` per point, no
//! header line; the column names go into the `.columns.json` sidecar. The integer columns end
//! in `.0` (see [`super`]).

use crate::{AtomicFile, IoError, PointSink, ScanPoint, SinkSummary};
use std::fmt::Write as _;
use std::path::Path;

/// Streaming XYZ writer.
pub struct XyzWriter {
    file: AtomicFile,
    count: u64,
    buf: String,
}

impl XyzWriter {
    /// Creates the file.
    pub fn create(path: &Path) -> Result<Self, IoError> {
        let file = AtomicFile::create(path)?;
        Ok(XyzWriter {
            file,
            count: 0,
            buf: String::with_capacity(1 << 20),
        })
    }
}

impl PointSink for XyzWriter {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        self.buf.clear();
        for p in points {
            let _ = writeln!(
                self.buf,
                // Integers with ".0": CloudCompare takes three integer columns in 0-255 for a
                // colour; numbers with a decimal point it keeps as scalar fields.
                "{:.5} {:.5} {:.5} {}.0 {}.0 {}.0 {}.0 {}.0 {}.0",
                p.position.x,
                p.position.y,
                p.position.z,
                p.intensity,
                p.label,
                p.instance,
                p.classes[0],
                p.classes[1],
                p.classes[2]
            );
        }
        self.count += points.len() as u64;
        let buf = std::mem::take(&mut self.buf);
        let r = self.file.write_all(buf.as_bytes());
        self.buf = buf;
        r
    }
    fn finish(self: Box<Self>) -> Result<SinkSummary, IoError> {
        let n = self.count;
        let path = self.file.dest().to_owned();
        let columns =
            serde_json::to_vec_pretty(&super::Columns::ours()).expect("columns serialize");
        crate::write_atomic(&super::Columns::path_for(&path), &columns)?;
        self.file.commit()?;
        Ok(SinkSummary {
            path,
            points: n,
            parts: vec![],
            class: None,
        })
    }
}
