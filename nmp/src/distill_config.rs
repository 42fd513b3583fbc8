//! A distillation's settings and what a student's checkpoint records about how it was
//! made, apart from the distillation trainer ([`crate::distill`]) so the checkpoint
//! format does not depend on the trainer that writes students.

use serde::{Deserialize, Serialize};

use crate::diffusion::Sampler;
use crate::sampler::Grid;
use crate::train::OptimConfig;
use crate::unet::UnetConfig;

/// A distillation's settings; defaults measured on the shipped planners
/// (docs/RESULTS.md, "Distilled planners").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DistillConfig {
    /// The student's network calls per plan: 1 or 2. Planning time is about
    /// proportional to it; the teacher's default makes 10. Two: on the arm one call
    /// left plans 8–19× rougher than the teacher's, two kept its figures.
    pub calls: usize,
    /// Optimiser steps. Each costs `calls` forward and backward passes at
    /// `batch_size`.
    pub steps: usize,
    pub batch_size: usize,
    /// Teacher plans drawn before training, one per condition (each costs the
    /// teacher's calls once; more pairs, less over-fitting to them).
    pub pairs: usize,
    /// Peak learning rate (linear warm-up, then half-cosine to 0 over `steps`); the
    /// other optimiser settings are the teacher's.
    pub lr: f64,
    pub warmup_steps: usize,
    /// Weight λ of the second-difference term of the loss: the loss is the mean
    /// squared error between student and teacher plans plus λ times that between their
    /// second differences along the horizon (the discrete acceleration the smoothness
    /// metric integrates). Plain MSE leaves an error that is white along the plan, which
    /// the squared-acceleration metric weighs by frequency⁴: with λ = 0 one-call arm
    /// students were 19× rougher than their teacher at 24 % against its 29 % success
    /// (docs/RESULTS.md, "Distilled planners"). 100 kept the arm teachers' figures with
    /// two calls; on the maze's chunk policies 10 lost fewer points.
    #[serde(default)]
    pub acceleration_weight: f64,
    /// Seeds the teacher's starting noise and the batches (and a fresh student
    /// network's weights).
    pub seed: u64,
    /// The student's network: absent, the teacher's, starting from its EMA weights;
    /// given (say a narrower U-Net, for speed), a fresh network of that shape. Its
    /// `dof` must be the teacher's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<UnetConfig>,
    /// How a student with its own `model` starts. Absent in older records: fresh.
    #[serde(default)]
    pub student_init: StudentInit,
    /// Waypoints the student samples, when fewer than its teacher's: the network's cost
    /// is about proportional to them. Needs a teacher with a spline projection (its
    /// plans are then a cubic B-spline of K control points, which K ≤ this many
    /// waypoints hold exactly): the student learns the teacher's projected plans read
    /// out at this many times, from the part of the teacher's starting noise at its own
    /// time resolution ([`crate::distill::noise_restriction`]), and returns plans of the
    /// teacher's length through the same projection. Must suit the student's network
    /// (divisible by 2^(levels − 1)). Absent (the default, and older records): the
    /// teacher's horizon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub student_horizon: Option<usize>,
}

/// How a student narrower than its teacher ([`DistillConfig::model`]) starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StudentInit {
    /// Random weights from the distillation's seed.
    #[default]
    Fresh,
    /// Every r-th channel of the teacher's EMA weights (r: the teacher's width over the
    /// student's, the same at every level; [`crate::narrow`]). On the arm's quarter-width
    /// 2-call students it kept 4.9 points more success than a fresh start, with plans
    /// 3.6× rougher (docs/notebook/distillation.md, "A student a quarter of the teacher's width").
    TeacherChannels,
}

