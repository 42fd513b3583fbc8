//! Plans to view, read from the files the other commands write: an evaluation's
//! `plans.safetensors` (`ambient eval`), a dataset sample, and the scene files.
//!
//! ```no_run
//! use ambient_viewer::plans::{load_scene, read_eval_plans};
//! use std::path::Path;
//! let scene = load_scene(Path::new("scenes/assets/shelf-seed0.json")).unwrap();
//! let query = read_eval_plans(Path::new("eval/plans.safetensors"), &scene, 0, true).unwrap();
//! println!("{} plans", query.plans.len());
//! ```

use std::path::{Path, PathBuf};

use safetensors::{Dtype, SafeTensors};

use ambient_datasets::Dataset;
use ambient_scenes::arm::ArmScene;
use ambient_scenes::Maze;

use crate::error::{Result, ViewerError};
use crate::view::{ViewPlan, ViewQuery, ViewScene};

/// Reads a scene file of either kind ([`ViewScene::load_file`]).
pub fn load_scene(path: &Path) -> Result<ViewScene> {
    Ok(ViewScene::load_file(path)?)
}

/// The scene of an evaluation folder (`eval.json`'s `scene`): `scene_file` if given
/// (its hash must match), else the built-in default maze or shelf when the hash is
/// theirs.
pub fn eval_scene(dir: &Path, scene_file: Option<&Path>) -> Result<ViewScene> {
    let report = dir.join("eval.json");
    let (name, hash) = report_scene(&report)?;
    let hash = hash.as_str();
    let scene = match scene_file {
        Some(f) => load_scene(f)?,
        None => {
            let maze = Maze::default_maze();
            if maze.content_hash() == hash {
                ViewScene::Maze(Box::new(maze))
            } else {
                let shelf = ArmScene::default_shelf();
                if shelf.content_hash() != hash {
                    return Err(ViewerError::invalid(
                        &report,
                        "scene",
                        format!("{name} ({hash})"),
                        "not a built-in scene: pass its scene file with --scene",
                    ));
                }
                ViewScene::Arm(Box::new(shelf))
            }
        }
    };
    check_scene_hash(&scene, &report, hash)?;
    Ok(scene)
}

fn check_scene_hash(scene: &ViewScene, file: &Path, hash: &str) -> Result<()> {
    if scene.content_hash() != hash {
        return Err(ViewerError::invalid(
            file,
            "scene.hash",
            hash,
            format!(
                "the plans were made on another scene than {} ({})",
                scene.name(),
                scene.content_hash()
            ),
        ));
    }
    Ok(())
}

struct Tensor {
    shape: Vec<usize>,
    values: Vec<f64>,
}

fn tensor(st: &SafeTensors, file: &Path, name: &str, rank: usize) -> Result<Tensor> {
    let t = st.tensor(name).map_err(|_| {
        ViewerError::invalid(file, name, "missing", "an evaluation plans file has it")
    })?;
    let shape = t.shape().to_vec();
    if shape.len() != rank {
        return Err(ViewerError::invalid(
            file,
            format!("{name}.shape"),
            format!("{shape:?}"),
            format!("expected {rank} dimensions"),
        ));
    }
    let d = t.data();
    let values: Vec<f64> = match t.dtype() {
        Dtype::F32 => d
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64)
            .collect(),
        Dtype::F64 => d
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
            .collect(),
        Dtype::I64 => d
            .chunks_exact(8)
            .map(|b| i64::from_le_bytes(b.try_into().expect("8 bytes")) as f64)
            .collect(),
        other => {
            return Err(ViewerError::invalid(
                file,
                format!("{name}.dtype"),
                format!("{other:?}"),
                "expected F32, F64 or I64",
            ))
        }
    };
    Ok(Tensor { shape, values })
}

