//! One arm query planned end to end: a classical planner (native or OMPL RRTConnect)
//! over [`ArmValidity`], optional simplification, each stage timed. Shared by
//! `ambient plan-classical` and the MotionBenchMaker benchmark.

#[cfg(feature = "python")]
use std::sync::Arc;
use std::time::Instant;

use ambient_scenes::arm::ArmChecker;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::arm_validity::{ArmValidity, ArmValidityError, ARM_MOTION_SPACING};
#[cfg(feature = "python")]
use crate::bridge::ompl::{MotionCheck, OmplConfig, OmplPlanner, OmplPlannerKind};
use crate::problem::{Path, PlanError, Termination};
use crate::rrt_connect::{RrtConnect, RrtConnectConfig};
use crate::shortcut::{simplify, SimplifyConfig};
use crate::space_information::SpaceInformation;

/// Default minimum clearance (m) of certified motions: 0.1 mm, so that a walk past an
/// obstacle at a hair's distance takes at most `2V / 1e-4` steps (about 30,000 for a
/// 1 rad sweep of the whole arm) before it is called a collision.
pub const CERTIFY_CLEARANCE: f64 = 1e-4;

/// Re-plans (each at a quarter of the spacing, from a fresh seed) before a path that
/// fails certification is reported as [`PlanError::Uncertified`].
pub const CERTIFY_REPLANS: u64 = 3;

/// Default iteration cap of the native arm planner ([`ArmPlanConfig::max_iterations`]),
/// chosen from `ambient bench arm-iterations` over D_q's first 10,000 searches
/// (docs/BENCHMARKS.md, "The arm planner's iteration cap"). Their iterations are heavy
/// tailed (median 245, 99th percentile 3·10⁵, largest 1.3·10⁸): a search whose trees
/// are trapped skips nearly every sample at 0.06–0.14 µs each. This cap gives up on 9
/// of those 10,000 (VAMP's 10⁵ would give up on 153), and ends a hopeless search after
/// 0.6–1.4 s here, inside the 10 s clock on a machine about 7× slower.
pub const ARM_MAX_ITERATIONS: usize = 10_000_000;

/// Which RRTConnect plans.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArmPlannerKind {
    /// [`RrtConnect`] with [`RrtConnectConfig::arm`] over [`ArmValidity`].
    NativeRrtConnect,
    /// OMPL's `RRTConnect` through the embedded interpreter, its state and motion
    /// checks calling [`ArmValidity`] (the paper's D_q planner).
    OmplRrtConnect,
}

impl ArmPlannerKind {
    pub fn name(self) -> &'static str {
        match self {
            Self::NativeRrtConnect => "native-rrt-connect",
            Self::OmplRrtConnect => "ompl-rrt-connect",
        }
    }

    /// The kind named `s` (as [`ArmPlannerKind::name`] writes it).
    pub fn parse(s: &str) -> Option<Self> {
        [Self::NativeRrtConnect, Self::OmplRrtConnect]
            .into_iter()
            .find(|k| k.name() == s)
    }
}

