//! `ambient bench best-of`: the latency of best-of-N planning for one query — N plans
//! sampled in one batch, the best kept — as a planner is called. The pick is made twice
//! per query: by checking every candidate (as an evaluation does, the reference) and by
//! [`pick_best`] (a waypoint bound first, certifying only the candidates that can still
//! win, as a planner does); the two must agree.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

use ambient_eval::best_of_n::{best_of_groups, pick_best};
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

/// One timed query (s).
struct Row {
    sample: f64,
    check_all: f64,
    pick: f64,
    checked: usize,
    success: bool,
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
        let all = best_of_groups(
            &candidates,
            a.n,
            |_, p| env.check_plan(p, q, &criteria),
            |p| smooth.of_plan(p, dof),
        );
        let t2 = Instant::now();
        let pick = pick_best(
            &candidates,
            |p| env.check_bound(p, q, &criteria),
            |p| env.check_plan(p, q, &criteria),
            |p| smooth.of_plan(p, dof),
            rayon::current_num_threads(),
        );
        let t3 = Instant::now();
        if pick.index != all.selected[0] || pick.check != all.checks[pick.index] {
            bail!(
                "query {k}: the bounded pick (candidate {}) differs from checking all (candidate {})",
                pick.index,
                all.selected[0]
            );
        }
        if k > 0 {
            rows.push(Row {
                sample: (t1 - t0).as_secs_f64(),
                check_all: (t2 - t1).as_secs_f64(),
                pick: (t3 - t2).as_secs_f64(),
                checked: pick.checked,
                success: pick.check.success,
            });
        }
    }
    let ms = |f: fn(&Row) -> f64| -> Vec<f64> { rows.iter().map(|r| f(r) * 1e3).collect() };
    let mut sample = ms(|r| r.sample);
    let mut check_all = ms(|r| r.check_all);
    let mut pick = ms(|r| r.pick);
    let mut total: Vec<f64> = sample.iter().zip(&pick).map(|(s, p)| s + p).collect();
    let mut checked: Vec<f64> = rows.iter().map(|r| r.checked as f64).collect();
    let solved = rows.iter().filter(|r| r.success).count();
    let figures = serde_json::json!({
        "checkpoint": a.checkpoint,
        "scene": env.name(),
        "queries": rows.len(),
        "n": a.n,
        "threads": rayon::current_num_threads(),
        "median_total_ms": median(&mut total),
        "median_sample_ms": median(&mut sample),
        "median_pick_ms": median(&mut pick),
        "median_check_all_ms": median(&mut check_all),
        "median_certified": median(&mut checked),
        "max_total_ms": total.iter().copied().fold(0.0, f64::max),
        "selected_successes": solved,
    });
    let fig = |k: &str| figures[k].as_f64().unwrap_or(f64::NAN);
    println!(
        "best of {} on {} queries ({} threads): median {:.1} ms per query (sampling {:.1} ms, \
         picking {:.1} ms with {} of {} candidates certified; checking all {:.1} ms); \
         {solved} selected plans succeed",
        a.n,
        rows.len(),
        figures["threads"],
        fig("median_total_ms"),
        fig("median_sample_ms"),
        fig("median_pick_ms"),
        fig("median_certified"),
        a.n,
        fig("median_check_all_ms"),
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
