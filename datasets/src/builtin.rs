//! [`BuiltInScene`]: the scenes that ship with the project, by the names sweep files,
//! checkpoints and the Python API use for them.

use serde::{Deserialize, Serialize};

use ambient_scenes::arm::ArmScene;
use ambient_scenes::Maze;

use crate::DatasetScene;

/// A built-in scene: the paper's maze or the default shelf. Where the project needs a
/// scene nobody named — a sweep generating data, a checkpoint evaluated without
/// `--scene` — this is the choice, made once.
///
/// ```
/// use ambient_datasets::BuiltInScene;
/// assert_eq!(BuiltInScene::for_dof(7), BuiltInScene::Shelf);
/// assert_eq!(BuiltInScene::for_dof(2).scene().dof(), 2);
/// assert_eq!(BuiltInScene::Shelf.name(), "shelf");
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BuiltInScene {
    /// The paper's 2-D maze (`Maze::default_maze`, `ambient generate maze`).
    #[default]
    Maze,
    /// The 7-DoF Panda in the default shelf scene (`ArmScene::default_shelf`,
    /// `ambient generate shelf`).
    Shelf,
}

impl BuiltInScene {
    /// Its name in sweep files and the Python API (`maze`, `shelf`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Maze => "maze",
            Self::Shelf => "shelf",
        }
    }

    /// The built-in scene a planner of `dof` coordinates per waypoint runs in: the
    /// shelf for 7 (the Panda's joints), else the maze.
    pub fn for_dof(dof: usize) -> Self {
        if dof == 7 {
            Self::Shelf
        } else {
            Self::Maze
        }
    }

    /// The scene itself.
    pub fn scene(self) -> DatasetScene {
        match self {
            Self::Maze => DatasetScene::Maze(Box::new(Maze::default_maze())),
            Self::Shelf => DatasetScene::Arm(Box::new(ArmScene::default_shelf())),
        }
    }
}
