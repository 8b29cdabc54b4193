//! `bim2scan view`: one self-contained HTML page showing labelled clouds (and the labelled
//! model) in the browser, built on three.js (vendored in `assets/vendor` with its licence,
//! embedded in the page: nothing is fetched at view time).
//!
//! Stages: [`points::select`] reads the clouds one after the other and keeps a deterministic
//! random subset of at most `--max-points` points (the smallest seeded hashes); [`model`] loads
//! the model as `convert` does (triangles with their classes) and measures the kept points'
//! distances to it with `eval`'s search; [`page`] writes the page (typed [`page::PageMeta`] and
//! base64 typed arrays the viewer script reads).
#![deny(missing_docs)]

pub mod model;
pub mod page;
pub mod points;

use std::path::PathBuf;

/// Errors of `view`.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// A cloud could not be read.
    #[error(transparent)]
    Cloud(#[from] io::CloudError),
    /// The page could not be written.
    #[error(transparent)]
    Io(#[from] io::IoError),
    /// The model could not be loaded.
    #[error(transparent)]
    Import(#[from] import::ImportError),
    /// The taxonomy or labels.json could not be read.
    #[error(transparent)]
    Taxonomy(#[from] taxonomy::TaxonomyError),
    /// Bad arguments.
    #[error("{0}")]
    Invalid(String),
}

/// Most points in a page unless asked otherwise.
pub const DEFAULT_MAX_POINTS: usize = 2_000_000;
/// How far distances to the model are searched unless asked otherwise (m).
pub const DEFAULT_MAX_DISTANCE_M: f64 = 0.25;

/// What `bim2scan view` (and the demo) asks for: the clouds, the model and the page.
#[derive(Debug, Clone)]
pub struct ViewRequest {
    /// Clouds (LAS, LAZ, PLY, E57, XYZ): scans, merged or per-class clouds.
    pub clouds: Vec<PathBuf>,
    /// Model (IFC or mesh) shown as a labelled mesh (toggleable); the points' distances to it
    /// become a colour mode.
    pub model: Option<PathBuf>,
    /// The page to write.
    pub out: PathBuf,
    /// Most points in the page: larger clouds are decimated to exactly this many (a seeded
    /// random subset, the same for the same inputs and seed).
    pub max_points: usize,
    /// Seed of the decimation.
    pub seed: u64,
    /// labels.json with the class names, colours and instances (default: the one beside the
    /// first cloud that has one, else the model's classes).
    pub labels: Option<PathBuf>,
    /// Taxonomy file (TOML) replacing the built-in one, for the model's classes.
    pub taxonomy: Option<PathBuf>,
    /// Distances to the model are searched up to this far (m).
    pub max_distance: f64,
}

impl ViewRequest {
    /// The default settings for `clouds` into `out`.
    pub fn new(clouds: Vec<PathBuf>, out: PathBuf) -> ViewRequest {
        ViewRequest {
            clouds,
            model: None,
            out,
            max_points: DEFAULT_MAX_POINTS,
            seed: 0,
            labels: None,
            taxonomy: None,
            max_distance: DEFAULT_MAX_DISTANCE_M,
        }
    }
    /// With the model at `path`.
    pub fn model(mut self, path: &std::path::Path) -> ViewRequest {
        self.model = Some(path.to_owned());
        self
    }
}

/// What `view` wrote.
#[derive(Debug, Clone)]
pub struct ViewSummary {
    /// The page.
    pub out: PathBuf,
    /// Points in the page.
    pub points: usize,
    /// Points in the clouds.
    pub total_points: u64,
    /// Model triangles in the page.
    pub triangles: usize,
    /// Size of the page (bytes).
    pub bytes: u64,
}

impl ViewSummary {
    /// One line for the user.
    pub fn describe(&self) -> String {
        let model = match self.triangles {
            0 => String::new(),
            n => format!(", model {n} triangles"),
        };
        format!(
            "{}: {} of {} points{model}, {:.1} MB (open it in a browser; no network needed)",
            self.out.display(),
            self.points,
            self.total_points,
            self.bytes as f64 / 1e6
        )
    }
}

/// Writes the viewer page.
pub fn run(a: &ViewRequest) -> Result<ViewSummary, ViewError> {
    if a.max_points == 0 {
        return Err(ViewError::Invalid("max_points must be at least 1".into()));
    }
    if !(a.max_distance > 0.0) {
        return Err(ViewError::Invalid("max_distance must be positive".into()));
    }
    let labels = page::find_labels(a.labels.as_deref(), &a.clouds)?;
    let kept = points::select(&a.clouds, a.max_points, a.seed)?;
    let model = match &a.model {
        Some(m) => Some(model::ViewModel::load(m, a.taxonomy.as_deref())?),
        None => None,
    };
    let distances = model.as_ref().map(|m| m.distances(&kept, a.max_distance));
    let bytes = page::write(
        &a.out,
        &page::PageInputs {
            kept: &kept,
            labels: labels.as_ref(),
            model: model.as_ref(),
            distances: distances.as_deref(),
            seed: a.seed,
            title: &page::title(&a.clouds),
        },
    )?;
    Ok(ViewSummary {
        out: a.out.clone(),
        points: kept.len(),
        total_points: kept.total,
        triangles: model.as_ref().map_or(0, |m| m.triangles()),
        bytes,
    })
}
