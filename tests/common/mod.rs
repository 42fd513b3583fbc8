//! Helpers shared by the end-to-end tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub const BIN: &str = env!("CARGO_BIN_EXE_ambient");

/// The instruction sets libtorch's CPU kernels may use in the tests' runs
/// ([`ambient`]): ATen's vectorised kernels, oneDNN's JIT convolutions and MKL's matrix
/// products each pick their code path by the processor, so the same seeds train networks
/// whose figures differ in the last digits between an AVX-512 and an AVX2-only machine,
/// and closed-loop rollouts amplify that past any fixed tolerance (2.4e-4 relative in a
/// goal error's standard error, seen on a fresh AVX2 AMD EPYC). Capped at AVX2, which
/// every x86-64 machine this project runs on has, an AVX-512 machine computes exactly
/// the AVX2 machine's figures: measured here on an AVX-512 AMD EPYC, the capped run gave
/// that machine's 0.5718462051183183 to the last digit (uncapped: 0.5717107647059244).
pub const PINNED_CPU_KERNELS: [(&str, &str); 3] = [
    ("ATEN_CPU_CAPABILITY", "avx2"),
    ("DNNL_MAX_CPU_ISA", "AVX2"),
    ("MKL_ENABLE_INSTRUCTIONS", "AVX2"),
];

/// The binary with none of the variables `cargo xtask` sets: it must find its venv
/// and libpython by itself. libtorch's kernels are pinned ([`PINNED_CPU_KERNELS`]) so
/// fixtures do not depend on whether the processor has AVX-512.
pub fn ambient(args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.envs(PINNED_CPU_KERNELS);
    c.args(args)
        .env_remove("AMBIENT_VENV")
        .env_remove("VIRTUAL_ENV")
        .env_remove("PYO3_PYTHON")
        .env_remove("LD_LIBRARY_PATH")
        .env_remove("PYTHONPATH")
        .env("PATH", "/usr/bin:/bin");
    c
}

/// Holds this test binary's libtorch lock: tests that train or sample through the CLI
/// take it so that only one libtorch process runs at a time. Two such processes on a
/// 2-core machine oversubscribe its cores (each runs 2 intra-op threads) and measured in
/// `tests/eval_cli.rs` took 166 s together against 70 s one after the other.
pub fn torch_lock() -> std::sync::MutexGuard<'static, ()> {
    static TORCH: std::sync::Mutex<()> = std::sync::Mutex::new(());
    // A test that panicked while holding the lock has already failed; the next may run.
    TORCH
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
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
/// Asserts that no temporary file (`*.tmp*`, as the atomic writers name them) is left
/// in `dir`.
pub fn no_temporaries(dir: &Path) {
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(
        left.is_empty(),
        "temporaries left in {}: {left:?}",
        dir.display()
    );
}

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

/// The `.safetensors` files of a dataset folder with their bytes, sorted by name.
pub fn shard_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".safetensors"))
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// Python that prints, for each safetensors file in argv, every tensor's dtype, shape
/// and `sha256:` of its bytes as numpy reads them (JSON keyed by path).
pub const NUMPY_TENSOR_DIGESTS: &str = r#"
import hashlib, json, sys
from safetensors.numpy import load_file
out = {}
for path in sys.argv[1:]:
    t = load_file(path)
    out[path] = {k: [str(v.dtype), list(v.shape), "sha256:" + hashlib.sha256(v.tobytes()).hexdigest()]
                 for k, v in t.items()}
print(json.dumps(out))
"#;

