//! The maze queries checked against parry2d (an independent geometry library) and dense
//! brute-force sampling.

use ambient_scenes::{Aabb, Maze, MazeConfig, QuerySampler, SamplerConfig};
use parry2d_f64::math::{Isometry, Point, Vector};
use parry2d_f64::query::{self, PointQuery};
use parry2d_f64::shape::{Cuboid, Segment};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn parry_boxes(boxes: &[Aabb]) -> Vec<(Isometry<f64>, Cuboid)> {
    boxes
        .iter()
        .map(|b| {
            (
                Isometry::translation(b.center[0], b.center[1]),
                Cuboid::new(Vector::new(b.half_extents[0], b.half_extents[1])),
            )
        })
        .collect()
}

fn mazes() -> Vec<Maze> {
    (0..4)
        .map(|seed| {
            Maze::generate(&MazeConfig {
                seed,
                ..MazeConfig::default()
            })
            .unwrap()
        })
        .collect()
}

#[test]
fn is_free_matches_parry_point_containment() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for maze in mazes() {
        let padded = parry_boxes(maze.padded_walls());
        for _ in 0..100_000 {
            let p = [rng.gen_range(0.0..5.0), rng.gen_range(0.0..5.0)];
            let inside = padded
                .iter()
                .any(|(iso, c)| c.contains_point(iso, &Point::new(p[0], p[1])));
            assert_eq!(maze.is_free(p), !inside, "point {p:?}");
        }
    }
}

#[test]
fn signed_distance_and_penetration_match_parry() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for maze in mazes() {
        for (boxes, padded) in [
            (parry_boxes(maze.walls()), false),
            (parry_boxes(maze.padded_walls()), true),
        ] {
            for _ in 0..20_000 {
                let p = [rng.gen_range(-0.5..5.5), rng.gen_range(-0.5..5.5)];
                let pt = Point::new(p[0], p[1]);
                // Signed distance of each box from parry's projection onto its boundary.
                let expect = boxes
                    .iter()
                    .map(|(iso, c)| {
                        let proj = c.project_point(iso, &pt, false);
                        let d = (proj.point - pt).norm();
                        if proj.is_inside {
                            -d
                        } else {
                            d
                        }
                    })
                    .fold(f64::INFINITY, f64::min);
                let got = if padded {
                    maze.signed_distance_padded(p)
                } else {
                    maze.signed_distance(p)
                };
                assert!((got - expect).abs() < 1e-12, "{p:?}: {got} vs {expect}");
                let pen = if padded {
                    maze.penetration_padded(p)
                } else {
                    maze.penetration(p)
                };
                assert!((pen - (-expect).max(0.0)).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn exact_segment_check_matches_parry_and_dense_sampling() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut hits = 0;
    for maze in mazes() {
        let padded = parry_boxes(maze.padded_walls());
        for _ in 0..20_000 {
            let a = [rng.gen_range(0.0..5.0), rng.gen_range(0.0..5.0)];
            let len = rng.gen_range(0.0..1.5);
            let ang: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let b = [
                (a[0] + len * ang.cos()).clamp(0.0, 5.0),
                (a[1] + len * ang.sin()).clamp(0.0, 5.0),
            ];
            let seg = Segment::new(Point::new(a[0], a[1]), Point::new(b[0], b[1]));
            let parry_hit = padded.iter().any(|(iso, c)| {
                query::intersection_test(&Isometry::identity(), &seg, iso, c).unwrap()
            });
            let free = maze.segment_is_free(a, b);
            assert_eq!(free, !parry_hit, "segment {a:?} -> {b:?}");
            hits += parry_hit as usize;
            // Dense sampling can only under-report collisions: any sampled point in
            // collision must be reported by the exact check.
            let n = 400;
            let sampled_hit = (0..=n).any(|k| {
                let t = k as f64 / n as f64;
                !maze.is_free([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])])
            });
            if sampled_hit {
                assert!(!free, "sampling found a collision the exact check missed");
            }
        }
    }
    assert!(hits > 10_000, "test segments should often collide ({hits})");
}

#[test]
fn free_boxes_cover_the_padded_free_space_and_nothing_else() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for maze in mazes() {
        let boxes = maze.free_boxes();
        assert!(boxes.len() >= 10, "a 5x5 maze has many corridors");
        for _ in 0..200_000 {
            let p = [rng.gen_range(0.0..5.0), rng.gen_range(0.0..5.0)];
            let covered = boxes.iter().any(|b| b.contains_closed(p));
            assert_eq!(covered, maze.is_free(p), "point {p:?}");
        }
        // Consecutive corridor boxes overlap with positive area where they meet, so GCS
        // can pass between them: every box overlaps some other box.
        for (i, a) in boxes.iter().enumerate() {
            let overlaps = boxes.iter().enumerate().any(|(j, b)| {
                j != i
                    && (a.center[0] - b.center[0]).abs() < a.half_extents[0] + b.half_extents[0]
                    && (a.center[1] - b.center[1]).abs() < a.half_extents[1] + b.half_extents[1]
            });
            assert!(overlaps, "free box {i} is isolated");
        }
    }
}

