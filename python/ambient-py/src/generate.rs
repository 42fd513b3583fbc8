//! `ambient.GenerationJob`: paired dataset generation split into shards that any
//! process can generate alone — what `python -m ambient.ray generate` hands to Ray
//! tasks. The same job and shard index give byte-identical shard files wherever they
//! run; the driver lists them in the manifest in order.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use ambient_datasets::arm::{arm_job, ArmDatasetsConfig};
use ambient_datasets::generate::{maze_job, MazeDatasetsConfig, Runtime, Which};
use ambient_datasets::manifest::ShardEntry;
use ambient_datasets::slots::DatasetJob;
use ambient_planners::bridge::pool::WorkerCommand;
use ambient_scenes::arm::ArmScene;
use ambient_scenes::Maze;

use crate::convert::{self, ambient_err, to_py, value_err};

enum Scene {
    Maze(Arc<Maze>, Box<MazeDatasetsConfig>),
    Arm(Arc<ArmScene>, Box<ArmDatasetsConfig>),
}

/// A paired D_p / D_q generation on the maze (`environment="maze"`: GCS + RRT) or an
/// arm scene (`"shelf"`: trajectory optimisation + RRTConnect), with the full config
/// as a dict (the TOML of `ambient generate --config`, e.g. `{"dp": {"count": 10},
/// "common": {"seed": 3, "shard_size": 5}}`; missing fields take the paper's
/// defaults). `scene` is a scene file (default: the built-in maze or shelf).
/// `workers` is the number of OMPL/Drake worker processes each call may start;
/// `worker_command` the command line of one (default: this Python running
/// `ambient._worker`).
#[pyclass(module = "ambient._ambient", frozen)]
pub struct GenerationJob {
    scene: Scene,
    runtime: Runtime,
    environment: String,
    scene_path: Option<PathBuf>,
}

fn which(name: &str) -> PyResult<Which> {
    Which::parse(name)
        .ok_or_else(|| value_err(format!("dataset = {name:?}: expected \"dp\" or \"dq\"")))
}

fn entry_from(py: Python<'_>, d: &Bound<'_, PyAny>) -> PyResult<ShardEntry> {
    let text: String = py.import("json")?.call_method1("dumps", (d,))?.extract()?;
    serde_json::from_str(&text).map_err(|e| value_err(format!("shard entry: {e}")))
}

impl GenerationJob {
    fn job(&self, which: Which) -> PyResult<DatasetJob<'_>> {
        match &self.scene {
            Scene::Maze(m, cfg) => maze_job(m, cfg, &self.runtime, which),
            Scene::Arm(a, cfg) => arm_job(a, cfg, &self.runtime, which),
        }
        .map_err(ambient_err)
    }
}

#[pymethods]
impl GenerationJob {
    #[new]
    #[pyo3(signature = (environment, config=None, scene=None, workers=1, worker_command=None))]
    fn new(
        py: Python<'_>,
        environment: &str,
        config: Option<&Bound<'_, PyDict>>,
        scene: Option<PathBuf>,
        workers: usize,
        worker_command: Option<Vec<String>>,
    ) -> PyResult<Self> {
        if workers == 0 {
            return Err(value_err("workers = 0: need at least one worker process"));
        }
        let worker = match worker_command {
            Some(cmd) if !cmd.is_empty() => WorkerCommand {
                program: cmd[0].clone().into(),
                args: cmd[1..].to_vec(),
            },
            Some(_) => return Err(value_err("worker_command: empty command line")),
            None => {
                let exe: PathBuf = py.import("sys")?.getattr("executable")?.extract()?;
                WorkerCommand {
                    program: exe,
                    args: vec!["-m".into(), "ambient._worker".into()],
                }
            }
        };
        let scene_obj = match environment {
            "maze" => {
                let maze = match &scene {
                    Some(p) => Maze::load(p).map_err(ambient_err)?,
                    None => Maze::default_maze(),
                };
                let cfg = convert::config(
                    MazeDatasetsConfig::default(),
                    config,
                    "maze datasets config",
                )?;
                cfg.validate().map_err(ambient_err)?;
                Scene::Maze(Arc::new(maze), Box::new(cfg))
            }
            "shelf" | "arm" => {
                let arm = match &scene {
                    Some(p) => ArmScene::load(p).map_err(ambient_err)?,
                    None => ArmScene::default_shelf(),
                };
                let cfg =
                    convert::config(ArmDatasetsConfig::default(), config, "arm datasets config")?;
                cfg.validate().map_err(ambient_err)?;
                Scene::Arm(Arc::new(arm), Box::new(cfg))
            }
            other => {
                return Err(value_err(format!(
                    "environment = {other:?}: expected \"maze\" or \"shelf\""
                )))
            }
        };
        Ok(Self {
            scene: scene_obj,
            runtime: Runtime {
                worker,
                workers,
                progress: false,
            },
            environment: environment.into(),
            scene_path: scene,
        })
    }

