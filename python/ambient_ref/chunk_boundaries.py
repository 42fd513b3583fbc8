"""Where a closed-loop evaluation's roughness sits: at chunk hand-overs or inside chunks.

usage: python chunk_boundaries.py DIR [DIR ...]
A DIR holding manifest.json is a dataset: its plans are resampled at 10 Hz as a chunk
policy is trained on them (nmp::policy::resample) and the mean squared second difference
over all of them is printed, for comparison. Otherwise DIR is the `ambient eval` folder
of a chunk policy (plans.safetensors with `lengths`, eval.json with `rollout`), and the
mean squared second difference of the selected rollouts' positions, divided by dt^2
(m^2/s^4), is printed grouped by the phase of
the middle sample within the executed chunks. A rollout is its start followed by chunks
of `execute_steps` positions, so sample i (i >= 1) is the (i - 1) mod execute_steps-th of
its chunk: phase 0 is the first position of a new chunk (its second difference spans the
hand-over), phase execute_steps - 1 the last of a chunk (its successor is the next
chunk's first). Positions within the goal ball end a rollout early, so the last chunk may
be short.
"""

import glob
import json
import os
import sys

import numpy as np
from safetensors.numpy import load_file

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from ambient_ref.probe_denoiser import resample  # noqa: E402


def sq_accel(p, dt):
    """Squared second difference / dt^2 at each interior sample of p [L, dof]."""
    return (((p[2:] - 2 * p[1:-1] + p[:-2]) / dt**2) ** 2).sum(1)


def phases(eval_dir):
    d = load_file(os.path.join(eval_dir, "plans.safetensors"))
    with open(os.path.join(eval_dir, "eval.json")) as f:
        rollout = json.load(f)["rollout"]
    if rollout is None:
        raise SystemExit(f"{eval_dir}: not a closed-loop evaluation (eval.json rollout is null)")
    e, dt = rollout["execute_steps"], rollout["dt"]
    plans, sel, lengths = d["plans"], d["selected"], d["lengths"]
    total, count = np.zeros(e), np.zeros(e)
    for q in range(plans.shape[0]):
        n = int(lengths[q, sel[q]])
        p = plans[q, sel[q], :n].astype(np.float64)
        if n < 3:
            continue
        acc2 = sq_accel(p, dt)
        phase = (np.arange(1, n - 1) - 1) % e
        np.add.at(total, phase, acc2)
        np.add.at(count, phase, 1)
    by_phase = (total / np.maximum(count, 1)).tolist()
    inside = float(np.mean(by_phase[1:-1])) if e > 2 else 0.0
    return {
        "execute_steps": e,
        "dt": dt,
        "mean_sq_accel_by_phase": by_phase,
        # The rougher hand-over phase against the mean of the phases inside a chunk.
        "hand_over_vs_inside": max(by_phase[0], by_phase[-1]) / inside if inside > 0 else None,
    }


def dataset(data_dir, dt=0.1):
    total, count = 0.0, 0
    for shard in sorted(glob.glob(os.path.join(data_dir, "shard-*.safetensors"))):
        d = load_file(shard)
        for plan, duration in zip(d["plan"].astype(np.float64), d["duration"]):
            p = resample(plan, float(duration), dt)
            if len(p) >= 3:
                total += float(sq_accel(p, dt).sum())
                count += len(p) - 2
    return {"dt": dt, "mean_sq_accel": total / max(count, 1)}


def main():
    out = {}
    for p in sys.argv[1:]:
        out[p] = dataset(p) if os.path.exists(os.path.join(p, "manifest.json")) else phases(p)
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
