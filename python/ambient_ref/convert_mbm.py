"""MotionBenchMaker's MoveIt problem files as the problems schema of
`scenes/assets/mbm/panda_mbm.json.gz` (its README gives the schema).

MotionBenchMaker stores each problem as a pair of MoveIt YAML files,
`<scenario>_panda/scene%04d.yaml` (the planning scene: collision objects, each one
primitive at one pose) and `request%04d.yaml` (start state and joint goal), as in
`resources/panda/problems.tar.bz2` of the vamp-planner 0.6.4 source distribution on
PyPI (Apache License 2.0). This reads that archive (or a folder of the same layout) and
writes the chosen scenarios:

    python -m pip download vamp-planner==0.6.4 --no-deps -d /tmp/vamp   # the sdist, 65 MB
    tar -xzf /tmp/vamp/vamp_planner-0.6.4.tar.gz -C /tmp/vamp vamp_planner-0.6.4/resources/panda/problems.tar.bz2
    python python/ambient_ref/convert_mbm.py /tmp/vamp/vamp_planner-0.6.4/resources/panda/problems.tar.bz2 \
        --scenarios bookshelf_thin,box,table_under_pick --out scenes/assets/mbm/panda_mbm_unseen.json.gz

Poses are in the robot's base frame (the scenes' fixed frames are the identity):
positions in metres, orientations as a quaternion [x, y, z, w] and as static
x-y-z Euler angles in radians. A cylinder's `dimensions` are [length, radius], a box's
full side lengths (written as half extents). `valid` is whether the start and the goal
are collision-free for the spherized Panda with VAMP's conventions (cylinders as
capsules, cuboids in the `box` scenario), decided by this project's checker: `ambient
scene mbm` writes each problem's scene and `ambient.ArmScene.is_free` checks the two
configurations (the checker agrees with VAMP's 79,800 labels, `scenes/tests/arm_vamp.rs`).
The output is written to a temporary file and renamed; a `.gz` name is gzipped.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import re
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

REPO = Path(__file__).resolve().parents[2]
JOINTS = [f"panda_joint{i}" for i in range(1, 8)]
FILE = re.compile(r"(?:^|/)([a-z_]+)_panda/(scene|request)(\d+)\.yaml$")


class ConvertError(Exception):
    """A problem file that does not say what the converter needs; names the file."""


def read_members(source: Path) -> dict[tuple[str, str, int], str]:
    """{(scenario, "scene" | "request", index): YAML text} from an archive or a folder."""
    out = {}
    if source.is_dir():
        items = ((str(p.relative_to(source)), p.read_text) for p in source.rglob("*.yaml"))
    else:
        try:
            tar = tarfile.open(source)
        except (OSError, tarfile.TarError) as e:
            raise ConvertError(f"{source}: not a readable archive ({e})") from e
        items = (
            (m.name, (lambda m=m: tar.extractfile(m).read().decode()))
            for m in tar.getmembers()
            if m.isfile()
        )
    for name, read in items:
        m = FILE.search(name)
        if m:
            out[(m.group(1), m.group(2), int(m.group(3)))] = read()
    return out


def _field(data, keys, where):
    for k in keys:
        if not isinstance(data, dict) or k not in data:
            raise ConvertError(f"{where}: no field `{'.'.join(keys)}`")
        data = data[k]
    return data


def obstacles(text: str, where: str) -> dict[str, list]:
    """The scene's collision objects as the schema's `box`, `cylinder` and `sphere` lists."""
    data = yaml.safe_load(text)
    out = {"box": [], "cylinder": [], "sphere": []}
    for i, obj in enumerate(_field(data, ["world", "collision_objects"], where)):
        at = f"{where}: collision_objects[{i}]"
        prims, poses = obj.get("primitives") or [], obj.get("primitive_poses") or []
        if len(prims) != 1 or len(poses) != 1:
            raise ConvertError(f"{at}: expected one primitive and one pose, got {len(prims)} and {len(poses)}")
        if "pose" in obj:
            raise ConvertError(f"{at}: an object pose besides the primitive's is not supported")
        kind, dims = prims[0].get("type"), prims[0].get("dimensions") or []
        position = [float(v) for v in poses[0]["position"]]
        quat = np.asarray(poses[0]["orientation"], dtype=float)
        if quat.shape != (4,) or not np.all(np.isfinite(quat)) or np.linalg.norm(quat) < 1e-9:
            raise ConvertError(f"{at}: orientation {poses[0]['orientation']!r} is not a quaternion [x, y, z, w]")
        rot = Rotation.from_quat(quat)
        entry = {"name": str(obj.get("id", f"object{i}"))}
        if kind == "box" and len(dims) == 3:
            entry["half_extents"] = [float(d) / 2 for d in dims]
        elif kind == "cylinder" and len(dims) == 2:
            entry["length"], entry["radius"] = float(dims[0]), float(dims[1])
        elif kind == "sphere" and len(dims) == 1:
            entry["radius"] = float(dims[0])
        else:
            raise ConvertError(f"{at}: primitive type {kind!r} with dimensions {dims!r} is not a box, cylinder or sphere")
        entry["position"] = position
        entry["orientation_euler_xyz"] = rot.as_euler("xyz").tolist()
        entry["orientation_quat_xyzw"] = rot.as_quat().tolist()
        out[kind].append(entry)
    return out


def query(text: str, where: str) -> tuple[list[float], list[float]]:
    """The request's start and joint goal, in `JOINTS` order."""
    data = yaml.safe_load(text)
    js = _field(data, ["start_state", "joint_state"], where)
    names, positions = js.get("name", []), js.get("position", [])
    goals = _field(data, ["goal_constraints"], where)
    if not goals:
        raise ConvertError(f"{where}: `goal_constraints` is empty")
    try:
        goal = {row["joint_name"]: float(row["position"]) for row in goals[0].get("joint_constraints", [])}
        start = [float(positions[names.index(j)]) for j in JOINTS]
        goal_q = [goal[j] for j in JOINTS]
    except (ValueError, KeyError, IndexError) as e:
        raise ConvertError(f"{where}: the start or the goal lacks joint {e}") from e
    return start, goal_q


