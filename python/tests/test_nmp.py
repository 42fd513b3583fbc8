"""A checkpoint trained by the CLI, sampled from Python: the plans equal `ambient
plan`'s for the same seed, and best-of-N keeps the candidate the metrics choose."""

import json
import numpy as np
import pytest
from safetensors.numpy import load_file

import ambient


def test_plans_equal_the_cli_and_best_of_n_selects(cli, checkpoint, tmp_path):
    planner = ambient.DiffusionPlanner(checkpoint)
    assert planner.dof == 2 and planner.step == 6
    start, goal = [0.5, 0.5], [4.5, 4.5]
    ours = planner.plan(start, goal, n=3, seed=5)
    out = tmp_path / "plans.safetensors"
    cli("plan", "--checkpoint", checkpoint, "--start", "0.5,0.5", "--goal", "4.5,4.5",
        "--n", 3, "--seed", 5, "--out", out)
    np.testing.assert_array_equal(ours, load_file(out)["plans"][0])
    assert ours.shape == (3, planner.horizon, 2) and ours.dtype == np.float32

    candidates = planner.plan(start, goal, n=4, seed=9)
    best = planner.plan(start, goal, n=1, best_of=4, seed=9)
    r = ambient.evaluate(planner.scene, candidates[None].astype(np.float64), [start], [goal])
    np.testing.assert_array_equal(best[0], candidates[r["selected"][0]])


def test_a_sampler_override_plans_as_the_cli_with_the_same_sampler(cli, checkpoint, tmp_path):
    text = "dpm2m:6,grid=karras,final=2"
    planner = ambient.DiffusionPlanner(checkpoint, sampler=text)
    assert planner.sampler == "DPM++2M-6 karras +2 at t=0"
    assert ambient.DiffusionPlanner(checkpoint).sampler == "DDIM-5 karras +5 at t=0"
    start, goal = [0.5, 0.5], [4.5, 4.5]
    ours = planner.plan(start, goal, n=2, seed=3)
    out = tmp_path / "plans.safetensors"
    cli("plan", "--checkpoint", checkpoint, "--start", "0.5,0.5", "--goal", "4.5,4.5",
        "--n", 2, "--seed", 3, "--diffusion-sampler", text, "--out", out)
    np.testing.assert_array_equal(ours, load_file(out)["plans"][0])
    # Another sampler gives other plans from the same noise.
    default = ambient.DiffusionPlanner(checkpoint).plan(start, goal, n=2, seed=3)
    assert np.abs(default - ours).max() > 1e-4
    with pytest.raises(ValueError, match='sampler = "ddim:10,grid=cosine": .*grid must be'):
        ambient.DiffusionPlanner(checkpoint, sampler="ddim:10,grid=cosine")


def test_a_spline_projection_is_scipys_least_squares_spline_of_the_raw_plans(checkpoint):
    import sys
    from conftest import REPO
    sys.path.insert(0, str(REPO / "python" / "ambient_ref"))
    from spline_projection import project

    raw = ambient.DiffusionPlanner(checkpoint, spline_control_points=0)
    smooth = ambient.DiffusionPlanner(checkpoint, spline_control_points=6)
    assert raw.spline_control_points == 0 and smooth.spline_control_points == 6
    start, goal = [0.5, 0.5], [4.5, 4.5]
    a = raw.plan(start, goal, n=3, seed=4).astype(np.float64)
    b = smooth.plan(start, goal, n=3, seed=4).astype(np.float64)
    for p, q in zip(a, b):
        np.testing.assert_allclose(q, project(p, 6), atol=1e-5)
        np.testing.assert_array_equal(q[[0, -1]], p[[0, -1]].astype(np.float32))
        assert ambient.smoothness(q) < ambient.smoothness(p)
    with pytest.raises(ValueError, match="control_points = 3: a cubic B-spline needs at least 4"):
        ambient.DiffusionPlanner(checkpoint, spline_control_points=3)