/// Query `query` of an evaluation's `plans.safetensors`: its selected plan, or with
/// `candidates` every best-of-N candidate (`candidate_<j>`, the selected one highlighted).
pub fn read_eval_plans(
    file: &Path,
    scene: &ViewScene,
    query: usize,
    candidates: bool,
) -> Result<ViewQuery> {
    let bytes = std::fs::read(file).map_err(|e| ViewerError::io(file, e))?;
    let st = SafeTensors::deserialize(&bytes)
        .map_err(|e| ViewerError::invalid(file, "<safetensors>", "", e.to_string()))?;
    let starts = tensor(&st, file, "starts", 2)?;
    let goals = tensor(&st, file, "goals", 2)?;
    let plans = tensor(&st, file, "plans", 4)?;
    let lengths = tensor(&st, file, "lengths", 2)?;
    let selected = tensor(&st, file, "selected", 1)?;
    let (nq, n, l, d) = (
        plans.shape[0],
        plans.shape[1],
        plans.shape[2],
        plans.shape[3],
    );
    if d != scene.dof() {
        return Err(ViewerError::invalid(
            file,
            "plans.shape",
            format!("{:?}", plans.shape),
            format!(
                "{d} coordinates per waypoint, but scene {} has {}",
                scene.name(),
                scene.dof()
            ),
        ));
    }
    for (name, t, want) in [
        ("starts", &starts, vec![nq, d]),
        ("goals", &goals, vec![nq, d]),
        ("lengths", &lengths, vec![nq, n]),
        ("selected", &selected, vec![nq]),
    ] {
        if t.shape != want {
            return Err(ViewerError::invalid(
                file,
                format!("{name}.shape"),
                format!("{:?}", t.shape),
                format!("expected {want:?} to match plans {:?}", plans.shape),
            ));
        }
    }
    if query >= nq {
        return Err(ViewerError::argument(
            "--query",
            query,
            format!(
                "{} holds queries 0 to {}",
                file.display(),
                nq.saturating_sub(1)
            ),
        ));
    }
    let chosen = selected.values[query] as usize;
    if chosen >= n {
        return Err(ViewerError::invalid(
            file,
            format!("selected[{query}]"),
            chosen,
            format!("there are {n} candidates"),
        ));
    }
    let candidate = |j: usize| -> Result<Vec<Vec<f64>>> {
        let len = lengths.values[query * n + j];
        if !(len >= 1.0 && len as usize <= l) {
            return Err(ViewerError::invalid(
                file,
                format!("lengths[{query}][{j}]"),
                len,
                format!("between 1 and {l}"),
            ));
        }
        let base = (query * n + j) * l * d;
        let waypoints: Vec<Vec<f64>> = (0..len as usize)
            .map(|k| plans.values[base + k * d..base + (k + 1) * d].to_vec())
            .collect();
        if let Some((k, w)) = waypoints
            .iter()
            .enumerate()
            .find(|(_, w)| w.iter().any(|v| !v.is_finite()))
        {
            return Err(ViewerError::invalid(
                file,
                format!("plans[{query}][{j}][{k}]"),
                format!("{w:?}"),
                "values must be finite",
            ));
        }
        Ok(waypoints)
    };
    for (name, t) in [("starts", &starts), ("goals", &goals)] {
        let row = &t.values[query * d..(query + 1) * d];
        if row.iter().any(|v| !v.is_finite()) {
            return Err(ViewerError::invalid(
                file,
                format!("{name}[{query}]"),
                format!("{row:?}"),
                "values must be finite",
            ));
        }
    }
    let mut out = Vec::new();
    if candidates {
        for j in 0..n {
            let mut p = ViewPlan::new(&format!("candidate_{j:03}"), candidate(j)?, None);
            p.highlight = j == chosen;
            out.push(p);
        }
    } else {
        out.push(ViewPlan::new("selected", candidate(chosen)?, None));
    }
    Ok(ViewQuery {
        start: starts.values[query * d..(query + 1) * d].to_vec(),
        goal: goals.values[query * d..(query + 1) * d].to_vec(),
        plans: out,
    })
}

/// Sample `index` of the dataset in `dir` with its scene; the plan's waypoints are
/// equally spaced over its duration.
pub fn read_dataset_plan(dir: &Path, index: usize) -> Result<(ViewScene, ViewQuery)> {
    let data = Dataset::open(dir)?;
    let sample = data.get(index).ok_or_else(|| {
        ViewerError::argument(
            "--index",
            index,
            format!(
                "{} holds samples 0 to {}",
                dir.display(),
                data.len().saturating_sub(1)
            ),
        )
    })?;
    let scene = data.scene().clone();
    let (h, d) = (data.horizon(), data.dof());
    let waypoints: Vec<Vec<f64>> = (0..h)
        .map(|k| {
            sample.plan[k * d..(k + 1) * d]
                .iter()
                .map(|v| *v as f64)
                .collect()
        })
        .collect();
    let duration = sample.duration as f64;
    // The arm's datasets record real durations; the maze's plans have none (0).
    let times = (duration > 0.0 && h > 1).then(|| {
        (0..h)
            .map(|k| duration * k as f64 / (h - 1) as f64)
            .collect()
    });
    let plan = ViewPlan::new(&format!("sample_{index}"), waypoints, times);
    Ok((
        scene,
        ViewQuery {
            start: sample.start.iter().map(|v| *v as f64).collect(),
            goal: sample.goal.iter().map(|v| *v as f64).collect(),
            plans: vec![plan],
        },
    ))
}

/// Merges the plans of several files for the same query, each labelled by its file
/// (`<label>_<plan label>`); errors unless the starts and goals agree.
pub fn merge_queries(parts: Vec<(String, PathBuf, ViewQuery)>) -> Result<ViewQuery> {
    let mut it = parts.into_iter();
    let Some((label, _, first)) = it.next() else {
        return Err(ViewerError::argument(
            "--plans",
            "none",
            "give at least one file",
        ));
    };
    let relabel = |label: &str, q: ViewQuery| -> Vec<ViewPlan> {
        q.plans
            .into_iter()
            .map(|mut p| {
                p.label = format!("{label}_{}", p.label);
                p
            })
            .collect()
    };
    let (start, goal) = (first.start.clone(), first.goal.clone());
    let mut plans = relabel(&label, first);
    for (label, path, q) in it {
        let same = |a: &[f64], b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-6)
        };
        if !same(&q.start, &start) || !same(&q.goal, &goal) {
            return Err(ViewerError::invalid(
                path,
                "starts/goals",
                format!("{:?} -> {:?}", q.start, q.goal),
                format!("not the query of the first file ({start:?} -> {goal:?})"),
            ));
        }
        plans.extend(relabel(&label, q));
    }
    Ok(ViewQuery { start, goal, plans })
}

