//! `ambient demo`: the main job on embedded defaults — generate the paper-sized maze
//! dataset pair (50 GCS + 5,000 RRT plans), train data filtering, co-training and
//! Ambient with the shipped maze planner's network and optimiser at a demo budget,
//! evaluate each best-of-1 and best-of-N on the same held-out queries, and write the
//! reports and plots (about 7 minutes on 2 cores; its three runs train together); then
//! plan a few held-out arm queries with the shipped arm planner (`models/`), check them
//! and write each as a viewer HTML file (under a minute).

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

use ambient_datasets::plot::plot_datasets;
use ambient_datasets::Dataset;

use ambient_eval::harness::{
    evaluate_checkpoint, one_line, sweep, EvalConfig, Grid, RunConfig, SweepConfig, SweepContext,
};
use ambient_viewer::assets::ViewerFiles;
use ambient_viewer::html::write_html;
use ambient_viewer::plans::{resolve, PlanSource, ViewRequest};
use ambient_viewer::view::build_view;
use ambient_viewer::Style;

/// The paper's sweep file: the demo's data, evaluation and recipes.
const SWEEP_CONFIG: &str = include_str!("../../configs/maze_sweep.toml");
/// The held-out query stream of the arm part: the seed of the tables in
/// `models/README.md` and docs/RESULTS.md, so its queries are their first ones.
const ARM_EVAL_SEED: u64 = 1;
/// The shipped maze planner: the demo's network, optimiser and sampler.
const PLANNER_CONFIG: &str = include_str!("../../configs/maze_ambient.toml");

#[derive(Args)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(long, default_value = "runs/demo")]
    out: PathBuf,
    /// D_p samples (GCS).
    #[arg(long, default_value_t = 50)]
    dp: usize,
    /// D_q samples (OMPL RRT).
    #[arg(long, default_value_t = 5000)]
    dq: usize,
    /// Training steps per planner (the shipped maze planner trains 9,000: 58 % best of 1,
    /// 98.9 % best of 16 on 1,000 queries, docs/notebook/maze-open-loop.md).
    #[arg(long, default_value_t = 2500)]
    steps: usize,
    /// Held-out evaluation queries per planner.
    #[arg(long, default_value_t = 200)]
    queries: usize,
    /// Plans per query of the second evaluation (best of N, the paper's selection).
    #[arg(long, default_value_t = 16)]
    best_of: usize,
    /// The shipped arm planner of the arm part (a checkpoint folder).
    #[arg(long, default_value = "models/shelf-ambient")]
    arm_planner: PathBuf,
    /// Held-out arm queries planned, checked and drawn (0: no arm part).
    #[arg(long, default_value_t = 4)]
    arm_queries: usize,
    /// Plans sampled per arm query; the best is kept (the paper's selection).
    #[arg(long, default_value_t = 16)]
    arm_best_of: usize,
    #[arg(long, default_value = "cpu")]
    device: String,
}

/// The demo's sweep: the paper's settings at demo scale, three runs.
pub fn demo_config(a: &DemoArgs) -> Result<SweepConfig> {
    let mut cfg: SweepConfig =
        toml::from_str(SWEEP_CONFIG).context("configs/maze_sweep.toml (embedded)")?;
    let planner: RunConfig =
        toml::from_str(PLANNER_CONFIG).context("configs/maze_ambient.toml (embedded)")?;
    // Each run sets its own recipe; everything else is the shipped planner's.
    cfg.train = planner.train;
    cfg.out = a.out.clone();
    cfg.data.dp = a.dp;
    cfg.data.dq = a.dq;
    cfg.train.steps = a.steps;
    cfg.eval.queries = a.queries;
    cfg.grid = Grid {
        filter: true,
        cotrain_alpha: vec![0.019],
        ambient_sigma_tmin: vec![0.074],
        ablation_sigma_tmin: Vec::new(),
        ambient_annotated: false,
    };
    Ok(cfg)
}

