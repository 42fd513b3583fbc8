//! Helpers shared by the sampler tests: Gaussian data, whose exact denoiser is known.
#![allow(dead_code)]

use tch::{Device, Kind, Tensor};

/// X0 ~ N(m, S) in 3 dimensions (S full, not diagonal).
pub struct Gaussian {
    pub m: Tensor,
    pub s: Tensor,
}

impl Gaussian {
    pub fn new() -> Self {
        let m = Tensor::from_slice(&[0.3f64, -0.2, 0.1]);
        let l =
            Tensor::from_slice(&[0.5f64, 0.0, 0.0, 0.2, 0.3, 0.0, -0.1, 0.1, 0.2]).reshape([3, 3]);
        let s = l.matmul(&l.tr());
        Self { m, s }
    }

    /// E[X0 | X_t = x] = m + a S (a² S + σ² I)⁻¹ (x − a m), a = sqrt(ᾱ_t).
    pub fn posterior_mean(&self, x: &Tensor, abar: f64) -> Tensor {
        let a = abar.sqrt();
        let k = &self.s * (a * a) + Tensor::eye(3, (Kind::Double, Device::Cpu)) * (1.0 - abar);
        let gain = (&self.s * a).matmul(&k.inverse());
        &self.m + (x - &self.m * a).matmul(&gain.tr())
    }

    /// The sample covariance of the rows of `x`.
    pub fn covariance(x: &Tensor) -> Tensor {
        let c = x - x.mean_dim(0, true, Kind::Double);
        c.tr().matmul(&c) / (x.size()[0] - 1) as f64
    }
}
