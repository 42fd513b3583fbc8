"""Probes a checkpoint's denoiser on a dataset's own plans (diagnostic, PyTorch reference).

usage: python probe_denoiser.py CHECKPOINT_DIR DATASET_DIR
Noises every plan of the dataset (for a chunk policy: 4,000 seeded training windows of
the plans resampled at its control period, as nmp/src/policy.rs draws them) to steps
t in {0, 5, 10, 20, 40, 60, 80, 99}, runs the EMA U-Net once
(python/ambient_ref/unet.py with the checkpoint's weights), and prints per step the MSE
of the network's x0 estimate against the clean sample and the mean squared second
difference of that estimate (its roughness; for chunks over the predicted part only),
both in normalised units, next to the data's own roughness and the input's noise
variance sigma_t^2. A denoiser that removes noise has an x0 MSE well below sigma_t^2.
"""

import glob
import json
import math
import os
import sys

import numpy as np
import torch
from safetensors.torch import load_file

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from ambient_ref.unet import from_config  # noqa: E402


def alpha_bars(steps, s=0.008):
    """squaredcos_cap_v2, as diffusers and nmp/src/schedule.rs."""
    f = lambda u: math.cos((u / steps + s) / (1 + s) * math.pi / 2) ** 2  # noqa: E731
    out, a = [], 1.0
    for t in range(steps):
        a *= 1 - min(1 - f(t + 1) / f(t), 0.999)
        out.append(a)
    return out


def rough(x):
    return float(((x[:, :, 2:] - 2 * x[:, :, 1:-1] + x[:, :, :-2]) ** 2).mean())


def resample(plan, duration, dt):
    """nmp::policy::resample: linear interpolation at 0, dt, ..., ending on the last waypoint."""
    h = len(plan)
    samples = int(math.ceil(duration / dt - 1e-9)) + 1
    at = np.minimum(np.arange(samples) * dt, duration) / max(duration, 1e-300) * (h - 1)
    at[-1] = h - 1
    grid = np.arange(h)
    return np.stack([np.interp(at, grid, plan[:, d]) for d in range(plan.shape[1])], 1)


def chunk_windows(plans, durations, spec, count, seed):
    """(x0 [B, A, dof], cond [B, (obs + 1) dof]) windows as ChunkBank::windows draws them."""
    obs, actions = spec["obs_steps"], spec["action_steps"]
    include = spec.get("include_observed", True)
    rng = np.random.default_rng(seed)
    xs, cs = [], []
    for _ in range(count):
        i = rng.integers(len(plans))
        r = resample(plans[i], float(durations[i]), spec["dt"])
        pad = np.concatenate([np.repeat(r[:1], obs - 1, 0), r, np.repeat(r[-1:], actions, 0)])
        k = rng.integers(max(len(r) - 1, 1))
        lead = 0 if include else obs
        xs.append(pad[k + lead:k + lead + actions])
        cs.append(np.concatenate([pad[k:k + obs].ravel(), r[-1]]))
    return torch.tensor(np.array(xs)).float(), torch.tensor(np.array(cs)).float()


def main():
    ckpt, data = sys.argv[1], sys.argv[2]
    meta = json.load(open(os.path.join(ckpt, "checkpoint.json")))
    cfg = meta["config"]
    dof = meta["dof"]
    policy = cfg.get("policy", {"kind": "full_plan"})
    chunk = policy["kind"] == "chunk"
    cond_dim = (policy["obs_steps"] + 1) * dof if chunk else 2 * dof
    model = from_config(cfg["model"], cond_dim)
    model.load_state_dict(load_file(os.path.join(ckpt, "ema.safetensors")), strict=True)
    model.eval()
    lo = torch.tensor(meta["normalizer"]["lower"])
    hi = torch.tensor(meta["normalizer"]["upper"])
    shards = [load_file(f) for f in sorted(glob.glob(os.path.join(data, "shard-*.safetensors")))]
    plans = torch.cat([d["plan"] for d in shards])
    norm = lambda v: (v - lo) / (hi - lo) * 2 - 1  # noqa: E731
    if chunk:
        durations = torch.cat([d["duration"] for d in shards])
        xs, cs = chunk_windows(plans.double().numpy(), durations.numpy(), policy, 4000, 0)
        x0 = norm(xs).permute(0, 2, 1)
        cond = norm(cs.view(len(cs), -1, dof)).reshape(len(cs), -1)
        first = policy["obs_steps"] if policy.get("include_observed", True) else 0
    else:
        x = norm(plans)
        x0 = x.permute(0, 2, 1)
        cond = torch.cat([x[:, 0], x[:, -1]], 1)
        first = 0
    ab = alpha_bars(cfg["diffusion_steps"])
    torch.manual_seed(0)
    rows = []
    with torch.no_grad():
        for t in [0, 5, 10, 20, 40, 60, 80, 99]:
            a, s = math.sqrt(ab[t]), math.sqrt(1 - ab[t])
            z = torch.randn_like(x0)
            x_t = a * x0 + s * z
            out = model(x_t, torch.full((x0.shape[0],), t, dtype=torch.long), cond)
            est = {
                "sample": out,
                "v_prediction": a * x_t - s * out,
            }.get(cfg["prediction"], (x_t - s * out) / a)
            rows.append({
                "t": t,
                "sigma": s,
                "noise_variance": s * s,
                "x0_mse": float(((est - x0)[:, :, first:] ** 2).mean()),
                "x0_roughness": rough(est[:, :, first:]),
            })
    json.dump({"steps": rows, "data_roughness": rough(x0[:, :, first:])}, sys.stdout, indent=1)


if __name__ == "__main__":
    main()
