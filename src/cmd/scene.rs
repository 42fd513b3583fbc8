//! `ambient scene maze|shelf|mbm`: write generated or imported scene files.

use anyhow::Result;
use clap::{Args, Subcommand};
use std::path::PathBuf;

use ambient_scenes::arm::mbm::{load_problems, CylinderModel};
use ambient_scenes::arm::{files::write_mbm_set, ArmScene, ShelfConfig};
use ambient_scenes::{Maze, MazeConfig};

#[derive(Subcommand)]
pub enum SceneCommand {
    /// Generate a grid maze (the paper's 5 m x 5 m defaults) and write it as JSON.
    Maze(MazeArgs),
    /// Generate the procedural shelf-and-bin arm scene (no seed: the shipped default).
    Shelf(ShelfArgs),
    /// Import MotionBenchMaker problems: DIR/<scenario>/<index>.json and DIR/problems.json.
    Mbm(MbmArgs),
}

#[derive(Args)]
pub struct ShelfArgs {
    /// Output scene file.
    #[arg(long)]
    out: PathBuf,
    /// Generator seed; omitted, the shipped default scene (seed 0).
    #[arg(long)]
    seed: Option<u64>,
    /// Generator ranges as a TOML file (`ambient_scenes::arm::ShelfConfig`; unnamed fields
    /// keep their defaults; --seed overrides its `seed`).
    #[arg(long)]
    config: Option<PathBuf>,
}

#[derive(Args)]
pub struct MbmArgs {
    /// Problems file in the schema of shared/data/mbm/panda_mbm.json.
    #[arg(long)]
    problems: PathBuf,
    /// Cylinders as true cylinders, capsules, or VAMP's conventions.
    #[arg(long, default_value = "exact", value_parser = ["exact", "capsule", "vamp"])]
    cylinders: String,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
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
        SceneCommand::Shelf(a) => {
            let mut cfg = match &a.config {
                None => ShelfConfig::default(),
                Some(p) => super::read_config(p)?,
            };
            if let Some(seed) = a.seed {
                cfg.seed = seed;
            }
            let scene = ArmScene::generate_shelf(&cfg)?;
            super::ensure_parent(&a.out)?;
            scene.save(&a.out)?;
            println!(
                "{}: {} ({} obstacles, {} points of interest, {})",
                a.out.display(),
                scene.name(),
                scene.spec().obstacles.len(),
                scene.spec().points_of_interest.len(),
                scene.content_hash()
            );
            Ok(())
        }
        SceneCommand::Mbm(a) => {
            let model = CylinderModel::parse(&a.cylinders).expect("clap checks the value");
            let problems = load_problems(&a.problems, model)?;
            let set = write_mbm_set(&problems, &a.out)?;
            let valid = set.problems.iter().filter(|p| p.valid).count();
            println!(
                "{}: {} problems ({} valid), cylinders {}",
                a.out.join("problems.json").display(),
                set.problems.len(),
                valid,
                model.name()
            );
            Ok(())
        }
    }
}
