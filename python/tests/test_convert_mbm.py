"""`python/ambient_ref/convert_mbm.py` (MotionBenchMaker's MoveIt YAML as the problems
schema): on problems of the shipped `scenes/assets/mbm/panda_mbm.json.gz`, converted from
the same YAML by VAMP's tooling with VAMP's validity verdicts, it gives the same
obstacles, poses, queries and verdicts (`table_pick` 41 is the one VAMP marks invalid);
broken files are named errors."""

import gzip
import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import cli_path

HERE = Path(__file__).parent
REPO = HERE.parents[1]
sys.path.insert(0, str(HERE.parent / "ambient_ref"))
import convert_mbm  # noqa: E402

FIXTURE = HERE / "data" / "mbm_yaml"


def shipped(scenario, index):
    data = json.loads(gzip.decompress((REPO / "scenes/assets/mbm/panda_mbm.json.gz").read_bytes()))
    return next(p for p in data["problems"][scenario] if p["index"] == index)


def test_the_shipped_conversion_and_vamps_verdicts_are_reproduced(tmp_path):
    out = tmp_path / "p.json.gz"
    assert convert_mbm.main([str(FIXTURE), "--out", str(out), "--ambient-bin", str(cli_path())]) == 0
    got = json.loads(gzip.decompress(out.read_bytes()))
    assert got["joints"] == [f"panda_joint{i}" for i in range(1, 8)]
    assert sorted(got["problems"]) == ["box", "cage", "table_pick"]
    for scenario, index in [("cage", 1), ("table_pick", 41)]:
        (ours,) = got["problems"][scenario]
        ref = shipped(scenario, index)
        assert (ours["index"], ours["valid"]) == (index, ref["valid"])
        assert ours["start"] == ref["start"] and ours["goals"] == ref["goals"]
        for kind in ["box", "cylinder", "sphere"]:
            assert [o["name"] for o in ours[kind]] == [o["name"] for o in ref[kind]]
            for a, b in zip(ours[kind], ref[kind]):
                assert a["position"] == b["position"]
                for f in ["half_extents", "radius", "length"]:
                    assert a.get(f) == b.get(f)
                rot = lambda o, k: (Rotation.from_quat(o[k]) if k.endswith("xyzw") else Rotation.from_euler("xyz", o[k])).as_matrix()
                for k in ["orientation_quat_xyzw", "orientation_euler_xyz"]:
                    assert np.abs(rot(a, k) - rot(b, k)).max() < 1e-12
    assert shipped("table_pick", 41)["valid"] is False
    # The `box` scenario's cylinders are kept as cylinders; the loader makes them cuboids.
    (box,) = got["problems"]["box"]
    assert box["valid"] and len(box["cylinder"]) >= 1


def test_broken_files_are_named_errors(tmp_path):
    src = tmp_path / "p"
    shutil.copytree(FIXTURE, src)
    (src / "cage_panda" / "request0001.yaml").unlink()
    with pytest.raises(convert_mbm.ConvertError, match=r"cage_panda/request0001.yaml: missing"):
        convert_mbm.convert(src, None)
    with pytest.raises(convert_mbm.ConvertError, match=r"no scenario 'shelf'"):
        convert_mbm.convert(FIXTURE, ["shelf"])
    scene = src / "box_panda" / "scene0001.yaml"
    scene.write_text(scene.read_text().replace("type: cylinder", "type: cone", 1))
    with pytest.raises(convert_mbm.ConvertError, match=r"box_panda/scene0001.yaml: collision_objects\[\d+\]: primitive type 'cone'"):
        convert_mbm.convert(src, ["box"])
    out = tmp_path / "never.json"
    assert convert_mbm.main([str(src), "--scenarios", "box", "--out", str(out)]) == 1
    assert not out.exists()
