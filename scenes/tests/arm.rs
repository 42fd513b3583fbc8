//! The arm environment: primitive distances against parry3d-f64's exact queries, the
//! batched path against the f64 reference, the shelf generator's determinism and
//! invariants, IK verification, query sampling, and clear errors on bad input.

use ambient_scenes::arm::files::{parse_configs, QueryFile};
use ambient_scenes::arm::ik::{self, IkConfig};
use ambient_scenes::arm::mbm::{parse_problems, CylinderModel};
use ambient_scenes::arm::queries::{sample_queries, ArmQueryConfig};
use ambient_scenes::arm::robot::{PANDA_SRDF, PANDA_URDF};
use ambient_scenes::arm::{
    ArmScene, BatchChecker, Obstacle, Robot, Shape, ShelfConfig, TargetClass, PANDA_HOME,
};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use parry3d_f64::query;
use parry3d_f64::shape as pshape;
use rand::{Rng, SeedableRng};
use std::path::Path;

fn rng(seed: u64) -> rand_chacha::ChaCha8Rng {
    rand_chacha::ChaCha8Rng::seed_from_u64(seed)
}

fn random_pose(r: &mut rand_chacha::ChaCha8Rng) -> Isometry3<f64> {
    Isometry3::from_parts(
        Vector3::new(
            r.gen_range(-0.3..0.3),
            r.gen_range(-0.3..0.3),
            r.gen_range(-0.3..0.3),
        )
        .into(),
        UnitQuaternion::from_euler_angles(
            r.gen_range(-3.0..3.0),
            r.gen_range(-1.5..1.5),
            r.gen_range(-3.0..3.0),
        ),
    )
}

/// parry's signed distance of a ball to a convex shape: distance when apart, minus
/// the penetration depth from its contact query when overlapping.
fn parry_signed(
    ball: f64,
    at: &Vector3<f64>,
    shape: &dyn pshape::Shape,
    pose: &Isometry3<f64>,
) -> f64 {
    let b = pshape::Ball::new(ball);
    let bp = Isometry3::translation(at.x, at.y, at.z);
    let c = query::contact(&bp, &b, pose, shape, 10.0)
        .unwrap()
        .expect("within prediction");
    c.dist
}

#[test]
fn sphere_primitive_distances_match_parry() {
    let mut r = rng(3);
    let mut worst = 0.0f64;
    let mut inside = 0;
    for k in 0..4000 {
        let pose = random_pose(&mut r);
        let (ours, theirs): (Shape, Box<dyn pshape::Shape>) = match k % 4 {
            0 => {
                let h = [
                    r.gen_range(0.02..0.3),
                    r.gen_range(0.02..0.3),
                    r.gen_range(0.02..0.3),
                ];
                (
                    Shape::Box { half_extents: h },
                    Box::new(pshape::Cuboid::new(h.into())),
                )
            }
            1 => {
                let (rad, len) = (r.gen_range(0.02..0.2), r.gen_range(0.05..0.5));
                // parry's cylinder is along y: rotate ours (along z) to match.
                (
                    Shape::Cylinder {
                        radius: rad,
                        length: len,
                    },
                    Box::new(pshape::Cylinder::new(0.5 * len, rad)),
                )
            }
            2 => {
                let (rad, len) = (r.gen_range(0.02..0.2), r.gen_range(0.05..0.5));
                (
                    Shape::Capsule {
                        radius: rad,
                        length: len,
                    },
                    Box::new(pshape::Capsule::new(
                        Point3::new(0.0, 0.0, -0.5 * len),
                        Point3::new(0.0, 0.0, 0.5 * len),
                        rad,
                    )),
                )
            }
            _ => {
                let rad = r.gen_range(0.02..0.3);
                (
                    Shape::Sphere { radius: rad },
                    Box::new(pshape::Ball::new(rad)),
                )
            }
        };
        // parry's cylinder axis is y; ours is z.
        let parry_pose = if k % 4 == 1 {
            pose * UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0)
        } else {
            pose
        };
        let radius = r.gen_range(0.01..0.1);
        let c = pose.translation.vector
            + Vector3::new(
                r.gen_range(-0.25..0.25),
                r.gen_range(-0.25..0.25),
                r.gen_range(-0.25..0.25),
            );
        let o = Obstacle { shape: ours, pose };
        let d = o.signed_distance(&c) - radius;
        let p = parry_signed(radius, &c, theirs.as_ref(), &parry_pose);
        inside += usize::from(d < 0.0);
        worst = worst.max((d - p).abs());
        // The gradient is a unit vector pointing to increasing distance.
        let (_, g) = o.signed_distance_and_gradient(&c);
        let step = o.signed_distance(&(c + 1e-6 * g)) - o.signed_distance(&c);
        assert!(
            (g.norm() - 1.0).abs() < 1e-9 && step > 0.0,
            "gradient at case {k}"
        );
    }
    assert!(inside > 600, "only {inside} penetrating cases");
    eprintln!("{inside} of 4000 penetrating; largest difference {worst:e} m");
    assert!(worst < 1e-9, "largest difference from parry {worst}");
}

