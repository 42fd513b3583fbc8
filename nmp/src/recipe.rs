//! Training recipes: for each batch element, which sample to train on and at which
//! diffusion step.
//!
//! - [`Recipe::Filter`]: D_p only.
//! - [`Recipe::Cotrain`]: an element comes from D_p with probability α, else from D_q;
//!   several datasets of a kind share their kind's probability by their weights.
//! - [`Recipe::Ambient`]: draw the step t ~ U{0..T−1} first, then a sample among those
//!   *admissible at t* — every D_p sample, and a D_q sample iff t < t_max or t > t_min.
//!   By default uniformly over all admissible samples of D_p ∪ D_q; with
//!   [`Weighting::Datasets`], dataset i with probability w_i / Σ_{j ∈ S_t} w_j over the
//!   datasets S_t with an admissible sample at t, then uniformly within it (the paper's
//!   re-weighting).
//! - [`Recipe::AblationAboveTmin`]: D_q only where t > t_min, D_p only where t ≤ t_min.
//!
//! Admissible sets are precomputed per (dataset, step), so a draw costs O(datasets),
//! never O(samples), even with per-sample annotations.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::schedule::NoiseSchedule;
use crate::timesteps::TimestepDensity;

/// Which kind of data a dataset holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quality {
    /// High-quality data (D_p), usable at every step.
    P,
    /// Suboptimal data (D_q), usable only where annotated.
    Q,
}

/// Where a D_q dataset's samples may be used, in steps: admissible at t iff
/// t < t_max or t > t_min.
#[derive(Debug, Clone, PartialEq)]
pub enum StepAnnotation {
    /// One (t_min, t_max) for the whole dataset.
    Dataset { t_min: usize, t_max: usize },
    /// One (t_min, t_max) per sample.
    PerSample {
        t_min: Vec<usize>,
        t_max: Vec<usize>,
    },
}

impl StepAnnotation {
    /// Converts σ thresholds (the paper's σ_tmin, σ_tmax ∈ [0, 1]) to steps with
    /// [`NoiseSchedule::step_at_sigma`]. σ_tmax = 0 means "never at low noise".
    pub fn from_sigmas(
        schedule: &NoiseSchedule,
        sigma_tmin: f64,
        sigma_tmax: f64,
    ) -> Result<Self, RecipeError> {
        check_sigma("sigma_tmin", sigma_tmin)?;
        check_sigma("sigma_tmax", sigma_tmax)?;
        Ok(Self::Dataset {
            t_min: schedule.step_at_sigma(sigma_tmin),
            t_max: t_max_step(schedule, sigma_tmax),
        })
    }

    /// Per-sample σ thresholds converted to steps.
    pub fn from_sample_sigmas(
        schedule: &NoiseSchedule,
        sigma_tmin: &[f64],
        sigma_tmax: &[f64],
    ) -> Result<Self, RecipeError> {
        for (&a, &b) in sigma_tmin.iter().zip(sigma_tmax) {
            check_sigma("sigma_tmin", a)?;
            check_sigma("sigma_tmax", b)?;
        }
        Ok(Self::PerSample {
            t_min: sigma_tmin
                .iter()
                .map(|&s| schedule.step_at_sigma(s))
                .collect(),
            t_max: sigma_tmax
                .iter()
                .map(|&s| t_max_step(schedule, s))
                .collect(),
        })
    }

    fn bounds(&self, i: usize) -> (usize, usize) {
        match self {
            Self::Dataset { t_min, t_max } => (*t_min, *t_max),
            Self::PerSample { t_min, t_max } => (t_min[i], t_max[i]),
        }
    }
}

fn check_sigma(field: &'static str, value: f64) -> Result<(), RecipeError> {
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(RecipeError::Sigma { field, value })
    }
}

/// σ_tmax = 0 disables low-noise use (no step satisfies t < 0).
fn t_max_step(schedule: &NoiseSchedule, sigma_tmax: f64) -> usize {
    if sigma_tmax <= 0.0 {
        0
    } else {
        schedule.step_at_sigma(sigma_tmax)
    }
}

/// One dataset as the sampler sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Source {
    pub name: String,
    pub len: usize,
    pub quality: Quality,
    /// Relative weight among datasets of the same role (co-training, weighted Ambient).
    pub weight: f64,
    /// Required for D_q under Ambient and the ablation; ignored otherwise.
    pub annotation: Option<StepAnnotation>,
}

/// How Ambient picks among admissible samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Weighting {
    /// Uniform over all admissible samples of D_p ∪ D_q (the paper's controlled runs).
    Uniform,
    /// Dataset by weight among those with an admissible sample, then uniform within.
    Datasets,
}

/// The data recipe.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Recipe {
    Filter,
    Cotrain { alpha: f64 },
    Ambient { weighting: Weighting },
    AblationAboveTmin,
}

/// One batch element: sample `index` of dataset `dataset`, noised to step `t`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Draw {
    pub dataset: usize,
    pub index: usize,
    pub t: usize,
    /// For a D_q sample used above its t_min (where the Ambient loss applies): its t_min.
    pub t_min: Option<usize>,
}

