"""Dataset folders from Python: the samples equal safetensors' own reading of the
shards, the manifest equals its JSON."""

import numpy as np
import pytest
from safetensors.numpy import load_file

import ambient
from conftest import read_json


def test_dataset_samples_equal_the_shards(maze_data):
    ds = ambient.Dataset(maze_data / "dq")
    manifest = read_json(maze_data / "dq" / "manifest.json")
    assert ds.manifest == manifest
    shards = [load_file(maze_data / "dq" / s["file"]) for s in manifest["shards"]]
    plans = np.concatenate([s["plan"] for s in shards])
    assert len(ds) == len(plans) == manifest["counts"]["succeeded"]
    assert (ds.horizon, ds.dof) == plans.shape[1:]
    np.testing.assert_array_equal(ds.plans, plans)
    np.testing.assert_array_equal(ds.durations, np.concatenate([s["duration"] for s in shards]))
    qi = np.concatenate([s["query_index"] for s in shards])
    np.testing.assert_array_equal(ds.query_index, qi)
    np.testing.assert_array_equal(ds.starts, np.concatenate([s["start"] for s in shards]))
    np.testing.assert_array_equal(ds.goals, np.concatenate([s["goal"] for s in shards]))
    for i, sample in enumerate(ds):
        np.testing.assert_array_equal(sample["plan"], plans[i])
        np.testing.assert_array_equal(sample["start"], plans[i, 0])
        assert sample["query_index"] == qi[i]
    assert i == len(ds) - 1
    np.testing.assert_array_equal(ds[-1]["plan"], plans[-1])
    with pytest.raises(IndexError):
        ds[len(ds)]
    scene = ds.scene
    assert isinstance(scene, ambient.Maze) and scene.content_hash == manifest["scene"]["hash"]


def test_missing_or_damaged_datasets_raise(maze_data, tmp_path):
    with pytest.raises(ambient.AmbientError, match="manifest.json"):
        ambient.Dataset(tmp_path)
    import shutil

    copy = tmp_path / "dq"
    shutil.copytree(maze_data / "dq", copy)
    shard = copy / read_json(copy / "manifest.json")["shards"][0]["file"]
    shard.write_bytes(shard.read_bytes()[:-8] + b"\0" * 8)
    with pytest.raises(ambient.AmbientError, match=shard.name):
        ambient.Dataset(copy)


def test_a_generation_job_run_here_writes_the_clis_bytes(cli, tmp_path):
    cli("generate", "shelf", "--out", tmp_path / "cli", "--dp", 2, "--dq", 5, "--shard-size", 2, "--seed", 9)
    job = ambient.GenerationJob(
        "shelf", config={"dp": {"count": 2}, "dq": {"count": 5}, "common": {"shard_size": 2, "seed": 9}}
    )
    assert job.total_shards("dq") == 3 and job.config["common"]["seed"] == 9
    for name in ("dp", "dq"):
        m = job.run(tmp_path / "py", name)
        assert m["complete"] and m["counts"]["requested"] == (2 if name == "dp" else 5)
        for s in m["shards"]:
            assert (tmp_path / "py" / name / s["file"]).read_bytes() == (tmp_path / "cli" / name / s["file"]).read_bytes()
    # Shard by shard, out of order, recorded in order: the same bytes again.
    job.open(tmp_path / "parts", "dq")
    entries = {k: job.shard(tmp_path / "parts", "dq", k) for k in (2, 0, 1)}
    entries = [entries[k] for k in range(3)]
    m = job.record(tmp_path / "parts", "dq", entries)
    assert m["complete"] and m["shards"] == read_json(tmp_path / "cli" / "dq" / "manifest.json")["shards"]
    with pytest.raises(ambient.AmbientError, match="has 3 shards"):
        job.shard(tmp_path / "parts", "dq", 3)
    with pytest.raises(ValueError, match='dataset = "dz"'):
        job.total_shards("dz")
    with pytest.raises(ambient.AmbientError, match="seed"):
        ambient.GenerationJob("shelf", config={"common": {"seed": 10}}).run(tmp_path / "py", "dq")
    with pytest.raises(ValueError, match="arm datasets config field `dq.plan.planner`"):
        ambient.GenerationJob("shelf", config={"dq": {"plan": {"planner": "magic"}}})
