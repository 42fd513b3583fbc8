//! Every file reader fed mutated copies of valid files (`ambient bench fuzz`).
//!
//! A seeded mutator (bit flips, interesting bytes and numbers, deleted, duplicated and
//! spliced ranges, truncation) rewrites a valid seed file of each format, the reader
//! runs under `catch_unwind`, and each outcome is counted: accepted, rejected with a
//! clear error (one line naming the file), rejected unclearly, or a panic. The first few
//! panics and unclear errors are kept as reproducers. Deterministic by the seed.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use ambient_scenes::arm::robot::{PANDA_END_EFFECTOR, PANDA_SRDF, PANDA_URDF};
use ambient_scenes::arm::{ArmScene, Robot};
use ambient_scenes::Maze;

use crate::LabError;

type Result<T> = std::result::Result<T, LabError>;

/// What to fuzz.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FuzzConfig {
    /// Mutated inputs per target; time grows linearly.
    pub inputs: usize,
    pub seed: u64,
    /// Target names; empty: all that have seeds.
    pub targets: Vec<String>,
    /// A complete dataset folder: seeds for the manifest and shard targets.
    pub dataset: Option<PathBuf>,
    /// A checkpoint folder: seeds for the checkpoint JSON and weights targets.
    pub checkpoint: Option<PathBuf>,
    /// Where the first few panics' and unclear errors' inputs are kept; none: not kept.
    pub reproducers: Option<PathBuf>,
    /// Targets fuzzed at once, one thread each. Each target's figures are the same for
    /// any value (each has its own seeded stream); wall time falls with more cores.
    pub jobs: usize,
}

impl Default for FuzzConfig {
    fn default() -> Self {
        Self {
            inputs: 1000,
            seed: 0,
            targets: Vec::new(),
            dataset: None,
            checkpoint: None,
            reproducers: None,
            jobs: 1,
        }
    }
}

/// How one target fared.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TargetReport {
    pub target: String,
    pub inputs: usize,
    pub accepted: usize,
    pub rejected_clearly: usize,
    pub rejected_unclearly: usize,
    pub panics: usize,
    pub seconds: f64,
    pub inputs_per_second: f64,
    /// Up to three unclear error messages, for the record.
    pub unclear_examples: Vec<String>,
}

impl TargetReport {
    /// One line (and its unclear examples), as the command prints each target.
    pub fn line(&self) -> String {
        let mut s = format!(
            "{:<20} {:>8} inputs  {:>7.0}/s  accepted {:>6}  clear {:>7}  unclear {:>4}  panics {:>4}",
            self.target,
            self.inputs,
            self.inputs_per_second,
            self.accepted,
            self.rejected_clearly,
            self.rejected_unclearly,
            self.panics
        );
        for e in &self.unclear_examples {
            s += &format!("\n    unclear: {e}");
        }
        s
    }
}

/// Every target's figures (the JSON of `docs/results/fuzz-1m.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FuzzReport {
    pub inputs_per_target: usize,
    pub seed: u64,
    pub jobs: usize,
    pub targets: Vec<TargetReport>,
}

impl FuzzReport {
    /// Panics and unclear rejections over all targets: what must be zero.
    pub fn failures(&self) -> (usize, usize) {
        (
            self.targets.iter().map(|r| r.panics).sum(),
            self.targets.iter().map(|r| r.rejected_unclearly).sum(),
        )
    }
}

/// Bytes that often break parsers: JSON, XML and TOML punctuation, digits, NUL, high bytes.
const INTERESTING_BYTES: &[u8] = b"\0\xff\"{}[],:-+0123456789.eE<>/=nN\n\\ \t#'";
/// Numbers that often break validators.
const INTERESTING_NUMBERS: &[&str] = &[
    "0",
    "-0",
    "-1",
    "1e308",
    "-1e308",
    "1e-320",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e999",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967296",
    "0.0000001",
    "1000000000",
];

