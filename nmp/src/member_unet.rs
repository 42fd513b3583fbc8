//! K U-Nets of one shape as one network with a leading member dimension, so that the
//! planners of a sweep train and sample together in one process.
//!
//! The maze U-Net is small enough that libtorch's per-operation dispatch, not
//! arithmetic, bounds a step on CPU (docs/BENCHMARKS.md): one call that does K members'
//! work costs far less than K calls. Each layer of [`ConditionalUnet1D`](crate::unet::ConditionalUnet1D) becomes its
//! member-batched form:
//!
//! - a convolution becomes a grouped convolution, one group per member, over channels
//!   laid out member-major (`[B, K·C, H]`);
//! - GroupNorm gets K × `n_groups` groups, so no group spans two members;
//! - a Linear becomes a batched matrix product over `[K, B, in]`;
//! - the skip concatenation and the FiLM split act within each member's channels.
//!
//! Parameters have [`ConditionalUnet1D`](crate::unet::ConditionalUnet1D)'s names, and member k's parameters are the
//! k-th block of each tensor along its first dimension (the K solo tensors
//! concatenated), so [`MemberUnet::load_member`] and [`MemberUnet::store_member`] move
//! one member's weights to and from a solo network's store.

use tch::nn;
use tch::Tensor;

use crate::unet::{sinusoidal_embedding, UnetConfig};

/// GroupNorm's ε, as `tch::nn::GroupNormConfig`'s default (and PyTorch's).
const GROUP_NORM_EPS: f64 = 1e-5;

/// A convolution per member, as one grouped convolution.
struct Conv {
    weight: Tensor,
    bias: Tensor,
    stride: i64,
    padding: i64,
    members: i64,
}

impl Conv {
    /// `weight [K·out, in, k]`, `bias [K·out]` under `p`.
    fn new(p: nn::Path, k_members: i64, c_in: i64, c_out: i64, k: i64, stride: i64) -> Self {
        Self {
            weight: p.zeros("weight", &[k_members * c_out, c_in, k]),
            bias: p.zeros("bias", &[k_members * c_out]),
            stride,
            padding: if stride == 1 { k / 2 } else { 1 },
            members: k_members,
        }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        x.conv1d(
            &self.weight,
            Some(&self.bias),
            [self.stride],
            [self.padding],
            [1],
            self.members,
        )
    }
}

/// The up-sampling transposed convolution per member (kernel 4, stride 2, padding 1).
struct ConvTranspose {
    weight: Tensor,
    bias: Tensor,
    members: i64,
}

impl ConvTranspose {
    fn new(p: nn::Path, k_members: i64, c: i64) -> Self {
        Self {
            weight: p.zeros("weight", &[k_members * c, c, 4]),
            bias: p.zeros("bias", &[k_members * c]),
            members: k_members,
        }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        x.conv_transpose1d(
            &self.weight,
            Some(&self.bias),
            [2],
            [1],
            [0],
            self.members,
            [1],
        )
    }
}

/// A Linear per member: `[K, B, in] → [K, B, out]`.
struct Linear {
    weight: Tensor,
    bias: Tensor,
    members: i64,
}

impl Linear {
    fn new(p: nn::Path, k_members: i64, c_in: i64, c_out: i64) -> Self {
        Self {
            weight: p.zeros("weight", &[k_members * c_out, c_in]),
            bias: p.zeros("bias", &[k_members * c_out]),
            members: k_members,
        }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        let k = self.members;
        let out = self.bias.size()[0] / k;
        let w = self.weight.view([k, out, -1]).transpose(1, 2);
        x.matmul(&w) + self.bias.view([k, 1, out])
    }
}

/// Conv1d → GroupNorm → Mish per member.
struct ConvBlock {
    conv: Conv,
    norm_weight: Tensor,
    norm_bias: Tensor,
    groups: i64,
}

