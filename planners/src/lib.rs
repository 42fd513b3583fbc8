//! Planners for ambient, split as OMPL splits them: a [`space::BoxSpace`] (bounds,
//! distance, interpolation), a [`validity::StateValidityChecker`], a
//! [`validity::MotionValidator`], and planners that return a [`problem::Path`] or a
//! [`problem::PlanError`].
//!
//! - Native [`rrt::Rrt`] and [`rrt_connect::RrtConnect`], generic over the space
//!   dimension (the maze is 2-D, the arm will be 7-D).
//! - [`time_param`]: time parameterisation at per-axis velocity limits and resampling to
//!   `H` waypoints equally spaced in time, giving a [`plan::Plan`].
//! - [`bridge`]: OMPL's RRT/RRTConnect and Drake's GCS through embedded CPython (pyo3),
//!   in-process or in worker processes.
//!
//! ```
//! use ambient_planners::prelude::*;
//! use ambient_scenes::Maze;
//! use rand::SeedableRng;
//!
//! let maze = Maze::default_maze();
//! let checker = MazeValidity::new(&maze);
//! let si = SpaceInformation::new(BoxSpace::new([0.0; 2], [5.0; 2]), &checker, &checker);
//! let rrt = Rrt::new(RrtConfig::default());
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let path = rrt.solve(&si, [0.5, 0.5], [4.5, 4.5], &Termination::default(), &mut rng)?;
//! assert!(path.states.windows(2).all(|w| maze.segment_is_free(w[0], w[1])));
//! # Ok::<(), PlanError>(())
//! ```

pub mod arm_plan;
pub mod arm_validity;
pub mod bridge;
pub mod halton;
pub mod mbm_bench;
pub mod nearest;
pub mod plan;
pub mod problem;
pub mod python_env;
pub mod rrt;
pub mod rrt_connect;
pub mod shortcut;
pub mod space;
pub mod space_information;
pub mod time_param;
pub mod trajopt;
pub mod validity;

/// The types most callers need.
pub mod prelude {
    pub use crate::plan::Plan;
    pub use crate::problem::{Path, PlanError, Planner, Termination};
    pub use crate::rrt::{Rrt, RrtConfig};
    pub use crate::rrt_connect::{DynamicDomain, RrtConnect, RrtConnectConfig};
    pub use crate::space::BoxSpace;
    pub use crate::space_information::SpaceInformation;
    pub use crate::validity::{
        DiscreteMotionValidator, MazeValidity, MotionValidator, StateValidityChecker,
    };
}
