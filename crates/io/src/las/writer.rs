//! LAS 1.4 writer: point data record format 6 plus Extra Bytes described in the Extra Bytes VLR.
//!
//! Per point: `classification` = class id (saturated at 255), `point_source_id` = scan index,
//! GPS time = pulse time, intensity, return number/count, scan angle = mirror elevation, and the
//! extra bytes described by its Extra Bytes VLR (`extra_bytes_vlr`, sized by the record `Layout`).

use super::{
    extra_bytes_vlr, record_length, vlr_header, Layout, BASE_RECORD, INCIDENCE_STEP, RANGE_STEP,
};
use crate::{AtomicFile, IoError, PointSink, ScanPoint, SinkHeader, SinkSummary};
use geom::DVec3;
use std::path::Path;

const HEADER_SIZE: usize = 375;
/// LAZ chunk (points): 200 k points compress about 3 % faster and 2 % smaller than LASzip's
/// default 50 k (fewer model resets), and remain small units for readers seeking by chunk.
const CHUNK: u32 = 200_000;
/// Chunks gathered before they are compressed in parallel.
const CHUNKS_PER_BATCH: usize = 8;
/// Longest record: PF6 + extra bytes with u16 classes and u32 indices.
const MAX_REC: usize = 54;

/// `x` rounded half away from zero, as `f64::round`, without the libm call (x86-64 has no
/// rounding instruction before SSE4.1); saturating beyond the i64 range, NaN gives 0.
#[inline(always)]
fn round_i64(x: f64) -> i64 {
    let i = x as i64;
    let f = x - i as f64;
    // Branch-free: scan values are random enough to defeat a branch predictor.
    i.saturating_add((f >= 0.5) as i64 - (f <= -0.5) as i64)
}

enum Out {
    Plain(OutputPipe),
    Laz(OutputPipe, Vec<u8>),
}

/// What the output thread does with each batch of records.
enum Stage {
    /// Compresses the batch's whole chunks in parallel (rayon) into the file.
    Laz(laz::ParLasZipCompressor<AtomicFile>),
    /// Writes the records as they are.
    Plain(AtomicFile),
}

/// Output on its own thread: record batches go to it while the next ones are encoded; it
/// compresses (LAZ) or writes (LAS) them and hands each buffer back for reuse.
struct OutputPipe {
    tx: Option<std::sync::mpsc::SyncSender<Vec<u8>>>,
    back: std::sync::mpsc::Receiver<Vec<u8>>,
    thread: Option<std::thread::JoinHandle<Result<AtomicFile, IoError>>>,
    path: std::path::PathBuf,
}

impl OutputPipe {
    fn new(stage: Stage, path: &Path) -> Self {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<u8>>(1);
        let (back_tx, back) = std::sync::mpsc::channel::<Vec<u8>>();
        let dest = path.to_owned();
        let path = path.to_owned();
        let thread = std::thread::spawn(move || -> Result<AtomicFile, IoError> {
            let mut stage = stage;
            for mut buf in rx {
                match &mut stage {
                    Stage::Laz(c) => c.compress_many(&buf).map_err(|e| IoError::Write {
                        path: path.clone(),
                        source: e,
                    })?,
                    Stage::Plain(f) => f.write_all(&buf)?,
                }
                buf.clear();
                let _ = back_tx.send(buf);
            }
            match stage {
                Stage::Laz(mut c) => {
                    c.done().map_err(|e| other(&path, e))?;
                    Ok(c.into_inner())
                }
                Stage::Plain(f) => Ok(f),
            }
        });
        OutputPipe {
            tx: Some(tx),
            back,
            thread: Some(thread),
            path: dest,
        }
    }

    /// An empty buffer: one the thread has finished with, or a new one.
    fn spare(&self) -> Vec<u8> {
        self.back.try_recv().unwrap_or_default()
    }

    /// Queues a batch of whole chunks (waits while the previous one is being compressed).
    fn send(&mut self, buf: Vec<u8>) -> Result<(), IoError> {
        if self.tx.as_ref().is_some_and(|tx| tx.send(buf).is_ok()) {
            return Ok(());
        }
        // The thread stopped on an error: report it.
        Err(self
            .join()
            .err()
            .unwrap_or_else(|| other(&self.path, "the output thread stopped")))
    }

    /// Waits for the last batch and the chunk table; returns the file.
    fn join(&mut self) -> Result<AtomicFile, IoError> {
        self.tx = None;
        match self.thread.take() {
            Some(t) => t.join().expect("the output thread does not panic"),
            None => Err(other(&self.path, "the output thread was already finished")),
        }
    }
}

