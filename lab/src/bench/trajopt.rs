//! The native trajectory optimiser against Drake's KinematicTrajectoryOptimization on the
//! same shelf queries and initial curves (`ambient bench trajopt`). The per-query
//! comparison is `ambient_planners::trajopt::compare`; this draws the queries and
//! summarises the rows.

use serde::{Deserialize, Serialize};

use ambient_planners::bridge::drake_arm::DrakeKtoConfig;
use ambient_planners::bridge::pool::WorkerCommand;
use ambient_planners::trajopt::compare::{compare_on_queries, CompareRow};
use ambient_planners::trajopt::pipeline::{DpConfig, DrakeWorkers};
use ambient_scenes::arm::queries::{sample_queries, ArmQueryConfig};
use ambient_scenes::arm::ArmScene;

use crate::LabError;

/// What to compare.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajOptBenchConfig {
    /// Queries drawn by the query sampler; each costs up to Drake's time limit.
    pub queries: usize,
    pub seed: u64,
    /// Drake's solver and time limit.
    pub drake: DrakeKtoConfig,
    /// Drake worker processes (each solve is timed in its own process).
    pub drake_workers: usize,
}

/// Both optimisers' counts and medians over the rows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrajOptSummary {
    pub queries: usize,
    pub native_solved: usize,
    pub drake_solved: usize,
    pub both_solved: usize,
    /// Median of native objective / Drake objective on the queries both solve.
    pub median_objective_ratio: f64,
    pub median_native_cpu_s: f64,
    pub median_drake_cpu_s: f64,
}

/// Runs both optimisers on the same queries; Drake in worker processes started by
/// `worker`.
pub fn run(
    scene: &ArmScene,
    config: &TrajOptBenchConfig,
    worker: WorkerCommand,
) -> Result<Vec<CompareRow>, LabError> {
    let queries: Vec<(Vec<f64>, Vec<f64>)> = sample_queries(
        scene,
        config.queries,
        config.seed,
        &ArmQueryConfig::default(),
    )
    .into_iter()
    .map(|q| (q.start, q.goal))
    .collect();
    Ok(compare_on_queries(
        scene,
        &queries,
        &DpConfig::default(),
        &config.drake,
        config.seed,
        &DrakeWorkers {
            command: worker,
            count: config.drake_workers,
        },
        |_| {},
    )?)
}

/// The upper median of `v` (NaN when empty), as the figures were first reported.
fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Counts and medians over `rows`.
pub fn summarise(rows: &[CompareRow]) -> TrajOptSummary {
    let solved = |s: &str| s == "solved";
    let both: Vec<_> = rows
        .iter()
        .filter(|r| solved(&r.native_status) && solved(&r.drake_status))
        .collect();
    TrajOptSummary {
        queries: rows.len(),
        native_solved: rows.iter().filter(|r| solved(&r.native_status)).count(),
        drake_solved: rows.iter().filter(|r| solved(&r.drake_status)).count(),
        both_solved: both.len(),
        median_objective_ratio: median(
            both.iter()
                .filter_map(|r| Some(r.native_objective? / r.drake_objective?))
                .collect(),
        ),
        median_native_cpu_s: median(
            rows.iter()
                .filter(|r| r.native_objective.is_some())
                .map(|r| r.native_cpu_s)
                .collect(),
        ),
        median_drake_cpu_s: median(
            rows.iter()
                .filter(|r| r.drake_objective.is_some())
                .map(|r| r.drake_cpu_s)
                .collect(),
        ),
    }
}

impl TrajOptSummary {
    /// The line the command prints; `solver` names Drake's solver.
    pub fn line(&self, solver: &str) -> String {
        format!(
            "{} queries: native solved {}, Drake ({solver}) solved {}, both {}; \
             median objective native / Drake on co-solved {:.3}; \
             median CPU-s native {:.3}, Drake {:.3} ({:.1}x)",
            self.queries,
            self.native_solved,
            self.drake_solved,
            self.both_solved,
            self.median_objective_ratio,
            self.median_native_cpu_s,
            self.median_drake_cpu_s,
            self.median_drake_cpu_s / self.median_native_cpu_s
        )
    }
}
