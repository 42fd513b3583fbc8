//! `cargo xtask`: set-up and entry points for a fresh machine.
//!
//! ```text
//! cargo xtask demo            the main job: a small maze dataset, summarised and plotted
//! cargo xtask test [ARGS]     the test suite (cargo test --workspace ARGS)
//! cargo xtask bench [ARGS]    the benchmarks recorded in docs/BENCHMARKS.md
//! cargo xtask run [ARGS]      cargo run --release -- ARGS (the ambient CLI)
//! cargo xtask cargo ARGS      any cargo command, with the venv's environment
//! cargo xtask venv            create or refresh the venv and print its path
//! cargo xtask env             print the environment as shell exports
//! ```
//!
//! The venv lives outside the clone at `<cache>/venv-<hash>`, where `<hash>` is the first
//! 16 hex digits of the SHA-256 of `python/requirements.txt` and `<cache>` is
//! `$AMBIENT_CACHE_DIR`, else `$XDG_CACHE_HOME/ambient`, else `~/.cache/ambient` — the
//! rule `ambient_planners::python_env` follows at run time. It must exist before cargo
//! builds: pyo3 (and later torch-sys) read the interpreter at build time.

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

const READY: &str = ".ambient-ready";

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace")
        .to_path_buf()
}

fn cache_root() -> PathBuf {
    if let Some(p) = std::env::var_os("AMBIENT_CACHE_DIR") {
        return PathBuf::from(p);
    }
    if let Some(p) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(p).join("ambient");
    }
    let home = std::env::var_os("HOME").unwrap_or_else(|| "/tmp".into());
    PathBuf::from(home).join(".cache").join("ambient")
}

fn requirements() -> Result<(PathBuf, String), String> {
    let path = repo_root().join("python").join("requirements.txt");
    let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let hash: String = Sha256::digest(&bytes)
        .iter()
        .take(8)
        .map(|b| format!("{b:02x}"))
        .collect();
    Ok((path, hash))
}

fn run(cmd: &mut Command) -> Result<(), String> {
    let status = cmd
        .status()
        .map_err(|e| format!("cannot run {cmd:?}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{cmd:?} failed: {status}"))
    }
}

/// Creates the venv unless a complete one with the same requirements hash exists.
fn ensure_venv() -> Result<PathBuf, String> {
    let (req, hash) = requirements()?;
    let venv = std::env::var_os("AMBIENT_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| cache_root().join(format!("venv-{hash}")));
    if venv.join(READY).exists() {
        return Ok(venv);
    }
    eprintln!(
        "xtask: creating the Python venv {} from {}",
        venv.display(),
        req.display()
    );
    if venv.exists() {
        std::fs::remove_dir_all(&venv).map_err(|e| format!("{}: {e}", venv.display()))?;
    }
    std::fs::create_dir_all(venv.parent().unwrap_or(Path::new(".")))
        .map_err(|e| format!("{}: {e}", venv.display()))?;
    let python = std::env::var("AMBIENT_PYTHON").unwrap_or_else(|_| "python3".into());
    run(Command::new(&python).args(["-m", "venv"]).arg(&venv))?;
    let py = venv.join("bin").join("python");
    run(Command::new(&py).args([
        "-m",
        "pip",
        "install",
        "--quiet",
        "--disable-pip-version-check",
        "--upgrade",
        "pip",
    ]))?;
    run(Command::new(&py)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "-r",
        ])
        .arg(&req))?;
    // The marker is written last: an interrupted install is redone next time.
    std::fs::write(venv.join(READY), format!("{hash}\n"))
        .map_err(|e| format!("{}: {e}", venv.display()))?;
    Ok(venv)
}

/// The environment cargo and the binaries need, as (name, value) pairs.
fn environment(venv: &Path) -> Vec<(String, String)> {
    let bin = venv.join("bin");
    let path = std::env::var("PATH").unwrap_or_default();
    vec![
        ("VIRTUAL_ENV".into(), venv.display().to_string()),
        ("AMBIENT_VENV".into(), venv.display().to_string()),
        (
            "PYO3_PYTHON".into(),
            bin.join("python").display().to_string(),
        ),
        // torch-sys (the diffusion planner's engine) finds libtorch in the venv's torch.
        ("LIBTORCH_USE_PYTORCH".into(), "1".into()),
        ("PATH".into(), format!("{}:{path}", bin.display())),
    ]
}

fn cargo(venv: &Path, args: &[String]) -> Result<(), String> {
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    cmd.current_dir(repo_root()).args(args);
    for (k, v) in environment(venv) {
        cmd.env(k, v);
    }
    run(&mut cmd)
}

fn strings(items: &[&str]) -> Vec<String> {
    items.iter().map(|s| s.to_string()).collect()
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (task, rest) = match args.split_first() {
        Some((t, r)) => (t.as_str(), r.to_vec()),
        None => ("help", Vec::new()),
    };
    let result = (|| -> Result<(), String> {
        match task {
            "venv" => {
                println!("{}", ensure_venv()?.display());
                Ok(())
            }
            "env" => {
                for (k, v) in environment(&ensure_venv()?) {
                    println!("export {k}='{v}'");
                }
                Ok(())
            }
            "test" => {
                let venv = ensure_venv()?;
                let mut a = strings(&["test", "--workspace"]);
                a.extend(rest);
                cargo(&venv, &a)
            }
            "bench" => {
                let venv = ensure_venv()?;
                let mut a = strings(&["run", "--release", "--bin", "ambient", "--", "bench"]);
                a.extend(if rest.is_empty() {
                    strings(&["rrt"])
                } else {
                    rest
                });
                cargo(&venv, &a)
            }
            "demo" => {
                let venv = ensure_venv()?;
                let mut a = strings(&["run", "--release", "--bin", "ambient", "--", "demo"]);
                a.extend(rest);
                cargo(&venv, &a)
            }
            "run" => {
                let venv = ensure_venv()?;
                let mut a = strings(&["run", "--release", "--bin", "ambient", "--"]);
                a.extend(rest);
                cargo(&venv, &a)
            }
            "cargo" => cargo(&ensure_venv()?, &rest),
            _ => {
                eprintln!(
                    "usage: cargo xtask <demo|test|bench|run|cargo|venv|env> [ARGS]\n\
                     see xtask/src/main.rs for what each does"
                );
                if task == "help" {
                    Ok(())
                } else {
                    Err(format!("unknown task {task:?}"))
                }
            }
        }
    })();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}
