//! `ambient.DiffusionPlanner`: a checkpoint trained here (`ambient train`, `ambient
//! sweep`), sampling plans on CPU or CUDA, with best-of-N selection by the scene's
//! success checks.

use std::path::PathBuf;
use std::sync::Mutex;

use numpy::PyArrayDyn;
use pyo3::prelude::*;

use ambient_datasets::BuiltInScene;
use ambient_eval::best_of_n::pick_best;
use ambient_eval::harness::{built_in_scene_for, checked_meta};
use ambient_eval::{Smoothness, TimedSmoothness};
use ambient_nmp::policy::{pad_rollouts, Policy};
use ambient_nmp::trainer::Trainer;

use crate::convert::{ambient_err, array, value_err, vector};
use crate::metrics::criteria;
use crate::scenes::SceneArg;

/// A trained diffusion planner. `scene` is the scene its starts and goals are
/// checked in and its best-of-N candidates judged by (default: the built-in maze or
/// shelf, by the checkpoint's dof); the checkpoint's recorded scene hash must match.
/// `sampler` overrides the checkpoint's reverse process, in `ambient eval
/// --diffusion-sampler`'s grammar (for example `"ddim:10,grid=karras"`), and
/// `spline_control_points` its B-spline projection of the plans (`ambient eval
/// --spline-control-points`: K control points, 0 for plans as sampled).
///
/// >>> planner = ambient.DiffusionPlanner("runs/demo/runs/ambient-sigma-0.074/checkpoint")  # doctest: +SKIP
/// >>> planner.plan(start, goal, n=4, best_of=16).shape                         # doctest: +SKIP
/// (4, 64, 2)
#[pyclass(module = "ambient._ambient", frozen)]
pub struct DiffusionPlanner {
    // tch tensors are Send but not Sync: one sampling call at a time.
    trainer: Mutex<Trainer>,
    scene: SceneArg,
    scene_obj: PyObject,
    path: PathBuf,
}

/// The harness's device parser (`cpu`, `cuda`, `cuda:N`, each checked to exist), its
/// errors as `ValueError`.
fn device(name: &str) -> PyResult<tch::Device> {
    ambient_eval::harness::device(name).map_err(|e| value_err(e.to_string()))
}

#[pymethods]
impl DiffusionPlanner {
    #[new]
    #[pyo3(signature = (checkpoint, device="cpu", scene=None, sampler=None, spline_control_points=None))]
    fn new(
        py: Python<'_>,
        checkpoint: PathBuf,
        device: &str,
        scene: Option<Bound<'_, PyAny>>,
        sampler: Option<&str>,
        spline_control_points: Option<usize>,
    ) -> PyResult<Self> {
        let sampler: Option<ambient_nmp::sampler::Sampler> = sampler
            .map(|text| {
                text.parse()
                    .map_err(|e| value_err(format!("sampler = {text:?}: {e}")))
            })
            .transpose()?;
        let dev = self::device(device)?;
        let scene_obj: PyObject = match scene {
            Some(s) => s.unbind(),
            None => {
                // A folder without a checkpoint gives the maze; checked_meta then names
                // the missing file.
                let module = py.import("ambient._ambient")?;
                match built_in_scene_for(&checkpoint).map_err(ambient_err)? {
                    BuiltInScene::Shelf => {
                        module.getattr("ArmScene")?.call_method0("default_shelf")?
                    }
                    BuiltInScene::Maze => module.getattr("Maze")?.call_method0("default")?,
                }
                .unbind()
            }
        };
        let scene = SceneArg::extract(scene_obj.bind(py))?;
        checked_meta(&checkpoint, scene.env()).map_err(ambient_err)?;
        let mut trainer = py
            .allow_threads(|| Trainer::load_for_sampling(&checkpoint, dev))
            .map_err(ambient_err)?;
        if let Some(s) = sampler {
            trainer.config.sampler = s;
        }
        if let Some(k) = spline_control_points {
            trainer
                .set_spline_projection(k)
                .map_err(|e| value_err(e.to_string()))?;
        }
        Ok(Self {
            trainer: Mutex::new(trainer),
            scene,
            scene_obj,
            path: checkpoint,
        })
    }

    /// Waypoints per plan (what the network samples, or what its spline projection
    /// reads out).
    #[getter]
    fn horizon(&self) -> usize {
        self.lock().plan_horizon()
    }

    /// Coordinates per waypoint (2 for the maze, 7 for the arm).
    #[getter]
    fn dof(&self) -> usize {
        self.lock().dof
    }

    /// The reverse process plans are sampled with, as reports name it (`DDIM-10`,
    /// `DDIM-10 karras`, …).
    #[getter]
    fn sampler(&self) -> String {
        let t = self.lock();
        t.config.sampler.label(t.config.diffusion_steps)
    }

    /// Control points of the cubic B-spline plans are projected onto (0: none).
    #[getter]
    fn spline_control_points(&self) -> usize {
        self.lock()
            .config
            .spline_projection
            .map_or(0, |p| p.control_points)
    }

    /// The training step of the loaded weights.
    #[getter]
    fn step(&self) -> usize {
        self.lock().step
    }

