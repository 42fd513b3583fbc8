//! The latency of best-of-N planning for one query — N plans sampled in one batch, the
//! best kept — as a planner is called (`ambient bench best-of`). The pick is made twice
//! per query: by checking every candidate (as an evaluation does, the reference) and by
//! [`pick_best`] (a waypoint bound first, certifying only the candidates that can still
//! win, as a planner does); the two must agree. The bound is also timed alone against
//! its reference computation (the arm's f64 signed distances, where the planner's bound
//! runs on the batched f32 kernel), on the same candidates.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

use ambient_eval::best_of_n::{best_of_groups, pick_best};
use ambient_eval::environment::{EnvQuery, Environment};
use ambient_eval::harness::{checked_meta, environment_for};
use ambient_eval::Smoothness;
use ambient_nmp::policy::Policy;
use ambient_nmp::trainer::Trainer;

use super::stats::median;
use crate::machine::Cpu;
use crate::LabError;

/// What to time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestOfConfig {
    /// Full-plan planners timed on the same queries, query by query (a teacher and its
    /// distilled students, say).
    pub checkpoints: Vec<PathBuf>,
    /// Scene file; omitted, the built-in scene for the first checkpoint.
    pub scene: Option<PathBuf>,
    /// Held-out queries timed one after another (after one untimed warm-up query).
    pub queries: usize,
    /// Plans per query, each timed (for example 1, 10 and 100).
    pub n: Vec<usize>,
    pub seed: u64,
}

impl Default for BestOfConfig {
    fn default() -> Self {
        Self {
            checkpoints: Vec::new(),
            scene: None,
            queries: 20,
            n: vec![100],
            seed: 0,
        }
    }
}

/// One planner at one N: medians over the timed queries (ms).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BestOfFigures {
    pub checkpoint: PathBuf,
    pub sampler: String,
    pub calls: usize,
    pub n: usize,
    pub queries: usize,
    /// Sampling plus picking.
    pub median_total_ms: f64,
    pub p95_total_ms: f64,
    pub median_sample_ms: f64,
    pub median_pick_ms: f64,
    pub median_check_all_ms: f64,
    pub median_bound_ms: f64,
    pub median_bound_reference_ms: f64,
    /// Median over queries of reference bound time / bound time.
    pub median_bound_speedup: f64,
    /// Candidates certified by the pick (median).
    pub median_certified: f64,
    pub max_total_ms: f64,
    pub selected_successes: usize,
}

/// The benchmark's JSON (as in `docs/results/distill/bench-best-of*.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BestOfReport {
    pub scene: String,
    pub seed: u64,
    pub threads: usize,
    pub cpu: Cpu,
    pub planners: Vec<BestOfFigures>,
}

impl BestOfReport {
    /// One line per planner and N, as the command prints them.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        for f in &self.planners {
            s += &format!(
                "{} ({}), best of {} on {} queries: median {:.1} ms per query, p95 {:.1} ms \
                 (sampling {:.1} ms, picking {:.1} ms with {} of {} candidates certified; \
                 checking all {:.1} ms; the bound {:.2} ms against {:.2} ms by its reference, \
                 {:.1}x); {} selected plans succeed\n",
                f.checkpoint.display(),
                f.sampler,
                f.n,
                f.queries,
                f.median_total_ms,
                f.p95_total_ms,
                f.median_sample_ms,
                f.median_pick_ms,
                f.median_certified,
                f.n,
                f.median_check_all_ms,
                f.median_bound_ms,
                f.median_bound_reference_ms,
                f.median_bound_speedup,
                f.selected_successes,
            );
        }
        s
    }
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

