//! Native RRTConnect's iterations on the arm datasets' own queries, replayed: each
//! slot's first search exactly as `ambient generate` draws it — the figure the planner's
//! iteration cap is chosen from (`ambient bench arm-iterations`).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use ambient_datasets::arm::{ArmDatasetsConfig, DP_QUERY_STREAM, DQ_QUERY_STREAM};
use ambient_datasets::slots::PLANNER_STREAM;
use ambient_planners::arm_plan::{plan_arm, ArmPlanConfig, ArmPlanError, ArmPlannerKind};
use ambient_scenes::arm::queries::sample_query;
use ambient_scenes::arm::ArmScene;
use ambient_scenes::seed::derive_seed;

use crate::LabError;

/// Whose queries are replayed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stream {
    /// D_q's raw RRTConnect plans.
    Dq,
    /// D_p's initial paths (before the optimiser).
    Dp,
}

impl Stream {
    /// `dq` or `dp`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Dq => "dq",
            Self::Dp => "dp",
        }
    }
}

/// What to replay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmIterationsConfig {
    /// Whose queries, each with that dataset's planner settings.
    pub stream: Stream,
    /// Replay the first attempts of these slots (say 0..10,000, or a manifest's failed
    /// attempts).
    pub slots: Vec<u64>,
    /// The datasets' seed (`[data] seed` of a sweep file).
    pub seed: u64,
    /// Iteration cap while measuring; `None`: only the clock ends a search.
    pub max_iterations: Option<usize>,
    /// Wall-clock limit per search (s).
    pub time_limit_s: f64,
}

/// Iteration quantiles of the solved searches (nearest rank).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IterationQuantiles {
    pub p50: usize,
    pub p90: usize,
    pub p99: usize,
    pub p999: usize,
    pub max: usize,
}

/// What an iteration costs in the searches longer than [`LONG_SEARCH`] (µs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LongSearches {
    pub over_iterations: usize,
    pub searches: usize,
    pub min: f64,
    pub max: f64,
}

/// How many solved searches an iteration cap would fail.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CapLoss {
    pub cap: usize,
    pub solved_searches_lost: usize,
}

/// The summary and every search.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmIterationsReport {
    pub command: String,
    pub stream: &'static str,
    pub seed: u64,
    pub plan: ArmPlanConfig,
    pub searches: usize,
    /// Slots whose sampler found no start/goal (no search, as in generation).
    pub skipped: usize,
    pub solved: usize,
    pub iterations_solved: IterationQuantiles,
    pub us_per_iteration_solved: f64,
    pub us_per_iteration_failed: f64,
    pub us_per_iteration_long_searches: Option<LongSearches>,
    pub solved_above_cap: Vec<CapLoss>,
    pub rows: Vec<SearchRow>,
}

/// One replayed search.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SearchRow {
    pub slot: u64,
    /// The query and the planner's seed, so one search replays on its own (from Python,
    /// `ambient.rrt_connect(scene, start, goal, seed=seed)`, or `ambient plan-classical`).
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    pub seed: u64,
    pub solved: bool,
    pub iterations: usize,
    pub plan_us: f64,
    pub error: Option<String>,
}

/// Searches longer than this (iterations) show what an iteration costs where a cap
/// binds: nearly every sample skipped by the dynamic domain.
pub const LONG_SEARCH: usize = 1_000_000;

