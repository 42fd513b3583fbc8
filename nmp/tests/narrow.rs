//! Narrowing a U-Net by a channel stride (`ambient_nmp::narrow`) against a network whose
//! answer is known: a wide teacher built as an exact widening of a narrow network (every
//! channel duplicated, input weights halved) computes the narrow network's function, and
//! narrowing it gives back that network's weights. The widening is written here
//! dimension by dimension, so the test fails if any of the U-Net's channel views (the
//! up path's concatenations, FiLM's scale and bias, GroupNorm's groups, the transposed
//! convolutions' weight layout) does not follow one stride.

use std::collections::HashMap;

use ambient_nmp::narrow::narrow_into;
use ambient_nmp::unet::{ConditionalUnet1D, UnetConfig};
use tch::{nn, Device, Kind, Tensor};

const COND: i64 = 6;

fn thin() -> UnetConfig {
    UnetConfig {
        dof: 3,
        down_dims: vec![8, 16, 32],
        step_embed_dim: 8,
        kernel_size: 5,
        n_groups: 4,
        cond_predict_scale: true,
    }
}

fn wide() -> UnetConfig {
    UnetConfig {
        down_dims: vec![16, 32, 64],
        ..thin()
    }
}

/// Input dimension of a weight, as `ambient_nmp::narrow` defines it (the transposed
/// up-sampling convolutions keep their weight as `[in, out, k]`).
fn input_dim(name: &str) -> usize {
    if name.starts_with("up_modules.") && name.contains(".2.conv.") {
        0
    } else {
        1
    }
}

/// The wide network's parameters as an exact widening of the thin one's: every channel
/// of a narrowed dimension repeated twice in place, and weights halved along a narrowed
/// input dimension so each sum keeps its value.
fn widen(thin: &HashMap<String, Tensor>, wide: &HashMap<String, Tensor>) {
    tch::no_grad(|| {
        for (name, target) in wide {
            let mut x = thin[name].shallow_clone();
            for (d, (&w, &t)) in target.size().iter().zip(&x.size()).enumerate() {
                if w == t {
                    continue;
                }
                assert_eq!(w, 2 * t, "{name}: dimension {d}");
                x = x.repeat_interleave_self_int(2, Some(d as i64), None);
                if name.ends_with("weight") && x.dim() >= 2 && d == input_dim(name) {
                    x /= 2.0;
                }
            }
            target.shallow_clone().copy_(&x);
        }
    });
}

fn inputs(seed: i64) -> (Tensor, Tensor, Tensor) {
    tch::manual_seed(seed);
    let opts = (Kind::Float, Device::Cpu);
    let x = Tensor::randn([5, 3, 16], opts);
    let steps = Tensor::from_slice(&[0i64, 3, 17, 60, 99]);
    let cond = Tensor::randn([5, COND], opts);
    (x, steps, cond)
}

#[test]
fn a_widened_network_computes_its_narrow_original_and_narrows_back_to_it() {
    tch::manual_seed(3);
    let (tv, wv) = (
        nn::VarStore::new(Device::Cpu),
        nn::VarStore::new(Device::Cpu),
    );
    let thin_net = ConditionalUnet1D::new(&tv.root(), &thin(), COND);
    let wide_net = ConditionalUnet1D::new(&wv.root(), &wide(), COND);
    // Non-trivial GroupNorm affines, so a misaligned group or channel shows.
    tch::no_grad(|| {
        for (name, t) in tv.variables() {
            if name.contains(".block.1.") {
                t.shallow_clone()
                    .copy_(&(Tensor::randn_like(&t) * 0.5 + 1.0));
            }
        }
    });
    widen(&tv.variables(), &wv.variables());
    let (x, steps, cond) = inputs(4);
    let a = tch::no_grad(|| thin_net.forward(&x, &steps, &cond));
    let b = tch::no_grad(|| wide_net.forward(&x, &steps, &cond));
    let gap = f64::try_from((&a - &b).abs().max()).unwrap();
    let scale = f64::try_from(a.abs().max()).unwrap();
    assert!(
        scale > 0.1,
        "the thin network's output is not trivial: {scale}"
    );
    assert!(
        gap < 1e-4 * scale,
        "the widened network differs from its original by {gap}"
    );
    // Narrowing the widened weights recovers the original's exactly (up to the ×2 / ÷2).
    let back = nn::VarStore::new(Device::Cpu);
    let back_net = ConditionalUnet1D::new(&back.root(), &thin(), COND);
    narrow_into(&wv.variables(), &back.variables(), &wide(), &thin()).unwrap();
    let originals = tv.variables();
    for (name, t) in back.variables() {
        let gap = f64::try_from((&t - &originals[&name]).abs().max()).unwrap();
        assert!(gap < 1e-6, "{name}: off by {gap}");
    }
    let c = tch::no_grad(|| back_net.forward(&x, &steps, &cond));
    assert!(a.allclose(&c, 1e-5, 1e-6, false));
}

#[test]
fn narrowing_refuses_shapes_no_stride_maps() {
    let (wv, sv) = (
        nn::VarStore::new(Device::Cpu),
        nn::VarStore::new(Device::Cpu),
    );
    let _w = ConditionalUnet1D::new(&wv.root(), &wide(), COND);
    let uneven = UnetConfig {
        down_dims: vec![8, 16, 16],
        ..thin()
    };
    let _s = ConditionalUnet1D::new(&sv.root(), &uneven, COND);
    let e = narrow_into(&wv.variables(), &sv.variables(), &wide(), &uneven).unwrap_err();
    assert!(e.contains("model.down_dims[2] = 16"), "{e}");
    let other_groups = UnetConfig {
        n_groups: 2,
        ..thin()
    };
    let e = narrow_into(&wv.variables(), &sv.variables(), &wide(), &other_groups).unwrap_err();
    assert!(e.contains("model.n_groups = 2"), "{e}");
    let two_levels = UnetConfig {
        down_dims: vec![8, 16],
        ..thin()
    };
    let e = narrow_into(&wv.variables(), &sv.variables(), &wide(), &two_levels).unwrap_err();
    assert!(e.contains("3 levels"), "{e}");
}
