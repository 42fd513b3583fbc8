//! `ambient bench mbm`: an arm planner on every valid MotionBenchMaker problem.

use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;

use ambient_planners::arm_plan::{ArmPlanConfig, ArmPlannerKind, CERTIFY_CLEARANCE};
use ambient_planners::mbm_bench::MbmBenchConfig;
use ambient_planners::rrt_connect::{RrtConnectConfig, StateSampler};
use ambient_planners::shortcut::SimplifyConfig;
use ambient_scenes::arm::files::QueryFile;
use ambient_scenes::arm::mbm::{load_problems, CylinderModel};
use ambient_scenes::arm::ArmScene;

#[derive(Args)]
pub struct MbmBenchArgs {
    /// MotionBenchMaker problems file; repeat it to plan several files' scenarios in one
    /// run (`scenes/assets/mbm/panda_mbm_unseen.json.gz` beside the default), so their
    /// ratios share the machine's state.
    #[arg(long, default_value = "scenes/assets/mbm/panda_mbm.json.gz")]
    problems: Vec<PathBuf>,
    /// Instead of `--problems`: an arm scene file (`ambient scene shelf --seed N`), one
    /// per `--queries` file, in the same order; each scene is one scenario.
    #[arg(long = "scene", requires = "queries")]
    scenes: Vec<PathBuf>,
    /// The query file (`ambient queries`) of each `--scene`.
    #[arg(long = "queries", requires = "scenes")]
    queries: Vec<PathBuf>,
    /// Cylinder model of the scenes (`vamp` matches VAMP's figures).
    #[arg(long, default_value = "vamp", value_parser = ["exact", "capsule", "vamp"])]
    cylinders: String,
    #[arg(long, default_value = "native-rrt-connect",
          value_parser = ["native-rrt-connect", "ompl-rrt-connect"])]
    planner: String,
    /// Native RRTConnect options: `vamp` (direct first try, balanced trees, dynamic
    /// domain) or `ompl` (OMPL's algorithm); both at range 1 rad.
    #[arg(long, default_value = "vamp", value_parser = ["vamp", "ompl"])]
    rrt_connect: String,
    /// Where native RRTConnect's samples come from: `halton` (the Halton sequence from
    /// its first point on every problem, as VAMP's recorded times were measured),
    /// `halton-shifted` (the sequence shifted by an offset drawn from the seed) or
    /// `uniform` (independent draws from the seed).
    #[arg(long, default_value = "halton", value_parser = clap::builder::PossibleValuesParser::new(StateSampler::NAMES))]
    sampler: String,
    /// Simplify each path (vertex reduction and shortcuts), timed separately.
    #[arg(long)]
    simplify: bool,
    /// Certify every motion continuously (conservative advancement, 0.1 mm clearance),
    /// planning once more at a quarter of the spacing if the first path fails; the
    /// certification is not in the reported times.
    #[arg(long)]
    certify: bool,
    /// Random shortcut attempts per path when simplifying.
    #[arg(long, default_value_t = SimplifyConfig::default().shortcut_attempts)]
    shortcut_attempts: usize,
    /// Stop shortcutting after this many failed attempts in a row.
    #[arg(long, default_value_t = SimplifyConfig::default().max_failures_in_row)]
    max_failures_in_row: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Timed passes over the problems (same seeds, same paths); each problem's times
    /// are its median over the passes.
    #[arg(long, default_value_t = 1)]
    repeats: usize,
    /// Per-problem time limit (s).
    #[arg(long, default_value_t = 10.0)]
    time_limit: f64,
    /// VAMP's per-problem times to compare with (omitted: the shipped truth file when
    /// it exists; `none` to skip).
    #[arg(long)]
    vamp_truth: Option<PathBuf>,
    /// Output JSON (docs/FORMATS.md, "MotionBenchMaker benchmark").
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: MbmBenchArgs) -> Result<()> {
    let model = CylinderModel::parse(&a.cylinders).expect("clap checks the value");
    let planner = ArmPlannerKind::parse(&a.planner).expect("clap checks the value");
    let sampler: StateSampler = a.sampler.parse()?;
    let problems = if a.scenes.is_empty() {
        let mut problems = Vec::new();
        for file in &a.problems {
            problems.extend(load_problems(file, model)?);
        }
        problems
    } else {
        if a.scenes.len() != a.queries.len() {
            bail!(
                "{} --scene files but {} --queries files: give one query file per scene",
                a.scenes.len(),
                a.queries.len()
            );
        }
        let mut problems = Vec::new();
        for (scene, queries) in a.scenes.iter().zip(&a.queries) {
            let scene = ArmScene::load(scene)?;
            problems.extend(QueryFile::load(queries, &scene)?.problems(&scene));
        }
        problems
    };
    let plan = ArmPlanConfig {
        planner,
        simplify: a.simplify.then_some(SimplifyConfig {
            shortcut_attempts: a.shortcut_attempts,
            max_failures_in_row: a.max_failures_in_row,
            ..Default::default()
        }),
        rrt_connect: RrtConnectConfig {
            sampler,
            ..if a.rrt_connect == "vamp" {
                RrtConnectConfig::arm()
            } else {
                RrtConnectConfig {
                    range: RrtConnectConfig::arm().range,
                    ..Default::default()
                }
            }
        },
        time_limit_s: a.time_limit,
        certify_clearance: a.certify.then_some(CERTIFY_CLEARANCE),
        ..Default::default()
    };
    let config = MbmBenchConfig {
        plan,
        seed: a.seed,
        repeats: a.repeats,
    };
    let truth = match &a.vamp_truth {
        // VAMP's times exist for the MotionBenchMaker problems only.
        _ if !a.scenes.is_empty() => None,
        Some(p) if p.as_os_str() == "none" => None,
        Some(p) => Some(p.clone()),
        None => Some(PathBuf::from(
            "scenes/assets/mbm/panda_mbm_vamp_truth.json.gz",
        ))
        .filter(|p| p.exists()),
    };
    let bar = indicatif::ProgressBar::new(
        (problems.iter().filter(|p| p.valid).count() * a.repeats.max(1)) as u64,
    );
    let run = ambient_lab::bench::mbm::run(&problems, &config, truth.as_deref(), |done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    let source = if a.scenes.is_empty() {
        a.problems
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(" + ")
    } else {
        format!(
            "{} scenes ({} problems)",
            a.scenes.len(),
            run.report.problems.len()
        )
    };
    print!("{}", run.markdown(&source, &a.cylinders));
    ambient_lab::write_json(&a.out, &run)?;
    Ok(())
}
