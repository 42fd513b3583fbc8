//! The arm planners on MotionBenchMaker: native RRTConnect and OMPL's RRTConnect over
//! the batched checker, and the path simplifier. Every path is re-checked by the f64
//! reference checker at 4× finer spacing than the planners' motion validator. Needs
//! the venv for OMPL (`cargo xtask test`).

use ambient_planners::arm_plan::{ompl_planner, ArmPlanConfig};
use ambient_planners::arm_validity::{ArmValidity, ArmValidityError, ARM_MOTION_SPACING};
use ambient_planners::prelude::*;
use ambient_planners::shortcut::{simplify, SimplifyConfig};
use ambient_scenes::arm::mbm::{load_problems, CylinderModel, MbmInstance};
use ambient_scenes::arm::ArmChecker;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

fn problems() -> Vec<MbmInstance> {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes/assets/mbm/panda_mbm.json.gz");
    load_problems(&path, CylinderModel::Vamp)
        .unwrap()
        .into_iter()
        .filter(|p| p.valid)
        .collect()
}

fn q7(v: &[f64]) -> [f64; 7] {
    v.try_into().unwrap()
}

/// The deepest penetration (m, positive) of the robot along `path` by the f64
/// reference checker, at the fractions `k / m` of each motion, `m = per_segment(len)`;
/// `None` when every such configuration is within the joint limits and free up to f32
/// rounding (1e-5 m).
fn deepest(
    checker: &ArmChecker,
    path: &[[f64; 7]],
    per_segment: impl Fn(f64) -> usize,
) -> Option<f64> {
    let robot = checker.robot();
    let mut worst: Option<f64> = None;
    for w in path.windows(2) {
        let m = per_segment(ambient_planners::space::distance(&w[0], &w[1]));
        for k in 0..=m {
            let t = k as f64 / m as f64;
            let q: [f64; 7] = std::array::from_fn(|j| w[0][j] + t * (w[1][j] - w[0][j]));
            let depth = if robot.within_limits(&q) {
                if checker.is_free(&q) {
                    0.0
                } else {
                    -checker.signed_distance(&q)
                }
            } else {
                f64::INFINITY
            };
            if depth > 1e-5 {
                worst = Some(worst.map_or(depth, |w: f64| w.max(depth)));
            }
        }
    }
    worst
}

/// The validator's own configurations: `8 n` per motion (see
/// `BatchChecker::motion_is_free`).
fn validator_points(len: f64) -> usize {
    8 * ((len / (8.0 * ARM_MOTION_SPACING)).ceil() as usize).max(1)
}

/// Four times finer than the validator's spacing.
fn finer_points(len: f64) -> usize {
    ((len / (ARM_MOTION_SPACING / 4.0)).ceil() as usize).max(1)
}

/// Checks one path against the f64 reference: free at the validator's configurations,
/// and returns the deepest penetration at 4× finer spacing.
fn recheck(checker: &ArmChecker, path: &[[f64; 7]], what: &str) -> Option<f64> {
    assert_eq!(
        deepest(checker, path, validator_points),
        None,
        "{what}: collides at the validator's own points"
    );
    deepest(checker, path, finer_points)
}

