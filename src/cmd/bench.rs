//! `ambient bench rrt`: native RRT against OMPL's RRT on the same maze queries, with
//! the same validity checker and range, single-threaded, in one run.

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use rand::SeedableRng;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use ambient_planners::bridge::ompl::{
    maze_checkers, MotionCheck, OmplConfig, OmplPlanner, OmplPlannerKind,
};
use ambient_planners::prelude::*;
use ambient_scenes::{Maze, QuerySampler, SamplerConfig};

#[derive(Subcommand)]
pub enum BenchCommand {
    /// Native vs OMPL RRT per-query time on maze queries.
    Rrt(RrtBenchArgs),
    /// Nearest-neighbour search: k-d tree vs linear scan, as RRT uses it.
    Nearest(NearestBenchArgs),
    /// The diffusion planner: training step and DDIM sampling, Rust vs PyTorch.
    Nmp(NmpBenchArgs),
    /// Arm collision checks per second on MotionBenchMaker scenes, f64 and batched.
    ArmCollision(ArmCollisionBenchArgs),
    /// Native IK vs Drake IK per target class on a shelf scene.
    Ik(IkBenchArgs),
    /// An arm planner on every valid MotionBenchMaker problem, against VAMP's times.
    Mbm(super::mbm::MbmBenchArgs),
    /// Native trajectory optimisation vs Drake's KTO on the same shelf queries.
    Trajopt(super::bench_trajopt::TrajOptBenchArgs),
    /// Best-of-N planning latency of a trained planner: N plans for one query, checked
    /// and the best kept.
    BestOf(super::bench_best_of::BestOfBenchArgs),
    /// Native RRTConnect's iterations on the arm datasets' own queries, replayed: the
    /// figure its iteration cap is chosen from.
    ArmIterations(super::bench_iterations::ArmIterationsBenchArgs),
    /// Every file reader fed mutated valid files: panics and unclear errors counted.
    Fuzz(super::bench_fuzz::FuzzBenchArgs),
}

#[derive(Args)]
pub struct ArmCollisionBenchArgs {
    /// MotionBenchMaker problems file.
    #[arg(long, default_value = "scenes/assets/mbm/panda_mbm.json")]
    problems: PathBuf,
    /// Cylinder model of the scenes.
    #[arg(long, default_value = "vamp", value_parser = ["exact", "capsule", "vamp"])]
    cylinders: String,
    /// Uniform random configurations per scene.
    #[arg(long, default_value_t = 2000)]
    per_scene: usize,
    /// Timed passes per path (median reported).
    #[arg(long, default_value_t = 7)]
    repeats: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the figures as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Args)]