/// `n` configurations drawn uniformly within the robot's joint limits.
fn random_configs(robot: &Robot, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut r = rng(seed);
    (0..n)
        .map(|_| {
            (0..robot.dof())
                .map(|i| r.gen_range(robot.lower()[i]..=robot.upper()[i]))
                .collect()
        })
        .collect()
}

#[test]
fn batched_penetration_depth_matches_the_f64_signed_distance() {
    // The shelf's boxes plus one primitive of every other kind inside the arm's reach,
    // so each of the kernel's four distance functions is measured.
    let scene = ArmScene::default_shelf();
    let mut obstacles = scene.checker().obstacles().to_vec();
    let at = |x: f64, y: f64, z: f64, roll: f64| {
        Isometry3::from_parts(
            Vector3::new(x, y, z).into(),
            UnitQuaternion::from_euler_angles(roll, 0.3, 0.0),
        )
    };
    obstacles.push(Obstacle {
        shape: Shape::Cylinder {
            radius: 0.08,
            length: 0.5,
        },
        pose: at(0.3, -0.4, 0.5, 0.7),
    });
    obstacles.push(Obstacle {
        shape: Shape::Capsule {
            radius: 0.06,
            length: 0.4,
        },
        pose: at(-0.3, 0.3, 0.6, 1.1),
    });
    obstacles.push(Obstacle {
        shape: Shape::Sphere { radius: 0.12 },
        pose: at(0.0, 0.45, 0.4, 0.0),
    });
    let checker =
        ambient_scenes::arm::ArmChecker::new(scene.robot().clone(), *scene.base(), obstacles);
    let configs = random_configs(checker.robot(), 4000, 17);
    for batch in [
        BatchChecker::new(&checker),
        BatchChecker::new(&checker).portable(),
    ] {
        let fast = batch.penetration_many(&configs);
        let (mut worst, mut deep, mut by_kind) = (0.0f64, 0, [0usize; 5]);
        for (q, &f) in configs.iter().zip(&fast) {
            let exact = (-checker.signed_distance(q)).max(0.0);
            worst = worst.max((exact - f as f64).abs());
            if exact > 0.02 {
                deep += 1;
                // Which contact is deepest: self (index 4) or an obstacle's shape kind.
                let c = checker.clearance(q);
                let s = c
                    .spheres
                    .iter()
                    .min_by(|a, b| a.minimum().total_cmp(&b.minimum()))
                    .unwrap();
                let kind = match (s.self_collision < s.environment, s.obstacle) {
                    (true, _) | (false, None) => 4,
                    (false, Some(o)) => match checker.obstacles()[o].shape {
                        Shape::Box { .. } => 0,
                        Shape::Cylinder { .. } => 1,
                        Shape::Capsule { .. } => 2,
                        Shape::Sphere { .. } => 3,
                    },
                };
                by_kind[kind] += 1;
            }
        }
        eprintln!("deeper than 2 cm: {deep} of 4000, by deepest contact {by_kind:?}; largest difference {worst:e} m");
        assert!(worst < 5e-6, "batched depth differs from f64 by {worst} m");
        assert!(
            by_kind.iter().all(|&n| n >= 10),
            "every contact kind measured: {by_kind:?}"
        );
    }
}

