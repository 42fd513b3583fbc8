//! Paired maze dataset generation: D_p from Drake GCS, D_q from raw RRT (OMPL or
//! native), on one scene and one seeded query stream. Sharding, seeding, retries and
//! resumption are [`crate::slots`]'s.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::{Duration, Instant};

use ambient_planners::bridge::gcs::GcsConfig;
use ambient_planners::bridge::ompl::{MotionCheck, OmplConfig, OmplPlannerKind};
use ambient_planners::bridge::pool::{PoolConfig, Solved, WorkerCommand, WorkerPool};
use ambient_planners::bridge::protocol::{WorkerInit, WorkerRequest};
use ambient_planners::plan::Plan;
use ambient_planners::prelude::*;
use ambient_planners::time_param::time_parameterize;
use ambient_scenes::{Maze, Query, QuerySampler, SamplerConfig};

use crate::error::DatasetError;
use crate::manifest::{GeneratorInfo, Manifest, SceneKind};
pub use crate::slots::{
    generate_slots, DatasetJob, QuerySource, SceneEntry, SlotJob, SlotQuery, SlotSolver, SlotSpec,
};

/// Stream tag of the maze's queries (shared by D_p and D_q).
const QUERY_STREAM: u64 = 0x0051_5545_5259;

/// Settings shared by D_p and D_q; defaults are the paper's maze setup.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommonConfig {
    /// Seed of the query stream and of every planner seed.
    pub seed: u64,
    /// Waypoints per plan, equally spaced in time.
    pub horizon: usize,
    /// Per-axis velocity limit of the time parameterisation (m/s).
    pub v_max: [f64; 2],
    /// Query slots per shard; smaller shards resume at finer grain.
    pub shard_size: usize,
    /// Attempts per slot, each with a fresh query, before the slot is left empty.
    pub max_attempts: usize,
    pub sampler: SamplerConfig,
}

impl Default for CommonConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            horizon: 64,
            v_max: [1.0, 1.0],
            shard_size: 500,
            max_attempts: 3,
            sampler: SamplerConfig::default(),
        }
    }
}

/// Which planner produces D_q.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DqPlanner {
    OmplRrt,
    NativeRrt,
    OmplRrtConnect,
    NativeRrtConnect,
}

impl DqPlanner {
    /// Parses `ompl-rrt`, `native-rrt`, `ompl-rrt-connect`, `native-rrt-connect`.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "ompl-rrt" => Self::OmplRrt,
            "native-rrt" => Self::NativeRrt,
            "ompl-rrt-connect" => Self::OmplRrtConnect,
            "native-rrt-connect" => Self::NativeRrtConnect,
            _ => return None,
        })
    }

    fn backend(self) -> &'static str {
        match self {
            Self::OmplRrt | Self::OmplRrtConnect => "ompl",
            Self::NativeRrt | Self::NativeRrtConnect => "native",
        }
    }

    fn algorithm(self) -> &'static str {
        match self {
            Self::OmplRrt | Self::NativeRrt => "rrt",
            Self::OmplRrtConnect | Self::NativeRrtConnect => "rrt_connect",
        }
    }
}

/// D_q: raw (unsimplified) RRT paths, time-parameterised and resampled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DqConfig {
    /// Samples requested.
    pub count: usize,
    pub planner: DqPlanner,
    /// RRT range (m). 0.3 m in a maze of 1 m cells gives paths of ~20–40 short,
    /// randomly turning segments: the jitter the paper's RRT data shows.
    pub range: f64,
    /// RRT goal bias.
    pub goal_bias: f64,
    /// Per-query wall-clock limit (s).
    pub time_limit_s: f64,
}

impl Default for DqConfig {
    fn default() -> Self {
        Self {
            count: 5000,
            planner: DqPlanner::OmplRrt,
            range: 0.3,
            goal_bias: 0.05,
            time_limit_s: 10.0,
        }
    }
}

/// D_p: Drake GCS trajectories, re-checked densely against the padded walls.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DpConfig {
    /// Samples requested.
    pub count: usize,
    pub gcs: GcsConfig,
    /// Largest penetration into the padded walls a re-checked trajectory may have (m).
    pub recheck_tolerance: f64,
    /// Largest distance allowed between the solver's endpoints and the query (m);
    /// within it, endpoints are snapped to the query exactly.
    pub endpoint_tolerance: f64,
}

