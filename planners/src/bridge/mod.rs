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

pub mod drake_arm;
pub mod gcs;
pub mod ompl;
pub mod pool;
pub mod protocol;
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

impl From<pyo3::PyErr> for BridgeError {
    /// Keeps the exception on one line; the traceback goes to the debug log.
    fn from(e: pyo3::PyErr) -> Self {
        use pyo3::types::PyTracebackMethods;
        pyo3::Python::with_gil(|py| {
            if let Some(tb) = e.traceback(py).and_then(|t| t.format().ok()) {
                tracing::debug!("python traceback:\n{tb}");
            }
        });
        BridgeError::Python(e.to_string())
    }
}

/// Loads one of the bridge's Python modules from the source compiled into the binary.
pub(crate) fn load_module<'py>(
    py: pyo3::Python<'py>,
    source: &str,
    name: &str,
) -> Result<pyo3::Bound<'py, pyo3::types::PyModule>, BridgeError> {
    use std::ffi::CString;
    let code = CString::new(source).map_err(|e| BridgeError::Python(e.to_string()))?;
    let file = CString::new(format!("{name}.py")).expect("no NUL in module name");
    let module = CString::new(name).expect("no NUL in module name");
    Ok(pyo3::types::PyModule::from_code(py, &code, &file, &module)?)
}
