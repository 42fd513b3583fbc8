//! Distillation: a student planner that samples in one or two network calls, trained to
//! reproduce its teacher's plans.
//!
//! The teacher's default sampler is deterministic (DDIM, η = 0, then passes at t = 0),
//! so it is a fixed map from starting noise and condition to a plan. The student is the
//! teacher's network, initialised from the teacher's EMA weights, with a sampler of
//! `calls` network calls (1: at t = T − 1; 2: then one pass at t = 0), trained so that
//! its sampler maps the same noise under the same condition
//! to the teacher's plan: knowledge distillation of a deterministic sampler (Luhman &
//! Luhman 2021), with the loss taken through the student's unrolled calls so a two-call
//! student learns what its second call must fix. The teacher's (noise, condition, plan)
//! triples are drawn once, before training ([`TeacherPairs`]), so every step is only the
//! student's `calls` forward and backward passes.
//!
//! The student keeps the teacher's conditioning, endpoint or observation inpainting,
//! normaliser and (unless told otherwise) network shape: its checkpoint is an ordinary one (every entry point
//! plans with it), whose `distillation` field names the teacher and these settings.
//!
//! A student may also sample fewer waypoints than its teacher
//! ([`DistillConfig::student_horizon`]): the teacher's plans, projected onto its cubic
//! B-spline, are read out at the student's waypoints, the teacher's noise is restricted
//! to the student's time resolution ([`noise_restriction`]), and the student's own
//! spline projection reads its plans out at the teacher's length again.

use rand::Rng;
use std::path::Path;
use tch::{Device, Kind, Tensor};

use nalgebra::DMatrix;

use crate::diffusion::Sampler;
pub use crate::distill_config::{DistillConfig, Distillation, StudentInit};
use crate::loss::second_difference;
use crate::narrow::narrow_into;
use crate::policy::Policy;
use crate::spline_projection::SplineProjection;
use crate::train::{ema_update, AdamW, OptimConfig};
use crate::trainer::{TrainError, Trainer, Weights};

/// The teacher's plans the student learns: for each condition, the starting noise and
/// the teacher's plan from it, all normalised.
pub struct TeacherPairs {
    /// `[N, C]`: the policy's condition.
    pub cond: Tensor,
    /// `[N, dof, H]`: the starting noise.
    pub noise: Tensor,
    /// `[N, dof, H]`: the teacher's plan from that noise.
    pub plans: Tensor,
}

impl TeacherPairs {
    /// Samples the teacher (its EMA weights, `sampler`) once per condition of `cond
    /// [N, C]` from noise seeded by `seed`, `chunk` conditions per batch; `progress` is
    /// told how many are done after each batch.
    pub fn generate(
        teacher: &Trainer,
        cond: &Tensor,
        sampler: Sampler,
        seed: u64,
        chunk: usize,
        progress: &mut dyn FnMut(usize),
    ) -> Result<Self, TrainError> {
        if sampler.is_stochastic() {
            return Err(TrainError::Data(format!(
                "the teacher's sampler {} draws noise after the start, so it is no fixed map \
                 from noise to plan: distil a deterministic one (eta = 0 or no stochastic tail)",
                sampler.label(teacher.config.diffusion_steps)
            )));
        }
        let n = cond.size()[0];
        let device = teacher.device();
        tch::manual_seed(seed as i64);
        let noise = crate::noise::randn(
            &[n, teacher.dof as i64, teacher.horizon as i64],
            Kind::Float,
            device,
        );
        let cond = cond.to_device(device);
        let mut parts = Vec::new();
        let step = chunk.max(1) as i64;
        let mut done = 0;
        while done < n {
            let b = step.min(n - done);
            parts.push(teacher.sample_conditioned(
                &cond.narrow(0, done, b),
                noise.narrow(0, done, b),
                sampler,
                Weights::Ema,
            ));
            done += b;
            progress(done as usize);
        }
        Ok(Self {
            cond,
            noise,
            plans: Tensor::cat(&parts, 0),
        })
    }

