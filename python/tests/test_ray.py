"""Scale-out on Ray (a local instance with 2 CPUs, loopback only): the shards are the
bytes a single-machine `ambient generate` writes, a killed driver resumes without
redoing finished shards, and a sweep run by run reports what `ambient sweep` does."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import read_json

ENV = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}


def ray_cli(*args, **kw):
    return subprocess.run(
        [sys.executable, "-m", "ambient.ray", *map(str, args)],
        capture_output=True, text=True, timeout=600, env=ENV, **kw,
    )


def assert_same_datasets(a: Path, b: Path):
    for name in ("dp", "dq"):
        files = sorted(p.name for p in (a / name).iterdir())
        assert files == sorted(p.name for p in (b / name).iterdir()), "same files, no entries left"
        for f in files:
            if f == "manifest.json":
                ma, mb = read_json(a / name / f), read_json(b / name / f)
                ma.pop("created"), mb.pop("created")
                assert ma == mb
            else:
                assert (a / name / f).read_bytes() == (b / name / f).read_bytes(), f"{name}/{f}"


def test_generation_on_ray_writes_the_clis_bytes(cli, tmp_path):
    common = ["--dp", 4, "--dq", 8, "--shard-size", 2, "--seed", 3]
    cli("generate", "shelf", "--out", tmp_path / "cli", *common)
    r = ray_cli("generate", "shelf", "--out", tmp_path / "ray", "--ray", "local", "--num-cpus", 2, *common)
    assert r.returncode == 0, r.stderr
    assert "ray/dq: 8/8 samples" in r.stderr, r.stderr
    assert_same_datasets(tmp_path / "cli", tmp_path / "ray")
    # Bad input: one clear line.
    r = ray_cli("generate", "shelf", "--out", tmp_path / "bad", "--shard-size", 0)
    assert r.returncode == 1 and "common.shard_size" in r.stderr, r.stderr


def kill_session(sid: int):
    """SIGKILLs every process of session `sid` (the driver and the Ray processes it
    started)."""
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[3]) == sid:
                os.kill(int(stat.parent.name), signal.SIGKILL)
        except (OSError, ValueError, IndexError):
            pass


def test_a_killed_driver_resumes_without_redoing_finished_shards(cli, tmp_path):
    # Maze D_p from Drake GCS in `python -m ambient._worker` processes: slow enough per
    # shard (one query each, one task at a time) to kill the driver in the middle.
    common = ["--dp", 8, "--dq", 2, "--dq-planner", "native-rrt", "--shard-size", 1, "--seed", 2]
    out = tmp_path / "ray"
    driver = subprocess.Popen(
        [sys.executable, "-m", "ambient.ray", "generate", "maze", "--out", str(out),
         "--num-cpus", "1", *map(str, common)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV, start_new_session=True,
    )
    manifest = out / "dp" / "manifest.json"
    listed = 0
    deadline = time.time() + 300
    while time.time() < deadline and listed < 2:
        time.sleep(0.02)
        try:
            listed = len(json.loads(manifest.read_text())["shards"])
        except (OSError, ValueError, KeyError):
            pass
    kill_session(driver.pid)
    driver.wait()
    m = read_json(manifest)
    assert 2 <= len(m["shards"]) < 8 and not m["complete"], "killed in the middle"
    kept = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in (out / "dp").glob("shard-*.safetensors")
            if p.name in {s["file"] for s in m["shards"]} or (out / "dp" / (p.name + ".entry.json")).exists()}
    assert len(kept) >= 2
    r = ray_cli("generate", "maze", "--out", out, "--num-cpus", 2, *common)
    assert r.returncode == 0, r.stderr
    for name, stamp in kept.items():
        p = out / "dp" / name
        assert (p.stat().st_ino, p.stat().st_mtime_ns) == stamp, f"{name} was generated again"
    cli("generate", "maze", "--out", tmp_path / "cli", *common)
    assert_same_datasets(tmp_path / "cli", out)


TINY_SWEEP = """out = "{out}"
checkpoint_every = 5
[data]
dp = 6
dq = 30
dq_planner = "native-rrt"
[eval]
queries = 6
best_of = 2
[grid]
cotrain_alpha = [0.1]
ambient_sigma_tmin = [0.1]
ablation_sigma_tmin = []
[train]
inpaint_endpoints = true
steps = 4
batch_size = 8
[train.model]
down_dims = [16, 32]
step_embed_dim = 16
"""


def test_a_sweep_on_ray_reports_what_ambient_sweep_does(cli, tmp_path):
    for name in ("cli", "ray"):
        (tmp_path / f"{name}.toml").write_text(TINY_SWEEP.format(out=tmp_path / name))
    cli("sweep", "--config", tmp_path / "cli.toml")
    r = ray_cli("sweep", "--config", tmp_path / "ray.toml", "--num-cpus", 2)
    assert r.returncode == 0, r.stderr
    a, b = read_json(tmp_path / "cli" / "results.json"), read_json(tmp_path / "ray" / "results.json")
    assert [x["name"] for x in a["runs"]] == [x["name"] for x in b["runs"]] == [
        "filter", "cotrain-alpha-0.1", "ambient-sigma-0.1"]
    for x, y in zip(a["runs"], b["runs"]):
        assert x["metrics"]["count"] == y["metrics"]["count"] == 6
        assert x["metrics"]["successes"] == y["metrics"]["successes"], x["name"]
        assert x["metrics"]["goal_error"]["mean"] == pytest.approx(y["metrics"]["goal_error"]["mean"], rel=1e-4)
    assert_same_datasets(tmp_path / "cli" / "data", tmp_path / "ray" / "data")
    assert (tmp_path / "ray" / "results.md").read_text().count("ambient-sigma-0.1") >= 1
    assert (tmp_path / "ray" / "pareto.svg").exists()