pub struct IkBenchArgs {
    /// Arm scene; omitted, the shipped default shelf scene.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Targets per class.
    #[arg(long, default_value_t = 25)]
    per_class: usize,
    #[arg(long, default_value_t = 3)]
    seed: u64,
    /// Native IK only (no Drake worker): for tuning the native solver.
    #[arg(long)]
    native_only: bool,
    /// Write the figures as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Args)]
pub struct NmpBenchArgs {
    /// Run file (or sweep file) whose `[train.model]` is benchmarked.
    #[arg(long, default_value = "configs/maze_ambient.toml")]
    config: PathBuf,
    /// Waypoints per plan.
    #[arg(long, default_value_t = 64)]
    horizon: i64,
    #[arg(long, default_value_t = 256)]
    batch: i64,
    /// Plans sampled per DDIM run.
    #[arg(long, default_value_t = 100)]
    samples: i64,
    #[arg(long, default_value_t = 10)]
    ddim_steps: usize,
    /// Timed repetitions (median reported).
    #[arg(long, default_value_t = 10)]
    repeats: usize,
    /// Instead of the PyTorch comparison: K runs of the config trained together as one
    /// member-batched network against one trained alone (the config's batch size and
    /// policy; `--horizon` is the data's waypoints per plan).
    #[arg(long)]
    members: Option<usize>,
    /// With `--members`: write the figures as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// With `--members`: libtorch's intra-op threads (the machine's 2 cores by default).
    #[arg(long, default_value_t = 2)]
    threads: i32,
    /// With `--members`: where to train and sample (`cpu`, `cuda`, `cuda:N`).
    #[arg(long, default_value = "cpu")]
    device: String,
}

#[derive(Args)]
pub struct NearestBenchArgs {
    /// Queries per tree size.
    #[arg(long, default_value_t = 20_000)]
    queries: usize,
}

#[derive(Args)]
pub struct RrtBenchArgs {
    /// Number of queries.
    #[arg(long, default_value_t = 1000)]
    queries: u64,
    /// RRT range (m), the D_q default.
    #[arg(long, default_value_t = 0.3)]
    range: f64,
    /// Resolution of the discrete motion checks (m).
    #[arg(long, default_value_t = 0.01)]
    resolution: f64,
    /// Query seed.
    #[arg(long, default_value_t = 2026)]
    seed: u64,
    /// Write the figures as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Serialize)]
struct Row {
    motion_check: &'static str,
    planner: &'static str,
    solved: usize,
    median_ms: f64,
    p90_ms: f64,
    mean_checks: f64,
}

#[derive(Serialize)]
struct Report {
    command: String,
    queries: u64,
    range_m: f64,
    resolution_m: f64,
    rows: Vec<Row>,
    /// OMPL median / native median, per motion check: OMPL's `solve()` alone, and the
    /// whole call from Rust (reseed, planner set-up, solve, path read-back).
    ratios: Vec<(String, f64)>,
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() as f64 - 1.0) * p).round() as usize]
}

fn row(motion_check: &'static str, planner: &'static str, mut t: Vec<f64>, checks: f64) -> Row {
    let n = t.len();
    Row {
        motion_check,
        planner,
        solved: n,
        median_ms: percentile(&mut t, 0.5) * 1e3,
        p90_ms: percentile(&mut t, 0.9) * 1e3,
        mean_checks: checks / n.max(1) as f64,
    }
}

struct Counting<'a, C> {
    inner: &'a C,
    calls: std::sync::atomic::AtomicU64,
}

impl<C: StateValidityChecker<2>> StateValidityChecker<2> for Counting<'_, C> {
    fn is_valid(&self, q: &[f64; 2]) -> bool {
        self.calls
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.inner.is_valid(q)
    }
}

impl<C: MotionValidator<2>> MotionValidator<2> for Counting<'_, C> {
    fn check_motion(&self, a: &[f64; 2], b: &[f64; 2]) -> bool {
        self.calls
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.inner.check_motion(a, b)
    }
}

fn arm_collision(a: ArmCollisionBenchArgs) -> Result<()> {
    use ambient_scenes::arm::mbm::{load_problems, CylinderModel};
    let model = CylinderModel::parse(&a.cylinders).expect("clap checks the value");
    let scenes: Vec<_> = load_problems(&a.problems, model)?
        .into_iter()
        .filter(|p| p.valid)
        .map(|p| p.scene)
        .collect();
    let r =
        ambient_scenes::arm::bench::collision_throughput(&scenes, a.per_scene, a.seed, a.repeats);
    println!(
        "{} scenes x {} configurations ({:.1} % free), one core, AVX2 {}",
        scenes.len(),
        a.per_scene,
        100.0 * r.free_fraction,
        r.avx2
    );
    println!("| path | configs/s |\n|---|---:|");
    for (name, v) in [
        ("f64 reference, one at a time", r.scalar_f64_per_s),
        ("batched, one per block", r.batched_single_per_s),
        ("batched, blocks of 8, label per lane", r.batched_each_per_s),
        ("batched, blocks of 8, any-collides", r.batched_any_per_s),
    ] {
        println!("| {name} | {:.2} M |", v / 1e6);
    }
    if let Some(out) = &a.out {
        super::ensure_parent(out)?;
        ambient_scenes::arm::files::write_json_atomic(out, &r)?;
    }
    Ok(())
}

