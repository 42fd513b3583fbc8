"""`python/ambient_ref/plan_spread.py` (the candidate spread in docs/notebook/distillation.md):
the spread of a constructed set of plans is known, runs are deterministic by seed, and
projecting a planner's plans onto a B-spline (an orthogonal projection of each plan's
deviation from the mean, the ends being pinned) can only shrink it."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np

from conftest import cli_path

HERE = os.path.dirname(__file__)
sys.path.insert(0, os.path.join(HERE, "..", "ambient_ref"))
import plan_spread  # noqa: E402

SCRIPT = os.path.join(HERE, "..", "ambient_ref", "plan_spread.py")


def test_the_spread_of_known_plans():
    # Two plans ±c about a mean of zero: each is c from the mean (RMS), so the spread is c.
    c = 0.3
    plans = np.stack([np.full((5, 2), c), np.full((5, 2), -c)])
    assert abs(plan_spread.spread(plans + 7.0) - c) < 1e-12
    assert plan_spread.spread(np.zeros((4, 5, 2))) == 0.0


def run(evals, out, *ckpts):
    env = dict(os.environ, AMBIENT_BIN=str(cli_path()))
    return subprocess.run(
        [sys.executable, SCRIPT, "--queries-from", str(evals), "--queries", "2", "--n", "8",
         "--out", str(out), *map(str, ckpts)],
        capture_output=True, text=True, env=env, check=True)


def test_projected_plans_spread_less_and_runs_repeat(checkpoint, cli, tmp_path):
    raw, projected = tmp_path / "raw", tmp_path / "projected"
    for d, extra in ((raw, {}), (projected, {"spline_projection": {"control_points": 4}})):
        shutil.copytree(checkpoint, d)
        meta = json.loads((d / "checkpoint.json").read_text())
        meta["config"].update({"inpaint_endpoints": True, **extra})
        (d / "checkpoint.json").write_text(json.dumps(meta))
    evals = tmp_path / "eval"
    cli("eval", "--checkpoint", raw, "--queries", 3, "--seed", 1, "--out", evals)
    run(evals, tmp_path / "a.json", raw, projected)
    run(evals, tmp_path / "b.json", raw)
    a = json.loads((tmp_path / "a.json").read_text())
    b = json.loads((tmp_path / "b.json").read_text())
    assert (a["queries"], a["n"]) == (2, 8)
    assert a["planners"][str(raw)] == b["planners"][str(raw)]
    r, p = a["planners"][str(raw)]["per_query"], a["planners"][str(projected)]["per_query"]
    assert all(x > 0 for x in r)
    assert all(y < x for x, y in zip(r, p)), (r, p)
    e = subprocess.run(
        [sys.executable, SCRIPT, "--queries-from", str(evals), "--queries", "9", str(raw)],
        capture_output=True, text=True, env=dict(os.environ, AMBIENT_BIN=str(cli_path())))
    assert e.returncode != 0 and "--queries 9" in e.stderr and "3 queries" in e.stderr