impl Default for DpConfig {
    fn default() -> Self {
        Self {
            count: 50,
            gcs: GcsConfig::default(),
            recheck_tolerance: 1e-3,
            endpoint_tolerance: 1e-4,
        }
    }
}

/// Everything `ambient generate maze` needs; defaults are paper-sized.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MazeDatasetsConfig {
    pub common: CommonConfig,
    pub dp: DpConfig,
    pub dq: DqConfig,
}

impl MazeDatasetsConfig {
    /// Checks ranges, naming the first bad field.
    pub fn validate(&self) -> Result<(), DatasetError> {
        use crate::error::invalid_field as bad;
        let c = &self.common;
        crate::slots::validate_slot_settings(c.horizon, c.shard_size, c.max_attempts)?;
        if !c.v_max.iter().all(|v| v.is_finite() && *v > 0.0) {
            return bad("common.v_max", format!("{:?}", c.v_max), "must be > 0");
        }
        if !(self.dq.range.is_finite() && self.dq.range > 0.0) {
            return bad("dq.range", self.dq.range.to_string(), "must be > 0 (m)");
        }
        if !(0.0..=1.0).contains(&self.dq.goal_bias) {
            return bad(
                "dq.goal_bias",
                self.dq.goal_bias.to_string(),
                "must be in [0, 1]",
            );
        }
        Ok(())
    }
}

/// How to run the work: worker processes for the bridges, and parallelism.
#[derive(Debug, Clone)]
pub struct Runtime {
    /// Command that starts a bridge worker (e.g. `ambient bridge-worker`).
    pub worker: WorkerCommand,
    /// Worker processes for OMPL/Drake (native planners use rayon's pool).
    pub workers: usize,
    /// Draw progress bars (on a terminal).
    pub progress: bool,
}

/// Turns a raw planner path into a plan: exact endpoint and segment checks, time
/// parameterisation at `v_max`, resampling to `horizon` waypoints.
pub fn raw_path_to_plan(
    maze: &Maze,
    query: &Query,
    states: &[[f64; 2]],
    v_max: &[f64; 2],
    horizon: usize,
) -> Result<Plan, String> {
    if states.first() != Some(&query.start) || states.last() != Some(&query.goal) {
        return Err("path does not join the query's start and goal".into());
    }
    if let Some(w) = states
        .windows(2)
        .find(|w| !maze.segment_is_free(w[0], w[1]))
    {
        return Err(format!(
            "segment {:?} -> {:?} enters the padding",
            w[0], w[1]
        ));
    }
    Ok(time_parameterize(states, v_max).resample_uniform(horizon))
}

/// A maze slot query as the planners' 2-D query (the maze source writes two
/// coordinates per end).
fn maze_query(q: &SlotQuery) -> Query {
    Query {
        start: [q.start[0], q.start[1]],
        goal: [q.goal[0], q.goal[1]],
    }
}

/// D_q from the native planners, in parallel on rayon's pool.
pub struct NativeSolver<'a> {
    pub maze: &'a Maze,
    pub planner: Box<dyn Planner<2> + Sync + 'a>,
    pub termination: Termination,
    pub v_max: [f64; 2],
    pub horizon: usize,
}

impl SlotSolver for NativeSolver<'_> {
    fn solve(
        &self,
        jobs: &[SlotJob],
        done: &(dyn Fn() + Sync),
    ) -> Result<Vec<Result<Plan, String>>, DatasetError> {
        use rand::SeedableRng;
        let b = self.maze.bounds();
        let checker = MazeValidity::new(self.maze);
        let si = SpaceInformation::new(BoxSpace::new(b.lower, b.upper), &checker, &checker);
        Ok(jobs
            .par_iter()
            .map(|job| {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(job.seed);
                let query = maze_query(&job.query);
                let r = self
                    .planner
                    .solve(&si, query.start, query.goal, &self.termination, &mut rng)
                    .map_err(|e| e.to_string())
                    .and_then(|p| {
                        raw_path_to_plan(self.maze, &query, &p.states, &self.v_max, self.horizon)
                    });
                done();
                r
            })
            .collect())
    }
}