fn ik(a: IkBenchArgs) -> Result<()> {
    use ambient_planners::bridge::drake_arm::DrakeIkConfig;
    use ambient_planners::bridge::pool::{PoolConfig, WorkerCommand, WorkerPool};
    use ambient_planners::bridge::protocol::{WorkerInit, WorkerRequest};
    use ambient_scenes::arm::{bench, ik::IkConfig, ArmScene, TargetClass};
    let scene = match &a.scene {
        Some(p) => ArmScene::load(p)?,
        None => ArmScene::default_shelf(),
    };
    let targets = bench::ik_targets(&scene, a.per_class, a.seed);
    let (native, _) = bench::native_ik(&scene, &targets, &IkConfig::default(), a.seed);
    if a.native_only {
        println!("| class | targets | native solved | native ms/solved | median ms |\n|---|---:|---:|---:|---:|");
        for n in &native {
            println!(
                "| {} | {} | {} | {:.2} | {:.2} |",
                n.class.name(),
                n.targets,
                n.solved,
                n.ms_per_solved,
                n.median_ms
            );
        }
        if let Some(out) = &a.out {
            super::ensure_parent(out)?;
            ambient_scenes::arm::files::write_json_atomic(out, &native)?;
        }
        return Ok(());
    }
    // Drake runs in a worker process (one, for a single-core comparison), so that a
    // solver abort fails one target rather than the benchmark.
    let cfg = DrakeIkConfig::default();
    let init = WorkerInit::DrakeIk {
        scene: Box::new(scene.spec().clone()),
        config: cfg.clone(),
        clearance: scene.clearance(),
    };
    let pool = WorkerPool::new(
        WorkerCommand::current_exe(&["bridge-worker"])?,
        &init,
        PoolConfig {
            workers: 1,
            ..PoolConfig::default()
        },
    );
    let jobs: Vec<WorkerRequest> = targets
        .iter()
        .enumerate()
        .map(|(k, (_, p))| WorkerRequest::ik_target(k as u64, *p, k as u32))
        .collect();
    let answers = pool.run(&jobs, &|| {})?;
    // Per class: (targets, solved and verified by our checker, total ms).
    let mut rows: Vec<(usize, usize, f64)> = vec![(0, 0, 0.0); 4];
    for ((class, p), answer) in targets.iter().zip(&answers) {
        let c = TargetClass::ALL
            .iter()
            .position(|x| x == class)
            .expect("a class");
        rows[c].0 += 1;
        // A worker failure (a crash, a timeout) counts as unsolved.
        let Ok(solved) = answer else { continue };
        rows[c].2 += solved.solve_time_s * 1e3;
        let Some(q) = solved.path.first() else {
            continue;
        };
        let e = scene.robot().end_effector_position(scene.base(), q);
        let err = (0..3).map(|i| (e[i] - p[i]).powi(2)).sum::<f64>().sqrt();
        if err <= 1e-3 && scene.checker().signed_distance(q) >= scene.clearance() - 1e-6 {
            rows[c].1 += 1;
        }
    }
    println!("| class | targets | native solved | Drake solved | native ms/solved | Drake ms/solved | ratio |");
    println!("|---|---:|---:|---:|---:|---:|---:|");
    let mut json = Vec::new();
    for n in &native {
        let c = TargetClass::ALL
            .iter()
            .position(|x| *x == n.class)
            .expect("a class");
        let (targets, solved, total) = &rows[c];
        let drake_ms = if *solved > 0 {
            total / *solved as f64
        } else {
            f64::INFINITY
        };
        println!(
            "| {} | {} | {} | {} | {:.2} | {:.2} | {:.0}x |",
            n.class.name(),
            targets,
            n.solved,
            solved,
            n.ms_per_solved,
            drake_ms,
            drake_ms / n.ms_per_solved
        );
        json.push(serde_json::json!({
            "class": n.class.name(), "targets": targets,
            "native_solved": n.solved, "drake_solved": solved,
            "native_ms_per_solved": n.ms_per_solved, "drake_ms_per_solved": drake_ms,
            "native_median_ms": n.median_ms,
        }));
    }
    if let Some(out) = &a.out {
        super::ensure_parent(out)?;
        ambient_scenes::arm::files::write_json_atomic(out, &json)?;
    }
    Ok(())
}

