//! Model import: reads model files into [`Model`]s made of labelled [`Element`]s.
//!
//! Every reader implements [`SceneReader`]; [`load`] picks one by file extension.
//! Elements carry their geometry in world metres (Z up) and the semantics that the
//! taxonomy needs to label them. Readers never see scanners or points.
//!
//! ```no_run
//! let model = import::load(std::path::Path::new("plant.obj"), &import::ImportOptions::default()).unwrap();
//! println!("{} elements", model.elements.len());
//! ```
#![deny(missing_docs)]

use geom::DVec3;
use std::path::{Path, PathBuf};

pub mod formats;

/// Errors raised while importing a model.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file could not be opened or read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// File path.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The file is malformed at a given line.
    #[error("{path}:{line}: {message}")]
    Syntax {
        /// File path.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong and what to do.
        message: String,
    },
    /// No reader handles this extension.
    #[error("{path}: unsupported model format '{ext}' (supported: {supported})")]
    UnsupportedFormat {
        /// File path.
        path: PathBuf,
        /// The extension found.
        ext: String,
        /// The supported extensions.
        supported: String,
    },
    /// The model holds no triangles.
    #[error("{path}: the model contains no triangles (nothing to scan); check the file and its export settings")]
    Empty {
        /// File path.
        path: PathBuf,
    },
    /// An option is invalid.
    #[error("invalid import option: {0}")]
    Option(String),
}

/// Which axis of the file points up.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    /// Z up (bim2scan's own convention, IFC's).
    #[default]
    Z,
    /// Y up (common for OBJ/glTF from graphics tools).
    Y,
}

geom::named!(UpAxis { Z = "z", Y = "y" });

impl std::str::FromStr for UpAxis {
    type Err = ImportError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        <UpAxis as geom::named::Named>::from_name(s)
            .ok_or_else(|| ImportError::Option(format!("up axis must be 'y' or 'z', got '{s}'")))
    }
}

/// Tessellation density of curved surfaces (IFC arcs, circles, B-splines). Each step doubles
/// the segment count; `high` keeps chord errors below 1 cm on plant-sized pipes and vessels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CurveQuality {
    /// Quarter density.
    Lowest,
    /// Half density.
    Low,
    /// The kernel's default density.
    Medium,
    /// Double density (default).
    #[default]
    High,
    /// Quadruple density.
    Highest,
}

geom::named!(CurveQuality {
    Lowest = "lowest",
    Low = "low",
    Medium = "medium",
    High = "high",
    Highest = "highest",
});

impl std::str::FromStr for CurveQuality {
    type Err = ImportError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        <CurveQuality as geom::named::Named>::from_name(s).ok_or_else(|| {
            ImportError::Option(format!(
                "curve quality must be lowest|low|medium|high|highest, got '{s}'"
            ))
        })
    }
}

/// Options common to every reader.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ImportOptions {
    /// Up axis of the file.
    pub up: UpAxis,
    /// Factor from file units to metres (applied after the file's own units, e.g. IFC's).
    pub scale: f64,
    /// Tessellation density of curved surfaces.
    #[serde(default)]
    pub curve_quality: CurveQuality,
    /// Largest distance (m) between a chord and the true surface on the circular solids that
    /// bim2scan tessellates itself (IFC extrusions of circle and hollow-circle profiles:
    /// pipes, vessels, columns). `None`: the kernel's density, refined wherever its chords
    /// would be further than [`DEFAULT_CHORD_TOLERANCE`] from the surface.
    #[serde(default)]
    pub chord_tolerance: Option<f64>,
}

/// Chord error (m) that circular extrusions are refined to when no tolerance is set.
pub const DEFAULT_CHORD_TOLERANCE: f64 = 0.005;

/// Checks a chord tolerance given on a command line or in a survey file: a positive,
/// finite length in metres, or none.
pub fn check_chord_tolerance(t: Option<f64>) -> Result<Option<f64>, ImportError> {
    match t {
        Some(t) if !(t > 0.0 && t.is_finite()) => Err(ImportError::Option(format!(
            "chord tolerance must be a positive length in metres, got {t}"
        ))),
        t => Ok(t),
    }
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            up: UpAxis::Z,
            scale: 1.0,
            curve_quality: CurveQuality::High,
            chord_tolerance: None,
        }
    }
}

impl ImportOptions {
    /// [`ImportOptions::to_world`] as a matrix.
    pub fn world_matrix(&self) -> geom::DMat4 {
        let s = geom::DMat4::from_scale(DVec3::splat(self.scale));
        match self.up {
            UpAxis::Z => s,
            UpAxis::Y => {
                geom::DMat4::from_cols(
                    glam::DVec4::X,
                    glam::DVec4::Z,
                    glam::DVec4::NEG_Y,
                    glam::DVec4::W,
                ) * s
            }
        }
    }
    /// Maps a file coordinate to world metres, Z up.
    pub fn to_world(&self, p: DVec3) -> DVec3 {
        let p = p * self.scale;
        match self.up {
            UpAxis::Z => p,
            UpAxis::Y => DVec3::new(p.x, -p.z, p.y),
        }
    }
}

pub use geom::model::{Element, ElementFailure, Model, SourceFile};

/// A model file reader.
pub trait SceneReader: Sync {
    /// Lower-case file extensions handled, without dot.
    fn extensions(&self) -> &'static [&'static str];
    /// Reads a file.
    fn read(&self, path: &Path, opts: &ImportOptions) -> Result<Model, ImportError>;
}

/// All built-in readers.
pub fn readers() -> Vec<Box<dyn SceneReader>> {
    vec![
        Box::new(formats::obj::ObjReader),
        Box::new(formats::ifc::IfcReader),
        Box::new(formats::mesh::StlReader),
        Box::new(formats::mesh::PlyReader),
        Box::new(formats::mesh::GltfReader),
        #[cfg(feature = "fbx")]
        Box::new(formats::fbx::FbxReader),
    ]
}

/// Reads a model file, choosing the reader by extension. Fails on empty models.
pub fn load(path: &Path, opts: &ImportOptions) -> Result<Model, ImportError> {
    let model = load_allow_empty(path, opts)?;
    if model.triangle_count() == 0 {
        return Err(ImportError::Empty {
            path: path.to_owned(),
        });
    }
    Ok(model)
}

/// As [`load`], but an empty model is not an error (for inspection).
pub fn load_allow_empty(path: &Path, opts: &ImportOptions) -> Result<Model, ImportError> {
    if !(opts.scale.is_finite() && opts.scale > 0.0) {
        return Err(ImportError::Option(format!(
            "scale must be a positive number, got {}",
            opts.scale
        )));
    }
    if !path.exists() {
        return Err(ImportError::Io {
            path: path.to_owned(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "file not found"),
        });
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let rs = readers();
    let reader = rs
        .iter()
        .find(|r| r.extensions().contains(&ext.as_str()))
        .ok_or_else(|| ImportError::UnsupportedFormat {
            path: path.to_owned(),
            ext: ext.clone(),
            supported: rs
                .iter()
                .flat_map(|r| r.extensions().iter())
                .copied()
                .collect::<Vec<_>>()
                .join(", "),
        })?;
    reader.read(path, opts)
}