/// Samples `n` plans for `q` with `planner`, then picks the best twice (checking every
/// candidate, and by the bound first); errors when the two picks differ.
fn time_query(
    planner: &Trainer,
    env: &dyn Environment,
    q: &EnvQuery,
    n: usize,
    seed: u64,
) -> Result<Row, LabError> {
    let criteria = env.default_criteria();
    let (dof, h) = (env.dof(), planner.plan_horizon());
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
        return Err(LabError::Mismatch(format!(
            "candidate {k}: bound {:?}, reference bound {:?}, check {:?}",
            bounds[k], reference[k], all.checks[k]
        )));
    }
    if pick.index != all.selected[0] || pick.check != all.checks[pick.index] {
        return Err(LabError::Mismatch(format!(
            "the bounded pick (candidate {}) differs from checking all (candidate {})",
            pick.index, all.selected[0]
        )));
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
fn figures(ckpt: &Path, planner: &Trainer, n: usize, rows: &[Row]) -> BestOfFigures {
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
    let mut sampler = planner.config.sampler.label(planner.config.diffusion_steps);
    if let Some(p) = planner.config.spline_projection {
        sampler += &format!(" + B-spline K={}", p.control_points);
        // A student that samples fewer waypoints than it returns says so: its speed
        // comes from the sampled horizon, not the sampler.
        if planner.plan_horizon() != planner.horizon {
            sampler += &format!(
                ", {} sampled → {} waypoints",
                planner.horizon,
                planner.plan_horizon()
            );
        }
    }
    BestOfFigures {
        checkpoint: ckpt.to_path_buf(),
        sampler,
        calls: planner.config.sampler.calls(planner.config.diffusion_steps),
        n,
        queries: rows.len(),
        median_total_ms: median(&mut total),
        p95_total_ms: p95,
        median_sample_ms: median(&mut sample),
        median_pick_ms: median(&mut pick),
        median_check_all_ms: median(&mut check_all),
        median_bound_ms: median(&mut bound),
        median_bound_reference_ms: median(&mut bound_reference),
        median_bound_speedup: median(&mut ratios),
        median_certified: median(&mut checked),
        max_total_ms: sorted.last().copied().unwrap_or(0.0),
        selected_successes: rows.iter().filter(|r| r.success).count(),
    }
}

/// Times every checkpoint at every N on the same held-out queries; errors when a pick
/// by the bound differs from checking every candidate.
pub fn run(config: &BestOfConfig) -> Result<BestOfReport, LabError> {
    let Some(first) = config.checkpoints.first() else {
        return Err(LabError::Config("--checkpoint: none given".into()));
    };
    if config.queries == 0 || config.n.contains(&0) {
        return Err(LabError::Config(
            "--queries and --n must be at least 1".into(),
        ));
    }
    let env = environment_for(config.scene.as_deref(), first)?;
    let mut planners = Vec::new();
    for ckpt in &config.checkpoints {
        checked_meta(ckpt, env.as_ref())?;
        let planner = Trainer::load_for_sampling(ckpt, tch::Device::Cpu)?;
        if !matches!(planner.config.policy, Policy::FullPlan) {
            return Err(LabError::Config(format!(
                "{}: best-of-N latency is for full-plan planners; this one is a chunk policy",
                ckpt.display()
            )));
        }
        planners.push(planner);
    }
    let queries = env.held_out_queries(config.queries + 1, config.seed)?;
    // rows[planner][n]: every planner and N on each query before the next query, so a
    // drift of the machine's speed falls on all of them alike.
    let mut rows: Vec<Vec<Vec<Row>>> = planners
        .iter()
        .map(|_| config.n.iter().map(|_| Vec::new()).collect())
        .collect();
    for (k, q) in queries.iter().enumerate() {
        for (i, planner) in planners.iter().enumerate() {
            for (j, &n) in config.n.iter().enumerate() {
                let row = time_query(planner, env.as_ref(), q, n, config.seed + k as u64).map_err(
                    |e| e.context(format!("{}, query {k}", config.checkpoints[i].display())),
                )?;
                // The first query warms caches and libtorch's kernels up, untimed.
                if k > 0 {
                    rows[i][j].push(row);
                }
            }
        }
    }
    let mut results = Vec::new();
    for (i, planner) in planners.iter().enumerate() {
        for (j, &n) in config.n.iter().enumerate() {
            results.push(figures(&config.checkpoints[i], planner, n, &rows[i][j]));
        }
    }
    Ok(BestOfReport {
        scene: env.name().to_string(),
        seed: config.seed,
        threads: rayon::current_num_threads(),
        cpu: Cpu::detect(),
        planners: results,
    })
}
