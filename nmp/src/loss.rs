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

use serde::{Deserialize, Serialize};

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
