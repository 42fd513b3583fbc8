//! The embedded CPython: starting it as the venv's interpreter, loading the bridge's
//! Python modules, and turning Python exceptions into [`BridgeError`]s.

use pyo3::prelude::*;
use pyo3::types::PyList;
use std::path::Path;
use std::sync::OnceLock;

use super::BridgeError;
use crate::python_env::{site_packages, venv_dir};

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

static INIT: OnceLock<Result<(), String>> = OnceLock::new();

/// Starts CPython as the venv's own interpreter: `program_name` is the venv's
/// `bin/python`, so CPython reads its `pyvenv.cfg`, finds the base installation's
/// standard library (whatever PATH says) and puts the venv's site-packages on
/// `sys.path`. Returns without doing anything when an interpreter is already running.
fn initialize_as(python: &Path) -> Result<(), String> {
    use pyo3::ffi;
    use std::ffi::CString;
    let program = CString::new(python.as_os_str().as_encoded_bytes())
        .map_err(|_| format!("{}: path contains NUL", python.display()))?;
    // SAFETY: the documented PyConfig sequence (init, set, initialize, clear), run
    // once per process under INIT before any other Python API call of ours; the GIL
    // taken by initialisation is released at the end, as pyo3 expects.
    unsafe {
        if ffi::Py_IsInitialized() != 0 {
            return Ok(());
        }
        let mut config = std::mem::MaybeUninit::<ffi::PyConfig>::uninit();
        ffi::PyConfig_InitPythonConfig(config.as_mut_ptr());
        let mut config = config.assume_init();
        // Embedded use: leave the host's signal handlers alone.
        config.install_signal_handlers = 0;
        let status =
            ffi::PyConfig_SetBytesString(&mut config, &mut config.program_name, program.as_ptr());
        if ffi::PyStatus_Exception(status) != 0 {
            ffi::PyConfig_Clear(&mut config);
            return Err("cannot set the interpreter's program name".into());
        }
        let status = ffi::Py_InitializeFromConfig(&config);
        ffi::PyConfig_Clear(&mut config);
        if ffi::PyStatus_Exception(status) != 0 {
            return Err(format!("CPython failed to start as {}", python.display()));
        }
        ffi::PyEval_SaveThread();
    }
    Ok(())
}

/// Starts the embedded interpreter (once per process) as the venv's Python and checks
/// that the venv's site-packages is importable.
pub fn ensure_initialized() -> Result<(), BridgeError> {
    let r = INIT.get_or_init(|| {
        let venv = venv_dir();
        let sp = site_packages(&venv).map_err(|e| e.to_string())?;
        initialize_as(&venv.join("bin").join("python"))?;
        Python::with_gil(|py| -> PyResult<()> {
            // Also covers an interpreter someone else started before us.
            let sys = py.import("sys")?;
            let path = sys.getattr("path")?.downcast_into::<PyList>()?;
            let sp = sp.to_string_lossy();
            if !path.contains(sp.as_ref())? {
                path.insert(0, sp.as_ref())?;
            }
            Ok(())
        })
        .map_err(|e| format!("cannot prepare the embedded Python: {e}"))
    });
    r.clone().map_err(BridgeError::Python)
}
