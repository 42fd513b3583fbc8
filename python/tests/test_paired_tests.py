"""`python/ambient_ref/paired_tests.py` (docs/RESULTS.md's paired comparisons) counts the
discordant queries from the selected candidates and tests them as McNemar's exact test
does; checked on evaluation folders written here with known outcomes."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from safetensors.numpy import save_file

HERE = os.path.dirname(__file__)
SCRIPT = os.path.join(HERE, "..", "ambient_ref", "paired_tests.py")
sys.path.insert(0, os.path.join(HERE, "..", "ambient_ref"))
import paired_tests  # noqa: E402


def write_eval(folder, success, smoothness, starts):
    """An eval folder whose selected candidate (index 1 of 2) has these outcomes."""
    q = len(success)
    ok = np.zeros((q, 2), np.uint8)
    ok[:, 1] = success
    sm = np.full((q, 2), 1e9, np.float64)
    sm[:, 1] = smoothness
    os.makedirs(folder)
    save_file(
        {
            "selected": np.ones(q, np.int64),
            "success": ok,
            "smoothness": sm,
            "starts": starts,
            "goals": starts + 1.0,
        },
        os.path.join(folder, "plans.safetensors"),
    )


def test_discordant_counts_and_exact_mcnemar(tmp_path):
    starts = np.arange(24, dtype=np.float32).reshape(12, 2)
    a = np.array([1] * 8 + [0] * 4)
    b = np.array([1] * 2 + [0] * 6 + [1] * 1 + [0] * 3)
    write_eval(tmp_path / "a", a, np.arange(12.0), starts)
    write_eval(tmp_path / "b", b, np.arange(12.0) + 0.5, starts)
    out = json.loads(
        subprocess.check_output([sys.executable, SCRIPT, str(tmp_path / "a"), str(tmp_path / "b")])
    )
    s = out["success"]
    assert (s["a"], s["b"], s["only_a"], s["only_b"], s["both"]) == (8, 3, 6, 1, 2)
    # Exact two-sided: 2 * P(X <= 1), X ~ Binomial(7, 1/2) = 2 * 8 / 128.
    assert s["mcnemar_exact_p"] == pytest.approx(16 / 128)
    # On the two queries both solve, A is the smoother on both.
    sm = out["smoothness_both_solve"]
    assert (sm["queries"], sm["a_smoother"]) == (2, 2)
    assert sm["median_a"] == pytest.approx(0.5) and sm["median_b"] == pytest.approx(1.0)


def test_evaluations_of_different_queries_are_refused(tmp_path):
    starts = np.zeros((3, 2), np.float32)
    write_eval(tmp_path / "a", np.ones(3), np.ones(3), starts)
    write_eval(tmp_path / "b", np.ones(3), np.ones(3), starts + 1.0)
    with pytest.raises(ValueError, match="share their queries"):
        paired_tests.compare(
            paired_tests.selected(tmp_path / "a"), paired_tests.selected(tmp_path / "b")
        )


def test_an_export_stands_for_its_folder(tmp_path):
    # The comparison against an export equals the comparison against the folder, and an
    # export of other queries is refused like the folder would be.
    starts = np.arange(24, dtype=np.float32).reshape(12, 2)
    a = np.array([1] * 8 + [0] * 4)
    b = np.array([1] * 2 + [0] * 6 + [1] * 1 + [0] * 3)
    write_eval(tmp_path / "a", a, np.arange(12.0) / 3.0, starts)
    write_eval(tmp_path / "b", b, np.arange(12.0) + 0.5, starts)
    write_eval(tmp_path / "c", b, np.arange(12.0), starts + 1.0)
    for name in "ac":
        subprocess.check_call(
            [sys.executable, SCRIPT, "--export", str(tmp_path / name), str(tmp_path / f"{name}.json")]
        )
    exported = json.loads((tmp_path / "a.json").read_text())
    assert exported["success"] == a.tolist() and exported["queries"] == 12
    by_folder = paired_tests.compare(
        paired_tests.selected(tmp_path / "a"), paired_tests.selected(tmp_path / "b")
    )
    by_export = json.loads(
        subprocess.check_output([sys.executable, SCRIPT, str(tmp_path / "a.json"), str(tmp_path / "b")])
    )
    assert by_export == json.loads(json.dumps(by_folder))
    with pytest.raises(ValueError, match="share their queries"):
        paired_tests.compare(
            paired_tests.selected(tmp_path / "c.json"), paired_tests.selected(tmp_path / "b")
        )
