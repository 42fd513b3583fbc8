//! The metrics against closed forms, SciPy (an independent implementation, run in the
//! project's venv) and crafted maze plans.

use std::path::PathBuf;
use std::process::Command;

use ambient_eval::{
    check_maze_plan, clopper_pearson, pareto_front, plot_pareto, select_best, ParetoPoint,
    ParetoSeries, Smoothness, SuccessCriteria,
};
use ambient_scenes::Maze;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn sample_poly(coeffs: &[&[f64]], horizon: usize) -> Vec<f64> {
    let mut plan = Vec::new();
    for k in 0..horizon {
        let t = k as f64 / (horizon - 1) as f64;
        for c in coeffs {
            plan.push(c.iter().rev().fold(0.0, |acc, a| acc * t + a));
        }
    }
    plan
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn a_cubic_is_reproduced_exactly() {
    // x(t) = c0 + c1 t + c2 t² + c3 t³: a = 2 c2 + 6 c3 t, ∫₀¹ a² = 4c2² + 12c2c3 + 12c3².
    let dims: [&[f64]; 2] = [&[0.3, -1.0, 2.5, -4.0], &[1.0, 0.5, -0.7, 1.9]];
    let expect: f64 = dims
        .iter()
        .map(|c| 4.0 * c[2] * c[2] + 12.0 * c[2] * c[3] + 12.0 * c[3] * c[3])
        .sum();
    for horizon in [4, 5, 7, 64, 100] {
        let got = Smoothness::new(horizon).of_plan(&sample_poly(&dims, horizon), 2);
        assert!(rel(got, expect) < 1e-9, "H={horizon}: {got} vs {expect}");
    }
}

#[test]
fn a_quintic_converges_at_the_splines_order() {
    // x(t) = t⁵ − 2t³ + t: a = 20t³ − 12t, ∫₀¹ a² = 400/7 − 96 + 48.
    let c: [&[f64]; 1] = [&[0.0, 1.0, 0.0, -2.0, 0.0, 1.0]];
    let expect = 400.0 / 7.0 - 96.0 + 48.0;
    let err = |h: usize| rel(Smoothness::new(h).of_plan(&sample_poly(&c, h), 1), expect);
    // A cubic spline cannot reproduce a quintic: the error shrinks with the knot spacing
    // (at least second order, so it falls ≥ 3.5× per halving) and is small at H = 64.
    let (e1, e2, e3) = (err(17), err(33), err(65));
    assert!(e1 / e2 > 3.5 && e2 / e3 > 3.5, "errors {e1} {e2} {e3}");
    assert!(e3 < 1e-3, "H = 65: {e3}");
    // …and the quadratic and straight-line cases are exact.
    let q: [&[f64]; 1] = [&[1.0, -3.0, 2.0]];
    assert!(rel(Smoothness::new(3).of_plan(&sample_poly(&q, 3), 1), 16.0) < 1e-12);
    assert!(Smoothness::new(2).of_plan(&[0.0, 5.0], 1).abs() < 1e-12);
}

fn venv_python() -> PathBuf {
    let venv = std::env::var_os("AMBIENT_VENV")
        .or_else(|| std::env::var_os("VIRTUAL_ENV"))
        .expect("run through `cargo xtask test` (needs the venv with SciPy)");
    PathBuf::from(venv).join("bin").join("python")
}

#[test]
fn smoothness_and_intervals_match_scipy() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (horizon, dof) = (64, 2);
    let mut plans: Vec<Vec<f64>> = Vec::new();
    for k in 0..20 {
        // Random walks (RRT-like jitter) and smooth random curves.
        let mut p = vec![0.0; horizon * dof];
        for i in 1..horizon {
            for d in 0..dof {
                let step = if k % 2 == 0 {
                    rng.gen_range(-0.1..0.1)
                } else {
                    0.05 * (i as f64 * 0.1 + d as f64).sin()
                };
                p[i * dof + d] = p[(i - 1) * dof + d] + step;
            }
        }
        plans.push(p);
    }
    let cases: Vec<(u64, u64)> = vec![
        (0, 10),
        (5, 10),
        (10, 10),
        (995, 1000),
        (3, 1000),
        (57, 100),
    ];
    let dir = tempfile::tempdir().unwrap();
    let req = dir.path().join("req.json");
    let body =
        serde_json::json!({ "horizon": horizon, "dof": dof, "plans": plans, "intervals": cases });
    std::fs::write(&req, body.to_string()).unwrap();
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../python/ambient_ref/check_metrics.py");
    let out = Command::new(venv_python())
        .arg(&script)
        .arg(&req)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reply: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let s = Smoothness::new(horizon);
    for (plan, want) in plans.iter().zip(reply["smoothness"].as_array().unwrap()) {
        let want = want.as_f64().unwrap();
        let got = s.of_plan(plan, dof);
        assert!(rel(got, want) < 1e-6, "{got} vs SciPy {want}");
    }
    for ((k, n), want) in cases.iter().zip(reply["intervals"].as_array().unwrap()) {
        let ci = clopper_pearson(*k, *n, 0.95);
        let (lo, hi) = (want[0].as_f64().unwrap(), want[1].as_f64().unwrap());
        assert!(
            (ci.lower - lo).abs() < 1e-8 && (ci.upper - hi).abs() < 1e-8,
            "{k}/{n}: {ci:?} vs ({lo}, {hi})"
        );
    }
}

