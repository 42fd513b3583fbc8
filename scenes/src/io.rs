//! Reading and writing scene files (JSON, see `docs/FORMATS.md`).

use std::path::Path;

pub use crate::error::one_line;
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
        let spec: MazeSpec = crate::io::parse_json(text).map_err(|message| SceneError::Parse {
            path: path.to_path_buf(),
            message,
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

/// Parses JSON `text` as `T`; an error names the field at fault and where it is
/// (`field `obstacles[3].pose.position`: invalid type: string "x", expected f64 at line
/// 40 column 22`), so a bad file can be fixed without guessing.
///
/// ```
/// let e = ambient_scenes::io::parse_json::<Vec<[f64; 2]>>("[[1, 2], [3, \"x\"]]").unwrap_err();
/// assert!(e.starts_with("field `[1][1]`:"), "{e}");
/// ```
pub fn parse_json<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        one_line(&if path.is_empty() || path == "." {
            e.inner().to_string()
        } else {
            format!("field `{path}`: {}", e.inner())
        })
    })
}

/// The text of `path` — gunzipped when its name ends in `.gz` (the shipped VAMP labels,
/// `scenes/assets/mbm/panda_mbm_vamp_truth.json.gz`) — or a [`SceneError::Read`] naming it.
///
/// ```
/// let dir = tempfile::tempdir()?;
/// let p = dir.path().join("a.json.gz");
/// let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
/// std::io::Write::write_all(&mut gz, b"[1, 2]")?;
/// std::fs::write(&p, gz.finish()?)?;
/// assert_eq!(ambient_scenes::io::read_text(&p)?, "[1, 2]");
/// std::fs::write(&p, b"not gzip")?;
/// assert!(ambient_scenes::io::read_text(&p).unwrap_err().to_string().contains("a.json.gz"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn read_text(path: &Path) -> Result<String, SceneError> {
    let read = || -> std::io::Result<String> {
        if path.extension().is_some_and(|e| e == "gz") {
            let mut text = String::new();
            let file = std::fs::File::open(path)?;
            std::io::Read::read_to_string(&mut flate2::read::GzDecoder::new(file), &mut text)?;
            Ok(text)
        } else {
            std::fs::read_to_string(path)
        }
    };
    read().map_err(|error| SceneError::Read {
        path: path.to_path_buf(),
        error,
    })
}

/// Writes `text` to `path` atomically ([`write_atomic`]).
pub(crate) fn write_text_atomic(path: &Path, text: &str) -> Result<(), SceneError> {
    write_atomic(path, text.as_bytes()).map_err(|error| SceneError::Write {
        path: path.to_path_buf(),
        error,
    })
}

/// Writes `bytes` to a temporary file beside `path` (named for this process, so
/// that concurrent writers — Ray tasks, parallel runs — never share one), syncs it
/// and renames it over `path`: a reader sees the old file or the complete new one.
/// A failed write (disk full, a folder in the way) leaves no temporary behind.
///
/// ```
/// let dir = tempfile::tempdir()?;
/// let p = dir.path().join("a.txt");
/// ambient_scenes::io::write_atomic(&p, b"hello")?;
/// assert_eq!(std::fs::read(&p)?, b"hello");
/// std::fs::create_dir_all(dir.path().join("b/inside"))?;
/// assert!(ambient_scenes::io::write_atomic(&dir.path().join("b"), b"x").is_err());
/// assert_eq!(std::fs::read_dir(dir.path())?.count(), 2); // a.txt and b/: no temporary
/// # Ok::<(), std::io::Error>(())
/// ```
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}
