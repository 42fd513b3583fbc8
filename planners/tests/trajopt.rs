//! The native trajectory optimiser against known optima (no obstacles: the straight
//! line at constant speed; a point robot around a sphere: the tangent–arc–tangent
//! geodesic) and on MotionBenchMaker queries with an independent dense re-check.

use ambient_planners::arm_plan::{plan_arm, ArmPlanConfig};
use ambient_planners::shortcut::SimplifyConfig;
use ambient_planners::trajopt::native::{optimize, TrajOptConfig, TrajOptStatus};
use ambient_scenes::arm::mbm::{load_problems, CylinderModel};
use ambient_scenes::arm::{ArmChecker, Obstacle, Robot, Shape, PANDA_HOME};
use nalgebra::Isometry3;
use std::path::{Path, PathBuf};

/// A sphere of `radius` moved in the plane z = 0 by two prismatic joints.
fn point_robot(radius: f64) -> Robot {
    let urdf = format!(
        r#"<robot name="point">
  <link name="base"/>
  <link name="mx"/>
  <link name="my"><collision><origin xyz="0 0 0"/><geometry><sphere radius="{radius}"/></geometry></collision></link>
  <joint name="x" type="prismatic"><parent link="base"/><child link="mx"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="y" type="prismatic"><parent link="mx"/><child link="my"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
</robot>"#
    );
    Robot::from_urdf_srdf(
        &urdf,
        Path::new("point.urdf"),
        r#"<robot name="point"/>"#,
        Path::new("point.srdf"),
        "my",
    )
    .unwrap()
}

#[test]
fn without_obstacles_the_optimum_is_the_straight_line_at_constant_speed() {
    let checker = ArmChecker::new(Robot::panda(), Isometry3::identity(), vec![]);
    let start = PANDA_HOME.to_vec();
    let mut goal = start.clone();
    goal[0] += 1.2;
    goal[6] -= 0.5;
    // A detour through an arbitrary state: the optimiser must straighten it.
    let mut mid: Vec<f64> = start
        .iter()
        .zip(&goal)
        .map(|(a, b)| 0.5 * (a + b))
        .collect();
    mid[1] += 0.3;
    mid[3] -= 0.2;
    let r = optimize(
        &checker,
        &[start.clone(), mid, goal.clone()],
        &TrajOptConfig::default(),
    )
    .unwrap();
    assert_eq!(r.status, TrajOptStatus::Solved);
    let len2: f64 = start
        .iter()
        .zip(&goal)
        .map(|(a, b)| (a - b) * (a - b))
        .sum();
    assert!(
        (r.objective - len2).abs() < 1e-6 * len2,
        "{} vs {len2}",
        r.objective
    );
    for k in 0..=50 {
        let s = k as f64 / 50.0;
        let q = r.spline.value(s);
        for d in 0..7 {
            let line = start[d] + s * (goal[d] - start[d]);
            assert!(
                (q[d] - line).abs() < 1e-4,
                "s = {s}, joint {d}: {} vs {line}",
                q[d]
            );
        }
    }
    assert_eq!(r.spline.value(0.0), start);
    assert_eq!(r.spline.value(1.0), goal);
}

