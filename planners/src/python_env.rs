//! Finding the project's Python venv and preparing the embedded interpreter.
//!
//! The venv's location is [`ambient_venv`]'s rule (written once, shared with `cargo
//! xtask`, which creates it); this module re-exports it and starts the embedded
//! interpreter in it, so a built `ambient` binary needs no environment variables.

use pyo3::prelude::*;
use pyo3::types::PyList;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::bridge::BridgeError;

pub use ambient_venv::{cache_root, default_venv_dir, venv_dir, REQUIREMENTS};

/// First 16 hex digits of the SHA-256 of this build's requirements file.
pub fn requirements_hash() -> String {
    ambient_venv::requirements_hash(REQUIREMENTS.as_bytes())
}

/// The venv's Python executable.
pub fn venv_python() -> PathBuf {
    venv_dir().join("bin").join("python")
}

/// `lib/python3.X/site-packages` inside `venv`.
pub fn site_packages(venv: &Path) -> Result<PathBuf, BridgeError> {
    ambient_venv::site_packages(venv).ok_or_else(|| BridgeError::VenvMissing {
        path: venv.to_path_buf(),
    })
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
