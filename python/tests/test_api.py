"""The module's surface: stubs and docstrings cover every public name, and long
calls let other Python threads run."""

import ast
import threading
from pathlib import Path

import numpy as np

import ambient
from ambient import _ambient


def test_stubs_and_docstrings_cover_the_module():
    stub = ast.parse((Path(ambient.__file__).parent / "_ambient.pyi").read_text())
    stubbed = {n.name for n in stub.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    stubbed |= {t.id for n in stub.body if isinstance(n, ast.AnnAssign) for t in [n.target]}
    public = {n for n in dir(_ambient) if not n.startswith("_")} | {"__version__"}
    assert public - stubbed == set(), "missing from _ambient.pyi"
    assert {n for n in stubbed if not n.startswith("_")} - public == set(), "stubbed but absent"
    # The bridge worker entry is internal (`python -m ambient._worker`).
    assert set(ambient.__all__) == public - {"serve_bridge_worker"}
    for name in public - {"__version__"}:
        assert getattr(_ambient, name).__doc__, f"{name} has no docstring"
    for cls in (ambient.Maze, ambient.ArmScene, ambient.Dataset, ambient.DiffusionPlanner,
                ambient.GenerationJob, ambient.Sweep):
        for attr in dir(cls):
            if not attr.startswith("_"):
                assert getattr(cls, attr).__doc__, f"{cls.__name__}.{attr} has no docstring"


def test_batched_checks_release_the_gil():
    scene = ambient.ArmScene.default_shelf()
    q = np.random.default_rng(0).uniform(scene.lower, scene.upper, size=(400_000, 7))
    done = threading.Event()
    counted = 0

    def work():
        scene.signed_distance(q)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():
        counted += 1
    t.join()
    # Holding the GIL for the whole call would leave this thread a few iterations at
    # most (CPython only switches between bytecodes).
    assert counted > 10_000, counted
