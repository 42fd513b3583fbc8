//! Native RRT and RRTConnect: valid, exact-endpoint paths on the maze and in higher
//! dimensions, reproducible by seed; time parameterisation respects the limits.

use ambient_planners::prelude::*;
use ambient_planners::time_param::time_parameterize;
use ambient_scenes::{Maze, MazeConfig, QuerySampler, SamplerConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn maze_si(maze: &Maze) -> (MazeValidity<'_>, BoxSpace<2>) {
    let b = maze.bounds();
    (MazeValidity::new(maze), BoxSpace::new(b.lower, b.upper))
}

fn check_planner(planner: &dyn Planner<2>) {
    for seed in 0..3 {
        let maze = Maze::generate(&MazeConfig {
            seed,
            ..MazeConfig::default()
        })
        .unwrap();
        let (checker, space) = maze_si(&maze);
        let si = SpaceInformation::new(space, &checker, &checker);
        let sampler = QuerySampler::new(&maze, SamplerConfig::default());
        for i in 0..100 {
            let q = sampler.query(seed, i);
            let mut rng = ChaCha8Rng::seed_from_u64(i);
            let path = planner
                .solve(&si, q.start, q.goal, &Termination::default(), &mut rng)
                .unwrap_or_else(|e| panic!("{} query {i}: {e}", planner.name()));
            assert_eq!(path.states[0], q.start);
            assert_eq!(*path.states.last().unwrap(), q.goal);
            for w in path.states.windows(2) {
                assert!(maze.segment_is_free(w[0], w[1]), "{:?}", w);
            }
            let mut rng = ChaCha8Rng::seed_from_u64(i);
            let again = planner
                .solve(&si, q.start, q.goal, &Termination::default(), &mut rng)
                .unwrap();
            assert_eq!(path, again, "same seed, same path");
        }
    }
}

#[test]
fn rrt_paths_are_valid_exact_and_seeded() {
    check_planner(&Rrt::new(RrtConfig {
        range: 0.3,
        goal_bias: 0.05,
    }));
}

#[test]
fn rrt_connect_paths_are_valid_exact_and_seeded() {
    check_planner(&RrtConnect::new(RrtConnectConfig {
        range: 0.3,
        ..Default::default()
    }));
}

#[test]
fn rrt_connect_on_halton_samples_is_valid_and_the_plain_sequence_ignores_the_seed() {
    use ambient_planners::rrt_connect::StateSampler;
    for sampler in [StateSampler::Halton, StateSampler::HaltonShifted] {
        check_planner(&RrtConnect::new(RrtConnectConfig {
            range: 0.3,
            sampler,
            ..Default::default()
        }));
    }
    // The plain sequence is the same on every search (VAMP's reset per problem); the
    // shifted one is chosen by the seed.
    let maze = Maze::generate(&MazeConfig::default()).unwrap();
    let (checker, space) = maze_si(&maze);
    let si = SpaceInformation::new(space, &checker, &checker);
    let q = QuerySampler::new(&maze, SamplerConfig::default()).query(0, 1);
    let solve = |sampler, seed| {
        let planner = RrtConnect::new(RrtConnectConfig {
            range: 0.3,
            sampler,
            ..Default::default()
        });
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        planner.search(&si, q.start, q.goal, &Termination::default(), &mut rng)
    };
    let (a, b) = (
        solve(StateSampler::Halton, 1),
        solve(StateSampler::Halton, 2),
    );
    assert!(
        a.iterations > 1,
        "the query needs a search, not one straight motion"
    );
    assert_eq!(a, b);
    let shifted: Vec<_> = (1..6)
        .map(|s| solve(StateSampler::HaltonShifted, s))
        .collect();
    assert!(shifted.iter().any(|s| s.path != shifted[0].path));
    // The trees hold every state the path was joined from.
    let [n0, n1] = a.tree_sizes;
    assert!(n0 >= 1 && n1 >= 1 && a.path.unwrap().states.len() < n0 + n1);
}

#[test]
fn halton_points_are_stratified_in_every_base_plain_or_shifted() {
    use ambient_planners::halton::Halton;
    let space = BoxSpace::new([0.0; 3], [1.0; 3]);
    // Bases 3, 5, 7: points k = 0 … b^k − 1 of coordinate i are b^k evenly spaced
    // points of the circle [0, 1) (one per cell of width b^-k unshifted, still b^-k
    // apart after any shift modulo 1). The sequence starts at k = 1, so its first
    // b^k − 1 points leave exactly one double gap, where point 0 would be.
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for mut h in [Halton::<3>::new(None), Halton::<3>::randomised(&mut rng)] {
        let points: Vec<[f64; 3]> = (0..242).map(|_| h.next(&space)).collect();
        for (i, (base, k)) in [(3usize, 5u32), (5, 3), (7, 2)].into_iter().enumerate() {
            let n = base.pow(k);
            let mut x: Vec<f64> = points[..n - 1].iter().map(|p| p[i]).collect();
            x.sort_by(f64::total_cmp);
            let mut gaps: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]) * n as f64).collect();
            gaps.push((1.0 + x[0] - x[n - 2]) * n as f64);
            let doubles = gaps.iter().filter(|g| (*g - 2.0).abs() < 1e-6).count();
            let singles = gaps.iter().filter(|g| (*g - 1.0).abs() < 1e-6).count();
            assert_eq!(
                (doubles, singles),
                (1, n - 2),
                "base {base}: gaps × n {gaps:?}"
            );
        }
    }
}