def test_planner_errors(checkpoint, tmp_path):
    planner = ambient.DiffusionPlanner(checkpoint)
    with pytest.raises(ValueError, match="goal = .* inside a wall"):
        planner.plan([0.5, 0.5], [2.5, 0.05])
    with pytest.raises(ValueError, match="n = 0"):
        planner.plan([0.5, 0.5], [4.5, 4.5], n=0)
    with pytest.raises(ambient.AmbientError, match="checkpoint.json is missing"):
        ambient.DiffusionPlanner(tmp_path)
    with pytest.raises(ambient.AmbientError, match="dof"):
        ambient.DiffusionPlanner(checkpoint, scene=ambient.ArmScene.default_shelf())
    with pytest.raises(ValueError, match='device = "tpu"'):
        ambient.DiffusionPlanner(checkpoint, device="tpu")
    # A GPU that is not there is an error, not a silent fall back to the CPU.
    import torch

    if not torch.cuda.is_available():
        for name in ("cuda", "cuda:1"):
            with pytest.raises(ValueError, match=f'device = "{name}": no CUDA device'):
                ambient.DiffusionPlanner(checkpoint, device=name)


def test_a_distilled_student_plans_from_python_as_the_cli(cli, checkpoint, tmp_path):
    out = tmp_path / "student"
    cli("distill", "--teacher", checkpoint, "--out", out, "--calls", 1, "--pairs", 16,
        "--steps", 2, "--batch-size", 4)
    student = ambient.DiffusionPlanner(out / "checkpoint")
    assert student.sampler == "DDIM-1 trailing" and student.step == 2
    start, goal = [0.5, 0.5], [4.5, 4.5]
    ours = student.plan(start, goal, n=3, seed=4)
    plans = tmp_path / "plans.safetensors"
    cli("plan", "--checkpoint", out / "checkpoint", "--start", "0.5,0.5", "--goal", "4.5,4.5",
        "--n", 3, "--seed", 4, "--out", plans)
    np.testing.assert_array_equal(ours, load_file(plans)["plans"][0])
    # Its teacher is named in its checkpoint.
    meta = json.loads((out / "checkpoint" / "checkpoint.json").read_text())
    assert meta["distillation"]["teacher"] == str(checkpoint)


def test_a_student_of_fewer_waypoints_returns_plans_of_its_teachers_length(cli, checkpoint, tmp_path):
    # The teacher projects its plans onto a B-spline (a student of fewer waypoints needs
    # one); the student samples 8 waypoints and reads its plans out at the teacher's 64.
    teacher = tmp_path / "teacher"
    import shutil
    shutil.copytree(checkpoint, teacher)
    meta = json.loads((teacher / "checkpoint.json").read_text())
    meta["config"]["spline_projection"] = {"control_points": 4}
    (teacher / "checkpoint.json").write_text(json.dumps(meta))
    out = tmp_path / "student"
    cli("distill", "--teacher", teacher, "--out", out, "--calls", 2, "--pairs", 16,
        "--steps", 2, "--batch-size", 4, "--student-horizon", 8)
    record = json.loads((out / "checkpoint" / "checkpoint.json").read_text())
    assert record["horizon"] == 8 and record["distillation"]["config"]["student_horizon"] == 8
    assert record["config"]["spline_projection"] == {"control_points": 4, "waypoints": meta["horizon"]}
    student = ambient.DiffusionPlanner(out / "checkpoint")
    assert student.horizon == meta["horizon"] and student.spline_control_points == 4
    ours = student.plan([0.5, 0.5], [4.5, 4.5], n=3, seed=4)
    assert ours.shape == (3, meta["horizon"], 2)
    plans = tmp_path / "plans.safetensors"
    cli("plan", "--checkpoint", out / "checkpoint", "--start", "0.5,0.5", "--goal", "4.5,4.5",
        "--n", 3, "--seed", 4, "--out", plans)
    np.testing.assert_array_equal(ours, load_file(plans)["plans"][0])
    with pytest.raises(ValueError, match="cannot be turned off"):
        ambient.DiffusionPlanner(out / "checkpoint", spline_control_points=0)
    # A teacher without a projection is refused, naming the setting.
    bad = cli("distill", "--teacher", checkpoint, "--out", tmp_path / "bad", "--pairs", 16,
              "--steps", 1, "--batch-size", 4, "--student-horizon", 8, ok=False)
    assert bad.returncode != 0 and "student_horizon = 8" in bad.stderr, bad.stderr