#[test]
fn native_rrt_connect_solves_every_mbm_problem_and_simplifying_keeps_paths_free() {
    let problems = problems();
    assert_eq!(problems.len(), 399);
    let planner = RrtConnect::new(RrtConnectConfig::arm());
    let (mut raw_len, mut short_len, mut direct) = (0.0, 0.0, 0);
    let mut grazes = Vec::new();
    for (k, p) in problems.iter().enumerate() {
        let arm = ArmValidity::new(p.scene.checker(), ARM_MOTION_SPACING).unwrap();
        let si = SpaceInformation::new(arm.space::<7>().unwrap(), &arm, &arm);
        let (start, goal) = (q7(&p.start), q7(&p.goal));
        let mut rng = ChaCha8Rng::seed_from_u64(k as u64);
        let path = planner
            .solve(&si, start, goal, &Termination::default(), &mut rng)
            .unwrap_or_else(|e| panic!("{} {}: {e}", p.scenario, p.index));
        let what = format!("{} {}", p.scenario, p.index);
        assert_eq!(path.states[0], start, "{what}: start");
        assert_eq!(*path.states.last().unwrap(), goal, "{what}: goal");
        direct += usize::from(path.states.len() == 2);
        for w in path.states.windows(2) {
            assert!(arm.check_motion_slice(&w[0], &w[1]), "{what}: raw motion");
        }
        grazes.push(recheck(p.scene.checker(), &path.states, &what));

        let (short, stats) = simplify(&si, &path, &SimplifyConfig::default(), &mut rng);
        assert_eq!(short.states[0], start, "{what}: simplified start");
        assert_eq!(
            *short.states.last().unwrap(),
            goal,
            "{what}: simplified goal"
        );
        assert!(
            short.length() <= path.length(),
            "{what}: simplification lengthened the path"
        );
        assert_eq!(stats.length_after, short.length());
        for w in short.states.windows(2) {
            assert!(
                arm.check_motion_slice(&w[0], &w[1]),
                "{what}: simplified motion"
            );
        }
        grazes.push(recheck(
            p.scene.checker(),
            &short.states,
            &format!("{what} simplified"),
        ));
        raw_len += path.length();
        short_len += short.length();
    }
    // Discrete checking at 1/32 rad (VAMP's) can step over a graze between two
    // checked configurations: measured, 22 of 798 paths touch an obstacle at 4× finer
    // spacing, at most 4.5 mm deep (docs/RESULTS.md). Bound both: rare, and under
    // half the paper's 2 cm penetration threshold for arm success.
    let touched: Vec<f64> = grazes.iter().flatten().copied().collect();
    let worst = touched.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "{} of {} paths penetrate at 4x finer spacing, deepest {:.2} mm",
        touched.len(),
        grazes.len(),
        worst * 1e3
    );
    assert!(
        touched.len() * 20 < grazes.len(),
        "{} of {} paths",
        touched.len(),
        grazes.len()
    );
    assert!(worst < 1e-2, "deepest penetration {worst} m");
    // Simplification does real work on raw RRTConnect paths (about a third shorter).
    assert!(short_len < 0.85 * raw_len, "{short_len} vs {raw_len}");
    // Most problems need a search: the direct motion is free for under a tenth.
    assert!(direct < 40, "{direct} direct paths");
}

#[test]
fn certified_paths_are_free_at_every_finer_spacing() {
    use ambient_planners::arm_plan::{plan_arm, CERTIFY_CLEARANCE};
    // The criterion discrete checking alone cannot meet (the test above): with
    // certification on, every returned path, raw and simplified, is free when
    // re-checked at 4x and at 16x finer spacing than the motion validator's.
    let problems = problems();
    let (mut replanned, mut certify_us, mut paths) = (0, 0.0, 0);
    for (k, p) in problems.iter().enumerate() {
        for simplify in [None, Some(SimplifyConfig::default())] {
            let config = ArmPlanConfig {
                simplify,
                certify_clearance: Some(CERTIFY_CLEARANCE),
                ..ArmPlanConfig::default()
            };
            let what = format!(
                "{} {} (simplified: {})",
                p.scenario,
                p.index,
                config.simplify.is_some()
            );
            let out = plan_arm(p.scene.checker(), &p.start, &p.goal, &config, k as u64).unwrap();
            let path = out.path.unwrap_or_else(|e| panic!("{what}: {e}"));
            assert_eq!(
                (path.states[0], *path.states.last().unwrap()),
                (q7(&p.start), q7(&p.goal))
            );
            assert_eq!(
                deepest(p.scene.checker(), &path.states, finer_points),
                None,
                "{what}: 4x"
            );
            assert_eq!(
                deepest(p.scene.checker(), &path.states, |len| 4 * finer_points(len)),
                None,
                "{what}: 16x"
            );
            replanned += usize::from(out.replanned);
            certify_us += out.certify_us;
            paths += 1;
        }
    }
    eprintln!(
        "{paths} certified paths, {replanned} planned again, mean certification {:.0} us",
        certify_us / paths as f64
    );
    // Re-planning is the exception: measured, 41 of 798 (certification also refuses
    // passes closer than 0.1 mm, which the 4x re-check above does not see).
    assert!(replanned * 10 < paths, "{replanned} of {paths} re-planned");
}

