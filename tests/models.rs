//! The trained planners shipped in `models/`: each is what `models/README.md`'s table
//! says it is (files, sizes, SHA-256 of the weights, scene hash, training step), and each
//! plans through the CLI at once, without training.

mod common;

use common::{run_ok, s};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// The most a shipped planner may weigh (the repository carries it).
const MAX_MODEL_BYTES: u64 = 20 * 1024 * 1024;

fn models_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models")
}

/// One row of the table in models/README.md.
struct Row {
    dir: String,
    step: u64,
    ema_sha256: String,
    scene_hash: String,
}

/// The table's rows: lines `| `models/NAME` | … |` with the columns the header names.
fn table() -> Vec<Row> {
    let text = std::fs::read_to_string(models_dir().join("README.md")).unwrap();
    let mut lines = text.lines().filter(|l| l.starts_with('|'));
    let header: Vec<String> = lines
        .next()
        .expect("models/README.md has a table")
        .split('|')
        .map(|c| c.trim().to_string())
        .collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("models/README.md's table has no `{name}` column"))
    };
    let (dir, step, sha, scene) = (
        col("planner"),
        col("steps"),
        col("ema.safetensors SHA-256"),
        col("scene hash"),
    );
    lines
        .filter(|l| l.contains("`models/"))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let strip = |c: &str| c.trim_matches('`').to_string();
            Row {
                dir: strip(cells[dir]),
                step: cells[step].replace(',', "").parse().unwrap(),
                ema_sha256: strip(cells[sha]),
                scene_hash: strip(cells[scene]),
            }
        })
        .collect()
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn sha256(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap();
    Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn every_shipped_planner_is_what_its_table_row_says() {
    let rows = table();
    assert!(
        rows.len() >= 2,
        "models/README.md lists {} planners",
        rows.len()
    );
    let mut listed: Vec<String> = rows.iter().map(|r| r.dir.clone()).collect();
    listed.sort();
    let mut present: Vec<String> = std::fs::read_dir(models_dir())
        .unwrap()
        .filter_map(|e| {
            let e = e.unwrap();
            e.file_type()
                .unwrap()
                .is_dir()
                .then(|| format!("models/{}", e.file_name().to_string_lossy()))
        })
        .collect();
    present.sort();
    assert_eq!(
        listed, present,
        "every folder in models/ has a row, and no more"
    );
    for row in &rows {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(&row.dir);
        let mut files: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        files.sort();
        assert_eq!(files, ["checkpoint.json", "ema.safetensors"], "{}", row.dir);
        for f in &files {
            let size = dir.join(f).metadata().unwrap().len();
            assert!(size <= MAX_MODEL_BYTES, "{}/{f}: {size} bytes", row.dir);
        }
        assert_eq!(
            sha256(&dir.join("ema.safetensors")),
            row.ema_sha256,
            "{}",
            row.dir
        );
        let meta = json(&dir.join("checkpoint.json"));
        assert_eq!(meta["step"].as_u64(), Some(row.step), "{}", row.dir);
        let datasets = meta["provenance"]["datasets"].as_array().unwrap();
        assert!(!datasets.is_empty(), "{}: no dataset provenance", row.dir);
        for d in datasets {
            assert_eq!(d["scene_hash"], row.scene_hash.as_str(), "{}", row.dir);
        }
    }
}

#[test]
fn every_shipped_planner_plans_and_evaluates_without_training() {
    let _torch = common::torch_lock();
    let tmp = tempfile::tempdir().unwrap();
    for row in table() {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(&row.dir);
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let out = tmp.path().join(&name);
        // `eval` checks the checkpoint's scene hash against the default scene's.
        run_ok(&[
            "eval",
            "--checkpoint",
            s(&dir),
            "--queries",
            "20",
            "--seed",
            "1",
            "--out",
            s(&out),
        ]);
        let report = json(&out.join("eval.json"));
        assert_eq!(report["metrics"]["count"], 20, "{name}: {report}");
        assert_eq!(report["checkpoint_step"].as_u64(), Some(row.step));
        assert_eq!(report["scene"]["hash"], row.scene_hash.as_str());
        // The evaluated plans open in the viewer (scene from the report).
        let page = tmp.path().join(format!("{name}.html"));
        run_ok(&["view", "--eval", s(&out), "--html", s(&page)]);
        assert!(
            page.metadata().unwrap().len() > 10_000,
            "{name}: viewer page"
        );
        if report["scene"]["kind"] == "arm" {
            // The arm's queries come from its sampler, which `eval` just used.
            continue;
        }
        let plans = tmp.path().join(format!("{name}-plans.safetensors"));
        let (start, goal) = ("0.5,0.5", "4.5,4.5");
        run_ok(&[
            "plan",
            "--checkpoint",
            s(&dir),
            "--start",
            start,
            "--goal",
            goal,
            "--n",
            "2",
            "--out",
            s(&plans),
        ]);
        assert!(plans.exists(), "{name}");
    }
}