#[test]
fn clopper_pearson_matches_known_values() {
    // 0/n and n/n have closed forms: 1 − (α/2)^(1/n) and (α/2)^(1/n).
    let edge = 0.025f64.powf(0.1);
    let ci = clopper_pearson(0, 10, 0.95);
    assert_eq!(ci.lower, 0.0);
    assert!((ci.upper - (1.0 - edge)).abs() < 1e-12);
    let ci = clopper_pearson(10, 10, 0.95);
    assert!((ci.lower - edge).abs() < 1e-12 && ci.upper == 1.0);
    // 5/10: the textbook interval (0.1871, 0.8129), symmetric about 1/2.
    let ci = clopper_pearson(5, 10, 0.95);
    assert!((ci.lower - 0.1871).abs() < 5e-5 && (ci.upper - 0.8129).abs() < 5e-5);
    assert!((ci.lower + ci.upper - 1.0).abs() < 1e-12);
    // 995/1000 (the paper's table quotes 99.5 +0.3 −0.7 %, i.e. about (0.988, 0.998)).
    let ci = clopper_pearson(995, 1000, 0.95);
    assert!((ci.lower - 0.98837).abs() < 5e-5 && (ci.upper - 0.99837).abs() < 5e-5);
}

/// A plan along straight segments through `corners`, `h` waypoints in all.
fn polyline(corners: &[[f64; 2]], h: usize) -> Vec<f64> {
    let per = (h - 1) / (corners.len() - 1);
    let mut plan = Vec::new();
    for k in 0..h {
        let seg = (k / per).min(corners.len() - 2);
        let s = (k - seg * per) as f64 / per as f64;
        let (a, b) = (corners[seg], corners[seg + 1]);
        plan.extend([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]);
    }
    plan
}

/// Two horizontally adjacent cell centres with a wall between them, found from the
/// scene rather than assumed.
fn walled_neighbours(maze: &Maze) -> ([f64; 2], [f64; 2]) {
    (0..5)
        .flat_map(|j| (0..4).map(move |i| [i as f64 + 0.5, j as f64 + 0.5]))
        .map(|a| (a, [a[0] + 1.0, a[1]]))
        .find(|(a, b)| !maze.segment_is_free_unpadded(*a, *b))
        .expect("the maze has an interior vertical wall")
}

#[test]
fn a_plan_through_a_wall_fails_and_one_1mm_inside_the_goal_ball_succeeds() {
    let maze = Maze::default_maze();
    let crit = SuccessCriteria::default();
    let (a, b) = walled_neighbours(&maze);
    let through = polyline(&[a, b], 64);
    let c = check_maze_plan(&maze, &through, a, b, &crit);
    assert!(
        !c.success && c.colliding_checks > 0 && c.max_penetration > 0.04,
        "{c:?}"
    );

    // A short free move, ending 1 mm inside the 0.15 m goal ball: success; 1 mm outside:
    // failure, with the same collision record.
    let start = [a[0], a[1] - 0.2];
    let goal = [a[0], a[1] + 0.2];
    for (miss, ok) in [(0.149, true), (0.151, false)] {
        let end = [goal[0] + miss, goal[1]];
        let plan = polyline(&[start, end], 64);
        let c = check_maze_plan(&maze, &plan, start, goal, &crit);
        assert_eq!(c.success, ok, "goal miss {miss}: {c:?}");
        assert_eq!(c.colliding_checks, 0);
        assert!((c.goal_error - miss).abs() < 1e-12);
    }
    // A plan whose two waypoints are free but whose segment cuts a wall's corner fails:
    // only the exact segment test sees it. Taken at the first wall corner with free
    // space on both sides.
    let (p, q) = maze
        .walls()
        .iter()
        .map(|w| {
            let hi = w.max();
            ([hi[0] + 0.01, hi[1] - 0.02], [hi[0] - 0.02, hi[1] + 0.01])
        })
        .find(|(p, q)| maze.violation(*p) == 0.0 && maze.violation(*q) == 0.0)
        .expect("some wall corner has free space on both sides");
    let c = check_maze_plan(&maze, &[p[0], p[1], q[0], q[1]], p, q, &crit);
    assert!(c.colliding_checks == 1 && !c.success, "{c:?}");
    // Leaving the bounds is a violation even where no wall is.
    let out = check_maze_plan(
        &maze,
        &[-1.0, -1.0, -1.0, -0.9],
        [-1.0, -1.0],
        [-1.0, -0.9],
        &crit,
    );
    assert!(!out.success && out.colliding_checks == 3);
}

