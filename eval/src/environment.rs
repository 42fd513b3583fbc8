//! What an experiment needs to know about a scene, behind one small trait: the maze
//! and the arm differ only in what [`Environment`] supplies — dof, the held-out query
//! sampler, the plan checker (maximum penetration along a plan and the endpoint errors)
//! with its default tolerances, and the plot of a few plans.
//!
//! ```
//! use ambient_eval::environment::{Environment, MazeEnvironment};
//! let env = MazeEnvironment::new(ambient_scenes::Maze::default_maze());
//! let queries = env.held_out_queries(3, 7).unwrap();
//! assert_eq!((env.dof(), queries.len()), (2, 3));
//! // A plan that jumps straight from start to goal: its ends are on the query (to f32
//! // rounding); whether it succeeds depends on the walls in between.
//! let q = &queries[0];
//! let plan: Vec<f32> = q.start.iter().chain(&q.goal).map(|&v| v as f32).collect();
//! let check = env.check_plan(&plan, q, &env.default_criteria());
//! assert!(check.start_error < 1e-6 && check.goal_error < 1e-6);
//! assert_eq!(check.success, check.colliding_checks == 0);
//! ```

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

use ambient_datasets::plot::{plot_joint_curves, plot_panels, JointCurve, Panel, PanelPlan};
use ambient_datasets::{DatasetError, DatasetScene};
use ambient_scenes::arm::queries::{sample_query, ArmQueryConfig};
use ambient_scenes::arm::{ArmScene, BatchChecker};
use ambient_scenes::QueryError;
use ambient_scenes::{Maze, QuerySampler, SamplerConfig};

use crate::best_of_n::CheckBound;
use crate::success::{
    bound_arm_plan, bound_arm_plan_batched, check_arm_plan, check_maze_plan, PlanCheck,
    SuccessCriteria, ARM_BOUND_SEGMENT_SAMPLES,
};

/// One query: start and goal configurations (the plan's units: m or rad).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvQuery {
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
}

/// The held-out query sampler's parameters, as an evaluation records them (the maze's
/// serialise exactly as before the arm existed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum QuerySampling {
    Maze(SamplerConfig),
    Arm(ArmQueryConfig),
}

/// A plan to draw, with its query and whether it succeeded.
#[derive(Debug, Clone, Copy)]
pub struct ShownPlan<'a> {
    /// Row-major `[L, dof]` positions.
    pub plan: &'a [f32],
    /// Seconds between positions (`None`: a full plan at normalised duration 1 s).
    pub dt: Option<f64>,
    pub query: &'a EnvQuery,
    pub success: bool,
}

/// Why queries could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error("{found} of {wanted} held-out queries found in {tried} attempts (seed {seed}): the scene leaves too few valid query ends")]
    TooFewQueries {
        wanted: usize,
        found: usize,
        tried: u64,
        seed: u64,
    },
}

/// An environment of the benchmark: everything the harness needs that differs between
/// the maze and the arm.
pub trait Environment: Send + Sync {
    /// `maze` or `arm`.
    fn kind(&self) -> &'static str;
    /// The scene's name, as its file records it.
    fn name(&self) -> &str;
    /// `sha256:<hex>` of the scene, as datasets and checkpoints record it.
    fn content_hash(&self) -> &str;
    /// Configuration-space dimension.
    fn dof(&self) -> usize;
    /// Unit of positions and endpoint tolerances (`m` or `rad`).
    fn unit(&self) -> &'static str;
    /// The paper's success criteria for this environment.
    fn default_criteria(&self) -> SuccessCriteria;
    /// The success rule in words, for reports.
    fn success_rule(&self, criteria: &SuccessCriteria) -> String;
    /// The held-out sampler's parameters (recorded in every evaluation).
    fn query_sampling(&self) -> QuerySampling;
    /// Held-out queries `0..n` of the stream `seed` (deterministic, in order).
    fn held_out_queries(&self, n: usize, seed: u64) -> Result<Vec<EnvQuery>, EnvError>;
    /// Checks a user-given start or goal `q`, named `argument` in the error: the one
    /// validation path of `ambient_scenes::query_check` (finite, the dof, in bounds or
    /// joint limits, not in collision).
    fn check_query(&self, q: &[f64], argument: &str) -> Result<(), QueryError>;
    /// Checks a row-major `[L, dof]` plan against `query`.
    fn check_plan(&self, plan: &[f32], query: &EnvQuery, criteria: &SuccessCriteria) -> PlanCheck;
    /// A lower bound of [`Environment::check_plan`]'s figures that costs much less, for
    /// best-of-N planning ([`crate::best_of_n::pick_best`]). The default knows nothing
    /// ([`CheckBound::NONE`]), which is right where the full check is already cheap.
    fn check_bound(
        &self,
        plan: &[f32],
        query: &EnvQuery,
        criteria: &SuccessCriteria,
    ) -> CheckBound {
        let _ = (plan, query, criteria);
        CheckBound::NONE
    }
    /// The same bound by its reference computation (the arm's f64 signed distances, one
    /// configuration at a time, where [`Environment::check_bound`] uses the batched f32
    /// kernel), for benchmarks that time the two on the same plans. The default is
    /// [`Environment::check_bound`] itself.
    fn check_bound_reference(
        &self,
        plan: &[f32],
        query: &EnvQuery,
        criteria: &SuccessCriteria,
    ) -> CheckBound {
        self.check_bound(plan, query, criteria)
    }
    /// Draws `plans` into an SVG at `out`, titled `title`.
    fn plot_plans(&self, plans: &[ShownPlan], title: &str, out: &Path) -> Result<(), DatasetError>;
}

