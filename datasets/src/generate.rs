//! Paired maze dataset generation: D_p from Drake GCS, D_q from raw RRT (OMPL or
//! native), on one scene and one seeded query stream.
//!
//! Work is split into shards of `shard_size` query slots. Slot `i` of attempt `a` asks
//! query `i` of the stream derived from `(seed, a)`, and its planner seed is derived
//! from `(seed, i, a)`, so every sample is reproducible on its own: the same seed
//! gives byte-identical shards whatever the thread or worker count. A slot whose
//! attempt fails (planner failure, timeout, failed re-check, worker crash) is recorded
//! in the manifest and retried with a fresh query, up to `max_attempts`.
//!
//! Each finished shard is written atomically, then listed in the manifest (also
//! written atomically), so a killed run resumes from its last listed shard and never
//! exposes a partial one.

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::{Duration, Instant, SystemTime};

use ambient_planners::bridge::gcs::GcsConfig;
use ambient_planners::bridge::ompl::{MotionCheck, OmplConfig, OmplPlannerKind};
use ambient_planners::bridge::pool::{PoolConfig, Solved, WorkerCommand, WorkerPool};
use ambient_planners::bridge::protocol::{WorkerInit, WorkerRequest};
use ambient_planners::plan::Plan;
use ambient_planners::prelude::*;
use ambient_planners::time_param::time_parameterize;
use ambient_scenes::seed::derive_seed;
use ambient_scenes::{Maze, Query, QuerySampler, SamplerConfig};

use crate::atomic::write_atomic;
use crate::error::DatasetError;
use crate::manifest::{
    Counts, Failure, GeneratorInfo, Manifest, SceneRef, ShardEntry, DATASET_FORMAT,
    DATASET_FORMAT_VERSION, MANIFEST_FILE, SCENE_FILE,
};
use crate::shard::{sha256_hex, shard_file_name, ShardData};

const QUERY_STREAM: u64 = 0x0051_5545_5259;
const PLANNER_STREAM: u64 = 0x504c_414e;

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
        let bad = |field: &str, value: String, why: &str| {
            Err(DatasetError::Invalid {
                context: format!("config field `{field}` = {value}"),
                message: why.to_string(),
            })
        };
        let c = &self.common;
        if c.horizon < 2 {
            return bad("common.horizon", c.horizon.to_string(), "must be >= 2");
        }
        if c.shard_size == 0 {
            return bad("common.shard_size", "0".into(), "must be >= 1");
        }
        if c.max_attempts == 0 {
            return bad("common.max_attempts", "0".into(), "must be >= 1");
        }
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

/// One attempt at one slot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlotJob {
    pub slot: u64,
    pub attempt: u64,
    pub query: Query,
    /// Planner seed derived from `(seed, slot, attempt)`.
    pub seed: u64,
}