#[test]
fn best_of_n_picks_the_right_candidate_on_a_crafted_batch() {
    let maze = Maze::default_maze();
    let crit = SuccessCriteria::default();
    let (a, b) = walled_neighbours(&maze);
    let start = [a[0], a[1] - 0.3];
    let goal = [a[0], a[1] + 0.3];
    let h = 64;
    let smooth = polyline(&[start, goal], h);
    // The same path with a zig-zag: collision-free, successful, rougher.
    let mut jitter = smooth.clone();
    for k in 1..h - 1 {
        jitter[2 * k] += if k % 2 == 0 { 0.02 } else { -0.02 };
    }
    let through = polyline(&[a, b], h);
    let shallow = polyline(&[[a[0], a[1]], [a[0] + 0.47, a[1]]], h); // 2 cm into the wall
    let candidates = [
        through.clone(),
        jitter.clone(),
        smooth.clone(),
        shallow.clone(),
    ];
    let s = Smoothness::new(h);
    let checks: Vec<_> = candidates
        .iter()
        .map(|p| check_maze_plan(&maze, p, start, goal, &crit))
        .collect();
    let sm: Vec<f64> = candidates.iter().map(|p| s.of_plan(p, 2)).collect();
    assert!(sm[1] > 100.0 * sm[2].max(1e-12));
    assert_eq!(select_best(&checks, &sm), 2, "{checks:?} {sm:?}");
    // Without the smooth one the jittery (still collision-free) plan wins.
    assert_eq!(select_best(&checks[..2], &sm[..2]), 1);
    // Among colliding plans, fewer colliding checks wins, then less penetration.
    let (c0, c3) = (checks[0], checks[3]);
    assert!(c0.colliding_checks > 0 && c3.colliding_checks > 0);
    let expect =
        if (c3.colliding_checks, c3.max_penetration) < (c0.colliding_checks, c0.max_penetration) {
            1
        } else {
            0
        };
    assert_eq!(select_best(&[c0, c3], &[sm[0], sm[3]]), expect);
    let mut tie = c0;
    tie.max_penetration = c0.max_penetration / 2.0;
    assert_eq!(select_best(&[c0, tie], &[0.0, 1e9]), 1);
}

#[test]
fn pareto_front_and_plot_files() {
    let pts = [(0.99, 60.0), (0.995, 31.0), (0.6, 30.0), (0.9, 70.0)];
    assert_eq!(pareto_front(&pts), vec![2, 1]);
    let dir = tempfile::tempdir().unwrap();
    let mk = |label: &str, s: f64, y: f64| ParetoPoint {
        label: label.into(),
        success: s,
        success_ci: clopper_pearson((s * 1000.0) as u64, 1000, 0.95),
        smoothness: y,
        smoothness_se: 1.0,
    };
    let series = vec![
        ParetoSeries {
            name: "co-training".into(),
            points: vec![mk("α=0.01", 0.97, 50.0), mk("α=0.1", 0.99, 62.0)],
        },
        ParetoSeries {
            name: "Ambient".into(),
            points: vec![mk("σ=0.05", 0.98, 30.0), mk("σ=0.2", 0.9, 28.0)],
        },
    ];
    let (svg, png) = (dir.path().join("p.svg"), dir.path().join("p.png"));
    plot_pareto(&series, &[("D_p (GCS)".into(), 25.0)], "maze", &svg, &png).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg") && text.contains("co-training") && text.contains("σ=0.05"));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // Only the two plots remain: the temporary files were renamed into place.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}
