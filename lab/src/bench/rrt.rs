//! Native RRT against OMPL's RRT on the paper's maze: per-query time and validity
//! checks, under both motion-check modes, on the same queries and the same Rust checker.

use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

use ambient_planners::bridge::ompl::{
    maze_checkers, MotionCheck, OmplConfig, OmplPlanner, OmplPlannerKind,
};
use ambient_planners::prelude::*;
use ambient_scenes::{Maze, QuerySampler, SamplerConfig};

use super::stats::percentile;
use crate::LabError;

/// What to time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RrtBenchConfig {
    /// Maze queries (start/goal pairs of the default sampler).
    pub queries: u64,
    /// RRT range (m), the D_q default; a longer range means fewer, longer edges.
    pub range: f64,
    /// Spacing of the discrete motion checks (m); halving it doubles checking time.
    pub resolution: f64,
    /// Query seed.
    pub seed: u64,
}

impl Default for RrtBenchConfig {
    fn default() -> Self {
        Self {
            queries: 1000,
            range: 0.3,
            resolution: 0.01,
            seed: 2026,
        }
    }
}

/// One planner under one motion check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RrtRow {
    pub motion_check: &'static str,
    pub planner: &'static str,
    pub solved: usize,
    pub median_ms: f64,
    pub p90_ms: f64,
    pub mean_checks: f64,
}

/// The benchmark's figures (the JSON of `docs/bench-rrt.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RrtReport {
    pub command: String,
    pub queries: u64,
    pub range_m: f64,
    pub resolution_m: f64,
    pub rows: Vec<RrtRow>,
    /// OMPL median / native median, per motion check: OMPL's `solve()` alone, and the
    /// whole call from Rust (reseed, planner set-up, solve, path read-back).
    pub ratios: Vec<(String, f64)>,
}

impl RrtReport {
    /// The table and ratios as the command prints them.
    pub fn markdown(&self) -> String {
        let mut s = String::from(
            "| motion check | planner | solved | median ms/query | p90 ms/query | checks/query |\n\
             |---|---|---|---|---|---|\n",
        );
        for r in &self.rows {
            s += &format!(
                "| {} | {} | {} | {:.4} | {:.4} | {:.0} |\n",
                r.motion_check, r.planner, r.solved, r.median_ms, r.p90_ms, r.mean_checks
            );
        }
        for (mode, ratio) in &self.ratios {
            s += &format!("{mode}: OMPL / native median time = {ratio:.1}x\n");
        }
        s
    }
}

fn row(motion_check: &'static str, planner: &'static str, mut t: Vec<f64>, checks: f64) -> RrtRow {
    let n = t.len();
    RrtRow {
        motion_check,
        planner,
        solved: n,
        median_ms: percentile(&mut t, 0.5) * 1e3,
        p90_ms: percentile(&mut t, 0.9) * 1e3,
        mean_checks: checks / n.max(1) as f64,
    }
}

/// A checker that counts its calls, as OMPL's bridge counts the calls into Rust.
struct Counting<'a, C> {
    inner: &'a C,
    calls: AtomicU64,
}

impl<C: StateValidityChecker<2>> StateValidityChecker<2> for Counting<'_, C> {
    fn is_valid(&self, q: &[f64; 2]) -> bool {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.inner.is_valid(q)
    }
}

impl<C: MotionValidator<2>> MotionValidator<2> for Counting<'_, C> {
    fn check_motion(&self, a: &[f64; 2], b: &[f64; 2]) -> bool {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.inner.check_motion(a, b)
    }
}

/// Plans every query with native RRT, then with OMPL (one pass per planner, so neither
/// runs on caches the other just evicted), under exact and discrete motion checks;
/// `tick` is called after each planned query (`2 × 2 × queries` in all).
pub fn run(config: &RrtBenchConfig, tick: &mut dyn FnMut()) -> Result<RrtReport, LabError> {
    let maze = Arc::new(Maze::default_maze());
    let sampler = QuerySampler::new(&maze, SamplerConfig::default());
    let b = maze.bounds();
    let rrt = Rrt::new(RrtConfig {
        range: config.range,
        goal_bias: 0.05,
    });
    let mut rows = Vec::new();
    let mut ratios = Vec::new();
    for (mode, name) in [
        (MotionCheck::Exact, "exact"),
        (MotionCheck::Discrete, "discrete"),
    ] {
        let cfg = OmplConfig {
            planner: OmplPlannerKind::Rrt,
            range: config.range,
            goal_bias: 0.05,
            motion_check: mode,
            resolution: config.resolution,
            time_limit_s: 10.0,
        };
        // The same Rust checker for both planners under each motion-check mode.
        let margin = if mode == MotionCheck::Exact {
            0.0
        } else {
            0.5 * config.resolution
        };
        let checker = MazeValidity::with_margin(&maze, margin);
        // State checks (inside discrete motion checks too) plus exact motion checks.
        let counting_state = Counting {
            inner: &checker,
            calls: 0.into(),
        };
        let counting_motion = Counting {
            inner: &checker,
            calls: 0.into(),
        };
        let discrete = DiscreteMotionValidator {
            checker: &counting_state,
            resolution: config.resolution,
        };
        let motion: &(dyn MotionValidator<2> + Sync) = match mode {
            MotionCheck::Exact => &counting_motion,
            MotionCheck::Discrete => &discrete,
        };
        let si = SpaceInformation::new(BoxSpace::new(b.lower, b.upper), &counting_state, motion);
        let (f, m) = maze_checkers(&maze, &cfg);
        let ompl = OmplPlanner::new(&b.lower, &b.upper, f, m, &cfg)?;
        let (mut tn, mut to, mut trip) = (Vec::new(), Vec::new(), Vec::new());
        let mut ompl_checks = 0u64;
        // Queries this checker rejects (within the discrete margin of a wall) are skipped.
        let queries: Vec<_> = (0..config.queries)
            .map(|i| (i, sampler.query(config.seed, i)))
            .filter(|(_, q)| checker.is_valid(&q.start) && checker.is_valid(&q.goal))
            .collect();
        for (i, q) in &queries {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(*i);
            let t0 = Instant::now();
            let r = rrt.solve(&si, q.start, q.goal, &Termination::default(), &mut rng);
            let dt = t0.elapsed().as_secs_f64();
            if r.is_ok() {
                tn.push(dt);
            }
            tick();
        }
        for (i, q) in &queries {
            let t0 = Instant::now();
            let r = ompl.solve(&q.start, &q.goal, *i as u32 + 1);
            let dt = t0.elapsed().as_secs_f64();
            if let Ok(s) = r {
                to.push(s.solve_time_s);
                trip.push(dt);
                ompl_checks += s.checks;
            }
            tick();
        }
        let native_checks =
            (counting_state.calls.into_inner() + counting_motion.calls.into_inner()) as f64;
        let rn = row(name, "native", tn, native_checks);
        let ro = row(name, "ompl solve()", to, ompl_checks as f64);
        let rt = row(name, "ompl via python", trip, ompl_checks as f64);
        ratios.push((format!("{name}, solve()"), ro.median_ms / rn.median_ms));
        ratios.push((format!("{name}, via python"), rt.median_ms / rn.median_ms));
        rows.extend([rn, ro, rt]);
    }
    Ok(RrtReport {
        command: crate::command_line(),
        queries: config.queries,
        range_m: config.range,
        resolution_m: config.resolution,
        rows,
        ratios,
    })
}
