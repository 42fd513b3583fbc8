//! Training targets: the plain denoising loss and the paper's VP Ambient loss.
//!
//! For a D_q sample used above its t_min, the Ambient loss noises x₀ to x_tmin, then
//! x_tmin to x_t, and regresses onto x_tmin through the double-Tweedie identity
//! (Appendix "VP Ambient Loss Derivation"):
//!
//! - ε-prediction: ε_θ(x_t) ≈ σ_t(1−σ_m²)/(σ_t²−σ_m²) x_t − σ_t √((1−σ_t²)(1−σ_m²))/(σ_t²−σ_m²) x_tmin
//! - x₀-prediction: h_θ(x_t) ≈ −σ_m² √(1−σ_t²)/(σ_t²−σ_m²) x_t + σ_t² √(1−σ_m²)/(σ_t²−σ_m²) x_tmin
//! - v-prediction: v = (√(1−σ_t²) x_t − x₀)/σ_t is affine in x₀ at fixed x_t, so its
//!   target is that map applied to the x₀ target
//!
//! with σ_m = σ_tmin. Each is minimised by the same network as the denoising loss.
//!
//! Either loss may add an acceleration term ([`residual_loss`]): a positive-definite
//! quadratic form of the prediction's error, so its minimiser is unchanged too.

use serde::{Deserialize, Serialize};
use tch::Tensor;

use crate::diffusion::Prediction;
use crate::schedule::NoiseSchedule;

/// Which loss D_q samples above t_min train with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LossKind {
    /// The standard DDPM loss for every element.
    Denoising,
    /// The VP Ambient loss above t_min, with buffer `buffer`: a D_q sample is used only
    /// where the loss's rescaling factor 1/α_t² (1/α̃_t² for x₀) is below it.
    Ambient { buffer: f64 },
}

/// Coefficients (c_t, c_m) of the Ambient target c_t x_t + c_m x_tmin.
pub fn ambient_target_coefficients(
    prediction: Prediction,
    sigma_t: f64,
    sigma_m: f64,
) -> (f64, f64) {
    let (st2, sm2) = (sigma_t * sigma_t, sigma_m * sigma_m);
    let d = st2 - sm2;
    match prediction {
        Prediction::Epsilon => (
            sigma_t * (1.0 - sm2) / d,
            -sigma_t * ((1.0 - st2) * (1.0 - sm2)).sqrt() / d,
        ),
        Prediction::Sample => (-sm2 * (1.0 - st2).sqrt() / d, st2 * (1.0 - sm2).sqrt() / d),
        Prediction::V => {
            let (ct, cm) = ambient_target_coefficients(Prediction::Sample, sigma_t, sigma_m);
            (((1.0 - st2).sqrt() - ct) / sigma_t, -cm / sigma_t)
        }
    }
}

/// The rescaling factor 1/α_t² (ε) or 1/α̃_t² (x₀; also v, whose target and plain
/// loss are the x₀ ones divided by σ_t) of the Ambient loss; it diverges as
/// σ_t → σ_tmin.
pub fn ambient_rescaling(prediction: Prediction, sigma_t: f64, sigma_m: f64) -> f64 {
    let (st2, sm2) = (sigma_t * sigma_t, sigma_m * sigma_m);
    let d = st2 - sm2;
    match prediction {
        Prediction::Epsilon => st2 * (1.0 - st2) * (1.0 - sm2) / (d * d),
        Prediction::Sample | Prediction::V => st2 * st2 * (1.0 - sm2) / (d * d),
    }
}

/// The largest step t_min' ≥ t_min such that every t > t_min' has rescaling below
/// `buffer`: using D_q only above t_min' applies the buffer. The factor decreases in t,
/// so this is one threshold per t_min.
pub fn buffered_t_min(
    schedule: &NoiseSchedule,
    prediction: Prediction,
    t_min: usize,
    buffer: f64,
) -> usize {
    let sm = schedule.sigma(t_min);
    (t_min + 1..schedule.steps())
        .find(|&t| ambient_rescaling(prediction, schedule.sigma(t), sm) < buffer)
        .map_or(schedule.steps() - 1, |t| t - 1)
}

