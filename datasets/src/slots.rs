//! Sharded, resumable generation of one dataset folder from a stream of query slots,
//! for any scene: the loop shared by the maze and arm generators.
//!
//! Work is split into shards of `shard_size` query slots. Slot `i` of attempt `a` asks
//! query `i` of the stream derived from `(seed, query_stream, a)`, and its planner seed
//! is derived from `(seed, i, a)`, so every sample is reproducible on its own: the same
//! seed gives byte-identical shards whatever the thread or worker count. A slot whose
//! attempt fails (no query found, planner failure, timeout, failed re-check, worker
//! crash) is recorded in the manifest and retried with a fresh query, up to
//! `max_attempts`.
//!
//! Each finished shard is written atomically, then listed in the manifest (also
//! written atomically), so a killed run resumes from its last listed shard and never
//! exposes a partial one.

use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::path::Path;
use std::time::{Instant, SystemTime};

use ambient_planners::plan::Plan;
use ambient_scenes::seed::derive_seed;

use crate::atomic::write_atomic;
use crate::error::DatasetError;
use crate::manifest::{
    Counts, Failure, GeneratorInfo, Manifest, SceneKind, SceneRef, ShardEntry, DATASET_FORMAT,
    DATASET_FORMAT_VERSION, MANIFEST_FILE, SCENE_FILE,
};
use crate::shard::{sha256_hex, shard_file_name, ShardData};

/// Stream tag of planner seeds.
pub const PLANNER_STREAM: u64 = 0x504c_414e;

/// The scene a dataset is generated on, as the manifest and `scene.json` record it.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneEntry {
    pub kind: SceneKind,
    pub name: String,
    /// `sha256:<hex>` content hash.
    pub hash: String,
    /// The scene file's text, copied into the dataset folder.
    pub json: String,
    /// Coordinates per waypoint.
    pub dof: usize,
    /// Names of the target classes the queries carry (empty for none).
    pub target_classes: Vec<String>,
}

/// A query one slot asks: start and goal, and for scenes with target classes the
/// class index of each end.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotQuery {
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    pub classes: Option<[i64; 2]>,
}

/// Where slot queries come from.
pub trait QuerySource: Sync {
    /// Query `slot` of the stream `stream_seed` for each of `slots`, or `None` where
    /// the sampler found none (a failed attempt).
    fn queries(&self, stream_seed: u64, slots: &[u64]) -> Vec<Option<SlotQuery>>;
}

/// One attempt at one slot.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotJob {
    pub slot: u64,
    pub attempt: u64,
    pub query: SlotQuery,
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

/// What to generate into one dataset folder, and how it is split.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotSpec {
    /// Dataset name, e.g. `dp` or `dq`.
    pub name: String,
    /// Samples requested.
    pub count: usize,
    pub generator: GeneratorInfo,
    /// The user seed every query and planner seed is derived from.
    pub seed: u64,
    /// Stream tag of this dataset's queries: equal tags share queries (the maze's D_p
    /// and D_q), different tags draw disjoint streams (the arm's).
    pub query_stream: u64,
    /// Waypoints per plan.
    pub horizon: usize,
    /// Query slots per shard; smaller shards resume at finer grain.
    pub shard_size: usize,
    /// Attempts per slot, each with a fresh query, before the slot is left empty.
    pub max_attempts: usize,
}

/// Checks the slot settings every generator shares, naming the config field
/// (`common.horizon`, `common.shard_size`, `common.max_attempts`).
pub fn validate_slot_settings(
    horizon: usize,
    shard_size: usize,
    max_attempts: usize,
) -> Result<(), DatasetError> {
    let bad = |field: &str, value: usize, why: &str| {
        Err(DatasetError::Invalid {
            context: format!("config field `common.{field}` = {value}"),
            message: why.to_string(),
        })
    };
    if horizon < 2 {
        return bad("horizon", horizon, "must be >= 2");
    }
    if shard_size == 0 {
        return bad("shard_size", 0, "must be >= 1");
    }
    if max_attempts == 0 {
        return bad("max_attempts", 0, "must be >= 1");
    }
    Ok(())
}

fn now_rfc3339() -> String {
    humantime::format_rfc3339_seconds(SystemTime::now()).to_string()
}

