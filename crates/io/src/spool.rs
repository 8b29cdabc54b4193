//! The point spool: a scan's points exactly as the simulator made them (every field, positions
//! as `f64`), so a survey run in parts can build its merged and per-class clouds later with the
//! same bytes as one run. Not an exchange format: a fixed little-endian record per point after
//! an 8-byte magic, read back with [`SpoolReader`]. Written atomically like every output.

use crate::{AtomicFile, IoError, PointSink, ScanPoint, SinkSummary};
use geom::DVec3;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

/// First bytes of a spool (format version 1).
const MAGIC: &[u8; 8] = b"B2SPOOL1";
/// Bytes per point record.
pub const RECORD_BYTES: usize = 70;

/// Encodes one point into its record.
fn encode(p: &ScanPoint, out: &mut Vec<u8>) {
    for c in p.position.to_array() {
        out.extend_from_slice(&c.to_le_bytes());
    }
    out.extend_from_slice(&p.intensity.to_le_bytes());
    out.extend_from_slice(&p.gps_time.to_le_bytes());
    out.extend_from_slice(&p.label.to_le_bytes());
    for c in p.classes {
        out.extend_from_slice(&c.to_le_bytes());
    }
    out.extend_from_slice(&p.instance.to_le_bytes());
    out.extend_from_slice(&p.range.to_le_bytes());
    out.extend_from_slice(&p.incidence_deg.to_le_bytes());
    out.extend_from_slice(&p.elevation_deg.to_le_bytes());
    out.extend_from_slice(&p.scan.to_le_bytes());
    out.extend_from_slice(&p.line.to_le_bytes());
    out.extend_from_slice(&p.sample.to_le_bytes());
    out.push(p.return_number);
    out.push(p.returns);
}

/// Reads fields off a record in order.
struct Fields<'a>(&'a [u8]);

impl Fields<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let (head, rest) = self.0.split_at(N);
        self.0 = rest;
        head.try_into().expect("split_at gives N bytes")
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
}

/// Decodes one record (exactly [`RECORD_BYTES`] long).
fn decode(record: &[u8]) -> ScanPoint {
    let mut f = Fields(record);
    ScanPoint {
        position: DVec3::new(f.f64(), f.f64(), f.f64()),
        intensity: f.u16(),
        gps_time: f.f64(),
        label: f.u16(),
        classes: [f.u16(), f.u16(), f.u16()],
        instance: f.u32(),
        range: f.f32(),
        incidence_deg: f.f32(),
        elevation_deg: f.f32(),
        scan: f.u16(),
        line: f.u32(),
        sample: f.u32(),
        return_number: f.u8(),
        returns: f.u8(),
    }
}

/// A [`PointSink`] writing a spool.
pub struct SpoolWriter {
    file: AtomicFile,
    buf: Vec<u8>,
    points: u64,
}

impl SpoolWriter {
    /// Starts the spool `path` (under a temporary name until finished).
    pub fn create(path: &Path) -> Result<SpoolWriter, IoError> {
        let mut file = AtomicFile::create(path)?;
        file.write_all(MAGIC)?;
        Ok(SpoolWriter {
            file,
            buf: Vec::new(),
            points: 0,
        })
    }
}

impl PointSink for SpoolWriter {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        self.buf.clear();
        for p in points {
            encode(p, &mut self.buf);
        }
        self.points += points.len() as u64;
        self.file.write_all(&self.buf)
    }
    fn finish(self: Box<Self>) -> Result<SinkSummary, IoError> {
        let path = self.file.commit()?;
        Ok(SinkSummary {
            path,
            points: self.points,
            parts: vec![],
            class: None,
        })
    }
}

/// Reads a spool back in chunks.
pub struct SpoolReader {
    path: PathBuf,
    r: BufReader<std::fs::File>,
    raw: Vec<u8>,
}