#[test]
fn around_a_sphere_the_optimum_is_the_tangent_arc_geodesic() {
    let (robot_r, obstacle_r) = (0.05, 0.25);
    let obstacle = Obstacle {
        shape: Shape::Sphere { radius: obstacle_r },
        pose: Isometry3::identity(),
    };
    let checker = ArmChecker::new(point_robot(robot_r), Isometry3::identity(), vec![obstacle]);
    let config = TrajOptConfig {
        control_points: 16,
        ..TrajOptConfig::default()
    };
    let initial = vec![vec![-1.0, 0.0], vec![0.0, 0.6], vec![1.0, 0.0]];
    let r = optimize(&checker, &initial, &config).unwrap();
    assert_eq!(r.status, TrajOptStatus::Solved, "{r:?}");
    // Shortest path from (−1, 0) to (1, 0) keeping the centre R from the origin:
    // two tangents and an arc; at constant speed its energy is its length squared.
    let geodesic = |big_r: f64| {
        2.0 * (1.0 - big_r * big_r).sqrt() + big_r * (std::f64::consts::PI - 2.0 * big_r.acos())
    };
    let lower = geodesic(robot_r + obstacle_r).powi(2);
    let with_margin = geodesic(robot_r + obstacle_r + config.margin).powi(2);
    assert!(
        r.objective >= lower * (1.0 - 1e-3),
        "{} below the geodesic's {lower}",
        r.objective
    );
    assert!(
        r.objective <= 1.02 * with_margin,
        "{} vs the geodesic's {with_margin}",
        r.objective
    );
    // It goes over the top, as the initial guess did, and never through the obstacle.
    assert!(r.spline.value(0.5)[1] > 0.29);
    for k in 0..=400 {
        let q = r.spline.value(k as f64 / 400.0);
        let d = (q[0] * q[0] + q[1] * q[1]).sqrt() - robot_r - obstacle_r;
        assert!(d >= 0.0, "penetrates by {d} at {q:?}");
    }
}

#[test]
fn mbm_trajectories_pass_an_independent_dense_recheck() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes/assets/mbm/panda_mbm.json.gz");
    let problems: Vec<_> = load_problems(&path, CylinderModel::Vamp)
        .unwrap()
        .into_iter()
        .filter(|p| p.valid)
        .step_by(20)
        .collect();
    let plan = ArmPlanConfig {
        simplify: Some(SimplifyConfig::default()),
        ..ArmPlanConfig::default()
    };
    let config = TrajOptConfig::default();
    let (mut solved, mut shorter) = (0, 0);
    let mut cpu = Vec::new();
    for (k, p) in problems.iter().enumerate() {
        let checker = p.scene.checker();
        let out = plan_arm(checker, &p.start, &p.goal, &plan, k as u64).unwrap();
        let path = out.path.unwrap();
        let initial: Vec<Vec<f64>> = path.states.iter().map(|q| q.to_vec()).collect();
        let r = optimize(checker, &initial, &config).unwrap();
        cpu.push(r.cpu_s);
        eprintln!(
            "{} {}: {:?} objective {:.3} (path length² {:.3}) min d {:.4} iters {} qps {} {:.3} s (QP {:.3})",
            p.scenario, p.index, r.status, r.objective, path.length().powi(2), r.min_sample_distance, r.iterations, r.qp_solves, r.cpu_s, r.qp_cpu_s
        );
        if r.status != TrajOptStatus::Solved {
            continue;
        }
        solved += 1;
        shorter += usize::from(r.objective <= path.length().powi(2) + 1e-9);
        assert_eq!(r.spline.value(0.0), p.start);
        assert_eq!(r.spline.value(1.0), p.goal);
        // Independent of the certification's bound and checker: the f64 reference at
        // 2,000 evenly spaced values of s.
        for i in 0..=2000 {
            let q = r.spline.value(i as f64 / 2000.0);
            assert!(checker.robot().within_limits(&q));
            let d = checker.signed_distance(&q);
            assert!(
                d >= -1e-5,
                "{} {}: penetrates {d} m at s = {}",
                p.scenario,
                p.index,
                i as f64 / 2000.0
            );
        }
    }
    cpu.sort_by(f64::total_cmp);
    eprintln!(
        "{solved} of {} solved; median {:.3} CPU-s",
        problems.len(),
        cpu[cpu.len() / 2]
    );
    // docs/RESULTS.md ("Native trajectory optimisation against known optima") states
    // both: every problem certified, and every optimum's energy below the length² of
    // the shortcut path it started from (the energy of that path at constant speed).
    assert_eq!(
        solved,
        problems.len(),
        "{solved} of {} solved",
        problems.len()
    );
    assert_eq!(
        shorter, solved,
        "{shorter} of {solved} below their shortcut path's length squared"
    );
}
