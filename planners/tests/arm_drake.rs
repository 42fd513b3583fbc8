//! The arm model against Drake on the same URDF and scene: link frames (1e-9 m),
//! signed distances over every primitive kind and the self pairs (1e-6 m), and native
//! IK against Drake's IK on the same targets, each solution re-verified by the other
//! side.

use ambient_planners::bridge::drake_arm::{DrakeArm, DrakeIkConfig};
use ambient_scenes::arm::mbm::{load_problems, CylinderModel};
use ambient_scenes::arm::{bench, ik::IkConfig, ArmScene, TargetClass};
use rand::{Rng, SeedableRng};
use std::path::PathBuf;

fn mbm(model: CylinderModel) -> Vec<ArmScene> {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes/assets/mbm/panda_mbm.json.gz");
    let problems = load_problems(&path, model).unwrap();
    // One problem of each scenario.
    let mut seen = std::collections::BTreeSet::new();
    problems
        .into_iter()
        .filter(|p| p.valid && seen.insert(p.scenario.clone()))
        .map(|p| p.scene)
        .collect()
}

fn random_configs(scene: &ArmScene, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let r = scene.robot();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            (0..r.dof())
                .map(|i| rng.gen_range(r.lower()[i]..=r.upper()[i]))
                .collect()
        })
        .collect()
}

#[test]
fn link_frames_match_drake() {
    let scene = ArmScene::default_shelf();
    let drake = DrakeArm::new(&scene).unwrap();
    let mut worst = 0.0f64;
    for q in random_configs(&scene, 50, 1) {
        let ours = scene.robot().link_poses(scene.base(), &q);
        let theirs = drake.link_poses(&q).unwrap();
        for (a, b) in ours.iter().zip(&theirs) {
            let m = a.to_homogeneous();
            for i in 0..3 {
                for j in 0..4 {
                    worst = worst.max((m[(i, j)] - b[i][j]).abs());
                }
            }
        }
    }
    assert!(worst < 1e-9, "largest frame difference {worst}");
}

#[test]
fn signed_distances_match_drake() {
    let mut scenes = vec![ArmScene::default_shelf()];
    scenes.extend(mbm(CylinderModel::Exact));
    scenes.extend(mbm(CylinderModel::Capsule));
    let mut worst = 0.0f64;
    let (mut negative, mut total) = (0, 0);
    for (k, scene) in scenes.iter().enumerate() {
        let drake = DrakeArm::new(scene).unwrap();
        for q in random_configs(scene, 40, 10 + k as u64) {
            let ours = scene.checker().signed_distance(&q);
            let (theirs, _) = drake.signed_distance(&q, 10.0).unwrap();
            worst = worst.max((ours - theirs).abs());
            negative += usize::from(ours < 0.0);
            total += 1;
        }
    }
    // Random configurations in clutter: both signs must be exercised.
    assert!(
        negative > total / 10 && negative < total * 9 / 10,
        "{negative} of {total} penetrating"
    );
    assert!(worst < 1e-6, "largest signed-distance difference {worst} m");
}