/// OMPL's seeds are 32-bit and 0 means "random".
fn ompl_seed(seed: u64) -> u32 {
    ((seed >> 32) as u32).max(1)
}

fn requests(jobs: &[SlotJob], horizon: usize) -> Vec<WorkerRequest> {
    jobs.iter()
        .enumerate()
        .map(|(k, j)| WorkerRequest {
            id: k as u64,
            start: j.query.start.clone(),
            goal: j.query.goal.clone(),
            seed: ompl_seed(j.seed),
            horizon,
            initial: Vec::new(),
        })
        .collect()
}

/// Runs `jobs` on `pool` and turns each solved job into a plan with `convert`.
fn solve_on_pool(
    pool: &WorkerPool,
    jobs: &[SlotJob],
    horizon: usize,
    done: &(dyn Fn() + Sync),
    convert: impl Fn(&SlotJob, Solved) -> Result<Plan, String>,
) -> Result<Vec<Result<Plan, String>>, DatasetError> {
    let out = pool.run(&requests(jobs, horizon), done)?;
    Ok(jobs
        .iter()
        .zip(out)
        .map(|(job, r)| r.and_then(|s| convert(job, s)))
        .collect())
}

/// D_q from OMPL in worker processes.
pub struct OmplSolver<'a> {
    pub maze: &'a Maze,
    pub pool: WorkerPool,
    pub v_max: [f64; 2],
    pub horizon: usize,
}

impl SlotSolver for OmplSolver<'_> {
    fn solve(
        &self,
        jobs: &[SlotJob],
        done: &(dyn Fn() + Sync),
    ) -> Result<Vec<Result<Plan, String>>, DatasetError> {
        solve_on_pool(&self.pool, jobs, self.horizon, done, |job, s| {
            let states: Vec<[f64; 2]> = s.path.iter().map(|v| [v[0], v[1]]).collect();
            raw_path_to_plan(
                self.maze,
                &maze_query(&job.query),
                &states,
                &self.v_max,
                self.horizon,
            )
        })
    }
}

/// D_p from Drake GCS in worker processes, each result re-checked.
pub struct GcsSolver<'a> {
    pub maze: &'a Maze,
    pub pool: WorkerPool,
    pub config: DpConfig,
    pub horizon: usize,
}

impl GcsSolver<'_> {
    fn check(
        &self,
        job: &SlotJob,
        path: &[Vec<f64>],
        times: &[f64],
        dense: &[Vec<f64>],
    ) -> Result<Plan, String> {
        if path.len() != self.horizon || times.len() != self.horizon {
            return Err(format!(
                "GCS returned {} waypoints, expected {}",
                path.len(),
                self.horizon
            ));
        }
        let spacing = self.config.gcs.dense_spacing * (1.0 + 1e-6);
        if dense.len() < 2
            || dense
                .windows(2)
                .any(|w| (w[0][0] - w[1][0]).hypot(w[0][1] - w[1][1]) > spacing)
        {
            return Err("dense re-check samples are too far apart".into());
        }
        if let Some(p) = dense
            .iter()
            .find(|p| self.maze.penetration_padded([p[0], p[1]]) > self.config.recheck_tolerance)
        {
            return Err(format!(
                "re-check failed: {:.4} m into the padded walls at ({:.3}, {:.3})",
                self.maze.penetration_padded([p[0], p[1]]),
                p[0],
                p[1]
            ));
        }
        let mut flat: Vec<f64> = path.iter().flatten().copied().collect();
        let n = flat.len();
        let query = maze_query(&job.query);
        for (end, target) in [(0..2, query.start), (n - 2..n, query.goal)] {
            let got = &mut flat[end];
            let err = (got[0] - target[0]).hypot(got[1] - target[1]);
            if err > self.config.endpoint_tolerance {
                return Err(format!("endpoint {got:?} is {err:.2e} m from {target:?}"));
            }
            got.copy_from_slice(&target);
        }
        Ok(Plan::new(2, times.to_vec(), flat))
    }
}

impl SlotSolver for GcsSolver<'_> {
    fn solve(
        &self,
        jobs: &[SlotJob],
        done: &(dyn Fn() + Sync),
    ) -> Result<Vec<Result<Plan, String>>, DatasetError> {
        solve_on_pool(&self.pool, jobs, self.horizon, done, |job, s| {
            self.check(job, &s.path, &s.times, &s.dense)
        })
    }
}