impl Drop for OutputPipe {
    fn drop(&mut self) {
        // An unfinished file: let the thread end (its temporary file is then removed).
        let _ = self.join();
    }
}

/// Streaming LAS 1.4 / LAZ writer.
pub struct LasWriter {
    out: Option<Out>,
    compressed: bool,
    dest: std::path::PathBuf,
    offset: DVec3,
    inv_scale: f64,
    scale: f64,
    source_id: u16,
    count: u64,
    by_return: [u64; 15],
    /// Bounds of the stored integers (readers see `q · scale + offset`, monotonic in q).
    qmin: [i32; 3],
    qmax: [i32; 3],
    data_offset: u32,
    layout: Layout,
    /// LAZ chunk size (points) and chunks per batch handed to the compressor.
    chunk: u32,
    batch_chunks: usize,
    index_limit: u32,
    class_limit: [u32; 3],
    created: crate::meta::CreationDate,
}

/// Global encoding bit 4: the CRS is given as OGC WKT.
pub const GLOBAL_ENCODING_WKT: u16 = 1 << 4;

fn other(path: &Path, e: impl std::fmt::Display) -> IoError {
    IoError::Write {
        path: path.into(),
        source: std::io::Error::other(e.to_string()),
    }
}

impl LasWriter {
    /// Creates a LAS file (a temporary until `finish`).
    pub fn create(path: &Path, h: &SinkHeader) -> Result<Self, IoError> {
        Self::create_with(path, h, None)
    }

    /// Creates a LAZ file (LASzip, fixed chunks compressed in parallel).
    pub fn create_laz(path: &Path, h: &SinkHeader) -> Result<Self, IoError> {
        Self::create_with(path, h, Some((CHUNK, CHUNKS_PER_BATCH)))
    }

    /// `laz`: chunk size (points) and chunks per compressed batch.
    fn create_with(
        path: &Path,
        h: &SinkHeader,
        laz: Option<(u32, usize)>,
    ) -> Result<Self, IoError> {
        let compressed = laz.is_some();
        let (chunk, batch_chunks) = laz.unwrap_or((CHUNK, CHUNKS_PER_BATCH));
        let mut file = AtomicFile::create(path)?;
        let layout = Layout::for_header(h);
        let mut vlrs = extra_bytes_vlr(layout);
        vlrs.extend_from_slice(&super::wkt_vlr(&h.meta.crs.wkt()));
        let lazvlr = if compressed {
            let v = laz::LazVlrBuilder::default()
                .with_point_format(6, (record_length(layout) - BASE_RECORD) as u16)
                .map_err(|e| other(path, e))?
                .with_fixed_chunk_size(chunk)
                .build();
            let mut payload = Vec::new();
            v.write_to(&mut payload).map_err(|e| IoError::Write {
                path: path.into(),
                source: e,
            })?;
            vlr_header(
                &mut vlrs,
                b"laszip encoded",
                22204,
                payload.len(),
                b"https://laszip.org",
            );
            vlrs.extend_from_slice(&payload);
            Some(v)
        } else {
            None
        };
        let data_offset = (HEADER_SIZE + vlrs.len()) as u32;
        let mut w = LasWriter {
            out: None,
            compressed,
            dest: path.to_owned(),
            offset: h.offset,
            inv_scale: 1.0 / h.scale,
            scale: h.scale,
            source_id: h.source_id,
            count: 0,
            by_return: [0; 15],
            qmin: [i32::MAX; 3],
            qmax: [i32::MIN; 3],
            data_offset,
            layout,
            chunk,
            batch_chunks,
            index_limit: h.index_limit,
            class_limit: h.class_limit,
            created: h.meta.created,
        };
        let header = w.header();
        file.write_all(&header)?;
        file.write_all(&vlrs)?;
        w.out = Some(match lazvlr {
            None => Out::Plain(OutputPipe::new(Stage::Plain(file), path)),
            Some(v) => Out::Laz(
                OutputPipe::new(
                    Stage::Laz(laz::ParLasZipCompressor::new(file, v).map_err(|e| other(path, e))?),
                    path,
                ),
                Vec::new(),
            ),
        });
        Ok(w)
    }

