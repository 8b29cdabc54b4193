//! Output side of bim2scan: the [`ScanPoint`] record, the [`PointSink`] trait and its writers
//! (LAS 1.4 with Extra Bytes, binary PLY, XYZ, the exact point spool), atomic files, JSON helpers.
//!
//! Writers stream: memory does not grow with the number of points. Every file is written to a
//! temporary name beside its destination and renamed only by [`PointSink::finish`]; a sink
//! dropped before that (error, Ctrl-C) removes its temporary file.
//!
//! ```
//! use io::{create_sink, Format, ScanPoint, SinkHeader};
//! let dir = std::env::temp_dir().join(format!("io-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("a.xyz");
//! let mut sink = create_sink(Format::Xyz, &path, &SinkHeader::default()).unwrap();
//! sink.write(&[ScanPoint::default()]).unwrap();
//! assert_eq!(sink.finish().unwrap().points, 1);
//! assert!(path.exists());
//! ```
#![deny(missing_docs)]

use geom::DVec3;
use std::path::{Path, PathBuf};

mod atomic;
pub mod csv;
pub mod e57;
pub mod filters;
pub mod las;
pub mod meta;
pub mod ply;
pub mod ptx;
pub mod read;
pub mod run;
pub mod spool;
pub mod synthetic;
pub mod xyz;
pub use atomic::{write_atomic, AtomicFile};
pub use read::{read_cloud, read_points, Cloud, CloudError, PointColumns};

/// Errors of the output side.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// Destination.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// File.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// Unknown output format.
    #[error("unknown output format '{0}' (supported: {supported})", supported = FORMATS.iter().map(|f| f.extension).collect::<Vec<_>>().join(", "))]
    UnknownFormat(String),
}

/// One simulated measurement.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ScanPoint {
    /// Measured position, world coordinates (m).
    pub position: DVec3,
    /// Intensity (0–65535).
    pub intensity: u16,
    /// Pulse emission time (s since the start of the survey).
    pub gps_time: f64,
    /// Class id at the level chosen for LAS `classification`.
    pub label: u16,
    /// Class ids at levels 1, 2 and 3 of the taxonomy.
    pub classes: [u16; 3],
    /// Instance id (0 = none).
    pub instance: u32,
    /// Measured range (m).
    pub range: f32,
    /// Incidence angle between beam and surface normal (degrees).
    pub incidence_deg: f32,
    /// Mirror elevation of the pulse (degrees, −90…90).
    pub elevation_deg: f32,
    /// Scan (station) index.
    pub scan: u16,
    /// Mirror line (head step) of the pulse.
    pub line: u32,
    /// Sample within the mirror line.
    pub sample: u32,
    /// Return number (1-based).
    pub return_number: u8,
    /// Number of returns of the pulse.
    pub returns: u8,
}

/// What a writer needs to know before the first point.
#[derive(Clone, Debug)]
pub struct SinkHeader {
    /// Coordinate offset (e.g. the scanner position): LAS stores integers relative to it.
    pub offset: DVec3,
    /// LAS scale (m per integer step).
    pub scale: f64,
    /// LAS file source id (the scan index).
    pub source_id: u16,
    /// Scanner position and heading (degrees) of a single-scan file (E57 stores points in the scanner frame).
    pub pose: Option<(DVec3, f64)>,
    /// Upper bound (exclusive) of every line and sample index the sink will receive, e.g.
    /// the larger grid dimension: up to 65536 LAS stores them as u16.
    pub index_limit: u32,
    /// Upper bound (exclusive) of the class ids of each taxonomy level: up to 256 LAS stores
    /// that level as u8.
    pub class_limit: [u32; 3],
    /// CRS, creation date, identifiers, names and sensor (shared by a survey's files).
    pub meta: std::sync::Arc<meta::FileMeta>,
}

impl Default for SinkHeader {
    fn default() -> Self {
        SinkHeader {
            offset: DVec3::ZERO,
            scale: 1e-5,
            source_id: 0,
            pose: None,
            index_limit: u32::MAX,
            class_limit: [u32::MAX; 3],
            meta: Default::default(),
        }
    }
}

/// What a finished sink wrote.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SinkSummary {
    /// File written (empty for sinks without a file of their own, such as a split).
    pub path: PathBuf,
    /// Points written.
    pub points: u64,
    /// Summaries of further sinks a filter fed (a tee's other sinks, a split's classes).
    pub parts: Vec<SinkSummary>,
    /// The class id a [`filters::SplitBy`] part holds.
    pub class: Option<u16>,
}

/// A streaming destination of points (after pbrt's `Film`).
pub trait PointSink: Send {
    /// Appends points.
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError>;
    /// Completes the file and moves it to its final name.
    fn finish(self: Box<Self>) -> Result<SinkSummary, IoError>;
}