/// How one arm query is planned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmPlanConfig {
    pub planner: ArmPlannerKind,
    /// Native planner settings; OMPL takes only `range` from them.
    pub rrt_connect: RrtConnectConfig,
    /// Simplify the solved path, timed separately; `None` returns the raw path.
    pub simplify: Option<SimplifyConfig>,
    /// Motion-check spacing (rad).
    pub spacing: f64,
    /// Iteration cap of the native planner (samples drawn): a search that has not
    /// connected by then fails. It is what ends a hopeless search, at the same point on
    /// every machine, so that a dataset's failed attempts (and so its plans) do not depend
    /// on the machine's speed; [`ARM_MAX_ITERATIONS`] says how it was chosen. Runtime of
    /// a failing search grows linearly with it. OMPL's planner has only the clock.
    pub max_iterations: usize,
    /// Wall-clock limit of the planner (s): a safety net behind `max_iterations`, which
    /// binds first at the defaults (a search that ends here is not reproducible).
    pub time_limit_s: f64,
    /// Certify every motion of the returned path continuously
    /// ([`ArmChecker::certify_segment`] with this minimum clearance, m) rather than only
    /// at the spacing's configurations, which can step over a graze. A path that fails
    /// is planned again at a quarter of the spacing (up to [`CERTIFY_REPLANS`] times;
    /// its simplified form kept when it certifies, else the raw path), then reported as
    /// [`PlanError::Uncertified`]. `None` (the default, VAMP's behaviour)
    /// skips it: certification costs milliseconds per path against tens of
    /// microseconds for planning (docs/BENCHMARKS.md). The re-plans certify inside the
    /// motion validator (`certify_motions`), so none offers a rejected motion again.
    pub certify_clearance: Option<f64>,
    /// Certify every motion the planner and the simplifier accept, inside the motion
    /// validator ([`ArmValidity::certifying`], at this minimum clearance, m): the path
    /// is certified as it is built. Slower per accepted motion than `certify_clearance`
    /// on the finished path, but a graze the discrete check passes is refused where it
    /// is proposed. `None` (the default): discrete checks only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certify_motions: Option<f64>,
}

impl Default for ArmPlanConfig {
    /// Native RRTConnect with VAMP's settings, 1/32 rad motion checks, no
    /// simplification, [`ARM_MAX_ITERATIONS`] iterations, 10 s.
    fn default() -> Self {
        Self {
            planner: ArmPlannerKind::NativeRrtConnect,
            rrt_connect: RrtConnectConfig::arm(),
            simplify: None,
            spacing: ARM_MOTION_SPACING,
            max_iterations: ARM_MAX_ITERATIONS,
            time_limit_s: 10.0,
            certify_clearance: None,
            certify_motions: None,
        }
    }
}

/// A planned (or failed) query with its timings.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmPlanOutcome {
    /// The path (simplified when asked), or the planner's error.
    pub path: Result<Path<7>, PlanError>,
    /// Joint-space length of the raw planner path (rad); 0 when unsolved.
    pub raw_length: f64,
    /// Checker (and for OMPL, Python problem) set-up (µs).
    pub setup_us: f64,
    /// Planning time (µs): the native `solve`, or the whole OMPL call from Rust
    /// (reseed, planner construction, solve, path read-back).
    pub plan_us: f64,
    /// OMPL's own `solve()` time (µs); equal to `plan_us` for the native planner.
    pub solve_us: f64,
    /// Simplification time (µs); 0 without.
    pub simplify_us: f64,
    /// Certification time (µs); 0 without. A re-plan's planning and simplification
    /// are added to `plan_us` and `simplify_us`.
    pub certify_us: f64,
    /// Whether the first path failed certification and was planned again.
    pub replanned: bool,
    /// Calls from OMPL into Rust's checks (0 for the native planner).
    pub callbacks: u64,
    /// Iterations of the native planner's search (summed over re-plans); `None` for
    /// OMPL, which does not report them.
    pub iterations: Option<usize>,
}