/// One mutation of `input` (which stays non-empty unless truncated to nothing).
fn mutate(input: &[u8], others: &[Vec<u8>], rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..rng.gen_range(1..=4) {
        if v.is_empty() {
            v.push(b'{');
        }
        let n = v.len();
        match rng.gen_range(0..8) {
            0 => {
                let i = rng.gen_range(0..n);
                v[i] ^= 1 << rng.gen_range(0..8);
            }
            1 => {
                let i = rng.gen_range(0..n);
                v[i] = INTERESTING_BYTES[rng.gen_range(0..INTERESTING_BYTES.len())];
            }
            2 => {
                let i = rng.gen_range(0..n);
                let len = rng.gen_range(1..=16.min(n - i));
                v.drain(i..i + len);
            }
            3 => {
                let i = rng.gen_range(0..n);
                let len = rng.gen_range(1..=64.min(n - i));
                let chunk = v[i..i + len].to_vec();
                let at = rng.gen_range(0..=v.len());
                v.splice(at..at, chunk);
            }
            4 => v.truncate(rng.gen_range(0..n)),
            5 => {
                // Replace one number (a run of digits and signs) by an interesting one.
                let digits: Vec<usize> = (0..n).filter(|&i| v[i].is_ascii_digit()).collect();
                if let Some(&i) = digits.get(rng.gen_range(0..digits.len().max(1))) {
                    let is_num = |c: u8| c.is_ascii_digit() || b".-+eE".contains(&c);
                    let (mut a, mut b) = (i, i);
                    while a > 0 && is_num(v[a - 1]) {
                        a -= 1;
                    }
                    while b < n && is_num(v[b]) {
                        b += 1;
                    }
                    let num = INTERESTING_NUMBERS[rng.gen_range(0..INTERESTING_NUMBERS.len())];
                    v.splice(a..b, num.bytes());
                }
            }
            6 => {
                if let Some(other) = others.get(rng.gen_range(0..others.len().max(1))) {
                    if !other.is_empty() {
                        let cut = rng.gen_range(0..n);
                        let from = rng.gen_range(0..other.len());
                        v.truncate(cut);
                        v.extend_from_slice(&other[from..]);
                    }
                }
            }
            _ => {
                // Swap two bytes far apart (reorders structure).
                let (i, j) = (rng.gen_range(0..n), rng.gen_range(0..n));
                v.swap(i, j);
            }
        }
    }
    v
}

/// A reader under test: writes nothing, reads the file at the path it is given.
type Reader = Box<dyn Fn(&Path) -> ReadResult + Send + Sync>;

/// What a reader under test returns: its own error, whatever crate it comes from.
type ReadResult = std::result::Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// An error and its sources on one line, `outer: inner: …`.
fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut s = e.to_string();
    let mut source = e.source();
    while let Some(inner) = source {
        s += &format!(": {inner}");
        source = inner.source();
    }
    s
}

/// One target: its seed files' bytes, the file name the mutated input is written to
/// (inside its own folder, for readers that take a folder) and the reader.
struct Target {
    name: &'static str,
    seeds: Vec<Vec<u8>>,
    file: &'static str,
    /// Files copied unchanged beside the mutated one (a checkpoint's other files).
    companions: Vec<(String, Vec<u8>)>,
    reader: Reader,
}

/// A seed file of this source tree (`rel` from the repository root).
fn repo_file(rel: &str) -> Result<Vec<u8>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel);
    read_file(&path)
}

fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|source| LabError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|source| LabError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The first `k` problems of each scenario of the shipped MotionBenchMaker file (a
/// small seed).
fn mbm_seed(k: usize) -> Result<Vec<u8>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/assets/mbm/panda_mbm.json.gz");
    let mut v: serde_json::Value = serde_json::from_str(&ambient_scenes::io::read_text(&path)?)?;
    if let Some(scenarios) = v["problems"].as_object_mut() {
        for (_, list) in scenarios.iter_mut() {
            if let Some(a) = list.as_array_mut() {
                a.truncate(k);
            }
        }
    }
    Ok(serde_json::to_vec_pretty(&v)?)
}