#[test]
fn batched_kinematics_and_labels_match_the_f64_reference() {
    let scene = ArmScene::default_shelf();
    let checker = scene.checker();
    let robot = scene.robot();
    let batch = BatchChecker::new(checker);
    let portable = BatchChecker::new(checker).portable();
    let configs = random_configs(robot, 4000, 11);
    let mut worst = 0.0f64;
    for block in configs.chunks(8).take(100) {
        let refs: Vec<&[f64]> = block.iter().map(|q| q.as_slice()).collect();
        let fast = batch.sphere_centers_block(&refs);
        for (q, lane) in block.iter().zip(&fast) {
            for (c, f) in robot.sphere_centers(scene.base(), q).iter().zip(lane) {
                for i in 0..3 {
                    worst = worst.max((c[i] - f[i] as f64).abs());
                }
            }
        }
    }
    assert!(worst < 1e-5, "batched sphere centres differ by {worst} m");
    let a = batch.is_free_many(&configs);
    let b = portable.is_free_many(&configs);
    let mut free = 0;
    for ((q, x), y) in configs.iter().zip(&a).zip(&b) {
        let exact = checker.is_free(q);
        free += usize::from(exact);
        if checker.signed_distance(q).abs() > 1e-5 {
            assert_eq!(*x, exact, "AVX2 path at {q:?}");
            assert_eq!(*y, exact, "portable path at {q:?}");
        }
    }
    assert!(
        free > 200 && free < 3800,
        "{free} of 4000 free: both labels exercised"
    );
    // The per-link detail and the culled contacts agree with the overall distance.
    for q in &configs[..50] {
        let per_link = checker.clearance(q).per_link(robot.links().len());
        let d = checker.signed_distance(q);
        assert_eq!(per_link.iter().copied().fold(f64::INFINITY, f64::min), d);
        let poses = robot.link_poses(scene.base(), q);
        let centers = robot.sphere_centers_from(&poses);
        let near = checker.contacts_within(&poses, &centers, 0.05);
        let closest = near
            .iter()
            .map(|c| c.distance)
            .fold(f64::INFINITY, f64::min);
        if d < 0.05 {
            assert_eq!(closest, d, "contacts_within misses the closest pair");
        } else {
            assert!(near.is_empty());
        }
    }
    // Partial blocks and the any-collides question.
    for k in 1..8 {
        let refs: Vec<&[f64]> = configs[..k].iter().map(|q| q.as_slice()).collect();
        let any = refs.iter().any(|q| !checker.is_free(q));
        assert_eq!(batch.any_collision_block(&refs), any);
        assert_eq!(&batch.is_free_block(&refs)[..k], &a[..k]);
    }
}

