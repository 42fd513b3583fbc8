//! Bridges to OMPL and Drake through embedded CPython (pyo3).
//!
//! - [`ompl`]: OMPL's RRT and RRTConnect, with OMPL's validity checker calling our
//!   Rust checker.
//! - [`drake_arm`]: Drake on an arm scene: reference kinematics, signed distances and IK.
//! - [`gcs`]: Drake's `GcsTrajectoryOptimization` over the maze's free-space boxes.
//! - [`worker`] and [`pool`]: the same planners in worker processes, so that both cores
//!   are used despite the GIL and a C++ abort inside Drake ends one job, not the run.
//!
//! The Python halves live in `python/ambient_bridge/` and are compiled into the binary.
//!
//! Everything that touches CPython (the planners themselves, [`interpreter`] and
//! [`worker`]) exists with the crate's `python` feature (on by default). Without it the
//! settings, the wire protocol and the worker pool remain, so crates that only read
//! files or talk to worker processes (the viewer) link no Python.

pub mod drake_arm;
pub mod gcs;
#[cfg(feature = "python")]
pub mod interpreter;
pub mod ompl;
pub mod pool;
pub mod protocol;
#[cfg(feature = "python")]
pub mod worker;

use std::path::PathBuf;

/// Failures of the Python bridges.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error("Python venv not found at {} (create it with `cargo xtask venv`, or set AMBIENT_VENV)", path.display())]
    VenvMissing { path: PathBuf },
    #[error("python: {0}")]
    Python(String),
    #[error("worker: {0}")]
    Worker(String),
}
