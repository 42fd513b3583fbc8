//! The forward process, the network's output split into (x̂₀, ε̂), and sampling with
//! endpoint inpainting. The samplers and their timestep grids live in
//! [`crate::sampler`] (DDIM as diffusers' `DDIMScheduler` with `set_alpha_to_one`, DDPM
//! as `DDPMScheduler` with fixed-small variance).

use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};

pub use crate::sampler::Sampler;
use crate::schedule::NoiseSchedule;

/// What the network predicts (diffusers' `prediction_type` names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Prediction {
    /// The noise ε.
    Epsilon,
    /// The clean sample x₀.
    Sample,
    /// The velocity v = √ᾱ_t ε − σ_t x₀ (Salimans & Ho 2022): like x₀-prediction at
    /// high noise, like ε-prediction at low noise, where an x₀ network must otherwise
    /// reproduce its nearly clean input to within the noise it removes.
    #[serde(rename = "v_prediction")]
    V,
}

/// A denoiser: the network's output (per [`Prediction`]) for `x_t` at steps `t [B]`.
pub trait Denoiser {
    fn predict(&self, x_t: &Tensor, t: &Tensor) -> Tensor;
}

impl<F: Fn(&Tensor, &Tensor) -> Tensor> Denoiser for F {
    fn predict(&self, x_t: &Tensor, t: &Tensor) -> Tensor {
        self(x_t, t)
    }
}

/// Entries of the samples fixed by the conditioning, in normalised units, for
/// [`Diffusion::sample_pinned`]: `head [B, C, P]` fixes the first P positions along the
/// horizon, `tail [B, C, Q]` the last Q. Neither: plain sampling.
///
/// ```
/// use ambient_nmp::diffusion::Known;
/// let free = Known::default();
/// assert!(free.head.is_none() && free.tail.is_none());
/// ```
#[derive(Debug, Clone, Copy, Default)]
pub struct Known<'a> {
    pub head: Option<&'a Tensor>,
    pub tail: Option<&'a Tensor>,
}

/// A VP diffusion process with its prediction type and sample clipping.
#[derive(Debug, Clone)]
pub struct Diffusion {
    pub schedule: NoiseSchedule,
    pub prediction: Prediction,
    /// Clamp predicted x₀ to [−1, 1] while sampling (data are normalised to it).
    pub clip_sample: bool,
}

/// `v[t]` gathered per batch element and shaped to broadcast over `like`.
fn per_sample(values: &[f64], t: &Tensor, like: &Tensor) -> Tensor {
    let table = Tensor::from_slice(values)
        .to_kind(Kind::Float)
        .to_device(like.device());
    let mut shape = vec![-1i64];
    shape.extend(std::iter::repeat_n(1, like.dim() - 1));
    table
        .index_select(0, &t.to_kind(Kind::Int64))
        .reshape(shape)
}

impl Diffusion {
    /// sqrt(ᾱ_t) per step.
    fn sqrt_abar(&self) -> Vec<f64> {
        (0..self.schedule.steps())
            .map(|t| self.schedule.alpha_bar(t).sqrt())
            .collect()
    }

    /// σ_t per step.
    fn sigmas(&self) -> Vec<f64> {
        (0..self.schedule.steps())
            .map(|t| self.schedule.sigma(t))
            .collect()
    }

    /// x_t = sqrt(ᾱ_t) x₀ + σ_t z, per batch element.
    pub fn add_noise(&self, x0: &Tensor, z: &Tensor, t: &Tensor) -> Tensor {
        per_sample(&self.sqrt_abar(), t, x0) * x0 + per_sample(&self.sigmas(), t, x0) * z
    }

    /// What the network should output for clean `x0 [B, …]` noised with `z` at steps
    /// `t [B]`, per [`Prediction`].
    pub fn target(&self, x0: &Tensor, z: &Tensor, t: &Tensor) -> Tensor {
        match self.prediction {
            Prediction::Epsilon => z.shallow_clone(),
            Prediction::Sample => x0.shallow_clone(),
            Prediction::V => {
                per_sample(&self.sqrt_abar(), t, x0) * z - per_sample(&self.sigmas(), t, x0) * x0
            }
        }
    }

    /// (x̂₀, ε̂) from a network output at a single step `t` (x̂₀ clipped when
    /// `clip_sample`); the inverse of [`Diffusion::target`] at `x_t`.
    pub fn split(&self, out: &Tensor, x: &Tensor, t: usize) -> (Tensor, Tensor) {
        let (a, s) = (self.schedule.alpha_bar(t).sqrt(), self.schedule.sigma(t));
        let (x0, eps) = match self.prediction {
            Prediction::Epsilon => ((x - out * s) / a, out.shallow_clone()),
            Prediction::Sample => (out.shallow_clone(), (x - out * a) / s),
            Prediction::V => (x * a - out * s, x * s + out * a),
        };
        let x0 = if self.clip_sample {
            x0.clamp(-1.0, 1.0)
        } else {
            x0
        };
        (x0, eps)
    }

    /// Runs the reverse process from `x_T` (standard normal noise) to samples.
    pub fn sample(&self, denoiser: &dyn Denoiser, x_t: Tensor, sampler: Sampler) -> Tensor {
        self.sample_pinned(denoiser, x_t, sampler, Known::default())
    }

    /// [`Diffusion::sample`] with known entries along the last axis (see [`Known`]):
    /// after every denoiser call the estimate x̂₀ gets them before the next step is
    /// formed from it — Diffuser's conditioning by inpainting. The returned samples
    /// hold them exactly.
    pub fn sample_pinned(
        &self,
        denoiser: &dyn Denoiser,
        x_t: Tensor,
        sampler: Sampler,
        known: Known,
    ) -> Tensor {
        let _guard = tch::no_grad_guard();
        self.sample_pinned_differentiable(denoiser, x_t, sampler, known)
    }

    /// [`Diffusion::sample_pinned`] with autograd left as the caller has it: the
    /// returned samples are differentiable in whatever the denoiser's output depends on
    /// (a distilled student is trained through its few calls this way). A stochastic
    /// sampler's fresh noise is a constant to autograd.
    pub fn sample_pinned_differentiable(
        &self,
        denoiser: &dyn Denoiser,
        x_t: Tensor,
        sampler: Sampler,
        known: Known,
    ) -> Tensor {
        let pin = |x0: Tensor| -> Tensor {
            if known.head.is_none() && known.tail.is_none() {
                return x0;
            }
            let h = x0.size()[2];
            let x0 = x0.copy();
            if let Some(head) = known.head {
                x0.narrow(2, 0, head.size()[2]).copy_(head);
            }
            if let Some(tail) = known.tail {
                let q = tail.size()[2];
                x0.narrow(2, h - q, q).copy_(tail);
            }
            x0
        };
        let b = x_t.size()[0];
        let dev = x_t.device();
        let steps_tensor = |t: usize| Tensor::full([b], t as i64, (Kind::Int64, dev));
        let estimate = |x: &Tensor, t: usize| {
            let out = denoiser.predict(x, &steps_tensor(t));
            let (x0, eps) = self.split(&out, x, t);
            (pin(x0), eps)
        };
        crate::sampler::run(sampler, &self.schedule, &estimate, x_t)
    }
}
