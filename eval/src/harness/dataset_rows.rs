//! The datasets' own rows of a sweep's report (every plan checked against its own
//! query, and the PSD slope), kept on disk so that a rerun does not recheck them.
//!
//! The rows are a fixed cost of every `ambient sweep` invocation, whatever it goes on to
//! do: on the arm's 10,000 D_p and 100,000 D_q plans, about 5 minutes of certified
//! checks on 2 cores before a sweep that only evaluates under a new `[eval]` label can
//! start. A kept row is reused only when everything it was computed from is unchanged:
//! the dataset's contents (its manifest's scene hash and shard checksums, which
//! [`Dataset::open`](ambient_datasets::Dataset::open) verifies against the files before
//! any run trains on them), its folder, the success criteria, the chunk rollout that
//! times a closed-loop sweep's smoothness, and the tool's version.
//!
//! ```no_run
//! use std::path::Path;
//! use ambient_eval::harness::dataset_rows::dataset_row;
//! use ambient_eval::SuccessCriteria;
//!
//! // The first call checks every plan of data/maze/dp and keeps the row in rows/dp.json;
//! // a second call with the same settings reads it back.
//! let criteria = SuccessCriteria::default();
//! let row = dataset_row("D_p", Path::new("data/maze/dp"), &criteria, None, Path::new("rows/dp.json"))?;
//! println!("{}: {:.1} % succeed", row.name, 100.0 * row.metrics.success_rate);
//! # Ok::<(), ambient_eval::harness::HarnessError>(())
//! ```

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

use ambient_datasets::atomic::write_atomic;
use ambient_datasets::manifest::MANIFEST_FILE;
use ambient_datasets::psd::{average_psd, Psd};
use ambient_datasets::{Dataset, Manifest};
use ambient_nmp::policy::ChunkSpec;

use super::error::{bail, Context, Result};
use super::evaluate::evaluate_dataset;
use crate::{Metrics, SuccessCriteria};

/// `format` of a kept row's file.
pub const DATASET_ROW_FORMAT: &str = "ambient-dataset-row";

/// One dataset's row of a sweep's report.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DatasetResult {
    /// `D_p (GENERATOR)` or `D_q (GENERATOR)`: the role and the generator's name.
    pub name: String,
    pub dir: PathBuf,
    /// Every plan against its own query, under the sweep's criteria.
    pub metrics: Metrics,
    /// Log–log slope of the dataset's averaged power spectrum.
    pub psd_slope: f64,
}

/// What a row was computed from; a kept row is reused only when all of it is equal.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct RowKey {
    dir: PathBuf,
    scene_hash: String,
    /// `sha256:<hex>` of every shard, in order.
    shards: Vec<String>,
    criteria: SuccessCriteria,
    rollout: Option<ChunkSpec>,
    tool_version: String,
}

/// The file a row is kept in.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct RowFile {
    format: String,
    format_version: u32,
    key: RowKey,
    row: DatasetResult,
    /// Seconds the row took to compute.
    wall_time_s: f64,
}

/// The PSD of one dataset, normalised over its own plans.
pub fn dataset_psd(dir: &Path) -> Result<Psd> {
    let ds = Dataset::open(dir)?;
    if ds.is_empty() {
        bail!("{}: the dataset has no plans", dir.display());
    }
    Ok(average_psd(
        ds.plans(),
        ds.len(),
        ds.horizon(),
        ds.dof(),
        &ds.bounds(),
    ))
}

/// The generator recorded in `manifest` and the plans it made: `BACKEND NAME, N plans`.
fn generator(manifest: &Manifest) -> String {
    let g = &manifest.generator;
    format!(
        "{} {}, {} plans",
        g.backend,
        g.name,
        manifest.sample_count()
    )
}

fn key_of(
    dir: &Path,
    manifest: &Manifest,
    criteria: &SuccessCriteria,
    rollout: Option<ChunkSpec>,
) -> RowKey {
    RowKey {
        dir: dir.to_path_buf(),
        scene_hash: manifest.scene.hash.clone(),
        shards: manifest.shards.iter().map(|s| s.sha256.clone()).collect(),
        criteria: *criteria,
        rollout,
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
    }
}

/// The row kept at `file` if it was computed from `key`; `None` when there is none, it
/// is of other settings or contents, or it cannot be read (it is then recomputed).
fn kept(file: &Path, key: &RowKey) -> Option<DatasetResult> {
    let text = std::fs::read_to_string(file).ok()?;
    let kept: RowFile = match serde_json::from_str(&text) {
        Ok(k) => k,
        Err(e) => {
            tracing::warn!(
                "{}: not a kept dataset row ({e}); recomputing it",
                file.display()
            );
            return None;
        }
    };
    let same = kept.format == DATASET_ROW_FORMAT
        && serde_json::to_value(&kept.key).ok()? == serde_json::to_value(key).ok()?;
    same.then_some(kept.row)
}

/// The row of the dataset in `dir` named `role` (`D_p`, `D_q`): read from `file` when it
/// was computed from the same contents and settings, else computed — every plan checked
/// against its own query under `criteria` (its smoothness timed by `rollout`'s chunks
/// for a closed-loop sweep), and the PSD — and written to `file` (atomically).
pub fn dataset_row(
    role: &str,
    dir: &Path,
    criteria: &SuccessCriteria,
    rollout: Option<ChunkSpec>,
    file: &Path,
) -> Result<DatasetResult> {
    let manifest = Manifest::load(&dir.join(MANIFEST_FILE))?;
    let key = key_of(dir, &manifest, criteria, rollout);
    // An unfinished dataset is never read back: checking it below names what is missing.
    if let Some(row) = kept(file, &key).filter(|_| manifest.complete) {
        tracing::info!(
            "{role}: its row read back from {} (same data and settings)",
            file.display()
        );
        return Ok(row);
    }
    let started = Instant::now();
    let report = evaluate_dataset(dir, Some(criteria), rollout)?;
    let row = DatasetResult {
        name: format!("{role} ({})", generator(&manifest)),
        dir: dir.to_path_buf(),
        metrics: report.metrics,
        psd_slope: dataset_psd(dir)?.slope,
    };
    let kept = RowFile {
        format: DATASET_ROW_FORMAT.into(),
        format_version: 1,
        key,
        row,
        wall_time_s: started.elapsed().as_secs_f64(),
    };
    if let Some(parent) = file.parent() {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("{}: cannot create", parent.display()))?;
    }
    let json = serde_json::to_string_pretty(&kept).expect("a row serialises");
    write_atomic(file, json.as_bytes())
        .with_context(|| format!("{}: cannot write", file.display()))?;
    Ok(kept.row)
}