#[test]
fn batched_motion_checks_match_the_f64_reference_at_the_same_configurations() {
    let scene = ArmScene::default_shelf();
    let checker = scene.checker();
    let robot = scene.robot();
    let spacing = 1.0 / 32.0;
    let mut r = rng(12);
    let (mut free, mut blocked, mut touching) = (0, 0, 0);
    for _ in 0..400 {
        // Short and long motions from a free configuration.
        let a: Vec<f64> = loop {
            let q: Vec<f64> = (0..7)
                .map(|i| r.gen_range(robot.lower()[i]..=robot.upper()[i]))
                .collect();
            if checker.is_free(&q) {
                break q;
            }
        };
        let reach = r.gen_range(0.01..2.5);
        let b: Vec<f64> = (0..7)
            .map(|i| (a[i] + r.gen_range(-reach..=reach)).clamp(robot.lower()[i], robot.upper()[i]))
            .collect();
        let len = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            .sqrt();
        // The documented configurations: 8 n of them at fractions k / (8 n), k = 1..=8 n.
        let n = ((len / (8.0 * spacing)).ceil() as usize).max(1);
        let points: Vec<Vec<f64>> = (1..=8 * n)
            .map(|k| {
                let t = k as f64 / (8 * n) as f64;
                a.iter().zip(&b).map(|(x, y)| x + t * (y - x)).collect()
            })
            .collect();
        assert!(len / (8 * n) as f64 <= spacing + 1e-12);
        let exact = points.iter().all(|q| checker.is_free(q));
        let near_contact = points
            .iter()
            .any(|q| checker.signed_distance(q).abs() < 1e-5);
        for batch in [
            BatchChecker::new(checker),
            BatchChecker::new(checker).portable(),
        ] {
            let fast = batch.motion_is_free(&a, &b, spacing);
            if near_contact {
                touching += 1;
            } else {
                assert_eq!(fast, exact, "motion {a:?} -> {b:?}");
            }
        }
        if exact {
            free += 1;
        } else {
            blocked += 1;
        }
    }
    assert!(
        free > 40 && blocked > 40,
        "{free} free, {blocked} blocked motions"
    );
    assert!(
        touching < 8,
        "{touching} checks within f32 rounding of contact"
    );
}

#[test]
fn shelf_generator_is_deterministic_and_keeps_its_invariants() {
    for seed in [0u64, 1, 2, 5] {
        let cfg = ShelfConfig {
            seed,
            ..ShelfConfig::default()
        };
        let a = ArmScene::generate_shelf(&cfg).unwrap();
        let b = ArmScene::generate_shelf(&cfg).unwrap();
        assert_eq!(a.to_json(), b.to_json(), "seed {seed} not deterministic");
        assert_eq!(a.content_hash(), b.content_hash());
        let spec = a.spec();
        let count = |p: &str| {
            spec.obstacles
                .iter()
                .filter(|o| o.name.starts_with(p))
                .count()
        };
        let objects = count("object_");
        assert!(
            (3..=10).contains(&objects),
            "seed {seed}: {objects} objects"
        );
        let bins = count("bin_") / 5;
        assert!((1..=2).contains(&bins), "seed {seed}: {bins} bins");
        let levels = count("shelf_board_") - 1;
        let columns = count("shelf_wall_") - 1;
        assert!((2..=4).contains(&levels) && (1..=3).contains(&columns));
        assert_eq!(
            a.points_of_interest(TargetClass::ShelfCavity).len(),
            levels * columns
        );
        assert_eq!(a.points_of_interest(TargetClass::BinInterior).len(), bins);
        // Home is free with the clearance; every class has a reachable target.
        assert!(a.checker().signed_distance(&PANDA_HOME) >= a.clearance());
        assert!(ambient_scenes::arm::shelf::rejection(&a, &cfg, 99).is_none());
        // Points of interest hold no obstacle centre and no object overlaps another.
        for poi in &spec.points_of_interest {
            let c = poi.point_at([0.0; 3]);
            for o in a.checker().obstacles() {
                assert!(
                    o.signed_distance(&c) > 0.0,
                    "seed {seed}: {} centre inside an obstacle",
                    poi.name
                );
            }
        }
        // Round trip through the file format.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.json");
        a.save(&path).unwrap();
        assert_eq!(
            ArmScene::load(&path).unwrap().content_hash(),
            a.content_hash()
        );
    }
    let s0 = ArmScene::default_shelf();
    let s1 = ArmScene::generate_shelf(&ShelfConfig {
        seed: 1,
        ..ShelfConfig::default()
    })
    .unwrap();
    assert_ne!(s0.content_hash(), s1.content_hash());
}

