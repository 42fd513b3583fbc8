//! `ambient view`: HTML from evaluation folders and plans files, and one clear error,
//! with no output file, for each bad input.

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use common::{no_temporaries, run_err, run_ok, s};
use safetensors::tensor::TensorView;
use safetensors::Dtype;

fn repo(p: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// A plans file as `ambient eval` writes it: `q` queries of `n` candidates of `l`
/// waypoints in `d` coordinates, straight from (0.5, 0.5, …) to (4.5, 4.5, …).
fn plans_file(path: &Path, q: usize, n: usize, l: usize, d: usize, poison: Option<f32>) {
    let mut plans = Vec::new();
    for _ in 0..q * n {
        for k in 0..l {
            for _ in 0..d {
                plans.push(0.5 + 4.0 * k as f32 / (l - 1) as f32);
            }
        }
    }
    if let Some(v) = poison {
        plans[d] = v;
    }
    let starts = vec![0.5f32; q * d];
    let goals = vec![4.5f32; q * d];
    let lengths = vec![l as i64; q * n];
    let selected: Vec<i64> = (0..q as i64).map(|i| i % n as i64).collect();
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let i64s = |v: &[i64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let data: Vec<(&str, Dtype, Vec<usize>, Vec<u8>)> = vec![
        ("starts", Dtype::F32, vec![q, d], f32s(&starts)),
        ("goals", Dtype::F32, vec![q, d], f32s(&goals)),
        ("plans", Dtype::F32, vec![q, n, l, d], f32s(&plans)),
        ("lengths", Dtype::I64, vec![q, n], i64s(&lengths)),
        ("selected", Dtype::I64, vec![q], i64s(&selected)),
    ];
    let views: HashMap<String, TensorView> = data
        .iter()
        .map(|(name, dt, shape, bytes)| {
            (
                name.to_string(),
                TensorView::new(*dt, shape.clone(), bytes).unwrap(),
            )
        })
        .collect();
    safetensors::serialize_to_file(&views, &None, path).unwrap();
}

/// An evaluation folder on `scene_file`'s scene (its `eval.json` names the scene).
fn eval_dir(dir: &Path, scene_file: &Path, d: usize, poison: Option<f32>) {
    std::fs::create_dir_all(dir).unwrap();
    let scene: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene_file).unwrap()).unwrap();
    let hash = scene_hash(scene_file);
    std::fs::write(
        dir.join("eval.json"),
        serde_json::json!({"scene": {"name": scene["name"], "hash": hash}}).to_string(),
    )
    .unwrap();
    plans_file(&dir.join("plans.safetensors"), 2, 3, 5, d, poison);
}

fn scene_hash(scene_file: &Path) -> String {
    let text = std::fs::read_to_string(scene_file).unwrap();
    if text.contains("ambient-scene/arm") {
        ambient_scenes::arm::ArmScene::from_json(&text, scene_file)
            .unwrap()
            .content_hash()
            .to_string()
    } else {
        ambient_scenes::Maze::load(scene_file)
            .unwrap()
            .content_hash()
            .to_string()
    }
}

#[test]
fn view_writes_html_for_scenes_evaluations_and_several_plans_files() {
    let dir = tempfile::tempdir().unwrap();
    let maze = repo("scenes/assets/maze-seed0.json");
    let shelf = repo("scenes/assets/shelf-seed0.json");
    // A scene alone, maze and arm.
    for scene in [&maze, &shelf] {
        let out = dir.path().join("scene.html");
        run_ok(&["view", "--scene", s(scene), "--html", s(&out)]);
        assert!(std::fs::read_to_string(&out)
            .unwrap()
            .contains("handle_command_bytearray"));
    }
    // An evaluation's candidates (the built-in maze is found by its hash).
    let eval = dir.path().join("eval-a");
    eval_dir(&eval, &maze, 2, None);
    let out = dir.path().join("cands.html");
    let o = run_ok(&[
        "view",
        "--eval",
        s(&eval),
        "--query",
        "1",
        "--candidates",
        "--html",
        s(&out),
    ]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("with 3 plan(s)"));
    // Two planners' plans for the same query, each under its own path.
    let other = dir.path().join("eval-b");
    eval_dir(&other, &maze, 2, None);
    let out = dir.path().join("two.html");
    let o = run_ok(&[
        "view",
        "--plans",
        s(&eval.join("plans.safetensors")),
        "--plans",
        s(&other.join("plans.safetensors")),
        "--html",
        s(&out),
    ]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("with 2 plan(s)"));
}

#[test]
fn bad_view_inputs_give_one_clear_error_and_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let maze = repo("scenes/assets/maze-seed0.json");
    let shelf = repo("scenes/assets/shelf-seed0.json");
    let out = dir.path().join("out.html");
    // Plans of the wrong dof for the scene.
    let loose = dir.path().join("loose.safetensors");
    plans_file(&loose, 2, 1, 4, 2, None);
    run_err(
        &[
            "view",
            "--plans",
            s(&loose),
            "--scene",
            s(&shelf),
            "--html",
            s(&out),
        ],
        &[
            "loose.safetensors",
            "plans.shape",
            "2 coordinates per waypoint",
            "has 7",
        ],
    );
    // Plans made on another scene than the one given.
    let eval = dir.path().join("eval");
    eval_dir(&eval, &maze, 2, None);
    run_err(
        &[
            "view",
            "--eval",
            s(&eval),
            "--scene",
            s(&shelf),
            "--html",
            s(&out),
        ],
        &["eval.json", "scene.hash", "another scene"],
    );
    // A query index out of range.
    run_err(
        &[
            "view",
            "--eval",
            s(&eval),
            "--query",
            "7",
            "--html",
            s(&out),
        ],
        &["--query = 7", "queries 0 to 1"],
    );
    // A plans file with no scene to show it on.
    run_err(
        &["view", "--plans", s(&loose), "--html", s(&out)],
        &["--scene", "no eval.json"],
    );
    // NaN in a plan.
    let nan = dir.path().join("nan");
    eval_dir(&nan, &maze, 2, Some(f32::NAN));
    run_err(
        &[
            "view",
            "--eval",
            s(&nan),
            "--query",
            "0",
            "--candidates",
            "--html",
            s(&out),
        ],
        &["plans.safetensors", "plans[0]", "finite"],
    );
    // A dataset index out of range is checked the same way; a missing dataset is named.
    run_err(
        &[
            "view",
            "--dataset",
            s(&dir.path().join("nope")),
            "--index",
            "0",
            "--html",
            s(&out),
        ],
        &["nope"],
    );
    // A missing scene file: its OS error, printed once.
    let e = run_err(
        &[
            "view",
            "--scene",
            s(&dir.path().join("none.json")),
            "--html",
            s(&out),
        ],
        &["none.json", "No such file or directory"],
    );
    assert_eq!(e.matches("No such file").count(), 1, "{e}");
    assert!(!out.exists(), "no output after failures");
    // The HTML write failing at its rename (a folder in the way) leaves no temporary file.
    let taken = dir.path().join("taken.html");
    std::fs::create_dir_all(taken.join("inside")).unwrap();
    run_err(
        &["view", "--scene", s(&maze), "--html", s(&taken)],
        &["taken.html"],
    );
    assert!(taken.join("inside").is_dir());
    no_temporaries(dir.path());
}
