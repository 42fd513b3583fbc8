//! The viewer's errors: each names the file, the field and the value.

use std::path::PathBuf;

/// Why a view could not be built, served or written.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// A file could not be read or written. (The OS error is in the message and not
    /// chained as a source, so it is printed once.)
    #[error("{}: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// A file's content is unusable: `field` holds `value`, which breaks `reason`.
    #[error("{}: {field} = {value}: {reason}", path.display())]
    Invalid {
        path: PathBuf,
        field: String,
        value: String,
        reason: String,
    },
    /// A command-line or library argument is unusable.
    #[error("{argument} = {value}: {reason}")]
    Argument {
        argument: String,
        value: String,
        reason: String,
    },
    /// A scene file could not be read.
    #[error(transparent)]
    Scene(#[from] ambient_scenes::SceneError),
    /// A dataset could not be opened.
    #[error(transparent)]
    Dataset(#[from] ambient_datasets::DatasetError),
    /// The meshcat viewer files were not found.
    #[error("the meshcat viewer files are not in {}: {reason} (run `cargo xtask venv`, which installs the pinned meshcat wheel)", path.display())]
    ViewerFiles { path: PathBuf, reason: String },
    /// A command could not be encoded.
    #[error("encoding a meshcat command: {0}")]
    Encode(#[from] rmp_serde::encode::Error),
}

impl ViewerError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ViewerError::Io {
            path: path.into(),
            error: source,
        }
    }

    pub(crate) fn argument(argument: &str, value: impl ToString, reason: impl ToString) -> Self {
        ViewerError::Argument {
            argument: argument.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }

    pub(crate) fn invalid(
        path: impl Into<PathBuf>,
        field: impl ToString,
        value: impl ToString,
        reason: impl ToString,
    ) -> Self {
        ViewerError::Invalid {
            path: path.into(),
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }
}

/// The viewer's result type.
pub type Result<T, E = ViewerError> = std::result::Result<T, E>;
