//! One module per top-level command.

pub mod annotate;
pub mod bench;
pub mod bench_trajopt;
pub mod collide;
pub mod dataset;
pub mod demo;
pub mod eval;
pub mod generate;
pub mod mbm;
pub mod plan;
pub mod plan_classical;
pub mod psd;
pub mod queries;
pub mod scene;
pub mod sweep;
pub mod train;
pub mod trajopt;

use anyhow::{Context, Result};
use serde::de::DeserializeOwned;
use std::path::Path;

use ambient_scenes::Maze;

/// The scene at `path`, or the paper's default maze.
pub fn load_scene(path: Option<&Path>) -> Result<Maze> {
    match path {
        Some(p) => Ok(Maze::load(p)?),
        None => Ok(Maze::default_maze()),
    }
}

/// Creates the parent folder of `path`.
pub fn ensure_parent(path: &Path) -> Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("{}: cannot create folder", parent.display()))?;
    }
    Ok(())
}

/// Reads the TOML config at `path` as `T`; a bad file gives one error line naming the
/// file, the line and column, and the problem (an unknown or mistyped field, say).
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
        anyhow::anyhow!(
            "{}: invalid config{at}: {}",
            path.display(),
            e.message().trim().replace('\n', " ")
        )
    })
}