    fn header(&self) -> Vec<u8> {
        let mut h = Vec::with_capacity(HEADER_SIZE);
        h.extend_from_slice(b"LASF");
        h.extend_from_slice(&self.source_id.to_le_bytes());
        // Global encoding: GPS week time; bit 4, the CRS is WKT (required for point format 6).
        h.extend_from_slice(&GLOBAL_ENCODING_WKT.to_le_bytes());
        h.extend_from_slice(&[0u8; 16]); // project GUID
        h.extend_from_slice(&[1u8, 4u8]);
        let mut sys = [0u8; 32];
        sys[..19].copy_from_slice(b"bim2scan simulation");
        h.extend_from_slice(&sys);
        let mut sw = [0u8; 32];
        let s = format!("bim2scan {}", env!("CARGO_PKG_VERSION"));
        sw[..s.len().min(31)].copy_from_slice(&s.as_bytes()[..s.len().min(31)]);
        h.extend_from_slice(&sw);
        h.extend_from_slice(&self.created.day_of_year.to_le_bytes());
        h.extend_from_slice(&self.created.year.to_le_bytes());
        h.extend_from_slice(&(HEADER_SIZE as u16).to_le_bytes());
        h.extend_from_slice(&self.data_offset.to_le_bytes());
        // Number of VLRs: Extra Bytes, WKT CRS, LASzip.
        h.extend_from_slice(&(if self.compressed { 3u32 } else { 2u32 }).to_le_bytes());
        h.push(if self.compressed { 6 | 0x80 } else { 6 }); // point data record format (bit 7: LASzip)
        h.extend_from_slice(&(record_length(self.layout) as u16).to_le_bytes());
        h.extend_from_slice(&0u32.to_le_bytes()); // legacy point count (0 for format 6)
        h.extend_from_slice(&[0u8; 20]); // legacy points by return
        for _ in 0..3 {
            h.extend_from_slice(&self.scale.to_le_bytes());
        }
        for k in 0..3 {
            h.extend_from_slice(&self.offset[k].to_le_bytes());
        }
        let (mn, mx) = if self.count == 0 {
            (DVec3::ZERO, DVec3::ZERO)
        } else {
            let stored = |q: [i32; 3]| {
                DVec3::new(
                    q[0] as f64 * self.scale + self.offset.x,
                    q[1] as f64 * self.scale + self.offset.y,
                    q[2] as f64 * self.scale + self.offset.z,
                )
            };
            (stored(self.qmin), stored(self.qmax))
        };
        for k in 0..3 {
            h.extend_from_slice(&mx[k].to_le_bytes());
            h.extend_from_slice(&mn[k].to_le_bytes());
        }
        h.extend_from_slice(&0u64.to_le_bytes()); // waveform
        h.extend_from_slice(&0u64.to_le_bytes()); // first EVLR
        h.extend_from_slice(&0u32.to_le_bytes()); // number of EVLRs
        h.extend_from_slice(&self.count.to_le_bytes());
        for r in self.by_return {
            h.extend_from_slice(&r.to_le_bytes());
        }
        debug_assert_eq!(h.len(), HEADER_SIZE);
        h
    }
}

impl PointSink for LasWriter {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        // Records go straight into the LAZ compressor's pending chunks, or into a buffer the
        // output thread has written (cleared) or a new one.
        let mut buf = match self.out.as_mut().expect("open until finish") {
            Out::Laz(_, pending) => std::mem::take(pending),
            Out::Plain(p) => p.spare(),
        };
        let res = self.encode(points, &mut buf);
        match self.out.as_mut().expect("open until finish") {
            Out::Plain(p) => {
                res?;
                p.send(buf)
            }
            Out::Laz(c, pending) => {
                *pending = buf;
                res?;
                // Whole chunks, enough for several: off to the compressor thread (the rest
                // of the last chunk stays for the next batch).
                let rl = record_length(self.layout);
                let chunk = self.chunk as usize * rl;
                if pending.len() >= self.batch_chunks * chunk {
                    let whole = pending.len() / chunk * chunk;
                    let mut next = c.spare();
                    next.extend_from_slice(&pending[whole..]);
                    pending.truncate(whole);
                    c.send(std::mem::replace(pending, next))?;
                }
                Ok(())
            }
        }
    }

    fn finish(mut self: Box<Self>) -> Result<SinkSummary, IoError> {
        let header = self.header();
        let path = self.dest.clone();
        let mut file = match self.out.take().expect("open until finish") {
            Out::Plain(mut p) => p.join()?,
            Out::Laz(mut c, pending) => {
                if !pending.is_empty() {
                    c.send(pending)?;
                }
                c.join()?
            }
        };
        file.write_at(0, &header)?;
        file.commit()?;
        Ok(SinkSummary {
            path,
            points: self.count,
            parts: vec![],
            class: None,
        })
    }
}

