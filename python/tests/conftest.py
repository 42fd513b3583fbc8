"""Shared fixtures: the ambient CLI the results are compared with, and small data
generated and trained once per session."""

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def cli_path() -> Path:
    """The `ambient` binary: $AMBIENT_BIN (set by `cargo xtask test`), else the one
    `cargo test` builds."""
    p = Path(os.environ.get("AMBIENT_BIN", REPO / "target" / "debug" / "ambient"))
    if not p.exists():
        pytest.fail(f"{p}: no ambient binary; run `cargo xtask test` (or set AMBIENT_BIN)")
    return p


def run_cli(*args, ok=True):
    out = subprocess.run(
        [str(cli_path()), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    if ok and out.returncode != 0:
        pytest.fail(f"ambient {' '.join(map(str, args))} failed:\n{out.stderr}")
    return out


@pytest.fixture(scope="session")
def cli():
    return run_cli


@pytest.fixture(scope="session")
def shelf_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scenes") / "shelf.json"
    run_cli("scene", "shelf", "--out", path)
    return path


@pytest.fixture(scope="session")
def maze_data(tmp_path_factory):
    """4 GCS + 40 native-RRT maze samples (the CLI test's tiny pair)."""
    out = tmp_path_factory.mktemp("maze") / "data"
    run_cli("generate", "maze", "--out", out, "--dp", 4, "--dq", 40, "--dq-planner", "native-rrt")
    return out


@pytest.fixture(scope="session")
def checkpoint(maze_data, tmp_path_factory):
    """A 6-step Ambient run on `maze_data`: tiny, but a real checkpoint."""
    d = tmp_path_factory.mktemp("run")
    cfg = d / "ambient.toml"
    cfg.write_text(
        f'out = "{d / "run"}"\n[data]\ndp = ["{maze_data / "dp"}"]\n'
        f'dq = [{{ dir = "{maze_data / "dq"}", sigma_tmin = 0.1 }}]\n'
        "[train]\nrecipe = { kind = \"ambient\", weighting = \"uniform\" }\nsteps = 6\nbatch_size = 8\n"
        "[train.model]\ndown_dims = [16, 32]\nstep_embed_dim = 16\n"
    )
    run_cli("train", "--config", cfg)
    return d / "run" / "checkpoint"


def read_json(path):
    return json.loads(Path(path).read_text())
