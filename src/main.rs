//! `ambient`: scenes, planners and paired datasets for Ambient diffusion motion planning.
//!
//! Run `ambient --help` for the commands; README.md shows the main workflows.

use anyhow::Result;
use clap::{Parser, Subcommand};

mod cmd;

#[derive(Parser)]
#[command(
    name = "ambient",
    version,
    about = "Ambient diffusion motion-planning benchmark"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write a scene file.
    #[command(subcommand)]
    Scene(cmd::scene::SceneCommand),
    /// Collision flags and signed distances of arm configurations in an arm scene.
    Collide(cmd::collide::CollideArgs),
    /// Arm start/goal pairs by IK on targets in four classes.
    Queries(cmd::queries::QueriesArgs),
    /// Generate paired D_p / D_q datasets.
    #[command(subcommand)]
    Generate(cmd::generate::GenerateCommand),
    /// Inspect datasets.
    #[command(subcommand)]
    Dataset(cmd::dataset::DatasetCommand),
    /// Benchmarks recorded in docs/BENCHMARKS.md.
    #[command(subcommand)]
    Bench(cmd::bench::BenchCommand),
    /// Train a diffusion planner (filtering, co-training or Ambient).
    Train(cmd::train::TrainArgs),
    /// Distil a trained planner into a student that plans in 1 or 2 network calls.
    Distill(cmd::distill::DistillArgs),
    /// Train the t_min classifier and annotate a D_q dataset with sigma_tmin.
    Annotate(cmd::annotate::AnnotateArgs),
    /// Sample plans from a trained checkpoint.
    Plan(cmd::plan::PlanArgs),
    /// Plan one arm query with RRTConnect (native or OMPL), optionally simplified.
    PlanClassical(cmd::plan_classical::PlanClassicalArgs),
    /// The arm D_p pipeline on a query file: RRTConnect, shortcuts, trajectory optimisation.
    Trajopt(cmd::trajopt::TrajOptArgs),
    /// Train and evaluate a grid of recipes; write the table and the Pareto plot.
    Sweep(cmd::sweep::SweepArgs),
    /// Power spectral density of datasets' plans and its power-law slope.
    Psd(cmd::psd::PsdArgs),
    /// Success, smoothness and best-of-N of a checkpoint (or a dataset's own plans).
    Eval(cmd::eval::EvalArgs),
    /// Show a scene and its plans in meshcat: live on 127.0.0.1, or `--html` to one file.
    View(cmd::view::ViewArgs),
    /// The main job on small defaults: generate, summarise and plot a maze dataset.
    Demo(cmd::demo::DemoArgs),
    /// The torch this build links, whether its CUDA support loads, the CUDA devices.
    Info(cmd::info::InfoArgs),
    /// Serve OMPL/GCS queries on stdin/stdout (started by the dataset generator).
    #[command(hide = true)]
    BridgeWorker,
}

fn main() {
    if let Some("bridge-worker") = std::env::args().nth(1).as_deref() {
        std::process::exit(ambient_planners::bridge::worker::serve_stdio());
    }
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .init();
    if let Err(e) = run(Cli::parse()) {
        // One line, whatever a cause echoes from a bad file.
        eprintln!("error: {}", ambient_scenes::io::one_line(&format!("{e:#}")));
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Scene(c) => cmd::scene::run(c),
        Command::Generate(c) => cmd::generate::run(c),
        Command::Collide(a) => cmd::collide::run(a),
        Command::Queries(a) => cmd::queries::run(a),
        Command::Dataset(c) => cmd::dataset::run(c),
        Command::Bench(c) => cmd::bench::run(c),
        Command::Demo(a) => cmd::demo::run(a),
        Command::Train(a) => cmd::train::run(a),
        Command::Distill(a) => cmd::distill::run(a),
        Command::Plan(a) => cmd::plan::run(a),
        Command::PlanClassical(a) => cmd::plan_classical::run(a),
        Command::Trajopt(a) => cmd::trajopt::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::Psd(a) => cmd::psd::run(a),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::Annotate(a) => cmd::annotate::run(a),
        Command::View(a) => cmd::view::run(a),
        Command::Info(a) => cmd::info::run(a),
        Command::BridgeWorker => unreachable!("handled before argument parsing"),
    }
}