impl LasWriter {
    /// Appends the records of `points` to `buf` and updates the header's statistics.
    fn encode(&mut self, points: &[ScanPoint], buf: &mut Vec<u8>) -> Result<(), IoError> {
        let l = self.layout;
        if !l.wide_indices {
            if let Some(p) = points
                .iter()
                .find(|p| (p.line | p.sample) > u16::MAX as u32)
            {
                return Err(other(
                    &self.dest,
                    format!(
                        "line {} / sample {} beyond the header's index limit {} (u16 fields)",
                        p.line, p.sample, self.index_limit
                    ),
                ));
            }
        }
        if l.small_classes.iter().any(|&s| s) {
            if let Some(p) = points
                .iter()
                .find(|p| (0..3).any(|k| l.small_classes[k] && p.classes[k] > u8::MAX as u16))
            {
                return Err(other(
                    &self.dest,
                    format!(
                        "classes {:?} beyond the header's class limits {:?} (u8 fields)",
                        p.classes, self.class_limit
                    ),
                ));
            }
        }
        self.encode_records(points, buf);
        Ok(())
    }

    /// The records proper, encoded in parallel parts straight into `buf` (byte-identical
    /// whatever the split: the bounds and return counts are merged by min, max and sum).
    fn encode_records(&mut self, points: &[ScanPoint], buf: &mut Vec<u8>) {
        use rayon::prelude::*;
        let rl = record_length(self.layout);
        let start = buf.len();
        buf.resize(start + points.len() * rl, 0);
        let out = &mut buf[start..];
        let part = points
            .len()
            .div_ceil(2 * rayon::current_num_threads().max(1))
            .max(PARALLEL_RECORDS);
        let enc = Encoder {
            layout: self.layout,
            offset: self.offset,
            inv_scale: self.inv_scale,
        };
        let stats = points
            .par_chunks(part)
            .zip(out.par_chunks_mut(part * rl))
            .map(|(ps, out)| enc.encode_part(ps, out))
            .reduce(PartStats::empty, PartStats::merge);
        for k in 0..3 {
            self.qmin[k] = self.qmin[k].min(stats.min[k]);
            self.qmax[k] = self.qmax[k].max(stats.max[k]);
        }
        for (a, b) in self.by_return.iter_mut().zip(stats.by_return) {
            *a += b;
        }
        self.count += points.len() as u64;
    }
}

/// What encoding a record needs (shared by the parallel parts).
#[derive(Clone, Copy)]
struct Encoder {
    layout: Layout,
    offset: DVec3,
    inv_scale: f64,
}

/// The integer a coordinate is stored as.
fn quantize(v: f64, offset: f64, inv_scale: f64) -> i32 {
    round_i64((v - offset) * inv_scale).clamp(i32::MIN as i64, i32::MAX as i64) as i32
}

/// The range's stored integer (steps of [`RANGE_STEP`]).
fn range_steps(range: f32) -> u32 {
    round_i64(range as f64 * (1.0 / RANGE_STEP)).clamp(0, u32::MAX as i64) as u32
}

/// The incidence angle's stored integer (steps of [`INCIDENCE_STEP`]).
fn incidence_steps(deg: f32) -> u16 {
    round_i64(deg as f64 * (1.0 / INCIDENCE_STEP)).clamp(0, u16::MAX as i64) as u16
}

/// Appends `p` to `c` as a LAS file written with this `offset` and `scale` stores it and
/// [`crate::read_points`] gives it back (coordinates on the scale grid, range and incidence on
/// their steps, return number clamped, the label byte as classification): the columns of a
/// scan without the file round trip.
pub fn push_as_stored(c: &mut crate::PointColumns, p: &ScanPoint, offset: DVec3, scale: f64) {
    let inv = 1.0 / scale;
    for k in 0..3 {
        c.xyz
            .push(scale * f64::from(quantize(p.position[k], offset[k], inv)) + offset[k]);
    }
    c.intensity.push(p.intensity);
    c.gps_time.push(p.gps_time);
    c.classification.push(p.label.min(255) as u8);
    c.class_l1.push(p.classes[0]);
    c.class_l2.push(p.classes[1]);
    c.class_l3.push(p.classes[2]);
    c.instance.push(p.instance);
    c.range
        .push((range_steps(p.range) as f64 * RANGE_STEP) as f32);
    c.incidence
        .push((incidence_steps(p.incidence_deg) as f64 * INCIDENCE_STEP) as f32);
    c.line.push(p.line);
    c.sample.push(p.sample);
    c.return_number.push(p.return_number.clamp(1, 15));
    c.scan_id.push(p.scan);
}

