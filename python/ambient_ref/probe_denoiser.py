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

usage: python probe_denoiser.py --paired CHECKPOINT_A CHECKPOINT_B DATASET_DIR [--seed S]
The paired form: both networks denoise the very same noised inputs (one noise draw per
plan and step, seeded by S and t), and per step it prints each network's mean roughness
and x0 MSE, on how many plans A's estimate is the smoother (and the closer), and SciPy's
two-sided Wilcoxon signed-rank p over the plans. The two checkpoints must share their
normaliser, dof and policy (the same data), or the inputs would differ; it refuses them
otherwise.
"""

import glob
import json
import math
import os
import sys

import numpy as np
import torch
from scipy.stats import wilcoxon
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


def second_difference(x):
    """x[..., k+2] - 2 x[..., k+1] + x[..., k] along the waypoints of x [B, dof, H]."""
    return x[:, :, 2:] - 2 * x[:, :, 1:-1] + x[:, :, :-2]


def rough(x):
    """Mean squared second difference of x [B, dof, H] over every plan, joint and waypoint."""
    return float((second_difference(x) ** 2).mean())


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


STEPS = [0, 5, 10, 20, 40, 60, 80, 99]


def per_plan_rough(x):
    """Mean squared second difference of each plan of x [B, dof, H]: shape [B]."""
    return (second_difference(x) ** 2).mean(dim=(1, 2))


def load(ckpt):
    """(metadata, config, EMA reference U-Net in eval mode) of a checkpoint folder."""
    meta = json.load(open(os.path.join(ckpt, "checkpoint.json")))
    cfg = meta["config"]
    dof = meta["dof"]
    policy = cfg.get("policy", {"kind": "full_plan"})
    cond_dim = (policy["obs_steps"] + 1) * dof if policy["kind"] == "chunk" else 2 * dof
    model = from_config(cfg["model"], cond_dim)
    model.load_state_dict(load_file(os.path.join(ckpt, "ema.safetensors")), strict=True)
    model.eval()
    return meta, cfg, model


def inputs(meta, cfg, data):
    """(x0 [B, dof, H] normalised, cond, first predicted index) from a dataset's shards."""
    dof = meta["dof"]
    policy = cfg.get("policy", {"kind": "full_plan"})
    lo = torch.tensor(meta["normalizer"]["lower"])
    hi = torch.tensor(meta["normalizer"]["upper"])
    shards = [load_file(f) for f in sorted(glob.glob(os.path.join(data, "shard-*.safetensors")))]
    if not shards:
        sys.exit(f"{data}: no shard-*.safetensors files")
    plans = torch.cat([d["plan"] for d in shards])
    norm = lambda v: (v - lo) / (hi - lo) * 2 - 1  # noqa: E731
    if policy["kind"] == "chunk":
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
    return x0, cond, first


def estimate(model, cfg, x_t, t, cond, a, s):
    """The network's one-call x0 estimate from x_t at step t, by its parameterisation."""
    out = model(x_t, torch.full((x_t.shape[0],), t, dtype=torch.long), cond)
    return {
        "sample": out,
        "v_prediction": a * x_t - s * out,
    }.get(cfg["prediction"], (x_t - s * out) / a)


def probe(ckpt, data):
    meta, cfg, model = load(ckpt)
    x0, cond, first = inputs(meta, cfg, data)
    ab = alpha_bars(cfg["diffusion_steps"])
    torch.manual_seed(0)
    rows = []
    with torch.no_grad():
        for t in STEPS:
            a, s = math.sqrt(ab[t]), math.sqrt(1 - ab[t])
            z = torch.randn_like(x0)
            x_t = a * x0 + s * z
            est = estimate(model, cfg, x_t, t, cond, a, s)
            rows.append({
                "t": t,
                "sigma": s,
                "noise_variance": s * s,
                "x0_mse": float(((est - x0)[:, :, first:] ** 2).mean()),
                "x0_roughness": rough(est[:, :, first:]),
            })
    return {"steps": rows, "data_roughness": rough(x0[:, :, first:])}


def paired_counts(a, b):
    """How a per-plan figure of A compares with B's: means, A lower on how many, Wilcoxon p."""
    d = (a - b).double().numpy()
    out = {
        "mean_a": float(a.double().mean()),
        "mean_b": float(b.double().mean()),
        "median_a": float(a.double().median()),
        "median_b": float(b.double().median()),
        "a_lower": int((d < 0).sum()),
        "b_lower": int((d > 0).sum()),
        "equal": int((d == 0).sum()),
    }
    # SciPy refuses a test on all-zero differences: the two are then the same, p = 1.
    out["wilcoxon_p"] = 1.0 if not d.any() else float(wilcoxon(d).pvalue)
    return out


def probe_paired(ckpt_a, ckpt_b, data, seed=0):
    meta_a, cfg_a, model_a = load(ckpt_a)
    meta_b, cfg_b, model_b = load(ckpt_b)
    for key in ("normalizer", "dof"):
        if meta_a[key] != meta_b[key]:
            sys.exit(f"{ckpt_a} and {ckpt_b}: checkpoint.json {key} differs "
                     f"({meta_a[key]} against {meta_b[key]}); pair runs trained on the same data")
    if cfg_a.get("policy") != cfg_b.get("policy") or cfg_a["diffusion_steps"] != cfg_b["diffusion_steps"]:
        sys.exit(f"{ckpt_a} and {ckpt_b}: config policy or diffusion_steps differ")
    x0, cond, first = inputs(meta_a, cfg_a, data)
    ab = alpha_bars(cfg_a["diffusion_steps"])
    rows = []
    with torch.no_grad():
        for t in STEPS:
            a, s = math.sqrt(ab[t]), math.sqrt(1 - ab[t])
            g = torch.Generator().manual_seed(seed * 1000 + t)
            x_t = a * x0 + s * torch.randn(x0.shape, generator=g)
            ea = estimate(model_a, cfg_a, x_t, t, cond, a, s)[:, :, first:]
            eb = estimate(model_b, cfg_b, x_t, t, cond, a, s)[:, :, first:]
            truth = x0[:, :, first:]
            rows.append({
                "t": t,
                "sigma": s,
                "roughness": paired_counts(per_plan_rough(ea), per_plan_rough(eb)),
                "x0_mse": paired_counts(((ea - truth) ** 2).mean(dim=(1, 2)),
                                        ((eb - truth) ** 2).mean(dim=(1, 2))),
            })
    return {
        "a": ckpt_a,
        "b": ckpt_b,
        "data": data,
        "plans": int(x0.shape[0]),
        "seed": seed,
        "data_roughness": rough(x0[:, :, first:]),
        "steps": rows,
    }


def main():
    args = sys.argv[1:]
    if args and args[0] == "--paired":
        seed = 0
        if "--seed" in args:
            i = args.index("--seed")
            seed = int(args[i + 1])
            del args[i:i + 2]
        if len(args) != 4:
            sys.exit("usage: probe_denoiser.py --paired CHECKPOINT_A CHECKPOINT_B DATASET_DIR [--seed S]")
        out = probe_paired(args[1], args[2], args[3], seed)
    elif len(args) == 2:
        out = probe(args[0], args[1])
    else:
        sys.exit(__doc__)
    json.dump(out, sys.stdout, indent=1)


if __name__ == "__main__":
    main()
