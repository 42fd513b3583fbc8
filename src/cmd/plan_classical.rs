//! `ambient plan-classical`: one arm query planned by RRTConnect (native or OMPL),
//! optionally simplified, written as a timed plan.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;

use ambient_planners::arm_plan::{
    plan_arm, ArmPlanConfig, ArmPlanFile, ArmPlannerKind, CERTIFY_CLEARANCE,
};
use ambient_planners::arm_validity::ARM_MOTION_SPACING;
use ambient_planners::shortcut::SimplifyConfig;
use ambient_scenes::arm::files::{write_json_atomic, QueryFile};
use ambient_scenes::arm::ArmScene;

#[derive(Args)]
pub struct PlanClassicalArgs {
    /// Arm scene file (`ambient scene shelf`, `ambient scene mbm`).
    #[arg(long)]
    scene: PathBuf,
    /// Start, comma-separated joint angles (rad).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    start: Vec<f64>,
    /// Goal, comma-separated joint angles (rad).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    goal: Vec<f64>,
    /// Take start and goal from this query file (`ambient queries`) instead.
    #[arg(long, conflicts_with_all = ["start", "goal"])]
    queries: Option<PathBuf>,
    /// Which query of `--queries`.
    #[arg(long, default_value_t = 0, requires = "queries")]
    index: usize,
    #[arg(long, default_value = "native-rrt-connect",
          value_parser = ["native-rrt-connect", "ompl-rrt-connect"])]
    planner: String,
    /// Simplify the path (vertex reduction and random shortcuts).
    #[arg(long)]
    simplify: bool,
    /// Certify every motion continuously (conservative advancement, 0.1 mm clearance),
    /// planning once more at a quarter of the spacing if the first path fails.
    #[arg(long)]
    certify: bool,
    /// Motion-check spacing (rad).
    #[arg(long, default_value_t = ARM_MOTION_SPACING)]
    spacing: f64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Planner time limit (s).
    #[arg(long, default_value_t = 10.0)]
    time_limit: f64,
    /// Resample the timed plan to this many waypoints equally spaced in time.
    #[arg(long)]
    horizon: Option<usize>,
    /// Output plan (JSON, docs/FORMATS.md "Arm plan file").
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: PlanClassicalArgs) -> Result<()> {
    let scene = ArmScene::load(&a.scene)?;
    let (start, goal) = match &a.queries {
        Some(path) => {
            let file = QueryFile::load(path, &scene)?;
            let n = file.queries.len();
            let q = file.queries.get(a.index).with_context(|| {
                format!(
                    "{}: --index {} but the file holds {n} queries",
                    path.display(),
                    a.index
                )
            })?;
            (q.start.clone(), q.goal.clone())
        }
        None => {
            if a.start.is_empty() || a.goal.is_empty() {
                bail!("give --start and --goal, or --queries FILE");
            }
            (a.start.clone(), a.goal.clone())
        }
    };
    for (what, q) in [("--start", &start), ("--goal", &goal)] {
        scene.check_query(q, what)?;
    }
    if let Some(h) = a.horizon {
        if h < 2 {
            bail!("--horizon {h}: a plan needs at least 2 waypoints");
        }
    }
    let config = ArmPlanConfig {
        planner: ArmPlannerKind::parse(&a.planner).expect("clap checks the value"),
        simplify: a.simplify.then(SimplifyConfig::default),
        spacing: a.spacing,
        time_limit_s: a.time_limit,
        certify_clearance: a.certify.then_some(CERTIFY_CLEARANCE),
        ..Default::default()
    };
    let out = plan_arm(scene.checker(), &start, &goal, &config, a.seed)?;
    let path = match &out.path {
        Ok(p) => p,
        Err(e) => bail!("{}: no plan: {e}", a.scene.display()),
    };
    let file = ArmPlanFile::new(&scene, &config, a.seed, &out, path, a.horizon);
    super::ensure_parent(&a.out)?;
    write_json_atomic(&a.out, &file)?;
    println!(
        "{}: {} vertices, {:.3} rad (raw {:.3}), {:.2} s at the velocity limits; planned in {:.0} µs{}",
        a.out.display(),
        file.path.len(),
        file.length,
        file.raw_length,
        file.times.last().copied().unwrap_or(0.0),
        out.plan_us,
        if a.simplify { format!(", simplified in {:.0} µs", out.simplify_us) } else { String::new() }
    );
    Ok(())
}
