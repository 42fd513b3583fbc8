"""The metrics from Python against independent oracles: SciPy's cubic
spline for smoothness, the beta quantiles for Clopper–Pearson, and plans whose
success is known by construction."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.stats import beta

import ambient


def scipy_smoothness(plan):
    h = len(plan)
    t = np.linspace(0, 1, h)
    spline = CubicSpline(t, plan)  # not-a-knot, SciPy's default
    # Mean over [0, 1] of the squared acceleration, summed over coordinates: the
    # second derivative is linear per interval, so Simpson's rule per interval is exact.
    a0, a1 = spline(t[:-1], 2), spline(t[1:], 2)
    mid = spline((t[:-1] + t[1:]) / 2, 2)
    dt = np.diff(t)[:, None]
    return float(np.sum(dt * (a0**2 + 4 * mid**2 + a1**2) / 6))


def test_smoothness_equals_scipys_cubic_spline():
    rng = np.random.default_rng(0)
    for h, dof in [(8, 2), (64, 2), (32, 7)]:
        plan = np.cumsum(rng.normal(size=(h, dof)), axis=0)
        assert ambient.smoothness(plan) == pytest.approx(scipy_smoothness(plan), rel=1e-9)
    line = np.linspace([0, 0], [1, 2], 16)
    assert ambient.smoothness(line) == pytest.approx(0.0, abs=1e-18)


def test_check_plan_on_known_plans():
    maze = ambient.Maze.default()
    straight = np.linspace([0.5, 0.5], [0.5, 0.8], 10)
    c = ambient.check_plan(maze, straight, [0.5, 0.5], [0.5, 0.8])
    assert c["success"] and c["colliding_checks"] == 0 and c["max_penetration"] == 0
    # Through the wall at y = 1 between cells (0, 0) and (0, 1)? Cross every wall
    # instead: the diagonal of the whole maze.
    diagonal = np.linspace([0.5, 0.5], [4.5, 4.5], 64)
    c = ambient.check_plan(maze, diagonal, [0.5, 0.5], [4.5, 4.5])
    assert not c["success"] and c["colliding_checks"] > 0 and c["max_penetration"] > 0
    far = ambient.check_plan(maze, straight, [0.5, 0.5], [0.5, 1.5])
    assert not far["success"] and far["goal_error"] == pytest.approx(0.7)
    ok = ambient.check_plan(maze, straight, [0.5, 0.5], [0.5, 1.5], goal_tolerance=0.75)
    assert ok["success"]


def test_evaluate_keeps_the_best_candidate_and_summarises():
    maze = ambient.Maze.default()
    s, g = np.array([0.5, 0.5]), np.array([0.5, 0.8])
    good = np.linspace(s, g, 16)
    wiggly = good + np.sin(np.linspace(0, 6, 16))[:, None] * [0.05, 0.0]
    wiggly[[0, -1]] = good[[0, -1]]
    bad = np.linspace(s, [4.5, 4.5], 16)
    plans = np.stack([np.stack([bad, wiggly, good]), np.stack([bad, bad, bad])])
    r = ambient.evaluate(maze, plans, np.stack([s, s]), np.stack([g, [4.5, 4.5]]))
    assert r["selected"].tolist() == [2, 0]
    assert r["success"].tolist() == [True, False]
    m = r["metrics"]
    assert m["count"] == 2 and m["successes"] == 1 and m["success_rate"] == 0.5
    # (plans are checked in float32, as the evaluation stores them)
    assert m["smoothness"]["mean"] == pytest.approx(ambient.smoothness(good), abs=1e-8)
    assert r["candidate_metrics"]["count"] == 6
    checks = [ambient.check_plan(maze, p, s, g) for p in plans[0]]
    assert ambient.best_of_n(checks, [ambient.smoothness(p) for p in plans[0]]) == 2
    with pytest.raises(ValueError, match=r"starts: shape \[1, 2\]"):
        ambient.evaluate(maze, plans, s[None], np.stack([g, g]))


def test_success_interval_is_clopper_pearson():
    for k, n in [(0, 10), (3, 10), (10, 10), (57, 100)]:
        lo, hi = ambient.success_interval(k, n)
        want_lo = 0.0 if k == 0 else beta.ppf(0.025, k, n - k + 1)
        want_hi = 1.0 if k == n else beta.ppf(0.975, k + 1, n - k)
        assert lo == pytest.approx(want_lo, abs=1e-9) and hi == pytest.approx(want_hi, abs=1e-9)
    with pytest.raises(ValueError):
        ambient.success_interval(5, 3)
