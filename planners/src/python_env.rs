//! Finding the project's Python venv and preparing the embedded interpreter.
//!
//! The venv lives outside the clone, keyed by a hash of `python/requirements.txt`, so
//! every clone and CI run with the same pins shares it. `cargo xtask` creates it; this
//! module finds it by the same rule, so a built `ambient` binary needs no environment
//! variables:
//!
//! 1. `$AMBIENT_VENV` if set;
//! 2. else `<cache>/venv-<first 16 hex of sha256(requirements.txt)>`, where `<cache>` is
//!    `$AMBIENT_CACHE_DIR`, else `$XDG_CACHE_HOME/ambient`, else `~/.cache/ambient`.

use pyo3::prelude::*;
use pyo3::types::PyList;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::bridge::BridgeError;

/// The pinned requirements this build was compiled with.
pub const REQUIREMENTS: &str = include_str!("../../python/requirements.txt");

/// First 16 hex digits of the SHA-256 of the requirements file.
pub fn requirements_hash() -> String {
    let digest = Sha256::digest(REQUIREMENTS.as_bytes());
    digest.iter().take(8).map(|b| format!("{b:02x}")).collect()
}

/// The folder that holds the venvs.
pub fn cache_root() -> PathBuf {
    if let Some(p) = std::env::var_os("AMBIENT_CACHE_DIR") {
        return PathBuf::from(p);
    }
    if let Some(p) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(p).join("ambient");
    }
    let home = std::env::var_os("HOME").unwrap_or_else(|| "/tmp".into());
    PathBuf::from(home).join(".cache").join("ambient")
}

/// The venv path by the rule above, ignoring `$AMBIENT_VENV`.
pub fn default_venv_dir() -> PathBuf {
    cache_root().join(format!("venv-{}", requirements_hash()))
}

/// The venv this process uses.
pub fn venv_dir() -> PathBuf {
    std::env::var_os("AMBIENT_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(default_venv_dir)
}

/// The venv's Python executable.
pub fn venv_python() -> PathBuf {
    venv_dir().join("bin").join("python")
}

/// `lib/python3.X/site-packages` inside `venv`.
pub fn site_packages(venv: &Path) -> Result<PathBuf, BridgeError> {
    let lib = venv.join("lib");
    let missing = || BridgeError::VenvMissing {
        path: venv.to_path_buf(),
    };
    let entries = std::fs::read_dir(&lib).map_err(|_| missing())?;
    for e in entries.flatten() {
        let name = e.file_name();
        if name.to_string_lossy().starts_with("python") {
            let sp = e.path().join("site-packages");
            if sp.is_dir() {
                return Ok(sp);
            }
        }
    }
    Err(missing())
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
