//! `dataset`'s flags and its `merge` and `run` subcommands, into a [`dataset::Request`].

use super::choice;
use anyhow::Result;
use dataset::{DatasetManifest, Inputs, Layout, Request, SceneKind, SplitFractions};
use std::path::PathBuf;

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
        share: super::survey::TaskFlags,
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
    #[arg(long, value_parser = choice::<Layout>(), required = true)]
    pub layout: Option<Layout>,
    /// Output folder (made; must be empty or absent, except for tasks and --resume).
    #[arg(long, short = 'o', required = true)]
    pub out: Option<PathBuf>,
    /// --task, --tasks, --resume: a task's share of the plants, reusing finished ones.
    #[command(flatten)]
    pub share: super::survey::TaskFlags,
    /// Only check the request and record it in OUT/parts/request.json (for
    /// `bim2scan cluster slurm OUT`, whose tasks run `dataset run OUT`).
    #[arg(long)]
    pub prepare: bool,
    /// Generated plants (plant k has seed SEED + k).
    #[arg(long, default_value_t = dataset::DEFAULT_PLANTS, conflicts_with = "models")]
    pub plants: u32,
    /// Size of the generated plants: small, medium or large.
    #[arg(long, default_value = dataset::DEFAULT_SIZE)]
    pub size: String,
    /// Seed of the first plant (and of the split assignment).
    #[arg(long, default_value_t = dataset::DEFAULT_SEED)]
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
    /// Resolution setting of every scan, one the scanner lists (`bim2scan scanners --show NAME`;
    /// FARO: 1/1 … 1/32).
    #[arg(long, default_value = dataset::DEFAULT_RESOLUTION)]
    pub resolution: String,
    /// Realism: none (ideal), scanner (measurement errors), full (plus as-built and registration).
    #[arg(long, value_parser = choice::<survey::Realism>(), default_value_t = Request::default().realism)]
    pub realism: survey::Realism,
    /// Scenes: every scan, or every plant (its scans merged).
    #[arg(long, value_parser = choice::<SceneKind>(), default_value_t = Request::default().scene)]
    pub scene: SceneKind,
    /// Voxel subsampling of each scene (m), e.g. 0.02.
    #[arg(long)]
    pub subsample_voxel: Option<f64>,
    /// Plant fractions of train, val and test.
    #[arg(long, default_value_t = SplitFractions::default())]
    pub split: SplitFractions,
    /// Taxonomy level of the labels: 1, 2 or 3.
    #[arg(long, default_value_t = dataset::DEFAULT_LEVEL)]
    pub level: u8,
    /// Taxonomy TOML (default: the built-in one).
    #[arg(long)]
    pub taxonomy: Option<PathBuf>,
    /// How much generated plants differ from seed to seed: low, medium or high (see
    /// `generate plant --variety`).
    #[arg(long, value_parser = crate::args::choice::<plantgen::Variety>(), default_value_t = plantgen::Variety::default())]
    pub variety: plantgen::Variety,
    /// Seed of the plants' assignment to train, val and test (default: --seed), so the same
    /// plants can be split differently.
    #[arg(long)]
    pub split_seed: Option<u64>,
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
                    variety: self.variety,
                }
            } else {
                Inputs::Files {
                    paths: self.models.clone(),
                    positions: self.positions.unwrap_or(dataset::DEFAULT_MODEL_POSITIONS),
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
            split_seed: self.split_seed.unwrap_or(self.seed),
        }
    }

    /// Runs what the arguments say (a data set, a task's share, or `merge DIR`): the folder and
    /// the manifest (None for a task's share or a prepared request).
    pub fn run(
        self,
        progress: &mut dyn survey::Progress,
    ) -> Result<(PathBuf, Option<DatasetManifest>)> {
        let out = match self.command {
            Some(DatasetCommand::Merge { dir }) => {
                let m = dataset::merge(&dir, progress)?;
                return Ok((dir, Some(m)));
            }
            Some(DatasetCommand::Run { dir, share }) => {
                let share = dataset::Share::of(&share.request())?;
                let m = dataset::make_prepared(&dir, share, progress)?;
                return Ok((dir, m));
            }
            None => self.out.clone().unwrap_or_default(),
        };
        let req = self.request();
        if self.prepare {
            dataset::prepare(&req, &out)?;
            return Ok((out, None));
        }
        let share = dataset::Share::of(&self.share.request())?;
        let m = dataset::make_shared(&req, &out, share, progress)?;
        Ok((out, m))
    }
}