fn fresh_manifest(scene: &SceneEntry, spec: &SlotSpec) -> Manifest {
    Manifest {
        format: DATASET_FORMAT.into(),
        format_version: DATASET_FORMAT_VERSION,
        name: spec.name.clone(),
        scene: SceneRef {
            file: SCENE_FILE.into(),
            kind: scene.kind,
            name: scene.name.clone(),
            hash: scene.hash.clone(),
        },
        generator: spec.generator.clone(),
        seed: spec.seed,
        horizon: spec.horizon,
        dof: scene.dof,
        shard_size: spec.shard_size,
        max_attempts: spec.max_attempts,
        target_classes: scene.target_classes.clone(),
        counts: Counts {
            requested: spec.count,
            ..Counts::default()
        },
        shards: Vec::new(),
        total_shards: spec.count.div_ceil(spec.shard_size), // = DatasetJob::total_shards
        complete: false,
        created: now_rfc3339(),
        tool_version: format!("ambient {}", env!("CARGO_PKG_VERSION")),
    }
}

/// The first parameter that differs between an existing manifest and a new request.
fn parameter_mismatch(old: &Manifest, new: &Manifest) -> Option<(String, String, String)> {
    let fields: [(&str, String, String); 10] = [
        ("name", j(&old.name), j(&new.name)),
        ("scene.hash", j(&old.scene.hash), j(&new.scene.hash)),
        ("scene.kind", j(&old.scene.kind), j(&new.scene.kind)),
        ("generator", j(&old.generator), j(&new.generator)),
        ("seed", j(&old.seed), j(&new.seed)),
        ("horizon", j(&old.horizon), j(&new.horizon)),
        ("shard_size", j(&old.shard_size), j(&new.shard_size)),
        ("max_attempts", j(&old.max_attempts), j(&new.max_attempts)),
        (
            "target_classes",
            j(&old.target_classes),
            j(&new.target_classes),
        ),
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

/// The manifest of an existing folder, checked to match the request (`None` when
/// the folder has none yet); the listed shards are not read.
fn matching_manifest(
    dir: &Path,
    scene: &SceneEntry,
    spec: &SlotSpec,
) -> Result<Option<Manifest>, DatasetError> {
    let manifest_path = dir.join(MANIFEST_FILE);
    if !manifest_path.exists() {
        return Ok(None);
    }
    let old = Manifest::load(&manifest_path)?;
    if let Some((field, existing, requested)) =
        parameter_mismatch(&old, &fresh_manifest(scene, spec))
    {
        return Err(DatasetError::ParameterMismatch {
            path: dir.to_path_buf(),
            field,
            existing,
            requested,
        });
    }
    Ok(Some(old))
}

/// Opens the manifest of an existing folder (checking that the request matches it and
/// that every listed shard is intact) or starts a fresh one.
fn open_or_start(
    dir: &Path,
    scene: &SceneEntry,
    spec: &SlotSpec,
) -> Result<Manifest, DatasetError> {
    let Some(old) = matching_manifest(dir, scene, spec)? else {
        return Ok(fresh_manifest(scene, spec));
    };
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
    Ok(old)
}

/// Opens (checking that the request matches and every listed shard is intact) or
/// starts the dataset folder `dir`: writes its `scene.json` and manifest, and returns
/// the manifest. The first step of [`generate_slots`], and of a distributed run's
/// driver before it hands shards out ([`DatasetJob::open`]).
pub fn open_dataset(
    dir: &Path,
    scene: &SceneEntry,
    spec: &SlotSpec,
) -> Result<Manifest, DatasetError> {
    if spec.shard_size == 0 || spec.max_attempts == 0 || spec.horizon < 2 {
        return Err(DatasetError::Invalid {
            context: format!("dataset `{}`", spec.name),
            message: format!(
                "shard_size = {}, max_attempts = {}, horizon = {}: need shard_size >= 1, max_attempts >= 1, horizon >= 2",
                spec.shard_size, spec.max_attempts, spec.horizon
            ),
        });
    }
    std::fs::create_dir_all(dir).map_err(DatasetError::io(dir))?;
    let manifest = open_or_start(dir, scene, spec)?;
    let scene_path = dir.join(SCENE_FILE);
    let mut scene_text = scene.json.clone();
    if !scene_text.ends_with('\n') {
        scene_text.push('\n');
    }
    write_atomic(&scene_path, scene_text.as_bytes()).map_err(DatasetError::io(&scene_path))?;
    manifest.save(&dir.join(MANIFEST_FILE))?;
    Ok(manifest)
}

/// The query slots of shard `k`.
pub fn shard_slots(spec: &SlotSpec, k: usize) -> std::ops::Range<u64> {
    (k * spec.shard_size) as u64..(((k + 1) * spec.shard_size).min(spec.count)) as u64
}

/// Solves shard `k` (every slot, with its retries) and writes its file atomically;
/// returns the manifest entry. Depends only on `spec` and `k`: the same bytes
/// whichever process or machine runs it. `bar` counts finished attempts.
pub fn generate_shard(
    dir: &Path,
    scene: &SceneEntry,
    spec: &SlotSpec,
    source: &dyn QuerySource,
    solver: &dyn SlotSolver,
    k: usize,
    bar: &ProgressBar,
) -> Result<ShardEntry, DatasetError> {
    let slots = shard_slots(spec, k);
    let with_classes = !scene.target_classes.is_empty();
    let mut plans: Vec<Option<(Plan, Option<[i64; 2]>)>> =
        vec![None; (slots.end - slots.start) as usize];
    let mut failures = Vec::new();
    let mut pending: Vec<u64> = slots.clone().collect();
    for attempt in 0..spec.max_attempts as u64 {
        if pending.is_empty() {
            break;
        }
        let query_seed = derive_seed(spec.seed, &[spec.query_stream, attempt]);
        let mut jobs = Vec::with_capacity(pending.len());
        let mut retry = Vec::new();
        let mut fail = |slot: u64, query: Option<&SlotQuery>, reason: String| {
            tracing::debug!("slot {slot} attempt {attempt}: {reason}");
            failures.push(Failure {
                slot,
                attempt,
                start: query.map(|q| q.start.clone()).unwrap_or_default(),
                goal: query.map(|q| q.goal.clone()).unwrap_or_default(),
                reason,
            });
            if attempt + 1 < spec.max_attempts as u64 {
                bar.inc_length(1);
            }
            retry.push(slot);
        };
        for (&slot, query) in pending.iter().zip(source.queries(query_seed, &pending)) {
            match query {
                Some(query) => jobs.push(SlotJob {
                    slot,
                    attempt,
                    query,
                    seed: derive_seed(spec.seed, &[PLANNER_STREAM, slot, attempt]),
                }),
                None => {
                    bar.inc(1);
                    fail(slot, None, "the query sampler found no start/goal".into());
                }
            }
        }
        let results = solver.solve(&jobs, &|| bar.inc(1))?;
        for (job, r) in jobs.iter().zip(results) {
            match r {
                Ok(plan) => {
                    plans[(job.slot - slots.start) as usize] = Some((plan, job.query.classes))
                }
                Err(reason) => fail(job.slot, Some(&job.query), reason),
            }
        }
        retry.sort_unstable();
        pending = retry;
    }
    let mut data = ShardData::new(spec.horizon, scene.dof);
    for (offset, entry) in plans.iter().enumerate() {
        if let Some((p, classes)) = entry {
            let classes = if with_classes {
                Some(classes.unwrap_or([-1, -1]))
            } else {
                None
            };
            data.push_with_classes(
                slots.start + offset as u64,
                p.waypoints(),
                p.duration(),
                classes,
            );
        }
    }
    let file = shard_file_name(k);
    let bytes = data.to_bytes();
    let path = dir.join(&file);
    write_atomic(&path, &bytes).map_err(DatasetError::io(&path))?;
    failures.sort_by_key(|f| (f.attempt, f.slot));
    Ok(ShardEntry {
        file,
        count: data.len(),
        sha256: sha256_hex(&bytes),
        failures,
    })
}

/// Marks `manifest` complete (all `total_shards` listed) with its final counts, and
/// saves it into `dir`.
pub fn finish_dataset(
    dir: &Path,
    manifest: &mut Manifest,
    spec: &SlotSpec,
) -> Result<(), DatasetError> {
    let failed_attempts = manifest.shards.iter().map(|s| s.failures.len()).sum();
    let succeeded = manifest.sample_count();
    manifest.counts = Counts {
        requested: spec.count,
        succeeded,
        failed_attempts,
        failed_slots: spec.count - succeeded,
    };
    manifest.complete = true;
    manifest.save(&dir.join(MANIFEST_FILE))
}

/// Generates (or resumes) one dataset folder: the queries of `source`, solved by
/// `solver`, on `scene`.
pub fn generate_slots(
    dir: &Path,
    scene: &SceneEntry,
    spec: &SlotSpec,
    source: &dyn QuerySource,
    solver: &dyn SlotSolver,
    progress: bool,
) -> Result<Manifest, DatasetError> {
    let mut manifest = open_dataset(dir, scene, spec)?;
    let manifest_path = dir.join(MANIFEST_FILE);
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
    bar.set_position(((manifest.shards.len() * spec.shard_size).min(spec.count)) as u64);
    let started = Instant::now();
    for k in manifest.shards.len()..manifest.total_shards {
        let entry = generate_shard(dir, scene, spec, source, solver, k, &bar)?;
        let count = entry.count;
        manifest.shards.push(entry);
        manifest.save(&manifest_path)?;
        bar.set_message(format!("shard {}/{}", k + 1, manifest.total_shards));
        tracing::info!(
            "{}: shard {}/{} written ({} samples)",
            spec.name,
            k + 1,
            manifest.total_shards,
            count
        );
    }
    bar.finish_and_clear();
    finish_dataset(dir, &mut manifest, spec)?;
    tracing::info!(
        "{}: {} samples, {} failed attempts, {:.1} s",
        spec.name,
        manifest.counts.succeeded,
        manifest.counts.failed_attempts,
        started.elapsed().as_secs_f64()
    );
    Ok(manifest)
}

/// One dataset folder's generation as a value: its scene, slot settings, query source
/// and solver. [`DatasetJob::run`] generates it here; a distributed driver calls
/// [`DatasetJob::open`], hands shards to workers that each build the same job and call
/// [`DatasetJob::shard`], and records the returned entries in order
/// ([`DatasetJob::record`]): the shards are byte-identical to a run here.
pub struct DatasetJob<'a> {
    pub entry: SceneEntry,
    pub spec: SlotSpec,
    pub source: Box<dyn QuerySource + 'a>,
    pub solver: Box<dyn SlotSolver + 'a>,
}

impl DatasetJob<'_> {
    /// Generates (or resumes) the folder in this process ([`generate_slots`]).
    pub fn run(&self, dir: &Path, progress: bool) -> Result<Manifest, DatasetError> {
        generate_slots(
            dir,
            &self.entry,
            &self.spec,
            self.source.as_ref(),
            self.solver.as_ref(),
            progress,
        )
    }

    /// Opens or starts the folder ([`open_dataset`]).
    pub fn open(&self, dir: &Path) -> Result<Manifest, DatasetError> {
        open_dataset(dir, &self.entry, &self.spec)
    }

    /// Shards of the dataset (the manifest's `total_shards`).
    pub fn total_shards(&self) -> usize {
        self.spec.count.div_ceil(self.spec.shard_size)
    }

    /// Generates shard `k` into `dir` ([`generate_shard`]), without touching the
    /// manifest.
    pub fn shard(&self, dir: &Path, k: usize) -> Result<ShardEntry, DatasetError> {
        if k >= self.total_shards() {
            return Err(DatasetError::Invalid {
                context: format!("dataset `{}` shard {k}", self.spec.name),
                message: format!("the dataset has {} shards", self.total_shards()),
            });
        }
        generate_shard(
            dir,
            &self.entry,
            &self.spec,
            self.source.as_ref(),
            self.solver.as_ref(),
            k,
            &ProgressBar::hidden(),
        )
    }

    /// Appends `entries` (shards `listed..listed + entries.len()`, in order) to the
    /// folder's manifest, checking each new file's checksum (the listed ones were
    /// checked when they were recorded or opened: a driver records thousands of
    /// shards one by one), and marks it complete once every shard is listed.
    pub fn record(&self, dir: &Path, entries: Vec<ShardEntry>) -> Result<Manifest, DatasetError> {
        let mut manifest = matching_manifest(dir, &self.entry, &self.spec)?
            .unwrap_or_else(|| fresh_manifest(&self.entry, &self.spec));
        for e in entries {
            let k = manifest.shards.len();
            if e.file != shard_file_name(k) {
                return Err(DatasetError::Invalid {
                    context: format!("{}", dir.display()),
                    message: format!(
                        "shard {} recorded out of order: expected {}",
                        e.file,
                        shard_file_name(k)
                    ),
                });
            }
            let p = dir.join(&e.file);
            let bytes = std::fs::read(&p).map_err(DatasetError::io(&p))?;
            if sha256_hex(&bytes) != e.sha256 {
                return Err(DatasetError::Shard {
                    path: p,
                    message: "its checksum differs from the one its worker reported".into(),
                });
            }
            manifest.shards.push(e);
        }
        if manifest.shards.len() == manifest.total_shards {
            finish_dataset(dir, &mut manifest, &self.spec)?;
        } else {
            manifest.save(&dir.join(MANIFEST_FILE))?;
        }
        Ok(manifest)
    }
}
