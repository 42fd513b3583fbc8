//! The Python API of ambient: the extension module `ambient._ambient`, which the
//! `ambient` package (`python/ambient/`) re-exports. Scenes, the arm's kinematics
//! and batched collision checks, the native planners, datasets, trained diffusion
//! planners, the metrics, and shard-level dataset generation and per-run sweeps for Ray — each a thin
//! layer over the crates, taking and returning numpy arrays.
//!
//! The crates stay free of Python: everything pyo3 lives here. Errors from the
//! crates become `ambient.AmbientError` with the CLI's one-line message; bad numpy
//! input raises `TypeError` (dtype) or `ValueError` (shape, value) naming the
//! argument. Long calls release the GIL.
//!
//! Built with maturin (`python/pyproject.toml`); `cargo xtask` installs it into the
//! project's venv.

use pyo3::prelude::*;

pub mod convert;
pub mod datasets;
pub mod generate;
pub mod metrics;
pub mod nmp;
pub mod planners;
pub mod scenes;
pub mod sweep;

/// The extension module.
#[pymodule]
fn _ambient(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("AmbientError", py.get_type::<convert::AmbientError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<scenes::Maze>()?;
    m.add_class::<scenes::ArmScene>()?;
    m.add_function(wrap_pyfunction!(scenes::load_scene, m)?)?;
    m.add_function(wrap_pyfunction!(planners::rrt, m)?)?;
    m.add_function(wrap_pyfunction!(planners::rrt_connect, m)?)?;
    m.add_function(wrap_pyfunction!(planners::shortcut, m)?)?;
    m.add_function(wrap_pyfunction!(planners::trajopt, m)?)?;
    m.add_function(wrap_pyfunction!(planners::time_parameterize, m)?)?;
    m.add_class::<datasets::Dataset>()?;
    m.add_class::<nmp::DiffusionPlanner>()?;
    m.add_function(wrap_pyfunction!(metrics::check_plan, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::smoothness, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::best_of_n, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::success_interval, m)?)?;
    m.add_class::<generate::GenerationJob>()?;
    m.add_function(wrap_pyfunction!(generate::serve_bridge_worker, m)?)?;
    m.add_class::<sweep::Sweep>()?;
    Ok(())
}