/// Invalid recipe set-ups, naming the offending value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecipeError {
    #[error("co-training alpha = {0}: must lie in [0, 1]")]
    Alpha(f64),
    #[error("{field} = {value}: must lie in [0, 1]")]
    Sigma { field: &'static str, value: f64 },
    #[error("dataset `{name}`: weight = {weight}: must be finite and >= 0")]
    Weight { name: String, weight: f64 },
    #[error("dataset `{name}`: a D_q dataset needs sigma_tmin/sigma_tmax for this recipe")]
    MissingAnnotation { name: String },
    #[error("dataset `{name}`: {len} per-sample annotations for {expected} samples")]
    AnnotationLength {
        name: String,
        len: usize,
        expected: usize,
    },
    #[error("{0}")]
    Timesteps(String),
    #[error("the recipe needs at least one {0:?} dataset with samples")]
    NoData(Quality),
}

/// Draws batch elements for a recipe.
///
/// ```
/// use ambient_nmp::recipe::*;
/// use ambient_nmp::schedule::NoiseSchedule;
/// use rand::SeedableRng;
/// let schedule = NoiseSchedule::squaredcos_cap_v2(100);
/// let sources = vec![
///     Source { name: "dp".into(), len: 50, quality: Quality::P, weight: 1.0, annotation: None },
///     Source { name: "dq".into(), len: 5000, quality: Quality::Q, weight: 1.0,
///              annotation: Some(StepAnnotation::from_sigmas(&schedule, 0.074, 0.0)?) },
/// ];
/// let sampler = BatchSampler::new(Recipe::Ambient { weighting: Weighting::Uniform }, sources, 100)?;
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
/// let d = sampler.draw(&mut rng);
/// assert!(d.dataset == 0 || d.t > 7);
/// # Ok::<(), RecipeError>(())
/// ```
#[derive(Debug, Clone)]
pub struct BatchSampler {
    recipe: Recipe,
    sources: Vec<Source>,
    steps: usize,
    /// `admissible[d][t]`: indices of dataset `d` usable at step `t` (Ambient, ablation).
    admissible: Vec<Vec<Vec<u32>>>,
    /// The density of the step drawn first; which data may be used at that step does
    /// not depend on it.
    timesteps: TimestepDensity,
}

impl BatchSampler {
    pub fn new(recipe: Recipe, sources: Vec<Source>, steps: usize) -> Result<Self, RecipeError> {
        if let Recipe::Cotrain { alpha } = recipe {
            if !(0.0..=1.0).contains(&alpha) {
                return Err(RecipeError::Alpha(alpha));
            }
        }
        for s in &sources {
            if !(s.weight.is_finite() && s.weight >= 0.0) {
                return Err(RecipeError::Weight {
                    name: s.name.clone(),
                    weight: s.weight,
                });
            }
            if let Some(StepAnnotation::PerSample { t_min, t_max }) = &s.annotation {
                for len in [t_min.len(), t_max.len()] {
                    if len != s.len {
                        return Err(RecipeError::AnnotationLength {
                            name: s.name.clone(),
                            len,
                            expected: s.len,
                        });
                    }
                }
            }
        }
        let has = |q: Quality| {
            sources
                .iter()
                .any(|s| s.quality == q && s.len > 0 && s.weight > 0.0)
        };
        let needs_annotation = matches!(recipe, Recipe::Ambient { .. } | Recipe::AblationAboveTmin);
        if needs_annotation {
            if let Some(s) = sources
                .iter()
                .find(|s| s.quality == Quality::Q && s.annotation.is_none())
            {
                return Err(RecipeError::MissingAnnotation {
                    name: s.name.clone(),
                });
            }
        }
        match recipe {
            Recipe::Filter if !has(Quality::P) => return Err(RecipeError::NoData(Quality::P)),
            Recipe::Cotrain { alpha } if alpha > 0.0 && !has(Quality::P) => {
                return Err(RecipeError::NoData(Quality::P))
            }
            Recipe::Cotrain { alpha } if alpha < 1.0 && !has(Quality::Q) => {
                return Err(RecipeError::NoData(Quality::Q))
            }
            Recipe::AblationAboveTmin if !has(Quality::P) || !has(Quality::Q) => {
                return Err(RecipeError::NoData(if has(Quality::P) {
                    Quality::Q
                } else {
                    Quality::P
                }))
            }
            Recipe::Ambient { .. } if !has(Quality::P) && !has(Quality::Q) => {
                return Err(RecipeError::NoData(Quality::P))
            }
            _ => {}
        }
        let admissible = if needs_annotation {
            sources
                .iter()
                .map(|s| {
                    (0..steps)
                        .map(|t| {
                            (0..s.len as u32)
                                .filter(|&i| admissible_at(s, i as usize, t, recipe))
                                .collect()
                        })
                        .collect()
                })
                .collect()
        } else {
            Vec::new()
        };
        Ok(Self {
            recipe,
            sources,
            steps,
            admissible,
            timesteps: TimestepDensity::Uniform,
        })
    }