/// A small evaluation plans file as `ambient eval` writes it (2 maze queries, 3
/// candidates of 8 waypoints): the viewer's reader is fed mutations of it.
fn eval_plans_seed() -> Result<Vec<u8>> {
    use safetensors::tensor::TensorView;
    use safetensors::Dtype;
    let (q, n, l, d) = (2usize, 3usize, 8usize, 2usize);
    let plans: Vec<f32> = (0..q * n * l * d)
        .map(|i| 0.5 + 4.0 * ((i / d) % l) as f32 / (l - 1) as f32)
        .collect();
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let i64s = |v: &[i64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let tensors: Vec<(&str, Dtype, Vec<usize>, Vec<u8>)> = vec![
        ("starts", Dtype::F32, vec![q, d], f32s(&vec![0.5; q * d])),
        ("goals", Dtype::F32, vec![q, d], f32s(&vec![4.5; q * d])),
        ("plans", Dtype::F32, vec![q, n, l, d], f32s(&plans)),
        (
            "lengths",
            Dtype::I64,
            vec![q, n],
            i64s(&vec![l as i64; q * n]),
        ),
        ("selected", Dtype::I64, vec![q], i64s(&[0, 2])),
    ];
    let views: Vec<(&str, TensorView)> = tensors
        .iter()
        .map(|(name, dt, shape, bytes)| {
            TensorView::new(*dt, shape.clone(), bytes).map(|v| (*name, v))
        })
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| LabError::Mismatch(format!("the eval-plans seed: {e}")))?;
    safetensors::serialize(views, &None)
        .map_err(|e| LabError::Mismatch(format!("the eval-plans seed: {e}")))
}

