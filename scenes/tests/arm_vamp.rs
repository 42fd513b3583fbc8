//! The arm collision model against an oracle nobody here wrote: VAMP's `validate()`
//! labels for 399 MotionBenchMaker problems × 200 configurations
//! (`scenes/assets/mbm/panda_mbm_vamp_truth.json.gz`, made with vamp-planner 0.6.4).

use ambient_scenes::arm::mbm::{load_problems, CylinderModel};
use ambient_scenes::arm::{ArmChecker, BatchChecker, Robot};
use rand::{Rng, SeedableRng};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::PathBuf;

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/mbm")
}

#[derive(Deserialize)]
struct Truth {
    problems: HashMap<String, Vec<TruthProblem>>,
}

#[derive(Deserialize)]
struct TruthProblem {
    index: usize,
    configs: Vec<Vec<f64>>,
    free: Vec<bool>,
}

#[test]
fn labels_agree_with_vamp_on_motionbenchmaker() {
    let truth: Truth = serde_json::from_str(
        &ambient_scenes::io::read_text(&assets().join("panda_mbm_vamp_truth.json.gz")).unwrap(),
    )
    .unwrap();
    let problems = load_problems(&assets().join("panda_mbm.json.gz"), CylinderModel::Vamp).unwrap();
    let (mut total, mut agree, mut far) = (0usize, 0usize, Vec::new());
    let mut batch_mismatch = 0usize;
    let mut scenes = 0;
    for p in &problems {
        let Some(t) = truth
            .problems
            .get(&p.scenario)
            .and_then(|v| v.iter().find(|t| t.index == p.index))
        else {
            assert!(!p.valid, "{} {} has no labels", p.scenario, p.index);
            continue;
        };
        scenes += 1;
        let checker = p.scene.checker();
        let batch = BatchChecker::new(checker);
        let fast = batch.is_free_many(&t.configs);
        for ((q, &label), &fast_free) in t.configs.iter().zip(&t.free).zip(&fast) {
            total += 1;
            let ours = checker.is_free(q);
            let d = checker.signed_distance(q);
            // Touching counts as free on both paths; f32 may differ within ~1e-5 m.
            if fast_free != ours && d.abs() > 1e-5 {
                batch_mismatch += 1;
            }
            if ours == label {
                agree += 1;
            } else if d.abs() > 1e-3 {
                far.push((p.scenario.clone(), p.index, q.clone(), label, d));
            }
        }
    }
    assert_eq!(scenes, 399);
    let rate = agree as f64 / total as f64;
    eprintln!(
        "VAMP agreement {agree}/{total} = {rate:.5}; far disagreements {}",
        far.len()
    );
    // Every label: README and docs/RESULTS.md claim 79,800 of 79,800.
    assert_eq!(total, 79_800, "399 problems x 200 configurations");
    assert_eq!(agree, total, "agreement {rate}");
    assert!(
        far.is_empty(),
        "disagreements more than 1 mm from contact: {:?}",
        &far[..far.len().min(5)]
    );
    assert_eq!(
        batch_mismatch, 0,
        "batched and f64 paths disagree away from contact"
    );
}

#[test]
fn self_collision_free_fraction_matches_vamp() {
    // VAMP's README: with obstacles removed about 90.5 % of uniform configurations (its
    // joint limits) are free of self-collision.
    let checker = ArmChecker::new(Robot::panda(), nalgebra::Isometry3::identity(), vec![]);
    let robot = checker.robot();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let n = 20_000;
    let free = (0..n)
        .filter(|_| {
            let q: Vec<f64> = (0..7)
                .map(|i| rng.gen_range(robot.lower()[i]..=robot.upper()[i]))
                .collect();
            checker.is_free(&q)
        })
        .count();
    let frac = free as f64 / n as f64;
    // 3 standard errors of a 20,000-sample proportion is about 0.6 points.
    assert!(
        (frac - 0.905).abs() < 0.01,
        "self-collision-free fraction {frac}"
    );
}
