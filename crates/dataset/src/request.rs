//! What a data set is made of: the typed [`Request`] (recorded in `dataset.json`).

use crate::{DatasetError, Result};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A layout existing training code reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// `DIR/<split>/<scene>/*.npy`, what Pointcept's `DefaultDataset` reads.
    #[default]
    Pointcept,
    /// `DIR/Area_k/<scene>/Annotations/<class>_<n>.txt`, the original S3DIS tree.
    S3dis,
    /// One flat folder of `<scene>.txt` + `<scene>.labels`, as Semantic3D.
    Semantic3d,
}

geom::named!(Layout {
    Pointcept = "pointcept",
    S3dis = "s3dis",
    Semantic3d = "semantic3d",
});

impl std::str::FromStr for Layout {
    type Err = DatasetError;
    fn from_str(s: &str) -> Result<Self> {
        <Layout as geom::named::Named>::from_name(s).ok_or_else(|| {
            DatasetError::Invalid(format!(
                "layout must be pointcept, s3dis or semantic3d, got '{s}'"
            ))
        })
    }
}

/// What one scene of the data set is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SceneKind {
    /// Every scan is a scene (in the scanner's own registration: world coordinates).
    #[default]
    Scan,
    /// Every plant is one scene: its scans merged (and subsampled with `--subsample-voxel`).
    Plant,
}

geom::named!(SceneKind { Scan = "scan", Plant = "plant" });

impl std::str::FromStr for SceneKind {
    type Err = DatasetError;
    fn from_str(s: &str) -> Result<Self> {
        <SceneKind as geom::named::Named>::from_name(s)
            .ok_or_else(|| DatasetError::Invalid(format!("scene must be scan or plant, got '{s}'")))
    }
}

/// Where the plants come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Inputs {
    /// Generated plants: `count` of `size`, plant k with seed `seed + k`.
    Generated {
        /// Number of plants.
        count: u32,
        /// small, medium or large.
        size: String,
        /// Seed of the first plant.
        seed: u64,
        /// Scan positions per plant (None: the size's).
        #[serde(default)]
        positions: Option<u32>,
        /// How much the plants differ from seed to seed (`plantgen::Variety`).
        #[serde(default, skip_serializing_if = "plantgen::Variety::is_low")]
        variety: plantgen::Variety,
    },
    /// The user's files: models (IFC, OBJ, glTF …; scanned from the survey beside them,
    /// `<stem>.survey.toml`, else from automatic positions) or survey files.
    Files {
        /// The files, as given.
        paths: Vec<PathBuf>,
        /// Automatic positions per model without a survey.
        positions: u32,
    },
}

/// Fractions of the plants in train, validation and test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SplitFractions {
    /// Training.
    pub train: f64,
    /// Validation.
    pub val: f64,
    /// Test.
    pub test: f64,
}

impl Default for SplitFractions {
    fn default() -> Self {
        SplitFractions {
            train: 0.7,
            val: 0.15,
            test: 0.15,
        }
    }
}

impl std::fmt::Display for SplitFractions {
    /// `train,val,test`, as [`SplitFractions::from_str`](std::str::FromStr) reads them.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{},{},{}", self.train, self.val, self.test)
    }
}

impl std::str::FromStr for SplitFractions {
    type Err = DatasetError;
    fn from_str(s: &str) -> Result<Self> {
        let bad = || {
            DatasetError::Invalid(format!(
                "split '{s}' must be three fractions TRAIN,VAL,TEST ≥ 0 with a positive sum, e.g. 0.7,0.15,0.15"
            ))
        };
        let v: Vec<f64> = s
            .split(',')
            .map(|t| t.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| bad())?;
        let [train, val, test] = v[..] else {
            return Err(bad());
        };
        let f = SplitFractions { train, val, test };
        f.check().map_err(|_| bad())?;
        Ok(f)
    }
}

impl SplitFractions {
    /// Finite, ≥ 0, with a positive sum.
    pub fn check(&self) -> Result<()> {
        let v = [self.train, self.val, self.test];
        if v.iter().any(|x| !x.is_finite() || *x < 0.0) || v.iter().sum::<f64>() <= 0.0 {
            return Err(DatasetError::Invalid(format!(
                "split fractions must be ≥ 0 with a positive sum, got {},{},{}",
                self.train, self.val, self.test
            )));
        }
        Ok(())
    }
}

