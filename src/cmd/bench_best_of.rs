//! `ambient bench best-of`: the latency of best-of-N planning for one query — N plans
//! sampled in one batch, the best kept — as a planner is called. The pick is made twice
//! per query: by checking every candidate (as an evaluation does, the reference) and by
//! [`pick_best`] (a waypoint bound first, certifying only the candidates that can still
//! win, as a planner does); the two must agree. The bound is also timed alone against
//! its reference computation (the arm's f64 signed distances, where the planner's bound
//! runs on the batched f32 kernel), on the same candidates.

use anyhow::{bail, Context, Result};
use clap::Args;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

use ambient_eval::best_of_n::{best_of_groups, pick_best};
use ambient_eval::environment::{EnvQuery, Environment};
use ambient_eval::harness::checked_meta;
use ambient_eval::Smoothness;
use ambient_nmp::policy::Policy;
use ambient_nmp::trainer::Trainer;

#[derive(Args)]
pub struct BestOfBenchArgs {
    /// Checkpoint of a full-plan planner; repeat it to time several (a teacher and its
    /// distilled students, say) on the same queries in one run, query by query.
    #[arg(long, required = true)]
    checkpoint: Vec<PathBuf>,
    /// Scene (default: the built-in scene for the first checkpoint's dof).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Held-out queries timed one after another (after one untimed warm-up query).
    #[arg(long, default_value_t = 20)]
    queries: usize,
    /// Plans per query; repeat it to time several N (for example 1, 10 and 100).
    #[arg(long, default_values_t = [100])]
    n: Vec<usize>,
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
    /// The bound alone over every candidate, as picking computes it.
    bound: f64,
    /// The same bounds by the reference computation (the arm's f64 distances).
    bound_reference: f64,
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

/// Samples `n` plans for `q` with `planner`, then picks the best twice (checking every
/// candidate, and by the bound first); errors when the two picks differ.
fn time_query(
    planner: &Trainer,
    env: &dyn Environment,
    q: &EnvQuery,
    n: usize,
    seed: u64,
) -> Result<Row> {
    let criteria = env.default_criteria();
    let (dof, h) = (env.dof(), planner.horizon);
    let smooth = Smoothness::new(h);
    let f = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
    let t0 = Instant::now();
    let plans = Vec::<f32>::try_from(
        planner
            .sample(&f(&q.start), &f(&q.goal), n, seed)?
            .flatten(0, -1),
    )?;
    let t1 = Instant::now();
    let candidates: Vec<&[f32]> = plans.chunks_exact(h * dof).collect();
    let all = best_of_groups(
        &candidates,
        n,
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
    // The bound alone, then its reference computation, on the same candidates and
    // threads as picking: the ratio of the two is what the batched kernel buys.
    let bounds: Vec<_> = candidates
        .par_iter()
        .map(|p| env.check_bound(p, q, &criteria))
        .collect();
    let t4 = Instant::now();
    let reference: Vec<_> = candidates
        .par_iter()
        .map(|p| env.check_bound_reference(p, q, &criteria))
        .collect();
    let t5 = Instant::now();
    if let Some(k) = (0..n).find(|&k| {
        bounds[k] != pick.bounds[k]
            || !bounds[k].holds_for(&all.checks[k])
            || !reference[k].holds_for(&all.checks[k])
    }) {
        bail!(
            "candidate {k}: bound {:?}, reference bound {:?}, check {:?}",
            bounds[k],
            reference[k],
            all.checks[k]
        );
    }
    if pick.index != all.selected[0] || pick.check != all.checks[pick.index] {
        bail!(
            "the bounded pick (candidate {}) differs from checking all (candidate {})",
            pick.index,
            all.selected[0]
        );
    }
    Ok(Row {
        sample: (t1 - t0).as_secs_f64(),
        check_all: (t2 - t1).as_secs_f64(),
        pick: (t3 - t2).as_secs_f64(),
        bound: (t4 - t3).as_secs_f64(),
        bound_reference: (t5 - t4).as_secs_f64(),
        checked: pick.checked,
        success: pick.check.success,
    })
}

/// The figures of one planner at one N over its timed rows.
fn figures(ckpt: &Path, planner: &Trainer, n: usize, rows: &[Row]) -> serde_json::Value {
    let ms = |f: fn(&Row) -> f64| -> Vec<f64> { rows.iter().map(|r| f(r) * 1e3).collect() };
    let mut sample = ms(|r| r.sample);
    let mut check_all = ms(|r| r.check_all);
    let mut pick = ms(|r| r.pick);
    let mut bound = ms(|r| r.bound);
    let mut bound_reference = ms(|r| r.bound_reference);
    let mut ratios: Vec<f64> = rows.iter().map(|r| r.bound_reference / r.bound).collect();
    let mut total: Vec<f64> = sample.iter().zip(&pick).map(|(s, p)| s + p).collect();
    let mut checked: Vec<f64> = rows.iter().map(|r| r.checked as f64).collect();
    let mut sorted = total.clone();
    sorted.sort_by(f64::total_cmp);
    let p95 = sorted[((sorted.len() as f64 * 0.95).ceil() as usize).clamp(1, sorted.len()) - 1];
    serde_json::json!({
        "checkpoint": ckpt,
        "sampler": planner.config.sampler.label(planner.config.diffusion_steps),
        "calls": planner.config.sampler.calls(planner.config.diffusion_steps),
        "n": n,
        "queries": rows.len(),
        "median_total_ms": median(&mut total),
        "p95_total_ms": p95,
        "median_sample_ms": median(&mut sample),
        "median_pick_ms": median(&mut pick),
        "median_check_all_ms": median(&mut check_all),
        "median_bound_ms": median(&mut bound),
        "median_bound_reference_ms": median(&mut bound_reference),
        "median_bound_speedup": median(&mut ratios),
        "median_certified": median(&mut checked),
        "max_total_ms": sorted.last().copied().unwrap_or(0.0),
        "selected_successes": rows.iter().filter(|r| r.success).count(),
    })
}

pub fn run(a: BestOfBenchArgs) -> Result<()> {
    if a.queries == 0 || a.n.contains(&0) {
        bail!("--queries and --n must be at least 1");
    }
    let env = super::eval::environment(a.scene.as_deref(), &a.checkpoint[0])?;
    let mut planners = Vec::new();
    for ckpt in &a.checkpoint {
        checked_meta(ckpt, env.as_ref())?;
        let planner = Trainer::load_for_sampling(ckpt, tch::Device::Cpu)?;
        if !matches!(planner.config.policy, Policy::FullPlan) {
            bail!(
                "{}: best-of-N latency is for full-plan planners; this one is a chunk policy",
                ckpt.display()
            );
        }
        planners.push(planner);
    }
    let queries = env.held_out_queries(a.queries + 1, a.seed)?;
    // rows[planner][n]: every planner and N on each query before the next query, so a
    // drift of the machine's speed falls on all of them alike.
    let mut rows: Vec<Vec<Vec<Row>>> = planners
        .iter()
        .map(|_| a.n.iter().map(|_| Vec::new()).collect())
        .collect();
    for (k, q) in queries.iter().enumerate() {
        for (i, planner) in planners.iter().enumerate() {
            for (j, &n) in a.n.iter().enumerate() {
                let row = time_query(planner, env.as_ref(), q, n, a.seed + k as u64)
                    .with_context(|| format!("{}, query {k}", a.checkpoint[i].display()))?;
                // The first query warms caches and libtorch's kernels up, untimed.
                if k > 0 {
                    rows[i][j].push(row);
                }
            }
        }
    }
    let mut results = Vec::new();
    for (i, planner) in planners.iter().enumerate() {
        for (j, &n) in a.n.iter().enumerate() {
            let f = figures(&a.checkpoint[i], planner, n, &rows[i][j]);
            let fig = |k: &str| f[k].as_f64().unwrap_or(f64::NAN);
            println!(
                "{} ({}), best of {n} on {} queries: median {:.1} ms per query, p95 {:.1} ms \
                 (sampling {:.1} ms, picking {:.1} ms with {} of {n} candidates certified; \
                 checking all {:.1} ms; the bound {:.2} ms against {:.2} ms by its reference, \
                 {:.1}x); {} selected plans succeed",
                a.checkpoint[i].display(),
                f["sampler"].as_str().unwrap_or(""),
                f["queries"],
                fig("median_total_ms"),
                fig("p95_total_ms"),
                fig("median_sample_ms"),
                fig("median_pick_ms"),
                fig("median_certified"),
                fig("median_check_all_ms"),
                fig("median_bound_ms"),
                fig("median_bound_reference_ms"),
                fig("median_bound_speedup"),
                f["selected_successes"],
            );
            results.push(f);
        }
    }
    let figures = serde_json::json!({
        "scene": env.name(),
        "seed": a.seed,
        "threads": rayon::current_num_threads(),
        "cpu": super::cpu::cpu_model(),
        "planners": results,
    });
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