#[test]
fn free_space_is_connected_through_the_boxes() {
    for maze in mazes() {
        let boxes = maze.free_boxes();
        let mut seen = vec![false; boxes.len()];
        let mut stack = vec![0];
        seen[0] = true;
        while let Some(i) = stack.pop() {
            for j in 0..boxes.len() {
                let (a, b) = (&boxes[i], &boxes[j]);
                let overlap = (a.center[0] - b.center[0]).abs()
                    < a.half_extents[0] + b.half_extents[0]
                    && (a.center[1] - b.center[1]).abs() < a.half_extents[1] + b.half_extents[1];
                if !seen[j] && overlap {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        assert!(seen.iter().all(|&s| s), "{}: free space split", maze.name());
    }
}

#[test]
fn sampler_is_seeded_and_uniform_over_free_space() {
    let maze = Maze::default_maze();
    let sampler = QuerySampler::new(&maze, SamplerConfig::default());
    let qs: Vec<_> = (0..2000).map(|i| sampler.query(11, i)).collect();
    let again: Vec<_> = (0..2000).map(|i| sampler.query(11, i)).collect();
    assert_eq!(qs, again);
    assert_ne!(qs[0], sampler.query(12, 0));
    for q in &qs {
        assert!(maze.is_free(q.start) && maze.is_free(q.goal));
        let d = ((q.start[0] - q.goal[0]).powi(2) + (q.start[1] - q.goal[1]).powi(2)).sqrt();
        assert!(d >= 1.0);
    }
    // Uniformity: the fraction of starts in the left half matches the left half's share
    // of free area (binomial 4-sigma band).
    let b = maze.bounds();
    let mid = 0.5 * (b.lower[0] + b.upper[0]);
    let n = 400;
    let (mut left, mut total) = (0usize, 0usize);
    for iy in 0..n {
        for ix in 0..n {
            let p = [
                (ix as f64 + 0.5) * 5.0 / n as f64,
                (iy as f64 + 0.5) * 5.0 / n as f64,
            ];
            if maze.is_free(p) {
                total += 1;
                left += (p[0] < mid) as usize;
            }
        }
    }
    let share = left as f64 / total as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let sampler_pts: Vec<_> = (0..20_000).map(|_| sampler.free_point(&mut rng)).collect();
    let got = sampler_pts.iter().filter(|p| p[0] < mid).count() as f64 / 20_000.0;
    let sigma = (share * (1.0 - share) / 20_000.0).sqrt();
    assert!((got - share).abs() < 4.0 * sigma, "{got} vs {share}");
}

#[test]
fn scene_file_round_trips_and_bad_files_name_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let maze = Maze::default_maze();
    let path = dir.path().join("maze.json");
    maze.save(&path).unwrap();
    let back = Maze::load(&path).unwrap();
    assert_eq!(back.content_hash(), maze.content_hash());
    assert_eq!(back.spec(), maze.spec());
    let other = Maze::generate(&MazeConfig {
        seed: 1,
        ..MazeConfig::default()
    })
    .unwrap();
    assert_ne!(other.content_hash(), maze.content_hash());

    let missing = Maze::load(&dir.path().join("nope.json"))
        .unwrap_err()
        .to_string();
    assert!(
        missing.contains("nope.json") && missing.contains("cannot read"),
        "{missing}"
    );

    std::fs::write(&path, "{ not json").unwrap();
    let corrupt = Maze::load(&path).unwrap_err().to_string();
    assert!(corrupt.contains("maze.json") && corrupt.contains("not a valid scene"));

    let mut spec = maze.spec().clone();
    spec.padding = -1.0;
    std::fs::write(&path, serde_json::to_string(&spec).unwrap()).unwrap();
    let bad = Maze::load(&path).unwrap_err().to_string();
    assert!(bad.contains("`padding`") && bad.contains("-1"), "{bad}");

    let mut spec = maze.spec().clone();
    spec.walls[3].half_extents[1] = 0.0;
    std::fs::write(&path, serde_json::to_string(&spec).unwrap()).unwrap();
    let bad = Maze::load(&path).unwrap_err().to_string();
    assert!(bad.contains("walls[3]"), "{bad}");
}

#[test]
fn the_shipped_default_maze_is_the_generated_one() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/maze-seed0.json");
    let shipped = Maze::load(&path).unwrap();
    assert_eq!(shipped.content_hash(), Maze::default_maze().content_hash());
    assert_eq!(shipped.spec(), Maze::default_maze().spec());
}

/// Parry's penetration depth (projection onto the boundary from inside) of `p` into the
/// deepest box, or 0 outside all of them.
fn parry_depth(boxes: &[(Isometry<f64>, Cuboid)], p: [f64; 2]) -> f64 {
    let pt = Point::new(p[0], p[1]);
    boxes
        .iter()
        .map(|(iso, c)| {
            let proj = c.project_point(iso, &pt, false);
            if proj.is_inside {
                (proj.point - pt).norm()
            } else {
                0.0
            }
        })
        .fold(0.0, f64::max)
}

#[test]
fn segment_max_violation_bounds_parry_depths_along_the_segment() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut deep = 0;
    for maze in mazes() {
        let walls = parry_boxes(maze.walls());
        for _ in 0..5_000 {
            let a = [rng.gen_range(-0.3..5.3), rng.gen_range(-0.3..5.3)];
            let b = [
                a[0] + rng.gen_range(-1.0..1.0),
                a[1] + rng.gen_range(-1.0..1.0),
            ];
            let exact = maze.segment_max_violation(a, b);
            let n = 2000;
            let sampled = (0..=n)
                .map(|k| {
                    let t = k as f64 / n as f64;
                    let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                    parry_depth(&walls, p).max(maze.out_of_bounds_distance(p))
                })
                .fold(0.0, f64::max);
            // Samples can only miss the maximum, by at most the sample spacing.
            let spacing = ((b[0] - a[0]).hypot(b[1] - a[1])) / n as f64;
            assert!(
                exact >= sampled - 1e-12,
                "{a:?}->{b:?}: {exact} < {sampled}"
            );
            assert!(
                exact <= sampled + spacing + 1e-12,
                "{a:?}->{b:?}: {exact} vs {sampled}"
            );
            // Zero violation is exactly the unpadded segment test (in bounds).
            if maze.in_bounds(a) && maze.in_bounds(b) {
                assert_eq!(exact == 0.0, maze.segment_is_free_unpadded(a, b));
            }
            deep += (exact > 0.02) as usize;
        }
    }
    assert!(deep > 1_000, "test segments should often go deep ({deep})");
}
