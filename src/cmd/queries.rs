//! `ambient queries`: start/goal pairs for the arm by IK on targets in four classes.

use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::path::PathBuf;

use ambient_scenes::arm::files::{write_json_atomic, QueryFile};
use ambient_scenes::arm::queries::{sample_query, ArmQueryConfig};
use ambient_scenes::arm::ArmScene;

#[derive(Args)]
pub struct QueriesArgs {
    /// Arm scene file (with points of interest, e.g. from `ambient scene shelf`).
    #[arg(long)]
    scene: PathBuf,
    /// Number of start/goal pairs.
    #[arg(long)]
    n: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output query file (JSON, docs/FORMATS.md).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: QueriesArgs) -> Result<()> {
    let scene = ArmScene::load(&a.scene)?;
    if scene.spec().points_of_interest.is_empty() {
        anyhow::bail!(
            "{}: the scene has no points of interest to draw targets from",
            a.scene.display()
        );
    }
    let cfg = ArmQueryConfig::default();
    let bar = ProgressBar::new(a.n as u64);
    bar.set_style(
        ProgressStyle::with_template("queries {bar:30} {pos}/{len} {eta}").expect("template"),
    );
    // Query i draws from its own stream: the result does not depend on the threads.
    let queries: Vec<_> = (0..a.n as u64)
        .into_par_iter()
        .map(|i| {
            let q = sample_query(&scene, a.seed, i, &cfg);
            bar.inc(1);
            q
        })
        .collect::<Vec<_>>()
        .into_iter()
        .flatten()
        .collect();
    bar.finish_and_clear();
    let file = QueryFile::new(&scene, a.seed, cfg, a.n, queries);
    super::ensure_parent(&a.out)?;
    write_json_atomic(&a.out, &file)?;
    println!(
        "{}: {} of {} queries; straight joint-space segment already free in {:.1} %; ends per class {:?}",
        a.out.display(),
        file.summary.sampled,
        a.n,
        100.0 * file.summary.straight_line_free_fraction,
        file.summary.ends_per_class
    );
    Ok(())
}