/// The environment of a dataset's scene.
pub fn environment_of(scene: &DatasetScene) -> Box<dyn Environment> {
    environment_from(scene.clone())
}

/// The environment of `scene`: the one place a loaded scene picks its environment.
pub fn environment_from(scene: DatasetScene) -> Box<dyn Environment> {
    match scene {
        DatasetScene::Maze(m) => Box::new(MazeEnvironment::new(*m)),
        DatasetScene::Arm(a) => Box::new(ArmEnvironment::new(*a)),
    }
}

/// The environment of the scene file at `path`: an arm scene when its `format` is
/// `ambient-scene/arm`, else a maze (whose reader names any problem).
pub fn load_environment(path: &Path) -> Result<Box<dyn Environment>, ambient_scenes::SceneError> {
    Ok(environment_from(DatasetScene::load_file(path)?))
}

/// The 2-D maze: exact segment checks against the unpadded walls, uniform queries.
#[derive(Debug, Clone)]
pub struct MazeEnvironment {
    pub maze: Maze,
    pub sampler: SamplerConfig,
}

impl MazeEnvironment {
    /// `maze` with the default query sampler.
    pub fn new(maze: Maze) -> Self {
        Self {
            maze,
            sampler: SamplerConfig::default(),
        }
    }
}

impl Environment for MazeEnvironment {
    fn kind(&self) -> &'static str {
        "maze"
    }
    fn name(&self) -> &str {
        self.maze.name()
    }
    fn content_hash(&self) -> &str {
        self.maze.content_hash()
    }
    fn dof(&self) -> usize {
        2
    }
    fn unit(&self) -> &'static str {
        "m"
    }
    fn default_criteria(&self) -> SuccessCriteria {
        SuccessCriteria::default()
    }
    fn success_rule(&self, criteria: &SuccessCriteria) -> String {
        format!(
            "collision-free against the unpadded walls (exact segment checks) with both ends within {} m",
            criteria.goal_tolerance
        )
    }
    fn query_sampling(&self) -> QuerySampling {
        QuerySampling::Maze(self.sampler.clone())
    }
    fn held_out_queries(&self, n: usize, seed: u64) -> Result<Vec<EnvQuery>, EnvError> {
        let sampler = QuerySampler::new(&self.maze, self.sampler.clone());
        Ok((0..n as u64)
            .map(|i| {
                let q = sampler.query(seed, i);
                EnvQuery {
                    start: q.start.to_vec(),
                    goal: q.goal.to_vec(),
                }
            })
            .collect())
    }
    fn check_query(&self, q: &[f64], argument: &str) -> Result<(), QueryError> {
        self.maze.check_query(q, argument)
    }

    fn check_plan(&self, plan: &[f32], query: &EnvQuery, criteria: &SuccessCriteria) -> PlanCheck {
        let p = |v: &[f64]| [v[0], v[1]];
        check_maze_plan(&self.maze, plan, p(&query.start), p(&query.goal), criteria)
    }
    fn plot_plans(&self, plans: &[ShownPlan], title: &str, out: &Path) -> Result<(), DatasetError> {
        let shown = plans
            .iter()
            .map(|s| PanelPlan {
                points: s
                    .plan
                    .chunks_exact(2)
                    .map(|w| (w[0] as f64, w[1] as f64))
                    .collect(),
                start: (s.query.start[0], s.query.start[1]),
                goal: (s.query.goal[0], s.query.goal[1]),
                success: Some(s.success),
            })
            .collect();
        plot_panels(
            &self.maze,
            &[Panel {
                title: title.to_string(),
                plans: shown,
            }],
            out,
        )
    }
}

/// The 7-DoF arm in an arm scene: 2 cm certified penetration, 0.2 rad ends, queries by
/// IK on targets of the four classes.
#[derive(Debug, Clone)]
pub struct ArmEnvironment {
    /// Private so that `batch` always describes it.
    scene: ArmScene,
    /// The scene's batched checker, for the best-of-N bound ([`bound_arm_plan_batched`]).
    batch: BatchChecker,
    pub sampler: ArmQueryConfig,
}

/// Query indices tried per parallel block while collecting held-out arm queries (a
/// block is the unit of parallel work; the result does not depend on it).
const ARM_QUERY_BLOCK: u64 = 32;

