"""Copies a trained checkpoint into models/ as a shipped planner and prints its table row.

usage: python ship_model.py CHECKPOINT_DIR models/NAME [--sampler JSON]

A shipped planner is what sampling needs: checkpoint.json and ema.safetensors (the EMA
weights; no training weights or optimiser state). `--sampler` replaces the recorded
sampler (a sampling setting, not a training one), e.g.
'{"kind": "ddim", "steps": 5, "grid": "karras", "final_passes": 5}'; the replaced one is
kept under provenance.shipped.original_sampler. The folder is written as a whole
(NAME.tmp, then renamed). Prints the step, the SHA-256 of ema.safetensors and the scene
hash, the columns of models/README.md that tests/models.rs checks.
"""

import hashlib
import json
import os
import shutil
import sys


def main(argv):
    if len(argv) not in (2, 4) or (len(argv) == 4 and argv[2] != "--sampler"):
        sys.exit(__doc__)
    src, dst = argv[0], argv[1]
    meta_path = os.path.join(src, "checkpoint.json")
    with open(meta_path) as f:
        meta = json.load(f)
    shipped = {"from": os.path.normpath(src)}
    if len(argv) == 4:
        sampler = json.loads(argv[3])
        shipped["original_sampler"] = meta["config"]["sampler"]
        meta["config"]["sampler"] = sampler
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