impl Encoder {
    fn quantize(&self, v: f64, k: usize) -> i32 {
        quantize(v, self.offset[k], self.inv_scale)
    }

    /// Encodes `points` into `out` (exactly their records). Each record is assembled in a
    /// fixed-size array and copied whole (a constant-size copy stays inline; it overlaps the
    /// next record, which overwrites it), the last one by its length.
    fn encode_part(&self, points: &[ScanPoint], out: &mut [u8]) -> PartStats {
        let l = self.layout;
        let rl = record_length(l);
        let mut st = PartStats::empty();
        for (i, p) in points.iter().enumerate() {
            let q = [
                self.quantize(p.position.x, 0),
                self.quantize(p.position.y, 1),
                self.quantize(p.position.z, 2),
            ];
            for k in 0..3 {
                st.min[k] = st.min[k].min(q[k]);
                st.max[k] = st.max[k].max(q[k]);
            }
            let rn = p.return_number.clamp(1, 15);
            let nr = p.returns.clamp(1, 15);
            let sa = round_i64(p.elevation_deg as f64 * (1.0 / 0.006)).clamp(-30000, 30000) as i16;
            let mut r = [0u8; MAX_REC];
            r[0..4].copy_from_slice(&q[0].to_le_bytes());
            r[4..8].copy_from_slice(&q[1].to_le_bytes());
            r[8..12].copy_from_slice(&q[2].to_le_bytes());
            r[12..14].copy_from_slice(&p.intensity.to_le_bytes());
            r[14] = rn | (nr << 4);
            r[15] = 0; // classification flags, channel, scan direction, edge
            r[16] = p.label.min(255) as u8;
            r[17] = 0; // user data
            r[18..20].copy_from_slice(&sa.to_le_bytes());
            r[20..22].copy_from_slice(&p.scan.to_le_bytes());
            r[22..30].copy_from_slice(&p.gps_time.to_le_bytes());
            r[30..34].copy_from_slice(&p.instance.to_le_bytes());
            let mut o = 34;
            for (c, small) in p.classes.into_iter().zip(l.small_classes) {
                if small {
                    r[o] = c as u8;
                    o += 1;
                } else {
                    r[o..o + 2].copy_from_slice(&c.to_le_bytes());
                    o += 2;
                }
            }
            let range = range_steps(p.range);
            let inc = incidence_steps(p.incidence_deg);
            r[o..o + 4].copy_from_slice(&range.to_le_bytes());
            r[o + 4..o + 6].copy_from_slice(&inc.to_le_bytes());
            o += 6;
            if l.wide_indices {
                r[o..o + 4].copy_from_slice(&p.line.to_le_bytes());
                r[o + 4..o + 8].copy_from_slice(&p.sample.to_le_bytes());
            } else {
                r[o..o + 2].copy_from_slice(&(p.line as u16).to_le_bytes());
                r[o + 2..o + 4].copy_from_slice(&(p.sample as u16).to_le_bytes());
            }
            let at = i * rl;
            match out.get_mut(at..at + MAX_REC) {
                Some(dst) => dst.copy_from_slice(&r),
                None => out[at..at + rl].copy_from_slice(&r[..rl]),
            }
            st.by_return[(rn - 1) as usize] += 1;
        }
        st
    }
}

/// Points below which a batch is encoded on one thread.
const PARALLEL_RECORDS: usize = 16_384;

/// Header statistics of one encoded part.
struct PartStats {
    min: [i32; 3],
    max: [i32; 3],
    by_return: [u64; 15],
}

impl PartStats {
    fn empty() -> Self {
        PartStats {
            min: [i32::MAX; 3],
            max: [i32::MIN; 3],
            by_return: [0; 15],
        }
    }

