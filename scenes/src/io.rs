//! Reading and writing scene files (JSON, see `docs/FORMATS.md`).

use std::path::Path;

use crate::error::SceneError;
use crate::maze::{Maze, MazeSpec};

impl Maze {
    /// Reads and validates a scene file.
    ///
    /// ```no_run
    /// let maze = ambient_scenes::Maze::load("scenes/assets/maze-seed0.json".as_ref())?;
    /// # Ok::<(), ambient_scenes::SceneError>(())
    /// ```
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        Self::from_json(&read_text(path)?, path)
    }

    /// Parses scene JSON; `path` names the source in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Self, SceneError> {
        let spec: MazeSpec = serde_json::from_str(text).map_err(|e| SceneError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::from_spec(spec, path)
    }

    /// Pretty JSON of the scene.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self.spec()).expect("maze spec serialises")
    }

    /// Writes the scene atomically (temporary file, then rename).
    pub fn save(&self, path: &Path) -> Result<(), SceneError> {
        write_text_atomic(path, &(self.to_json() + "\n"))
    }
}

/// The text of `path`, or a [`SceneError::Read`] naming it.
pub(crate) fn read_text(path: &Path) -> Result<String, SceneError> {
    std::fs::read_to_string(path).map_err(|source| SceneError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes `text` to `path` through a temporary file and a rename, so that a reader
/// never sees half a file.
pub(crate) fn write_text_atomic(path: &Path, text: &str) -> Result<(), SceneError> {
    let err = |source| SceneError::Write {
        path: path.to_path_buf(),
        source,
    };
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(err)
}