/// Where a view's plans come from.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanSource {
    /// The scene alone.
    None,
    /// One or more `plans.safetensors` files (an evaluation's, or several planners' for
    /// the same queries).
    Plans(Vec<PathBuf>),
    /// An evaluation folder (`eval.json` and `plans.safetensors`).
    Eval(PathBuf),
    /// Sample `index` of a dataset folder.
    Dataset { dir: PathBuf, index: usize },
}

/// What to show: the scene file (optional where the plans name a built-in scene), the
/// plans, which query, and whether every best-of-N candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewRequest {
    pub scene: Option<PathBuf>,
    pub source: PlanSource,
    pub query: usize,
    pub candidates: bool,
}

/// The scene and the query a request names, every file checked.
pub fn resolve(req: &ViewRequest) -> Result<(ViewScene, Option<ViewQuery>)> {
    match &req.source {
        PlanSource::None => {
            let file = req.scene.as_deref().ok_or_else(|| {
                ViewerError::argument("--scene", "none", "give a scene file, or plans to show")
            })?;
            Ok((load_scene(file)?, None))
        }
        PlanSource::Dataset { dir, index } => {
            if let Some(file) = &req.scene {
                return Err(ViewerError::argument(
                    "--scene",
                    file.display(),
                    "a dataset carries its own scene; leave --scene out",
                ));
            }
            let (scene, query) = read_dataset_plan(dir, *index)?;
            Ok((scene, Some(query)))
        }
        PlanSource::Eval(dir) => {
            let scene = eval_scene(dir, req.scene.as_deref())?;
            let q = read_eval_plans(
                &dir.join("plans.safetensors"),
                &scene,
                req.query,
                req.candidates,
            )?;
            Ok((scene, Some(q)))
        }
        PlanSource::Plans(files) => {
            let first = files.first().ok_or_else(|| {
                ViewerError::argument("--plans", "none", "give at least one file")
            })?;
            let scene = scene_for_plans(first, req.scene.as_deref())?;
            let mut parts = Vec::new();
            for (k, f) in files.iter().enumerate() {
                if k > 0 {
                    // Every file must belong to the same scene when it says which.
                    if let Some(dir) = f.parent().filter(|d| d.join("eval.json").is_file()) {
                        let report = dir.join("eval.json");
                        let (_, hash) = report_scene(&report)?;
                        check_scene_hash(&scene, &report, &hash)?;
                    }
                }
                let q = read_eval_plans(f, &scene, req.query, req.candidates)?;
                parts.push((plans_label(f, k), f.clone(), q));
            }
            let q = if parts.len() == 1 {
                parts.pop().expect("one").2
            } else {
                merge_queries(parts)?
            };
            Ok((scene, Some(q)))
        }
    }
}

/// The scene of a plans file: `scene_file`, checked against a sibling `eval.json` when
/// there is one; else that `eval.json`'s scene.
fn scene_for_plans(file: &Path, scene_file: Option<&Path>) -> Result<ViewScene> {
    let dir = file.parent().unwrap_or(Path::new("."));
    let has_report = dir.join("eval.json").is_file();
    match (scene_file, has_report) {
        (_, true) => eval_scene(dir, scene_file),
        (Some(f), false) => load_scene(f),
        (None, false) => Err(ViewerError::argument(
            "--scene",
            "none",
            format!(
                "{} has no eval.json beside it to name its scene: pass the scene file",
                file.display()
            ),
        )),
    }
}

/// The `scene` an `eval.json` names: (name, content hash).
fn report_scene(report: &Path) -> Result<(String, String)> {
    let text = std::fs::read_to_string(report).map_err(|e| ViewerError::io(report, e))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| ViewerError::invalid(report, "<json>", "", e.to_string()))?;
    let hash = v["scene"]["hash"].as_str().ok_or_else(|| {
        ViewerError::invalid(report, "scene.hash", &v["scene"]["hash"], "a string")
    })?;
    let name = v["scene"]["name"].as_str().unwrap_or("?");
    Ok((name.to_string(), hash.to_string()))
}

/// A label for the `k`-th plans file: its folder's name (an evaluation folder), made a
/// safe path element.
fn plans_label(file: &Path, k: usize) -> String {
    let name = file
        .parent()
        .and_then(|d| d.file_name())
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let safe: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if safe.is_empty() {
        format!("file_{k}")
    } else {
        format!("{k}_{safe}")
    }
}