impl StudentInit {
    /// Every start by its command-line name, the default first.
    pub const NAMES: [&'static str; 2] = ["fresh", "teacher-channels"];
}

/// Parses a command-line name (`teacher-channels`) or the record's snake_case one.
///
/// ```
/// use ambient_nmp::distill::StudentInit;
/// assert_eq!("teacher-channels".parse(), Ok(StudentInit::TeacherChannels));
/// assert_eq!("teacher_channels".parse(), Ok(StudentInit::TeacherChannels));
/// assert!("pruned".parse::<StudentInit>().unwrap_err().contains("pruned"));
/// ```
impl std::str::FromStr for StudentInit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.replace('_', "-").as_str() {
            "fresh" => Ok(Self::Fresh),
            "teacher-channels" => Ok(Self::TeacherChannels),
            _ => Err(format!(
                "student init {s:?}: expected fresh or teacher-channels"
            )),
        }
    }
}

impl Default for DistillConfig {
    fn default() -> Self {
        Self {
            calls: 2,
            steps: 3000,
            batch_size: 64,
            pairs: 16_384,
            lr: 3e-4,
            warmup_steps: 100,
            acceleration_weight: 100.0,
            seed: 0,
            model: None,
            student_init: StudentInit::Fresh,
            student_horizon: None,
        }
    }
}

impl DistillConfig {
    /// Why these settings cannot distil, naming the field.
    pub fn check(&self) -> Result<(), String> {
        if !(1..=2).contains(&self.calls) {
            return Err(format!("calls = {}: must be 1 or 2", self.calls));
        }
        for (name, v) in [
            ("steps", self.steps),
            ("batch_size", self.batch_size),
            ("pairs", self.pairs),
        ] {
            if v == 0 {
                return Err(format!("{name} = 0: must be at least 1"));
            }
        }
        if self.student_init == StudentInit::TeacherChannels && self.model.is_none() {
            return Err(
                "student_init = teacher_channels: needs a narrower model (without one the \
                 student is the teacher's network and starts from all its weights)"
                    .into(),
            );
        }
        if let Some(h) = self.student_horizon.filter(|&h| h < 4) {
            return Err(format!(
                "student_horizon = {h}: must be at least 4 (a cubic B-spline's control points)"
            ));
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(format!("lr = {}: must be > 0", self.lr));
        }
        if !(self.acceleration_weight.is_finite() && self.acceleration_weight >= 0.0) {
            return Err(format!(
                "acceleration_weight = {}: must be finite and >= 0",
                self.acceleration_weight
            ));
        }
        Ok(())
    }

    /// The student's sampler: one DDIM call at t = T − 1 (the trailing grid's first
    /// point, where the starting noise is all the input holds), and for two calls one
    /// pass at t = 0 after it — the teacher's own way of removing what a call leaves
    /// behind (its passes at t = 0), here trained jointly with the first call.
    ///
    /// ```
    /// use ambient_nmp::distill::DistillConfig;
    /// let one = DistillConfig { calls: 1, ..DistillConfig::default() }.student_sampler();
    /// assert_eq!((one.calls(100), one.label(100).as_str()), (1, "DDIM-1 trailing"));
    /// let two = DistillConfig { calls: 2, ..DistillConfig::default() }.student_sampler();
    /// assert_eq!((two.calls(100), two.label(100).as_str()), (2, "DDIM-1 trailing +1 at t=0"));
    /// ```
    pub fn student_sampler(&self) -> Sampler {
        Sampler::Ddim {
            steps: 1,
            grid: Grid::Trailing,
            eta: 0.0,
            eta_tail: None,
            final_passes: self.calls - 1,
        }
    }

    /// The optimiser settings: the teacher's, with this distillation's rate and
    /// warm-up.
    pub(crate) fn optim(&self, teacher: &OptimConfig) -> OptimConfig {
        OptimConfig {
            lr: self.lr,
            warmup_steps: self.warmup_steps,
            ..teacher.clone()
        }
    }
}

/// What a student's checkpoint records about how it was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Distillation {
    /// The teacher's checkpoint folder, as given.
    pub teacher: String,
    /// The teacher's optimiser steps.
    pub teacher_step: usize,
    /// The sampler whose plans the student learnt.
    pub teacher_sampler: Sampler,
    pub config: DistillConfig,
    /// Where the conditions came from (the caller's description: held-out query
    /// stream and seed, or teacher rollouts).
    pub conditions: serde_json::Value,
}
