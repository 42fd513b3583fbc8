"""A PyTorch temporal U-Net equal to ambient_nmp::unet::ConditionalUnet1D.

Same architecture and parameter names as the Rust model (and as Diffusion Policy's
ConditionalUnet1D), so the Rust model's safetensors weights load with strict=True.
Used only to cross-check the Rust model and to benchmark it.
"""
import math

import torch
from torch import nn


def sinusoidal_embedding(steps, dim):
    half = dim // 2
    scale = math.log(10000.0) / (half - 1)
    freqs = torch.exp(torch.arange(half, device=steps.device, dtype=torch.float32) * -scale)
    args = steps.float()[:, None] * freqs[None, :]
    return torch.cat([args.sin(), args.cos()], dim=-1)


class SinusoidalEmbedding(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.dim = dim

    def forward(self, steps):
        return sinusoidal_embedding(steps, self.dim)


class Conv1dBlock(nn.Module):
    def __init__(self, c_in, c_out, k, groups):
        super().__init__()
        self.block = nn.Sequential(
            nn.Conv1d(c_in, c_out, k, padding=k // 2), nn.GroupNorm(groups, c_out), nn.Mish()
        )

    def forward(self, x):
        return self.block(x)


class ConditionalResidualBlock1D(nn.Module):
    def __init__(self, c_in, c_out, cond_dim, k, groups, predict_scale):
        super().__init__()
        self.blocks = nn.ModuleList([Conv1dBlock(c_in, c_out, k, groups), Conv1dBlock(c_out, c_out, k, groups)])
        self.cond_encoder = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * c_out if predict_scale else c_out))
        self.residual_conv = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else nn.Identity()
        self.c_out = c_out
        self.predict_scale = predict_scale

    def forward(self, x, cond):
        out = self.blocks[0](x)
        embed = self.cond_encoder(cond).unsqueeze(-1)
        if self.predict_scale:
            embed = embed.reshape(embed.shape[0], 2, self.c_out, 1)
            out = embed[:, 0] * out + embed[:, 1]
        else:
            out = out + embed
        out = self.blocks[1](out)
        return out + self.residual_conv(x)


class Downsample(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.conv = nn.Conv1d(dim, dim, 3, 2, 1)

    def forward(self, x):
        return self.conv(x)


class Upsample(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.conv = nn.ConvTranspose1d(dim, dim, 4, 2, 1)

    def forward(self, x):
        return self.conv(x)


class ConditionalUnet1D(nn.Module):
    def __init__(self, dof, cond_dim, down_dims, step_embed_dim, kernel_size=5, n_groups=8,
                 cond_predict_scale=True):
        super().__init__()
        d = step_embed_dim
        self.diffusion_step_encoder = nn.Sequential(
            SinusoidalEmbedding(d), nn.Linear(d, 4 * d), nn.Mish(), nn.Linear(4 * d, d)
        )
        cond = d + cond_dim
        dims = [dof] + list(down_dims)
        pairs = list(zip(dims[:-1], dims[1:]))
        n = len(pairs)
        block = lambda a, b: ConditionalResidualBlock1D(a, b, cond, kernel_size, n_groups, cond_predict_scale)
        self.down_modules = nn.ModuleList([
            nn.ModuleList([block(a, b), block(b, b), Downsample(b) if i + 1 < n else nn.Identity()])
            for i, (a, b) in enumerate(pairs)
        ])
        mid = dims[-1]
        self.mid_modules = nn.ModuleList([block(mid, mid), block(mid, mid)])
        self.up_modules = nn.ModuleList([
            nn.ModuleList([block(2 * b, a), block(a, a), Upsample(a) if i + 1 < n else nn.Identity()])
            for i, (a, b) in enumerate(reversed(pairs[1:]))
        ])
        start = down_dims[0]
        self.final_conv = nn.Sequential(Conv1dBlock(start, start, kernel_size, n_groups), nn.Conv1d(start, dof, 1))

    def forward(self, x, steps, cond):
        g = torch.cat([self.diffusion_step_encoder(steps), cond], dim=-1)
        skips = []
        for res1, res2, down in self.down_modules:
            x = res2(res1(x, g), g)
            skips.append(x)
            x = down(x)
        for m in self.mid_modules:
            x = m(x, g)
        for res1, res2, up in self.up_modules:
            x = torch.cat([x, skips.pop()], dim=1)
            x = res2(res1(x, g), g)
            x = up(x)
        return self.final_conv(x)


def from_config(cfg, cond_dim):
    """Builds the reference from a Rust `UnetConfig` serialised as JSON."""
    return ConditionalUnet1D(cfg["dof"], cond_dim, cfg["down_dims"], cfg["step_embed_dim"],
                             cfg["kernel_size"], cfg["n_groups"], cfg["cond_predict_scale"])
