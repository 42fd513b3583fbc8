//! Errors from reading or validating a scene.

use std::path::PathBuf;

/// What went wrong with a scene, naming the file and the field at fault.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The scene file could not be read.
    #[error("{}: cannot read scene file: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The scene file is not valid scene JSON.
    #[error("{}: not a valid scene file: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    /// A field holds a value the scene cannot use.
    #[error("{}: field `{field}` = {value}: {reason}", path.display())]
    Invalid {
        path: PathBuf,
        field: String,
        value: String,
        reason: String,
    },
    /// The scene could not be written.
    #[error("{}: cannot write scene file: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}