/// A boxed sink is a sink (so filters can wrap trait objects).
impl<S: PointSink + ?Sized> PointSink for Box<S> {
    fn write(&mut self, points: &[ScanPoint]) -> Result<(), IoError> {
        (**self).write(points)
    }
    fn finish(self: Box<Self>) -> Result<SinkSummary, IoError> {
        <S as PointSink>::finish(*self)
    }
}

/// Output point formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// LAS 1.4, point format 6, Extra Bytes.
    Las,
    /// LAZ (LASzip-compressed LAS 1.4, same fields), compressed in parallel.
    Laz,
    /// Binary little-endian PLY.
    Ply,
    /// ASCII `x y z intensity label instance class_l1 class_l2 class_l3`.
    Xyz,
    /// E57 (one Data3D per scan, scanner frame + pose, labels as the `bim2scan` extension).
    E57,
    /// CSV with a header row naming every field (spreadsheets, pandas).
    Csv,
}

geom::named!(Format {
    Las = "las",
    Laz = "laz",
    Ply = "ply",
    Xyz = "xyz" | "txt",
    E57 = "e57",
    Csv = "csv",
});

impl Format {
    /// File extension.
    pub fn extension(self) -> &'static str {
        self.entry().extension
    }
    /// The format's entry in [`FORMATS`].
    pub fn entry(self) -> &'static FormatEntry {
        FORMATS
            .iter()
            .find(|e| e.format == self)
            .expect("every format has an entry in FORMATS")
    }
    /// The format a file name's extension (or a format name) says.
    pub fn from_extension(ext: &str) -> Option<Format> {
        let ext = ext.to_ascii_lowercase();
        FORMATS
            .iter()
            .find(|e| e.extension == ext || e.aliases.contains(&ext.as_str()))
            .map(|e| e.format)
    }
}

impl std::str::FromStr for Format {
    type Err = IoError;
    fn from_str(s: &str) -> Result<Self, IoError> {
        Format::from_extension(s).ok_or_else(|| IoError::UnknownFormat(s.to_string()))
    }
}

/// Opens a format's streaming writer at a path.
pub type OpenSink = fn(&Path, &SinkHeader) -> Result<Box<dyn PointSink>, IoError>;

/// How one point format is written and read: the registry every format-dependent call goes
/// through ([`create_sink`], [`read_cloud`], [`Format::extension`], parsing a format name).
pub struct FormatEntry {
    /// The format.
    pub format: Format,
    /// File extension (also its name).
    pub extension: &'static str,
    /// Other names and extensions it is known by.
    pub aliases: &'static [&'static str],
    /// Opens a streaming writer.
    pub create: OpenSink,
    /// Reads a file into memory.
    pub read: fn(&Path) -> Result<Cloud, CloudError>,
}

/// Every point format, one line each.
#[rustfmt::skip]
pub const FORMATS: &[FormatEntry] = &[
    FormatEntry { format: Format::Las, extension: "las", aliases: &[], create: |p, h| Ok(Box::new(las::writer::LasWriter::create(p, h)?)), read: las::reader::read_cloud },
    FormatEntry { format: Format::Laz, extension: "laz", aliases: &[], create: |p, h| Ok(Box::new(las::writer::LasWriter::create_laz(p, h)?)), read: las::reader::read_cloud },
    FormatEntry { format: Format::Ply, extension: "ply", aliases: &[], create: |p, _| Ok(Box::new(ply::writer::PlyWriter::create(p)?)), read: ply::reader::read_cloud },
    FormatEntry { format: Format::Xyz, extension: "xyz", aliases: &["txt"], create: |p, _| Ok(Box::new(xyz::writer::XyzWriter::create(p)?)), read: xyz::reader::read_cloud },
    FormatEntry { format: Format::E57, extension: "e57", aliases: &[], create: |p, h| Ok(Box::new(e57::writer::E57Writer::create_with(p, h.pose, h.meta.clone())?)), read: e57::reader::read_cloud },
    FormatEntry { format: Format::Csv, extension: "csv", aliases: &[], create: |p, _| Ok(Box::new(csv::CsvWriter::create(p)?)), read: csv::read_cloud },
];

/// Opens a sink of `format` writing to `path`.
pub fn create_sink(
    format: Format,
    path: &Path,
    header: &SinkHeader,
) -> Result<Box<dyn PointSink>, IoError> {
    (format.entry().create)(path, header)
}

/// SHA-256 of a file as lower-case hex.
pub fn sha256_file(path: &Path) -> Result<String, IoError> {
    use sha2::Digest;
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| IoError::Read {
        path: path.into(),
        source: e,
    })?;
    let mut h = sha2::Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf).map_err(|e| IoError::Read {
            path: path.into(),
            source: e,
        })?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// Writes a value as pretty JSON, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), IoError> {
    let mut s = serde_json::to_string_pretty(value).expect("serialisable values");
    s.push('\n');
    write_atomic(path, s.as_bytes())
}