    /// `maze` or `shelf`.
    #[getter]
    fn environment(&self) -> String {
        self.environment.clone()
    }

    /// The scene file given (None: the built-in scene).
    #[getter]
    fn scene_path(&self) -> Option<PathBuf> {
        self.scene_path.clone()
    }

    /// The resolved config (every field), as a dict that rebuilds this job.
    #[getter]
    fn config(&self, py: Python<'_>) -> PyResult<PyObject> {
        match &self.scene {
            Scene::Maze(_, c) => to_py(py, c.as_ref()),
            Scene::Arm(_, c) => to_py(py, c.as_ref()),
        }
    }

    /// Shards of `dataset` (`"dp"` or `"dq"`).
    fn total_shards(&self, dataset: &str) -> PyResult<usize> {
        Ok(self.job(which(dataset)?)?.total_shards())
    }

    /// The file name of shard `k` inside a dataset folder.
    #[staticmethod]
    fn shard_file(k: usize) -> String {
        ambient_datasets::shard::shard_file_name(k)
    }

    /// Opens (checking that the parameters match and listed shards are intact) or
    /// starts the folder `out/<dataset>`; returns its manifest as a dict.
    fn open(&self, py: Python<'_>, out: PathBuf, dataset: &str) -> PyResult<PyObject> {
        let w = which(dataset)?;
        let j = self.job(w)?;
        let m = py
            .allow_threads(|| j.open(&out.join(w.name())))
            .map_err(ambient_err)?;
        to_py(py, &m)
    }

    /// Generates shard `k` of `dataset` into `out/<dataset>` (the file written
    /// atomically; the manifest untouched); returns its manifest entry as a dict.
    fn shard(&self, py: Python<'_>, out: PathBuf, dataset: &str, k: usize) -> PyResult<PyObject> {
        let w = which(dataset)?;
        let j = self.job(w)?;
        let e = py
            .allow_threads(|| j.shard(&out.join(w.name()), k))
            .map_err(ambient_err)?;
        to_py(py, &e)
    }

    /// Appends shard entries (as `shard` returns them, the next ones in order) to
    /// `out/<dataset>`'s manifest, checking each file's checksum; the manifest is
    /// marked complete when every shard is listed. Returns the manifest.
    fn record(
        &self,
        py: Python<'_>,
        out: PathBuf,
        dataset: &str,
        entries: Vec<Bound<'_, PyAny>>,
    ) -> PyResult<PyObject> {
        let w = which(dataset)?;
        let j = self.job(w)?;
        let entries = entries
            .iter()
            .map(|e| entry_from(py, e))
            .collect::<PyResult<Vec<_>>>()?;
        let m = py
            .allow_threads(|| j.record(&out.join(w.name()), entries))
            .map_err(ambient_err)?;
        to_py(py, &m)
    }

    /// Generates (or resumes) `out/<dataset>` in this process, like `ambient
    /// generate`; returns the manifest.
    #[pyo3(signature = (out, dataset, progress=false))]
    fn run(
        &self,
        py: Python<'_>,
        out: PathBuf,
        dataset: &str,
        progress: bool,
    ) -> PyResult<PyObject> {
        let w = which(dataset)?;
        let j = self.job(w)?;
        let m = py
            .allow_threads(|| j.run(&out.join(w.name()), progress))
            .map_err(ambient_err)?;
        to_py(py, &m)
    }
}

/// Serves the OMPL/Drake bridge protocol on stdin/stdout until stdin closes (what
/// `python -m ambient._worker` runs); returns the exit code.
#[pyfunction]
pub fn serve_bridge_worker(py: Python<'_>) -> i32 {
    py.allow_threads(ambient_planners::bridge::worker::serve_stdio)
}