/// Waits until the generation `child` has listed at least `shards` shards in the
/// manifest at `manifest` (and is not finished), then kills it with SIGKILL.
pub fn kill_after_shards(child: &mut std::process::Child, manifest: &Path, shards: usize) {
    use ambient_datasets::manifest::Manifest;
    use std::time::{Duration, Instant};
    let t0 = Instant::now();
    loop {
        if let Ok(m) = Manifest::load(manifest) {
            assert!(!m.complete, "generation finished before it could be killed");
            if m.shards.len() >= shards {
                break;
            }
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "no progress");
        if let Some(status) = child.try_wait().unwrap() {
            panic!("generation exited early: {status}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
}

/// Waits until the checkpoint whose `checkpoint.json` is `meta` records at least
/// `step` steps (the training `child` still running), then kills it with SIGKILL.
pub fn kill_at_checkpoint_step(child: &mut std::process::Child, meta: &Path, step: u64) {
    use std::time::{Duration, Instant};
    let t0 = Instant::now();
    loop {
        let at = std::fs::read_to_string(meta)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["step"].as_u64());
        if at.is_some_and(|s| s >= step) {
            break;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("training exited before it could be killed: {status}");
        }
        // Generous: on a busy 2-core machine the first checkpoint can take minutes.
        assert!(t0.elapsed() < Duration::from_secs(300), "no checkpoint");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
}

/// The figures of a finished sweep in `out` (evaluation `label`, if any): every run's
/// metrics (selected and candidate) and snapshot scores, and the datasets' own figures.
/// Wall times and paths are left out: they differ between runs of the same sweep.
pub fn sweep_figures(out: &Path, label: Option<&str>) -> serde_json::Value {
    let named = |base: &str| label.map_or(base.to_string(), |l| format!("{base}-{l}"));
    let read = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let res = read(&out.join(named("results") + ".json"));
    let runs: Vec<serde_json::Value> = res["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let name = r["name"].as_str().unwrap();
            let eval = read(
                &out.join("runs")
                    .join(name)
                    .join(named("eval"))
                    .join("eval.json"),
            );
            serde_json::json!({
                "name": name,
                "metrics": r["metrics"],
                "candidate_metrics": eval["candidate_metrics"],
                "checkpoint_step": eval["checkpoint_step"],
                "snapshot_step": r["snapshot_step"],
                "snapshots": r.get("snapshots").cloned().unwrap_or_default(),
            })
        })
        .collect();
    let datasets: Vec<serde_json::Value> = res["datasets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| serde_json::json!({"name": d["name"], "metrics": d["metrics"], "psd_slope": d["psd_slope"]}))
        .collect();
    serde_json::json!({ "runs": runs, "datasets": datasets, "best": res["best"] })
}

/// Relative tolerance of a fixture's floats ([`check_fixture`]). With the kernels pinned
/// ([`PINNED_CPU_KERNELS`]) an AVX-512 machine reproduces an AVX2 machine's figure to
/// the last digit (the one failing figure, measured); the tolerance is a margin for
/// processors not measured (Intel's MKL paths) and for a libm or kernel release that
/// rounds a last digit differently. Counts and successes are compared exactly.
pub const FIXTURE_RELATIVE_TOLERANCE: f64 = 1e-4;

/// Compares `value` with the fixture `tests/fixtures/NAME.json`, which was written by
/// the code before a change that must not move these figures: keys, strings and integers
/// (counts, successes, steps) exactly, floats within [`FIXTURE_RELATIVE_TOLERANCE`].
/// `AMBIENT_BLESS=1` (re)writes the fixture instead; a missing fixture fails.
pub fn check_fixture(name: &str, value: &serde_json::Value) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(format!("{name}.json"));
    if std::env::var_os("AMBIENT_BLESS").is_some_and(|v| v == "1") {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, serde_json::to_string_pretty(value).unwrap() + "\n").unwrap();
        return;
    }
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (AMBIENT_BLESS=1 writes it)", path.display()));
    let want: serde_json::Value = serde_json::from_str(&text).unwrap();
    if &want != value {
        eprintln!(
            "{}: not bit-identical (allowed to {FIXTURE_RELATIVE_TOLERANCE:e} relative):\nwant {}\ngot  {}",
            path.display(),
            serde_json::to_string(&want).unwrap(),
            serde_json::to_string(value).unwrap()
        );
        assert_figures_close(
            &want,
            value,
            FIXTURE_RELATIVE_TOLERANCE,
            &format!("the figures moved from {}: ", path.display()),
        );
    }
}

/// Asserts that two figure trees (as [`sweep_figures`] returns) agree: the same keys,
/// strings and integers (counts, successes, steps), and floats within `rel` (relative,
/// or absolute below 1e-9).
pub fn assert_figures_close(want: &serde_json::Value, got: &serde_json::Value, rel: f64, at: &str) {
    use serde_json::Value as V;
    match (want, got) {
        (V::Object(a), V::Object(b)) => {
            let (ka, kb): (Vec<_>, Vec<_>) = (a.keys().collect(), b.keys().collect());
            assert_eq!(ka, kb, "{at}: keys");
            for (k, v) in a {
                assert_figures_close(v, &b[k], rel, &format!("{at}.{k}"));
            }
        }
        (V::Array(a), V::Array(b)) => {
            assert_eq!(a.len(), b.len(), "{at}: lengths");
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                assert_figures_close(x, y, rel, &format!("{at}[{i}]"));
            }
        }
        (V::Number(x), V::Number(y)) if x.is_f64() || y.is_f64() => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            let tol = (rel * x.abs().max(y.abs())).max(1e-9);
            assert!((x - y).abs() <= tol, "{at}: {x} vs {y}");
        }
        _ => assert_eq!(want, got, "{at}"),
    }
}