    fn merge(mut self, o: Self) -> Self {
        for k in 0..3 {
            self.min[k] = self.min[k].min(o.min[k]);
            self.max[k] = self.max[k].max(o.max[k]);
        }
        for (a, b) in self.by_return.iter_mut().zip(o.by_return) {
            *a += b;
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::las::extra_fields;

    #[test]
    fn records_match_the_extra_bytes_layout() {
        let l = |wide_indices, small_classes| Layout {
            wide_indices,
            small_classes,
        };
        assert_eq!(record_length(l(true, [false; 3])), MAX_REC);
        assert_eq!(record_length(l(false, [false; 3])), MAX_REC - 4);
        assert_eq!(record_length(l(true, [true; 3])), MAX_REC - 3);
        assert_eq!(record_length(l(false, [true, true, false])), MAX_REC - 6);
    }

    #[test]
    fn roundtrip_through_las_crate() {
        let dir = std::env::temp_dir().join(format!("las-rt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.las");
        let off = DVec3::new(1000.0, 2000.0, 10.0);
        let mut w: Box<dyn PointSink> = Box::new(
            LasWriter::create(
                &path,
                &SinkHeader {
                    offset: off,
                    scale: 1e-5,
                    source_id: 3,
                    pose: None,
                    index_limit: 100,
                    class_limit: [u32::MAX; 3],
                    ..Default::default()
                },
            )
            .unwrap(),
        );
        let pts: Vec<ScanPoint> = (0..1000)
            .map(|i| ScanPoint {
                position: off + DVec3::new(i as f64 * 0.01, -(i as f64) * 0.02, 1.5),
                intensity: i as u16 * 7,
                gps_time: i as f64 * 1e-5,
                label: (i % 300) as u16,
                classes: [(i % 7) as u16, (i % 300) as u16, 1000 + i as u16],
                instance: 100_000 + i,
                range: i as f32 * 0.5,
                incidence_deg: (i % 90) as f32,
                elevation_deg: -45.0,
                scan: 3,
                line: i / 10,
                sample: i % 10,
                return_number: 1,
                returns: 1,
            })
            .collect();
        w.write(&pts[..500]).unwrap();
        w.write(&pts[500..]).unwrap();
        assert!(!path.exists(), "the final name appears only after finish");
        assert_eq!(w.finish().unwrap().points, 1000);
        let mut r = las::Reader::from_path(&path).unwrap();
        let h = r.header().clone();
        assert_eq!(h.number_of_points(), 1000);
        assert_eq!(h.version(), las::Version::new(1, 4));
        assert_eq!(h.point_format().to_u8().unwrap(), 6);
        assert_eq!(
            h.point_format().extra_bytes as usize,
            record_length(Layout::for_header(&SinkHeader {
                index_limit: 100,
                ..SinkHeader::default()
            })) - 30
        );
        let pd = r.read_all().unwrap();
        let ours: Vec<las::Point> = pd.points().map(|p| p.unwrap()).collect();
        // Raw class bytes: the las crate's Point maps class 12 (legacy 'overlap') to 1.
        let classes: Vec<u8> = pd.classification().collect();
        for ((p, q), class) in pts.iter().zip(&ours).zip(classes) {
            assert!(
                (q.x - p.position.x).abs() < 6e-6
                    && (q.y - p.position.y).abs() < 6e-6
                    && (q.z - p.position.z).abs() < 6e-6
            );
            assert_eq!(q.intensity, p.intensity);
            assert_eq!(class, p.label.min(255) as u8);
            assert_eq!(q.point_source_id, 3);
            assert_eq!(q.gps_time, Some(p.gps_time));
            let e = &q.extra_bytes;
            assert_eq!(u32::from_le_bytes(e[0..4].try_into().unwrap()), p.instance);
            for k in 0..3 {
                assert_eq!(
                    u16::from_le_bytes(e[4 + 2 * k..6 + 2 * k].try_into().unwrap()),
                    p.classes[k]
                );
            }
            let range = u32::from_le_bytes(e[10..14].try_into().unwrap()) as f64 * RANGE_STEP;
            assert!((range - p.range as f64).abs() <= RANGE_STEP / 2.0 + 1e-9);
            let inc = u16::from_le_bytes(e[14..16].try_into().unwrap()) as f64 * INCIDENCE_STEP;
            assert!((inc - p.incidence_deg as f64).abs() <= INCIDENCE_STEP / 2.0 + 1e-9);
            assert_eq!(
                u16::from_le_bytes(e[16..18].try_into().unwrap()) as u32,
                p.line
            );
            assert_eq!(
                u16::from_le_bytes(e[18..20].try_into().unwrap()) as u32,
                p.sample
            );
        }
        // The Extra Bytes VLR names the fields.
        let vlr = h
            .vlrs()
            .iter()
            .find(|v| v.user_id == "LASF_Spec" && v.record_id == 4)
            .expect("extra bytes VLR");
        assert_eq!(vlr.data.len(), 192 * 8);
        assert_eq!(&vlr.data[4..12], b"instance");
        assert_eq!(vlr.data[2], 5);
        // range: u32 with the scale option and its step.
        let range = &vlr.data[4 * 192..5 * 192];
        assert_eq!(&range[4..9], b"range");
        assert_eq!((range[2], range[3]), (5, 8));
        assert_eq!(
            f64::from_le_bytes(range[112..120].try_into().unwrap()),
            RANGE_STEP
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn laz_roundtrip_equals_las() {
        let dir = std::env::temp_dir().join(format!("laz-rt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pts: Vec<ScanPoint> = (0..300_000u32)
            .map(|i| ScanPoint {
                position: DVec3::new(
                    10.0 + (i % 1000) as f64 * 0.003,
                    20.0 + (i / 1000) as f64 * 0.004,
                    (i % 7) as f64 * 0.1,
                ),
                intensity: (i % 65535) as u16,
                gps_time: i as f64 * 1e-6,
                label: (i % 40) as u16,
                classes: [(i % 6) as u16 + 1, (i % 40) as u16, 100 + (i % 9) as u16],
                instance: i / 10,
                range: i as f32 * 1e-3,
                incidence_deg: (i % 90) as f32,
                elevation_deg: 10.0,
                scan: 1,
                line: i / 1000,
                sample: i % 1000,
                return_number: 1,
                returns: 1,
            })
            .collect();
        // Every layout: u16/u32 indices × u8/u16 classes.
        for (index_limit, class_limit) in [
            (u32::MAX, [u32::MAX; 3]),
            (1000, [256; 3]),
            (1 << 16, [1 << 16; 3]),
            (u32::MAX, [7, 40, 109]),
            (1000, [7, 1000, 109]),
        ] {
            let h = SinkHeader {
                offset: DVec3::new(10.0, 20.0, 0.0),
                scale: 1e-5,
                source_id: 1,
                pose: None,
                index_limit,
                class_limit,
                ..Default::default()
            };
            let layout = Layout::for_header(&h);
            // LAZ with the production chunks, and with small ones so that batches of whole
            // chunks (and the carried-over partial chunk) pass through the compressor thread.
            for (name, laz) in [
                ("a.las", None),
                ("a.laz", Some((CHUNK, CHUNKS_PER_BATCH))),
                ("b.laz", Some((9_999, 3))),
            ] {
                let mut w: Box<dyn PointSink> =
                    Box::new(LasWriter::create_with(&dir.join(name), &h, laz).unwrap());
                for c in pts.chunks(70_000) {
                    w.write(c).unwrap();
                }
                w.finish().unwrap();
            }
            let read = |n: &str| {
                let mut r = las::Reader::from_path(dir.join(n)).unwrap();
                let pd = r.read_all().unwrap();
                let v: Vec<las::Point> = pd.points().map(|p| p.unwrap()).collect();
                v
            };
            let a = read("a.las");
            let b = read("a.laz");
            assert_eq!(a.len(), pts.len());
            assert_eq!(a, b);
            assert_eq!(a, read("b.laz"));
            assert_eq!(a[0].extra_bytes.len(), record_length(layout) - BASE_RECORD);
            // The fields decode from the offsets and types the VLR declares.
            let fields = extra_fields(layout);
            let get = |q: &las::Point, name: &str| -> u64 {
                let mut o = 0;
                for f in &fields {
                    if f.name == name {
                        let e = &q.extra_bytes[o..o + f.ty.size()];
                        return e.iter().rev().fold(0u64, |v, &b| v << 8 | b as u64);
                    }
                    o += f.ty.size();
                }
                panic!("{name}")
            };
            for (p, q) in pts.iter().zip(&b).step_by(997) {
                assert_eq!(get(q, "instance"), p.instance as u64);
                for (k, n) in ["class_l1", "class_l2", "class_l3"].iter().enumerate() {
                    assert_eq!(get(q, n), p.classes[k] as u64);
                }
                assert_eq!(get(q, "line"), p.line as u64);
                assert_eq!(get(q, "sample"), p.sample as u64);
                assert_eq!(
                    get(q, "incidence_angle"),
                    (p.incidence_deg * 100.0).round() as u64
                );
            }
            assert!(
                std::fs::metadata(dir.join("a.laz")).unwrap().len()
                    < std::fs::metadata(dir.join("a.las")).unwrap().len() / 2
            );
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn round_i64_is_f64_round() {
        let mut x = 0x1234_5678u64;
        let mut vals = vec![
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999999999999994,
            -2.5000001,
            4.5e15 + 0.5,
        ];
        for _ in 0..100_000 {
            x = geom::mix64(x);
            let v = (x >> 11) as f64 / (1u64 << 53) as f64;
            vals.push((v - 0.5) * 2e6);
            vals.push(((v * 4000.0).floor() - 2000.0) / 2.0); // exact halves
        }
        for v in vals {
            assert_eq!(round_i64(v), v.round() as i64, "{v}");
        }
        assert_eq!(round_i64(f64::NAN), 0);
        assert_eq!(round_i64(1e300), i64::MAX);
    }

    #[test]
    fn indices_beyond_the_limit_are_an_error() {
        let dir = std::env::temp_dir().join(format!("las-lim-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.las");
        let h = SinkHeader {
            index_limit: 1000,
            class_limit: [u32::MAX; 3],
            ..SinkHeader::default()
        };
        let mut w = LasWriter::create(&path, &h).unwrap();
        let p = ScanPoint {
            line: 70_000,
            ..ScanPoint::default()
        };
        let e = w.write(&[p]).unwrap_err().to_string();
        assert!(e.contains("70000") && e.contains("t.las"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn bytes_do_not_depend_on_batches_or_threads() {
        // Enough points for the parallel encoder to split them, written whole on 1 and 3
        // threads and in uneven batches: every file is the same, byte for byte.
        let dir = std::env::temp_dir().join(format!("las-split-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pts: Vec<ScanPoint> = (0..100_000u32)
            .map(|i| ScanPoint {
                position: DVec3::new(
                    (i % 317) as f64 * 0.013,
                    (i / 317) as f64 * 0.011,
                    (i % 13) as f64 * -0.2,
                ),
                intensity: (i * 7) as u16,
                gps_time: i as f64 * 1e-5,
                label: (i % 9) as u16,
                classes: [(i % 5) as u16, (i % 9) as u16, 100 + (i % 40) as u16],
                instance: i % 777,
                range: (i % 1000) as f32 * 0.01,
                incidence_deg: (i % 90) as f32,
                elevation_deg: (i % 180) as f32 - 90.0,
                scan: 1,
                line: i / 400,
                sample: i % 400,
                return_number: 1 + (i % 2) as u8,
                returns: 2,
            })
            .collect();
        let header = SinkHeader {
            offset: DVec3::ZERO,
            scale: 1e-4,
            source_id: 1,
            pose: None,
            index_limit: 400,
            class_limit: [256, 256, 1 << 16],
            ..Default::default()
        };
        for ext in ["las", "laz"] {
            let write = |name: &str, threads: usize, batches: &[usize]| -> Vec<u8> {
                let path = dir.join(format!("{name}.{ext}"));
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut w = LasWriter::create(&path, &header).unwrap();
                    let mut at = 0;
                    for &b in batches.iter().cycle() {
                        if at == pts.len() {
                            break;
                        }
                        let end = (at + b).min(pts.len());
                        w.write(&pts[at..end]).unwrap();
                        at = end;
                    }
                    Box::new(w).finish().unwrap();
                });
                std::fs::read(&path).unwrap()
            };
            let one = write("one", 1, &[pts.len()]);
            assert_eq!(
                one,
                write("three", 3, &[pts.len()]),
                "{ext}: 1 vs 3 threads"
            );
            assert_eq!(
                one,
                write("batches", 2, &[1, 40_000, 17, 9_999, 33_333]),
                "{ext}: batches"
            );
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn dropped_writer_leaves_nothing() {
        let dir = std::env::temp_dir().join(format!("las-drop-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.las");
        {
            let mut w = LasWriter::create(&path, &SinkHeader::default()).unwrap();
            w.write(&[ScanPoint::default()]).unwrap();
        }
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        // LAZ, with whole chunks already handed to the compressor thread.
        {
            let mut w = LasWriter::create_laz(&dir.join("t.laz"), &SinkHeader::default()).unwrap();
            let pts = vec![ScanPoint::default(); CHUNK as usize];
            for _ in 0..CHUNKS_PER_BATCH + 1 {
                w.write(&pts).unwrap();
            }
        }
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        std::fs::remove_dir_all(&dir).ok();
    }
}
