//! The lab: benchmarks and fuzzing as library code.
//!
//! Each benchmark is a typed config (the CLI's defaults), one `run` function that
//! returns a typed, serialisable report, and the report's Markdown; `ambient bench …`
//! parses its flags into the config, calls `run`, prints the Markdown and writes the
//! report's JSON with [`write_json`] — the JSON that `docs/results/` holds and
//! `cargo xtask docs` renders.
//!
//! Why a crate of its own rather than modules in the crates measured: a benchmark
//! compares layers with each other and with outside references (native RRT against
//! OMPL, the tch U-Net against PyTorch, native IK against Drake, a teacher against its
//! students, every file reader against mutated files), so it needs everything below it;
//! here it adds no bench-only code or dependency to a library a user links. The
//! measurements that belong to one crate's own hot loop stay there
//! (`ambient_scenes::arm::bench`, `ambient_planners::mbm_bench`,
//! `ambient_planners::trajopt::compare`) and the lab calls them; the experiment harness
//! (runs, sweeps, reports, annotation) is `ambient_eval::harness`.
//!
//! ```
//! use ambient_lab::bench::nearest::{run, NearestConfig};
//! let report = run(&NearestConfig { queries: 200, sizes: vec![100] });
//! assert_eq!(report.rows.len(), 4); // two dimensions × two spreads × one size
//! assert!(report.markdown().starts_with("| dim |"));
//! ```

pub mod bench;
mod error;
pub mod fuzz;
pub mod machine;

pub use error::LabError;

use std::path::Path;

/// Writes `value` as pretty JSON (with a final newline) to `path`, creating its folder;
/// the file is written to a temporary name and renamed
/// ([`ambient_scenes::arm::files::write_json_atomic`]), so a reader never sees half.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), LabError> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|source| LabError::Io {
            path: parent.to_path_buf(),
            source,
        })?;
    }
    Ok(ambient_scenes::arm::files::write_json_atomic(path, value)?)
}

/// This process's command line, recorded in reports so each figure names its command.
pub fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}
