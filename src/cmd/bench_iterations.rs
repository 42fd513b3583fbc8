//! `ambient bench arm-iterations`: the iterations native RRTConnect takes on the arm
//! datasets' own queries, the figure its iteration cap is chosen from.

use anyhow::{bail, Result};
use clap::Args;
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;

use ambient_datasets::arm::{ArmDatasetsConfig, DP_QUERY_STREAM, DQ_QUERY_STREAM};
use ambient_datasets::slots::PLANNER_STREAM;
use ambient_planners::arm_plan::{plan_arm, ArmPlanConfig, ArmPlannerKind};
use ambient_scenes::arm::queries::sample_query;
use ambient_scenes::arm::ArmScene;
use ambient_scenes::seed::derive_seed;

#[derive(Args)]
pub struct ArmIterationsBenchArgs {
    /// Whose queries: `dq` (raw RRTConnect plans) or `dp` (the optimiser's initial
    /// paths), each with that dataset's planner settings.
    #[arg(long, default_value = "dq", value_parser = ["dq", "dp"])]
    stream: String,
    /// Replay the first attempts of slots 0..N, the searches the dataset itself runs.
    #[arg(long, default_value_t = 10_000)]
    slots: u64,
    /// Replay only these slots (comma-separated), e.g. a manifest's failed attempts.
    #[arg(long, value_delimiter = ',')]
    only: Vec<u64>,
    /// The datasets' seed (`[data] seed` of a sweep file).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Iteration cap while measuring; omitted, none (only the clock ends a search).
    #[arg(long)]
    max_iterations: Option<usize>,
    /// Wall-clock limit per search (s).
    #[arg(long, default_value_t = 10.0)]
    time_limit: f64,
    /// Arm scene; omitted, the built-in shelf (what `environment = "shelf"` generates on).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Write the summary and every search as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// One replayed search.
#[derive(Serialize)]
struct Row {
    slot: u64,
    /// The query and the planner's seed, so one search replays on its own (from Python,
    /// `ambient.rrt_connect(scene, start, goal, seed=seed)`, or `ambient plan-classical`).
    start: Vec<f64>,
    goal: Vec<f64>,
    seed: u64,
    solved: bool,
    iterations: usize,
    plan_us: f64,
    error: Option<String>,
}

/// Searches longer than this (iterations) show what an iteration costs where a cap
/// binds: nearly every sample skipped by the dynamic domain.
const LONG_SEARCH: usize = 1_000_000;

/// Nearest-rank quantile of sorted values.
fn quantile(sorted: &[usize], q: f64) -> usize {
    if sorted.is_empty() {
        return 0;
    }
    let k = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

pub fn run(a: ArmIterationsBenchArgs) -> Result<()> {
    let scene = match &a.scene {
        Some(p) => ArmScene::load(p)?,
        None => ArmScene::default_shelf(),
    };
    let mut cfg = ArmDatasetsConfig::default();
    cfg.common.seed = a.seed;
    let (stream, mut plan) = match a.stream.as_str() {
        "dq" => (DQ_QUERY_STREAM, cfg.dq.plan.clone()),
        _ => (DP_QUERY_STREAM, cfg.dp.pipeline.plan.clone()),
    };
    if plan.planner != ArmPlannerKind::NativeRrtConnect {
        bail!("the {} planner is not native RRTConnect", a.stream);
    }
    // The search alone: simplification runs after it and does not change its count.
    plan = ArmPlanConfig {
        simplify: None,
        max_iterations: a.max_iterations.unwrap_or(usize::MAX),
        time_limit_s: a.time_limit,
        ..plan
    };
    if plan.max_iterations == 0 {
        bail!("--max-iterations 0: must be >= 1");
    }
    let slots: Vec<u64> = if a.only.is_empty() {
        (0..a.slots).collect()
    } else {
        a.only.clone()
    };
    // A slot's first attempt, exactly as `ambient generate` draws it (`slots.rs`).
    let query_seed = derive_seed(a.seed, &[stream, 0]);
    let bar = indicatif::ProgressBar::new(slots.len() as u64);
    let rows: Vec<Option<Row>> = slots
        .par_iter()
        .map(|&slot| {
            let row = match sample_query(&scene, query_seed, slot, &cfg.common.queries) {
                // As in generation, a slot whose sampler finds no start/goal is no search.
                None => None,
                Some(q) => {
                    let seed = derive_seed(a.seed, &[PLANNER_STREAM, slot, 0]);
                    let out = plan_arm(scene.checker(), &q.start, &q.goal, &plan, seed)?;
                    Some(Row {
                        slot,
                        start: q.start.to_vec(),
                        goal: q.goal.to_vec(),
                        seed,
                        solved: out.path.is_ok(),
                        iterations: out.iterations.unwrap_or(0),
                        plan_us: out.plan_us,
                        error: out.path.err().map(|e| e.to_string()),
                    })
                }
            };
            bar.inc(1);
            Ok(row)
        })
        .collect::<Result<_, ambient_planners::arm_plan::ArmPlanError>>()?;
    bar.finish_and_clear();
    let skipped = rows.iter().filter(|r| r.is_none()).count();
    let rows: Vec<Row> = rows.into_iter().flatten().collect();
    let mut solved: Vec<usize> = rows
        .iter()
        .filter(|r| r.solved)
        .map(|r| r.iterations)
        .collect();
    solved.sort_unstable();
    let per_iteration = |pick: &dyn Fn(&Row) -> bool| {
        let (us, it) = rows
            .iter()
            .filter(|r| pick(r) && r.iterations > 0)
            .fold((0.0, 0.0), |(us, it), r| {
                (us + r.plan_us, it + r.iterations as f64)
            });
        if it > 0.0 {
            us / it
        } else {
            f64::NAN
        }
    };
    let (us_solved, us_failed) = (per_iteration(&|r| r.solved), per_iteration(&|r| !r.solved));
    // What an iteration costs where a cap binds: in the long (mostly skipping) searches.
    let long: Vec<f64> = rows
        .iter()
        .filter(|r| r.iterations > LONG_SEARCH)
        .map(|r| r.plan_us / r.iterations as f64)
        .collect();
    let long_range = (
        long.iter().copied().fold(f64::INFINITY, f64::min),
        long.iter().copied().fold(0.0, f64::max),
    );
    let [p50, p90, p99, p999] = [0.5, 0.9, 0.99, 0.999].map(|q| quantile(&solved, q));
    let largest = solved.last().copied().unwrap_or(0);
    let hardest = rows
        .iter()
        .filter(|r| r.solved)
        .max_by_key(|r| r.iterations);
    println!(
        "{} searches of {} ({} slots without a query): {} solved, {} failed",
        rows.len(),
        a.stream,
        skipped,
        solved.len(),
        rows.len() - solved.len()
    );
    println!(
        "iterations of the solved: p50 {}, p90 {}, p99 {}, p99.9 {}, max {}{}",
        p50,
        p90,
        p99,
        p999,
        largest,
        hardest.map_or(String::new(), |r| format!(
            " (slot {}, {:.3} s)",
            r.slot,
            r.plan_us * 1e-6
        ))
    );
    println!(
        "time per iteration: {us_solved:.2} µs over the solved searches, {us_failed:.3} µs over the failed"
    );
    if !long.is_empty() {
        println!(
            "time per iteration in the {} searches of over {LONG_SEARCH} iterations: {:.2}–{:.2} µs",
            long.len(),
            long_range.0,
            long_range.1
        );
    }
    for r in rows.iter().filter(|r| !r.solved) {
        println!(
            "  failed: slot {} after {} iterations, {:.3} s: {}",
            r.slot,
            r.iterations,
            r.plan_us * 1e-6,
            r.error.as_deref().unwrap_or("")
        );
    }
    let caps: Vec<(usize, usize)> = [10_000usize, 100_000, 1_000_000, 10_000_000]
        .into_iter()
        .map(|cap| (cap, solved.iter().filter(|&&n| n > cap).count()))
        .collect();
    for (cap, lost) in &caps {
        println!("  a cap of {cap} iterations would fail {lost} of the solved searches");
    }
    if let Some(path) = &a.out {
        let json = serde_json::json!({
            "command": std::env::args().collect::<Vec<_>>().join(" "),
            "stream": a.stream,
            "seed": a.seed,
            "plan": plan,
            "searches": rows.len(),
            "skipped": skipped,
            "solved": solved.len(),
            "iterations_solved": {
                "p50": p50,
                "p90": p90,
                "p99": p99,
                "p999": p999,
                "max": largest,
            },
            "us_per_iteration_solved": us_solved,
            "us_per_iteration_failed": us_failed,
            "us_per_iteration_long_searches": if long.is_empty() { serde_json::Value::Null } else {
                serde_json::json!({"over_iterations": LONG_SEARCH, "searches": long.len(), "min": long_range.0, "max": long_range.1})
            },
            "solved_above_cap": caps.iter().map(|(c, n)| serde_json::json!({"cap": c, "solved_searches_lost": n})).collect::<Vec<_>>(),
            "rows": rows,
        });
        super::ensure_parent(path)?;
        ambient_scenes::arm::files::write_json_atomic(path, &json)?;
    }
    Ok(())
}
