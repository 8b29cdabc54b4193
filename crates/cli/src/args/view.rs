//! `view`'s flags, into a [`view::ViewRequest`].

use std::path::PathBuf;

/// Arguments of `bim2scan view`.
#[derive(clap::Args, Debug, Clone)]
pub struct ViewFlags {
    /// Clouds (LAS, LAZ, PLY, E57, XYZ): scans, merged or per-class clouds.
    #[arg(required = true)]
    pub clouds: Vec<PathBuf>,
    /// Model (IFC or mesh) shown as a labelled mesh (toggleable); the points' distances to it
    /// become a colour mode.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The page to write.
    #[arg(long, short = 'o', default_value = "viewer.html")]
    pub out: PathBuf,
    /// Most points in the page: larger clouds are decimated to exactly this many (a seeded
    /// random subset, the same for the same inputs and seed).
    #[arg(long, default_value_t = view::DEFAULT_MAX_POINTS)]
    pub max_points: usize,
    /// Seed of the decimation.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// labels.json with the class names, colours and instances (default: the one beside the
    /// first cloud that has one, else the model's classes).
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Taxonomy file (TOML) replacing the built-in one, for the model's classes.
    #[arg(long)]
    pub taxonomy: Option<PathBuf>,
    /// Distances to the model are searched up to this far (m).
    #[arg(long, default_value_t = view::DEFAULT_MAX_DISTANCE_M)]
    pub max_distance: f64,
}

impl ViewFlags {
    /// The request these flags say.
    pub fn request(self) -> view::ViewRequest {
        view::ViewRequest {
            clouds: self.clouds,
            model: self.model,
            out: self.out,
            max_points: self.max_points,
            seed: self.seed,
            labels: self.labels,
            taxonomy: self.taxonomy,
            max_distance: self.max_distance,
        }
    }
}
