//! Best-of-N with bounds ([`pick_best`]) keeps exactly the candidate that checking every
//! candidate keeps ([`select_best`]): on arm plans in the shelf scene with the waypoint
//! bound, and on random checks full of ties.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use ambient_eval::best_of_n::{best_of_groups, pick_best, CheckBound};
use ambient_eval::environment::{ArmEnvironment, Environment};
use ambient_eval::{select_best, PlanCheck, Smoothness, ARM_BOUND_SEGMENT_SAMPLES};
use ambient_scenes::arm::ArmScene;

/// Waypoints per arm candidate: short plans keep the certified checks of the jittered
/// ones cheap.
const H: usize = 12;

#[test]
fn the_waypoint_bound_picks_the_arm_candidate_that_checking_all_picks() {
    let env = ArmEnvironment::new(ArmScene::default_shelf());
    let criteria = env.default_criteria();
    let dof = env.dof();
    let smooth = Smoothness::new(H);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (mut saved, mut loose, mut deep_waypoints) = (0, 0, 0);
    for query in env.held_out_queries(4, 11).unwrap() {
        // Straight start → goal plans with seeded noise from none to a radian: clean
        // plans, plans that collide only between their waypoints, and plans whose
        // waypoints are inside obstacles.
        let plans: Vec<Vec<f32>> = (0..24)
            .map(|c| {
                let amplitude = [0.0, 0.05, 0.3, 1.0][c % 4];
                (0..H)
                    .flat_map(|k| {
                        let s = k as f64 / (H - 1) as f64;
                        let inner = k > 0 && k + 1 < H;
                        (0..dof)
                            .map(|j| {
                                let noise = if inner {
                                    amplitude * rng.gen_range(-1.0..1.0)
                                } else {
                                    0.0
                                };
                                (query.start[j] + s * (query.goal[j] - query.start[j]) + noise)
                                    as f32
                            })
                            .collect::<Vec<f32>>()
                    })
                    .collect()
            })
            .collect();
        let all = best_of_groups(
            &plans,
            plans.len(),
            |_, p| env.check_plan(p, &query, &criteria),
            |p| smooth.of_plan(p, dof),
        );
        for (plan, check) in plans.iter().zip(&all.checks) {
            let bound = env.check_bound(plan, &query, &criteria);
            assert!(bound.holds_for(check), "{bound:?} against {check:?}");
            loose += (bound.colliding_checks < check.colliding_checks) as usize;
            deep_waypoints += (bound.colliding_checks > 0) as usize;
        }
        assert_eq!(all.selected[0], select_best(&all.checks, &all.smoothness));
        for batch in [1, 2, 5, 24] {
            let pick = pick_best(
                &plans,
                |p| env.check_bound(p, &query, &criteria),
                |p| env.check_plan(p, &query, &criteria),
                |p| smooth.of_plan(p, dof),
                batch,
            );
            assert_eq!(pick.index, all.selected[0], "batch {batch}");
            assert_eq!(pick.check, all.checks[pick.index]);
            assert_eq!(pick.smoothness, all.smoothness[pick.index]);
            assert!((1..=plans.len()).contains(&pick.checked));
            if batch == 1 {
                saved += plans.len() - pick.checked;
            }
        }
    }
    // The candidates exercise both sides of the bound, and the bound saves checks.
    assert!(
        loose > 0,
        "no candidate collides between clean waypoints only"
    );
    assert!(
        deep_waypoints > 0,
        "no candidate has a waypoint in collision"
    );
    assert!(saved > 0, "every candidate was checked on every query");
}

/// A random check from few values, so that every tie of best-of-N's order occurs.
fn random_check(rng: &mut ChaCha8Rng) -> PlanCheck {
    let colliding_checks = rng.gen_range(0..3);
    PlanCheck {
        colliding_checks,
        max_penetration: [0.0, 0.01, 0.02, 0.5, f64::INFINITY][rng.gen_range(0..5)],
        start_error: 0.0,
        goal_error: 0.0,
        success: colliding_checks == 0,
    }
}

