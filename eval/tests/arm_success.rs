//! The arm's success check against closed forms: a box placed so that rotating the base
//! joint sweeps the arm into it by a known depth, and the endpoint tolerance's edges.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use ambient_eval::{
    check_arm_plan, select_best, PlanCheck, SuccessCriteria, ARM_PENETRATION_RESOLUTION,
};
use ambient_scenes::arm::{ArmChecker, Obstacle, Robot, Shape, PANDA_HOME};

/// The Panda at home rotated by `phi` (rad) about its base joint.
fn rotated(phi: f64) -> Vec<f64> {
    let mut q = PANDA_HOME.to_vec();
    q[0] += phi;
    q
}

/// A checker whose one obstacle, a large box, is penetrated by exactly `depth` (m) by
/// the arm at home, and less at every other base rotation.
///
/// Rotating joint 1 (the base z axis through the origin) moves each sphere on a circle:
/// along a horizontal direction `u`, sphere `i` reaches at most `ρ_i + r_i` (its
/// horizontal distance from the axis plus its radius), reached when it points along `u`.
/// With `u` towards the sphere of largest reach `k` and the box's face at
/// `ρ_k + r_k − depth` along `u`, the deepest penetration over all rotations is `depth`,
/// at rotation 0, by sphere `k`.
fn box_at_depth(depth: f64) -> ArmChecker {
    let robot = Robot::panda();
    let base = Isometry3::identity();
    let centers = robot.sphere_centers(&base, &PANDA_HOME);
    let (k, reach) = centers
        .iter()
        .zip(robot.spheres())
        .map(|(c, s)| c.x.hypot(c.y) + s.radius)
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let theta = centers[k].y.atan2(centers[k].x);
    let u = Vector3::new(theta.cos(), theta.sin(), 0.0);
    let face = reach - depth;
    // 1 m deep along u, 10 m across: every sphere outside it is nearest its front face.
    let half = [0.5, 5.0, 5.0];
    let center = u * (face + half[0]) + Vector3::new(0.0, 0.0, centers[k].z);
    let pose = Isometry3::from_parts(
        Translation3::from(center),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta),
    );
    let obstacle = Obstacle {
        shape: Shape::Box { half_extents: half },
        pose,
    };
    ArmChecker::new(robot, base, vec![obstacle])
}

/// Base rotation (rad) of the plan's ends either side of the deepest point: enough to
/// swing every sphere out of the box.
const SWING: f64 = 1.0;

#[test]
fn a_segment_through_a_box_is_judged_by_its_deepest_point_not_its_waypoints() {
    let criteria = SuccessCriteria::arm();
    let (a, b) = (rotated(-SWING), rotated(SWING));
    let plan: Vec<f64> = a.iter().chain(&b).copied().collect();
    for depth in [0.005, 0.015, 0.025, 0.05] {
        let checker = box_at_depth(depth);
        // The waypoints are free: checking only them would pass every depth.
        let free = ArmChecker::new(Robot::panda(), Isometry3::identity(), Vec::new());
        assert!(
            checker.signed_distance(&a) > 0.0 && checker.signed_distance(&b) > 0.0,
            "{depth}: {} {} (self {})",
            checker.signed_distance(&a),
            checker.signed_distance(&b),
            free.signed_distance(&a)
        );
        assert!((checker.signed_distance(&PANDA_HOME) + depth).abs() < 1e-12);
        let c = check_arm_plan(&checker, &plan, &a, &b, &criteria);
        if depth <= criteria.penetration_threshold {
            assert!(c.success && c.colliding_checks == 0, "{depth}: {c:?}");
            // The walk resolves the deepest point it passes: within 1 mm of the depth.
            assert!(
                c.max_penetration <= depth + 1e-12 && c.max_penetration > depth - 1e-3,
                "{depth}: {c:?}"
            );
        } else {
            // Only the segment collides, and the walk stops where it exceeds 2 cm.
            assert!(!c.success && c.colliding_checks == 1, "{depth}: {c:?}");
            assert!(
                c.max_penetration > criteria.penetration_threshold - ARM_PENETRATION_RESOLUTION
                    && c.max_penetration <= depth + 1e-12,
                "{depth}: {c:?}"
            );
        }
    }
}