impl ConvBlock {
    fn new(p: nn::Path, k_members: i64, c_in: i64, c_out: i64, cfg: &UnetConfig) -> Self {
        let norm = &p / "block" / 1;
        Self {
            conv: Conv::new(&p / "block" / 0, k_members, c_in, c_out, cfg.kernel_size, 1),
            norm_weight: norm.ones("weight", &[k_members * c_out]),
            norm_bias: norm.zeros("bias", &[k_members * c_out]),
            groups: k_members * cfg.n_groups,
        }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        self.conv
            .forward(x)
            .group_norm(
                self.groups,
                Some(&self.norm_weight),
                Some(&self.norm_bias),
                GROUP_NORM_EPS,
                true,
            )
            .mish()
    }
}

/// The conditional residual block per member (FiLM after the first convolution).
struct ResBlock {
    blocks: [ConvBlock; 2],
    cond: Linear,
    residual: Option<Conv>,
    out_channels: i64,
    predict_scale: bool,
    members: i64,
}

impl ResBlock {
    fn new(p: nn::Path, k: i64, c_in: i64, c_out: i64, cond_dim: i64, cfg: &UnetConfig) -> Self {
        let film = if cfg.cond_predict_scale {
            2 * c_out
        } else {
            c_out
        };
        Self {
            blocks: [
                ConvBlock::new(&p / "blocks" / 0, k, c_in, c_out, cfg),
                ConvBlock::new(&p / "blocks" / 1, k, c_out, c_out, cfg),
            ],
            cond: Linear::new(&p / "cond_encoder" / 1, k, cond_dim, film),
            residual: (c_in != c_out)
                .then(|| Conv::new(&p / "residual_conv", k, c_in, c_out, 1, 1)),
            out_channels: c_out,
            predict_scale: cfg.cond_predict_scale,
            members: k,
        }
    }

    /// `x [B, K·c_in, H]`, `cond [K, B, cond_dim]` → `[B, K·c_out, H]`.
    fn forward(&self, x: &Tensor, cond: &Tensor) -> Tensor {
        let (k, c) = (self.members, self.out_channels);
        let out = self.blocks[0].forward(x);
        let b = out.size()[0];
        // [K, B, film] → [B, K, film]: each member's FiLM features beside its channels.
        let embed = self.cond.forward(&cond.mish()).transpose(0, 1);
        let out = if self.predict_scale {
            let parts = embed.reshape([b, k, 2, c]);
            let scale = parts.select(2, 0).reshape([b, k * c, 1]);
            let bias = parts.select(2, 1).reshape([b, k * c, 1]);
            out * scale + bias
        } else {
            out + embed.reshape([b, k * c, 1])
        };
        let out = self.blocks[1].forward(&out);
        match &self.residual {
            Some(r) => out + r.forward(x),
            None => out + x,
        }
    }
}

struct Level {
    res: [ResBlock; 2],
    down: Option<Conv>,
    up: Option<ConvTranspose>,
}

/// K conditional temporal U-Nets of one [`UnetConfig`], evaluated as one network.
///
/// ```
/// use ambient_nmp::member_unet::MemberUnet;
/// use ambient_nmp::unet::{ConditionalUnet1D, UnetConfig};
/// use tch::{nn, Device, Kind, Tensor};
/// let cfg = UnetConfig { down_dims: vec![16, 32], step_embed_dim: 16, ..UnetConfig::default() };
/// // Two solo networks with different weights, and the two-member network holding both.
/// let solo: Vec<(nn::VarStore, ConditionalUnet1D)> = (0..2)
///     .map(|seed| {
///         tch::manual_seed(seed);
///         let vs = nn::VarStore::new(Device::Cpu);
///         let net = ConditionalUnet1D::new(&vs.root(), &cfg, 4);
///         (vs, net)
///     })
///     .collect();
/// let vs = nn::VarStore::new(Device::Cpu);
/// let members = MemberUnet::new(&vs.root(), &cfg, 4, 2);
/// for (k, (solo_vs, _)) in solo.iter().enumerate() {
///     members.load_member(&vs, k, solo_vs).unwrap();
/// }
/// let x = Tensor::randn([2, 3, 2, 8], (Kind::Float, Device::Cpu));
/// let t = Tensor::from_slice(&[1i64, 5, 9, 2, 7, 0]).view([2, 3]);
/// let cond = Tensor::randn([2, 3, 4], (Kind::Float, Device::Cpu));
/// let together = members.forward(&x, &t, &cond);
/// for (k, (_, net)) in solo.iter().enumerate() {
///     let k = k as i64;
///     let alone = net.forward(&x.get(k), &t.get(k), &cond.get(k));
///     let diff = (together.get(k) - alone).abs().max().double_value(&[]);
///     assert!(diff < 1e-4, "member {k}: {diff}");
/// }
/// ```
pub struct MemberUnet {
    members: i64,
    step_embed_dim: i64,
    step_mlp: [Linear; 2],
    down: Vec<Level>,
    mid: [ResBlock; 2],
    up: Vec<Level>,
    final_block: ConvBlock,
    final_conv: Conv,
    dof: i64,
}

