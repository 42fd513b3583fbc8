"""Scenes, kinematics and collision checks: against the CLI, closed forms and
numpy, and the errors bad arrays raise."""

import gzip
import json

import numpy as np
import pytest

import ambient
from conftest import read_json


def box_sdf(p, lo, hi):
    """Signed distance of points p (N, 2) to the axis-aligned box [lo, hi]."""
    c, h = (lo + hi) / 2, (hi - lo) / 2
    d = np.abs(p - c) - h
    outside = np.linalg.norm(np.maximum(d, 0), axis=1)
    inside = np.minimum(d.max(axis=1), 0)
    return outside + inside


def test_maze_matches_the_cli_scene_file(cli, tmp_path):
    f = tmp_path / "maze3.json"
    cli("scene", "maze", "--seed", 3, "--out", f)
    loaded = ambient.Maze.load(f)
    generated = ambient.Maze.generate(seed=3)
    assert loaded.content_hash == generated.content_hash
    assert json.loads(generated.to_json()) == read_json(f)
    assert ambient.Maze.generate(seed=4).content_hash != generated.content_hash
    assert isinstance(ambient.load_scene(f), ambient.Maze)


def test_maze_distances_and_free_space_match_box_geometry():
    maze = ambient.Maze.default()
    rng = np.random.default_rng(0)
    (lo, hi) = map(np.array, maze.bounds)
    p = rng.uniform(lo, hi, size=(2000, 2))
    walls = maze.walls
    sdf = np.min([box_sdf(p, w[0], w[1]) for w in walls], axis=0)
    np.testing.assert_allclose(maze.signed_distance(p), sdf, atol=1e-12)
    # Free: inside the bounds and farther than the padding from every wall, in the
    # L∞ sense of the padded boxes.
    pad = maze.padding
    inside_padded = np.any(
        [np.all((p > w[0] - pad) & (p < w[1] + pad), axis=1) for w in walls], axis=0
    )
    free = maze.is_free(p)
    clear = np.abs(np.min([box_sdf(p, w[0] - pad, w[1] + pad) for w in walls], axis=0)) > 1e-9
    np.testing.assert_array_equal(free[clear], ~inside_padded[clear])


def test_maze_queries_are_free_and_deterministic():
    maze = ambient.Maze.default()
    s, g = maze.sample_queries(50, seed=7)
    assert s.shape == g.shape == (50, 2)
    assert maze.is_free(s).all() and maze.is_free(g).all()
    assert np.all(np.linalg.norm(s - g, axis=1) >= 1.0)
    s2, _ = maze.sample_queries(50, seed=7)
    np.testing.assert_array_equal(s, s2)


def test_arm_checks_equal_the_cli_collide(cli, shelf_file, tmp_path):
    scene = ambient.ArmScene.load(shelf_file)
    assert scene.content_hash == ambient.ArmScene.default_shelf().content_hash
    rng = np.random.default_rng(1)
    q = rng.uniform(scene.lower, scene.upper, size=(40, 7))
    cfg = tmp_path / "configs.json"
    cfg.write_text(json.dumps(q.tolist()))
    out = tmp_path / "collide.json"
    cli("collide", "--scene", shelf_file, "--configs", cfg, "--out", out)
    ref = read_json(out)
    free, dist = np.array(ref["free"]), np.array(ref["signed_distance"])
    np.testing.assert_array_equal(scene.signed_distance(q), dist)
    # is_free is the planners' batched f32 check: the CLI keeps the exact answer
    # within 0.1 mm of contact, where the two may differ.
    clear = np.abs(dist) >= 1e-4
    np.testing.assert_array_equal(scene.is_free(q)[clear], free[clear])
    assert 0 < free.sum() < len(free), "a mix of free and colliding configurations"


def test_arm_batches_equal_rows_and_fk_is_consistent():
    scene = ambient.ArmScene.default_shelf()
    rng = np.random.default_rng(2)
    q = rng.uniform(scene.lower, scene.upper, size=(300, 7))
    batch = scene.signed_distance(q)
    rows = np.array([scene.signed_distance(x)[0] for x in q[:20]])
    np.testing.assert_array_equal(batch[:20], rows)
    clear = np.abs(batch) >= 1e-4
    np.testing.assert_array_equal(scene.is_free(q)[clear], batch[clear] >= 0)
    frames = scene.fk(q)
    assert frames.shape == (300, len(scene.link_names), 4, 4)
    # Rotations are orthonormal, the last row is [0, 0, 0, 1].
    r = frames[..., :3, :3]
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
    np.testing.assert_array_equal(frames[..., 3, :], np.broadcast_to([0, 0, 0, 1.0], frames[..., 3, :].shape))
    # Each sphere is rigidly attached: its distance to its link's origin does not
    # depend on q.
    centers = scene.sphere_centers(q)
    links = scene.sphere_links
    origin = frames[:, links][..., :3, 3]
    reach = np.linalg.norm(centers - origin, axis=-1)
    np.testing.assert_allclose(reach, np.broadcast_to(reach[0], reach.shape), atol=1e-12)
    # A NaN row is neither free nor given a distance.
    bad = q[:2].copy()
    bad[1, 3] = np.nan
    assert scene.is_free(bad).tolist() == [bool(scene.is_free(q[0])[0]), False]
    assert np.isnan(scene.signed_distance(bad)[1])