/// What to generate into one maze dataset folder.
pub struct DatasetSpec<'a> {
    pub name: &'a str,
    pub count: usize,
    pub generator: GeneratorInfo,
    pub common: &'a CommonConfig,
}

/// The maze as a dataset scene.
pub fn maze_entry(maze: &Maze) -> SceneEntry {
    SceneEntry {
        kind: SceneKind::Maze,
        name: maze.name().into(),
        hash: maze.content_hash().into(),
        json: maze.to_json(),
        dof: 2,
        target_classes: Vec::new(),
    }
}

/// The maze's start/goal sampler as a slot query source.
pub struct MazeQueries<'a>(pub QuerySampler<'a>);

impl QuerySource for MazeQueries<'_> {
    fn queries(&self, stream_seed: u64, slots: &[u64]) -> Vec<Option<SlotQuery>> {
        slots
            .iter()
            .map(|&slot| {
                let q = self.0.query(stream_seed, slot);
                Some(SlotQuery {
                    start: q.start.to_vec(),
                    goal: q.goal.to_vec(),
                    classes: None,
                })
            })
            .collect()
    }
}

/// Generates (or resumes) one maze dataset folder; D_p and D_q share one query
/// stream, so equal slots mean equal queries.
pub fn generate_dataset(
    dir: &Path,
    maze: &Maze,
    spec: &DatasetSpec<'_>,
    solver: &dyn SlotSolver,
    progress: bool,
) -> Result<Manifest, DatasetError> {
    let c = spec.common;
    let slot_spec = SlotSpec {
        name: spec.name.into(),
        count: spec.count,
        generator: spec.generator.clone(),
        seed: c.seed,
        query_stream: QUERY_STREAM,
        horizon: c.horizon,
        shard_size: c.shard_size,
        max_attempts: c.max_attempts,
    };
    let source = MazeQueries(QuerySampler::new(maze, c.sampler.clone()));
    generate_slots(
        dir,
        &maze_entry(maze),
        &slot_spec,
        &source,
        solver,
        progress,
    )
}

/// The D_p and D_q manifests and how long each took.
#[derive(Debug, Clone)]
pub struct GenerationReport {
    pub dp: Manifest,
    pub dq: Manifest,
    pub dp_seconds: f64,
    pub dq_seconds: f64,
}

/// The runtime's worker processes, started with `init`; a job running longer than
/// `job_timeout` is killed and failed.
pub(crate) fn pool(rt: &Runtime, init: &WorkerInit, job_timeout: Duration) -> WorkerPool {
    WorkerPool::new(
        rt.worker.clone(),
        init,
        PoolConfig {
            workers: rt.workers,
            job_timeout,
            ..PoolConfig::default()
        },
    )
}

/// Which dataset of a pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Which {
    Dp,
    Dq,
}

impl Which {
    /// The folder name under the output directory (`dp` or `dq`).
    pub fn name(self) -> &'static str {
        match self {
            Which::Dp => "dp",
            Which::Dq => "dq",
        }
    }

    /// `dp` or `dq`.
    pub fn parse(s: &str) -> Option<Self> {
        [Which::Dp, Which::Dq].into_iter().find(|w| w.name() == s)
    }
}

