//! `dataset.json`: what a data set was made from and of, enough to remake it.

use crate::{Request, Split};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The program that wrote the data set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Generator {
    /// `bim2scan`.
    pub name: String,
    /// Version.
    pub version: String,
    /// Git commit it was built from ("unknown" outside a checkout).
    pub commit: String,
}

impl Generator {
    /// This build.
    pub fn this() -> Generator {
        Generator {
            name: "bim2scan".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            commit: env!("BIM2SCAN_COMMIT").into(),
        }
    }
}

/// Where a plant came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum PlantSource {
    /// `bim2scan generate plant --size SIZE --seed SEED`.
    Generated {
        /// Size.
        size: String,
        /// Seed of the layout and of the survey.
        seed: u64,
    },
    /// A user's model or survey file.
    File {
        /// The file as given.
        path: String,
        /// Its SHA-256.
        sha256: String,
        /// The survey used: the file itself, the one beside the model, or "automatic".
        survey: String,
    },
}

/// A file of the data set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileRecord {
    /// Path relative to the data set folder.
    pub path: String,
    /// Size in bytes.
    pub bytes: u64,
    /// SHA-256.
    pub sha256: String,
}

impl FileRecord {
    /// Records `rel` under `root`.
    pub fn of(root: &Path, rel: &str) -> crate::Result<FileRecord> {
        let p = root.join(rel);
        let bytes = std::fs::metadata(&p).map_err(crate::error::os(&p))?.len();
        Ok(FileRecord {
            path: rel.to_string(),
            bytes,
            sha256: io::sha256_file(&p)?,
        })
    }
}

/// A plant of the data set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantRecord {
    /// `plant_000` … or the model's stem.
    pub name: String,
    /// Its split.
    pub split: Split,
    /// Where it came from.
    pub source: PlantSource,
    /// The model as scanned (generated plants: written into the data set).
    pub model: Option<FileRecord>,
    /// Its `labels.json` (classes and instances: instance id → GlobalId).
    pub labels: FileRecord,
    /// Scanner preset or file.
    pub scanner: String,
    /// Scans of its survey.
    pub scans: usize,
    /// Seed of its survey.
    pub survey_seed: u64,
}

/// A scene of the data set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneRecord {
    /// Scene name.
    pub name: String,
    /// Its path as `splits/<split>.json` lists it.
    pub path: String,
    /// Its split.
    pub split: Split,
    /// Its plant.
    pub plant: String,
    /// The scan (station) index, for scan scenes.
    pub scan: Option<usize>,
    /// Points.
    pub points: u64,
    /// World coordinates = file coordinates + offset (Semantic3D centres each scene).
    pub offset: [f64; 3],
    /// Its files.
    pub files: Vec<FileRecord>,
}

/// `dataset.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DatasetManifest {
    /// `bim2scan-dataset`.
    pub format: String,
    /// Format version (1).
    pub format_version: u32,
    /// Who wrote it.
    pub generator: Generator,
    /// The request (inputs, seeds, scanner, realism, level, layout).
    pub request: Request,
    /// Taxonomy source.
    pub taxonomy: String,
    /// The plants.
    pub plants: Vec<PlantRecord>,
    /// The scenes, in plant and scan order.
    pub scenes: Vec<SceneRecord>,
    /// Points of every scene.
    pub points: u64,
    /// `classes.json`, `splits/*.json` and the layout's shared files.
    pub files: Vec<FileRecord>,
    /// How different the test plants are from the training plants (None without both).
    #[serde(default)]
    pub diversity: Option<crate::diversity::Diversity>,
}

impl DatasetManifest {
    /// Reads a `dataset.json`.
    pub fn read(path: &Path) -> crate::Result<DatasetManifest> {
        let text = std::fs::read_to_string(path).map_err(crate::error::os(path))?;
        serde_json::from_str(&text).map_err(|e| {
            crate::DatasetError::Invalid(format!("{}: not a dataset.json: {e}", path.display()))
        })
    }
    /// One line about the data set: plants, scenes per split, points.
    pub fn describe(&self) -> String {
        let per_split = Split::ALL.map(|s| format!("{} {}", self.scenes_of(s).count(), s.name()));
        let diversity = self.diversity.as_ref().map_or(String::new(), |d| {
            format!(
                "; nearest-training-point label transfer scores L2 mIoU {:.2} on the test split",
                d.nearest_transfer_l2_miou
            )
        });
        format!(
            "{} plants, {} scenes ({}), {} points; classes.json, dataset.json{diversity}",
            self.plants.len(),
            self.scenes.len(),
            per_split.join(", "),
            self.points
        )
    }
    /// The scenes of `split`.
    pub fn scenes_of(&self, split: Split) -> impl Iterator<Item = &SceneRecord> {
        self.scenes.iter().filter(move |s| s.split == split)
    }
}
