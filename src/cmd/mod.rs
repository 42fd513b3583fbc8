//! One module per top-level command.

pub mod annotate;
pub mod bench;
pub mod bench_best_of;
pub mod bench_fuzz;
pub mod bench_iterations;
pub mod bench_members;
pub mod bench_trajopt;
pub mod collide;
pub mod cpu;
pub mod dataset;
pub mod demo;
pub mod distill;
pub mod eval;
pub mod generate;
pub mod info;
pub mod mbm;
pub mod plan;
pub mod plan_classical;
pub mod psd;
pub mod queries;
pub mod scene;
pub mod sweep;
pub mod train;
pub mod trajopt;
pub mod view;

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
/// file, the line and column, and the problem.
pub fn read_config<T: DeserializeOwned>(path: &Path) -> Result<T> {
    Ok(ambient_eval::harness::read_config(path)?)
}