#[test]
fn ik_solutions_verify_and_queries_are_reproducible() {
    let scene = ArmScene::default_shelf();
    let mut r = rng(2);
    let cfg = IkConfig::default();
    // Up to the scene validator's 20 targets per class: the default shelf was accepted
    // because each class has a reachable IK solution, so a class with none fails here.
    let mut solved = Vec::new();
    for class in TargetClass::ALL {
        for _ in 0..ShelfConfig::default().validation_targets {
            let p = ambient_scenes::arm::queries::sample_target(&scene, class, &mut r).unwrap();
            assert!(scene
                .points_of_interest(class)
                .iter()
                .any(|poi| poi.contains(&p)));
            if let Some(sol) = ik::solve(scene.checker(), &p, scene.clearance(), &cfg, &mut r) {
                let e = scene.robot().end_effector_position(scene.base(), &sol.q);
                assert!((e - p).norm() <= 1e-3);
                assert!(scene.checker().signed_distance(&sol.q) >= scene.clearance());
                assert!(scene.robot().within_limits(&sol.q));
                solved.push(class);
                break;
            }
        }
    }
    assert_eq!(
        solved,
        TargetClass::ALL,
        "IK solved a target in these classes only"
    );
    let qcfg = ArmQueryConfig::default();
    let a = sample_queries(&scene, 6, 4, &qcfg);
    let b = sample_queries(&scene, 3, 4, &qcfg);
    assert_eq!(a.len(), 6);
    assert_eq!(
        &a[..3],
        &b[..],
        "a prefix of a longer run is the same queries"
    );
    for q in &a {
        scene.check_query_configuration(&q.start, "start").unwrap();
        scene.check_query_configuration(&q.goal, "goal").unwrap();
        for end in [&q.start_end, &q.goal_end] {
            assert!(end.position_error <= 1e-3 && end.clearance >= scene.clearance());
        }
    }
    // A query file round-trips and is re-validated against its scene.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("q.json");
    let file = QueryFile::new(&scene, 4, qcfg, 6, a.clone());
    ambient_scenes::arm::files::write_json_atomic(&path, &file).unwrap();
    assert_eq!(QueryFile::load(&path, &scene).unwrap().queries, a);
    let mut bad = file.clone();
    bad.queries[0].goal[2] = f64::NAN;
    // serde_json writes NaN as null: the reader refuses it, naming the entry.
    ambient_scenes::arm::files::write_json_atomic(&path, &bad).unwrap();
    assert!(QueryFile::load(&path, &scene).is_err());
    let mut bad = file;
    bad.queries[1].start[3] = 1.0; // joint 4's upper limit is 0.0873 rad
    ambient_scenes::arm::files::write_json_atomic(&path, &bad).unwrap();
    let msg = QueryFile::load(&path, &scene).unwrap_err().to_string();
    assert!(
        msg.contains("queries[1].start") && msg.contains("panda_joint4") && msg.contains("limits"),
        "{msg}"
    );
}

fn expect_err<T: std::fmt::Debug, E: std::fmt::Display>(r: Result<T, E>, parts: &[&str]) {
    let msg = r.expect_err("should fail").to_string();
    for p in parts {
        assert!(msg.contains(p), "error {msg:?} lacks {p:?}");
    }
}