pub fn run(c: BenchCommand) -> Result<()> {
    match c {
        BenchCommand::Rrt(a) => rrt(a),
        BenchCommand::Nearest(a) => nearest(a),
        BenchCommand::Nmp(a) => nmp(a),
        BenchCommand::ArmCollision(a) => arm_collision(a),
        BenchCommand::Ik(a) => ik(a),
        BenchCommand::Mbm(a) => super::mbm::run(a),
        BenchCommand::Trajopt(a) => super::bench_trajopt::run(a),
        BenchCommand::BestOf(a) => super::bench_best_of::run(a),
        BenchCommand::ArmIterations(a) => super::bench_iterations::run(a),
        BenchCommand::Fuzz(a) => super::bench_fuzz::run(a),
    }
}

/// Trees of uniform random 2-D and 7-D points, queried at uniform random points (RRT's
/// query pattern: samples fall anywhere, often far from the tree's nodes).
fn nearest(a: NearestBenchArgs) -> Result<()> {
    use ambient_planners::nearest::{KdTree, LinearNearest};
    use rand::Rng;
    fn run_dim<const D: usize>(queries: usize) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for (spread, n) in [0.3, 1.0]
            .into_iter()
            .flat_map(|s| [100usize, 1_000, 10_000].map(|n| (s, n)))
        {
            let (mut kd, mut lin) = (KdTree::<D>::new(), LinearNearest::<D>::new());
            for _ in 0..n {
                // Points in [0, spread]^D (0.3: a young tree in one corner), queries
                // anywhere in the unit box.
                let p: [f64; D] = std::array::from_fn(|_| rng.gen_range(0.0..spread));
                kd.push(p);
                lin.push(p);
            }
            let qs: Vec<[f64; D]> = (0..queries)
                .map(|_| std::array::from_fn(|_| rng.gen_range(0.0..1.0)))
                .collect();
            let time = |f: &dyn Fn(&[f64; D]) -> Option<usize>| {
                let t0 = Instant::now();
                let mut acc = 0usize;
                for q in &qs {
                    acc = acc.wrapping_add(std::hint::black_box(f(q)).unwrap_or(0));
                }
                (t0.elapsed().as_secs_f64() / qs.len() as f64 * 1e9, acc)
            };
            let (tk, ak) = time(&|q| kd.nearest(q));
            let (tl, al) = time(&|q| lin.nearest(q));
            assert_eq!(ak, al, "both structures find the same neighbours");
            println!(
                "| {D} | {spread} | {n} | {tk:.0} | {tl:.0} | {:.1}x |",
                tl / tk
            );
        }
    }
    println!("| dim | spread | points | k-d tree ns/query | linear ns/query | speed-up |");
    println!("|---|---|---|---|---|---|");
    run_dim::<2>(a.queries);
    run_dim::<7>(a.queries);
    Ok(())
}

fn median_time(repeats: usize, mut f: impl FnMut()) -> f64 {
    f(); // warm-up
    let mut t: Vec<f64> = (0..repeats)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    percentile(&mut t, 0.5)
}