fn targets(a: &FuzzConfig) -> Result<Vec<Target>> {
    use ambient_eval::harness::{read_config, RunConfig, SweepConfig};
    use ambient_scenes::arm::files::QueryFile;
    use ambient_scenes::arm::queries::{sample_queries, ArmQueryConfig};

    let shelf = ArmScene::default_shelf();
    let cfg = ArmQueryConfig::default();
    let queries = QueryFile::new(
        &shelf,
        0,
        cfg.clone(),
        2,
        sample_queries(&shelf, 2, 0, &cfg),
    );
    let urdf_model = urdf_rs::read_from_string(PANDA_URDF)
        .map_err(|e| LabError::Mismatch(format!("the embedded Panda URDF: {e}")))?;
    let mut t = vec![
        Target {
            name: "maze-scene",
            seeds: vec![repo_file("scenes/assets/maze-seed0.json")?],
            file: "maze.json",
            companions: vec![],
            reader: Box::new(|p| Maze::load(p).map(drop).map_err(Into::into)),
        },
        Target {
            name: "arm-scene",
            seeds: vec![repo_file("scenes/assets/shelf-seed0.json")?],
            file: "shelf.json",
            companions: vec![],
            reader: Box::new(|p| ArmScene::load(p).map(drop).map_err(Into::into)),
        },
        Target {
            name: "urdf",
            seeds: vec![PANDA_URDF.as_bytes().to_vec()],
            file: "panda.urdf",
            companions: vec![],
            reader: Box::new(|p| {
                let text = ambient_scenes::io::read_text(p)?;
                Robot::from_urdf_srdf(
                    &text,
                    p,
                    PANDA_SRDF,
                    Path::new("panda.srdf"),
                    PANDA_END_EFFECTOR,
                )
                .map(drop)
                .map_err(Into::into)
            }),
        },
        Target {
            name: "srdf",
            seeds: vec![PANDA_SRDF.as_bytes().to_vec()],
            file: "panda.srdf",
            companions: vec![],
            // The URDF is parsed once: each input then costs the SRDF's parse and the
            // robot's checks, not the URDF's XML.
            reader: Box::new(move |p| {
                let text = ambient_scenes::io::read_text(p)?;
                Robot::from_urdf_model(
                    &urdf_model,
                    Path::new("panda.urdf"),
                    &text,
                    p,
                    PANDA_END_EFFECTOR,
                )
                .map(drop)
                .map_err(Into::into)
            }),
        },
        Target {
            name: "mbm-problems",
            seeds: vec![mbm_seed(3)?],
            file: "problems.json",
            companions: vec![],
            reader: Box::new(|p| {
                ambient_scenes::arm::mbm::load_problems(
                    p,
                    ambient_scenes::arm::mbm::CylinderModel::Vamp,
                )
                .map(drop)
                .map_err(Into::into)
            }),
        },
        Target {
            name: "query-file",
            seeds: vec![serde_json::to_vec_pretty(&queries)?],
            file: "queries.json",
            companions: vec![],
            reader: Box::new(move |p| QueryFile::load(p, &shelf).map(drop).map_err(Into::into)),
        },
        Target {
            name: "run-config",
            seeds: vec![
                repo_file("configs/maze_ambient.toml")?,
                repo_file("configs/shelf_ambient.toml")?,
            ],
            file: "run.toml",
            companions: vec![],
            reader: Box::new(|p| read_config::<RunConfig>(p).map(drop).map_err(Into::into)),
        },
        Target {
            name: "sweep-config",
            seeds: vec![
                repo_file("configs/maze_sweep.toml")?,
                repo_file("configs/shelf_sweep.toml")?,
            ],
            file: "sweep.toml",
            companions: vec![],
            reader: Box::new(|p| read_config::<SweepConfig>(p).map(drop).map_err(Into::into)),
        },
    ];
    let maze = ambient_viewer::view::ViewScene::Maze(Box::new(Maze::default_maze()));
    t.push(Target {
        name: "eval-plans",
        seeds: vec![eval_plans_seed()?],
        file: "plans.safetensors",
        companions: vec![],
        reader: Box::new(move |p| {
            ambient_viewer::plans::read_eval_plans(p, &maze, 1, true)
                .and_then(|q| ambient_viewer::view::check_query(&maze, &q))
                .map_err(Into::into)
        }),
    });
    if let Some(dir) = &a.dataset {
        let manifest = read_file(&dir.join("manifest.json"))?;
        let m = ambient_datasets::Manifest::load(&dir.join("manifest.json"))?;
        let shard = m
            .shards
            .first()
            .ok_or_else(|| LabError::Config(format!("--dataset {}: no shards", dir.display())))?;
        let shard_bytes = read_file(&dir.join(&shard.file))?;
        let (h, d) = (m.horizon, m.dof);
        t.push(Target {
            name: "manifest",
            seeds: vec![manifest],
            file: "manifest.json",
            companions: vec![],
            reader: Box::new(|p| {
                ambient_datasets::Manifest::load(p)
                    .map(drop)
                    .map_err(Into::into)
            }),
        });
        t.push(Target {
            name: "shard",
            seeds: vec![shard_bytes],
            file: "shard.safetensors",
            companions: vec![],
            reader: Box::new(move |p| {
                ambient_datasets::shard::ShardData::read(p, h, d)
                    .map(drop)
                    .map_err(Into::into)
            }),
        });
    }
    if let Some(dir) = &a.checkpoint {
        let dir = ambient_nmp::trainer::Trainer::locate(dir);
        let read = |f: &str| read_file(&dir.join(f));
        let (json, model, ema) = (
            read("checkpoint.json")?,
            read("model.safetensors")?,
            read("ema.safetensors")?,
        );
        let load = |p: &Path| -> ReadResult {
            let dir = p.parent().expect("inside its folder");
            ambient_nmp::trainer::Trainer::load_for_sampling(dir, tch::Device::Cpu)
                .map(drop)
                .map_err(Into::into)
        };
        t.push(Target {
            name: "checkpoint-json",
            seeds: vec![json.clone()],
            file: "checkpoint.json",
            companions: vec![
                ("model.safetensors".into(), model.clone()),
                ("ema.safetensors".into(), ema.clone()),
            ],
            reader: Box::new(load),
        });
        // The weights a planner samples with: the EMA file (a sampling-only load never
        // reads model.safetensors).
        t.push(Target {
            name: "checkpoint-weights",
            seeds: vec![ema],
            file: "ema.safetensors",
            companions: vec![
                ("checkpoint.json".into(), json),
                ("model.safetensors".into(), model),
            ],
            reader: Box::new(load),
        });
    }
    if !a.targets.is_empty() {
        for name in &a.targets {
            if !t.iter().any(|x| x.name == name) {
                return Err(LabError::Config(format!(
                    "--targets: unknown or seedless target {name:?} (have: {}; manifest and shard need --dataset, checkpoint-* need --checkpoint)",
                    t.iter().map(|x| x.name).collect::<Vec<_>>().join(", ")
                )));
            }
        }
        t.retain(|x| a.targets.iter().any(|n| n == x.name));
    }
    Ok(t)
}

/// A clear rejection: one line that names the file read.
fn clear(message: &str, file: &str) -> bool {
    !message.trim().is_empty() && !message.contains('\n') && message.contains(file)
}