/// Nearest-rank quantile of sorted values.
fn quantile(sorted: &[usize], q: f64) -> usize {
    if sorted.is_empty() {
        return 0;
    }
    let k = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

/// Replays every slot's first search on `scene` (in parallel); `tick` is called after
/// each slot.
pub fn run(
    scene: &ArmScene,
    config: &ArmIterationsConfig,
    tick: &(dyn Fn() + Sync),
) -> Result<ArmIterationsReport, LabError> {
    let mut cfg = ArmDatasetsConfig::default();
    cfg.common.seed = config.seed;
    let (stream, plan) = match config.stream {
        Stream::Dq => (DQ_QUERY_STREAM, cfg.dq.plan.clone()),
        Stream::Dp => (DP_QUERY_STREAM, cfg.dp.pipeline.plan.clone()),
    };
    if plan.planner != ArmPlannerKind::NativeRrtConnect {
        return Err(LabError::Config(format!(
            "the {} planner is not native RRTConnect",
            config.stream.name()
        )));
    }
    // The search alone: simplification runs after it and does not change its count.
    let plan = ArmPlanConfig {
        simplify: None,
        max_iterations: config.max_iterations.unwrap_or(usize::MAX),
        time_limit_s: config.time_limit_s,
        ..plan
    };
    if plan.max_iterations == 0 {
        return Err(LabError::Config("--max-iterations 0: must be >= 1".into()));
    }
    // A slot's first attempt, exactly as `ambient generate` draws it (`slots.rs`).
    let query_seed = derive_seed(config.seed, &[stream, 0]);
    let rows: Vec<Option<SearchRow>> = config
        .slots
        .par_iter()
        .map(|&slot| {
            let row = match sample_query(scene, query_seed, slot, &cfg.common.queries) {
                // As in generation, a slot whose sampler finds no start/goal is no search.
                None => None,
                Some(q) => {
                    let seed = derive_seed(config.seed, &[PLANNER_STREAM, slot, 0]);
                    let out = plan_arm(scene.checker(), &q.start, &q.goal, &plan, seed)?;
                    Some(SearchRow {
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
            tick();
            Ok(row)
        })
        .collect::<Result<_, ArmPlanError>>()?;
    let skipped = rows.iter().filter(|r| r.is_none()).count();
    let rows: Vec<SearchRow> = rows.into_iter().flatten().collect();
    let mut solved: Vec<usize> = rows
        .iter()
        .filter(|r| r.solved)
        .map(|r| r.iterations)
        .collect();
    solved.sort_unstable();
    let per_iteration = |pick: &dyn Fn(&SearchRow) -> bool| {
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
    // What an iteration costs where a cap binds: in the long (mostly skipping) searches.
    let long: Vec<f64> = rows
        .iter()
        .filter(|r| r.iterations > LONG_SEARCH)
        .map(|r| r.plan_us / r.iterations as f64)
        .collect();
    let [p50, p90, p99, p999] = [0.5, 0.9, 0.99, 0.999].map(|q| quantile(&solved, q));
    Ok(ArmIterationsReport {
        command: crate::command_line(),
        stream: config.stream.name(),
        seed: config.seed,
        searches: rows.len(),
        skipped,
        solved: solved.len(),
        iterations_solved: IterationQuantiles {
            p50,
            p90,
            p99,
            p999,
            max: solved.last().copied().unwrap_or(0),
        },
        us_per_iteration_solved: per_iteration(&|r| r.solved),
        us_per_iteration_failed: per_iteration(&|r| !r.solved),
        us_per_iteration_long_searches: (!long.is_empty()).then(|| LongSearches {
            over_iterations: LONG_SEARCH,
            searches: long.len(),
            min: long.iter().copied().fold(f64::INFINITY, f64::min),
            max: long.iter().copied().fold(0.0, f64::max),
        }),
        solved_above_cap: [10_000usize, 100_000, 1_000_000, 10_000_000]
            .into_iter()
            .map(|cap| CapLoss {
                cap,
                solved_searches_lost: solved.iter().filter(|&&n| n > cap).count(),
            })
            .collect(),
        plan,
        rows,
    })
}

impl ArmIterationsReport {
    /// The summary lines the command prints.
    pub fn summary(&self) -> String {
        let q = &self.iterations_solved;
        let hardest = self
            .rows
            .iter()
            .filter(|r| r.solved)
            .max_by_key(|r| r.iterations);
        let mut s = format!(
            "{} searches of {} ({} slots without a query): {} solved, {} failed\n",
            self.searches,
            self.stream,
            self.skipped,
            self.solved,
            self.searches - self.solved
        );
        s += &format!(
            "iterations of the solved: p50 {}, p90 {}, p99 {}, p99.9 {}, max {}{}\n",
            q.p50,
            q.p90,
            q.p99,
            q.p999,
            q.max,
            hardest.map_or(String::new(), |r| format!(
                " (slot {}, {:.3} s)",
                r.slot,
                r.plan_us * 1e-6
            ))
        );
        s += &format!(
            "time per iteration: {:.2} µs over the solved searches, {:.3} µs over the failed\n",
            self.us_per_iteration_solved, self.us_per_iteration_failed
        );
        if let Some(l) = &self.us_per_iteration_long_searches {
            s += &format!(
                "time per iteration in the {} searches of over {} iterations: {:.2}–{:.2} µs\n",
                l.searches, l.over_iterations, l.min, l.max
            );
        }
        for r in self.rows.iter().filter(|r| !r.solved) {
            s += &format!(
                "  failed: slot {} after {} iterations, {:.3} s: {}\n",
                r.slot,
                r.iterations,
                r.plan_us * 1e-6,
                r.error.as_deref().unwrap_or("")
            );
        }
        for c in &self.solved_above_cap {
            s += &format!(
                "  a cap of {} iterations would fail {} of the solved searches\n",
                c.cap, c.solved_searches_lost
            );
        }
        s
    }
}
