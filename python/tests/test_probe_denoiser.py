"""`python/ambient_ref/probe_denoiser.py --paired` (docs/RESULTS.md's step-0 probe):
both networks see the very same noised inputs, and the per-plan comparison and its
Wilcoxon test are right, checked on a network against itself and against a copy whose
estimate is known in closed form."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from safetensors.numpy import load_file, save_file

HERE = os.path.dirname(__file__)
SCRIPT = os.path.join(HERE, "..", "ambient_ref", "probe_denoiser.py")


def paired(a, b, data):
    return json.loads(subprocess.check_output(
        [sys.executable, SCRIPT, "--paired", str(a), str(b), str(data)]))


def test_a_network_against_itself_differs_nowhere(checkpoint, maze_data):
    out = paired(checkpoint, checkpoint, maze_data / "dq")
    assert out["plans"] == 40
    for row in out["steps"]:
        for figure in ("roughness", "x0_mse"):
            r = row[figure]
            # Different noise for the two would make about half the plans differ.
            assert (r["equal"], r["a_lower"], r["b_lower"]) == (40, 0, 0)
            assert r["wilcoxon_p"] == 1.0


def test_a_network_against_one_that_estimates_zero(checkpoint, maze_data, tmp_path):
    # B predicts the clean sample and its last convolution is zero, so its x0 estimate
    # is 0 everywhere: roughness 0 and x0 MSE the mean square of the normalised plans.
    zero = tmp_path / "zero"
    shutil.copytree(checkpoint, zero)
    weights = load_file(zero / "ema.safetensors")
    last = [k for k in weights if k.startswith("final_conv.1.")]
    assert sorted(last) == ["final_conv.1.bias", "final_conv.1.weight"]
    for k in last:
        weights[k] = np.zeros_like(weights[k])
    save_file(weights, zero / "ema.safetensors")
    meta = json.loads((zero / "checkpoint.json").read_text())
    meta["config"]["prediction"] = "sample"
    (zero / "checkpoint.json").write_text(json.dumps(meta))

    out = paired(checkpoint, zero, maze_data / "dq")
    lo = np.array(meta["normalizer"]["lower"])
    hi = np.array(meta["normalizer"]["upper"])
    plans = np.concatenate([
        load_file(maze_data / "dq" / f)["plan"]
        for f in sorted(os.listdir(maze_data / "dq")) if f.endswith(".safetensors")
    ]).astype(np.float64)
    x0 = (plans - lo) / (hi - lo) * 2 - 1
    for row in out["steps"]:
        r = row["roughness"]
        assert (r["mean_b"], r["b_lower"], r["a_lower"]) == (0.0, 40, 0)
        # Exact two-sided signed-rank p with all 40 differences of one sign: 2 / 2^40.
        assert r["wilcoxon_p"] == pytest.approx(2.0 / 2**40, rel=1e-6)
        assert row["x0_mse"]["mean_b"] == pytest.approx(float((x0**2).mean()), rel=1e-5)


def test_checkpoints_of_other_data_are_refused(checkpoint, tmp_path, maze_data):
    other = tmp_path / "other"
    shutil.copytree(checkpoint, other)
    meta = json.loads((other / "checkpoint.json").read_text())
    meta["normalizer"]["lower"] = [v - 1.0 for v in meta["normalizer"]["lower"]]
    (other / "checkpoint.json").write_text(json.dumps(meta))
    out = subprocess.run([sys.executable, SCRIPT, "--paired", str(checkpoint), str(other),
                          str(maze_data / "dq")], capture_output=True, text=True)
    assert out.returncode != 0 and "normalizer differs" in out.stderr