fn fuzz_target(
    t: &Target,
    a: &FuzzConfig,
    work: &Path,
    keep: Option<&Path>,
) -> Result<TargetReport> {
    let dir = work.join(t.name);
    std::fs::create_dir_all(&dir).map_err(|source| LabError::Io {
        path: dir.clone(),
        source,
    })?;
    for (name, bytes) in &t.companions {
        write_file(&dir.join(name), bytes)?;
    }
    let path = dir.join(t.file);
    // The seed itself must be accepted, or the target tests nothing.
    write_file(&path, &t.seeds[0])?;
    (t.reader)(&path).map_err(|e| {
        LabError::Mismatch(format!(
            "target {}: its seed is rejected: {}",
            t.name,
            chain(e.as_ref())
        ))
    })?;
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed ^ fxhash(t.name));
    let mut r = TargetReport {
        target: t.name.into(),
        ..TargetReport::default()
    };
    let started = Instant::now();
    for k in 0..a.inputs {
        let seed = &t.seeds[rng.gen_range(0..t.seeds.len())];
        let input = mutate(seed, &t.seeds, &mut rng);
        write_file(&path, &input)?;
        r.inputs += 1;
        match catch_unwind(AssertUnwindSafe(|| (t.reader)(&path))) {
            Ok(Ok(())) => r.accepted += 1,
            Ok(Err(e)) => {
                let msg = chain(e.as_ref());
                if clear(&msg, t.file) {
                    r.rejected_clearly += 1;
                } else {
                    r.rejected_unclearly += 1;
                    if r.unclear_examples.len() < 3 {
                        r.unclear_examples.push(msg);
                        if let Some(k_dir) = keep {
                            write_file(
                                &k_dir.join(format!("unclear-{}-{k}-{}", t.name, t.file)),
                                &input,
                            )?;
                        }
                    }
                }
            }
            Err(_) => {
                r.panics += 1;
                if let Some(k_dir) = keep {
                    if r.panics <= 3 {
                        write_file(
                            &k_dir.join(format!("panic-{}-{k}-{}", t.name, t.file)),
                            &input,
                        )?;
                    }
                }
            }
        }
    }
    r.seconds = started.elapsed().as_secs_f64();
    r.inputs_per_second = r.inputs as f64 / r.seconds.max(1e-9);
    Ok(r)
}

/// A stable per-target stream offset (FNV-1a).
fn fxhash(s: &str) -> u64 {
    s.bytes().fold(0xcbf29ce484222325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

/// Fuzzes every target of `config`; `on_target` gets each target's figures as it
/// finishes (from the thread that fuzzed it). The report is returned whatever it counts:
/// [`FuzzReport::failures`] says whether a reader panicked or erred unclearly.
pub fn run(config: &FuzzConfig, on_target: &(dyn Fn(&TargetReport) + Sync)) -> Result<FuzzReport> {
    let a = config;
    if a.jobs == 0 {
        return Err(LabError::Config("--jobs: 0 (need at least 1)".into()));
    }
    let targets = targets(a)?;
    let work = tempfile::tempdir().map_err(|source| LabError::Io {
        path: std::env::temp_dir(),
        source,
    })?;
    if let Some(d) = &a.reproducers {
        std::fs::create_dir_all(d).map_err(|source| LabError::Io {
            path: d.clone(),
            source,
        })?;
    }
    let keep = a.reproducers.as_deref();
    // Panics are counted, not printed: silence the default hook while fuzzing.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    // libtorch's own threads would compete with the other targets' threads.
    tch::set_num_threads(1);
    // Threads take targets from one queue, the libtorch ones (the slowest per input)
    // first, so that no thread is left with a long target at the end. The report keeps
    // the targets' order.
    let mut order: Vec<usize> = (0..targets.len()).collect();
    order.sort_by_key(|&i| !targets[i].name.starts_with("checkpoint"));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut results: Vec<(usize, Result<TargetReport>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..a.jobs.min(targets.len()))
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(&i) = order.get(k) else { break done };
                        let result = fuzz_target(&targets[i], a, work.path(), keep);
                        if let Ok(r) = &result {
                            on_target(r);
                        }
                        done.push((i, result));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| {
                w.join()
                    .expect("a fuzzing thread panicked outside its reader")
            })
            .collect()
    });
    std::panic::set_hook(hook);
    results.sort_by_key(|(i, _)| *i);
    let reports = results
        .into_iter()
        .map(|(_, r)| r)
        .collect::<Result<Vec<_>>>()?;
    Ok(FuzzReport {
        inputs_per_target: a.inputs,
        seed: a.seed,
        jobs: a.jobs,
        targets: reports,
    })
}