#[test]
fn native_rrt_connect_is_deterministic_by_seed() {
    let problems = problems();
    // A problem whose direct motion collides, so the search draws samples.
    let p = problems
        .iter()
        .find(|p| {
            let arm = ArmValidity::new(p.scene.checker(), ARM_MOTION_SPACING).unwrap();
            !arm.check_motion_slice(&p.start, &p.goal)
        })
        .unwrap();
    let arm = ArmValidity::new(p.scene.checker(), ARM_MOTION_SPACING).unwrap();
    let si = SpaceInformation::new(arm.space::<7>().unwrap(), &arm, &arm);
    let planner = RrtConnect::new(RrtConnectConfig::arm());
    let solve = |seed| {
        planner
            .solve(
                &si,
                q7(&p.start),
                q7(&p.goal),
                &Termination::default(),
                &mut ChaCha8Rng::seed_from_u64(seed),
            )
            .unwrap()
    };
    assert_eq!(solve(3), solve(3));
    assert_ne!(solve(3), solve(4));
}

#[test]
fn ompl_and_native_rrt_connect_solve_the_same_problems() {
    let problems = problems();
    let config = ArmPlanConfig::default();
    let native = RrtConnect::new(RrtConnectConfig::arm());
    let (mut ompl_solved, mut native_solved) = (0, 0);
    for (k, p) in problems.iter().enumerate() {
        let what = format!("{} {}", p.scenario, p.index);
        let arm = ArmValidity::new(p.scene.checker(), ARM_MOTION_SPACING).unwrap();
        let si = SpaceInformation::new(arm.space::<7>().unwrap(), &arm, &arm);
        let (start, goal) = (q7(&p.start), q7(&p.goal));
        let ours = native.solve(
            &si,
            start,
            goal,
            &Termination::default(),
            &mut ChaCha8Rng::seed_from_u64(k as u64),
        );
        native_solved += usize::from(ours.is_ok());
        let ompl = ompl_planner(&arm, &config).expect("venv with ompl");
        let sol = ompl.solve(&p.start, &p.goal, k as u32 + 1);
        let Ok(sol) = sol else {
            panic!("{what}: OMPL failed: {:?}", sol.err());
        };
        ompl_solved += 1;
        let states: Vec<[f64; 7]> = sol.path.iter().map(|q| q7(q)).collect();
        assert_eq!(states[0], start, "{what}: OMPL start");
        assert_eq!(*states.last().unwrap(), goal, "{what}: OMPL goal");
        for w in states.windows(2) {
            assert!(arm.check_motion_slice(&w[0], &w[1]), "{what}: OMPL motion");
        }
        assert!(sol.checks > 0, "{what}: OMPL never called our checker");
    }
    assert_eq!((ompl_solved, native_solved), (399, 399));
}

#[test]
fn arm_validity_rejects_bad_settings_and_lengths() {
    let p = &problems()[0];
    let e = ArmValidity::new(p.scene.checker(), f64::NAN).unwrap_err();
    assert!(e.to_string().contains("NaN"), "{e}");
    assert!(matches!(
        ArmValidity::new(p.scene.checker(), 0.0),
        Err(ArmValidityError::Spacing(_))
    ));
    let arm = ArmValidity::new(p.scene.checker(), ARM_MOTION_SPACING).unwrap();
    assert_eq!(
        arm.space::<6>().unwrap_err(),
        ArmValidityError::Dimension { dof: 7, dim: 6 }
    );
    assert!(!arm.is_valid_slice(&p.start[..6]));
    assert!(!arm.check_motion_slice(&p.start, &p.goal[..6]));
    // Outside the joint limits is invalid even where the spheres are free.
    let mut q = q7(&p.start);
    q[0] = arm.space::<7>().unwrap().upper[0] + 0.01;
    assert!(!arm.is_valid_slice(&q));
    assert!(!arm.check_motion_slice(&p.start, &q));
}

/// A scene holding only `obstacles` (scene-file JSON).
fn scene_with(obstacles: serde_json::Value) -> ambient_scenes::arm::ArmScene {
    let spec = serde_json::json!({
        "format": "ambient-scene/arm", "version": 1, "name": "graze", "generator": null,
        "robot": {"model": "panda", "base": {"position": [0.0, 0.0, 0.0], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]}},
        "clearance": 0.0, "obstacles": obstacles, "points_of_interest": []
    });
    ambient_scenes::arm::ArmScene::from_json(&spec.to_string(), "graze.json".as_ref()).unwrap()
}