/// Everything that defines a data set (with the generator's commit, enough to remake it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Request {
    /// Output layout.
    pub layout: Layout,
    /// Plants.
    pub inputs: Inputs,
    /// Scanner preset name or scanner file (None: the survey's or the default preset).
    pub scanner: Option<String>,
    /// Angular resolution (`1/20`, `0.036deg` …).
    pub resolution: Option<String>,
    /// Realism level.
    pub realism: survey::Realism,
    /// Scan or plant scenes.
    pub scene: SceneKind,
    /// Voxel subsampling of each scene (m).
    pub subsample_voxel: Option<f64>,
    /// Plant fractions of the splits.
    pub split: SplitFractions,
    /// The taxonomy level of `segment` / the labels (1–3).
    pub level: u8,
    /// Taxonomy file (None: the built-in one).
    pub taxonomy: Option<PathBuf>,
    /// Seed of the split assignment.
    pub split_seed: u64,
}

/// Generated plants in a data set unless asked otherwise.
pub const DEFAULT_PLANTS: u32 = 3;
/// Size of the generated plants unless asked otherwise.
pub const DEFAULT_SIZE: &str = "small";
/// Seed of the first plant and of the split unless asked otherwise.
pub const DEFAULT_SEED: u64 = 0;
/// Resolution of every scan unless asked otherwise.
pub const DEFAULT_RESOLUTION: &str = "1/20";
/// Automatic positions per user model without a survey unless asked otherwise.
pub const DEFAULT_MODEL_POSITIONS: u32 = 4;
/// Taxonomy level of the labels unless asked otherwise.
pub const DEFAULT_LEVEL: u8 = 2;

impl Default for Request {
    /// Three small generated plants, Pointcept layout, level 2, the default scanner at 1/20.
    fn default() -> Self {
        Request {
            layout: Layout::Pointcept,
            inputs: Inputs::Generated {
                count: DEFAULT_PLANTS,
                size: DEFAULT_SIZE.into(),
                seed: DEFAULT_SEED,
                positions: None,
                variety: plantgen::Variety::default(),
            },
            scanner: None,
            resolution: Some(DEFAULT_RESOLUTION.into()),
            realism: survey::Realism::Scanner,
            scene: SceneKind::Scan,
            subsample_voxel: None,
            split: SplitFractions::default(),
            level: DEFAULT_LEVEL,
            taxonomy: None,
            split_seed: DEFAULT_SEED,
        }
    }
}

impl Request {
    /// Checks the settings that need no file.
    pub fn check(&self) -> Result<()> {
        if !(1..=3).contains(&self.level) {
            return Err(DatasetError::Invalid(format!(
                "level must be 1, 2 or 3, got {}",
                self.level
            )));
        }
        self.split.check()?;
        if let Some(v) = self.subsample_voxel {
            if !(v > 0.0 && v.is_finite()) {
                return Err(DatasetError::Invalid(format!(
                    "subsample voxel must be a positive size in metres, got {v}"
                )));
            }
        }
        match &self.inputs {
            Inputs::Generated {
                count,
                size,
                positions,
                ..
            } => {
                if *count == 0 {
                    return Err(DatasetError::Invalid(
                        "the number of plants must be at least 1".into(),
                    ));
                }
                if positions.is_some_and(|p| !(1..=u16::MAX as u32).contains(&p)) {
                    return Err(DatasetError::Invalid(
                        "positions per plant must be 1 to 65535".into(),
                    ));
                }
                size.parse::<plantgen::Size>()
                    .map_err(DatasetError::Invalid)?;
            }
            Inputs::Files { paths, positions } => {
                if paths.is_empty() {
                    return Err(DatasetError::Invalid("no model file given".into()));
                }
                if *positions == 0 {
                    return Err(DatasetError::Invalid(
                        "positions per model must be at least 1".into(),
                    ));
                }
                for p in paths {
                    if !p.is_file() {
                        return Err(DatasetError::Invalid(format!(
                            "{}: no such model or survey file",
                            p.display()
                        )));
                    }
                }
            }
        }
        Ok(())
    }
}
