//! Gaussian noise that is the same on every device.
//!
//! libtorch keeps one random generator per device, so `Tensor::randn(…, Cuda)` and the
//! same call on the CPU give different numbers from the same seed: a run trained on a
//! GPU would start from other weights and see other noise than the same run on the CPU,
//! and nothing could compare the two. Every random draw of the diffusion planner
//! (initial weights, training noise, sampling noise) therefore comes from libtorch's CPU
//! generator and is moved to the device afterwards. On the CPU this is exactly the draw
//! it replaces (`x.randn_like()` and `Tensor::randn(shape, Cpu)` read the same
//! generator the same way), so CPU results are unchanged bit for bit. The cost is one
//! host-to-device copy of the noise per call, small beside a U-Net pass.
//!
//! ```
//! use tch::{Device, Kind, Tensor};
//! tch::manual_seed(7);
//! let a = ambient_nmp::noise::randn(&[2, 3], Kind::Float, Device::Cpu);
//! tch::manual_seed(7);
//! let b = Tensor::randn([2, 3], (Kind::Float, Device::Cpu));
//! assert_eq!(a, b);
//! ```

use tch::{nn, Device, Kind, TchError, Tensor};

/// Standard normal noise of `shape`, drawn from libtorch's CPU generator, on `device`
/// (`to_device` returns the tensor itself on the CPU).
pub fn randn(shape: &[i64], kind: Kind, device: Device) -> Tensor {
    Tensor::randn(shape, (kind, Device::Cpu)).to_device(device)
}

/// Integers uniform in `[0, high)` of `shape` (Int64), drawn from libtorch's CPU
/// generator, on `device`.
pub fn randint(high: i64, shape: &[i64], device: Device) -> Tensor {
    Tensor::randint(high, shape, (Kind::Int64, Device::Cpu)).to_device(device)
}

/// A network `build` makes in a fresh store on `device`, its initial weights drawn from
/// libtorch's CPU generator whatever the device: built on the CPU (the same draws as a
/// CPU run), then, for another device, built there and overwritten with them.
pub fn initialised_on<T>(
    device: Device,
    build: impl Fn(&nn::VarStore) -> T,
) -> Result<(nn::VarStore, T), TchError> {
    let cpu = nn::VarStore::new(Device::Cpu);
    let net = build(&cpu);
    if device == Device::Cpu {
        return Ok((cpu, net));
    }
    let mut vs = nn::VarStore::new(device);
    let net = build(&vs);
    vs.copy(&cpu)?;
    Ok((vs, net))
}

/// [`randn`] of `like`'s shape, kind and device (the device-independent `randn_like`).
pub fn randn_like(like: &Tensor) -> Tensor {
    randn(&like.size(), like.kind(), like.device())
}
