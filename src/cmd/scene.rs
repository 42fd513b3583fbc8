//! `ambient scene maze`: write a generated maze to a scene file.

use anyhow::Result;
use clap::{Args, Subcommand};
use std::path::PathBuf;

use ambient_scenes::{Maze, MazeConfig};

#[derive(Subcommand)]
pub enum SceneCommand {
    /// Generate a grid maze (the paper's 5 m x 5 m defaults) and write it as JSON.
    Maze(MazeArgs),
}

#[derive(Args)]
pub struct MazeArgs {
    /// Output scene file.
    #[arg(long)]
    out: PathBuf,
    /// Generator seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Cells along x and y.
    #[arg(long, default_value_t = 5)]
    cells: usize,
    /// Interior walls removed after the spanning tree.
    #[arg(long, default_value_t = MazeConfig::default().extra_openings)]
    extra_openings: usize,
}

pub fn run(c: SceneCommand) -> Result<()> {
    match c {
        SceneCommand::Maze(a) => {
            let maze = Maze::generate(&MazeConfig {
                seed: a.seed,
                rows: a.cells,
                cols: a.cells,
                extra_openings: a.extra_openings,
                ..MazeConfig::default()
            })?;
            super::ensure_parent(&a.out)?;
            maze.save(&a.out)?;
            println!(
                "{}: {} ({} walls, {} free boxes, {})",
                a.out.display(),
                maze.name(),
                maze.walls().len(),
                maze.free_boxes().len(),
                maze.content_hash()
            );
            Ok(())
        }
    }
}
