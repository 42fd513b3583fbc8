//! Helpers shared by the end-to-end tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub const BIN: &str = env!("CARGO_BIN_EXE_ambient");

/// The binary with none of the variables `cargo xtask` sets: it must find its venv
/// and libpython by itself.
pub fn ambient(args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args)
        .env_remove("AMBIENT_VENV")
        .env_remove("VIRTUAL_ENV")
        .env_remove("PYO3_PYTHON")
        .env_remove("LD_LIBRARY_PATH")
        .env_remove("PYTHONPATH")
        .env("PATH", "/usr/bin:/bin");
    c
}

pub fn run_ok(args: &[&str]) -> Output {
    let out = ambient(args).output().unwrap();
    assert!(
        out.status.success(),
        "ambient {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Runs a command that must fail with exactly one `error:` line naming `needles`.
pub fn run_err(args: &[&str], needles: &[&str]) -> String {
    let out = ambient(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "ambient {args:?} should fail");
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "one error line expected: {stderr}");
    for n in needles {
        assert!(errors[0].contains(n), "{n:?} missing from {:?}", errors[0]);
    }
    errors[0].to_string()
}

/// A path as `&str` for command arguments.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The venv's interpreter (the same rule the binary uses).
pub fn venv_python() -> PathBuf {
    ambient_planners::python_env::default_venv_dir()
        .join("bin")
        .join("python")
}

/// Runs the venv's Python with `args`, asserts it succeeded, and parses its stdout as
/// JSON.
pub fn python_json<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> serde_json::Value {
    let out = Command::new(venv_python()).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}
