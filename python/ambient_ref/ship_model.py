"""Copies a trained checkpoint into models/ as a shipped planner and prints its table row.

usage: python ship_model.py CHECKPOINT_DIR models/NAME [--sampler JSON] [--spline-control-points K]

A shipped planner is what sampling needs: checkpoint.json and ema.safetensors (the EMA
weights; no training weights or optimiser state). `--sampler` replaces the recorded
sampler (a sampling setting, not a training one), e.g.
'{"kind": "ddim", "steps": 5, "grid": "karras", "final_passes": 5}'; the replaced one is
kept under provenance.shipped.original_sampler. `--spline-control-points K` sets the
projection of the sampled plans onto a cubic B-spline of K control points (0: none;
`ambient eval --spline-control-points`), the replaced setting kept under
provenance.shipped.original_spline_projection. CHECKPOINT_DIR may be models/NAME itself
(a shipped planner re-shipped with other sampling settings; its provenance is kept). The
folder is written as a whole (NAME.tmp, then renamed). Prints the step, the SHA-256 of
ema.safetensors and the scene hash, the columns of models/README.md that tests/models.rs
checks.
"""

import hashlib
import json
import os
import shutil
import sys


def main(argv):
    import argparse
    parser = argparse.ArgumentParser(usage=__doc__)
    parser.add_argument("src")
    parser.add_argument("dst")
    parser.add_argument("--sampler")
    parser.add_argument("--spline-control-points", type=int)
    a = parser.parse_args(argv)
    src, dst = a.src, a.dst
    meta_path = os.path.join(src, "checkpoint.json")
    with open(meta_path) as f:
        meta = json.load(f)
    same = os.path.abspath(src) == os.path.abspath(dst)
    shipped = meta["provenance"].get("shipped", {}) if same else {"from": os.path.normpath(src)}
    if a.sampler is not None:
        shipped.setdefault("original_sampler", meta["config"]["sampler"])
        meta["config"]["sampler"] = json.loads(a.sampler)
    if a.spline_control_points is not None:
        k = a.spline_control_points
        if k != 0 and k < 4:
            sys.exit(f"--spline-control-points {k}: a cubic B-spline needs at least 4 (0: none)")
        shipped.setdefault("original_spline_projection", meta["config"].get("spline_projection"))
        if k:
            meta["config"]["spline_projection"] = {"control_points": k}
        else:
            meta["config"].pop("spline_projection", None)
    meta["provenance"]["shipped"] = shipped
    tmp = dst.rstrip("/") + ".tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    shutil.copyfile(os.path.join(src, "ema.safetensors"), os.path.join(tmp, "ema.safetensors"))
    with open(os.path.join(tmp, "checkpoint.json"), "w") as f:
        json.dump(meta, f, indent=2)
        f.write("\n")
    shutil.rmtree(dst, ignore_errors=True)
    os.replace(tmp, dst)
    with open(os.path.join(dst, "ema.safetensors"), "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    scenes = sorted({d["scene_hash"] for d in meta["provenance"]["datasets"]})
    print(json.dumps({"planner": dst, "steps": meta["step"], "ema_sha256": digest,
                      "scene_hash": scenes}))


if __name__ == "__main__":
    main(sys.argv[1:])