/// Why a query could not be attempted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArmPlanError {
    #[error(transparent)]
    Validity(#[from] ArmValidityError),
    #[error("{what} has {len} joint values; the arm planners plan for 7")]
    Length { what: &'static str, len: usize },
    #[error("OMPL: {0}")]
    Ompl(String),
    #[error("certify_clearance = {0} m: must be a positive finite distance")]
    CertifyClearance(f64),
}

fn array7(v: &[f64], what: &'static str) -> Result<[f64; 7], ArmPlanError> {
    v.try_into()
        .map_err(|_| ArmPlanError::Length { what, len: v.len() })
}

/// Plans `start → goal` (rad) among `checker`'s obstacles with seed `seed`. An invalid
/// start or goal is an `Err` inside the outcome's `path`, like any planner failure.
///
/// ```
/// use ambient_planners::arm_plan::{plan_arm, ArmPlanConfig};
/// use ambient_scenes::arm::{ArmScene, PANDA_HOME};
/// let scene = ArmScene::default_shelf();
/// let mut goal = PANDA_HOME;
/// goal[0] -= 0.4;
/// let out = plan_arm(scene.checker(), &PANDA_HOME, &goal, &ArmPlanConfig::default(), 7)?;
/// assert_eq!(out.path.unwrap().states.last(), Some(&goal));
/// # Ok::<(), ambient_planners::arm_plan::ArmPlanError>(())
/// ```
pub fn plan_arm(
    checker: &ArmChecker,
    start: &[f64],
    goal: &[f64],
    config: &ArmPlanConfig,
    seed: u64,
) -> Result<ArmPlanOutcome, ArmPlanError> {
    let (start, goal) = (array7(start, "start")?, array7(goal, "goal")?);
    for c in [config.certify_clearance, config.certify_motions]
        .into_iter()
        .flatten()
    {
        if !(c.is_finite() && c > 0.0) {
            return Err(ArmPlanError::CertifyClearance(c));
        }
    }
    let t_setup = Instant::now();
    let arm = validity(checker, config.spacing, config.certify_motions)?;
    let si = SpaceInformation::new(arm.space::<7>()?, &arm, &arm);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut callbacks = 0;
    let mut iterations = None;
    let (planned, setup_us, plan_us, solve_us) = match config.planner {
        ArmPlannerKind::NativeRrtConnect => {
            let setup_us = micros(t_setup);
            let termination = Termination {
                max_iterations: config.max_iterations,
                time_limit_s: config.time_limit_s,
            };
            let t = Instant::now();
            let r = RrtConnect::new(config.rrt_connect).search(
                &si,
                start,
                goal,
                &termination,
                &mut rng,
            );
            let us = micros(t);
            iterations = Some(r.iterations);
            (r.path, setup_us, us, us)
        }
        ArmPlannerKind::OmplRrtConnect => {
            let (planned, setup_us, plan_us, solve_us, checks) =
                solve_ompl(&arm, config, &start, &goal, seed, t_setup)?;
            callbacks = checks;
            (planned, setup_us, plan_us, solve_us)
        }
    };
    let raw_length = planned.as_ref().map_or(0.0, Path::length);
    let (path, simplify_us) = match (planned, &config.simplify) {
        (Ok(path), Some(cfg)) => {
            let t = Instant::now();
            let (short, _) = simplify(&si, &path, cfg, &mut rng);
            (Ok(short), micros(t))
        }
        (planned, _) => (planned, 0.0),
    };
    let mut outcome = ArmPlanOutcome {
        path,
        raw_length,
        setup_us,
        plan_us,
        solve_us,
        simplify_us,
        certify_us: 0.0,
        replanned: false,
        callbacks,
        iterations,
    };
    if let (Some(clearance), Ok(path)) = (config.certify_clearance, &outcome.path) {
        let t = Instant::now();
        let first = certify_path(checker, path, clearance);
        outcome.certify_us = micros(t);
        if let Err(e) = first {
            outcome.path = Err(e);
            outcome.replanned = true;
            // Plan again checking motions four times finer and certifying each inside
            // the motion validator, from fresh seeds: a motion that grazes between the
            // checks (a direct first try, say) is refused where it is proposed rather
            // than returned again. Keep the simplified path when it certifies (it is
            // built from certified motions too), else the raw one.
            let finer = ArmPlanConfig {
                spacing: config.spacing / 4.0,
                certify_clearance: None,
                certify_motions: Some(clearance),
                simplify: None,
                ..config.clone()
            };
            let arm_finer = validity(checker, finer.spacing, finer.certify_motions)?;
            let si_finer = SpaceInformation::new(arm_finer.space::<7>()?, &arm_finer, &arm_finer);
            for attempt in 1..=CERTIFY_REPLANS {
                let again = plan_arm(checker, &start, &goal, &finer, seed.wrapping_add(attempt))?;
                outcome.plan_us += again.plan_us;
                outcome.solve_us += again.solve_us;
                outcome.callbacks += again.callbacks;
                outcome.iterations = outcome.iterations.zip(again.iterations).map(|(a, b)| a + b);
                let Ok(raw) = again.path else { continue };
                outcome.raw_length = again.raw_length;
                let mut candidates = Vec::with_capacity(2);
                if let Some(cfg) = &config.simplify {
                    let t = Instant::now();
                    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(attempt));
                    candidates.push(simplify(&si_finer, &raw, cfg, &mut rng).0);
                    outcome.simplify_us += micros(t);
                }
                candidates.push(raw);
                let t = Instant::now();
                for path in candidates {
                    match certify_path(checker, &path, clearance) {
                        Ok(()) => {
                            outcome.path = Ok(path);
                            break;
                        }
                        Err(e) => outcome.path = Err(e),
                    }
                }
                outcome.certify_us += micros(t);
                if outcome.path.is_ok() {
                    break;
                }
            }
        }
    }
    Ok(outcome)
}

