//! The MotionBenchMaker benchmark: one arm planner on every valid problem of a
//! problems file, timed per problem (plan, simplification, set-up), as VAMP reports
//! its figures.

use ambient_scenes::arm::mbm::MbmInstance;
use serde::{Deserialize, Serialize};

use crate::arm_plan::{plan_arm, ArmPlanConfig, ArmPlanError};

/// Benchmark parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MbmBenchConfig {
    /// How each problem is planned.
    pub plan: ArmPlanConfig,
    /// Problem `k` (in file order, valid problems only) plans with seed `seed + k`.
    pub seed: u64,
    /// Timed passes over the problems (the same seeds, so the same paths): each time
    /// reported is a problem's median over the passes, which keeps a noisy machine's
    /// slow spells out of the figures.
    pub repeats: usize,
}

impl Default for MbmBenchConfig {
    fn default() -> Self {
        Self {
            plan: ArmPlanConfig::default(),
            seed: 0,
            repeats: 1,
        }
    }
}

/// One problem's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MbmProblemResult {
    pub scenario: String,
    pub index: usize,
    pub solved: bool,
    /// Planning time (µs): the native `solve`, or the whole OMPL call from Rust
    /// (reseed, planner construction, solve, path read-back).
    pub plan_us: f64,
    /// OMPL's own `solve()` time (µs); equal to `plan_us` for the native planner.
    pub solve_us: f64,
    /// Simplification time (µs); 0 without simplification.
    pub simplify_us: f64,
    /// Checker (and for OMPL, Python problem) set-up for this scene (µs), untimed in
    /// `plan_us` as in VAMP's figures.
    pub setup_us: f64,
    /// Joint-space length of the raw planner path (rad).
    pub raw_length: f64,
    /// Joint-space path length (rad), after simplification when simplified.
    pub length: f64,
    /// Calls from OMPL into Rust's state and motion checks (0 for the native planner).
    pub callbacks: u64,
    /// Planner error when unsolved.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    pub path: Vec<[f64; 7]>,
}

/// Median, mean and 95th percentile of a set of times (µs).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TimeStats {
    pub median: f64,
    pub mean: f64,
    pub p95: f64,
}

impl TimeStats {
    /// Statistics of `v` (linear interpolation between order statistics); zeros when
    /// empty.
    pub fn of(v: &[f64]) -> Self {
        if v.is_empty() {
            return Self::default();
        }
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        let q = |p: f64| {
            let x = p * (s.len() - 1) as f64;
            let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
            s[lo] + (x - lo as f64) * (s[hi] - s[lo])
        };
        Self {
            median: q(0.5),
            mean: s.iter().sum::<f64>() / s.len() as f64,
            p95: q(0.95),
        }
    }
}

/// Summary over the solved problems.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MbmSummary {
    pub problems: usize,
    pub solved: usize,
    pub plan_us: TimeStats,
    /// OMPL's `solve()` alone (equal to `plan_us` for the native planner).
    pub solve_us: TimeStats,
    /// Per-scene set-up, not in `plan_us`.
    pub setup_us: TimeStats,
    pub simplify_us: TimeStats,
    /// Plan plus simplification.
    pub total_us: TimeStats,
    /// Mean raw and final path lengths (rad).
    pub mean_raw_length: f64,
    pub mean_length: f64,
}

/// The whole benchmark output (`ambient bench mbm --out`; docs/FORMATS.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MbmReport {
    pub planner: String,
    pub config: MbmBenchConfig,
    pub problems: Vec<MbmProblemResult>,
    pub summary: MbmSummary,
    /// Plan times per scenario, by name: an overall median can hide one scenario far
    /// slower than the rest.
    #[serde(default)]
    pub scenarios: std::collections::BTreeMap<String, ScenarioSummary>,
}

/// One scenario's problems: how many were solved and their plan times.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioSummary {
    pub problems: usize,
    pub solved: usize,
    /// Plan times of the solved problems (µs).
    pub plan_us: TimeStats,
}

/// Why the benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum MbmBenchError {
    #[error("problem {scenario} {index}: {source}")]
    Problem {
        scenario: String,
        index: usize,
        source: ArmPlanError,
    },
    #[error("no valid problems to run")]
    Empty,
}