#[test]
fn bad_input_gets_one_clear_error() {
    let u = Path::new("r.urdf");
    let s = Path::new("r.srdf");
    // URDF: not XML, a mesh collision, a missing parent link, an unknown end effector.
    expect_err(
        Robot::from_urdf_srdf("<robot", u, PANDA_SRDF, s, "panda_hand"),
        &["r.urdf"],
    );
    let meshy = PANDA_URDF.replacen(
        "<sphere radius=\"0.08\"></sphere>",
        "<mesh filename=\"x.obj\"></mesh>",
        1,
    );
    expect_err(
        Robot::from_urdf_srdf(&meshy, u, PANDA_SRDF, s, "panda_hand"),
        &["r.urdf", "link[panda_link0].collision[0]", "spheres"],
    );
    let orphan = PANDA_URDF.replacen(
        "<parent link=\"panda_link0\">",
        "<parent link=\"nowhere\">",
        1,
    );
    expect_err(
        Robot::from_urdf_srdf(&orphan, u, PANDA_SRDF, s, "panda_hand"),
        &["joint[panda_joint1].parent", "nowhere"],
    );
    expect_err(
        Robot::from_urdf_srdf(PANDA_URDF, u, PANDA_SRDF, s, "gripper"),
        &["end_effector", "gripper"],
    );
    // SRDF: malformed, unknown link, missing attribute.
    expect_err(
        Robot::from_urdf_srdf(PANDA_URDF, u, "<robot><x", s, "panda_hand"),
        &["r.srdf"],
    );
    let unknown =
        r#"<robot name="p"><disable_collisions link1="panda_link0" link2="ghost"/></robot>"#;
    expect_err(
        Robot::from_urdf_srdf(PANDA_URDF, u, unknown, s, "panda_hand"),
        &["r.srdf", "disable_collisions[0].link2", "ghost"],
    );
    let missing = r#"<robot name="p"><disable_collisions link1="panda_link0"/></robot>"#;
    expect_err(
        Robot::from_urdf_srdf(PANDA_URDF, u, missing, s, "panda_hand"),
        &["disable_collisions[0].link2", "missing"],
    );
    // Scene files.
    let good = ArmScene::default_shelf().to_json();
    let p = Path::new("scene.json");
    expect_err(ArmScene::from_json("{", p), &["scene.json"]);
    let neg = good.replacen("\"radius\": ", "\"radius\": -", 1);
    if neg != good {
        expect_err(
            ArmScene::from_json(&neg, p),
            &["scene.json", "shape.radius", "-"],
        );
    }
    let quat = good.replacen(
        "\"quat_xyzw\": [\n        0.0,",
        "\"quat_xyzw\": [\n        3.0,",
        1,
    );
    expect_err(
        ArmScene::from_json(&quat, p),
        &["scene.json", "robot.base", "quaternion"],
    );
    let model = good.replacen("\"model\": \"panda\"", "\"model\": \"ur5\"", 1);
    expect_err(ArmScene::from_json(&model, p), &["robot.model", "ur5"]);
    // MotionBenchMaker problems: wrong joint count, wrong robot.
    let mbm = r#"{"robot": "panda", "joints": ["panda_joint1","panda_joint2","panda_joint3","panda_joint4","panda_joint5","panda_joint6","panda_joint7"],
      "problems": {"cage": [{"problem": "cage", "index": 3, "valid": true, "start": [0,0,0], "goals": [[0,0,0,0,0,0,0]]}]}}"#;
    expect_err(
        parse_problems(mbm, Path::new("p.json"), CylinderModel::Exact),
        &["p.json", "problems.cage[0].start", "7 finite"],
    );
    expect_err(
        parse_problems(
            &mbm.replace("\"panda\"", "\"fetch\""),
            Path::new("p.json"),
            CylinderModel::Exact,
        ),
        &["robot", "fetch"],
    );
    // Configuration lists: wrong length, not numbers (NaN is not JSON).
    let robot = Robot::panda();
    expect_err(
        parse_configs("[[0,0,0,0,0,0,0],[1,2]]", Path::new("c.json"), &robot),
        &["c.json", "[1]", "2 values"],
    );
    expect_err(
        parse_configs("[[0,0,0,0,0,0,NaN]]", Path::new("c.json"), &robot),
        &["c.json"],
    );
    // A configuration with NaN or outside the limits, checked as a query end.
    let scene = ArmScene::default_shelf();
    let mut q = PANDA_HOME.to_vec();
    q[1] = f64::NAN;
    expect_err(
        scene.check_query_configuration(&q, "--start"),
        &["--start[1]", "panda_joint2", "not finite"],
    );
    q[1] = 5.0;
    expect_err(
        scene.check_query_configuration(&q, "--start"),
        &["--start[1]", "limits"],
    );
    expect_err(
        scene.check_query_configuration(&q[..3], "--goal"),
        &["--goal", "3 values"],
    );
    // Shelf config with a reversed range.
    let cfg = ShelfConfig {
        depth: [0.4, 0.2],
        ..ShelfConfig::default()
    };
    expect_err(ArmScene::generate_shelf(&cfg), &["depth", "min <= max"]);
}

