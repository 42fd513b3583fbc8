//! Reading typed TOML configs with one-line errors.

use serde::de::DeserializeOwned;
use std::path::Path;

use super::error::{Context, HarnessError, Result};

/// Reads the TOML config at `path` as `T`; a bad file gives one error line naming the
/// file, the line and column, and the problem (an unknown or mistyped field, say).
///
/// ```
/// # let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("sweep.toml");
/// std::fs::write(&path, "out = \"runs/x\"\n[eval]\nqueries = \"many\"\n").unwrap();
/// let e = ambient_eval::harness::read_config::<ambient_eval::harness::SweepConfig>(&path);
/// let text = e.unwrap_err().to_string();
/// assert!(text.contains("sweep.toml: invalid config at line 3, column 11"), "{text}");
/// ```
pub fn read_config<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read config", path.display()))?;
    toml::from_str(&text).map_err(|e| {
        let at = e.span().map_or(String::new(), |span| {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            format!(" at line {line}, column {column}")
        });
        HarnessError::Invalid(format!(
            "{}: invalid config{at}: {}",
            path.display(),
            e.message().trim().replace('\n', " ")
        ))
    })
}