#[test]
fn invalid_endpoints_and_iteration_limits_are_clear_errors() {
    let maze = Maze::default_maze();
    let (checker, space) = maze_si(&maze);
    let si = SpaceInformation::new(space, &checker, &checker);
    let rrt = Rrt::new(RrtConfig::default());
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let t = Termination::default();
    let e = rrt
        .solve(&si, [0.0, 0.0], [0.5, 0.5], &t, &mut rng)
        .unwrap_err();
    assert!(matches!(e, PlanError::InvalidStart(_)));
    let e = rrt
        .solve(&si, [0.5, 0.5], [9.0, 0.5], &t, &mut rng)
        .unwrap_err();
    assert!(matches!(e, PlanError::InvalidGoal(_)));
    let tight = Termination {
        max_iterations: 3,
        time_limit_s: 10.0,
    };
    let e = rrt
        .solve(&si, [0.5, 0.5], [4.5, 4.5], &tight, &mut rng)
        .unwrap_err();
    assert_eq!(e, PlanError::IterationLimit { iterations: 3 });
    assert_eq!(
        e.to_string(),
        "no solution after 3 iterations (the iteration cap)"
    );
}

/// A 7-D box world with a slab obstacle that leaves a window: the planners are generic
/// over dimension, as the 7-DoF arm will need.
struct Slab7;
impl StateValidityChecker<7> for Slab7 {
    fn is_valid(&self, q: &[f64; 7]) -> bool {
        // Obstacle: 0.4 < q0 < 0.6 unless every other coordinate is in the window.
        !(q[0] > 0.4 && q[0] < 0.6 && q[1..].iter().any(|&x| !(0.3..=0.7).contains(&x)))
    }
}

#[test]
fn planners_work_in_seven_dimensions() {
    let checker = Slab7;
    let motion = DiscreteMotionValidator {
        checker: &checker,
        resolution: 0.005,
    };
    let si = SpaceInformation::new(BoxSpace::new([0.0; 7], [1.0; 7]), &checker, &motion);
    let start = [0.1, 0.1, 0.9, 0.1, 0.9, 0.1, 0.9];
    let goal = [0.9, 0.9, 0.1, 0.9, 0.1, 0.9, 0.1];
    let planners: [&dyn Planner<7>; 2] = [
        &Rrt::new(RrtConfig {
            range: 0.2,
            goal_bias: 0.05,
        }),
        &RrtConnect::new(RrtConnectConfig {
            range: 0.2,
            ..Default::default()
        }),
    ];
    for p in planners {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let path = p
            .solve(&si, start, goal, &Termination::default(), &mut rng)
            .unwrap();
        assert_eq!(path.states[0], start);
        assert_eq!(*path.states.last().unwrap(), goal);
        for w in path.states.windows(2) {
            // Check densely and independently of the planner's validator.
            for k in 0..=1000 {
                let t = k as f64 / 1000.0;
                let q: [f64; 7] = std::array::from_fn(|i| w[0][i] + t * (w[1][i] - w[0][i]));
                assert!(checker.is_valid(&q), "{} crossed the slab", p.name());
            }
        }
    }
}

