//! ML-ready data sets from bim2scan surveys.
//!
//! [`make`] turns a [`Request`] (generated plants or the user's models × their surveys, a
//! [`Layout`], the taxonomy level) into a folder that existing training code loads with the
//! class list as its only configuration: Pointcept's `DefaultDataset` (`.npy` per scene), the
//! original S3DIS tree (`Area_k/<scene>/Annotations/<class>_<n>.txt`) or Semantic3D's flat
//! `<scene>.txt` + `<scene>.labels`. Beside the scenes: `classes.json` ([`ClassesFile`]: ids,
//! colours, parents, per-split counts, class weights), `splits/<split>.json` and
//! `dataset.json` ([`DatasetManifest`]: inputs, seeds, settings, the generator's commit,
//! checksums). Plants are scanned one at a time by [`survey::run`] and each scene is written
//! and dropped before the next: memory is bounded by one scene. No feature carries a label:
//! colours are the intensity as grey.
//!
//! ```no_run
//! let args = dataset::Request { inputs: dataset::Inputs::Generated { count: 3, size: "small".into(), seed: 0, positions: None, variety: plantgen::Variety::Low }, ..Default::default() };
//! let m = dataset::make(&args, std::path::Path::new("data"), &mut survey::Quiet::default())?;
//! println!("{} scenes", m.scenes.len());
//! # Ok::<(), dataset::DatasetError>(())
//! ```
#![deny(missing_docs)]

mod classes;
pub mod diversity;
mod error;
mod layout;
mod make;
mod manifest;
pub mod npy;
pub mod parts;
mod positions;
mod request;
mod scene;
mod split;

pub use classes::{ClassEntry, ClassMap, ClassesFile, LevelClasses, SplitCounts};
pub use error::{DatasetError, Result};
pub use make::{make, make_prepared, make_shared, merge, prepare, Share};
pub use manifest::{DatasetManifest, FileRecord, Generator, PlantRecord, PlantSource, SceneRecord};
pub use positions::{automatic_positions, INSTRUMENT_HEIGHT_M};
pub use request::{
    Inputs, Layout, Request, SceneKind, SplitFractions, DEFAULT_LEVEL, DEFAULT_MODEL_POSITIONS,
    DEFAULT_PLANTS, DEFAULT_RESOLUTION, DEFAULT_SEED, DEFAULT_SIZE,
};
pub use scene::SceneData;
pub use split::{assign_splits, Split};