/// The maze's D_p (GCS) or D_q (RRT) dataset as a job: what [`generate_maze_datasets`]
/// runs, and what a distributed worker builds to generate one shard of it.
pub fn maze_job<'a>(
    maze: &'a Maze,
    cfg: &MazeDatasetsConfig,
    rt: &Runtime,
    which: Which,
) -> Result<DatasetJob<'a>, DatasetError> {
    cfg.validate()?;
    let c = &cfg.common;
    let common_params = serde_json::to_value(c).expect("serialisable");
    let scene = Box::new(maze.spec().clone());
    let slot_spec = |generator: GeneratorInfo, count: usize| SlotSpec {
        name: which.name().into(),
        count,
        generator,
        seed: c.seed,
        query_stream: QUERY_STREAM,
        horizon: c.horizon,
        shard_size: c.shard_size,
        max_attempts: c.max_attempts,
    };
    let source = Box::new(MazeQueries(QuerySampler::new(maze, c.sampler.clone())));
    let entry = maze_entry(maze);
    if which == Which::Dp {
        let generator = GeneratorInfo {
            name: "gcs".into(),
            backend: "drake".into(),
            params: serde_json::json!({ "dp": cfg.dp, "common": common_params }),
        };
        let gcs = GcsSolver {
            maze,
            pool: pool(
                rt,
                &WorkerInit::Gcs {
                    scene: scene.clone(),
                    config: cfg.dp.gcs.clone(),
                },
                Duration::from_secs(120),
            ),
            config: cfg.dp.clone(),
            horizon: c.horizon,
        };
        return Ok(DatasetJob {
            entry,
            spec: slot_spec(generator, cfg.dp.count),
            source,
            solver: Box::new(gcs),
        });
    }
    let generator = GeneratorInfo {
        name: cfg.dq.planner.algorithm().into(),
        backend: cfg.dq.planner.backend().into(),
        params: serde_json::json!({ "dq": cfg.dq, "motion_check": "exact", "common": common_params }),
    };
    let termination = Termination {
        max_iterations: 1_000_000,
        time_limit_s: cfg.dq.time_limit_s,
    };
    let job_timeout = Duration::from_secs_f64(cfg.dq.time_limit_s * 2.0 + 30.0);
    let solver: Box<dyn SlotSolver + 'a> = match cfg.dq.planner {
        DqPlanner::NativeRrt | DqPlanner::NativeRrtConnect => {
            let planner: Box<dyn Planner<2> + Sync> = match cfg.dq.planner {
                DqPlanner::NativeRrt => Box::new(Rrt::new(RrtConfig {
                    range: cfg.dq.range,
                    goal_bias: cfg.dq.goal_bias,
                })),
                _ => Box::new(RrtConnect::new(RrtConnectConfig {
                    range: cfg.dq.range,
                    ..Default::default()
                })),
            };
            Box::new(NativeSolver {
                maze,
                planner,
                termination,
                v_max: c.v_max,
                horizon: c.horizon,
            })
        }
        DqPlanner::OmplRrt | DqPlanner::OmplRrtConnect => {
            let kind = if cfg.dq.planner == DqPlanner::OmplRrt {
                OmplPlannerKind::Rrt
            } else {
                OmplPlannerKind::RrtConnect
            };
            let init = WorkerInit::Ompl {
                scene,
                config: OmplConfig {
                    planner: kind,
                    range: cfg.dq.range,
                    goal_bias: cfg.dq.goal_bias,
                    motion_check: MotionCheck::Exact,
                    resolution: 0.01,
                    time_limit_s: cfg.dq.time_limit_s,
                },
            };
            Box::new(OmplSolver {
                maze,
                pool: pool(rt, &init, job_timeout),
                v_max: c.v_max,
                horizon: c.horizon,
            })
        }
    };
    Ok(DatasetJob {
        entry,
        spec: slot_spec(generator, cfg.dq.count),
        source,
        solver,
    })
}

/// Generates `out/dp` (GCS) and `out/dq` (RRT) on `maze`.
pub fn generate_maze_datasets(
    out: &Path,
    maze: &Maze,
    cfg: &MazeDatasetsConfig,
    rt: &Runtime,
) -> Result<GenerationReport, DatasetError> {
    generate_pair(out, rt, |which| maze_job(maze, cfg, rt, which))
}

/// Generates (or resumes) `out/dp`, then `out/dq`, each from the job `job` builds for
/// it (which validates the config, naming the first bad field, before anything is
/// written), timing each.
pub(crate) fn generate_pair<'a>(
    out: &Path,
    rt: &Runtime,
    job: impl Fn(Which) -> Result<DatasetJob<'a>, DatasetError>,
) -> Result<GenerationReport, DatasetError> {
    let t0 = Instant::now();
    let dp = job(Which::Dp)?.run(&out.join(Which::Dp.name()), rt.progress)?;
    let dp_seconds = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let dq = job(Which::Dq)?.run(&out.join(Which::Dq.name()), rt.progress)?;
    Ok(GenerationReport {
        dp,
        dq,
        dp_seconds,
        dq_seconds: t1.elapsed().as_secs_f64(),
    })
}
