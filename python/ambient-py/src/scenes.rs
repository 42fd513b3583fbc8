//! `ambient.Maze` and `ambient.ArmScene`: scene files, generators, the arm's kinematics
//! and batched collision queries on numpy arrays, IK and query sampling.

use std::path::PathBuf;
use std::sync::Arc;

use numpy::{PyArray1, PyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use ambient_eval::environment::{ArmEnvironment, Environment, MazeEnvironment};
use ambient_scenes::arm::batch::BatchChecker;
use ambient_scenes::arm::files::{write_json_atomic, QueryFile};
use ambient_scenes::arm::ik::{self, IkConfig};
use ambient_scenes::arm::queries::{sample_query, sample_target, ArmQuery, ArmQueryConfig};
use ambient_scenes::arm::shelf::ShelfConfig;
use ambient_scenes::arm::{ArmScene as RsArmScene, TargetClass};
use ambient_scenes::seed::derive_seed;
use ambient_scenes::{Maze as RsMaze, MazeConfig, QuerySampler, SamplerConfig};

use crate::convert::{self, ambient_err, array, array1, batch, floats, value_err, vector};

type Array<'py> = Bound<'py, PyArrayDyn<f64>>;

/// One IK draw: configuration, target, position error, clearance, found.
type IkRow = (Vec<f64>, [f64; 3], f64, f64, bool);

/// Configurations per parallel task of the batched arm queries: large enough that the
/// task overhead is small against ~1 µs per check, small enough to spread 2 cores.
const ARM_CHUNK: usize = 256;

/// The 2-D maze (m): walls, padded free space, exact signed distances and queries.
///
/// >>> import ambient
/// >>> maze = ambient.Maze.default()
/// >>> maze.is_free([[0.5, 0.5], [2.5, 0.0]]).tolist()
/// [True, False]
#[pyclass(module = "ambient._ambient", frozen)]
pub struct Maze {
    pub(crate) maze: Arc<RsMaze>,
    pub(crate) env: Arc<dyn Environment>,
}

impl Maze {
    pub(crate) fn wrap(maze: RsMaze) -> Self {
        let env: Arc<dyn Environment> = Arc::new(MazeEnvironment::new(maze.clone()));
        Self {
            maze: Arc::new(maze),
            env,
        }
    }
}

fn points(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<Vec<[f64; 2]>> {
    let f = batch(obj, arg, 2, "x, y in m")?;
    Ok((0..f.rows())
        .map(|i| {
            let r = f.row(i, 2);
            [r[0], r[1]]
        })
        .collect())
}

#[pymethods]
impl Maze {
    /// The paper's maze (the built-in default scene).
    #[staticmethod]
    fn default() -> Self {
        Self::wrap(RsMaze::default_maze())
    }

    /// A generated maze; keyword arguments are `MazeConfig` fields (`seed`, `rows`,
    /// `cols`, `cell_size`, `wall_thickness`, `padding`, `extra_openings`).
    #[staticmethod]
    #[pyo3(signature = (**config))]
    fn generate(config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let cfg = convert::config(MazeConfig::default(), config, "maze config")?;
        RsMaze::generate(&cfg).map(Self::wrap).map_err(ambient_err)
    }

    /// Reads a maze scene file (`ambient scene maze`).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        RsMaze::load(&path).map(Self::wrap).map_err(ambient_err)
    }

    /// The scene file's JSON text.
    fn to_json(&self) -> String {
        self.maze.to_json()
    }

    /// Writes the scene file (atomically).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.maze.save(&path).map_err(ambient_err)
    }

    /// The scene's name, as its file records it.
    #[getter]
    fn name(&self) -> String {
        self.maze.name().to_string()
    }

    /// `sha256:<hex>` of the scene, as datasets and checkpoints record it.
    #[getter]
    fn content_hash(&self) -> String {
        self.maze.content_hash().to_string()
    }

    /// Coordinates per configuration: 2 (x, y in m).
    #[getter]
    fn dof(&self) -> usize {
        2
    }

    /// `(lower, upper)` corners of the maze (m).
    #[getter]
    fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        let b = self.maze.bounds();
        (b.lower, b.upper)
    }

    /// Obstacle padding (m) every planner keeps from the walls.
    #[getter]
    fn padding(&self) -> f64 {
        self.maze.padding()
    }

    /// The walls as `(W, 2, 2)`: `[i, 0]` the lower corner, `[i, 1]` the upper (m).
    #[getter]
    fn walls<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let w = self.maze.walls();
        let data = w
            .iter()
            .flat_map(|a| {
                let (c, h) = (a.center, a.half_extents);
                [c[0] - h[0], c[1] - h[1], c[0] + h[0], c[1] + h[1]]
            })
            .collect();
        array(py, data, &[w.len(), 2, 2])
    }

    /// Whether each point `(N, 2)` is inside the bounds and outside the padded walls.
    fn is_free<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let p = self::points(points, "points")?;
        Ok(array1(
            py,
            p.iter().map(|&q| self.maze.is_free(q)).collect(),
        ))
    }

    /// Signed distance (m) of each point `(N, 2)` to the unpadded walls: negative
    /// inside a wall.
    fn signed_distance<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = self::points(points, "points")?;
        Ok(array1(
            py,
            p.iter().map(|&q| self.maze.signed_distance(q)).collect(),
        ))
    }

    /// Whether the straight segment `a → b` stays in the padded free space (exact).
    fn segment_is_free(&self, a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<bool> {
        let a = vector(a, "a", 2, "m")?;
        let b = vector(b, "b", 2, "m")?;
        Ok(self.maze.segment_is_free([a[0], a[1]], [b[0], b[1]]))
    }

    /// Queries `0..n` of the stream `seed` as `(starts (n, 2), goals (n, 2))`: the
    /// sampler the datasets and evaluations use (ends at least 1 m apart).
    #[pyo3(signature = (n, seed=0))]
    fn sample_queries<'py>(
        &self,
        py: Python<'py>,
        n: usize,
        seed: u64,
    ) -> PyResult<(Array<'py>, Array<'py>)> {
        // The sampler's defaults only: it rejects until the ends are far enough apart,
        // so a separation the maze cannot hold would never return.
        let sampler = QuerySampler::new(&self.maze, SamplerConfig::default());
        let qs: Vec<_> = (0..n as u64).map(|i| sampler.query(seed, i)).collect();
        let s = qs.iter().flat_map(|q| q.start).collect();
        let g = qs.iter().flat_map(|q| q.goal).collect();
        Ok((array(py, s, &[n, 2])?, array(py, g, &[n, 2])?))
    }

    /// Raises `ValueError` unless `q` is a valid start or goal (finite, in bounds,
    /// outside the padded walls); `name` names it in the message.
    #[pyo3(signature = (q, name="q"))]
    fn check_query(&self, q: &Bound<'_, PyAny>, name: &str) -> PyResult<()> {
        let f = floats(q, name)?;
        self.maze
            .check_query(&f.data, name)
            .map_err(|e| value_err(e.to_string()))
    }

    fn __repr__(&self) -> String {
        format!(
            "Maze(name={:?}, hash={:?})",
            self.maze.name(),
            self.maze.content_hash()
        )
    }
}

