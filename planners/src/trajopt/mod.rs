//! Trajectory optimisation for the arm's D_p: B-spline trajectories ([`bspline`])
//! optimised for the paper's energy objective under distance constraints by a native
//! sequential convex programme ([`native`]), and the pipeline from a query to a
//! certified trajectory ([`pipeline`]).

pub mod bspline;
pub mod compare;
pub mod drake_judge;
pub mod native;
pub mod pipeline;
