"""Probes a checkpoint's denoiser on a dataset's own plans (diagnostic, PyTorch reference).

usage: python probe_denoiser.py CHECKPOINT_DIR DATASET_DIR
Noises every plan of the dataset to steps t in {0, 5, 10, 20, 40, 60, 80, 99}, runs the
EMA U-Net once (python/ambient_ref/unet.py with the checkpoint's weights), and prints per
step the MSE of the network's x0 estimate against the clean plan and the mean squared
second difference of that estimate (its roughness), both in normalised units, next to
the data's own roughness. A converged denoiser has a near-zero x0 error at t = 0.
"""

import glob
import json
import math
import os
import sys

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


def main():
    ckpt, data = sys.argv[1], sys.argv[2]
    meta = json.load(open(os.path.join(ckpt, "checkpoint.json")))
    cfg = meta["config"]
    dof = meta["dof"]
    model = from_config(cfg["model"], 2 * dof)
    model.load_state_dict(load_file(os.path.join(ckpt, "ema.safetensors")), strict=True)
    model.eval()
    lo = torch.tensor(meta["normalizer"]["lower"])
    hi = torch.tensor(meta["normalizer"]["upper"])
    plans = torch.cat([load_file(f)["plan"] for f in sorted(glob.glob(os.path.join(data, "shard-*.safetensors")))])
    x = (plans - lo) / (hi - lo) * 2 - 1
    x0 = x.permute(0, 2, 1)
    cond = torch.cat([x[:, 0], x[:, -1]], 1)
    ab = alpha_bars(cfg["diffusion_steps"])
    torch.manual_seed(0)
    rows = []
    with torch.no_grad():
        for t in [0, 5, 10, 20, 40, 60, 80, 99]:
            a, s = math.sqrt(ab[t]), math.sqrt(1 - ab[t])
            z = torch.randn_like(x0)
            out = model(a * x0 + s * z, torch.full((x0.shape[0],), t, dtype=torch.long), cond)
            est = out if cfg["prediction"] == "sample" else (a * x0 + s * z - s * out) / a
            rows.append({"t": t, "sigma": s, "x0_mse": float(((est - x0) ** 2).mean()), "x0_roughness": rough(est)})
    json.dump({"steps": rows, "data_roughness": rough(x0)}, sys.stdout, indent=1)


if __name__ == "__main__":
    main()