/// A 7-DoF arm scene (rad, m): the robot, its base, the obstacles and the points of
/// interest queries are drawn from; forward kinematics and collision checks run on
/// numpy batches `(N, dof)` without a Python call per row, and release the GIL.
///
/// >>> import ambient
/// >>> scene = ambient.ArmScene.default_shelf()
/// >>> bool(scene.is_free(scene.home)[0])
/// True
#[pyclass(module = "ambient._ambient", frozen)]
pub struct ArmScene {
    pub(crate) scene: Arc<RsArmScene>,
    pub(crate) env: Arc<dyn Environment>,
    batch: BatchChecker,
}

impl ArmScene {
    pub(crate) fn wrap(scene: RsArmScene) -> Self {
        let env: Arc<dyn Environment> = Arc::new(ArmEnvironment::new(scene.clone()));
        let batch = BatchChecker::new(scene.checker());
        Self {
            scene: Arc::new(scene),
            env,
            batch,
        }
    }

    fn configs(&self, q: &Bound<'_, PyAny>, arg: &str) -> PyResult<convert::Floats> {
        batch(q, arg, self.scene.robot().dof(), "joint values in rad")
    }
}

fn class_by_name(name: &str) -> PyResult<TargetClass> {
    TargetClass::ALL
        .into_iter()
        .find(|c| c.name() == name)
        .ok_or_else(|| {
            let names: Vec<&str> = TargetClass::ALL.iter().map(|c| c.name()).collect();
            value_err(format!(
                "target_class = {name:?}: expected one of {}",
                names.join(", ")
            ))
        })
}