/// Why a member's weights cannot move between a solo network's store and the members'.
#[derive(Debug, thiserror::Error)]
pub enum MemberError {
    #[error("member {member}: there are {members} members")]
    NoSuchMember { member: usize, members: i64 },
    #[error("parameter `{name}`: {why}")]
    Parameter { name: String, why: String },
}

impl MemberUnet {
    /// Builds `members` networks of `cfg` conditioned on `cond_dim` features under `p`,
    /// with zero weights (load them with [`MemberUnet::load_member`]).
    pub fn new(p: &nn::Path, cfg: &UnetConfig, cond_dim: i64, members: i64) -> Self {
        let k = members;
        let d = cfg.step_embed_dim;
        let step_mlp = [
            Linear::new(p / "diffusion_step_encoder" / 1, k, d, 4 * d),
            Linear::new(p / "diffusion_step_encoder" / 3, k, 4 * d, d),
        ];
        let cond = d + cond_dim;
        let pairs = cfg.level_channels();
        let n = pairs.len();
        let down = pairs
            .iter()
            .enumerate()
            .map(|(i, &(a, b))| {
                let q = p / "down_modules" / i as i64;
                Level {
                    res: [
                        ResBlock::new(&q / 0, k, a, b, cond, cfg),
                        ResBlock::new(&q / 1, k, b, b, cond, cfg),
                    ],
                    down: (i + 1 < n).then(|| Conv::new(&q / 2 / "conv", k, b, b, 3, 2)),
                    up: None,
                }
            })
            .collect();
        let mid_dim = pairs.last().expect("at least one level").1;
        let mid = [
            ResBlock::new(p / "mid_modules" / 0, k, mid_dim, mid_dim, cond, cfg),
            ResBlock::new(p / "mid_modules" / 1, k, mid_dim, mid_dim, cond, cfg),
        ];
        let up = pairs[1..]
            .iter()
            .rev()
            .enumerate()
            .map(|(i, &(a, b))| {
                let q = p / "up_modules" / i as i64;
                Level {
                    res: [
                        ResBlock::new(&q / 0, k, 2 * b, a, cond, cfg),
                        ResBlock::new(&q / 1, k, a, a, cond, cfg),
                    ],
                    down: None,
                    // As ConditionalUnet1D (and Diffusion Policy): every up level upsamples.
                    up: (i + 1 < n).then(|| ConvTranspose::new(&q / 2 / "conv", k, a)),
                }
            })
            .collect();
        let start = cfg.down_dims[0];
        Self {
            members: k,
            step_embed_dim: d,
            step_mlp,
            down,
            mid,
            up,
            final_block: ConvBlock::new(p / "final_conv" / 0, k, start, start, cfg),
            final_conv: Conv::new(p / "final_conv" / 1, k, start, cfg.dof, 1, 1),
            dof: cfg.dof,
        }
    }

    /// The number of members K.
    pub fn members(&self) -> i64 {
        self.members
    }