    /// The pairs a student of `horizon` waypoints learns from: each plan projected by
    /// `projection` (the teacher's, its control points) and read out at `horizon`
    /// times, each noise restricted to them by [`noise_restriction`]. Errors when the
    /// projection cannot be built for these lengths.
    pub fn resampled(&self, horizon: usize, projection: SplineProjection) -> Result<Self, String> {
        let h = self.noise.size()[2] as usize;
        let to_student = SplineProjection {
            waypoints: Some(horizon),
            ..projection
        };
        let matrix = |m: Vec<f64>| {
            Tensor::from_slice(&m)
                .reshape([horizon as i64, h as i64])
                .to_kind(self.plans.kind())
                .to_device(self.plans.device())
                .transpose(0, 1)
        };
        let plans = matrix(to_student.matrix(h)?);
        let noise = matrix(noise_restriction(horizon, h)?);
        Ok(Self {
            cond: self.cond.shallow_clone(),
            noise: self.noise.matmul(&noise),
            plans: self.plans.matmul(&plans),
        })
    }

    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.cond.size()[0] as usize
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Writes the pairs as one safetensors file (to `path.tmp`, then renamed).
    pub fn save(&self, path: &Path) -> Result<(), TrainError> {
        let tmp = path.with_extension("tmp");
        Tensor::write_safetensors(
            &[
                ("cond", self.cond.to_device(Device::Cpu)),
                ("noise", self.noise.to_device(Device::Cpu)),
                ("plans", self.plans.to_device(Device::Cpu)),
            ],
            &tmp,
        )?;
        std::fs::rename(&tmp, path).map_err(|e| TrainError::Checkpoint {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    /// Reads pairs written by [`TeacherPairs::save`] onto `device`.
    pub fn load(path: &Path, device: Device) -> Result<Self, TrainError> {
        let named = Tensor::read_safetensors(path)?;
        let get = |k: &str| {
            named
                .iter()
                .find(|(n, _)| n == k)
                .map(|(_, t)| t.to_device(device))
                .ok_or_else(|| TrainError::Checkpoint {
                    path: path.to_path_buf(),
                    message: format!("no tensor `{k}` (not a teacher-pairs file)"),
                })
        };
        let pairs = Self {
            cond: get("cond")?,
            noise: get("noise")?,
            plans: get("plans")?,
        };
        let n = pairs.cond.size()[0];
        if pairs.noise.size()[0] != n || pairs.plans.size() != pairs.noise.size() {
            return Err(TrainError::Checkpoint {
                path: path.to_path_buf(),
                message: format!(
                    "cond {:?}, noise {:?} and plans {:?} do not match",
                    pairs.cond.size(),
                    pairs.noise.size(),
                    pairs.plans.size()
                ),
            });
        }
        Ok(pairs)
    }
}

/// The map `A` (row-major `[h, H]`) from a teacher's starting noise over `H` waypoints
/// to a student's over `h`: the teacher's noise averaged around each student waypoint's
/// time (hat functions on the student's equally spaced times, read at the teacher's),
/// whitened so the rows are orthonormal (`A Aᵀ = I`): white noise of unit variance maps
/// to white noise of unit variance, the student's prior. What the teacher's plan owes to
/// noise finer than the student's spacing the student cannot see; it learns the
/// teacher's average over it. For `h = H`, the identity.
///
/// ```
/// use ambient_nmp::distill::noise_restriction;
/// let a = noise_restriction(4, 10).unwrap();
/// for (i, j) in [(0, 0), (1, 1), (0, 1), (2, 3)] {
///     let dot: f64 = (0..10).map(|c| a[i * 10 + c] * a[j * 10 + c]).sum();
///     assert!((dot - if i == j { 1.0 } else { 0.0 }).abs() < 1e-9);
/// }
/// ```
pub fn noise_restriction(h: usize, big_h: usize) -> Result<Vec<f64>, String> {
    if h < 2 || h > big_h {
        return Err(format!(
            "student horizon {h}: must be 2 to the teacher's {big_h} waypoints"
        ));
    }
    // L[i, j]: the hat function of student waypoint j at teacher waypoint i's time.
    let mut l = DMatrix::<f64>::zeros(big_h, h);
    for i in 0..big_h {
        let u = i as f64 / (big_h - 1) as f64 * (h - 1) as f64;
        let j = (u.floor() as usize).min(h - 2);
        let f = u - j as f64;
        l[(i, j)] = 1.0 - f;
        l[(i, j + 1)] = f;
    }
    // A = (LᵀL)^(−1/2) Lᵀ: rows spanning the hats, orthonormal.
    let eig = (l.transpose() * &l).symmetric_eigen();
    if eig.eigenvalues.iter().any(|&v| v <= 1e-12) {
        return Err(format!(
            "student horizon {h}: its waypoints do not all fall between the teacher's {big_h}"
        ));
    }
    let inv_sqrt = DMatrix::from_diagonal(&eig.eigenvalues.map(|v| v.powf(-0.5)));
    let a = &eig.eigenvectors * inv_sqrt * eig.eigenvectors.transpose() * l.transpose();
    Ok((0..h)
        .flat_map(|r| (0..big_h).map(move |c| (r, c)))
        .map(|(r, c)| a[(r, c)])
        .collect())
}

/// A distillation run: the student, its settings and the teacher's pairs.
///
/// ```
/// use ambient_nmp::distill::{DistillConfig, Distiller, TeacherPairs};
/// use ambient_nmp::recipe::{Quality, Source};
/// use ambient_nmp::trainer::{TrainConfig, TrainSource, Trainer};
/// use ambient_nmp::unet::UnetConfig;
/// use tch::{Device, Kind, Tensor};
/// let source = TrainSource {
///     source: Source { name: "lines".into(), len: 4, quality: Quality::P, weight: 1.0, annotation: None },
///     plans: (0..4 * 8 * 2).map(|i| (i % 16) as f32 / 16.0).collect(),
///     durations: vec![1.0; 4],
///     horizon: 8,
///     dof: 2,
/// };
/// let config = TrainConfig {
///     model: UnetConfig { down_dims: vec![8, 16], step_embed_dim: 8, n_groups: 4, ..UnetConfig::default() },
///     ..TrainConfig::default()
/// };
/// let teacher = Trainer::new(config, vec![source], Device::Cpu).unwrap();
/// let cond = Tensor::zeros([16, 4], (Kind::Float, Device::Cpu));
/// let pairs = TeacherPairs::generate(&teacher, &cond, teacher.config.sampler, 0, 8, &mut |_| {}).unwrap();
/// let settings = DistillConfig { steps: 2, batch_size: 4, pairs: 16, ..DistillConfig::default() };
/// let mut d = Distiller::new(teacher, settings, pairs, None).unwrap();
/// let loss = d.step();
/// assert!(loss.is_finite() && d.student().step == 1);
/// assert_eq!(d.student().config.sampler.calls(100), 2);
/// ```
pub struct Distiller {
    student: Trainer,
    config: DistillConfig,
    optim: OptimConfig,
    pairs: TeacherPairs,
}

impl Distiller {
    /// A fresh distillation of `teacher` (its EMA weights become the student's starting
    /// weights, its sampler the student's `calls`-call one) on `pairs`; `record` goes
    /// into the student's checkpoint.
    pub fn new(
        mut teacher: Trainer,
        config: DistillConfig,
        pairs: TeacherPairs,
        record: Option<Distillation>,
    ) -> Result<Self, TrainError> {
        config.check().map_err(TrainError::Data)?;
        check_pairs(&teacher, &pairs)?;
        if config.acceleration_weight > 0.0 && teacher.horizon < 3 {
            return Err(TrainError::Data(format!(
                "acceleration_weight = {}: a horizon of {} has no second differences",
                config.acceleration_weight, teacher.horizon
            )));
        }
        teacher = match &config.model {
            None => {
                teacher.vs.copy(&teacher.ema_vs)?;
                teacher
            }
            Some(model) => {
                if model.dof != teacher.dof as i64 {
                    return Err(TrainError::Data(format!(
                        "model.dof = {}: the teacher plans for dof {}",
                        model.dof, teacher.dof
                    )));
                }
                let (weights, shape) = (teacher.ema_vs.variables(), teacher.config.model.clone());
                let mut student = teacher.with_fresh_network(model.clone(), config.seed)?;
                if config.student_init == StudentInit::TeacherChannels {
                    narrow_into(&weights, &student.vs.variables(), &shape, model)
                        .map_err(TrainError::Data)?;
                    student.ema_vs.copy(&student.vs)?;
                }
                student
            }
        };
        let pairs = match config.student_horizon {
            None => pairs,
            Some(h) => shorten(&mut teacher, h, &pairs)?,
        };
        teacher.opt = AdamW::new(&teacher.params);
        teacher.step = 0;
        teacher.train_time_s = Some(0.0);
        teacher.config.sampler = config.student_sampler();
        teacher.distillation = record;
        let optim = config.optim(&teacher.config.optim);
        Ok(Self {
            student: teacher,
            config,
            optim,
            pairs,
        })
    }

    /// Continues the distillation checkpointed in `dir` on the same `pairs`.
    pub fn resume(dir: &Path, pairs: TeacherPairs, device: Device) -> Result<Self, TrainError> {
        let dir = &Trainer::locate(dir);
        let meta = Trainer::read_meta(dir)?;
        let Some(record) = meta.distillation.clone() else {
            return Err(TrainError::Checkpoint {
                path: dir.join("checkpoint.json"),
                message: "not a distillation checkpoint (no `distillation` field)".into(),
            });
        };
        let mut student = Trainer::load_for_sampling(dir, device)?;
        student.load_training_state(dir, &meta)?;
        let pairs = match (
            record.config.student_horizon,
            student.config.spline_projection,
        ) {
            (Some(h), Some(projection)) => pairs
                .resampled(h, projection)
                .map_err(|e| TrainError::Data(format!("student_horizon = {h}: {e}")))?,
            (Some(h), None) => {
                return Err(TrainError::Checkpoint {
                    path: dir.join("checkpoint.json"),
                    message: format!(
                        "distilled at student_horizon = {h} but records no spline_projection \
                         to read its plans out at the teacher's length"
                    ),
                })
            }
            (None, _) => pairs,
        };
        check_pairs(&student, &pairs)?;
        let optim = record.config.optim(&student.config.optim);
        Ok(Self {
            student,
            config: record.config,
            optim,
            pairs,
        })
    }

    /// The student as it stands.
    pub fn student(&self) -> &Trainer {
        &self.student
    }

    /// The settings.
    pub fn config(&self) -> &DistillConfig {
        &self.config
    }

    /// Whether every step has been taken.
    pub fn finished(&self) -> bool {
        self.student.step >= self.config.steps
    }

    /// The learning rate of the next step.
    pub fn lr(&self) -> f64 {
        self.optim.lr_at(self.student.step, self.config.steps)
    }

    /// One optimiser step on a batch of pairs drawn by (seed, step); returns the batch's
    /// loss (the mean squared error between the student's and the teacher's normalised
    /// plans, plus the acceleration term).
    pub fn step(&mut self) -> f64 {
        use rand::SeedableRng;
        let started = std::time::Instant::now();
        let step = self.student.step;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
            self.config.seed ^ 0x4449_5354 ^ (step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        let n = self.pairs.len();
        let rows: Vec<i64> = (0..self.config.batch_size)
            .map(|_| rng.gen_range(0..n) as i64)
            .collect();
        let rows = Tensor::from_slice(&rows).to_device(self.pairs.cond.device());
        let cond = self.pairs.cond.index_select(0, &rows);
        let noise = self.pairs.noise.index_select(0, &rows);
        let target = self.pairs.plans.index_select(0, &rows);
        for p in &self.student.params {
            let mut g = p.grad();
            if g.defined() {
                let _ = g.zero_();
            }
        }
        let sampler = self.student.config.sampler;
        let out = self
            .student
            .sample_conditioned(&cond, noise, sampler, Weights::Training);
        let mut loss = out.mse_loss(&target, tch::Reduction::Mean);
        if self.config.acceleration_weight > 0.0 {
            loss += second_difference(&out)
                .mse_loss(&second_difference(&target), tch::Reduction::Mean)
                * self.config.acceleration_weight;
        }
        loss.backward();
        let lr = self.lr();
        self.student.opt.step(&self.student.params, lr, &self.optim);
        self.student.step += 1;
        ema_update(
            &self.student.ema_vs,
            &self.student.vs,
            self.optim.ema_decay(self.student.step),
        );
        let loss = loss.double_value(&[]);
        self.student.add_train_time(started.elapsed().as_secs_f64());
        loss
    }

    /// Writes the student's checkpoint (atomically, as [`Trainer::save`]).
    pub fn save(&self, dir: &Path, provenance: serde_json::Value) -> Result<(), TrainError> {
        self.student.save(dir, provenance)
    }

    /// The student, for planning.
    pub fn into_student(self) -> Trainer {
        self.student
    }
}

/// Makes `student` (the teacher's network or a fresh one, still at the teacher's
/// horizon and projection) sample `h` waypoints and read its plans out at the teacher's
/// length, and returns the teacher's `pairs` as such a student learns them
/// ([`TeacherPairs::resampled`]).
fn shorten(
    student: &mut Trainer,
    h: usize,
    pairs: &TeacherPairs,
) -> Result<TeacherPairs, TrainError> {
    let bad = |m: String| TrainError::Data(format!("student_horizon = {h}: {m}"));
    if matches!(student.config.policy, Policy::Chunk(_)) {
        return Err(bad(
            "a chunk policy's chunks are executed as sampled; only full-plan students \
             sample fewer waypoints"
                .into(),
        ));
    }
    let Some(projection) = student.config.spline_projection else {
        return Err(bad(
            "the teacher has no spline_projection: a student of fewer waypoints learns \
             the teacher's projected plans and reads its own out through the same \
             projection (ship the teacher with --spline-control-points K first)"
                .into(),
        ));
    };
    student.config.model.check_horizon(h).map_err(bad)?;
    projection.check(h).map_err(bad)?;
    let resampled = pairs.resampled(h, projection).map_err(bad)?;
    student.config.spline_projection = Some(SplineProjection {
        waypoints: Some(student.plan_horizon()),
        ..projection
    });
    student.horizon = h;
    Ok(resampled)
}

/// Whether `pairs` fit `planner`'s condition and sample shapes.
fn check_pairs(planner: &Trainer, pairs: &TeacherPairs) -> Result<(), TrainError> {
    let cond_dim = planner.config.policy.cond_dim(planner.dof) as i64;
    let shape = [
        pairs.len() as i64,
        planner.dof as i64,
        planner.horizon as i64,
    ];
    if pairs.is_empty() || pairs.cond.size() != [shape[0], cond_dim] || pairs.noise.size() != shape
    {
        return Err(TrainError::Data(format!(
            "teacher pairs: cond {:?} and plans {:?}, but the planner takes conditions of {cond_dim} \
             and plans of [dof {}, H {}]",
            pairs.cond.size(),
            pairs.noise.size(),
            planner.dof,
            planner.horizon
        )));
    }
    Ok(())
}
