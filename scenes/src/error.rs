//! Errors from reading or validating a scene.

use std::path::PathBuf;

/// What went wrong with a scene, naming the file and the field at fault.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The scene file could not be read.
    /// (The OS error is part of the message, not a chained source: printed once.)
    #[error("{}: cannot read scene file: {error}", path.display())]
    Read {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The scene file is not valid scene JSON.
    #[error("{}: not a valid {} file: {}", path.display(), kind_of(path), one_line(message))]
    Parse { path: PathBuf, message: String },
    /// A field holds a value the scene cannot use.
    // Values echo the file: control characters are escaped so the message stays one line.
    #[error("{}: field `{}` = {}: {}", path.display(), one_line(field), one_line(value), one_line(reason))]
    Invalid {
        path: PathBuf,
        field: String,
        value: String,
        reason: String,
    },
    /// A scene (or another JSON file of this crate's writers) could not be written.
    #[error("{}: cannot write: {error}", path.display())]
    Write {
        path: PathBuf,
        error: std::io::Error,
    },
}

/// What a file is, by its extension, for error messages.
fn kind_of(path: &std::path::Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()) {
        Some("urdf") => "URDF",
        Some("srdf") => "SRDF",
        _ => "scene",
    }
}

/// `text` with control characters escaped (`\n` for a newline): messages that echo a
/// bad file's content stay one line.
///
/// ```
/// assert_eq!(ambient_scenes::io::one_line("a\nb\tc"), "a\\nb\\tc");
/// ```
pub fn one_line(text: &str) -> String {
    text.chars()
        .flat_map(|c| {
            if c.is_control() {
                c.escape_default().collect::<Vec<_>>()
            } else {
                vec![c]
            }
        })
        .collect()
}
