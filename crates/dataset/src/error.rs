//! The data set's error type.

/// Errors of making a data set.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A survey could not be planned or run.
    #[error(transparent)]
    Survey(#[from] survey::SurveyError),
    /// A model could not be imported.
    #[error(transparent)]
    Import(#[from] import::ImportError),
    /// A taxonomy file is invalid.
    #[error(transparent)]
    Taxonomy(#[from] taxonomy::TaxonomyError),
    /// A file could not be written.
    #[error(transparent)]
    Io(#[from] io::IoError),
    /// A cloud could not be read back.
    #[error(transparent)]
    Cloud(#[from] io::CloudError),
    /// A file system operation failed.
    #[error("{path}: {source}")]
    Os {
        /// The file or folder.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// An invalid setting or input, with what to do.
    #[error("{0}")]
    Invalid(String),
}

impl DatasetError {
    /// The run was stopped by the user (Ctrl-C).
    pub fn is_interrupted(&self) -> bool {
        matches!(self, DatasetError::Survey(s) if s.is_interrupted())
    }
}

/// Result of this crate.
pub type Result<T, E = DatasetError> = std::result::Result<T, E>;

/// Wraps an operating-system error with its path.
pub(crate) fn os(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |source| DatasetError::Os {
        path: path.display().to_string(),
        source,
    }
}
