//! End-to-end: the arm commands (`scene shelf`, `scene mbm`, `collide`, `queries`) as a
//! user runs them, their outputs against the library and VAMP's labels, and bad input.

mod common;

use common::{python_json, run_err, run_ok, s};
use serde_json::Value;
use std::path::{Path, PathBuf};

use ambient_scenes::arm::ArmScene;

fn mbm_problems() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/mbm/panda_mbm.json.gz")
}

/// A JSON file, plain or gzipped (VAMP's shipped labels).
fn read(p: &std::path::Path) -> Value {
    serde_json::from_str(&ambient_scenes::io::read_text(p).unwrap()).unwrap()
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
            .join("scenes/assets/mbm/panda_mbm_vamp_truth.json.gz"),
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

/// The first `per` problems of each scenario of the shipped MBM file.
fn mbm_subset(dir: &std::path::Path, per: usize) -> PathBuf {
    subset_of(&mbm_problems(), dir, per)
}

/// The first `per` problems of each scenario of the problems file `file`, written in `dir`.
fn subset_of(file: &Path, dir: &Path, per: usize) -> PathBuf {
    let mut data = read(file);
    for (_, list) in data["problems"].as_object_mut().unwrap() {
        list.as_array_mut().unwrap().truncate(per);
    }
    let name = file
        .file_name()
        .unwrap()
        .to_string_lossy()
        .replace(".gz", "");
    let path = dir.join(format!("subset-{name}"));
    std::fs::write(&path, data.to_string()).unwrap();
    path
}

#[test]
fn mbm_benchmark_plans_several_problem_files_in_one_run() {
    // The shipped scenarios beside the three unseen ones: VAMP's times exist for the
    // first four only, and the comparison says so by covering their problems alone.
    let dir = tempfile::tempdir().unwrap();
    let unseen = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/assets/mbm/panda_mbm_unseen.json.gz");
    let (a, b) = (mbm_subset(dir.path(), 2), subset_of(&unseen, dir.path(), 2));
    let out = dir.path().join("both.json");
    let stdout = run_ok(&[
        "bench",
        "mbm",
        "--problems",
        s(&a),
        "--problems",
        s(&b),
        "--seed",
        "7",
        "--out",
        s(&out),
    ])
    .stdout;
    let stdout = String::from_utf8_lossy(&stdout);
    assert!(
        stdout.contains(&format!("{} + {}", s(&a), s(&b))),
        "{stdout}"
    );
    let r = read(&out);
    let names: Vec<&str> = r["scenarios"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(
        names,
        [
            "bookshelf_small",
            "bookshelf_tall",
            "bookshelf_thin",
            "box",
            "cage",
            "table_pick",
            "table_under_pick"
        ]
    );
    assert_eq!(r["problems"].as_array().unwrap().len(), 14);
    assert_eq!(r["summary"]["solved"], 14, "{}", r["summary"]);
    let vamp: Vec<&str> = r["vamp"]["scenarios"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(
        vamp,
        ["bookshelf_small", "bookshelf_tall", "cage", "table_pick"]
    );
    assert_eq!(r["vamp"]["problems"], 8);
    run_err(
        &[
            "bench",
            "mbm",
            "--problems",
            s(&a),
            "--problems",
            s(&dir.path().join("none.json")),
            "--out",
            s(&dir.path().join("x.json")),
        ],
        &["none.json"],
    );
}

#[test]
fn mbm_benchmark_runs_on_procedural_scenes_beside_ompl() {
    let dir = tempfile::tempdir().unwrap();
    let mut args: Vec<String> = Vec::new();
    let mut scenes = Vec::new();
    for seed in [101, 102] {
        let scene = dir.path().join(format!("shelf{seed}.json"));
        let queries = dir.path().join(format!("q{seed}.json"));
        run_ok(&[
            "scene",
            "shelf",
            "--seed",
            &seed.to_string(),
            "--out",
            s(&scene),
        ]);
        run_ok(&[
            "queries",
            "--scene",
            s(&scene),
            "--n",
            "4",
            "--seed",
            "1",
            "--out",
            s(&queries),
        ]);
        args.extend([
            "--scene".into(),
            s(&scene).into(),
            "--queries".into(),
            s(&queries).into(),
        ]);
        scenes.push((ArmScene::load(&scene).unwrap(), read(&queries)));
    }
    let bench = |planner: &str, out: &Path| {
        let mut a: Vec<&str> = vec!["bench", "mbm", "--planner", planner, "--seed", "3"];
        a.extend(args.iter().map(String::as_str));
        a.extend(["--out", s(out)]);
        String::from_utf8_lossy(&run_ok(&a).stdout).to_string()
    };
    let (native, ompl) = (dir.path().join("native.json"), dir.path().join("ompl.json"));
    let stdout = bench("native-rrt-connect", &native);
    assert!(
        stdout.contains("on 2 scenes (8 problems)") && stdout.contains("8 / 8 solved"),
        "{stdout}"
    );
    assert!(bench("ompl-rrt-connect", &ompl).contains("8 / 8 solved"));
    for (file, planner) in [(&native, "native-rrt-connect"), (&ompl, "ompl-rrt-connect")] {
        let r = read(file);
        assert_eq!(r["planner"], planner);
        assert!(
            r.get("vamp").is_none(),
            "no VAMP times exist for these scenes"
        );
        let rows = r["problems"].as_array().unwrap();
        assert_eq!(rows.len(), 8);
        // Every problem is its scene's query, in file order, and every returned motion
        // is free by the scene's own f64 checker at 1/64 rad (half the planner's spacing).
        for (k, row) in rows.iter().enumerate() {
            let (scene, queries) = &scenes[k / 4];
            assert_eq!(row["scenario"], scene.name());
            let q = &queries["queries"][k % 4];
            let path: Vec<Vec<f64>> = serde_json::from_value(row["path"].clone()).unwrap();
            assert_eq!(serde_json::to_value(&path[0]).unwrap(), q["start"]);
            assert_eq!(
                serde_json::to_value(path.last().unwrap()).unwrap(),
                q["goal"]
            );
            for w in path.windows(2) {
                let d = w[0]
                    .iter()
                    .zip(&w[1])
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let n = (d * 64.0).ceil().max(1.0) as usize;
                for i in 0..=n {
                    let t = i as f64 / n as f64;
                    let c: Vec<f64> = w[0]
                        .iter()
                        .zip(&w[1])
                        .map(|(a, b)| a + t * (b - a))
                        .collect();
                    assert!(
                        scene.checker().is_free(&c),
                        "{planner} {k}: collides at t = {t}"
                    );
                }
            }
        }
        let names: Vec<&str> = r["scenarios"]
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        assert_eq!(names, ["shelf-seed101", "shelf-seed102"]);
        for sc in r["scenarios"].as_object().unwrap().values() {
            assert_eq!(
                (sc["problems"].as_u64(), sc["solved"].as_u64()),
                (Some(4), Some(4))
            );
        }
    }
    assert!(stdout.contains("| shelf-seed101 | 4 | 4 |"), "{stdout}");
    // One query file per scene, or a clear error.
    let (scene, queries) = (
        dir.path().join("shelf101.json"),
        dir.path().join("q101.json"),
    );
    run_err(
        &[
            "bench",
            "mbm",
            "--scene",
            s(&scene),
            "--scene",
            s(&scene),
            "--queries",
            s(&queries),
            "--out",
            s(&dir.path().join("x.json")),
        ],
        &["2 --scene files but 1 --queries files"],
    );
}

#[test]
fn mbm_benchmark_and_classical_planning() {
    let dir = tempfile::tempdir().unwrap();
    let truth = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/assets/mbm/panda_mbm_vamp_truth.json.gz");
    // Native RRTConnect with simplification on every valid problem.
    let report = dir.path().join("native.json");
    let out = run_ok(&[
        "bench",
        "mbm",
        "--problems",
        s(&mbm_problems()),
        "--simplify",
        "--seed",
        "2",
        "--vamp-truth",
        s(&truth),
        "--out",
        s(&report),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("399 / 399 solved"), "{stdout}");
    assert!(stdout.contains("VAMP on the same 399 problems"), "{stdout}");
    let r = read(&report);
    assert_eq!(r["planner"], "native-rrt-connect");
    assert_eq!(r["config"]["seed"], 2);
    let problems = ambient_scenes::arm::mbm::load_problems(
        &mbm_problems(),
        ambient_scenes::arm::mbm::CylinderModel::Vamp,
    )
    .unwrap();
    let rows = r["problems"].as_array().unwrap();
    assert_eq!(rows.len(), 399);
    for (row, p) in rows.iter().zip(problems.iter().filter(|p| p.valid)) {
        assert_eq!(row["scenario"], p.scenario.as_str());
        let path: Vec<Vec<f64>> = serde_json::from_value(row["path"].clone()).unwrap();
        assert_eq!(path[0], p.start);
        assert_eq!(path[path.len() - 1], p.goal);
        assert!(row["length"].as_f64().unwrap() <= row["raw_length"].as_f64().unwrap());
        assert!(row["simplify_us"].as_f64().unwrap() > 0.0);
    }
    assert!(r["vamp"]["plan_median_ratio"].as_f64().unwrap() > 0.0);
    // Per scenario: every scenario of the problems, its count, and our median recomputed
    // here from the rows (VAMP's times are the truth file's).
    let scenarios = r["vamp"]["scenarios"].as_object().unwrap();
    let mut names: Vec<&str> = rows
        .iter()
        .map(|r| r["scenario"].as_str().unwrap())
        .collect();
    names.dedup();
    names.sort();
    names.dedup();
    assert_eq!(
        scenarios.keys().map(String::as_str).collect::<Vec<_>>(),
        names
    );
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    let mut counted = 0;
    for (name, sc) in scenarios {
        let ours: Vec<f64> = rows
            .iter()
            .filter(|r| r["scenario"] == name.as_str())
            .map(|r| r["plan_us"].as_f64().unwrap())
            .collect();
        counted += ours.len();
        assert_eq!(sc["problems"].as_u64(), Some(ours.len() as u64), "{name}");
        let m = median(ours);
        assert!(
            (sc["plan_us"]["median"].as_f64().unwrap() - m).abs() <= 1e-9 * m,
            "{name}"
        );
        let ratio = m / sc["vamp_plan_us"]["median"].as_f64().unwrap();
        assert!((sc["plan_median_ratio"].as_f64().unwrap() - ratio).abs() <= 1e-9 * ratio);
        assert!(
            stdout.contains(&format!("| {name} | {} |", sc["problems"])),
            "{stdout}"
        );
    }
    assert_eq!(counted as u64, r["vamp"]["problems"].as_u64().unwrap());
    assert!(["avx512", "avx2", "baseline"].contains(&r["cpu"]["simd"].as_str().unwrap()));
    assert!(stdout.contains("CPU: "), "{stdout}");

    // OMPL's RRTConnect on a subset: the same problems solved.
    let subset = mbm_subset(dir.path(), 3);
    let ompl = dir.path().join("ompl.json");
    let out = run_ok(&[
        "bench",
        "mbm",
        "--problems",
        s(&subset),
        "--planner",
        "ompl-rrt-connect",
        "--vamp-truth",
        "none",
        "--out",
        s(&ompl),
    ]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("12 / 12 solved"));
    let o = read(&ompl);
    assert!(o["problems"]
        .as_array()
        .unwrap()
        .iter()
        .all(|p| p["callbacks"].as_u64().unwrap() > 0));
    assert!(o.get("vamp").is_none());

    // One query of an imported scene through `plan-classical`, timed and resampled.
    let mbm = dir.path().join("mbm");
    run_ok(&[
        "scene",
        "mbm",
        "--problems",
        s(&subset),
        "--cylinders",
        "vamp",
        "--out",
        s(&mbm),
    ]);
    let set = ambient_scenes::arm::files::ProblemSet::load(&mbm.join("problems.json")).unwrap();
    let entry = set
        .problems
        .iter()
        .find(|p| p.valid && p.scenario == "cage")
        .unwrap();
    let scene_path = mbm.join(&entry.scene);
    let join = |q: &[f64]| {
        q.iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(",")
    };
    let (start, goal) = (join(&entry.start), join(&entry.goal));
    let plan = dir.path().join("plan.json");
    run_ok(&[
        "plan-classical",
        "--scene",
        s(&scene_path),
        "--start",
        &start,
        "--goal",
        &goal,
        "--simplify",
        "--horizon",
        "32",
        "--seed",
        "5",
        "--out",
        s(&plan),
    ]);
    let f = read(&plan);
    assert_eq!(f["format"], "ambient-plan/arm");
    let waypoints: Vec<Vec<f64>> = serde_json::from_value(f["waypoints"].clone()).unwrap();
    let times: Vec<f64> = serde_json::from_value(f["times"].clone()).unwrap();
    let path: Vec<Vec<f64>> = serde_json::from_value(f["path"].clone()).unwrap();
    assert_eq!((waypoints.len(), times.len()), (32, 32));
    assert!(times.windows(2).all(|w| w[1] > w[0]));
    assert_eq!((&waypoints[0], &waypoints[31]), (&entry.start, &entry.goal));
    let scene = ArmScene::load(&scene_path).unwrap();
    let arm =
        ambient_planners::arm_validity::ArmValidity::new(scene.checker(), 1.0 / 32.0).unwrap();
    assert!(path
        .windows(2)
        .all(|w| arm.check_motion_slice(&w[0], &w[1])));
    // Same seed, same plan.
    let again = dir.path().join("again.json");
    run_ok(&[
        "plan-classical",
        "--scene",
        s(&scene_path),
        "--start",
        &start,
        "--goal",
        &goal,
        "--simplify",
        "--horizon",
        "32",
        "--seed",
        "5",
        "--out",
        s(&again),
    ]);
    assert_eq!(read(&again)["path"], f["path"]);

    // Bad input: one clear error, nothing written.
    let bad = dir.path().join("bad.json");
    run_err(
        &[
            "plan-classical",
            "--scene",
            s(&scene_path),
            "--start",
            "0,0,0",
            "--goal",
            &goal,
            "--out",
            s(&bad),
        ],
        &["--start", "3 values"],
    );
    run_err(
        &[
            "plan-classical",
            "--scene",
            s(&scene_path),
            "--start",
            &start,
            "--goal",
            &goal,
            "--horizon",
            "1",
            "--out",
            s(&bad),
        ],
        &["--horizon"],
    );
    run_err(
        &[
            "bench",
            "mbm",
            "--problems",
            s(&dir.path().join("missing.json")),
            "--out",
            s(&bad),
        ],
        &["missing.json"],
    );
    assert!(!bad.exists());
}

#[test]
fn trajopt_pipeline_on_a_query_file() {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("shelf.json");
    run_ok(&["scene", "shelf", "--out", s(&scene_path)]);
    let queries = dir.path().join("queries.json");
    run_ok(&[
        "queries",
        "--scene",
        s(&scene_path),
        "--n",
        "4",
        "--seed",
        "2",
        "--out",
        s(&queries),
    ]);
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    for (out, workers) in [(&one, "1"), (&two, "2")] {
        run_ok(&[
            "trajopt",
            "--scene",
            s(&scene_path),
            "--queries",
            s(&queries),
            "--workers",
            workers,
            "--out",
            s(out),
        ]);
    }
    let (a, b) = (
        read(&one.join("results.json")),
        read(&two.join("results.json")),
    );
    assert_eq!(a["queries"].as_array().unwrap().len(), 4);
    // Deterministic whatever the thread count (timings aside).
    for (x, y) in a["queries"]
        .as_array()
        .unwrap()
        .iter()
        .zip(b["queries"].as_array().unwrap())
    {
        assert_eq!(x["status"], y["status"]);
        assert_eq!(x["path"], y["path"]);
    }
    let scene = ArmScene::load(&scene_path).unwrap();
    let file = ambient_scenes::arm::files::QueryFile::load(&queries, &scene).unwrap();
    let mut solved = 0;
    for (r, q) in a["queries"].as_array().unwrap().iter().zip(&file.queries) {
        if r["status"] != "solved" {
            continue;
        }
        solved += 1;
        let path: Vec<Vec<f64>> = serde_json::from_value(r["path"].clone()).unwrap();
        assert_eq!(path.len(), 100);
        assert_eq!((&path[0], &path[99]), (&q.start, &q.goal));
        assert!(path
            .iter()
            .all(|p| scene.checker().signed_distance(p) >= 0.0));
        assert!(r["objective"].as_f64().unwrap() > 0.0);
    }
    assert!(solved >= 3, "{solved} of 4 solved");
    // The Drake reference on the same file: the same rows, judged by our checks.
    let drake = dir.path().join("drake");
    run_ok(&[
        "trajopt",
        "--scene",
        s(&scene_path),
        "--queries",
        s(&queries),
        "--solver",
        "drake",
        "--drake-solver",
        "snopt",
        "--time-limit",
        "5",
        "--out",
        s(&drake),
    ]);
    let d = read(&drake.join("results.json"));
    assert_eq!(
        (d["solver"].as_str(), d["drake"]["solver"].as_str()),
        (Some("drake"), Some("snopt"))
    );
    for (r, q) in d["queries"].as_array().unwrap().iter().zip(&file.queries) {
        let status = r["status"].as_str().unwrap();
        assert!(
            [
                "solved",
                "not_converged",
                "uncertified",
                "infeasible",
                "solver_failed",
                "plan_failed"
            ]
            .contains(&status),
            "{status}"
        );
        if status == "solved" {
            let path: Vec<Vec<f64>> = serde_json::from_value(r["path"].clone()).unwrap();
            assert_eq!((&path[0], &path[99]), (&q.start, &q.goal));
            assert!(path
                .iter()
                .all(|p| scene.checker().signed_distance(p) >= 0.0));
        }
    }
    // Queries sampled in another scene: one clear error, nothing written.
    let other = dir.path().join("shelf5.json");
    run_ok(&["scene", "shelf", "--seed", "5", "--out", s(&other)]);
    let bad = dir.path().join("bad");
    run_err(
        &[
            "trajopt",
            "--scene",
            s(&other),
            "--queries",
            s(&queries),
            "--out",
            s(&bad),
        ],
        &["queries.json"],
    );
    assert!(!bad.join("results.json").exists());
}

/// Checks every plan of an arm dataset against its own query, independently of the
/// generator: exact ends, at most the robot's velocity limits between waypoints, and
/// no waypoint deeper than `max_penetration` (m) by the f64 checker.
fn check_arm_plans(ds: &ambient_datasets::Dataset, scene: &ArmScene, max_penetration: f64) {
    let v = scene.robot().velocity_limits();
    let h = ds.horizon();
    for smp in ds.iter() {
        let q = |k: usize| -> Vec<f64> {
            smp.plan[k * 7..(k + 1) * 7]
                .iter()
                .map(|&x| x as f64)
                .collect()
        };
        assert_eq!(&smp.plan[..7], smp.start);
        assert_eq!(&smp.plan[(h - 1) * 7..], smp.goal);
        let dt = smp.duration as f64 / (h - 1) as f64;
        for k in 1..h {
            let (a, b) = (q(k - 1), q(k));
            for j in 0..7 {
                // f32 storage: allow its rounding on top of the limit.
                assert!(
                    (b[j] - a[j]).abs() <= v[j] * dt * (1.0 + 1e-4) + 1e-5,
                    "joint {j} at waypoint {k}: {} rad in {dt} s over {} rad/s",
                    (b[j] - a[j]).abs(),
                    v[j]
                );
            }
        }
        for k in 0..h {
            let d = scene.checker().signed_distance(&q(k));
            assert!(
                d >= -max_penetration,
                "waypoint {k} is {d} m from the obstacles"
            );
        }
        let [a, b] = smp.classes.expect("arm samples carry target classes");
        assert!((0..4).contains(&a) && (0..4).contains(&b));
    }
}

/// `ambient generate shelf --seed 3` into `out` with the generator config file `cfg`,
/// `dp` and `dq` samples in shards of `shard_size`, on `workers` workers.
fn generate_shelf_seed3(
    cfg: &Path,
    out: &Path,
    dp: &str,
    dq: &str,
    shard_size: &str,
    workers: &str,
) {
    run_ok(&[
        "generate",
        "shelf",
        "--out",
        s(out),
        "--config",
        s(cfg),
        "--dp",
        dp,
        "--dq",
        dq,
        "--shard-size",
        shard_size,
        "--seed",
        "3",
        "--workers",
        workers,
    ]);
}

/// A search that runs out of iterations fails at the same point on every run: the cap,
/// not the clock, decides which attempts fail (so which query a slot keeps), and
/// `ambient bench arm-iterations` replays exactly the searches generation ran.
#[test]
fn an_iteration_cap_decides_d_q_failures_and_the_bench_replays_them() {
    use ambient_datasets::manifest::Manifest;
    let tmp = tempfile::tempdir().unwrap();
    let cap = 40;
    let cfg = tmp.path().join("cap.toml");
    // Below the median search (about 250 iterations on the shelf), so attempts fail.
    std::fs::write(&cfg, format!("[dq.plan]\nmax_iterations = {cap}\n")).unwrap();
    let mut manifests = Vec::new();
    for (name, workers) in [("one", "1"), ("two", "2")] {
        let out = tmp.path().join(name);
        generate_shelf_seed3(&cfg, &out, "0", "12", "4", workers);
        let m = Manifest::load(&out.join("dq/manifest.json")).unwrap();
        assert_eq!(m.generator.params["dq"]["plan"]["max_iterations"], cap);
        manifests.push(m);
    }
    let (a, b) = (&manifests[0], &manifests[1]);
    assert_eq!((&a.shards, &a.counts), (&b.shards, &b.counts));
    let failures: Vec<_> = a.shards.iter().flat_map(|s| &s.failures).collect();
    assert!(!failures.is_empty(), "a cap of {cap} failed no attempt");
    for f in &failures {
        assert_eq!(
            f.reason,
            format!("no solution after {cap} iterations (the iteration cap)"),
            "slot {} attempt {}",
            f.slot,
            f.attempt
        );
    }
    // The bench draws each slot's first attempt as generation does: the same ones fail.
    let json = tmp.path().join("bench.json");
    run_ok(&[
        "bench",
        "arm-iterations",
        "--seed",
        "3",
        "--slots",
        "12",
        "--max-iterations",
        &cap.to_string(),
        "--out",
        s(&json),
    ]);
    let bench: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = bench["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 12);
    let mut bench_failed: Vec<u64> = rows
        .iter()
        .filter(|r| r["solved"] == false)
        .map(|r| {
            assert_eq!(r["iterations"], cap);
            r["slot"].as_u64().unwrap()
        })
        .collect();
    let mut first_failed: Vec<u64> = failures
        .iter()
        .filter(|f| f.attempt == 0)
        .map(|f| f.slot)
        .collect();
    bench_failed.sort_unstable();
    first_failed.sort_unstable();
    assert_eq!(bench_failed, first_failed);
    // Every solved search stayed within the cap.
    assert!(rows
        .iter()
        .all(|r| r["iterations"].as_u64().unwrap() <= cap as u64));
}

#[test]
fn a_d_p_attempt_without_an_initial_path_records_the_planners_reason() {
    use ambient_datasets::manifest::Manifest;
    let tmp = tempfile::tempdir().unwrap();
    let cap = 40;
    let cfg = tmp.path().join("cap.toml");
    // D_p's initial paths come from the same RRTConnect; a cap this low fails some.
    std::fs::write(
        &cfg,
        format!("[dp.pipeline.plan]\nmax_iterations = {cap}\n"),
    )
    .unwrap();
    let out = tmp.path().join("data");
    generate_shelf_seed3(&cfg, &out, "6", "0", "3", "1");
    let m = Manifest::load(&out.join("dp/manifest.json")).unwrap();
    assert_eq!(
        m.generator.params["dp"]["pipeline"]["plan"]["max_iterations"],
        cap
    );
    let unplanned: Vec<_> = m
        .shards
        .iter()
        .flat_map(|s| &s.failures)
        .filter(|f| f.reason.starts_with("trajopt plan_failed"))
        .collect();
    assert!(
        !unplanned.is_empty(),
        "a cap of {cap} left every initial path planned"
    );
    for f in unplanned {
        assert_eq!(
            f.reason,
            format!("trajopt plan_failed: no solution after {cap} iterations (the iteration cap)"),
            "slot {} attempt {}",
            f.slot,
            f.attempt
        );
    }
}

#[test]
fn shelf_datasets_are_deterministic_checked_and_readable_from_python() {
    use ambient_datasets::Dataset;
    let tmp = tempfile::tempdir().unwrap();
    let (one, two) = (tmp.path().join("one"), tmp.path().join("two"));
    for (out, workers) in [(&one, "1"), (&two, "2")] {
        run_ok(&[
            "generate",
            "shelf",
            "--out",
            s(out),
            "--dp",
            "4",
            "--dq",
            "24",
            "--shard-size",
            "5",
            "--seed",
            "3",
            "--workers",
            workers,
        ]);
    }
    for sub in ["dp", "dq"] {
        let (a, b) = (
            common::shard_files(&one.join(sub)),
            common::shard_files(&two.join(sub)),
        );
        assert!(!a.is_empty());
        assert_eq!(a, b, "{sub} differs between 1 and 2 workers");
    }
    let scene = ArmScene::default_shelf();
    let dp = Dataset::open(&one.join("dp")).unwrap();
    let dq = Dataset::open(&one.join("dq")).unwrap();
    assert_eq!((dp.len(), dp.horizon(), dp.dof()), (4, 100, 7));
    assert_eq!(dq.len(), 24);
    let m = dp.manifest();
    assert_eq!(
        (m.generator.name.as_str(), m.generator.backend.as_str()),
        ("trajopt", "native")
    );
    assert_eq!(m.scene.hash, scene.content_hash());
    assert_eq!(
        m.target_classes,
        ["shelf_cavity", "bin_interior", "object_top", "free_space"]
    );
    assert_eq!(m.generator.params["common"]["seed"], 3);
    // D_p trajectories are certified: no waypoint penetrates. D_q paths are checked at
    // 1/32 rad, which may graze between checks by a few millimetres (docs/RESULTS.md).
    check_arm_plans(&dp, &scene, 0.0);
    check_arm_plans(&dq, &scene, 0.005);
    // Disjoint query streams: no D_q start is a D_p start.
    assert!(dp.iter().all(|a| dq.iter().all(|b| a.start != b.start)));
    // D_p is smoother than raw D_q: shorter in joint space on average.
    let mean_len = |ds: &Dataset| {
        ds.iter()
            .map(|smp| {
                smp.plan
                    .chunks_exact(7)
                    .collect::<Vec<_>>()
                    .windows(2)
                    .map(|w| {
                        w[0].iter()
                            .zip(w[1])
                            .map(|(a, b)| ((a - b) as f64).powi(2))
                            .sum::<f64>()
                            .sqrt()
                    })
                    .sum::<f64>()
            })
            .sum::<f64>()
            / ds.len() as f64
    };
    assert!(mean_len(&dp) < mean_len(&dq));

    // numpy reads every tensor, bit for bit.
    let script = common::NUMPY_TENSOR_DIGESTS;
    let files: Vec<String> = ["dp", "dq"]
        .iter()
        .flat_map(|sub| {
            common::shard_files(&one.join(sub))
                .into_iter()
                .map(|(f, _)| s(&one.join(sub).join(f)).to_string())
                .collect::<Vec<_>>()
        })
        .collect();
    let mut args = vec!["-c".to_string(), script.to_string()];
    args.extend(files.iter().cloned());
    let py = common::python_json(&args);
    use ambient_datasets::shard::{sha256_hex, ShardData};
    for f in &files {
        let (data, _) = ShardData::read(std::path::Path::new(f), 100, 7).unwrap();
        let n = data.len();
        let f32s =
            |v: &[f32]| sha256_hex(&v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<_>>());
        let i64s =
            |v: &[i64]| sha256_hex(&v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<_>>());
        let expect = serde_json::json!({
            "start": ["float32", [n, 7], f32s(&data.start)],
            "goal": ["float32", [n, 7], f32s(&data.goal)],
            "plan": ["float32", [n, 100, 7], f32s(&data.plan)],
            "duration": ["float32", [n], f32s(&data.duration)],
            "query_index": ["int64", [n], i64s(&data.query_index)],
            "start_class": ["int64", [n], i64s(&data.start_class)],
            "goal_class": ["int64", [n], i64s(&data.goal_class)],
        });
        assert_eq!(py[f], expect, "{f}");
    }

    // info, plot and psd work on arm datasets.
    let info = String::from_utf8(run_ok(&["dataset", "info", s(&one.join("dp"))]).stdout).unwrap();
    assert!(
        info.contains("[4, 100, 7]")
            && info.contains("length (rad)")
            && info.contains("class       bin_interior"),
        "{info}"
    );
    let svg = tmp.path().join("joints.svg");
    run_ok(&[
        "dataset",
        "plot",
        s(&one.join("dp")),
        s(&one.join("dq")),
        "--out",
        s(&svg),
        "--n",
        "3",
    ]);
    let text = std::fs::read_to_string(&svg).unwrap();
    // One line per plan per joint per panel.
    assert!(
        text.matches("<polyline").count() >= 2 * 7 * 3,
        "{}",
        text.matches("<polyline").count()
    );
    let psd = String::from_utf8(
        run_ok(&[
            "psd",
            s(&one.join("dp")),
            "--out",
            s(&tmp.path().join("psd.svg")),
        ])
        .stdout,
    )
    .unwrap();
    assert!(psd.contains("PSD slope"), "{psd}");

    // Resuming with other parameters names the field; bad flags give one error line.
    run_err(
        &[
            "generate",
            "shelf",
            "--out",
            s(&one),
            "--dp",
            "4",
            "--dq",
            "24",
            "--shard-size",
            "5",
            "--seed",
            "4",
        ],
        &["seed", "3", "4"],
    );
    run_err(
        &[
            "generate",
            "shelf",
            "--out",
            s(&tmp.path().join("x")),
            "--dp-solver",
            "gcs",
        ],
        &["--dp-solver", "gcs"],
    );
    run_err(
        &[
            "generate",
            "shelf",
            "--out",
            s(&tmp.path().join("x")),
            "--horizon",
            "1",
        ],
        &["common.horizon", "1"],
    );
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, "[dp.pipeline.trajopt]\ncontrol_points = 2\n").unwrap();
    run_err(
        &[
            "generate",
            "shelf",
            "--out",
            s(&tmp.path().join("x")),
            "--config",
            s(&bad),
        ],
        &["control_points"],
    );
    std::fs::write(&bad, "[dq]\ncuont = 3\n").unwrap();
    run_err(
        &[
            "generate",
            "shelf",
            "--out",
            s(&tmp.path().join("x")),
            "--config",
            s(&bad),
        ],
        &["bad.toml", "cuont"],
    );
    assert!(
        !tmp.path().join("x").exists(),
        "nothing written on bad input"
    );
}

#[test]
fn a_killed_shelf_generation_resumes_to_identical_shards_and_drake_makes_dp() {
    use ambient_datasets::manifest::Manifest;
    let tmp = tempfile::tempdir().unwrap();
    let (killed, reference) = (tmp.path().join("killed"), tmp.path().join("ref"));
    let args = |out: &std::path::Path| -> Vec<String> {
        [
            "generate",
            "shelf",
            "--out",
            s(out),
            "--dp",
            "24",
            "--dq",
            "0",
            "--shard-size",
            "2",
        ]
        .iter()
        .map(|x| x.to_string())
        .collect()
    };
    let a = args(&killed);
    let mut child = common::ambient(&a.iter().map(String::as_str).collect::<Vec<_>>())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let manifest = killed.join("dp/manifest.json");
    common::kill_after_shards(&mut child, &manifest, 2);
    let m = Manifest::load(&manifest).unwrap();
    assert!(!m.complete && m.shards.len() < m.total_shards);
    run_err(
        &["dataset", "info", s(&killed.join("dp"))],
        &["incomplete", "resume"],
    );
    run_ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    run_ok(
        &args(&reference)
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert_eq!(
        common::shard_files(&killed.join("dp")),
        common::shard_files(&reference.join("dp"))
    );
    let (mk, mr) = (
        Manifest::load(&manifest).unwrap(),
        Manifest::load(&reference.join("dp/manifest.json")).unwrap(),
    );
    assert!(mk.complete);
    assert_eq!((mk.shards, mk.counts), (mr.shards, mr.counts));

    // D_p from Drake's KTO (SNOPT, short limit), judged by our checks.
    let cfg = tmp.path().join("drake.toml");
    std::fs::write(
        &cfg,
        "[dp.drake]\nsolver = \"snopt\"\ntime_limit_s = 10.0\n",
    )
    .unwrap();
    let drake = tmp.path().join("drake");
    run_ok(&[
        "generate",
        "shelf",
        "--out",
        s(&drake),
        "--config",
        s(&cfg),
        "--dp-solver",
        "drake",
        "--dp",
        "2",
        "--dq",
        "0",
    ]);
    let ds = ambient_datasets::Dataset::open(&drake.join("dp")).unwrap();
    let m = ds.manifest();
    assert_eq!(m.generator.backend, "drake");
    assert_eq!(m.generator.params["dp"]["drake"]["solver"], "snopt");
    assert_eq!(m.counts.succeeded + m.counts.failed_slots, 2);
    check_arm_plans(&ds, &ArmScene::default_shelf(), 0.0);

    // D_q from OMPL's RRTConnect through the embedded interpreter, our checker.
    let ompl = tmp.path().join("ompl");
    run_ok(&[
        "generate",
        "shelf",
        "--out",
        s(&ompl),
        "--dp",
        "0",
        "--dq",
        "6",
        "--dq-planner",
        "ompl-rrt-connect",
    ]);
    let ds = ambient_datasets::Dataset::open(&ompl.join("dq")).unwrap();
    assert_eq!(ds.manifest().generator.backend, "ompl");
    assert_eq!(ds.len(), 6);
    check_arm_plans(&ds, &ArmScene::default_shelf(), 0.005);
}

/// A tiny arm sweep end to end: shelf datasets generated by the sweep itself, the three
/// recipes trained a few steps on full 7-DoF plans, each evaluated best-of-3 on held-out
/// queries with the arm's criteria, and the files rechecked independently in Python.
#[test]
fn a_tiny_shelf_sweep_trains_evaluates_and_its_files_recheck_in_python() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let cfg = dir.path().join("sweep.toml");
    std::fs::write(
        &cfg,
        format!(
            "out = \"{}\"\ncheckpoint_every = 5\n\
             [data]\nenvironment = \"shelf\"\ndp = 4\ndq = 12\n\
             [eval]\nqueries = 4\nbest_of = 3\n\
             [grid]\ncotrain_alpha = [0.1]\nambient_sigma_tmin = [0.1]\nablation_sigma_tmin = []\n\
             [train]\ninpaint_endpoints = true\nsteps = 6\nbatch_size = 8\n\
             [train.model]\ndof = 7\ndown_dims = [16, 32]\nstep_embed_dim = 16\n",
            s(&out)
        ),
    )
    .unwrap();
    run_ok(&["sweep", "--config", s(&cfg), "--workers", "2"]);
    let read = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let res = read(&out.join("results.json"));
    let names: Vec<&str> = res["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["filter", "cotrain-alpha-0.1", "ambient-sigma-0.1"]);
    // The datasets' own plans meet the arm's criteria: D_p is certified free, D_q's
    // RRTConnect edges are checked at 1/32 rad and may graze, within 2 cm.
    for d in res["datasets"].as_array().unwrap() {
        assert_eq!(d["metrics"]["success_rate"], 1.0, "{d}");
    }
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(md.starts_with("# Arm (shelf-seed0) sweep"), "{md}");
    assert!(
        md.contains("more than 2 cm") && md.contains("0.2 rad"),
        "{md}"
    );
    let eval_dir = out.join("runs/ambient-sigma-0.1/eval");
    let report = read(&eval_dir.join("eval.json"));
    assert_eq!(report["scene"]["kind"], "arm");
    assert_eq!(report["config"]["criteria"]["penetration_threshold"], 0.02);
    assert_eq!(report["config"]["criteria"]["goal_tolerance"], 0.2);
    assert!(
        report["config"]["sampler"]["targets_per_end"].is_u64(),
        "{report}"
    );
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("python/ambient_ref/recheck_eval.py");
    let re = python_json(&[script.as_os_str(), eval_dir.as_os_str()]);
    assert_eq!(
        (re["queries"].as_u64(), re["candidates"].as_u64()),
        (Some(4), Some(3))
    );
    assert_eq!(re["successes"], report["metrics"]["successes"]);
    assert_eq!(re["success_flags_agree"], true, "{re}");
    assert_eq!(re["selection_follows_rule"], true, "{re}");
    // Collisions decided by Drake's signed distance along every plan, not by our
    // checker: every candidate not within 5 mm of the 2 cm threshold agrees.
    assert_eq!(re["independent_success_agree"], true, "{re}");
    assert_eq!(
        re["independent_compared"].as_u64().unwrap()
            + re["independent_edge_cases"].as_u64().unwrap(),
        12,
        "{re}"
    );
    assert!(
        re["max_rel_diff_stored_smoothness"].as_f64().unwrap() < 1e-6,
        "{re}"
    );
    // Inpainting pins both ends of every selected plan to its query.
    assert!(re["max_start_error"].as_f64().unwrap() < 1e-5, "{re}");
    assert!(re["max_goal_error"].as_f64().unwrap() < 1e-5, "{re}");
    let code = "import sys, json; from safetensors.numpy import load_file; \
                d = load_file(sys.argv[1]); print(json.dumps(list(d['plans'].shape)))";
    let shape = python_json(&[
        std::ffi::OsStr::new("-c"),
        std::ffi::OsStr::new(code),
        eval_dir.join("plans.safetensors").as_os_str(),
    ]);
    assert_eq!(shape, serde_json::json!([4, 3, 100, 7]));
    assert!(std::fs::read_to_string(eval_dir.join("plans.svg"))
        .unwrap()
        .contains("q7 (rad)"));

    // `ambient eval` on the arm checkpoint: the shelf by default, the flags' criteria
    // recorded; a maze scene is refused by dof; a dataset scores its own plans.
    let ckpt = out.join("runs/filter/checkpoint");
    let e = dir.path().join("eval");
    run_ok(&[
        "eval",
        "--checkpoint",
        s(&ckpt),
        "--queries",
        "2",
        "--penetration",
        "0.01",
        "--out",
        s(&e),
    ]);
    let r = read(&e.join("eval.json"));
    assert_eq!(r["config"]["criteria"]["penetration_threshold"], 0.01);
    assert_eq!(r["config"]["criteria"]["start_tolerance"], 0.2);
    // Best of 6 checking only the candidates that can win: the same picks as checking
    // all six, the stored bounds and picks recheck in Python, no candidate figures.
    let (all, picked) = (dir.path().join("eval-all"), dir.path().join("eval-pick"));
    let args = [
        "eval",
        "--checkpoint",
        s(&ckpt),
        "--queries",
        "4",
        "--best-of",
        "6",
    ];
    run_ok(&[&args[..], &["--out", s(&all)]].concat());
    run_ok(&[&args[..], &["--pick-only", "--out", s(&picked)]].concat());
    let (ra, rp) = (
        read(&all.join("eval.json")),
        read(&picked.join("eval.json")),
    );
    assert_eq!(ra["metrics"], rp["metrics"]);
    assert!(
        ra["candidate_metrics"].is_object() && rp["candidate_metrics"].is_null(),
        "{rp}"
    );
    assert_eq!(rp["config"]["check_all_candidates"], false);
    let re = python_json(&[script.as_os_str(), picked.as_os_str()]);
    assert_eq!(re["selection_follows_rule"], true, "{re}");
    assert_eq!(re["success_flags_agree"], true, "{re}");
    let certified = re["certified"].as_u64().unwrap();
    assert!((4..=24).contains(&certified), "{re}");
    let code = "import sys, json; from safetensors.numpy import load_file; \
                print(json.dumps([load_file(f)['selected'].tolist() for f in sys.argv[1:]]))";
    let sel = python_json(&[
        std::ffi::OsStr::new("-c"),
        std::ffi::OsStr::new(code),
        all.join("plans.safetensors").as_os_str(),
        picked.join("plans.safetensors").as_os_str(),
    ]);
    assert_eq!(sel[0], sel[1], "the picks differ");
    let maze = dir.path().join("maze.json");
    run_ok(&["scene", "maze", "--out", s(&maze)]);
    run_err(
        &["eval", "--checkpoint", s(&ckpt), "--scene", s(&maze)],
        &["dof 7", "dof 2"],
    );
    run_err(
        &["eval", "--checkpoint", s(&ckpt), "--penetration=-1"],
        &["--penetration -1"],
    );
    // Classical planners on the same held-out queries and metrics, with planning time:
    // raw RRTConnect paths are rougher than shortcut ones, which are rougher than
    // optimised ones (the smoothness the datasets' recipes rest on).
    let mut smoothness = Vec::new();
    for planner in ["native-rrt-connect", "shortcut", "trajopt-native"] {
        let e = dir.path().join(format!("eval-{planner}"));
        // The sweep's evaluation seed (1): the same held-out queries as its runs.
        let args = [
            "eval",
            "--planner",
            planner,
            "--queries",
            "3",
            "--seed",
            "1",
            "--out",
            s(&e),
        ];
        run_ok(&args);
        let r = read(&e.join("eval.json"));
        assert_eq!(r["subject"], "planner");
        assert_eq!(r["config"]["query_seed"], report["config"]["query_seed"]);
        assert!(
            r["planning_time"]["median_s"].as_f64().unwrap() > 0.0,
            "{r}"
        );
        let re = python_json(&[script.as_os_str(), e.as_os_str()]);
        assert_eq!(re["successes"], r["metrics"]["successes"], "{planner}");
        assert_eq!(re["success_flags_agree"], true, "{planner}: {re}");
        smoothness.push(r["metrics"]["smoothness_all"]["mean"].as_f64().unwrap());
    }
    assert!(
        smoothness[0] > smoothness[1] && smoothness[1] > smoothness[2],
        "{smoothness:?}"
    );
    run_err(
        &["eval", "--planner", "rrt-star"],
        &["--planner \"rrt-star\"", "shortcut"],
    );

    // Best-of-N latency: N plans for one query, the best kept by the bounded pick, which
    // the bench checks against checking every candidate.
    let bench = dir.path().join("best-of.json");
    let args = [
        "bench",
        "best-of",
        "--checkpoint",
        s(&ckpt),
        "--queries",
        "1",
    ];
    run_ok(&[&args[..], &["--n", "4", "--n", "2", "--out", s(&bench)]].concat());
    let all = read(&bench);
    // One entry per (planner, N), in the order given; the CPU it ran on.
    let planners = all["planners"].as_array().unwrap();
    assert_eq!(planners.len(), 2, "{all}");
    assert_eq!(planners[1]["n"], 2);
    assert!(all["cpu"]["model"].is_string(), "{all}");
    let b = &planners[0];
    assert_eq!((b["queries"].as_u64(), b["n"].as_u64()), (Some(1), Some(4)));
    let sampler = &read(&ckpt.join("checkpoint.json"))["config"]["sampler"];
    let calls = sampler["steps"].as_u64().unwrap() + sampler["final_passes"].as_u64().unwrap();
    assert_eq!(
        b["calls"].as_u64(),
        Some(calls),
        "the checkpoint's sampler's calls"
    );
    let (total, sample) = (
        b["median_total_ms"].as_f64().unwrap(),
        b["median_sample_ms"].as_f64().unwrap(),
    );
    assert!(sample > 0.0 && total >= sample, "{b}");
    let certified = b["median_certified"].as_f64().unwrap();
    assert!((1.0..=4.0).contains(&certified), "{b}");
    assert!(b["median_check_all_ms"].as_f64().unwrap() > 0.0, "{b}");
    let line = run_ok(&["eval", "--dataset", s(&out.join("data/dp"))]);
    assert!(
        String::from_utf8_lossy(&line.stdout).contains("success 100.0 %"),
        "{}",
        String::from_utf8_lossy(&line.stdout)
    );
}