/// The validity checker and motion validator at `spacing`, certifying every motion at
/// `certify` m of clearance when given.
fn validity(
    checker: &ArmChecker,
    spacing: f64,
    certify: Option<f64>,
) -> Result<ArmValidity, ArmPlanError> {
    let arm = ArmValidity::new(checker, spacing)?;
    Ok(match certify {
        Some(c) => arm.certifying(checker, c),
        None => arm,
    })
}

/// Certifies every motion of `path` ([`ArmChecker::certify_segment`]).
fn certify_path(checker: &ArmChecker, path: &Path<7>, clearance: f64) -> Result<(), PlanError> {
    for (segment, w) in path.states.windows(2).enumerate() {
        checker
            .certify_segment(&w[0], &w[1], clearance)
            .map_err(|t| PlanError::Uncertified {
                segment,
                t,
                min_clearance: clearance,
            })?;
    }
    Ok(())
}

/// OMPL's RRTConnect over the arm's joint limits, its state and motion checks calling
/// `arm` (one Python crossing per check). Needs the `python` feature.
#[cfg(feature = "python")]
pub fn ompl_planner(
    arm: &ArmValidity,
    config: &ArmPlanConfig,
) -> Result<OmplPlanner, ArmPlanError> {
    let space = arm.space::<7>()?;
    let (a1, a2) = (Arc::new(arm.clone()), Arc::new(arm.clone()));
    let cfg = OmplConfig {
        planner: OmplPlannerKind::RrtConnect,
        range: config.rrt_connect.range,
        goal_bias: 0.0,
        motion_check: MotionCheck::Exact,
        resolution: config.spacing,
        time_limit_s: config.time_limit_s,
    };
    OmplPlanner::new(
        &space.lower,
        &space.upper,
        Arc::new(move |q: &[f64]| a1.is_valid_slice(q)),
        Some(Arc::new(move |a: &[f64], b: &[f64]| {
            a2.check_motion_slice(a, b)
        })),
        &cfg,
    )
    .map_err(|e| ArmPlanError::Ompl(e.to_string()))
}

/// What [`plan_arm`] reports for one OMPL solve: the path (start first) or why not, the
/// setup, planning and in-OMPL solve times (µs), and the checks OMPL called.
type OmplRun = (Result<Path<7>, PlanError>, f64, f64, f64, u64);