/// Runs `config`'s planner on every valid problem, `config.repeats` passes (after one
/// untimed warm-up plan on the first problem), calling `progress(done, total)` after
/// each plan.
///
/// ```no_run
/// use ambient_planners::mbm_bench::{run_mbm, MbmBenchConfig};
/// use ambient_scenes::arm::mbm::{load_problems, CylinderModel};
/// let problems = load_problems("scenes/assets/mbm/panda_mbm.json.gz".as_ref(), CylinderModel::Vamp)?;
/// let report = run_mbm(&problems, &MbmBenchConfig::default(), |_, _| {})?;
/// println!("{} / {} solved", report.summary.solved, report.summary.problems);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn run_mbm(
    problems: &[MbmInstance],
    config: &MbmBenchConfig,
    mut progress: impl FnMut(usize, usize),
) -> Result<MbmReport, MbmBenchError> {
    let valid: Vec<&MbmInstance> = problems.iter().filter(|p| p.valid).collect();
    if valid.is_empty() {
        return Err(MbmBenchError::Empty);
    }
    // Each repeat is a whole pass over the problems, so that a slow spell of the
    // machine spreads over many problems' medians instead of all of one problem's runs.
    let repeats = config.repeats.max(1);
    let mut runs: Vec<Vec<MbmProblemResult>> = vec![Vec::with_capacity(repeats); valid.len()];
    run_one(valid[0], config, u64::MAX)?; // Warm caches and, for OMPL, the imports.
    for pass in 0..repeats {
        for (k, p) in valid.iter().enumerate() {
            runs[k].push(run_one(p, config, k as u64)?);
            progress(pass * valid.len() + k + 1, repeats * valid.len());
        }
    }
    let results: Vec<MbmProblemResult> = runs.into_iter().map(median_run).collect();
    let solved: Vec<&MbmProblemResult> = results.iter().filter(|r| r.solved).collect();
    let times =
        |f: fn(&MbmProblemResult) -> f64| -> Vec<f64> { solved.iter().map(|r| f(r)).collect() };
    let summary = MbmSummary {
        problems: results.len(),
        solved: solved.len(),
        plan_us: TimeStats::of(&times(|r| r.plan_us)),
        solve_us: TimeStats::of(&times(|r| r.solve_us)),
        setup_us: TimeStats::of(&times(|r| r.setup_us)),
        simplify_us: TimeStats::of(&times(|r| r.simplify_us)),
        total_us: TimeStats::of(&times(|r| r.plan_us + r.simplify_us)),
        mean_raw_length: times(|r| r.raw_length).iter().sum::<f64>() / solved.len().max(1) as f64,
        mean_length: times(|r| r.length).iter().sum::<f64>() / solved.len().max(1) as f64,
    };
    let mut by_scenario: std::collections::BTreeMap<String, (usize, Vec<f64>)> = Default::default();
    for r in &results {
        let entry = by_scenario.entry(r.scenario.clone()).or_default();
        entry.0 += 1;
        if r.solved {
            entry.1.push(r.plan_us);
        }
    }
    let scenarios = by_scenario
        .into_iter()
        .map(|(name, (problems, times))| {
            let summary = ScenarioSummary {
                problems,
                solved: times.len(),
                plan_us: TimeStats::of(&times),
            };
            (name, summary)
        })
        .collect();
    Ok(MbmReport {
        planner: config.plan.planner.name().to_string(),
        config: config.clone(),
        problems: results,
        summary,
        scenarios,
    })
}

/// The first run with each time replaced by its median over `runs` (same seed, same
/// path).
fn median_run(runs: Vec<MbmProblemResult>) -> MbmProblemResult {
    let med = |f: fn(&MbmProblemResult) -> f64| {
        TimeStats::of(&runs.iter().map(f).collect::<Vec<_>>()).median
    };
    let (plan_us, solve_us, simplify_us, setup_us) = (
        med(|r| r.plan_us),
        med(|r| r.solve_us),
        med(|r| r.simplify_us),
        med(|r| r.setup_us),
    );
    let mut first = runs.into_iter().next().expect("at least one run");
    first.plan_us = plan_us;
    first.solve_us = solve_us;
    first.simplify_us = simplify_us;
    first.setup_us = setup_us;
    first
}

