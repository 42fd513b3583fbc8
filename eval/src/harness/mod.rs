//! The experiment harness, as a library: train runs ([`train_run`]), evaluate
//! checkpoints and datasets ([`evaluate_checkpoint`], [`evaluate_dataset`]) and sweep
//! recipes ([`sweep`]) on any [`Environment`](crate::environment::Environment) — the
//! maze and the arm use the same code. The `ambient` CLI only parses arguments and calls
//! these.
//!
//! A sweep from Rust, without the binary (datasets already generated; `tiny` settings):
//!
//! ```no_run
//! use ambient_eval::harness::{sweep, Grid, SweepConfig, SweepContext};
//! let mut cfg: SweepConfig = toml::from_str(r#"
//!     out = "runs/tiny"
//!     [data]
//!     dir = "runs/shelf/data"
//!     [train]
//!     steps = 100
//!     [eval]
//!     queries = 50
//!     best_of = 100
//! "#).unwrap();
//! cfg.grid = Grid { filter: true, cotrain_alpha: vec![0.091],
//!     ambient_sigma_tmin: vec![0.025], ablation_sigma_tmin: vec![] };
//! let ctx = SweepContext { device: tch::Device::Cpu, runtime: None, command: "rust".into() };
//! let results = sweep(&cfg, &[], &ctx).unwrap();
//! for r in &results.runs {
//!     println!("{}: {:.1} %", r.name, 100.0 * r.metrics.success_rate);
//! }
//! ```

pub mod config;
pub mod error;
pub mod evaluate;
mod report;
pub mod run;
pub mod sweep;

pub use config::read_config;
pub use error::{HarnessError, Result};
pub use evaluate::{
    checked_meta, eval_queries, evaluate_checkpoint, evaluate_dataset, one_line, write_report,
    EvalConfig, EvalReport, SceneRef,
};
pub use run::{device, snapshot_dir, snapshots, train_run, DataConfig, DqEntry, RunConfig};
pub use sweep::{
    best_runs, dataset_psd, generate_data, pick_best, runs, sweep, DatasetResult, Grid, Method,
    RunResult, RunSpec, SnapshotScore, SnapshotSelection, SweepConfig, SweepContext, SweepData,
    SweepEnvironment, SweepEval, SweepResults,
};

/// A progress bar of `len` steps in `template` (hidden when stderr is not a terminal).
pub(crate) fn progress_bar(len: usize, template: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style);
    }
    bar
}
