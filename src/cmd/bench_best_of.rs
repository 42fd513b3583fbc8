//! `ambient bench best-of`: the latency of best-of-N planning for one query — N plans
//! sampled in one batch, every one checked, the best kept — as a planner is called.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

use ambient_eval::best_of_n::best_of_groups;
use ambient_eval::harness::checked_meta;
use ambient_eval::Smoothness;
use ambient_nmp::policy::Policy;
use ambient_nmp::trainer::Trainer;

#[derive(Args)]
pub struct BestOfBenchArgs {
    /// Checkpoint of a full-plan planner.
    #[arg(long)]
    checkpoint: PathBuf,
    /// Scene (default: the built-in scene for the checkpoint's dof).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Held-out queries timed one after another (after one untimed warm-up query).
    #[arg(long, default_value_t = 20)]
    queries: usize,
    /// Plans per query.
    #[arg(long, default_value_t = 100)]
    n: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the figures as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// The median of `v` (interpolated between the middle two for an even count).
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

pub fn run(a: BestOfBenchArgs) -> Result<()> {
    if a.queries == 0 || a.n == 0 {
        bail!("--queries and --n must be at least 1");
    }
    let env = super::eval::environment(a.scene.as_deref(), &a.checkpoint)?;
    checked_meta(&a.checkpoint, env.as_ref())?;
    let planner = Trainer::load_for_sampling(&a.checkpoint, tch::Device::Cpu)?;
    if !matches!(planner.config.policy, Policy::FullPlan) {
        bail!(
            "{}: best-of-N latency is for full-plan planners; this one is a chunk policy",
            a.checkpoint.display()
        );
    }
    let criteria = env.default_criteria();
    let queries = env.held_out_queries(a.queries + 1, a.seed)?;
    let (dof, h) = (env.dof(), planner.horizon);
    let smooth = Smoothness::new(h);
    let mut rows = Vec::new();
    for (k, q) in queries.iter().enumerate() {
        let f = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
        let t0 = Instant::now();
        let plans = Vec::<f32>::try_from(
            planner
                .sample(&f(&q.start), &f(&q.goal), a.n, a.seed + k as u64)?
                .flatten(0, -1),
        )?;
        let t1 = Instant::now();
        let candidates: Vec<&[f32]> = plans.chunks_exact(h * dof).collect();
        let scored = best_of_groups(
            &candidates,
            a.n,
            |_, p| env.check_plan(p, q, &criteria),
            |p| smooth.of_plan(p, dof),
        );
        let t2 = Instant::now();
        if k > 0 {
            rows.push((
                (t1 - t0).as_secs_f64(),
                (t2 - t1).as_secs_f64(),
                (t2 - t0).as_secs_f64(),
                scored.picked()[0].0.success,
            ));
        }
    }
    let col = |i: usize| -> Vec<f64> { rows.iter().map(|r| [r.0, r.1, r.2][i] * 1e3).collect() };
    let (mut sample, mut check, mut total) = (col(0), col(1), col(2));
    let solved = rows.iter().filter(|r| r.3).count();
    let figures = serde_json::json!({
        "checkpoint": a.checkpoint,
        "scene": env.name(),
        "queries": rows.len(),
        "n": a.n,
        "threads": rayon::current_num_threads(),
        "median_total_ms": median(&mut total),
        "median_sample_ms": median(&mut sample),
        "median_check_select_ms": median(&mut check),
        "max_total_ms": total.iter().copied().fold(0.0, f64::max),
        "selected_successes": solved,
    });
    println!(
        "best of {} on {} queries ({} threads): median {:.1} ms per query (sampling {:.1} ms, checking and selection {:.1} ms); {solved} selected plans succeed",
        a.n,
        rows.len(),
        figures["threads"],
        figures["median_total_ms"].as_f64().unwrap_or(f64::NAN),
        figures["median_sample_ms"].as_f64().unwrap_or(f64::NAN),
        figures["median_check_select_ms"].as_f64().unwrap_or(f64::NAN),
    );
    if let Some(out) = &a.out {
        super::ensure_parent(out)?;
        ambient_datasets::atomic::write_atomic(
            out,
            serde_json::to_string_pretty(&figures)?.as_bytes(),
        )
        .with_context(|| format!("{}: cannot write", out.display()))?;
    }
    Ok(())
}
