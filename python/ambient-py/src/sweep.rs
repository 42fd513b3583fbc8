//! `ambient.Sweep`: a sweep file (`ambient sweep --config`) whose runs can be trained
//! and evaluated one at a time in any process — what `python -m ambient.ray sweep`
//! hands to Ray tasks — and whose reports are written from all of them.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use ambient_datasets::BuiltInScene;
use ambient_eval::harness::{
    arm_data_config, maze_data_config, read_config, runs, sweep, SweepConfig, SweepContext,
};

use crate::convert::{ambient_err, to_py, value_err};

/// A sweep: `config` is its TOML file; `out`, `data` (a folder holding `dp/` and
/// `dq/`), `steps` and `queries` replace the file's values as `ambient sweep`'s flags
/// do. `run(names)` trains and evaluates those runs (resuming finished work) and
/// writes the reports over them; `run()` covers every run.
#[pyclass(module = "ambient._ambient", frozen)]
pub struct Sweep {
    cfg: SweepConfig,
    path: PathBuf,
}

#[pymethods]
impl Sweep {
    #[new]
    #[pyo3(signature = (config, out=None, data=None, steps=None, queries=None))]
    fn new(
        config: PathBuf,
        out: Option<PathBuf>,
        data: Option<PathBuf>,
        steps: Option<usize>,
        queries: Option<usize>,
    ) -> PyResult<Self> {
        let mut cfg: SweepConfig = read_config(&config).map_err(ambient_err)?;
        if let Some(o) = out {
            cfg.out = o;
        }
        if let Some(d) = data {
            cfg.data.dir = Some(d);
        }
        if let Some(s) = steps {
            cfg.train.steps = s;
        }
        if let Some(q) = queries {
            cfg.eval.queries = q;
        }
        Ok(Self { cfg, path: config })
    }

    /// The output folder.
    #[getter]
    fn out(&self) -> PathBuf {
        self.cfg.out.clone()
    }

    /// The datasets folder: `data.dir`, else `out/data` (generated there).
    #[getter]
    fn data_dir(&self) -> PathBuf {
        self.cfg
            .data
            .dir
            .clone()
            .unwrap_or_else(|| self.cfg.out.join("data"))
    }

    /// The names of the grid's runs, in the reports' order.
    fn run_names(&self) -> Vec<String> {
        let d = self.data_dir();
        runs(&self.cfg, &d.join("dp"), &d.join("dq"))
            .into_iter()
            .map(|r| r.name)
            .collect()
    }

    /// How the sweep's datasets are generated: a dict with `environment`, `config`
    /// and `scene` — the arguments of `ambient.GenerationJob` — or None when `data`
    /// names existing datasets.
    fn data_generation(&self, py: Python<'_>) -> PyResult<Option<PyObject>> {
        if self.cfg.data.dir.is_some() {
            return Ok(None);
        }
        let d = PyDict::new(py);
        let data = &self.cfg.data;
        let config = match data.environment {
            BuiltInScene::Maze => to_py(py, &maze_data_config(data).map_err(ambient_err)?)?,
            BuiltInScene::Shelf => to_py(py, &arm_data_config(data).map_err(ambient_err)?)?,
        };
        d.set_item("environment", data.environment.name())?;
        d.set_item("config", config)?;
        d.set_item("scene", data.scene.clone())?;
        Ok(Some(d.into_any().unbind()))
    }

    /// Trains and evaluates the runs `names` (all when None), resuming whatever is
    /// done, and (unless `reports=False`) writes `results.{json,md}` and the Pareto
    /// plot over them. The
    /// datasets must exist (`data_dir`). Returns the results as a dict.
    #[pyo3(signature = (names=None, device="cpu", reports=true))]
    fn run(
        &self,
        py: Python<'_>,
        names: Option<Vec<String>>,
        device: &str,
        reports: bool,
    ) -> PyResult<PyObject> {
        let device = ambient_eval::harness::device(device).map_err(|e| value_err(e.to_string()))?;
        let mut cfg = self.cfg.clone();
        cfg.data.dir = Some(self.data_dir());
        let only = names.unwrap_or_default();
        let mut command = format!(
            "python -m ambient.ray sweep --config {} --data {}",
            self.path.display(),
            self.data_dir().display()
        );
        if !only.is_empty() {
            command.push_str(&format!(" (runs {})", only.join(",")));
        }
        let ctx = SweepContext {
            device,
            runtime: None,
            command,
            reports,
        };
        let results = py
            .allow_threads(|| sweep(&cfg, &only, &ctx))
            .map_err(ambient_err)?;
        to_py(py, &results)
    }
}
