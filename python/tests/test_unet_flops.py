"""`python/ambient_ref/unet_flops.py` (docs/BENCHMARKS.md's arithmetic floor of sampling):
its FLOP count is PyTorch's, per plan, and its floor is the count at the measured rate."""

import json
import os
import subprocess
import sys

import torch

HERE = os.path.dirname(__file__)
SCRIPT = os.path.join(HERE, "..", "ambient_ref", "unet_flops.py")
sys.path.insert(0, os.path.join(HERE, ".."))
from ambient_ref.unet import from_config  # noqa: E402
from ambient_ref.unet_flops import count_flops  # noqa: E402


def test_flops_grow_with_the_batch_and_one_conv_is_its_closed_form():
    conv = torch.nn.Conv1d(3, 4, 5, padding=2)
    # 2 FLOPs per multiply-add: batch 2 x 4 outputs x 10 positions x 3 inputs x 5 taps.
    assert count_flops(conv, torch.randn(2, 3, 10)) == 2 * 2 * 4 * 10 * 3 * 5
    cfg = {"dof": 7, "down_dims": [16, 32], "step_embed_dim": 16, "kernel_size": 5,
           "n_groups": 8, "cond_predict_scale": True}
    model = from_config(cfg, 14).eval()

    def at(b):
        return count_flops(model, torch.randn(b, 7, 20), torch.zeros(b, dtype=torch.long),
                           torch.randn(b, 14))

    assert at(4) == 2 * at(2) > 0


def test_the_report_of_a_checkpoint(checkpoint):
    out = json.loads(subprocess.check_output(
        [sys.executable, SCRIPT, str(checkpoint), "--batch", "8", "--calls", "10", "--repeats", "1"]))
    meta = json.loads((checkpoint / "checkpoint.json").read_text())
    assert (out["batch"], out["horizon"], out["calls"]) == (8, meta["horizon"], 10)
    assert out["sampling_s"] == 10 * out["call_s"]
    assert out["floor_s"] == 10 * out["flops_per_call"] / out["gemm_flop_per_s"]