#[test]
fn time_parameterisation_respects_per_axis_limits_and_resampling_is_uniform() {
    let maze = Maze::default_maze();
    let (checker, space) = maze_si(&maze);
    let si = SpaceInformation::new(space, &checker, &checker);
    let sampler = QuerySampler::new(&maze, SamplerConfig::default());
    let rrt = Rrt::new(RrtConfig {
        range: 0.3,
        goal_bias: 0.05,
    });
    for i in 0..50 {
        let q = sampler.query(5, i);
        let mut rng = ChaCha8Rng::seed_from_u64(i);
        let path = rrt
            .solve(&si, q.start, q.goal, &Termination::default(), &mut rng)
            .unwrap();
        let timed = time_parameterize(&path.states, &[1.0, 1.0]);
        // Duration is the sum of per-segment L∞ lengths at 1 m/s.
        let linf: f64 = path
            .states
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).abs().max((w[1][1] - w[0][1]).abs()))
            .sum();
        assert!((timed.duration() - linf).abs() < 1e-9);
        let plan = timed.resample_uniform(64);
        assert_eq!(plan.len(), 64);
        assert_eq!(plan.waypoint(0), &q.start[..]);
        assert_eq!(plan.waypoint(63), &q.goal[..]);
        let dt = plan.duration() / 63.0;
        for k in 1..64 {
            assert!((plan.times()[k] - plan.times()[k - 1] - dt).abs() < 1e-9);
            let (a, b) = (plan.waypoint(k - 1), plan.waypoint(k));
            for d in 0..2 {
                assert!((b[d] - a[d]).abs() <= dt * 1.0 + 1e-9, "axis {d} too fast");
            }
        }
        // Resampled waypoints lie on the original path, which is collision-free.
        for k in 0..64 {
            let p = plan.waypoint(k);
            assert!(maze.is_free([p[0], p[1]]));
        }
    }
}

#[test]
fn kd_tree_nearest_matches_linear_scan() {
    use ambient_planners::nearest::{KdTree, LinearNearest};
    use rand::Rng;
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut kd = KdTree::<3>::new();
    let mut lin = LinearNearest::<3>::new();
    for n in 0..3000 {
        // Some duplicates and grid-aligned points to exercise ties.
        let p: [f64; 3] = if n % 50 == 7 {
            *lin.get(n / 2)
        } else {
            std::array::from_fn(|_| {
                (rng.gen_range(0.0..10.0f64) * 4.0).round() / 4.0
                    + rng.gen_range(0.0..1e-3) * (n % 2) as f64
            })
        };
        kd.push(p);
        lin.push(p);
        let q: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..11.0));
        assert_eq!(kd.nearest(&q), lin.nearest(&q), "after {n} points");
    }
    assert_eq!(KdTree::<2>::new().nearest(&[0.0, 0.0]), None);
}

#[test]
fn shortcutting_never_lengthens_and_keeps_maze_paths_exactly_free() {
    use ambient_planners::shortcut::{simplify, SimplifyConfig};
    let maze = Maze::default_maze();
    let (checker, space) = maze_si(&maze);
    let si = SpaceInformation::new(space, &checker, &checker);
    let sampler = QuerySampler::new(&maze, SamplerConfig::default());
    let planner = Rrt::new(RrtConfig {
        range: 0.3,
        ..RrtConfig::default()
    });
    let (mut before, mut after) = (0.0, 0.0);
    for i in 0..100 {
        let q = sampler.query(0, i);
        let mut rng = ChaCha8Rng::seed_from_u64(i);
        let raw = planner
            .solve(&si, q.start, q.goal, &Termination::default(), &mut rng)
            .unwrap();
        let cfg = SimplifyConfig::default();
        let (short, stats) = simplify(&si, &raw, &cfg, &mut ChaCha8Rng::seed_from_u64(i));
        assert_eq!(short.states[0], q.start);
        assert_eq!(*short.states.last().unwrap(), q.goal);
        assert!(short.length() <= raw.length(), "query {i} lengthened");
        assert!(stats.motion_checks > 0);
        // The maze's exact segment test, not the validator the simplifier used.
        for w in short.states.windows(2) {
            assert!(maze.segment_is_free(w[0], w[1]), "query {i}: {w:?}");
        }
        let (again, _) = simplify(&si, &raw, &cfg, &mut ChaCha8Rng::seed_from_u64(i));
        assert_eq!(short, again, "same seed, same path");
        before += raw.length();
        after += short.length();
    }
    // RRT's zig-zags are mostly removed.
    assert!(after < 0.8 * before, "{after} vs {before}");
}