/// A query file's queries as a dict of arrays.
fn queries_dict<'py>(py: Python<'py>, qs: &[ArmQuery], dof: usize) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = qs.len();
    d.set_item(
        "start",
        array(
            py,
            qs.iter().flat_map(|q| q.start.clone()).collect(),
            &[n, dof],
        )?,
    )?;
    d.set_item(
        "goal",
        array(
            py,
            qs.iter().flat_map(|q| q.goal.clone()).collect(),
            &[n, dof],
        )?,
    )?;
    let names = |f: fn(&ArmQuery) -> TargetClass| -> Vec<&'static str> {
        qs.iter().map(|q| f(q).name()).collect()
    };
    d.set_item(
        "start_class",
        PyList::new(py, names(|q| q.start_end.class))?,
    )?;
    d.set_item("goal_class", PyList::new(py, names(|q| q.goal_end.class))?)?;
    d.set_item(
        "straight_line_free",
        array1(py, qs.iter().map(|q| q.straight_line_free).collect()),
    )?;
    Ok(d)
}

#[pymethods]
impl ArmScene {
    /// The shipped default shelf-and-bin scene.
    #[staticmethod]
    fn default_shelf() -> Self {
        Self::wrap(RsArmScene::default_shelf())
    }

    /// A procedural shelf scene; keyword arguments are `ShelfConfig` fields (`seed`,
    /// `shelf_distance`, `levels`, …).
    #[staticmethod]
    #[pyo3(signature = (**config))]
    fn generate_shelf(py: Python<'_>, config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let cfg = convert::config(ShelfConfig::default(), config, "shelf config")?;
        py.allow_threads(|| RsArmScene::generate_shelf(&cfg))
            .map(Self::wrap)
            .map_err(ambient_err)
    }

