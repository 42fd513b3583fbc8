//! Build-script helpers shared by every crate whose binaries or tests embed CPython.
//!
//! pyo3 links `libpython3.x.so` from the interpreter's `LIBDIR`, which is not on the
//! loader's default path for a pyenv or venv Python. Cargo only applies
//! `rustc-link-arg` to the package that emits it, so each such package calls
//! [`emit_python_rpath`] from its own `build.rs`.
//!
//! ```no_run
//! // build.rs
//! ambient_build::emit_python_rpath();
//! ```

use std::process::Command;

/// The interpreter pyo3 builds against: `PYO3_PYTHON`, else `python` inside an active
/// venv, else `python3` (the same order pyo3's own build script uses).
pub fn python_executable() -> String {
    if let Ok(p) = std::env::var("PYO3_PYTHON") {
        return p;
    }
    if let Ok(venv) = std::env::var("VIRTUAL_ENV") {
        return format!("{venv}/bin/python");
    }
    "python3".to_string()
}

/// Emits `-Wl,-rpath,<LIBDIR>` for the interpreter's shared library directory.
///
/// Prints a cargo warning (and emits nothing) when the interpreter cannot be run, so a
/// plain `cargo check` without Python still works.
pub fn emit_python_rpath() {
    println!("cargo:rerun-if-env-changed=PYO3_PYTHON");
    println!("cargo:rerun-if-env-changed=VIRTUAL_ENV");
    let python = python_executable();
    let out = Command::new(&python)
        .args([
            "-c",
            "import sysconfig; print(sysconfig.get_config_var('LIBDIR') or '')",
        ])
        .output();
    match out {
        Ok(o) if o.status.success() => {
            let dir = String::from_utf8_lossy(&o.stdout).trim().to_string();
            if !dir.is_empty() {
                println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
            }
        }
        _ => println!("cargo:warning=could not run {python} to find libpython's directory"),
    }
}

/// Emits `-Wl,-rpath,<libtorch lib dir>` for a package that depends on `torch-sys`
/// directly (torch-sys exports the directory as `DEP_TCH_LIBTORCH_LIB`), so binaries and
/// test harnesses find `libtorch_cpu.so` in the venv's torch without `LD_LIBRARY_PATH`.
/// `--no-as-needed` keeps `libtorch_cuda.so` linked on GPU machines.
pub fn emit_libtorch_rpath() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    match std::env::var("DEP_TCH_LIBTORCH_LIB") {
        Ok(dir) => {
            println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
            println!("cargo:rustc-link-arg=-Wl,--no-as-needed");
        }
        Err(_) => {
            println!("cargo:warning=DEP_TCH_LIBTORCH_LIB unset: depend on torch-sys directly")
        }
    }
}
