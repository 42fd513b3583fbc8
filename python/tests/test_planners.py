"""The native planners from Python: valid paths, the CLI's paths for the same seed,
and clear errors for bad queries and configs."""

import numpy as np
import pytest

import ambient
from conftest import read_json


def segments_free(maze, path):
    return all(maze.segment_is_free(a, b) for a, b in zip(path[:-1], path[1:]))


def test_maze_rrt_and_rrt_connect_paths_are_valid_and_seeded():
    maze = ambient.Maze.default()
    start, goal = [0.5, 0.5], [4.5, 4.5]
    for plan in (ambient.rrt, ambient.rrt_connect):
        p = plan(maze, start, goal, seed=1)
        assert p.ndim == 2 and p.shape[1] == 2 and len(p) >= 3
        np.testing.assert_array_equal(p[0], start)
        np.testing.assert_array_equal(p[-1], goal)
        assert segments_free(maze, p)
        np.testing.assert_array_equal(p, plan(maze, start, goal, seed=1))
        assert not np.array_equal(p, plan(maze, start, goal, seed=2))
    raw = ambient.rrt(maze, start, goal, seed=3, range=0.2)
    short = ambient.shortcut(maze, raw, seed=0)
    length = lambda p: np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
    assert length(short) <= length(raw) and segments_free(maze, short)
    np.testing.assert_array_equal(short[[0, -1]], raw[[0, -1]])


def test_arm_rrt_connect_equals_plan_classical(cli, shelf_file, tmp_path):
    scene = ambient.ArmScene.load(shelf_file)
    qs = scene.sample_queries(2, seed=11)
    start, goal = qs["start"][0], qs["goal"][0]
    for simplify in (False, True):
        out = tmp_path / f"plan-{simplify}.json"
        args = ["plan-classical", "--scene", shelf_file, "--seed", 4, "--out", out,
                "--start", ",".join(map(repr, start.tolist())), "--goal", ",".join(map(repr, goal.tolist()))]
        cli(*(args + (["--simplify"] if simplify else [])))
        ours = ambient.rrt_connect(scene, start, goal, seed=4, simplify=simplify)
        np.testing.assert_array_equal(ours, np.array(read_json(out)["path"]))
    # Every motion of the path is free at the planners' spacing.
    assert all(scene.segment_is_free(a, b) for a, b in zip(ours[:-1], ours[1:]))


def test_arm_rrt_connect_has_the_generators_iteration_cap(cli, tmp_path):
    """On an arm, the default cap is D_q's (10^7), and the search counts iterations as
    the CLI does: one of D_q's own searches, replayed by `bench arm-iterations`, solves
    from Python with its default, fails one iteration short of the bench's count, and
    solves at it."""
    out = tmp_path / "it.json"
    # Slot 318 of D_q (seed 0) is one of the 0.4 % of searches that take over 10^6
    # iterations: the default of 10^6 shared with the maze would give up on it.
    cli("bench", "arm-iterations", "--only", 318, "--max-iterations", 10_000_000, "--out", out)
    (row,) = read_json(out)["rows"]
    assert row["solved"] and row["iterations"] > 1_000_000
    scene = ambient.ArmScene.default_shelf()
    start, goal, seed = np.array(row["start"]), np.array(row["goal"]), row["seed"]
    path = ambient.rrt_connect(scene, start, goal, seed=seed)
    np.testing.assert_array_equal(path[[0, -1]], np.stack([start, goal]))
    n = row["iterations"]
    with pytest.raises(ambient.AmbientError, match=f"no solution after {n - 1} iterations"):
        ambient.rrt_connect(scene, start, goal, seed=seed, max_iterations=n - 1)
    np.testing.assert_array_equal(
        ambient.rrt_connect(scene, start, goal, seed=seed, max_iterations=n), path)


def test_trajopt_gives_a_smooth_certified_arm_trajectory():
    scene = ambient.ArmScene.default_shelf()
    goal = scene.home.copy()
    goal[0] -= 0.5
    r = ambient.trajopt(scene, scene.home, goal, seed=1, waypoints=40)
    assert r["status"] == "solved"
    path = r["path"]
    assert path.shape == (40, 7)
    np.testing.assert_allclose(path[0], scene.home, atol=1e-9)
    np.testing.assert_allclose(path[-1], goal, atol=1e-9)
    dense = np.concatenate([np.linspace(a, b, 8) for a, b in zip(path[:-1], path[1:])])
    assert (scene.signed_distance(dense) > -1e-3).all()
    assert r["objective"] > 0 and r["control_points"].shape[1] == 7
    with pytest.raises(ValueError, match="trajopt config field `trajopt.nonsense`"):
        ambient.trajopt(scene, scene.home, goal, trajopt={"nonsense": 1})
    with pytest.raises(TypeError, match="ArmScene"):
        ambient.trajopt(ambient.Maze.default(), [0.5, 0.5], [4.5, 4.5])


def test_time_parameterization_is_the_slowest_joints_time():
    path = np.array([[0.0, 0.0], [1.0, 0.5], [1.0, 2.5]])
    v = np.array([0.5, 2.0])
    t = ambient.time_parameterize(path, v)
    expect = np.concatenate([[0], np.cumsum(np.max(np.abs(np.diff(path, axis=0)) / v, axis=1))])
    np.testing.assert_allclose(t, expect, rtol=1e-12)
    with pytest.raises(ValueError, match="v_max: -1 is not a positive"):
        ambient.time_parameterize(path, [-1.0, 1.0])


def test_bad_queries_and_configs_raise_clearly():
    maze = ambient.Maze.default()
    with pytest.raises(ValueError, match="goal = .* is inside a wall"):
        ambient.rrt(maze, [0.5, 0.5], [2.5, 0.05])
    with pytest.raises(ValueError, match=r"start\[1\] = NaN: not finite"):
        ambient.rrt_connect(maze, [0.5, np.nan], [4.5, 4.5])
    with pytest.raises(ValueError, match=r"start: shape \(3,\) but expected \(2,\)"):
        ambient.rrt(maze, [0.5, 0.5, 0.5], [4.5, 4.5])
    with pytest.raises(ValueError, match="RRT config field `rang`"):
        ambient.rrt(maze, [0.5, 0.5], [4.5, 4.5], rang=0.3)
    with pytest.raises(ValueError, match="time_limit = -1"):
        ambient.rrt(maze, [0.5, 0.5], [4.5, 4.5], time_limit=-1.0)
    with pytest.raises(ambient.AmbientError, match="no path: no solution after 10 iterations"):
        ambient.rrt(maze, [0.5, 0.5], [4.5, 4.5], max_iterations=10)
    with pytest.raises(TypeError, match="expected an ambient.Maze or ambient.ArmScene"):
        ambient.rrt("maze.json", [0.5, 0.5], [4.5, 4.5])