/// Something that turns slot jobs into plans of `horizon` waypoints.
pub trait SlotSolver: Sync {
    /// Solves every job, calling `done` after each; errors are per job, except a
    /// set-up failure of the backend, which ends the run.
    fn solve(
        &self,
        jobs: &[SlotJob],
        done: &(dyn Fn() + Sync),
    ) -> Result<Vec<Result<Plan, String>>, DatasetError>;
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
                let r = self
                    .planner
                    .solve(
                        &si,
                        job.query.start,
                        job.query.goal,
                        &self.termination,
                        &mut rng,
                    )
                    .map_err(|e| e.to_string())
                    .and_then(|p| {
                        raw_path_to_plan(
                            self.maze,
                            &job.query,
                            &p.states,
                            &self.v_max,
                            self.horizon,
                        )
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
            start: j.query.start.to_vec(),
            goal: j.query.goal.to_vec(),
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
            raw_path_to_plan(self.maze, &job.query, &states, &self.v_max, self.horizon)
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
        for (end, target) in [(0..2, job.query.start), (n - 2..n, job.query.goal)] {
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

/// What to generate into one dataset folder.
pub struct DatasetSpec<'a> {
    pub name: &'a str,
    pub count: usize,
    pub generator: GeneratorInfo,
    pub common: &'a CommonConfig,
}

fn now_rfc3339() -> String {
    humantime::format_rfc3339_seconds(SystemTime::now()).to_string()
}

fn fresh_manifest(maze: &Maze, spec: &DatasetSpec<'_>) -> Manifest {
    let c = spec.common;
    Manifest {
        format: DATASET_FORMAT.into(),
        format_version: DATASET_FORMAT_VERSION,
        name: spec.name.into(),
        scene: SceneRef {
            file: SCENE_FILE.into(),
            name: maze.name().into(),
            hash: maze.content_hash().into(),
        },
        generator: spec.generator.clone(),
        seed: c.seed,
        horizon: c.horizon,
        dof: 2,
        shard_size: c.shard_size,
        max_attempts: c.max_attempts,
        counts: Counts {
            requested: spec.count,
            ..Counts::default()
        },
        shards: Vec::new(),
        total_shards: spec.count.div_ceil(c.shard_size),
        complete: false,
        created: now_rfc3339(),
        tool_version: format!("ambient {}", env!("CARGO_PKG_VERSION")),
    }
}

/// The first parameter that differs between an existing manifest and a new request.
fn parameter_mismatch(old: &Manifest, new: &Manifest) -> Option<(String, String, String)> {
    let fields: [(&str, String, String); 8] = [
        ("name", j(&old.name), j(&new.name)),
        ("scene.hash", j(&old.scene.hash), j(&new.scene.hash)),
        ("generator", j(&old.generator), j(&new.generator)),
        ("seed", j(&old.seed), j(&new.seed)),
        ("horizon", j(&old.horizon), j(&new.horizon)),
        ("shard_size", j(&old.shard_size), j(&new.shard_size)),
        ("max_attempts", j(&old.max_attempts), j(&new.max_attempts)),
        (
            "counts.requested",
            j(&old.counts.requested),
            j(&new.counts.requested),
        ),
    ];
    fields
        .into_iter()
        .find(|(_, a, b)| a != b)
        .map(|(f, a, b)| (f.to_string(), a, b))
}

/// Compact JSON of a value, for comparing and reporting manifest fields.
fn j<T: Serialize>(v: &T) -> String {
    serde_json::to_string(v).expect("serialisable")
}

/// Generates (or resumes) one dataset folder.
pub fn generate_dataset(
    dir: &Path,
    maze: &Maze,
    spec: &DatasetSpec<'_>,
    solver: &dyn SlotSolver,
    progress: bool,
) -> Result<Manifest, DatasetError> {
    std::fs::create_dir_all(dir).map_err(DatasetError::io(dir))?;
    let manifest_path = dir.join(MANIFEST_FILE);
    let fresh = fresh_manifest(maze, spec);
    let mut manifest = if manifest_path.exists() {
        let old = Manifest::load(&manifest_path)?;
        if let Some((field, existing, requested)) = parameter_mismatch(&old, &fresh) {
            return Err(DatasetError::ParameterMismatch {
                path: dir.to_path_buf(),
                field,
                existing,
                requested,
            });
        }
        for s in &old.shards {
            let p = dir.join(&s.file);
            let bytes = std::fs::read(&p).map_err(DatasetError::io(&p))?;
            if sha256_hex(&bytes) != s.sha256 {
                return Err(DatasetError::Shard {
                    path: p,
                    message: "listed in the manifest but its checksum differs; remove the dataset folder to regenerate".into(),
                });
            }
        }
        if old.complete {
            tracing::info!("{}: already complete", dir.display());
        } else {
            tracing::info!(
                "{}: resuming after {} of {} shards",
                dir.display(),
                old.shards.len(),
                old.total_shards
            );
        }
        old
    } else {
        fresh
    };
    let scene_path = dir.join(SCENE_FILE);
    write_atomic(&scene_path, (maze.to_json() + "\n").as_bytes())
        .map_err(DatasetError::io(&scene_path))?;
    manifest.save(&manifest_path)?;

    let c = spec.common;
    let sampler = QuerySampler::new(maze, c.sampler.clone());
    let bar = if progress {
        ProgressBar::new(spec.count as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{:>3} {{bar:40}} {{pos}}/{{len}} [{{elapsed_precise}} < {{eta}}] {{msg}}",
            spec.name
        ))
        .expect("valid template"),
    );
    // The bar counts finished attempts: one per slot, plus one per retry.
    bar.set_position(((manifest.shards.len() * c.shard_size).min(spec.count)) as u64);
    let started = Instant::now();
    for k in manifest.shards.len()..manifest.total_shards {
        let slots = (k * c.shard_size) as u64..(((k + 1) * c.shard_size).min(spec.count)) as u64;
        let mut plans: Vec<Option<Plan>> = vec![None; (slots.end - slots.start) as usize];
        let mut failures = Vec::new();
        let mut pending: Vec<u64> = slots.clone().collect();
        for attempt in 0..c.max_attempts as u64 {
            if pending.is_empty() {
                break;
            }
            let query_seed = derive_seed(c.seed, &[QUERY_STREAM, attempt]);
            let jobs: Vec<SlotJob> = pending
                .iter()
                .map(|&slot| SlotJob {
                    slot,
                    attempt,
                    query: sampler.query(query_seed, slot),
                    seed: derive_seed(c.seed, &[PLANNER_STREAM, slot, attempt]),
                })
                .collect();
            let results = solver.solve(&jobs, &|| bar.inc(1))?;
            let mut retry = Vec::new();
            for (job, r) in jobs.iter().zip(results) {
                match r {
                    Ok(plan) => plans[(job.slot - slots.start) as usize] = Some(plan),
                    Err(reason) => {
                        tracing::debug!("slot {} attempt {}: {reason}", job.slot, job.attempt);
                        failures.push(Failure {
                            slot: job.slot,
                            attempt: job.attempt,
                            start: job.query.start.to_vec(),
                            goal: job.query.goal.to_vec(),
                            reason,
                        });
                        if job.attempt + 1 < c.max_attempts as u64 {
                            bar.inc_length(1);
                        }
                        retry.push(job.slot);
                    }
                }
            }
            pending = retry;
        }
        let mut data = ShardData::new(c.horizon, 2);
        for (offset, plan) in plans.iter().enumerate() {
            if let Some(p) = plan {
                data.push(slots.start + offset as u64, p.waypoints(), p.duration());
            }
        }
        let file = shard_file_name(k);
        let bytes = data.to_bytes();
        let path = dir.join(&file);
        write_atomic(&path, &bytes).map_err(DatasetError::io(&path))?;
        manifest.shards.push(ShardEntry {
            file,
            count: data.len(),
            sha256: sha256_hex(&bytes),
            failures,
        });
        manifest.save(&manifest_path)?;
        bar.set_message(format!("shard {}/{}", k + 1, manifest.total_shards));
        tracing::info!(
            "{}: shard {}/{} written ({} samples)",
            spec.name,
            k + 1,
            manifest.total_shards,
            data.len()
        );
    }
    bar.finish_and_clear();
    let failed_attempts = manifest.shards.iter().map(|s| s.failures.len()).sum();
    let succeeded = manifest.sample_count();
    manifest.counts = Counts {
        requested: spec.count,
        succeeded,
        failed_attempts,
        failed_slots: spec.count - succeeded,
    };
    manifest.complete = true;
    manifest.save(&manifest_path)?;
    tracing::info!(
        "{}: {} samples, {} failed attempts, {:.1} s",
        spec.name,
        succeeded,
        failed_attempts,
        started.elapsed().as_secs_f64()
    );
    Ok(manifest)
}

/// The D_p and D_q manifests and how long each took.
#[derive(Debug, Clone)]
pub struct GenerationReport {
    pub dp: Manifest,
    pub dq: Manifest,
    pub dp_seconds: f64,
    pub dq_seconds: f64,
}

fn pool(rt: &Runtime, init: &WorkerInit, job_timeout: Duration) -> WorkerPool {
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

/// Generates `out/dp` (GCS) and `out/dq` (RRT) on `maze`.
pub fn generate_maze_datasets(
    out: &Path,
    maze: &Maze,
    cfg: &MazeDatasetsConfig,
    rt: &Runtime,
) -> Result<GenerationReport, DatasetError> {
    cfg.validate()?;
    let c = &cfg.common;
    let common_params = serde_json::to_value(c).expect("serialisable");
    let scene = Box::new(maze.spec().clone());

    let t0 = Instant::now();
    let dp_spec = DatasetSpec {
        name: "dp",
        count: cfg.dp.count,
        generator: GeneratorInfo {
            name: "gcs".into(),
            backend: "drake".into(),
            params: serde_json::json!({ "dp": cfg.dp, "common": common_params }),
        },
        common: c,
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
    let dp = generate_dataset(&out.join("dp"), maze, &dp_spec, &gcs, rt.progress)?;
    let dp_seconds = t0.elapsed().as_secs_f64();

    let t1 = Instant::now();
    let dq_spec = DatasetSpec {
        name: "dq",
        count: cfg.dq.count,
        generator: GeneratorInfo {
            name: cfg.dq.planner.algorithm().into(),
            backend: cfg.dq.planner.backend().into(),
            params: serde_json::json!({ "dq": cfg.dq, "motion_check": "exact", "common": common_params }),
        },
        common: c,
    };
    let termination = Termination {
        max_iterations: 1_000_000,
        time_limit_s: cfg.dq.time_limit_s,
    };
    let job_timeout = Duration::from_secs_f64(cfg.dq.time_limit_s * 2.0 + 30.0);
    let dq = match cfg.dq.planner {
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
            let solver = NativeSolver {
                maze,
                planner,
                termination,
                v_max: c.v_max,
                horizon: c.horizon,
            };
            generate_dataset(&out.join("dq"), maze, &dq_spec, &solver, rt.progress)?
        }
        DqPlanner::OmplRrt | DqPlanner::OmplRrtConnect => {
            let kind = if cfg.dq.planner == DqPlanner::OmplRrt {
                OmplPlannerKind::Rrt
            } else {
                OmplPlannerKind::RrtConnect
            };
            let init = WorkerInit::Ompl {
                scene: scene.clone(),
                config: OmplConfig {
                    planner: kind,
                    range: cfg.dq.range,
                    goal_bias: cfg.dq.goal_bias,
                    motion_check: MotionCheck::Exact,
                    resolution: 0.01,
                    time_limit_s: cfg.dq.time_limit_s,
                },
            };
            let solver = OmplSolver {
                maze,
                pool: pool(rt, &init, job_timeout),
                v_max: c.v_max,
                horizon: c.horizon,
            };
            generate_dataset(&out.join("dq"), maze, &dq_spec, &solver, rt.progress)?
        }
    };
    Ok(GenerationReport {
        dp,
        dq,
        dp_seconds,
        dq_seconds: t1.elapsed().as_secs_f64(),
    })
}
