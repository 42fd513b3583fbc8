//! Native IK against Drake's IK per target class on a shelf scene: how many targets
//! each solves (every answer verified by our checker) and the time per solved target.

use serde::{Deserialize, Serialize};

use ambient_planners::bridge::drake_arm::DrakeIkConfig;
use ambient_planners::bridge::pool::{PoolConfig, WorkerCommand, WorkerPool};
use ambient_planners::bridge::protocol::{WorkerInit, WorkerRequest};
use ambient_scenes::arm::bench::{ik_targets, native_ik, IkClassResult};
use ambient_scenes::arm::{ik::IkConfig, ArmScene, TargetClass};

use crate::LabError;

/// End-effector position error (m) up to which a Drake answer counts as solved.
pub const POSITION_TOLERANCE: f64 = 1e-3;

/// What to time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IkBenchConfig {
    /// Targets per class (reachable shelf, open space, …); time grows linearly.
    pub per_class: usize,
    pub seed: u64,
}

impl Default for IkBenchConfig {
    fn default() -> Self {
        Self {
            per_class: 25,
            seed: 3,
        }
    }
}

/// One target class, both solvers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IkComparisonRow {
    pub class: &'static str,
    pub targets: usize,
    pub native_solved: usize,
    pub drake_solved: usize,
    pub native_ms_per_solved: f64,
    /// Infinite (JSON `null`) when Drake solved none.
    pub drake_ms_per_solved: f64,
    pub native_median_ms: f64,
}

/// Native IK alone (for tuning the native solver): one row per class.
pub fn run_native(scene: &ArmScene, config: &IkBenchConfig) -> Vec<IkClassResult> {
    let targets = ik_targets(scene, config.per_class, config.seed);
    native_ik(scene, &targets, &IkConfig::default(), config.seed).0
}

/// The native-only table.
pub fn native_markdown(rows: &[IkClassResult]) -> String {
    let mut s = String::from(
        "| class | targets | native solved | native ms/solved | median ms |\n|---|---:|---:|---:|---:|\n",
    );
    for n in rows {
        s += &format!(
            "| {} | {} | {} | {:.2} | {:.2} |\n",
            n.class.name(),
            n.targets,
            n.solved,
            n.ms_per_solved,
            n.median_ms
        );
    }
    s
}

/// Both solvers on the same targets. Drake runs in one worker process started by
/// `worker` (one, for a single-core comparison), so that a solver abort fails one
/// target rather than the benchmark.
pub fn run(
    scene: &ArmScene,
    config: &IkBenchConfig,
    worker: WorkerCommand,
) -> Result<Vec<IkComparisonRow>, LabError> {
    let targets = ik_targets(scene, config.per_class, config.seed);
    let (native, _) = native_ik(scene, &targets, &IkConfig::default(), config.seed);
    let init = WorkerInit::DrakeIk {
        scene: Box::new(scene.spec().clone()),
        config: DrakeIkConfig::default(),
        clearance: scene.clearance(),
    };
    let pool = WorkerPool::new(
        worker,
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
    let class_index = |class: &TargetClass| {
        TargetClass::ALL
            .iter()
            .position(|x| x == class)
            .expect("TargetClass::ALL lists every class")
    };
    // Per class: (targets, solved and verified by our checker, total ms).
    let mut drake: Vec<(usize, usize, f64)> = vec![(0, 0, 0.0); TargetClass::ALL.len()];
    for ((class, p), answer) in targets.iter().zip(&answers) {
        let c = class_index(class);
        drake[c].0 += 1;
        // A worker failure (a crash, a timeout) counts as unsolved.
        let Ok(solved) = answer else { continue };
        drake[c].2 += solved.solve_time_s * 1e3;
        let Some(q) = solved.path.first() else {
            continue;
        };
        let e = scene.robot().end_effector_position(scene.base(), q);
        let err = (0..3).map(|i| (e[i] - p[i]).powi(2)).sum::<f64>().sqrt();
        if err <= POSITION_TOLERANCE
            && scene.checker().signed_distance(q) >= scene.clearance() - 1e-6
        {
            drake[c].1 += 1;
        }
    }
    Ok(native
        .iter()
        .map(|n| {
            let (targets, solved, total) = drake[class_index(&n.class)];
            IkComparisonRow {
                class: n.class.name(),
                targets,
                native_solved: n.solved,
                drake_solved: solved,
                native_ms_per_solved: n.ms_per_solved,
                drake_ms_per_solved: if solved > 0 {
                    total / solved as f64
                } else {
                    f64::INFINITY
                },
                native_median_ms: n.median_ms,
            }
        })
        .collect())
}

/// The comparison table.
pub fn markdown(rows: &[IkComparisonRow]) -> String {
    let mut s = String::from(
        "| class | targets | native solved | Drake solved | native ms/solved | Drake ms/solved | ratio |\n\
         |---|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {} | {:.2} | {:.2} | {:.0}x |\n",
            r.class,
            r.targets,
            r.native_solved,
            r.drake_solved,
            r.native_ms_per_solved,
            r.drake_ms_per_solved,
            r.drake_ms_per_solved / r.native_ms_per_solved
        );
    }
    s
}
