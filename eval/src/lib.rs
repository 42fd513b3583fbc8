//! Evaluation for ambient: turns plans into the paper's figures, and the experiment
//! harness ([`harness`]) that trains, evaluates and sweeps planners on any
//! [`environment::Environment`] (the maze and the arm).
//!
//! Definitions (every report uses exactly these):
//! - **Success** ([`check_maze_plan`]): every waypoint and every straight segment between
//!   consecutive waypoints penetrates the unpadded walls (or leaves the bounds) by at
//!   most [`SuccessCriteria::penetration_threshold`] (maze: 0 m, checked exactly), the
//!   first waypoint is within the start tolerance of the start and the last within the
//!   goal tolerance of the goal (maze: 0.15 m, the paper's goal ball).
//! - **Smoothness** ([`Smoothness`]): the not-a-knot cubic spline through the H
//!   waypoints at t_k = k/(H − 1) (normalised duration T = 1 s, SciPy's `CubicSpline`
//!   default end condition), and (1/T)∫‖a(t)‖² dt computed exactly. Reported over
//!   successful plans, as the paper does, and over all plans.
//! - **Best-of-N** ([`select_best`]): of N candidates per query keep the one with the
//!   fewest colliding checks; ties: smallest maximum penetration, then lowest smoothness.
//!   A planner gets the same pick from [`best_of_n::pick_best`], which fully checks only
//!   the candidates a cheap lower bound ([`bound_arm_plan`]) leaves in the running.
//! - **Intervals**: 95 % Clopper–Pearson ([`clopper_pearson`]) for success rates,
//!   standard errors ([`mean_se`]) for means.
//!
//! ```
//! use ambient_eval::{check_maze_plan, Smoothness, SuccessCriteria};
//! use ambient_scenes::Maze;
//! let maze = Maze::default_maze();
//! let plan: Vec<f64> = (0..8).flat_map(|k| [0.5, 0.5 + 0.05 * k as f64]).collect();
//! let check = check_maze_plan(&maze, &plan, [0.5, 0.5], [0.5, 0.85], &SuccessCriteria::default());
//! assert!(check.success);
//! assert!(Smoothness::new(8).of_plan(&plan, 2) < 1e-20); // a straight line at constant speed
//! ```

pub mod best_of_n;
pub mod environment;
pub mod harness;
pub mod interval;
pub mod metrics;
pub mod pareto;
pub mod smoothness;
pub mod success;

pub use best_of_n::select_best;
pub use interval::{clopper_pearson, mean_se, Interval, MeanSe};
pub use metrics::{summarize, Metrics, CONFIDENCE};
pub use pareto::{pareto_front, plot_pareto, ParetoPoint, ParetoSeries, PlotError};
pub use smoothness::{Smoothness, TimedSmoothness};
pub use success::{
    bound_arm_plan, bound_arm_plan_batched, check_arm_plan, check_maze_plan, PlanCheck,
    SuccessCriteria, ARM_BOUND_SEGMENT_SAMPLES, ARM_PENETRATION_RESOLUTION,
};