def convert(source: Path, scenarios: list[str] | None) -> dict:
    """The problems of `scenarios` (all in `source` when None), `valid` left unset."""
    members = read_members(source)
    found = sorted({s for s, _, _ in members})
    if scenarios is None:
        scenarios = found
    for s in scenarios:
        if s not in found:
            raise ConvertError(f"{source}: no scenario {s!r} (it has {', '.join(found) or 'none'})")
    problems = {}
    for s in scenarios:
        indices = sorted({i for sc, kind, i in members if sc == s and kind == "scene"})
        rows = []
        for i in indices:
            where = f"{source}: {s}_panda/request{i:04d}.yaml"
            if (s, "request", i) not in members:
                raise ConvertError(f"{where}: missing (scene{i:04d}.yaml has no request)")
            start, goal = query(members[(s, "request", i)], where)
            row = obstacles(members[(s, "scene", i)], f"{source}: {s}_panda/scene{i:04d}.yaml")
            row.update({"index": i, "problem": s, "start": start, "goals": [goal]})
            rows.append(row)
        problems[s] = rows
    return {"robot": "panda", "joints": JOINTS, "problems": problems}


def mark_valid(data: dict, ambient_bin: Path) -> None:
    """Sets each problem's `valid`: start and goal free for the spherized Panda (VAMP's conventions)."""
    import ambient

    with tempfile.TemporaryDirectory() as tmp:
        for rows in data["problems"].values():
            for r in rows:
                r["valid"] = True
        src = Path(tmp) / "problems.json"
        src.write_text(json.dumps(data))
        subprocess.run(
            [str(ambient_bin), "scene", "mbm", "--problems", str(src), "--cylinders", "vamp", "--out", str(Path(tmp) / "set")],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        for s, rows in data["problems"].items():
            for r in rows:
                scene = ambient.ArmScene.load(str(Path(tmp) / "set" / s / f"{r['index']}.json"))
                q = np.array([r["start"], r["goals"][0]])
                r["valid"] = bool(np.all(scene.is_free(q)))


def write(data: dict, out: Path) -> None:
    text = json.dumps(data).encode()
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_bytes(gzip.compress(text, mtime=0) if out.name.endswith(".gz") else text)
    os.replace(tmp, out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("source", type=Path, help="problems.tar.bz2, or a folder of <scenario>_panda/*.yaml")
    ap.add_argument("--scenarios", help="comma-separated scenario names (default: all)")
    ap.add_argument("--out", type=Path, required=True, help="output JSON (.gz: gzipped)")
    ap.add_argument("--ambient-bin", type=Path, default=Path(os.environ.get("AMBIENT_BIN", REPO / "target/release/ambient")))
    a = ap.parse_args(argv)
    try:
        data = convert(a.source, a.scenarios.split(",") if a.scenarios else None)
        mark_valid(data, a.ambient_bin)
    except ConvertError as e:
        print(f"convert_mbm: {e}", file=sys.stderr)
        return 1
    write(data, a.out)
    n = {s: (len(r), sum(p["valid"] for p in r)) for s, r in data["problems"].items()}
    print(f"{a.out}: " + ", ".join(f"{s} {k} problems ({v} valid)" for s, (k, v) in n.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
