//! One module per top-level command.

pub mod annotate;
pub mod bench;
pub mod bench_best_of;
pub mod bench_fuzz;
pub mod bench_iterations;
pub mod bench_trajopt;
pub mod collide;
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

use anyhow::{bail, Context, Result};
use serde::de::DeserializeOwned;
use std::path::Path;

use ambient_datasets::generate::Runtime;
use ambient_eval::environment::Environment;
use ambient_nmp::diffusion::Sampler;
use ambient_planners::bridge::pool::WorkerCommand;
use ambient_scenes::arm::ArmScene;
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

/// Worker processes are this binary's hidden `bridge-worker` command.
pub fn runtime(workers: Option<usize>) -> Result<Runtime> {
    let workers =
        workers.unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()));
    if workers == 0 {
        bail!("--workers 0: need at least one worker");
    }
    // Ignore the error when a pool already exists (the demo generates twice).
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(workers)
        .build_global();
    Ok(Runtime {
        worker: WorkerCommand::current_exe(&["bridge-worker"])
            .context("cannot locate the ambient executable for worker processes")?,
        workers,
        progress: true,
    })
}

/// The device named by `--device`.
pub fn device(name: &str) -> Result<tch::Device> {
    Ok(ambient_eval::harness::device(name)?)
}

/// `--diffusion-sampler`'s value (grammar: [`Sampler`]'s `FromStr`).
pub fn parse_sampler(text: &str) -> std::result::Result<Sampler, String> {
    text.parse()
}

/// The evaluation scene: `--scene`, else the default scene for the checkpoint's dof.
pub fn environment(scene: Option<&Path>, ckpt: &Path) -> Result<Box<dyn Environment>> {
    Ok(ambient_eval::harness::environment_for(scene, ckpt)?)
}

/// `scene`, or the shipped default shelf.
pub fn load_arm_scene(scene: Option<&Path>) -> Result<ArmScene> {
    Ok(match scene {
        Some(p) => ArmScene::load(p)?,
        None => ArmScene::default_shelf(),
    })
}