pub fn run(a: DemoArgs) -> Result<()> {
    let cfg = demo_config(&a)?;
    let command = format!(
        "ambient demo --out {} --dp {} --dq {} --steps {} --queries {} --best-of {}",
        a.out.display(),
        a.dp,
        a.dq,
        a.steps,
        a.queries,
        a.best_of
    );
    let device = super::device(&a.device)?;
    let ctx = SweepContext {
        device,
        runtime: Some(super::runtime(None)?),
        command,
        reports: true,
    };
    let results = sweep(&cfg, &[], &ctx)?;
    // The same trained runs, best of N: a sweep that differs only in [eval] retrains
    // nothing.
    let mut best = cfg.clone();
    best.eval.best_of = a.best_of;
    best.eval.label = Some(format!("best-of-{}", a.best_of));
    let best_results = sweep(&best, &[], &ctx)?;
    let data = a.out.join("data");
    let dp = Dataset::open(&data.join("dp"))?;
    let dq = Dataset::open(&data.join("dq"))?;
    let svg = a.out.join("datasets.svg");
    plot_datasets(dp.maze()?, &[&dp, &dq], 20, &svg)?;
    println!(
        "\n{} held-out maze queries, {} training steps per planner (the paper-scale figures: docs/RESULTS.md):",
        a.queries, a.steps
    );
    println!(
        "  {:<22} {:>12} {:>12}",
        "planner",
        "best of 1",
        format!("best of {}", a.best_of)
    );
    for (one, many) in results.runs.iter().zip(&best_results.runs) {
        println!(
            "  {:<22} {:>10.1} % {:>10.1} %",
            one.name,
            100.0 * one.metrics.success_rate,
            100.0 * many.metrics.success_rate
        );
    }
    println!(
        "\ndemo finished in {:.0} s ({} planners).\n  reports: {}, {}\n  plots:  {}, {}, {}\n  per-planner plans: {}/runs/<name>/eval/plans.svg",
        results.wall_time_s + best_results.wall_time_s,
        results.runs.len(),
        a.out.join("results.md").display(),
        a.out.join(format!("results-best-of-{}.md", a.best_of)).display(),
        a.out.join("pareto.svg").display(),
        a.out.join("pareto.png").display(),
        svg.display(),
        a.out.display()
    );
    if a.arm_queries > 0 {
        arm_part(&a, device)?;
    }
    Ok(())
}

/// Plans `arm_queries` held-out shelf queries (seed 1, the tables' evaluation stream)
/// with the shipped arm planner, best of `arm_best_of`, certifies them by the paper's
/// rule (2 cm), and writes the report and one viewer page per query into `OUT/arm`.
fn arm_part(a: &DemoArgs, device: tch::Device) -> Result<()> {
    let env = ambient_eval::harness::environment_for(None, &a.arm_planner)?;
    let config = EvalConfig::held_out(
        &*env,
        a.arm_queries,
        a.arm_best_of,
        ARM_EVAL_SEED,
        env.default_criteria(),
    );
    let out = a.out.join("arm");
    let eval = out.join("eval");
    let report = evaluate_checkpoint(&a.arm_planner, &*env, &config, device, &eval)
        .with_context(|| format!("the demo's arm part ({})", a.arm_planner.display()))?;
    let files = ViewerFiles::from_venv()?;
    let mut pages = Vec::new();
    for query in 0..a.arm_queries {
        let request = ViewRequest {
            scene: None,
            source: PlanSource::Eval(eval.clone()),
            query,
            candidates: false,
        };
        let (scene, plans) = resolve(&request)?;
        let commands = build_view(&scene, plans.as_ref(), &Style::default())?;
        let page = out.join(format!("query-{query}.html"));
        let title = format!("ambient demo: arm query {query}");
        write_html(&commands, &files, &title, &page)?;
        pages.push(page);
    }
    println!(
        "\narm: {} held-out shelf queries, best of {} ({}):\n  {}\n  report: {}\n  in meshcat: {} … (open in a browser)",
        a.arm_queries,
        a.arm_best_of,
        a.arm_planner.display(),
        one_line(&report),
        eval.join("eval.json").display(),
        pages[0].display()
    );
    Ok(())
}