    /// Reads an arm scene file (`ambient scene shelf`, `ambient scene mbm`).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        RsArmScene::load(&path).map(Self::wrap).map_err(ambient_err)
    }

    /// The scene file's JSON text.
    fn to_json(&self) -> String {
        self.scene.to_json()
    }

    /// Writes the scene file (atomically).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.scene.save(&path).map_err(ambient_err)
    }

    /// The scene's name, as its file records it.
    #[getter]
    fn name(&self) -> String {
        self.scene.name().to_string()
    }

    /// `sha256:<hex>` of the scene, as datasets and checkpoints record it.
    #[getter]
    fn content_hash(&self) -> String {
        self.scene.content_hash().to_string()
    }

    /// Joints of the robot (7 for the Panda).
    #[getter]
    fn dof(&self) -> usize {
        self.scene.robot().dof()
    }

    /// URDF names of the actuated joints, in configuration order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.scene.robot().joint_names().to_vec()
    }

    /// Lower joint limits (rad).
    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.scene.robot().lower().to_vec())
    }

    /// Upper joint limits (rad).
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.scene.robot().upper().to_vec())
    }

    /// Joint velocity limits (rad/s).
    #[getter]
    fn velocity_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.scene.robot().velocity_limits().to_vec())
    }

    /// The scene's home configuration (rad).
    #[getter]
    fn home<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.scene.home())
    }

    /// Clearance (m) every query end keeps from obstacles.
    #[getter]
    fn clearance(&self) -> f64 {
        self.scene.clearance()
    }

    /// URDF link names, in the order of `fk`'s link axis.
    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.scene
            .robot()
            .links()
            .iter()
            .map(|l| l.name.clone())
            .collect()
    }

    /// Collision sphere radii (m), in the order of `sphere_centers`.
    #[getter]
    fn sphere_radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(
            py,
            self.scene
                .robot()
                .spheres()
                .iter()
                .map(|s| s.radius)
                .collect(),
        )
    }

    /// Index (into `link_names`) of the link each collision sphere is fixed to.
    #[getter]
    fn sphere_links<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        array1(
            py,
            self.scene
                .robot()
                .spheres()
                .iter()
                .map(|s| s.link as i64)
                .collect(),
        )
    }

    /// Link frames in the world, `(N, L, 4, 4)` homogeneous transforms (m), for
    /// configurations `q` `(N, dof)` (or `(dof,)`, giving N = 1).
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let f = self.configs(q, "q")?;
        let (robot, base, dof) = (self.scene.robot(), self.scene.base(), self.dof());
        let links = robot.links().len();
        let data: Vec<f64> = py.allow_threads(|| {
            (0..f.rows())
                .into_par_iter()
                .flat_map_iter(|i| {
                    robot
                        .link_poses(base, f.row(i, dof))
                        .into_iter()
                        .flat_map(|p| {
                            let m = p.to_homogeneous();
                            // nalgebra is column-major; numpy rows are rows.
                            (0..4)
                                .flat_map(move |r| (0..4).map(move |c| m[(r, c)]))
                                .collect::<Vec<_>>()
                        })
                })
                .collect()
        });
        array(py, data, &[f.rows(), links, 4, 4])
    }

    /// End-effector positions in the world, `(N, 3)` (m).
    fn end_effector<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let f = self.configs(q, "q")?;
        let (robot, base, dof) = (self.scene.robot(), self.scene.base(), self.dof());
        let data: Vec<f64> = py.allow_threads(|| {
            (0..f.rows())
                .into_par_iter()
                .flat_map_iter(|i| {
                    let p = robot.end_effector_position(base, f.row(i, dof));
                    [p.x, p.y, p.z]
                })
                .collect()
        });
        array(py, data, &[f.rows(), 3])
    }

    /// Collision sphere centres in the world, `(N, S, 3)` (m).
    fn sphere_centers<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let f = self.configs(q, "q")?;
        let (robot, base, dof) = (self.scene.robot(), self.scene.base(), self.dof());
        let s = robot.spheres().len();
        let data: Vec<f64> = py.allow_threads(|| {
            (0..f.rows())
                .into_par_iter()
                .flat_map_iter(|i| {
                    robot
                        .sphere_centers(base, f.row(i, dof))
                        .into_iter()
                        .flat_map(|c| [c.x, c.y, c.z])
                })
                .collect()
        });
        array(py, data, &[f.rows(), s, 3])
    }

    /// Whether each configuration `(N, dof)` is inside the joint limits and free of
    /// obstacle and self collision (the planners' batched sphere check; a row with a
    /// NaN is not free).
    fn is_free<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let f = self.configs(q, "q")?;
        let dof = self.dof();
        let robot = self.scene.robot();
        let out: Vec<bool> = py.allow_threads(|| {
            let rows: Vec<&[f64]> = (0..f.rows()).map(|i| f.row(i, dof)).collect();
            rows.par_chunks(ARM_CHUNK)
                .flat_map_iter(|chunk| {
                    let free = self.batch.is_free_many(chunk);
                    chunk
                        .iter()
                        .zip(free)
                        .map(|(q, ok)| {
                            ok && q.iter().all(|v| v.is_finite()) && robot.within_limits(q)
                        })
                        .collect::<Vec<_>>()
                })
                .collect()
        });
        Ok(array1(py, out))
    }

    /// Signed distance (m) of each configuration `(N, dof)`: the smallest distance
    /// between a robot sphere and an obstacle or a non-adjacent sphere, negative when
    /// penetrating; NaN for a row with a non-finite value.
    fn signed_distance<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let f = self.configs(q, "q")?;
        let dof = self.dof();
        let checker = self.scene.checker();
        let out: Vec<f64> = py.allow_threads(|| {
            (0..f.rows())
                .into_par_iter()
                .map(|i| checker.signed_distance(f.row(i, dof)))
                .collect()
        });
        Ok(array1(py, out))
    }

    /// Whether the straight joint-space motion `a → b` is free at configurations at
    /// most `resolution` rad apart (both ends included).
    #[pyo3(signature = (a, b, resolution=1.0/32.0))]
    fn segment_is_free(
        &self,
        py: Python<'_>,
        a: &Bound<'_, PyAny>,
        b: &Bound<'_, PyAny>,
        resolution: f64,
    ) -> PyResult<bool> {
        let dof = self.dof();
        let a = vector(a, "a", dof, "rad")?;
        let b = vector(b, "b", dof, "rad")?;
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(value_err(format!(
                "resolution = {resolution}: must be a positive angle (rad)"
            )));
        }
        Ok(py.allow_threads(|| {
            ambient_scenes::arm::queries::segment_is_free(&self.scene, &a, &b, resolution)
        }))
    }

    /// IK by target class: for each of `n` draws (draw i from its own stream of
    /// `seed`), a target point of `target_class` (`shelf_cavity`, `bin_interior`,
    /// `object_top`, `free_space`) and a configuration reaching it with the scene's
    /// clearance. Returns a dict: `q (n, dof)`, `target (n, 3)`, `found (n,)`,
    /// `position_error (n,)` (m) and `clearance (n,)` (m); rows not found are NaN.
    /// Keyword arguments are `IkConfig` fields.
    #[pyo3(signature = (target_class, n, seed=0, **ik))]
    fn sample_ik<'py>(
        &self,
        py: Python<'py>,
        target_class: &str,
        n: usize,
        seed: u64,
        ik: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let class = class_by_name(target_class)?;
        if self.scene.points_of_interest(class).is_empty() {
            return Err(value_err(format!(
                "target_class = {target_class:?}: the scene {} has no such points of interest",
                self.scene.name()
            )));
        }
        let cfg = convert::config(IkConfig::default(), ik, "ik config")?;
        let (scene, dof) = (&self.scene, self.dof());
        let rows: Vec<IkRow> = py.allow_threads(|| {
            (0..n as u64)
                .into_par_iter()
                .map(|i| {
                    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, &[0x1C_7A, i]));
                    let nan = (
                        vec![f64::NAN; dof],
                        [f64::NAN; 3],
                        f64::NAN,
                        f64::NAN,
                        false,
                    );
                    let Some(p) = sample_target(scene, class, &mut rng) else {
                        return nan;
                    };
                    match ik::solve(scene.checker(), &p, scene.clearance(), &cfg, &mut rng) {
                        Some(s) => (s.q, p.into(), s.position_error, s.clearance, true),
                        None => (vec![f64::NAN; dof], p.into(), f64::NAN, f64::NAN, false),
                    }
                })
                .collect()
        });
        let d = PyDict::new(py);
        d.set_item(
            "q",
            array(
                py,
                rows.iter().flat_map(|r| r.0.clone()).collect(),
                &[n, dof],
            )?,
        )?;
        d.set_item(
            "target",
            array(py, rows.iter().flat_map(|r| r.1).collect(), &[n, 3])?,
        )?;
        d.set_item("found", array1(py, rows.iter().map(|r| r.4).collect()))?;
        d.set_item(
            "position_error",
            array1(py, rows.iter().map(|r| r.2).collect()),
        )?;
        d.set_item("clearance", array1(py, rows.iter().map(|r| r.3).collect()))?;
        Ok(d)
    }

    /// Start/goal queries `0..n` of the stream `seed` (the sampler of `ambient
    /// queries`, query i from its own stream): a dict with `start`, `goal` `(M, dof)`,
    /// `start_class`, `goal_class` (names) and `straight_line_free (M,)`; M ≤ n where
    /// a query found no end. With `out`, also writes the query file `ambient queries`
    /// writes (atomically).
    #[pyo3(signature = (n, seed=0, out=None))]
    fn sample_queries<'py>(
        &self,
        py: Python<'py>,
        n: usize,
        seed: u64,
        out: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyDict>> {
        if self.scene.spec().points_of_interest.is_empty() {
            return Err(value_err(format!(
                "the scene {} has no points of interest to draw targets from",
                self.scene.name()
            )));
        }
        let cfg = ArmQueryConfig::default();
        let scene = &self.scene;
        let qs: Vec<ArmQuery> = py.allow_threads(|| {
            (0..n as u64)
                .into_par_iter()
                .map(|i| sample_query(scene, seed, i, &cfg))
                .collect::<Vec<_>>()
                .into_iter()
                .flatten()
                .collect()
        });
        let d = queries_dict(py, &qs, self.dof())?;
        if let Some(path) = out {
            let file = QueryFile::new(scene, seed, cfg, n, qs);
            write_json_atomic(&path, &file).map_err(ambient_err)?;
        }
        Ok(d)
    }

    /// Reads a query file (`ambient queries`), checking every start and goal against
    /// this scene; the same dict as `sample_queries`.
    fn load_queries<'py>(&self, py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
        let file = QueryFile::load(&path, &self.scene).map_err(ambient_err)?;
        queries_dict(py, &file.queries, self.dof())
    }

    /// Raises `ValueError` unless `q` is a valid start or goal (finite, the robot's
    /// dof, inside the joint limits, clear by the scene's clearance).
    #[pyo3(signature = (q, name="q"))]
    fn check_query(&self, q: &Bound<'_, PyAny>, name: &str) -> PyResult<()> {
        let f = floats(q, name)?;
        self.scene
            .check_query(&f.data, name)
            .map_err(|e| value_err(e.to_string()))
    }

    fn __repr__(&self) -> String {
        format!(
            "ArmScene(name={:?}, hash={:?}, dof={})",
            self.scene.name(),
            self.scene.content_hash(),
            self.dof()
        )
    }
}

