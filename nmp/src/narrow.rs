//! A narrower U-Net started from a wider one's weights: every `r`-th channel of every
//! level (channel pruning by a fixed stride), so a distilled student a fraction of its
//! teacher's width starts from the teacher's features instead of from noise.
//!
//! Why a stride works on this network: every activation of a level lives in that
//! level's channel space (the residual additions tie them together), the up path
//! concatenates two tensors of the same width, FiLM's output stacks a scale and a bias of
//! the block's width, and GroupNorm groups are contiguous. Keeping channels `0, r, 2r, …`
//! of each space keeps the same channels in every one of those views: the first half of
//! a concatenation and its second half, the scale and the bias, and `1/r` of every
//! group. Dimensions of equal size (coordinates, kernel taps, the step embedding and the
//! condition) are kept whole.
//!
//! A kept input channel stands for the `r` it replaces, so weights are multiplied by `r`
//! along every input dimension that was narrowed: a sum over the kept inputs then has the
//! full sum's scale where channels are alike, which matters on the paths no GroupNorm
//! rescales (residual projections, the resampling convolutions, the output layer). The
//! student's function still differs from the teacher's; distillation closes the gap.

use std::collections::HashMap;
use tch::{Device, Kind, Tensor};

use crate::unet::UnetConfig;

/// The channel stride r taking `teacher`'s widths to `student`'s, or why none does.
fn stride(teacher: &UnetConfig, student: &UnetConfig) -> Result<i64, String> {
    let same = |what: &str, a: i64, b: i64| {
        if a == b {
            Ok(())
        } else {
            Err(format!(
                "model.{what} = {b}: must be the teacher's ({a}) to start from its channels"
            ))
        }
    };
    same("dof", teacher.dof, student.dof)?;
    same(
        "step_embed_dim",
        teacher.step_embed_dim,
        student.step_embed_dim,
    )?;
    same("kernel_size", teacher.kernel_size, student.kernel_size)?;
    same("n_groups", teacher.n_groups, student.n_groups)?;
    if teacher.cond_predict_scale != student.cond_predict_scale {
        return Err("model.cond_predict_scale: must be the teacher's".into());
    }
    if teacher.down_dims.len() != student.down_dims.len() {
        return Err(format!(
            "model.down_dims = {:?}: needs the teacher's {} levels ({:?})",
            student.down_dims,
            teacher.down_dims.len(),
            teacher.down_dims
        ));
    }
    let r = teacher.down_dims[0] / student.down_dims[0].max(1);
    for (i, (&t, &s)) in teacher.down_dims.iter().zip(&student.down_dims).enumerate() {
        if r < 1 || s * r != t {
            return Err(format!(
                "model.down_dims[{i}] = {s}: every level must be the teacher's ({:?}) divided \
                 by one whole factor",
                teacher.down_dims
            ));
        }
    }
    Ok(r)
}

/// Whether dimension `d` of the parameter `name` (of shape `shape`) is an input
/// dimension: a linear or convolution weight's second, a transposed convolution's first
/// (tch keeps its weight as `[in, out, k]`; the up levels' resampling, `up_modules.L.2`).
fn is_input_dim(name: &str, shape: &[i64], d: usize) -> bool {
    if !name.ends_with("weight") || shape.len() < 2 {
        return false;
    }
    let transposed = name.starts_with("up_modules.") && name.contains(".2.conv.");
    d == if transposed { 0 } else { 1 }
}

/// The student's parameters from the teacher's: every `r`-th entry along each narrowed
/// dimension, input dimensions scaled by `r`. `teacher` and `student` map the networks'
/// parameter names (as [`crate::unet::ConditionalUnet1D`] names them) to tensors; the
/// student's are overwritten in place.
///
/// ```
/// use ambient_nmp::narrow::narrow_into;
/// use ambient_nmp::unet::{ConditionalUnet1D, UnetConfig};
/// use tch::{nn, Device, Kind, Tensor};
/// let wide = UnetConfig { dof: 2, down_dims: vec![16, 32], step_embed_dim: 8, n_groups: 4, ..UnetConfig::default() };
/// let thin = UnetConfig { down_dims: vec![8, 16], ..wide.clone() };
/// let (tv, sv) = (nn::VarStore::new(Device::Cpu), nn::VarStore::new(Device::Cpu));
/// let _t = ConditionalUnet1D::new(&tv.root(), &wide, 4);
/// let _s = ConditionalUnet1D::new(&sv.root(), &thin, 4);
/// narrow_into(&tv.variables(), &sv.variables(), &wide, &thin).unwrap();
/// let (t, s) = (tv.variables(), sv.variables());
/// // The first down block's convolution: output channels 0, 2, 4, … of the teacher's.
/// let name = "down_modules.0.0.blocks.0.block.0.weight";
/// let expect = t[name].index_select(0, &Tensor::arange_start_step(0, 16, 2, (Kind::Int64, Device::Cpu)));
/// assert!(s[name].allclose(&expect, 0.0, 0.0, false));
/// ```
pub fn narrow_into(
    teacher: &HashMap<String, Tensor>,
    student: &HashMap<String, Tensor>,
    teacher_config: &UnetConfig,
    student_config: &UnetConfig,
) -> Result<(), String> {
    let r = stride(teacher_config, student_config)?;
    tch::no_grad(|| {
        for (name, target) in student {
            let source = teacher
                .get(name)
                .ok_or_else(|| format!("the teacher has no parameter {name}"))?;
            let (t_shape, s_shape) = (source.size(), target.size());
            if t_shape.len() != s_shape.len() {
                return Err(format!(
                    "{name}: the teacher's shape {t_shape:?} against the student's {s_shape:?}"
                ));
            }
            let mut x = source.to_device(Device::Cpu).to_kind(Kind::Float);
            for (d, (&t, &s)) in t_shape.iter().zip(&s_shape).enumerate() {
                if t == s {
                    continue;
                }
                if t != r * s {
                    return Err(format!(
                        "{name}: dimension {d} is {t} in the teacher and {s} in the student, \
                         not a factor of {r}"
                    ));
                }
                let keep = Tensor::arange_start_step(0, t, r, (Kind::Int64, Device::Cpu));
                x = x.index_select(d as i64, &keep);
                if is_input_dim(name, &t_shape, d) {
                    x *= r as f64;
                }
            }
            let mut target = target.shallow_clone();
            target.copy_(&x.to_device(target.device()).to_kind(target.kind()));
        }
        Ok(())
    })
}
