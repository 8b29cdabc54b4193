//! ASCII XYZ writer: a header line, then `x y z intensity label instance class_l1 class_l2 class_l3` per point.

use crate::{AtomicFile, IoError, PointSink, ScanPoint, SinkSummary};
use std::fmt::Write as _;
use std::path::Path;

/// The header line.
pub const HEADER: &str = "x y z intensity label instance class_l1 class_l2 class_l3\n";

/// Streaming XYZ writer.
pub struct XyzWriter {
    file: AtomicFile,
    count: u64,
    buf: String,
}

impl XyzWriter {
    /// Creates the file.
    pub fn create(path: &Path) -> Result<Self, IoError> {
        let mut file = AtomicFile::create(path)?;
        file.write_all(HEADER.as_bytes())?;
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
                "{:.5} {:.5} {:.5} {} {} {} {} {} {}",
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
        self.file.commit()?;
        Ok(SinkSummary {
            path,
            points: n,
            parts: vec![],
            class: None,
        })
    }
}