#[test]
fn the_shipped_default_shelf_is_the_generated_one() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/shelf-seed0.json");
    let shipped = ArmScene::load(&path).unwrap();
    assert_eq!(shipped.to_json(), ArmScene::default_shelf().to_json());
}

#[test]
fn culled_signed_distance_equals_the_full_clearance_minimum_bit_for_bit() {
    // The shelf and, for other shapes (cylinders), a few MotionBenchMaker scenes; random
    // configurations in the joint limits, and near-contact ones between them.
    let mut scenes = vec![ArmScene::default_shelf().checker().clone()];
    let problems = ambient_scenes::arm::mbm::load_problems(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/mbm/panda_mbm.json.gz"),
        CylinderModel::Vamp,
    )
    .unwrap();
    scenes.extend(
        problems
            .iter()
            .step_by(50)
            .map(|p| p.scene.checker().clone()),
    );
    let mut r = rng(23);
    let (mut negative, mut total) = (0, 0);
    for checker in &scenes {
        let robot = checker.robot();
        for _ in 0..300 {
            let q: Vec<f64> = (0..7)
                .map(|i| r.gen_range(robot.lower()[i]..=robot.upper()[i]))
                .collect();
            let full = checker.clearance(&q).minimum();
            assert_eq!(
                checker.signed_distance(&q).to_bits(),
                full.to_bits(),
                "{q:?}"
            );
            negative += (full < 0.0) as usize;
            total += 1;
        }
    }
    // Both signs are exercised.
    assert!(
        negative > total / 10 && negative < total * 9 / 10,
        "{negative} of {total}"
    );
    let mut q = PANDA_HOME.to_vec();
    q[3] = f64::NAN;
    assert!(scenes[0].signed_distance(&q).is_nan());
}

#[test]
fn segment_penetration_verdicts_hold_at_every_finely_sampled_configuration() {
    // Random short segments in the shelf, many grazing or entering obstacles: an Ok
    // verdict means no sample of a 1/2000 spacing penetrates more than allowed; an Err
    // names a parameter where the penetration exceeds allowed − resolution.
    let scene = ArmScene::default_shelf();
    let checker = scene.checker();
    let robot = scene.robot();
    let mut r = rng(31);
    let (allowed, resolution) = (0.02, 1e-4);
    let (mut ok, mut deep) = (0, 0);
    while ok < 40 || deep < 40 {
        let a: Vec<f64> = (0..7)
            .map(|i| r.gen_range(robot.lower()[i]..=robot.upper()[i]))
            .collect();
        let b: Vec<f64> = a.iter().map(|x| x + r.gen_range(-0.3..0.3)).collect();
        let at = |t: f64| -> Vec<f64> { a.iter().zip(&b).map(|(x, y)| x + t * (y - x)).collect() };
        match checker.segment_penetration(&a, &b, allowed, resolution) {
            Ok(deepest) => {
                let worst = (0..=2000)
                    .map(|k| checker.signed_distance(&at(k as f64 / 2000.0)))
                    .fold(f64::INFINITY, f64::min);
                assert!(worst >= -allowed, "{worst} after Ok");
                assert!(
                    deepest <= (-worst).max(0.0) + 1e-12,
                    "{deepest} deeper than {worst}"
                );
                ok += 1;
            }
            Err(e) => {
                let d = checker.signed_distance(&at(e.t));
                assert!(d + allowed < resolution + 1e-12 && (e.penetration + d).abs() < 1e-12);
                deep += 1;
            }
        }
    }
}
