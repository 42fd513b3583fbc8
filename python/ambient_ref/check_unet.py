"""Loads Rust U-Net weights into the PyTorch reference and reports the output gap.

usage: python check_unet.py CONFIG.json WEIGHTS.safetensors IO.safetensors
IO holds x, t, cond and the Rust output y; prints {"max_abs_diff": ...}.
"""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import torch  # noqa: E402
from safetensors.torch import load_file  # noqa: E402

from ambient_ref.unet import from_config  # noqa: E402

cfg = json.load(open(sys.argv[1]))
io = load_file(sys.argv[3])
model = from_config(cfg, io["cond"].shape[1])
model.load_state_dict(load_file(sys.argv[2]), strict=True)
model.eval()
with torch.no_grad():
    y = model(io["x"], io["t"], io["cond"])
print(json.dumps({"max_abs_diff": float((y - io["y"]).abs().max()), "max_abs": float(io["y"].abs().max())}))
