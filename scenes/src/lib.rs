//! Scenes for ambient: the paper's 2-D maze for a point robot, and the 7-DoF Panda arm
//! among shelves and bins ([`arm`]).
//!
//! A [`Maze`] is a set of axis-aligned wall boxes inside rectangular bounds, plus an
//! obstacle padding (metres) that every planner respects. Padding grows each wall box
//! by the same amount along each axis (an L∞ inflation), so the padded free space is
//! itself a union of boxes and [`Maze::free_boxes`] decomposes it exactly — the
//! regions Drake's GCS plans through.
//!
//! ```
//! use ambient_scenes::{Maze, MazeConfig};
//! let maze = Maze::generate(&MazeConfig { seed: 3, ..MazeConfig::default() })?;
//! assert!(maze.is_free([0.5, 0.5]));
//! assert!(!maze.is_free([0.0, 0.0])); // inside the outer wall
//! # Ok::<(), ambient_scenes::SceneError>(())
//! ```

pub mod aabb;
pub mod arm;
pub mod decomposition;
pub mod error;
pub mod generator;
pub mod io;
pub mod maze;
pub mod query_check;
pub mod sampler;
pub mod seed;

pub use aabb::Aabb;
pub use error::SceneError;
pub use generator::MazeConfig;
pub use maze::{Bounds2, Maze};
pub use query_check::QueryError;
pub use sampler::{Query, QuerySampler, SamplerConfig};