def test_arm_queries_file_equals_the_cli(cli, shelf_file, tmp_path):
    scene = ambient.ArmScene.load(shelf_file)
    ours = tmp_path / "ours.json"
    qs = scene.sample_queries(3, seed=5, out=ours)
    theirs = tmp_path / "cli.json"
    cli("queries", "--scene", shelf_file, "--n", 3, "--seed", 5, "--out", theirs)
    assert ours.read_bytes() == theirs.read_bytes()
    back = scene.load_queries(theirs)
    np.testing.assert_array_equal(back["start"], qs["start"])
    assert (scene.signed_distance(qs["start"]) >= scene.clearance).all()
    assert set(qs["start_class"]) <= {"shelf_cavity", "bin_interior", "object_top", "free_space"}


def test_ik_reaches_its_targets_with_clearance():
    scene = ambient.ArmScene.default_shelf()
    r = scene.sample_ik("shelf_cavity", 6, seed=3)
    assert r["found"].sum() >= 3
    q = r["q"][r["found"]]
    ee = scene.end_effector(q)
    err = np.linalg.norm(ee - r["target"][r["found"]], axis=1)
    assert (err <= 1e-3 + 1e-12).all()
    np.testing.assert_allclose(err, r["position_error"][r["found"]], atol=1e-12)
    assert (scene.signed_distance(q) >= scene.clearance).all()
    assert ((q >= scene.lower) & (q <= scene.upper)).all()
    with pytest.raises(ValueError, match='target_class = "attic"'):
        scene.sample_ik("attic", 1)
    with pytest.raises(ValueError, match="ik config field `restarts`"):
        scene.sample_ik("free_space", 1, restarts="many")


def test_bad_arrays_raise_clear_errors():
    scene = ambient.ArmScene.default_shelf()
    with pytest.raises(ValueError, match=r"q: shape \(3, 6\) but expected \(N, 7\)"):
        scene.is_free(np.zeros((3, 6)))
    with pytest.raises(TypeError, match="q: dtype <U1 is not a real number type"):
        scene.fk(np.array(list("abcdefg")))
    with pytest.raises(TypeError, match="complex"):
        scene.signed_distance(np.zeros(7, dtype=complex))
    # float32 and integer arrays are read as float64.
    np.testing.assert_array_equal(
        scene.signed_distance(scene.home.astype(np.float32)),
        scene.signed_distance(scene.home.astype(np.float32).astype(np.float64)),
    )
    maze = ambient.Maze.default()
    with pytest.raises(ValueError, match="points: shape"):
        maze.is_free(np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"goal.*inside"):
        maze.check_query([2.5, 0.0], "goal")
    with pytest.raises(ValueError, match="panda_joint4"):
        q = scene.home.copy()
        q[3] = 1.0
        scene.check_query(q, "start")


def test_bad_files_raise_ambient_errors(tmp_path):
    with pytest.raises(ambient.AmbientError, match="nowhere.json"):
        ambient.Maze.load(tmp_path / "nowhere.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "ambient-scene/arm", "robot": 3}')
    with pytest.raises(ambient.AmbientError, match="bad.json"):
        ambient.ArmScene.load(bad)
    with pytest.raises(ValueError, match="maze config field `rows`"):
        ambient.Maze.generate(rows=-1)


def test_generated_shelves_and_saved_scenes_equal_the_cli(cli, tmp_path):
    f = tmp_path / "shelf4.json"
    cli("scene", "shelf", "--seed", 4, "--out", f)
    ours = ambient.ArmScene.generate_shelf(seed=4)
    assert ours.content_hash == ambient.ArmScene.load(f).content_hash
    assert ours.content_hash != ambient.ArmScene.default_shelf().content_hash
    ours.save(tmp_path / "again.json")
    assert ambient.ArmScene.load(tmp_path / "again.json").content_hash == ours.content_hash
    assert isinstance(ambient.load_scene(f), ambient.ArmScene)
    maze = ambient.Maze.generate(seed=5, extra_openings=0)
    maze.save(tmp_path / "m.json")
    assert ambient.Maze.load(tmp_path / "m.json").to_json() == maze.to_json()
    assert ours.dof == len(ours.joint_names) == len(ours.velocity_limits) == 7
    assert len(ours.sphere_radii) == len(ours.sphere_links) == ours.sphere_centers(ours.home).shape[1]
    assert (ours.velocity_limits > 0).all() and (ours.sphere_radii > 0).all()
    with pytest.raises(ValueError, match="shelf config field `levels`"):
        ambient.ArmScene.generate_shelf(levels="three")


def test_mbm_scenes_agree_with_vamps_labels(cli, tmp_path):
    """MotionBenchMaker scenes imported by the CLI, loaded here: the batched check
    agrees with VAMP's own collision labels (an oracle no one here wrote)."""
    from conftest import REPO

    assets = REPO / "scenes" / "assets" / "mbm"
    cli("scene", "mbm", "--problems", assets / "panda_mbm.json.gz", "--cylinders", "vamp", "--out", tmp_path)
    with gzip.open(assets / "panda_mbm_vamp_truth.json.gz", "rt") as f:
        truth = json.load(f)["problems"]
    checked = 0
    for scenario in ("bookshelf_small", "cage", "table_pick"):
        for problem in truth[scenario][:3]:
            scene = ambient.ArmScene.load(tmp_path / scenario / f"{problem['index']}.json")
            q = np.array(problem["configs"])
            free = np.array(problem["free"])
            d = scene.signed_distance(q)
            clear = np.abs(d) >= 1e-4
            np.testing.assert_array_equal(scene.is_free(q)[clear], free[clear])
            checked += int(clear.sum())
    assert checked > 500