#[test]
fn native_ik_solves_what_drake_solves_and_both_verify() {
    let scene = ArmScene::default_shelf();
    let drake = DrakeArm::new(&scene).unwrap();
    let targets = bench::ik_targets(&scene, 6, 5);
    let (results, ours) = bench::native_ik(&scene, &targets, &IkConfig::default(), 9);
    let cfg = DrakeIkConfig::default();
    let ee = scene.robot().end_effector();
    let mut drake_solved = [0usize; 4];
    let mut native_solved = [0usize; 4];
    for (k, ((class, p), q)) in targets.iter().zip(&ours).enumerate() {
        let c = TargetClass::ALL.iter().position(|x| x == class).unwrap();
        if let Some(q) = q {
            native_solved[c] += 1;
            // Independent re-verification of our solution by Drake.
            let frames = drake.link_poses(q).unwrap();
            let err = (0..3)
                .map(|i| (frames[ee][i][3] - p[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            let (d, _) = drake.signed_distance(q, 1.0).unwrap();
            assert!(
                err <= 1e-3 + 1e-9,
                "target {k}: Drake measures position error {err}"
            );
            assert!(
                d >= scene.clearance() - 1e-9,
                "target {k}: Drake measures clearance {d}"
            );
        }
        let r = drake
            .solve_ik(*p, scene.clearance(), k as u64, &cfg)
            .unwrap();
        if let Some(q) = r.q {
            // Drake's success re-verified by our checker (its constraint is sampled at
            // its own tolerances).
            let err = {
                let e = scene.robot().end_effector_position(scene.base(), &q);
                (0..3).map(|i| (e[i] - p[i]).powi(2)).sum::<f64>().sqrt()
            };
            if err <= 1e-3 && scene.checker().signed_distance(&q) >= scene.clearance() - 1e-6 {
                drake_solved[c] += 1;
            }
        }
    }
    eprintln!("native {native_solved:?} drake {drake_solved:?}; {results:?}");
    let (n, d): (usize, usize) = (native_solved.iter().sum(), drake_solved.iter().sum());
    assert!(n >= d, "native IK solved {n} targets, Drake {d}");
    // Solving nothing would pass the comparison above: most targets are solvable.
    assert!(
        2 * n >= targets.len() && d > 0,
        "native IK solved {n} of {} targets, Drake {d}",
        targets.len()
    );
}

#[test]
fn drake_ik_in_worker_processes_matches_in_process() {
    use ambient_planners::bridge::pool::{PoolConfig, WorkerCommand, WorkerPool};
    use ambient_planners::bridge::protocol::{WorkerInit, WorkerRequest};
    let scene = ArmScene::default_shelf();
    let cfg = DrakeIkConfig::default();
    let targets = bench::ik_targets(&scene, 1, 8);
    let init = WorkerInit::DrakeIk {
        scene: Box::new(scene.spec().clone()),
        config: cfg.clone(),
        clearance: scene.clearance(),
    };
    let cmd = WorkerCommand {
        program: env!("CARGO_BIN_EXE_ambient-bridge-worker").into(),
        args: vec![],
    };
    let pool = WorkerPool::new(
        cmd,
        &init,
        PoolConfig {
            workers: 2,
            ..PoolConfig::default()
        },
    );
    let jobs: Vec<WorkerRequest> = targets
        .iter()
        .enumerate()
        .map(|(k, (_, p))| WorkerRequest::ik_target(k as u64, *p, k as u32))
        .collect();
    let answers = pool.run(&jobs, &|| {}).unwrap();
    let drake = DrakeArm::new(&scene).unwrap();
    for ((k, (_, p)), a) in targets.iter().enumerate().zip(&answers) {
        let direct = drake
            .solve_ik(*p, scene.clearance(), k as u64, &cfg)
            .unwrap();
        let a = a.as_ref().unwrap();
        assert_eq!(a.path.first().cloned(), direct.q, "target {k}");
    }
}

#[test]
fn native_trajopt_matches_drake_kto_on_the_same_problems() {
    use ambient_planners::bridge::drake_arm::{DrakeKtoConfig, IkSolver};
    use ambient_planners::bridge::pool::WorkerCommand;
    use ambient_planners::trajopt::compare::compare_on_queries;
    use ambient_planners::trajopt::pipeline::DpConfig;
    use ambient_scenes::arm::queries::{sample_queries, ArmQueryConfig};
    let scene = ArmScene::default_shelf();
    let queries: Vec<(Vec<f64>, Vec<f64>)> =
        sample_queries(&scene, 3, 3, &ArmQueryConfig::default())
            .into_iter()
            .map(|q| (q.start, q.goal))
            .collect();
    let drake = DrakeKtoConfig {
        solver: IkSolver::Snopt,
        time_limit_s: 20.0,
        ..DrakeKtoConfig::default()
    };
    let cmd = WorkerCommand {
        program: env!("CARGO_BIN_EXE_ambient-bridge-worker").into(),
        args: vec![],
    };
    let rows = compare_on_queries(
        &scene,
        &queries,
        &DpConfig::default(),
        &drake,
        3,
        &ambient_planners::trajopt::pipeline::DrakeWorkers {
            command: cmd,
            count: 1,
        },
        |_| {},
    )
    .unwrap();
    assert_eq!(rows.len(), 3);
    let mut co_solved = 0;
    for r in &rows {
        assert_eq!(r.native_status, "solved", "{r:?}");
        if r.drake_status == "solved" {
            co_solved += 1;
            // The same problem from the same initial curve: the native optimum is no
            // worse than Drake's (goal ≤ 1.05×).
            let (n, d) = (r.native_objective.unwrap(), r.drake_objective.unwrap());
            assert!(n <= 1.05 * d, "native {n} vs Drake {d}");
        }
    }
    assert!(co_solved >= 2, "{rows:?}");
}

#[test]
fn drake_agrees_with_our_signed_distance_along_optimised_trajectories() {
    use ambient_planners::trajopt::pipeline::{solve_query, DpConfig};
    use ambient_scenes::arm::queries::{sample_queries, ArmQueryConfig};
    let scene = ArmScene::default_shelf();
    let drake = DrakeArm::new(&scene).unwrap();
    let mut worst = 0.0f64;
    let mut closest = f64::INFINITY;
    let mut checked = 0;
    for (k, q) in sample_queries(&scene, 4, 9, &ArmQueryConfig::default())
        .iter()
        .enumerate()
    {
        let r = solve_query(
            scene.checker(),
            &q.start,
            &q.goal,
            &DpConfig::default(),
            k as u64,
        );
        if r.status != "solved" {
            continue;
        }
        // Every fifth of the written waypoints: the states a dataset would hold.
        for state in r.path.iter().step_by(5) {
            let ours = scene.checker().signed_distance(state);
            let (theirs, _) = drake.signed_distance(state, 10.0).unwrap();
            worst = worst.max((ours - theirs).abs());
            closest = closest.min(theirs);
            checked += 1;
        }
    }
    assert!(checked >= 40, "{checked} states checked");
    assert!(worst < 1e-6, "largest signed-distance difference {worst} m");
    // Drake, too, finds the optimised states clear, and some of them close (the
    // optimiser works against the obstacles).
    assert!((0.0..0.05).contains(&closest), "closest {closest} m");
}