/// The same U-Net, batch and optimiser in Rust (tch) and in the PyTorch reference,
/// 2 threads each, run back to back.
fn nmp(a: NmpBenchArgs) -> Result<()> {
    use ambient_nmp::diffusion::{Diffusion, Prediction, Sampler};
    use ambient_nmp::schedule::NoiseSchedule;
    use ambient_nmp::train::{AdamW, OptimConfig};
    use ambient_nmp::unet::ConditionalUnet1D;
    use tch::{nn, Device, Kind, Tensor};

    // A run file's [train], or a sweep file's shared one.
    let train: ambient_nmp::trainer::TrainConfig = match super::read_config::<
        ambient_eval::harness::RunConfig,
    >(&a.config)
    {
        Ok(run) => run.train,
        Err(run_err) => match super::read_config::<ambient_eval::harness::SweepConfig>(&a.config) {
            Ok(sweep) => sweep.train,
            Err(_) => return Err(run_err),
        },
    };
    if let Some(members) = a.members {
        let command = std::env::args().collect::<Vec<_>>().join(" ");
        let settings = super::bench_members::MembersSettings {
            members,
            repeats: a.repeats,
            samples: a.samples as usize,
            threads: a.threads,
            device: super::train::device(&a.device)?,
        };
        let r = super::bench_members::run(&train, a.horizon as usize, &settings, command)?;
        println!(
            "{} members, batch {} each, {} parameters each, {} threads, {}: together {:.4} s/step (mean {:.4}), one alone {:.4} s/step (mean {:.4}): {:.2}x the throughput of separate runs",
            r.members, r.batch_size, r.parameters_per_member, r.threads, r.device, r.together_s_per_step, r.together_mean_s_per_step, r.separate_s_per_step, r.separate_mean_s_per_step, r.speedup
        );
        if r.sampling_together_s.is_finite() {
            println!(
                "sampling {} plans from each member: together {:.4} s, one alone {:.4} s: {:.2}x",
                r.sampling_plans, r.sampling_together_s, r.sampling_separate_s, r.sampling_speedup
            );
        }
        if let Some(out) = &a.out {
            super::ensure_parent(out)?;
            ambient_scenes::arm::files::write_json_atomic(out, &r)?;
        }
        return Ok(());
    }
    if a.out.is_some() {
        anyhow::bail!("--out: only with --members (the PyTorch comparison prints a table)");
    }
    let cfg = train.model;
    tch::set_num_threads(2);
    tch::manual_seed(0);
    let vs = nn::VarStore::new(Device::Cpu);
    let dof = cfg.dof;
    let net = ConditionalUnet1D::new(&vs.root(), &cfg, 2 * dof);
    let params = vs.trainable_variables();
    let n_params: i64 = params.iter().map(|p| p.numel() as i64).sum();
    let mut opt = AdamW::new(&params);
    let oc = OptimConfig::default();
    let x = Tensor::randn([a.batch, dof, a.horizon], (Kind::Float, Device::Cpu));
    let t = Tensor::randint(100, [a.batch], (Kind::Int64, Device::Cpu));
    let c = Tensor::randn([a.batch, 2 * dof], (Kind::Float, Device::Cpu));
    let target = Tensor::randn([a.batch, dof, a.horizon], (Kind::Float, Device::Cpu));
    let rust_train = median_time(a.repeats, || {
        for p in &params {
            let mut g = p.grad();
            if g.defined() {
                let _ = g.zero_();
            }
        }
        let loss = net
            .forward(&x, &t, &c)
            .mse_loss(&target, tch::Reduction::Mean);
        loss.backward();
        opt.step(&params, 1e-4, &oc);
    });
    let diffusion = Diffusion {
        schedule: NoiseSchedule::squaredcos_cap_v2(100),
        prediction: Prediction::Epsilon,
        clip_sample: true,
    };
    let cs = Tensor::randn([a.samples, 2 * dof], (Kind::Float, Device::Cpu));
    let denoiser = |xt: &Tensor, tt: &Tensor| net.forward(xt, tt, &cs);
    let rust_ddim = median_time(a.repeats, || {
        let x_t = Tensor::randn([a.samples, dof, a.horizon], (Kind::Float, Device::Cpu));
        let _ = diffusion.sample(&denoiser, x_t, Sampler::ddim(a.ddim_steps));
    });

    let dir = std::env::temp_dir().join(format!("ambient-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let cfg_path = dir.join("unet.json");
    std::fs::write(&cfg_path, serde_json::to_string(&cfg)?)?;
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("python/ambient_ref/bench_unet.py");
    let out = std::process::Command::new(ambient_planners::python_env::venv_python())
        .arg(&script)
        .arg(&cfg_path)
        .args([a.horizon, a.batch, a.samples].map(|v| v.to_string()))
        .args([a.ddim_steps, a.repeats].map(|v| v.to_string()))
        .output()
        .context("cannot run the PyTorch reference benchmark")?;
    std::fs::remove_dir_all(&dir).ok();
    if !out.status.success() {
        anyhow::bail!(
            "PyTorch benchmark failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let py: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    let (py_train, py_ddim) = (
        py["train_step_s"].as_f64().unwrap_or(f64::NAN),
        py["ddim_s"].as_f64().unwrap_or(f64::NAN),
    );
    println!(
        "model {:?}, {n_params} parameters, plans [{}, {dof}, {}], 2 threads, median of {}",
        cfg.down_dims, a.batch, a.horizon, a.repeats
    );
    println!("| measure | Rust (tch) | PyTorch | Rust / PyTorch |");
    println!("|---|---|---|---|");
    println!(
        "| training step, batch {} | {:.3} s | {:.3} s | {:.2}x |",
        a.batch,
        rust_train,
        py_train,
        rust_train / py_train
    );
    println!(
        "| DDIM, {} plans x {} steps | {:.3} s | {:.3} s | {:.2}x |",
        a.samples,
        a.ddim_steps,
        rust_ddim,
        py_ddim,
        rust_ddim / py_ddim
    );
    Ok(())
}

fn rrt(a: RrtBenchArgs) -> Result<()> {
    let maze = Arc::new(Maze::default_maze());
    let sampler = QuerySampler::new(&maze, SamplerConfig::default());
    let b = maze.bounds();
    let rrt = Rrt::new(RrtConfig {
        range: a.range,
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
            range: a.range,
            goal_bias: 0.05,
            motion_check: mode,
            resolution: a.resolution,
            time_limit_s: 10.0,
        };
        // The same Rust checker for both planners under each motion-check mode.
        let margin = if mode == MotionCheck::Exact {
            0.0
        } else {
            0.5 * a.resolution
        };
        let checker = MazeValidity::with_margin(&maze, margin);
        // Count calls into the checker as OMPL's bridge counts them: state checks
        // (inside discrete motion checks too) plus exact motion checks.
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
            resolution: a.resolution,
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
        let bar = indicatif::ProgressBar::new(2 * a.queries);
        // Queries this checker rejects (within the discrete margin of a wall) are skipped.
        let queries: Vec<_> = (0..a.queries)
            .map(|i| (i, sampler.query(a.seed, i)))
            .filter(|(_, q)| checker.is_valid(&q.start) && checker.is_valid(&q.goal))
            .collect();
        // One pass per planner, so neither runs on caches the other just evicted.
        for (i, q) in &queries {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(*i);
            let t0 = Instant::now();
            let r = rrt.solve(&si, q.start, q.goal, &Termination::default(), &mut rng);
            let dt = t0.elapsed().as_secs_f64();
            if r.is_ok() {
                tn.push(dt);
            }
            bar.inc(1);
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
            bar.inc(1);
        }
        bar.finish_and_clear();
        let native_checks =
            (counting_state.calls.into_inner() + counting_motion.calls.into_inner()) as f64;
        let rn = row(name, "native", tn, native_checks);
        let ro = row(name, "ompl solve()", to, ompl_checks as f64);
        let rt = row(name, "ompl via python", trip, ompl_checks as f64);
        ratios.push((format!("{name}, solve()"), ro.median_ms / rn.median_ms));
        ratios.push((format!("{name}, via python"), rt.median_ms / rn.median_ms));
        rows.extend([rn, ro, rt]);
    }
    let report = Report {
        command: std::env::args().collect::<Vec<_>>().join(" "),
        queries: a.queries,
        range_m: a.range,
        resolution_m: a.resolution,
        rows,
        ratios,
    };
    println!("| motion check | planner | solved | median ms/query | p90 ms/query | checks/query |");
    println!("|---|---|---|---|---|---|");
    for r in &report.rows {
        println!(
            "| {} | {} | {} | {:.4} | {:.4} | {:.0} |",
            r.motion_check, r.planner, r.solved, r.median_ms, r.p90_ms, r.mean_checks
        );
    }
    for (mode, ratio) in &report.ratios {
        println!("{mode}: OMPL / native median time = {ratio:.1}x");
    }
    if let Some(out) = &a.out {
        super::ensure_parent(out)?;
        ambient_datasets::atomic::write_atomic(
            out,
            (serde_json::to_string_pretty(&report)? + "\n").as_bytes(),
        )
        .with_context(|| format!("{}: cannot write", out.display()))?;
    }
    Ok(())
}
