//! `ambient bench …`: each benchmark's flags, handed to its `ambient_lab::bench`
//! function; the report is printed and, with `--out`, written as JSON.

use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;

use ambient_lab::bench::{ik, members, nearest, rrt, unet};
use ambient_planners::bridge::pool::WorkerCommand;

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
    #[arg(long, default_value = "scenes/assets/mbm/panda_mbm.json.gz")]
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
    /// Write the figures as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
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
        ambient_lab::write_json(out, &r)?;
    }
    Ok(())
}

fn ik(a: IkBenchArgs) -> Result<()> {
    let scene = super::load_arm_scene(a.scene.as_deref())?;
    let config = ik::IkBenchConfig {
        per_class: a.per_class,
        seed: a.seed,
    };
    if a.native_only {
        let rows = ik::run_native(&scene, &config);
        print!("{}", ik::native_markdown(&rows));
        if let Some(out) = &a.out {
            ambient_lab::write_json(out, &rows)?;
        }
        return Ok(());
    }
    let rows = ik::run(
        &scene,
        &config,
        WorkerCommand::current_exe(&["bridge-worker"])?,
    )?;
    print!("{}", ik::markdown(&rows));
    if let Some(out) = &a.out {
        ambient_lab::write_json(out, &rows)?;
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

fn nearest(a: NearestBenchArgs) -> Result<()> {
    let report = nearest::run(&nearest::NearestConfig {
        queries: a.queries,
        ..Default::default()
    });
    print!("{}", report.markdown());
    if let Some(out) = &a.out {
        ambient_lab::write_json(out, &report)?;
    }
    Ok(())
}

fn nmp(a: NmpBenchArgs) -> Result<()> {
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
    if let Some(count) = a.members {
        let settings = members::MembersSettings {
            members: count,
            repeats: a.repeats,
            samples: a.samples as usize,
            threads: a.threads,
            device: ambient_eval::harness::device(&a.device)?,
        };
        let r = members::run(
            &train,
            a.horizon as usize,
            &settings,
            ambient_lab::command_line(),
        )?;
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
            ambient_lab::write_json(out, &r)?;
        }
        return Ok(());
    }
    if a.out.is_some() {
        bail!("--out: only with --members (the PyTorch comparison prints a table)");
    }
    let report = unet::run(
        &train.model,
        &unet::UnetBenchConfig {
            horizon: a.horizon,
            batch: a.batch,
            samples: a.samples,
            ddim_steps: a.ddim_steps,
            repeats: a.repeats,
        },
        &ambient_planners::python_env::venv_python(),
    )?;
    print!("{}", report.markdown());
    Ok(())
}

fn rrt(a: RrtBenchArgs) -> Result<()> {
    let config = rrt::RrtBenchConfig {
        queries: a.queries,
        range: a.range,
        resolution: a.resolution,
        seed: a.seed,
    };
    let progress = indicatif::ProgressBar::new(4 * a.queries);
    let report = rrt::run(&config, &mut || progress.inc(1))?;
    progress.finish_and_clear();
    print!("{}", report.markdown());
    if let Some(out) = &a.out {
        ambient_lab::write_json(out, &report)?;
    }
    Ok(())
}
