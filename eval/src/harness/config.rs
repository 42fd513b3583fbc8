//! Reading typed TOML configs with one-line errors.

use serde::de::DeserializeOwned;
use std::path::Path;

use super::error::{Context, HarnessError, Result};

/// Reads the TOML config at `path` as `T`; a bad file gives one error line naming the
/// file, the line and column, the field's path (`field \`train.steps\``) and the problem
/// (an unknown or mistyped field, say).
///
/// ```
/// # let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("sweep.toml");
/// std::fs::write(&path, "out = \"runs/x\"\n[eval]\nqueries = \"many\"\n").unwrap();
/// let e = ambient_eval::harness::read_config::<ambient_eval::harness::SweepConfig>(&path);
/// let text = e.unwrap_err().to_string();
/// assert!(text.contains("sweep.toml: invalid config at line 3, column 11"), "{text}");
/// assert!(text.contains("field `eval.queries`"), "{text}");
/// std::fs::write(&path, "out = \"runs/x\"\n[train]\nsteps = -5\n").unwrap();
/// let e = ambient_eval::harness::read_config::<ambient_eval::harness::RunConfig>(&path);
/// let text = e.unwrap_err().to_string();
/// assert!(text.contains("line 3, column 9: field `train.steps`: invalid value: integer `-5`"), "{text}");
/// ```
pub fn read_config<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read config", path.display()))?;
    serde_path_to_error::deserialize(toml::Deserializer::new(&text)).map_err(|e| {
        // The path the JSON readers name too; empty when the file itself is at fault.
        let field = e.path().to_string();
        let field = match field.as_str() {
            "" | "." => String::new(),
            f => format!(" field `{f}`:"),
        };
        let e = e.into_inner();
        let at = e.span().map_or(String::new(), |span| {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            format!(" at line {line}, column {column}")
        });
        HarnessError::Invalid(format!(
            "{}: invalid config{at}:{field} {}",
            path.display(),
            e.message().trim().replace('\n', " ")
        ))
    })
}
