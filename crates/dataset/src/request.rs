//! What a data set is made of: the typed [`Request`] (recorded in `dataset.json`), and the
//! command line's [`DatasetArgs`] that builds it.

use crate::{DatasetError, Result};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A layout existing training code reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum, Default)]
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

impl std::str::FromStr for Layout {
    type Err = DatasetError;
    fn from_str(s: &str) -> Result<Self> {
        <Layout as clap::ValueEnum>::from_str(s, true).map_err(|_| {
            DatasetError::Invalid(format!(
                "layout must be pointcept, s3dis or semantic3d, got '{s}'"
            ))
        })
    }
}

/// What one scene of the data set is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum, Default)]
#[serde(rename_all = "lowercase")]
pub enum SceneKind {
    /// Every scan is a scene (in the scanner's own registration: world coordinates).
    #[default]
    Scan,
    /// Every plant is one scene: its scans merged (and subsampled with `--subsample-voxel`).
    Plant,
}

impl std::str::FromStr for SceneKind {
    type Err = DatasetError;
    fn from_str(s: &str) -> Result<Self> {
        <SceneKind as clap::ValueEnum>::from_str(s, true)
            .map_err(|_| DatasetError::Invalid(format!("scene must be scan or plant, got '{s}'")))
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

impl Default for Request {
    /// Three small generated plants, Pointcept layout, level 2, the default scanner at 1/20.
    fn default() -> Self {
        Request {
            layout: Layout::Pointcept,
            inputs: Inputs::Generated {
                count: 3,
                size: "small".into(),
                seed: 0,
                positions: None,
            },
            scanner: None,
            resolution: Some("1/20".into()),
            realism: survey::Realism::Scanner,
            scene: SceneKind::Scan,
            subsample_voxel: None,
            split: SplitFractions::default(),
            level: 2,
            taxonomy: None,
            split_seed: 0,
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
                    return Err(DatasetError::Invalid("--plants must be at least 1".into()));
                }
                if positions.is_some_and(|p| !(1..=u16::MAX as u32).contains(&p)) {
                    return Err(DatasetError::Invalid(
                        "--positions must be 1 to 65535".into(),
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
                        "--positions must be at least 1".into(),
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

/// `bim2scan dataset merge DIR`.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum DatasetCommand {
    /// Check every plant a data set's tasks wrote (parts, sizes, SHA-256), then write the split
    /// files, classes.json and dataset.json as a whole run does.
    Merge {
        /// The data set folder the tasks wrote.
        dir: PathBuf,
    },
    /// Make (a task's share of) the data set prepared in DIR (`--prepare`), from its
    /// parts/request.json: what the array tasks of `bim2scan cluster slurm DIR` run.
    Run {
        /// The data set folder.
        dir: PathBuf,
        /// --task, --tasks, --resume.
        #[command(flatten)]
        share: survey::TaskArgs,
    },
}

/// Arguments of `bim2scan dataset`.
#[derive(clap::Args, Debug, Clone)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct DatasetArgs {
    /// `merge DIR`: finish a data set made by tasks.
    #[command(subcommand)]
    pub command: Option<DatasetCommand>,
    /// Layout: pointcept (npy per scene), s3dis (Area_k/SCENE/Annotations), semantic3d (txt + labels).
    #[arg(long, value_enum, required = true)]
    pub layout: Option<Layout>,
    /// Output folder (made; must be empty or absent, except for tasks and --resume).
    #[arg(long, short = 'o', required = true)]
    pub out: Option<PathBuf>,
    /// --task, --tasks, --resume: a task's share of the plants, reusing finished ones.
    #[command(flatten)]
    pub share: survey::TaskArgs,
    /// Only check the request and record it in OUT/parts/request.json (for
    /// `bim2scan cluster slurm OUT`, whose tasks run `dataset run OUT`).
    #[arg(long)]
    pub prepare: bool,
    /// Generated plants (plant k has seed SEED + k).
    #[arg(long, default_value_t = 3, conflicts_with = "models")]
    pub plants: u32,
    /// Size of the generated plants: small, medium or large.
    #[arg(long, default_value = "small")]
    pub size: String,
    /// Seed of the first plant (and of the split assignment).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The user's own models (IFC, OBJ, glTF, PLY, STL, FBX) or survey files instead of
    /// generated plants. A model is scanned from STEM.survey.toml beside it if present,
    /// else from --positions automatic positions.
    #[arg(long, num_args = 1..)]
    pub models: Vec<PathBuf>,
    /// Scan positions per generated plant (default: the size's: small 4, medium 8, large 16),
    /// or automatic positions per model without a survey (default 4).
    #[arg(long)]
    pub positions: Option<u32>,
    /// Scanner preset or scanner file (default: the survey's, else faro-focus-s150).
    #[arg(long)]
    pub scanner: Option<String>,
    /// Angular resolution of every scan (1/4 … 1/40 of the scanner's finest, or a step).
    #[arg(long, default_value = "1/20")]
    pub resolution: String,
    /// Realism: none (ideal), scanner (measurement errors), full (plus as-built and registration).
    #[arg(long, value_enum, default_value_t = survey::Realism::Scanner)]
    pub realism: survey::Realism,
    /// Scenes: every scan, or every plant (its scans merged).
    #[arg(long, value_enum, default_value_t = SceneKind::Scan)]
    pub scene: SceneKind,
    /// Voxel subsampling of each scene (m), e.g. 0.02.
    #[arg(long)]
    pub subsample_voxel: Option<f64>,
    /// Plant fractions of train, val and test.
    #[arg(long, default_value = "0.7,0.15,0.15")]
    pub split: SplitFractions,
    /// Taxonomy level of the labels: 1, 2 or 3.
    #[arg(long, default_value_t = 2)]
    pub level: u8,
    /// Taxonomy TOML (default: the built-in one).
    #[arg(long)]
    pub taxonomy: Option<PathBuf>,
}

impl DatasetArgs {
    /// The request these arguments say.
    pub fn request(&self) -> Request {
        Request {
            layout: self.layout.unwrap_or_default(),
            inputs: if self.models.is_empty() {
                Inputs::Generated {
                    count: self.plants,
                    size: self.size.to_ascii_lowercase(),
                    seed: self.seed,
                    positions: self.positions,
                }
            } else {
                Inputs::Files {
                    paths: self.models.clone(),
                    positions: self.positions.unwrap_or(4),
                }
            },
            scanner: self.scanner.clone(),
            resolution: Some(self.resolution.clone()),
            realism: self.realism,
            scene: self.scene,
            subsample_voxel: self.subsample_voxel,
            split: self.split,
            level: self.level,
            taxonomy: self.taxonomy.clone(),
            split_seed: self.seed,
        }
    }

    /// Runs what the arguments say (a data set, a task's share, or `merge DIR`): the folder and
    /// the manifest (None for a task's share).
    pub fn run(
        &self,
        progress: &mut dyn survey::Progress,
    ) -> Result<(PathBuf, Option<crate::DatasetManifest>)> {
        match &self.command {
            Some(DatasetCommand::Merge { dir }) => {
                return Ok((dir.clone(), Some(crate::merge(dir, progress)?)));
            }
            Some(DatasetCommand::Run { dir, share }) => {
                let req = crate::parts::read_request(dir)?;
                let share = crate::Share {
                    task: share.task_share()?,
                    resume: share.resume,
                };
                return Ok((dir.clone(), crate::make_shared(&req, dir, share, progress)?));
            }
            None => {}
        }
        let out = self.out.clone().unwrap_or_default();
        if self.prepare {
            let req = self.request();
            req.check()?;
            crate::parts::claim(&out, &req)?;
            return Ok((out, None));
        }
        let m = crate::make_shared(&self.request(), &out, self.share()?, progress)?;
        Ok((out, m))
    }

    /// The share of the plants this run makes.
    pub fn share(&self) -> Result<crate::Share> {
        Ok(crate::Share {
            task: self.share.task_share()?,
            resume: self.share.resume,
        })
    }
}
