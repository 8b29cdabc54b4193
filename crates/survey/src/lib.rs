//! The bim2scan survey engine: everything between "a survey file" and "the files of a survey".
//!
//! A survey TOML file or a HELIOS++ survey XML resolves, with [`Overrides`] from a command
//! line or a caller, to one typed [`Plan`] ([`Plan::resolve`]). [`run`] executes it in named
//! stages (load model, classify, as-built, scene, ground snap, materials, per-station scan into
//! sink chains, labels, manifest) and reports through a [`Progress`]. The `bim2scan` binary,
//! `demo`, `bench` and the Python package all call this crate; none re-implements a stage.
//!
//! ```no_run
//! let plan = survey::Plan::resolve(Some(std::path::Path::new("plant.survey.toml")), &survey::Overrides::default())?;
//! let summary = survey::run(&plan, &mut survey::Quiet::default())?;
//! println!("{} points", summary.points);
//! # Ok::<(), survey::SurveyError>(())
//! ```
#![deny(missing_docs)]

mod error;
pub mod file;
pub mod helios;
pub mod manifest;
pub mod mesh;
pub mod parts;
mod plan;
mod run;

pub use error::{Context, Result, SurveyError};
pub use file::GENERATED_SURVEY_RESOLUTION;
pub use file::{parse_position, write_generated_plant, SurveyFile};
pub use parts::{merge, TaskRequest, TaskShare};
pub use plan::{
    LegSettings, ModelInput, Overrides, Plan, Realism, RegistrationParams, StationPlan,
    DEFAULT_SCANNER,
};
pub use run::{
    load_model, run, run_on_model, Labelled, Progress, Quiet, ScanStart, ScanSummary, Summary,
};