impl SpoolReader {
    /// Opens `path`; an error when it is not a spool.
    pub fn open(path: &Path) -> Result<SpoolReader, IoError> {
        let read_err = |e| IoError::Read {
            path: path.into(),
            source: e,
        };
        let f = std::fs::File::open(path).map_err(read_err)?;
        let len = f.metadata().map_err(read_err)?.len();
        let mut r = BufReader::with_capacity(1 << 20, f);
        let mut magic = [0u8; 8];
        let whole = len >= 8 && (len - 8) % RECORD_BYTES as u64 == 0;
        if !whole || r.read_exact(&mut magic).is_err() || &magic != MAGIC {
            return Err(read_err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "not a bim2scan point spool (wrong header or a truncated record)",
            )));
        }
        Ok(SpoolReader {
            path: path.into(),
            r,
            raw: Vec::new(),
        })
    }

    /// Fills `out` with the next points (at most `max`); false at the end of the spool.
    pub fn next_chunk(&mut self, out: &mut Vec<ScanPoint>, max: usize) -> Result<bool, IoError> {
        out.clear();
        self.raw.resize(max * RECORD_BYTES, 0);
        let mut filled = 0;
        while filled < self.raw.len() {
            match self.r.read(&mut self.raw[filled..]) {
                Ok(0) => break,
                Ok(n) => filled += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    return Err(IoError::Read {
                        path: self.path.clone(),
                        source: e,
                    })
                }
            }
        }
        out.extend(self.raw[..filled].chunks_exact(RECORD_BYTES).map(decode));
        Ok(!out.is_empty())
    }

    /// Streams every point of the spool into `sink`.
    pub fn copy_to(mut self, sink: &mut dyn PointSink) -> Result<u64, IoError> {
        let mut chunk = Vec::new();
        let mut n = 0;
        while self.next_chunk(&mut chunk, 1 << 16)? {
            n += chunk.len() as u64;
            sink.write(&chunk)?;
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(i: u32) -> ScanPoint {
        ScanPoint {
            position: DVec3::new(1.0 / (i as f64 + 3.0), -2.5e6 + i as f64, 0.1 * i as f64),
            intensity: i as u16 * 7,
            gps_time: 1e-7 * i as f64,
            label: 3,
            classes: [1, 2 + i as u16, 300],
            instance: i * 11,
            range: 12.345 + i as f32,
            incidence_deg: 33.3,
            elevation_deg: -45.5,
            scan: 4,
            line: i,
            sample: 70_000 + i,
            return_number: 1 + (i % 2) as u8,
            returns: 2,
        }
    }

    /// Collects what a reader gives.
    struct Collect(Vec<ScanPoint>);
    impl PointSink for Collect {
        fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
            self.0.extend_from_slice(points);
            Ok(())
        }
        fn finish(self: Box<Self>) -> Result<SinkSummary, IoError> {
            unreachable!()
        }
    }

    #[test]
    fn round_trip_is_exact_and_truncation_is_refused() {
        let dir = std::env::temp_dir().join(format!("b2s-spool-{}", std::process::id()));
        let path = dir.join("s.points");
        let points: Vec<ScanPoint> = (0..100_000).map(point).collect();
        let mut w = Box::new(SpoolWriter::create(&path).unwrap());
        for c in points.chunks(777) {
            w.write(c).unwrap();
        }
        let s = w.finish().unwrap();
        assert_eq!(s.points, points.len() as u64);
        let len = std::fs::metadata(&path).unwrap().len();
        assert_eq!(len, 8 + RECORD_BYTES as u64 * points.len() as u64);
        let mut back = Collect(vec![]);
        let n = SpoolReader::open(&path)
            .unwrap()
            .copy_to(&mut back)
            .unwrap();
        assert_eq!(n, points.len() as u64);
        assert_eq!(back.0, points);
        let f = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
        f.set_len(len - 3).unwrap();
        let e = SpoolReader::open(&path).err().unwrap().to_string();
        assert!(e.contains("s.points") && e.contains("truncated"), "{e}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