#[test]
fn bounded_picks_equal_full_picks_on_random_checks_with_ties() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut saved = 0;
    for trial in 0..2000 {
        let n = rng.gen_range(1..12);
        let checks: Vec<PlanCheck> = (0..n).map(|_| random_check(&mut rng)).collect();
        let smooth: Vec<f64> = (0..n)
            .map(|_| [0.0, 1.0, 2.0, f64::NAN][rng.gen_range(0..4)])
            .collect();
        // Bounds anywhere from exact to knowing nothing; each candidate is its index.
        let bounds: Vec<CheckBound> = checks
            .iter()
            .map(|c| match rng.gen_range(0..3) {
                0 => CheckBound::NONE,
                1 => CheckBound {
                    colliding_checks: c.colliding_checks,
                    max_penetration: c.max_penetration,
                },
                _ => CheckBound {
                    colliding_checks: rng.gen_range(0..=c.colliding_checks),
                    max_penetration: if rng.gen_bool(0.5) {
                        c.max_penetration
                    } else {
                        0.0
                    },
                },
            })
            .collect();
        let plans: Vec<[f32; 1]> = (0..n).map(|i| [i as f32]).collect();
        let expect = select_best(&checks, &smooth);
        for batch in [1, 3] {
            let pick = pick_best(
                &plans,
                |p| bounds[p[0] as usize],
                |p| checks[p[0] as usize],
                |p| smooth[p[0] as usize],
                batch,
            );
            assert_eq!(
                pick.index, expect,
                "trial {trial}, batch {batch}: {checks:?} {smooth:?}"
            );
            saved += n - pick.checked;
        }
    }
    assert!(saved > 0);
}

/// [`bound_arm_plan`] as it was before it skipped interior samples: every interior sample
/// of every segment whose ends are not deep is evaluated.
fn bound_sampling_everything(
    checker: &ambient_scenes::arm::ArmChecker,
    plan: &[f64],
    dof: usize,
    threshold: f64,
    samples: usize,
) -> (usize, f64, usize) {
    let depth = |q: &[f64]| {
        let d = checker.signed_distance(q);
        if d.is_nan() {
            f64::INFINITY
        } else {
            -d
        }
    };
    let (mut colliding, mut max_pen, mut evaluated) = (0, 0.0f64, 0);
    let rows: Vec<&[f64]> = plan.chunks_exact(dof).collect();
    for (k, q) in rows.iter().enumerate() {
        let pen = depth(q);
        colliding += (pen > threshold) as usize;
        max_pen = max_pen.max(pen);
        if k == 0 {
            continue;
        }
        let a = rows[k - 1];
        let deep = pen > threshold || depth(a) > threshold || {
            (1..=samples).any(|j| {
                let t = j as f64 / (samples + 1) as f64;
                let x: Vec<f64> = a
                    .iter()
                    .zip(q.iter())
                    .map(|(a, b)| a + t * (b - a))
                    .collect();
                evaluated += 1;
                depth(&x) > threshold
            })
        };
        colliding += deep as usize;
    }
    (colliding, max_pen, evaluated)
}

