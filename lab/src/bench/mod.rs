//! The benchmarks behind `ambient bench …`, one module each: a config, `run`, a report.
//!
//! Times are wall-clock on this process's threads; each report records what it ran
//! with, and every figure in docs/BENCHMARKS.md names the command that produced it.

pub mod arm_iterations;
pub mod best_of;
pub mod ik;
pub mod mbm;
pub mod members;
pub mod nearest;
pub mod rrt;
pub mod stats;
pub mod trajopt;
pub mod unet;