    /// The sampler drawing its steps from `timesteps` instead of uniformly (the rules
    /// of which data may be used at a step are unchanged).
    pub fn with_timesteps(mut self, timesteps: TimestepDensity) -> Result<Self, RecipeError> {
        timesteps
            .check(self.steps)
            .map_err(RecipeError::Timesteps)?;
        self.timesteps = timesteps;
        Ok(self)
    }

    pub fn recipe(&self) -> Recipe {
        self.recipe
    }

    pub fn sources(&self) -> &[Source] {
        &self.sources
    }

    /// Number of samples of dataset `d` admissible at step `t` (Ambient and ablation).
    pub fn admissible_count(&self, d: usize, t: usize) -> usize {
        self.admissible
            .get(d)
            .map_or(self.sources[d].len, |a| a[t].len())
    }

    /// Draws one batch element.
    pub fn draw(&self, rng: &mut impl Rng) -> Draw {
        let t = self.timesteps.draw(rng, self.steps);
        match self.recipe {
            Recipe::Filter => {
                self.uniform_in(self.pick_weighted(rng, |s| s.quality == Quality::P), t, rng)
            }
            Recipe::Cotrain { alpha } => {
                let quality = if rng.gen::<f64>() < alpha {
                    Quality::P
                } else {
                    Quality::Q
                };
                self.uniform_in(self.pick_weighted(rng, |s| s.quality == quality), t, rng)
            }
            Recipe::Ambient { weighting } => {
                let d = self.pick_admissible(t, weighting, |_| true, rng);
                self.admissible_in(d, t, rng)
            }
            Recipe::AblationAboveTmin => {
                let any_q = self.sources.iter().enumerate().any(|(d, s)| {
                    s.quality == Quality::Q && s.weight > 0.0 && !self.admissible[d][t].is_empty()
                });
                let quality = if any_q { Quality::Q } else { Quality::P };
                let d = self.pick_admissible(t, Weighting::Uniform, |s| s.quality == quality, rng);
                self.admissible_in(d, t, rng)
            }
        }
    }

    /// A dataset among those matching `keep`, by weight.
    fn pick_weighted(&self, rng: &mut impl Rng, keep: impl Fn(&Source) -> bool) -> usize {
        let w = |s: &Source| if keep(s) && s.len > 0 { s.weight } else { 0.0 };
        pick(rng, self.sources.iter().map(w))
    }

    /// A dataset with an admissible sample at `t`, by admissible count or by weight.
    fn pick_admissible(
        &self,
        t: usize,
        weighting: Weighting,
        keep: impl Fn(&Source) -> bool,
        rng: &mut impl Rng,
    ) -> usize {
        let w = |(d, s): (usize, &Source)| {
            let n = self.admissible[d][t].len();
            if !keep(s) || n == 0 || s.weight == 0.0 {
                0.0
            } else {
                match weighting {
                    Weighting::Uniform => n as f64,
                    Weighting::Datasets => s.weight,
                }
            }
        };
        pick(rng, self.sources.iter().enumerate().map(w))
    }

    fn uniform_in(&self, d: usize, t: usize, rng: &mut impl Rng) -> Draw {
        Draw {
            dataset: d,
            index: rng.gen_range(0..self.sources[d].len),
            t,
            t_min: None,
        }
    }

    fn admissible_in(&self, d: usize, t: usize, rng: &mut impl Rng) -> Draw {
        let list = &self.admissible[d][t];
        let index = list[rng.gen_range(0..list.len())] as usize;
        let s = &self.sources[d];
        let t_min = match (&s.quality, &s.annotation) {
            (Quality::Q, Some(a)) => {
                let (t_min, t_max) = a.bounds(index);
                (t > t_min && t >= t_max).then_some(t_min)
            }
            _ => None,
        };
        Draw {
            dataset: d,
            index,
            t,
            t_min,
        }
    }
}

fn admissible_at(s: &Source, i: usize, t: usize, recipe: Recipe) -> bool {
    match (s.quality, &s.annotation) {
        (Quality::P, _) => true,
        (Quality::Q, Some(a)) => {
            let (t_min, t_max) = a.bounds(i);
            match recipe {
                Recipe::AblationAboveTmin => t > t_min,
                _ => t < t_max || t > t_min,
            }
        }
        (Quality::Q, None) => false,
    }
}

/// An index drawn with probability proportional to `weights`.
fn pick(rng: &mut impl Rng, weights: impl Iterator<Item = f64> + Clone) -> usize {
    let total: f64 = weights.clone().sum();
    assert!(total > 0.0, "no dataset can supply this draw");
    let mut u = rng.gen::<f64>() * total;
    let mut last = 0;
    for (i, w) in weights.enumerate() {
        if w > 0.0 {
            last = i;
            if u < w {
                return i;
            }
            u -= w;
        }
    }
    last
}
