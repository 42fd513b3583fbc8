//! Dataset errors, each naming the file and what is wrong with it.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// (The OS error is part of the message, not a chained source: printed once.)
    #[error("{}: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{}: not a valid manifest: {message}", path.display())]
    Manifest { path: PathBuf, message: String },
    #[error("{}: {message}", path.display())]
    Shard { path: PathBuf, message: String },
    #[error("{}: tensor `{tensor}` has {found}, expected {expected}", path.display())]
    Shape {
        path: PathBuf,
        tensor: String,
        expected: String,
        found: String,
    },
    #[error("{}: manifest is for scene {expected}, but {found_file} is scene {found}", path.display())]
    SceneMismatch {
        path: PathBuf,
        expected: String,
        found_file: String,
        found: String,
    },
    #[error("{}: dataset is incomplete ({done} of {total} shards); rerun the same `ambient generate` command to resume", path.display())]
    Incomplete {
        path: PathBuf,
        done: usize,
        total: usize,
    },
    #[error("{}: holds a dataset generated with different parameters ({field}: {existing} there, {requested} now); choose another --out or remove it", path.display())]
    ParameterMismatch {
        path: PathBuf,
        field: String,
        existing: String,
        requested: String,
    },
    #[error(transparent)]
    Scene(#[from] ambient_scenes::SceneError),
    #[error(transparent)]
    Bridge(#[from] ambient_planners::bridge::BridgeError),
    #[error("{context}: {message}")]
    Invalid { context: String, message: String },
}

impl DatasetError {
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |error| DatasetError::Io { path, error }
    }
}

/// The error of a config field with a bad value: `config field `{field}` = {value}: {why}`.
pub(crate) fn invalid_field<T>(field: &str, value: String, why: &str) -> Result<T, DatasetError> {
    Err(DatasetError::Invalid {
        context: format!("config field `{field}` = {value}"),
        message: why.to_string(),
    })
}