    /// The scene queries are checked in.
    #[getter]
    fn scene(&self, py: Python<'_>) -> PyObject {
        self.scene_obj.clone_ref(py)
    }

    /// Samples `n × best_of` plans for one query (`start`, `goal`: `(dof,)`, m or
    /// rad) with seed `seed` and keeps, of each group of `best_of`, the one with the
    /// fewest colliding checks (then the least penetration, then the smoothest).
    /// Returns `(n, H, dof)` float32; a closed-loop (chunk) policy's rollouts are
    /// padded with their last position to the longest. With `best_of=1` and the same
    /// seed, the plans equal `ambient plan`'s. Only the candidates that can still win
    /// are fully checked (a cheap bound ranks the rest out first: for the arm, 2–3 of
    /// 100 certified, docs/BENCHMARKS.md), and the pick is that of checking all.
    #[pyo3(signature = (start, goal, n=1, best_of=1, seed=0, goal_tolerance=None, penetration=None))]
    #[allow(clippy::too_many_arguments)]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        start: &Bound<'py, PyAny>,
        goal: &Bound<'py, PyAny>,
        n: usize,
        best_of: usize,
        seed: u64,
        goal_tolerance: Option<f64>,
        penetration: Option<f64>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let env = self.scene.env();
        let dof = env.dof();
        let unit = if dof == 2 { "m" } else { "rad" };
        let s = vector(start, "start", dof, unit)?;
        let g = vector(goal, "goal", dof, unit)?;
        for (name, q) in [("start", &s), ("goal", &g)] {
            env.check_query(q, name)
                .map_err(|e| value_err(e.to_string()))?;
        }
        if n == 0 || best_of == 0 {
            return Err(value_err(format!(
                "n = {n}, best_of = {best_of}: both must be at least 1"
            )));
        }
        let crit = criteria(env, penetration, goal_tolerance)?;
        let (sf, gf): (Vec<f32>, Vec<f32>) = (
            s.iter().map(|&v| v as f32).collect(),
            g.iter().map(|&v| v as f32).collect(),
        );
        let query = ambient_eval::environment::EnvQuery {
            start: s.clone(),
            goal: g.clone(),
        };
        let total = n * best_of;
        let guard = self.lock();
        let trainer = Exclusive(&guard);
        let result = py.allow_threads(move || -> Result<(Vec<f32>, usize), String> {
            let trainer = trainer.get();
            let (plans, dt): (Vec<Vec<f32>>, Option<f64>) = match trainer.config.policy {
                Policy::Chunk(spec) => (
                    trainer
                        .rollout(&sf, &gf, total, seed, crit.goal_tolerance)
                        .map_err(|e| e.to_string())?,
                    Some(spec.dt),
                ),
                Policy::FullPlan => {
                    let t = trainer
                        .sample(&sf, &gf, total, seed)
                        .map_err(|e| e.to_string())?
                        .flatten(0, -1);
                    let flat = Vec::<f32>::try_from(t).map_err(|e| e.to_string())?;
                    let h = trainer.plan_horizon() * dof;
                    (flat.chunks_exact(h).map(<[f32]>::to_vec).collect(), None)
                }
            };
            let kept: Vec<Vec<f32>> = if best_of == 1 {
                plans
            } else {
                let smooth = Smoothness::new(trainer.plan_horizon());
                let mut timed = TimedSmoothness::default();
                // Only the picks are returned, so each query's group is checked only as far
                // as it takes to prove its pick (the same pick as checking all).
                plans
                    .chunks(best_of)
                    .map(|group| {
                        let pick = pick_best(
                            group,
                            |p| env.check_bound(p, &query, &crit),
                            |p| env.check_plan(p, &query, &crit),
                            |p| match dt {
                                Some(dt) => timed.of_trajectory(p, dof, dt),
                                None => smooth.of_plan(p, dof),
                            },
                            rayon::current_num_threads(),
                        );
                        group[pick.index].clone()
                    })
                    .collect()
            };
            let (padded, _, longest) = pad_rollouts(&kept, dof);
            Ok((padded, longest))
        });
        drop(guard);
        let (flat, longest) = result.map_err(ambient_err)?;
        array(py, flat, &[n, longest, dof])
    }

    fn __repr__(&self) -> String {
        let t = self.lock();
        format!(
            "DiffusionPlanner({:?}, step={}, horizon={}, dof={})",
            self.path.display().to_string(),
            t.step,
            t.plan_horizon(),
            t.dof
        )
    }
}

/// The locked trainer, carried into `allow_threads`.
struct Exclusive<'a>(&'a Trainer);

// SAFETY: the reference comes from a held `MutexGuard`, so no other thread touches the
// trainer while it lives; `allow_threads` runs the closure on the calling thread, and
// the trainer is not shared with rayon's workers (only the scene's checks are).
unsafe impl Send for Exclusive<'_> {}

impl<'a> Exclusive<'a> {
    // A method, not `.0`: a closure naming the field would capture the bare reference.
    fn get(self) -> &'a Trainer {
        self.0
    }
}

impl DiffusionPlanner {
    fn lock(&self) -> std::sync::MutexGuard<'_, Trainer> {
        // A panic inside libtorch poisons the lock, but the weights are only read.
        self.trainer.lock().unwrap_or_else(|p| p.into_inner())
    }
}