    /// Each member's prediction for its own batch: `x [K, B, dof, H]` at `steps [K, B]`
    /// given `cond [K, B, cond_dim]` → `[K, B, dof, H]`, member k as
    /// [`ConditionalUnet1D::forward`](crate::unet::ConditionalUnet1D::forward) of member k's weights on `x[k]`.
    pub fn forward(&self, x: &Tensor, steps: &Tensor, cond: &Tensor) -> Tensor {
        let (k, b, h) = (self.members, x.size()[1], x.size()[3]);
        let emb = sinusoidal_embedding(&steps.reshape([-1]), self.step_embed_dim).view([
            k,
            b,
            self.step_embed_dim,
        ]);
        let emb = self.step_mlp[1].forward(&self.step_mlp[0].forward(&emb).mish());
        let g = Tensor::cat(&[emb, cond.shallow_clone()], -1);
        let mut x = x.transpose(0, 1).reshape([b, k * self.dof, h]);
        let mut skips = Vec::new();
        for level in &self.down {
            x = level.res[0].forward(&x, &g);
            x = level.res[1].forward(&x, &g);
            skips.push(x.shallow_clone());
            if let Some(c) = &level.down {
                x = c.forward(&x);
            }
        }
        for m in &self.mid {
            x = m.forward(&x, &g);
        }
        for level in &self.up {
            let skip = skips.pop().expect("one skip per down level");
            let len = x.size()[2];
            // Concatenated within each member: [B, K, C, H] along C.
            x = Tensor::cat(&[x.view([b, k, -1, len]), skip.view([b, k, -1, len])], 2)
                .view([b, -1, len]);
            x = level.res[0].forward(&x, &g);
            x = level.res[1].forward(&x, &g);
            if let Some(c) = &level.up {
                x = c.forward(&x);
            }
        }
        let out = self.final_conv.forward(&self.final_block.forward(&x));
        out.view([b, k, self.dof, -1]).transpose(0, 1)
    }

    /// Copies a solo network's weights (the store of a [`ConditionalUnet1D`](crate::unet::ConditionalUnet1D) of the same
    /// config) into member `member` of `vs`, this network's store.
    pub fn load_member(
        &self,
        vs: &nn::VarStore,
        member: usize,
        solo: &nn::VarStore,
    ) -> Result<(), MemberError> {
        let _g = tch::no_grad_guard();
        for (_, mut block, from) in self.blocks(vs, member, solo)? {
            block.copy_(&from.view([-1]));
        }
        Ok(())
    }

    /// Copies member `member` of `vs` into a solo network's store.
    pub fn store_member(
        &self,
        vs: &nn::VarStore,
        member: usize,
        solo: &nn::VarStore,
    ) -> Result<(), MemberError> {
        let _g = tch::no_grad_guard();
        for (_, block, mut to) in self.blocks(vs, member, solo)? {
            to.copy_(&block.view_as(&to));
        }
        Ok(())
    }

    /// For each parameter of `solo`: its name, member `member`'s block of the same
    /// parameter in `vs` (flat), and the solo tensor.
    fn blocks(
        &self,
        vs: &nn::VarStore,
        member: usize,
        solo: &nn::VarStore,
    ) -> Result<Vec<(String, Tensor, Tensor)>, MemberError> {
        if member as i64 >= self.members {
            return Err(MemberError::NoSuchMember {
                member,
                members: self.members,
            });
        }
        let ours = vs.variables();
        let theirs = solo.variables();
        if ours.len() != theirs.len() {
            return Err(MemberError::Parameter {
                name: String::new(),
                why: format!(
                    "{} parameters here, {} in the solo network",
                    ours.len(),
                    theirs.len()
                ),
            });
        }
        let mut out = Vec::with_capacity(theirs.len());
        for (name, t) in theirs {
            let bad = |why: String| MemberError::Parameter {
                name: name.clone(),
                why,
            };
            let all = ours
                .get(&name)
                .ok_or_else(|| bad("not in the member network".into()))?;
            if all.numel() != t.numel() * self.members as usize {
                return Err(bad(format!(
                    "shape {:?} for {} members of {:?}",
                    all.size(),
                    self.members,
                    t.size()
                )));
            }
            let block = all.view([self.members, -1]).get(member as i64);
            out.push((name, block, t));
        }
        Ok(out)
    }
}

/// The names of `vs`'s trainable parameters in their creation order (the order of
/// [`nn::VarStore::trainable_variables`], which optimiser state follows).
pub fn trainable_names(vs: &nn::VarStore) -> Vec<String> {
    let named = vs.variables();
    vs.trainable_variables()
        .iter()
        .map(|t| {
            named
                .iter()
                .find(|(_, v)| v.data_ptr() == t.data_ptr())
                .map(|(n, _)| n.clone())
                .unwrap_or_default()
        })
        .collect()
}