/// Held-out arm queries give up after this many attempts per wanted query.
const ARM_QUERY_ATTEMPTS_PER_QUERY: u64 = 20;

impl ArmEnvironment {
    /// `scene` with the default query sampler.
    pub fn new(scene: ArmScene) -> Self {
        Self {
            batch: BatchChecker::new(scene.checker()),
            scene,
            sampler: ArmQueryConfig::default(),
        }
    }

    /// The scene plans are checked in.
    pub fn scene(&self) -> &ArmScene {
        &self.scene
    }
}

impl Environment for ArmEnvironment {
    fn kind(&self) -> &'static str {
        "arm"
    }
    fn name(&self) -> &str {
        self.scene.name()
    }
    fn content_hash(&self) -> &str {
        self.scene.content_hash()
    }
    fn dof(&self) -> usize {
        self.scene.robot().dof()
    }
    fn unit(&self) -> &'static str {
        "rad"
    }
    fn default_criteria(&self) -> SuccessCriteria {
        SuccessCriteria::arm()
    }
    fn success_rule(&self, criteria: &SuccessCriteria) -> String {
        format!(
            "no obstacle or enabled self-collision pair penetrated by more than {} cm anywhere \
             along the plan (piecewise linear in joint space, certified by conservative \
             advancement) and both ends within {} rad (joint space) of the query",
            100.0 * criteria.penetration_threshold,
            criteria.goal_tolerance
        )
    }
    fn query_sampling(&self) -> QuerySampling {
        QuerySampling::Arm(self.sampler.clone())
    }
    /// Query `i` of the stream is the `i`-th index whose IK succeeds at both ends (an
    /// index whose ends cannot be solved is skipped), so the list is deterministic.
    fn held_out_queries(&self, n: usize, seed: u64) -> Result<Vec<EnvQuery>, EnvError> {
        let limit = (n as u64).max(1) * ARM_QUERY_ATTEMPTS_PER_QUERY;
        let mut found = Vec::with_capacity(n);
        let mut next = 0u64;
        while found.len() < n && next < limit {
            let block: Vec<Option<EnvQuery>> = (next..(next + ARM_QUERY_BLOCK).min(limit))
                .into_par_iter()
                .map(|i| {
                    sample_query(&self.scene, seed, i, &self.sampler).map(|q| EnvQuery {
                        start: q.start,
                        goal: q.goal,
                    })
                })
                .collect();
            next = (next + ARM_QUERY_BLOCK).min(limit);
            found.extend(block.into_iter().flatten());
        }
        if found.len() < n {
            return Err(EnvError::TooFewQueries {
                wanted: n,
                found: found.len(),
                tried: next,
                seed,
            });
        }
        found.truncate(n);
        Ok(found)
    }
    fn check_query(&self, q: &[f64], argument: &str) -> Result<(), QueryError> {
        self.scene.check_query(q, argument)
    }

    fn check_plan(&self, plan: &[f32], query: &EnvQuery, criteria: &SuccessCriteria) -> PlanCheck {
        check_arm_plan(
            self.scene.checker(),
            plan,
            &query.start,
            &query.goal,
            criteria,
        )
    }
    /// Penetration depths at the waypoints and [`ARM_BOUND_SEGMENT_SAMPLES`]
    /// configurations inside each segment, eight at a time on the batched kernel
    /// ([`bound_arm_plan_batched`]): a few per segment against the certified check's many.
    fn check_bound(&self, plan: &[f32], _: &EnvQuery, criteria: &SuccessCriteria) -> CheckBound {
        bound_arm_plan_batched(
            self.scene.checker(),
            &self.batch,
            plan,
            self.dof(),
            criteria,
            ARM_BOUND_SEGMENT_SAMPLES,
        )
    }
    /// [`bound_arm_plan`]: the f64 signed distance at each configuration.
    fn check_bound_reference(
        &self,
        plan: &[f32],
        _: &EnvQuery,
        criteria: &SuccessCriteria,
    ) -> CheckBound {
        bound_arm_plan(
            self.scene.checker(),
            plan,
            self.dof(),
            criteria,
            ARM_BOUND_SEGMENT_SAMPLES,
        )
    }
    fn plot_plans(&self, plans: &[ShownPlan], title: &str, out: &Path) -> Result<(), DatasetError> {
        let dof = self.dof();
        let curves: Vec<JointCurve> = plans
            .iter()
            .map(|s| {
                let len = s.plan.len() / dof;
                let dt = s.dt.unwrap_or(1.0 / (len.max(2) - 1) as f64);
                JointCurve {
                    times: (0..len).map(|k| k as f64 * dt).collect(),
                    positions: s.plan.iter().map(|&v| v as f64).collect(),
                    success: Some(s.success),
                }
            })
            .collect();
        let robot = self.scene.robot();
        plot_joint_curves(title, &curves, robot.lower(), robot.upper(), out)
    }
}