/// A motion that grazes an obstacle — closer than the certification's 0.1 mm, never
/// touching it — passes every discrete check, at the motion validator's spacing and at a
/// quarter of it; the direct first try of RRTConnect returns it. Certified planning must
/// still find a certified path: the re-plans certify inside the motion validator, so the
/// grazing motion is refused where it is proposed (before, each re-plan returned the
/// same direct motion and the query ended uncertified).
#[test]
fn a_grazing_direct_motion_is_refused_and_planned_around() {
    use ambient_planners::arm_plan::{plan_arm, CERTIFY_CLEARANCE};
    use ambient_scenes::arm::PANDA_HOME;
    let start = PANDA_HOME;
    let mut goal = PANDA_HOME;
    goal[0] += 0.6;
    let mid: Vec<f64> = start
        .iter()
        .zip(&goal)
        .map(|(a, b)| 0.5 * (a + b))
        .collect();
    // The sphere farthest from the base joint's axis at the motion's midpoint: it sweeps
    // an arc, and an obstacle just outside the arc's middle is passed at a hair's
    // distance there and farther everywhere else.
    let empty = scene_with(serde_json::json!([]));
    let robot = empty.robot();
    let centers = robot.sphere_centers(empty.base(), &mid);
    let (k, c) = centers
        .iter()
        .enumerate()
        .max_by(|a, b| {
            let reach = |(i, v): &(usize, &nalgebra::Vector3<f64>)| {
                v.x.hypot(v.y) + robot.spheres()[*i].radius
            };
            reach(a).total_cmp(&reach(b))
        })
        .unwrap();
    let radial = nalgebra::Vector3::new(c.x, c.y, 0.0).normalize();
    let (r_obstacle, gap) = (0.01, 0.5 * CERTIFY_CLEARANCE);
    let mut offset = robot.spheres()[k].radius + r_obstacle + 0.01;
    let mut scene = empty;
    for _ in 0..6 {
        let p = c + radial * offset;
        scene = scene_with(serde_json::json!([{
            "name": "graze", "shape": {"kind": "sphere", "radius": r_obstacle},
            "pose": {"position": [p.x, p.y, p.z], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]}
        }]));
        offset += gap - scene.checker().signed_distance(&mid);
    }
    let checker = scene.checker();
    let d_mid = checker.signed_distance(&mid);
    assert!(
        (d_mid - gap).abs() < 1e-7,
        "clearance at the midpoint {d_mid} m"
    );
    for spacing in [ARM_MOTION_SPACING, ARM_MOTION_SPACING / 4.0] {
        let arm = ArmValidity::new(checker, spacing).unwrap();
        assert!(
            arm.check_motion_slice(&start, &goal),
            "the graze is missed at {spacing} rad"
        );
        let certifying = ArmValidity::new(checker, spacing)
            .unwrap()
            .certifying(checker, CERTIFY_CLEARANCE);
        assert!(!certifying.check_motion_slice(&start, &goal));
    }
    assert!(checker
        .certify_segment(&start, &goal, CERTIFY_CLEARANCE)
        .is_err());
    // Discrete planning returns the grazing direct motion …
    let plain = plan_arm(checker, &start, &goal, &ArmPlanConfig::default(), 0).unwrap();
    assert_eq!(plain.path.unwrap().states, vec![start, goal]);
    // … certified planning refuses it, with or without simplification.
    for simplify in [None, Some(SimplifyConfig::default())] {
        let config = ArmPlanConfig {
            simplify,
            certify_clearance: Some(CERTIFY_CLEARANCE),
            ..ArmPlanConfig::default()
        };
        let out = plan_arm(checker, &start, &goal, &config, 0).unwrap();
        assert!(out.replanned);
        let path = out
            .path
            .unwrap_or_else(|e| panic!("no certified path: {e}"));
        assert!(path.states.len() > 2, "{:?}", path.states);
        for w in path.states.windows(2) {
            assert!(checker
                .certify_segment(&w[0], &w[1], CERTIFY_CLEARANCE)
                .is_ok());
        }
    }
}
