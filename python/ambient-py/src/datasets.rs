//! `ambient.Dataset`: a generated dataset folder (manifest + safetensors shards) with
//! its samples as numpy arrays.

use std::path::PathBuf;

use numpy::PyArrayDyn;
use pyo3::exceptions::PyIndexError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use ambient_datasets::{Dataset as RsDataset, DatasetScene};

use crate::convert::{ambient_err, array, to_py};
use crate::scenes::{ArmScene, Maze};

/// A dataset folder (`ambient generate … --out OUT` writes `OUT/dp` and `OUT/dq`),
/// read and checked (every shard's checksum, dtype and shape) when opened.
///
/// `len(ds)` samples; `ds[i]` is a dict with `plan (H, dof)` (equally spaced in
/// time over `duration` s), `start`, `goal (dof,)`, `query_index` and, for arm data,
/// `start_class` / `goal_class` (names); iterating yields them in order.
#[pyclass(module = "ambient._ambient", frozen)]
pub struct Dataset {
    ds: RsDataset,
}

#[pymethods]
impl Dataset {
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        py.allow_threads(|| RsDataset::open(&path))
            .map(|ds| Self { ds })
            .map_err(ambient_err)
    }

    fn __len__(&self) -> usize {
        self.ds.len()
    }

    fn __getitem__<'py>(&self, py: Python<'py>, index: isize) -> PyResult<Bound<'py, PyDict>> {
        let n = self.ds.len() as isize;
        let i = if index < 0 { index + n } else { index };
        if !(0..n).contains(&i) {
            return Err(PyIndexError::new_err(format!(
                "sample {index} of a dataset of {n}"
            )));
        }
        self.sample(py, i as usize)
    }

    fn __iter__(slf: Py<Self>) -> DatasetIter {
        DatasetIter { ds: slf, next: 0 }
    }

    /// The manifest (`manifest.json`) as a dict: generator and its parameters, seed,
    /// counts, shards with their checksums and recorded failures.
    #[getter]
    fn manifest(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, self.ds.manifest())
    }

    /// Waypoints per plan (H).
    #[getter]
    fn horizon(&self) -> usize {
        self.ds.horizon()
    }

    /// Coordinates per waypoint (2 for the maze, 7 for the arm).
    #[getter]
    fn dof(&self) -> usize {
        self.ds.dof()
    }

    /// Every plan, `(N, H, dof)` float32.
    #[getter]
    fn plans<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        array(
            py,
            self.ds.plans().to_vec(),
            &[self.ds.len(), self.ds.horizon(), self.ds.dof()],
        )
    }

    /// Every sample's start, `(N, dof)` float32 (m or rad).
    #[getter]
    fn starts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let data = self.ds.iter().flat_map(|s| s.start.to_vec()).collect();
        array(py, data, &[self.ds.len(), self.ds.dof()])
    }

    /// Every sample's goal, `(N, dof)` float32 (m or rad).
    #[getter]
    fn goals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let data = self.ds.iter().flat_map(|s| s.goal.to_vec()).collect();
        array(py, data, &[self.ds.len(), self.ds.dof()])
    }

    /// The query slot each sample answers, `(N,)` int64: in the maze's D_p and D_q,
    /// equal slots are equal queries.
    #[getter]
    fn query_index<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<i64>>> {
        array(
            py,
            self.ds.iter().map(|s| s.query_index).collect(),
            &[self.ds.len()],
        )
    }

    /// Every plan's duration (s), `(N,)` float32.
    #[getter]
    fn durations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        array(py, self.ds.durations().to_vec(), &[self.ds.len()])
    }

    /// The dataset's scene (from its `scene.json`): an `ambient.Maze` or
    /// `ambient.ArmScene`.
    #[getter]
    fn scene(&self, py: Python<'_>) -> PyResult<PyObject> {
        Ok(match self.ds.scene() {
            DatasetScene::Maze(m) => Py::new(py, Maze::wrap((**m).clone()))?.into_any(),
            DatasetScene::Arm(a) => Py::new(py, ArmScene::wrap((**a).clone()))?.into_any(),
        })
    }

    fn __repr__(&self) -> String {
        let m = self.ds.manifest();
        format!(
            "Dataset({:?}, name={:?}, samples={}, horizon={}, dof={}, generator={:?})",
            self.ds.dir().display().to_string(),
            m.name,
            self.ds.len(),
            m.horizon,
            m.dof,
            m.generator.name
        )
    }
}

impl Dataset {
    fn sample<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        let s = self.ds.get(i).expect("index checked");
        let (h, d) = (self.ds.horizon(), self.ds.dof());
        let out = PyDict::new(py);
        out.set_item("index", s.index)?;
        out.set_item("query_index", s.query_index)?;
        out.set_item("plan", array(py, s.plan.to_vec(), &[h, d])?)?;
        out.set_item("start", array(py, s.start.to_vec(), &[d])?)?;
        out.set_item("goal", array(py, s.goal.to_vec(), &[d])?)?;
        out.set_item("duration", s.duration)?;
        if let Some([a, b]) = s.classes {
            let names = &self.ds.manifest().target_classes;
            let name = |k: i64| usize::try_from(k).ok().and_then(|k| names.get(k)).cloned();
            out.set_item("start_class", name(a))?;
            out.set_item("goal_class", name(b))?;
        }
        Ok(out)
    }
}

/// Iterator over a dataset's samples.
#[pyclass(module = "ambient._ambient")]
pub struct DatasetIter {
    ds: Py<Dataset>,
    next: usize,
}

#[pymethods]
impl DatasetIter {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let ds = self.ds.get();
        if self.next >= ds.ds.len() {
            return Ok(None);
        }
        self.next += 1;
        ds.sample(py, self.next - 1).map(Some)
    }
}