#[test]
fn the_threshold_edge_is_resolved_to_the_stated_resolution_and_errs_towards_failure() {
    let criteria = SuccessCriteria::arm();
    let (a, b) = (rotated(-SWING), rotated(SWING));
    let plan: Vec<f64> = a.iter().chain(&b).copied().collect();
    let t = criteria.penetration_threshold;
    let just_in = box_at_depth(t - 3.0 * ARM_PENETRATION_RESOLUTION);
    assert!(check_arm_plan(&just_in, &plan, &a, &b, &criteria).success);
    let just_out = box_at_depth(t + ARM_PENETRATION_RESOLUTION);
    assert!(!check_arm_plan(&just_out, &plan, &a, &b, &criteria).success);
}

#[test]
fn a_waypoint_at_the_deepest_point_gives_the_exact_depth_and_counts_each_check() {
    let depth = 0.0123;
    let checker = box_at_depth(depth);
    let (a, b) = (rotated(-SWING), rotated(SWING));
    let plan: Vec<f64> = a
        .iter()
        .chain(PANDA_HOME.iter())
        .chain(&b)
        .copied()
        .collect();
    let c = check_arm_plan(&checker, &plan, &a, &b, &SuccessCriteria::arm());
    assert!(c.success, "{c:?}");
    assert!((c.max_penetration - depth).abs() < 1e-12, "{c:?}");
    // With no penetration allowed, the middle waypoint and both segments touching it
    // collide: 3 of the 2H − 1 = 5 checks.
    let strict = SuccessCriteria {
        penetration_threshold: 0.0,
        ..SuccessCriteria::arm()
    };
    let c = check_arm_plan(&checker, &plan, &a, &b, &strict);
    assert_eq!((c.success, c.colliding_checks), (false, 3), "{c:?}");
}

#[test]
fn the_ends_must_lie_within_0_2_rad_euclidean_in_joint_space() {
    let checker = ArmChecker::new(Robot::panda(), Isometry3::identity(), Vec::new());
    let criteria = SuccessCriteria::arm();
    let start = rotated(0.0);
    let goal = rotated(0.3);
    let plan_from = |first: &[f64]| -> Vec<f64> { first.iter().chain(&goal).copied().collect() };
    // Off by (0.12, 0.16) in joints 2 and 3 scaled by s: error 0.2 s rad.
    for (s, ok) in [(0.999, true), (1.001, false)] {
        let mut first = start.clone();
        first[1] += 0.12 * s;
        first[2] += 0.16 * s;
        let c = check_arm_plan(&checker, &plan_from(&first), &start, &goal, &criteria);
        assert!((c.start_error - 0.2 * s).abs() < 1e-12, "{c:?}");
        assert_eq!((c.success, c.colliding_checks), (ok, 0), "{s}: {c:?}");
    }
    // The goal end likewise.
    let mut last = goal.clone();
    last[6] += 0.2005;
    let plan: Vec<f64> = start.iter().chain(&last).copied().collect();
    let c = check_arm_plan(&checker, &plan, &start, &goal, &criteria);
    assert!(!c.success && (c.goal_error - 0.2005).abs() < 1e-12, "{c:?}");
}

#[test]
fn best_of_n_keeps_the_fewest_collisions_then_the_shallowest_then_the_smoothest() {
    // Every ordering question the rule answers, against a plain sort by its key (the
    // first index among equals).
    let c = |n: usize, pen: f64| PlanCheck {
        colliding_checks: n,
        max_penetration: pen,
        start_error: 0.0,
        goal_error: 0.0,
        success: n == 0,
    };
    let checks = [
        c(3, 0.01),
        c(1, 0.05),
        c(1, 0.02),
        c(1, 0.02),
        c(0, 0.019),
        c(0, 0.019),
        c(2, 0.0),
    ];
    let smooth = [0.1, 0.2, 9.0, 5.0, 7.0, 3.0, 0.0];
    for len in 1..=checks.len() {
        let mut order: Vec<usize> = (0..len).collect();
        order.sort_by(|&a, &b| {
            (
                checks[a].colliding_checks,
                checks[a].max_penetration,
                smooth[a],
                a,
            )
                .partial_cmp(&(
                    checks[b].colliding_checks,
                    checks[b].max_penetration,
                    smooth[b],
                    b,
                ))
                .unwrap()
        });
        assert_eq!(
            select_best(&checks[..len], &smooth[..len]),
            order[0],
            "first {len}"
        );
    }
    assert_eq!(select_best(&checks, &smooth), 5);
}
