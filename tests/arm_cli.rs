//! End-to-end: the arm commands (`scene shelf`, `scene mbm`, `collide`, `queries`) as a
//! user runs them, their outputs against the library and VAMP's labels, and bad input.

mod common;

use common::{run_err, run_ok, s};
use serde_json::Value;
use std::path::PathBuf;

use ambient_scenes::arm::ArmScene;

fn mbm_problems() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/mbm/panda_mbm.json")
}

fn read(p: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn shelf_scene_collide_and_queries() {
    let dir = tempfile::tempdir().unwrap();
    let default = dir.path().join("shelf.json");
    run_ok(&["scene", "shelf", "--out", s(&default)]);
    // No seed: the shipped default scene, which is the library's.
    assert_eq!(
        ArmScene::load(&default).unwrap().content_hash(),
        ArmScene::default_shelf().content_hash()
    );
    let seeded = dir.path().join("shelf3.json");
    run_ok(&["scene", "shelf", "--seed", "3", "--out", s(&seeded)]);
    let scene = ArmScene::load(&seeded).unwrap();
    assert_eq!(scene.spec().generator.as_ref().unwrap().seed, 3);

    // Queries: N pairs, each end verified, the straight-line fraction reported.
    let queries = dir.path().join("queries.json");
    let out = run_ok(&[
        "queries",
        "--scene",
        s(&seeded),
        "--n",
        "6",
        "--seed",
        "1",
        "--out",
        s(&queries),
    ]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("already free in"));
    let q = read(&queries);
    assert_eq!(q["queries"].as_array().unwrap().len(), 6);
    assert_eq!(q["scene"]["hash"], scene.content_hash());
    let frac = q["summary"]["straight_line_free_fraction"]
        .as_f64()
        .unwrap();
    assert!((0.0..=1.0).contains(&frac));
    let file = ambient_scenes::arm::files::QueryFile::load(&queries, &scene).unwrap();
    for end in file
        .queries
        .iter()
        .flat_map(|q| [&q.start_end, &q.goal_end])
    {
        let e = scene.robot().end_effector_position(scene.base(), &end.q);
        let err = (0..3)
            .map(|i| (e[i] - end.target[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(err <= 1e-3);
        assert!(scene.checker().signed_distance(&end.q) >= scene.clearance());
    }

    // Collide: the queries' ends are free with the clearance; a config inside the table
    // collides; outputs match the library.
    let configs = dir.path().join("configs.json");
    let mut list: Vec<Vec<f64>> = file.queries.iter().map(|q| q.start.clone()).collect();
    list.push(vec![0.0, 1.5, 0.0, -0.1, 0.0, 1.0, 0.0]); // reaching down through the table
    std::fs::write(&configs, serde_json::to_string(&list).unwrap()).unwrap();
    let result = dir.path().join("collide.json");
    run_ok(&[
        "collide",
        "--scene",
        s(&seeded),
        "--configs",
        s(&configs),
        "--out",
        s(&result),
    ]);
    let r = read(&result);
    let free: Vec<bool> = serde_json::from_value(r["free"].clone()).unwrap();
    let sd: Vec<f64> = serde_json::from_value(r["signed_distance"].clone()).unwrap();
    for (k, q) in list.iter().enumerate() {
        assert_eq!(free[k], scene.checker().is_free(q));
        assert_eq!(sd[k], scene.checker().signed_distance(q));
    }
    assert!(free[..6].iter().all(|f| *f) && !free[6] && sd[6] < 0.0);

    // Bad input: one error line naming file and entry, nothing written.
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "[[0, 0, 0, 0, 0, 0, 0], [0.1, 0.2]]").unwrap();
    let none = dir.path().join("none.json");
    run_err(
        &[
            "collide",
            "--scene",
            s(&seeded),
            "--configs",
            s(&bad),
            "--out",
            s(&none),
        ],
        &["bad.json", "[1]", "2 values"],
    );
    assert!(!none.exists());
    std::fs::write(&bad, "{\"format\": \"ambient-scene/arm\"").unwrap();
    run_err(
        &["queries", "--scene", s(&bad), "--n", "2", "--out", s(&none)],
        &["bad.json"],
    );
    assert!(!none.exists());
}

#[test]
fn motionbenchmaker_import_reproduces_vamp_labels() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("mbm");
    let out = run_ok(&[
        "scene",
        "mbm",
        "--problems",
        s(&mbm_problems()),
        "--cylinders",
        "vamp",
        "--out",
        s(&out_dir),
    ]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("400 problems (399 valid)"));
    let set = ambient_scenes::arm::files::ProblemSet::load(&out_dir.join("problems.json")).unwrap();
    assert_eq!(set.problems.len(), 400);
    // VAMP's labels for one problem of each scenario, through `ambient collide`.
    let truth = read(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("scenes/assets/mbm/panda_mbm_vamp_truth.json"),
    );
    for scenario in ["bookshelf_small", "bookshelf_tall", "table_pick", "cage"] {
        let entry = set
            .problems
            .iter()
            .find(|p| p.scenario == scenario && p.valid)
            .unwrap();
        let labels = truth["problems"][scenario]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["index"].as_u64() == Some(entry.index as u64))
            .unwrap();
        let configs = dir.path().join(format!("{scenario}.json"));
        std::fs::write(&configs, labels["configs"].to_string()).unwrap();
        let result = dir.path().join(format!("{scenario}-out.json"));
        let scene = out_dir.join(&entry.scene);
        run_ok(&[
            "collide",
            "--scene",
            s(&scene),
            "--configs",
            s(&configs),
            "--out",
            s(&result),
        ]);
        assert_eq!(
            read(&result)["free"],
            labels["free"],
            "{scenario} {}",
            entry.index
        );
        // The start and goal of a valid problem are free.
        let loaded = ArmScene::load(&scene).unwrap();
        assert!(loaded.checker().is_free(&entry.start) && loaded.checker().is_free(&entry.goal));
    }
    run_err(
        &[
            "scene",
            "mbm",
            "--problems",
            s(&dir.path().join("missing.json")),
            "--out",
            s(&dir.path().join("x")),
        ],
        &["missing.json"],
    );
}