/// A scene file of either kind: an `ArmScene` when its format is `ambient-scene/arm`,
/// else a `Maze`.
#[pyfunction]
pub fn load_scene(py: Python<'_>, path: PathBuf) -> PyResult<PyObject> {
    use ambient_datasets::DatasetScene;
    match DatasetScene::load_file(&path).map_err(ambient_err)? {
        DatasetScene::Maze(m) => Ok(Py::new(py, Maze::wrap(*m))?.into_any()),
        DatasetScene::Arm(a) => Ok(Py::new(py, ArmScene::wrap(*a))?.into_any()),
    }
}

/// The scene argument of the planners and metrics: a `Maze` or an `ArmScene`.
pub enum SceneArg {
    Maze(Arc<RsMaze>, Arc<dyn Environment>),
    Arm(Arc<RsArmScene>, Arc<dyn Environment>),
}

impl SceneArg {
    pub fn extract(obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(m) = obj.downcast::<Maze>() {
            let m = m.get();
            return Ok(Self::Maze(m.maze.clone(), m.env.clone()));
        }
        if let Ok(a) = obj.downcast::<ArmScene>() {
            let a = a.get();
            return Ok(Self::Arm(a.scene.clone(), a.env.clone()));
        }
        Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "scene: expected an ambient.Maze or ambient.ArmScene, got {}",
            obj.get_type().name()?
        )))
    }

    pub fn env(&self) -> &dyn Environment {
        match self {
            Self::Maze(_, e) | Self::Arm(_, e) => e.as_ref(),
        }
    }

    pub fn dof(&self) -> usize {
        self.env().dof()
    }
}
