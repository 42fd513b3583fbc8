//! Finding the project's Python venv.
//!
//! The venv's location is [`ambient_venv`]'s rule (written once, shared with `cargo
//! xtask`, which creates it); this module re-exports it with the paths the bridges
//! need. Starting the embedded interpreter in it is `bridge::interpreter`'s job (the
//! `python` feature), so a built `ambient` binary needs no environment variables.

use std::path::{Path, PathBuf};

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