/// The straight joint-space line from the query's start to its goal in `h` waypoints,
/// each coordinate moved by a uniform draw in ±`amplitude` rad.
fn jittered_line(
    query: &ambient_eval::environment::EnvQuery,
    h: usize,
    amplitude: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<f64> {
    let dof = query.start.len();
    (0..h)
        .flat_map(|k| {
            let s = k as f64 / (h - 1) as f64;
            (0..dof)
                .map(|j| {
                    query.start[j]
                        + s * (query.goal[j] - query.start[j])
                        + amplitude * rng.gen_range(-1.0..1.0)
                })
                .collect::<Vec<f64>>()
        })
        .collect()
}

#[test]
fn skipping_interior_samples_the_distance_rate_rules_out_leaves_the_bound_unchanged() {
    use ambient_eval::{bound_arm_plan, SuccessCriteria};
    let scene = ArmScene::default_shelf();
    let env = ArmEnvironment::new(scene.clone());
    let criteria = SuccessCriteria::arm();
    let dof = env.dof();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let h = 40;
    let mut evaluated = 0;
    for query in env.held_out_queries(6, 3).unwrap() {
        for amplitude in [0.0, 0.01, 0.05, 0.2, 0.6] {
            let plan = jittered_line(&query, h, amplitude, &mut rng);
            for samples in [1, 3] {
                let b = bound_arm_plan(scene.checker(), &plan, dof, &criteria, samples);
                let (colliding, max_pen, n) = bound_sampling_everything(
                    scene.checker(),
                    &plan,
                    dof,
                    criteria.penetration_threshold,
                    samples,
                );
                assert_eq!(b.colliding_checks, colliding, "amplitude {amplitude}");
                assert_eq!(b.max_penetration, max_pen);
                evaluated += n;
            }
        }
    }
    assert!(
        evaluated > 100,
        "the plans must exercise the interior samples"
    );
}

#[test]
fn the_batched_bound_is_the_f64_bound_up_to_its_slack_and_never_above_the_check() {
    use ambient_eval::{bound_arm_plan, bound_arm_plan_batched, check_arm_plan, SuccessCriteria};
    use ambient_scenes::arm::BatchChecker;
    let scene = ArmScene::default_shelf();
    let env = ArmEnvironment::new(scene.clone());
    let batch = BatchChecker::new(scene.checker());
    let criteria = SuccessCriteria::arm();
    let dof = env.dof();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let h = 40;
    let (mut plans, mut equal, mut bounded_collisions) = (0, 0, 0);
    for query in env.held_out_queries(8, 4).unwrap() {
        for amplitude in [0.0, 0.01, 0.05, 0.2, 0.6] {
            let plan = jittered_line(&query, h, amplitude, &mut rng);
            let full = check_arm_plan(scene.checker(), &plan, &query.start, &query.goal, &criteria);
            for samples in [0, 1, 3] {
                let fast =
                    bound_arm_plan_batched(scene.checker(), &batch, &plan, dof, &criteria, samples);
                let exact = bound_arm_plan(scene.checker(), &plan, dof, &criteria, samples);
                assert!(fast.holds_for(&full), "{fast:?} above the check {full:?}");
                assert!(
                    fast.colliding_checks <= exact.colliding_checks
                        && fast.max_penetration <= exact.max_penetration
                        && exact.max_penetration - fast.max_penetration < 2e-5,
                    "amplitude {amplitude}: batched {fast:?}, f64 {exact:?}"
                );
                plans += 1;
                equal += usize::from(fast.colliding_checks == exact.colliding_checks);
                bounded_collisions += usize::from(fast.colliding_checks > 0);
            }
        }
    }
    // The slack loses a count only where a depth lies within 1e-5 m of 2 cm.
    assert_eq!(
        equal,
        plans,
        "colliding counts differ on {} of {plans}",
        plans - equal
    );
    assert!(
        bounded_collisions > plans / 4,
        "only {bounded_collisions} of {plans} plans collide"
    );
    // The environment's bound is the batched one.
    let query = &env.held_out_queries(1, 4).unwrap()[0];
    let plan: Vec<f32> = (0..h)
        .flat_map(|k| {
            let s = k as f32 / (h - 1) as f32;
            (0..dof).map(move |j| {
                (query.start[j] + s as f64 * (query.goal[j] - query.start[j])) as f32
                    + 0.4 * (j as f32 - 3.0) * (s * 6.0).sin()
            })
        })
        .collect();
    assert_eq!(
        env.check_bound(&plan, query, &criteria),
        bound_arm_plan_batched(
            scene.checker(),
            &batch,
            &plan,
            dof,
            &criteria,
            ARM_BOUND_SEGMENT_SAMPLES
        )
    );
}