/// Plans `start → goal` with [`ompl_planner`], timed as [`plan_arm`] reports it.
#[cfg(feature = "python")]
fn solve_ompl(
    arm: &ArmValidity,
    config: &ArmPlanConfig,
    start: &[f64; 7],
    goal: &[f64; 7],
    seed: u64,
    t_setup: Instant,
) -> Result<OmplRun, ArmPlanError> {
    let ompl = ompl_planner(arm, config)?;
    let setup_us = micros(t_setup);
    let t = Instant::now();
    // OMPL reads seed 0 as "random"; OmplPlanner::solve maps it to 1.
    let r = ompl.solve(start, goal, seed as u32);
    let us = micros(t);
    Ok(match r {
        Ok(sol) => {
            let states = sol
                .path
                .iter()
                .map(|q| array7(q, "OMPL path state"))
                .collect::<Result<Vec<_>, _>>()?;
            (
                Ok(Path { states }),
                setup_us,
                us,
                sol.solve_time_s * 1e6,
                sol.checks,
            )
        }
        Err(e) => (Err(e), setup_us, us, us, 0),
    })
}

/// Without the `python` feature there is no OMPL to call: a named error, not a panic.
#[cfg(not(feature = "python"))]
fn solve_ompl(
    _arm: &ArmValidity,
    _config: &ArmPlanConfig,
    _start: &[f64; 7],
    _goal: &[f64; 7],
    _seed: u64,
    _t_setup: Instant,
) -> Result<OmplRun, ArmPlanError> {
    Err(ArmPlanError::Ompl(
        "planner `ompl-rrt-connect` needs ambient-planners built with its `python` feature".into(),
    ))
}

fn micros(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e6
}

/// A planned arm query on disk (`ambient plan-classical --out`; docs/FORMATS.md): the
/// geometric path and the plan timed at the robot's velocity limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmPlanFile {
    /// `"ambient-plan/arm"`.
    pub format: String,
    pub version: u32,
    pub scene: ambient_scenes::arm::files::SceneRef,
    pub planner: String,
    pub config: ArmPlanConfig,
    pub seed: u64,
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    /// Geometric path vertices (rad), start and goal exactly (simplified when asked).
    pub path: Vec<[f64; 7]>,
    /// Raw planner and final path lengths (rad).
    pub raw_length: f64,
    pub length: f64,
    pub plan_us: f64,
    pub simplify_us: f64,
    /// Per-joint velocity limits the plan is timed at (rad/s, from the URDF).
    pub velocity_limits: Vec<f64>,
    /// The plan: waypoint times (s) and waypoints `[H][7]` (rad), linear between.
    pub times: Vec<f64>,
    pub waypoints: Vec<Vec<f64>>,
}

impl ArmPlanFile {
    pub const FORMAT: &'static str = "ambient-plan/arm";
    pub const VERSION: u32 = 1;

    /// Bundles a solved query: `path` is timed segment by segment at `velocity_limits`
    /// ([`crate::time_param::time_parameterize`]) and, when `horizon` is given,
    /// resampled to that many waypoints equally spaced in time.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        scene: &ambient_scenes::arm::ArmScene,
        config: &ArmPlanConfig,
        seed: u64,
        outcome: &ArmPlanOutcome,
        path: &Path<7>,
        horizon: Option<usize>,
    ) -> Self {
        let v: Vec<f64> = scene.robot().velocity_limits().to_vec();
        let v7: [f64; 7] = std::array::from_fn(|i| v.get(i).copied().unwrap_or(1.0));
        let mut plan = crate::time_param::time_parameterize(&path.states, &v7);
        if let Some(h) = horizon {
            plan = plan.resample_uniform(h);
        }
        Self {
            format: Self::FORMAT.into(),
            version: Self::VERSION,
            scene: ambient_scenes::arm::files::SceneRef {
                name: scene.name().into(),
                hash: scene.content_hash().into(),
            },
            planner: config.planner.name().into(),
            config: config.clone(),
            seed,
            start: path.states[0].to_vec(),
            goal: path.states[path.states.len() - 1].to_vec(),
            path: path.states.clone(),
            raw_length: outcome.raw_length,
            length: path.length(),
            plan_us: outcome.plan_us,
            simplify_us: outcome.simplify_us,
            velocity_limits: v,
            times: plan.times().to_vec(),
            waypoints: (0..plan.len()).map(|k| plan.waypoint(k).to_vec()).collect(),
        }
    }
}
