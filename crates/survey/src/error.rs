//! The survey library's error type: every stage's error, plus plan and file problems that
//! name the file, the setting or the leg and say what to do.

use std::path::PathBuf;

/// Errors of planning or running a survey.
#[derive(Debug, thiserror::Error)]
pub enum SurveyError {
    /// A model file could not be imported.
    #[error(transparent)]
    Import(#[from] import::ImportError),
    /// An output could not be written.
    #[error(transparent)]
    Io(#[from] io::IoError),
    /// The simulation failed or was interrupted.
    #[error(transparent)]
    Sim(#[from] sim::SimError),
    /// A scanner file or setting is invalid.
    #[error(transparent)]
    Scanner(#[from] scanner::ScannerError),
    /// A taxonomy file is invalid.
    #[error(transparent)]
    Taxonomy(#[from] taxonomy::TaxonomyError),
    /// A material table is invalid.
    #[error(transparent)]
    Materials(#[from] sim::materials::MaterialError),
    /// An operating-system error (with context from [`Context`]).
    #[error(transparent)]
    Os(#[from] std::io::Error),
    /// A survey file could not be parsed.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An invalid setting or input, with what to do.
    #[error("{0}")]
    Invalid(String),
    /// An error with the place it happened.
    #[error("{context}: {source}")]
    Context {
        /// Where (a file, a leg …).
        context: String,
        /// The error.
        #[source]
        source: Box<SurveyError>,
    },
}

impl SurveyError {
    /// The error of a run stopped by the user, for callers that stop between scans (a data
    /// set between its scenes) as the simulation does between pulses.
    pub fn interrupted() -> SurveyError {
        SurveyError::Sim(sim::SimError::Interrupted)
    }
    /// The run was stopped by the user (Ctrl-C): unfinished files were removed.
    pub fn is_interrupted(&self) -> bool {
        match self {
            SurveyError::Sim(sim::SimError::Interrupted) => true,
            SurveyError::Context { source, .. } => source.is_interrupted(),
            _ => false,
        }
    }
}

/// Results of the survey library.
pub type Result<T, E = SurveyError> = std::result::Result<T, E>;

/// A [`SurveyError::Invalid`] from a format string.
macro_rules! invalid {
    ($($t:tt)*) => { $crate::error::SurveyError::Invalid(format!($($t)*)) };
}

/// Returns a [`SurveyError::Invalid`] from a format string.
macro_rules! bail {
    ($($t:tt)*) => { return Err($crate::error::invalid!($($t)*).into()) };
}
pub(crate) use {bail, invalid};

/// Adds where an error happened (as anyhow's `with_context`).
pub trait Context<T> {
    /// Wraps the error with the context `f` gives.
    fn with_context<F: FnOnce() -> String>(self, f: F) -> Result<T>;
}

impl<T, E: Into<SurveyError>> Context<T> for std::result::Result<T, E> {
    fn with_context<F: FnOnce() -> String>(self, f: F) -> Result<T> {
        self.map_err(|e| SurveyError::Context {
            context: f(),
            source: Box::new(e.into()),
        })
    }
}