/// `x[.., k + 2] − 2 x[.., k + 1] + x[.., k]` along the last axis (the horizon) of
/// `x [.., C, H]`, `[.., C, H − 2]`: a plan's acceleration times its step² (H ≥ 3).
///
/// ```
/// let x = tch::Tensor::from_slice(&[0.0f32, 1.0, 4.0, 9.0]).view([1, 1, 4]);
/// let d2 = ambient_nmp::loss::second_difference(&x);
/// assert_eq!(Vec::<f32>::try_from(d2.flatten(0, -1)).unwrap(), vec![2.0, 2.0]);
/// ```
pub fn second_difference(x: &Tensor) -> Tensor {
    let axis = x.dim() as i64 - 1;
    let h = x.size()[axis as usize];
    x.narrow(axis, 2, h - 2) - x.narrow(axis, 1, h - 2) * 2.0 + x.narrow(axis, 0, h - 2)
}

/// The mean over channels and horizon (the last two axes) of the squared error
/// `e [.., C, H]`, one value per leading index.
pub fn squared_error(error: &Tensor) -> Tensor {
    let d = error.dim() as i64;
    error
        .square()
        .mean_dim([d - 2, d - 1].as_slice(), false, error.kind())
}

/// The mean over channels and horizon of the squared [`second_difference`] of the
/// error `e [.., C, H]`, one value per leading index: the acceleration term of
/// [`residual_loss`] before its weight.
pub fn acceleration_error(error: &Tensor) -> Tensor {
    squared_error(&second_difference(error))
}

/// The acceleration term of the training loss: λ mean((Δ²e)²) added to an element's
/// squared error at steps below `below` ([`residual_loss`]).
///
/// Restricted to low noise because that is where x̂₀'s jitter is made (the sampler's
/// last calls and passes at t = 0) and where the target's own second differences are
/// predictable: at high noise the jitter of a D_q target cannot be told from its x_t,
/// so there the term mostly adds gradient variance (docs/notebook/low-noise-end.md, "Training: an
/// acceleration term at low noise": on every step, λ = 1 cost the open-loop maze
/// planners more than half their success). Its cost is elementwise passes over the
/// batch's errors, small beside the network's. Off by default: on the maze it trades
/// success for smoothness rather than gaining both.
///
/// ```
/// let term: ambient_nmp::loss::AccelerationTerm =
///     serde_json::from_str(r#"{"weight": 10.0, "below": 10}"#).unwrap();
/// assert_eq!((term.weight, term.below), (10.0, Some(10)));
/// assert!(term.check().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccelerationTerm {
    /// λ (dimensionless, ≥ 0): white error of σ per waypoint costs (1 + 6λ) σ².
    pub weight: f64,
    /// The term applies at steps t < `below`; `None`: at every step.
    #[serde(default)]
    pub below: Option<usize>,
}

impl AccelerationTerm {
    /// Why the term cannot train, if it cannot.
    pub fn check(&self) -> Result<(), String> {
        if !(self.weight.is_finite() && self.weight >= 0.0) {
            return Err(format!(
                "acceleration.weight = {}: must be finite and >= 0",
                self.weight
            ));
        }
        if self.below == Some(0) {
            return Err("acceleration.below = 0: no step is below it (use at least 1)".into());
        }
        Ok(())
    }
}

/// Each batch element's loss from the error `e = prediction − target [.., C, H]`:
/// mean(e²) + λ mean((Δ²e)²) over channels and horizon, Δ² the [`second_difference`].
///
/// The term is a positive-definite quadratic form of `e` (I + λ Δ²ᵀΔ², applied per
/// element), so the loss is still minimised by the conditional mean of the target, for
/// every prediction type (each one's error is the x₀ error times a per-element scalar).
/// What changes is which errors a finite network and budget reduce first: white error
/// of σ per waypoint costs (1 + 6λ) σ², an error smooth along the plan about σ², so
/// with λ > 0 training spends itself on the waypoint-to-waypoint jitter the smoothness
/// metric measures.
///
/// `weights` holds λ per element (shaped as `e`'s leading axes); `None` is the plain
/// squared error exactly.
///
/// ```
/// use tch::Tensor;
/// let e = Tensor::from_slice(&[1.0f32, -1.0, 1.0, -1.0]).view([1, 1, 4]);
/// let plain = ambient_nmp::loss::residual_loss(&e, None).double_value(&[0]);
/// let lambda = Tensor::from_slice(&[1.0f32]);
/// let weighted = ambient_nmp::loss::residual_loss(&e, Some(&lambda)).double_value(&[0]);
/// assert_eq!((plain, weighted), (1.0, 17.0)); // Δ²e = ±4
/// ```
pub fn residual_loss(error: &Tensor, weights: Option<&Tensor>) -> Tensor {
    let plain = squared_error(error);
    match weights {
        None => plain,
        Some(lambda) => plain + acceleration_error(error) * lambda,
    }
}
