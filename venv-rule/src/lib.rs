//! Where the project's pinned Python venv lives — the one rule `cargo xtask` creates it
//! by and every crate that needs it (the OMPL and Drake bridges, the viewer's meshcat
//! files, the tests) finds it by, so a built binary needs no environment variables:
//!
//! 1. `$AMBIENT_VENV` if set;
//! 2. else `<cache>/venv-<first 16 hex of sha256(python/requirements.txt)>`, where
//!    `<cache>` is `$AMBIENT_CACHE_DIR`, else `$XDG_CACHE_HOME/ambient`, else
//!    `~/.cache/ambient`.
//!
//! No dependency beyond `sha2`: the front door builds it before any venv exists.
//!
//! ```
//! let dir = ambient_venv::default_venv_dir();
//! assert!(dir.file_name().unwrap().to_string_lossy().starts_with("venv-"));
//! assert_eq!(ambient_venv::requirements_hash(b"").len(), 16);
//! ```

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// The pinned requirements this build was compiled with.
pub const REQUIREMENTS: &str = include_str!("../../python/requirements.txt");

/// First 16 hex digits of the SHA-256 of a requirements file's bytes.
pub fn requirements_hash(requirements: &[u8]) -> String {
    Sha256::digest(requirements)
        .iter()
        .take(8)
        .map(|b| format!("{b:02x}"))
        .collect()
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

/// The venv of the requirements `requirements` by the rule above (ignoring
/// `$AMBIENT_VENV`).
pub fn venv_dir_for(requirements: &[u8]) -> PathBuf {
    cache_root().join(format!("venv-{}", requirements_hash(requirements)))
}

/// The venv of this build's [`REQUIREMENTS`], ignoring `$AMBIENT_VENV`.
pub fn default_venv_dir() -> PathBuf {
    venv_dir_for(REQUIREMENTS.as_bytes())
}

/// The venv this process uses: `$AMBIENT_VENV`, else [`default_venv_dir`].
pub fn venv_dir() -> PathBuf {
    std::env::var_os("AMBIENT_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(default_venv_dir)
}

/// `lib/python3.X/site-packages` inside `venv`, if it has one.
pub fn site_packages(venv: &Path) -> Option<PathBuf> {
    std::fs::read_dir(venv.join("lib"))
        .ok()?
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("python"))
        .map(|e| e.path().join("site-packages"))
        .find(|sp| sp.is_dir())
}
