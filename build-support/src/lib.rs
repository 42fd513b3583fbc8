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
///
/// `libtorch_cuda.so` is not linked (a link argument lands after torch-sys's libraries,
/// so `--no-as-needed` here could not keep it): `ambient_nmp::cuda::load` opens it from
/// the same directory when a CUDA device is first asked for.
pub fn emit_libtorch_rpath() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    match std::env::var("DEP_TCH_LIBTORCH_LIB") {
        Ok(dir) => {
            println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
        }
        Err(_) => {
            println!("cargo:warning=DEP_TCH_LIBTORCH_LIB unset: depend on torch-sys directly")
        }
    }
}

/// Emits `AMBIENT_TORCH_VERSION` (a compile-time environment variable of the calling
/// package): the `__version__` of the torch whose libtorch torch-sys links, read from
/// `torch/version.py` beside its `lib` directory; `unknown` where there is none (a
/// standalone libtorch).
pub fn emit_torch_version() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    let version = std::env::var("DEP_TCH_LIBTORCH_LIB")
        .ok()
        .and_then(|dir| {
            let file = std::path::Path::new(&dir).join("../version.py");
            std::fs::read_to_string(file).ok()
        })
        .and_then(|text| {
            text.lines()
                .find_map(|l| l.strip_prefix("__version__ = "))
                .map(|v| v.trim().trim_matches(|c| c == '\'' || c == '"').to_string())
        })
        .unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=AMBIENT_TORCH_VERSION={version}");
}