/// Plans problem `p` with seed `config.seed + k`.
fn run_one(
    p: &MbmInstance,
    config: &MbmBenchConfig,
    k: u64,
) -> Result<MbmProblemResult, MbmBenchError> {
    let out = plan_arm(
        p.scene.checker(),
        &p.start,
        &p.goal,
        &config.plan,
        config.seed.wrapping_add(k),
    )
    .map_err(|source| MbmBenchError::Problem {
        scenario: p.scenario.clone(),
        index: p.index,
        source,
    })?;
    let (path, error) = match out.path {
        Ok(path) => (Some(path), None),
        Err(e) => (None, Some(e.to_string())),
    };
    Ok(MbmProblemResult {
        scenario: p.scenario.clone(),
        index: p.index,
        solved: path.is_some(),
        plan_us: out.plan_us,
        solve_us: out.solve_us,
        simplify_us: out.simplify_us,
        setup_us: out.setup_us,
        raw_length: out.raw_length,
        length: path.as_ref().map_or(0.0, |p| p.length()),
        callbacks: out.callbacks,
        error,
        path: path.map(|p| p.states).unwrap_or_default(),
    })
}

/// VAMP's own RRTConnect times for the same problems (`rrtc_us` of
/// `panda_mbm_vamp_truth.json.gz`, measured on this machine kind), and ours against them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VampComparison {
    /// Problems in both the report and the truth file.
    pub problems: usize,
    pub vamp_solved: usize,
    pub vamp_plan_us: TimeStats,
    /// Our median plan time / VAMP's median on the same problems.
    pub plan_median_ratio: f64,
    /// Our median plan + simplification time / VAMP's median plan time.
    pub total_median_ratio: f64,
    /// The same per MotionBenchMaker scenario, by name: an overall median can hide one
    /// scenario far slower than VAMP.
    #[serde(default)]
    pub scenarios: std::collections::BTreeMap<String, ScenarioComparison>,
}

/// One scenario's plan times, ours and VAMP's, on the problems both have.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioComparison {
    pub problems: usize,
    /// Our plan times (µs).
    pub plan_us: TimeStats,
    /// VAMP's recorded plan times (µs).
    pub vamp_plan_us: TimeStats,
    /// Our median / VAMP's median.
    pub plan_median_ratio: f64,
}

#[derive(Deserialize)]
struct TruthFile {
    problems: std::collections::BTreeMap<String, Vec<TruthProblem>>,
}

#[derive(Deserialize)]
struct TruthProblem {
    index: usize,
    rrtc_us: f64,
    solved: bool,
}

/// Compares `report` with VAMP's times in the truth file `text` (read from `path`).
pub fn compare_with_vamp(
    report: &MbmReport,
    text: &str,
    path: &std::path::Path,
) -> Result<VampComparison, String> {
    let truth: TruthFile = serde_json::from_str(text)
        .map_err(|e| format!("{}: not a VAMP truth file: {e}", path.display()))?;
    let mut vamp = Vec::new();
    let mut vamp_solved = 0;
    // Per scenario: (ours, VAMP's) plan times.
    let mut by_scenario: std::collections::BTreeMap<String, (Vec<f64>, Vec<f64>)> =
        Default::default();
    for r in &report.problems {
        if let Some(t) = truth
            .problems
            .get(&r.scenario)
            .and_then(|v| v.iter().find(|t| t.index == r.index))
        {
            vamp.push(t.rrtc_us);
            vamp_solved += usize::from(t.solved);
            let entry = by_scenario.entry(r.scenario.clone()).or_default();
            entry.0.push(r.plan_us);
            entry.1.push(t.rrtc_us);
        }
    }
    let scenarios = by_scenario
        .into_iter()
        .map(|(name, (ours, theirs))| {
            let (plan_us, vamp_plan_us) = (TimeStats::of(&ours), TimeStats::of(&theirs));
            let c = ScenarioComparison {
                problems: ours.len(),
                plan_us,
                vamp_plan_us,
                plan_median_ratio: plan_us.median / vamp_plan_us.median,
            };
            (name, c)
        })
        .collect();
    if vamp.is_empty() {
        return Err(format!(
            "{}: none of the report's problems has a VAMP time",
            path.display()
        ));
    }
    let vamp_plan_us = TimeStats::of(&vamp);
    Ok(VampComparison {
        problems: vamp.len(),
        vamp_solved,
        vamp_plan_us,
        plan_median_ratio: report.summary.plan_us.median / vamp_plan_us.median,
        total_median_ratio: report.summary.total_us.median / vamp_plan_us.median,
        scenarios,
    })
}
