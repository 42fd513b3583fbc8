"""Oracle for the viewer's protocol: our msgpack commands against meshcat-python's.

Usage: python meshcat_protocol.py DIR

DIR holds `<case>.msgpack` files written by `viewer/tests/protocol.rs`, `cases.json` with
the inputs, and `animation.json` with an arm plan's link frames. Each case is rebuilt
with meshcat-python's own classes (`meshcat.commands`, `meshcat.geometry`,
`meshcat.animation`), lowered, and compared to our bytes decoded with `umsgpack` (the
decoder meshcat-python ships with). Ids are compared by role (which geometry and
material an object names), floats to 1e-9, quaternions up to sign, and meshcat-python's
deprecated mesh type `_meshfile` is read as `_meshfile_geometry`, as the browser does.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
import umsgpack
from meshcat import animation as anim
from meshcat import commands as mc
from meshcat import geometry as g
from meshcat.path import Path as MPath


def mpath(text):
    return MPath(tuple(p for p in text.split("/") if p))


def normalise(value, ids):
    """Replaces uuids by their order of appearance; tuples by lists."""
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if k in ("uuid", "geometry", "material") and isinstance(v, str):
                out[k] = ids.setdefault(v, "id%d" % len(ids))
            elif k == "type" and v == "_meshfile":
                out[k] = "_meshfile_geometry"
            else:
                out[k] = normalise(v, ids)
        return out
    if isinstance(value, (list, tuple)):
        return [normalise(v, ids) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def equal(a, b, where, quaternion=False):
    """Recursive comparison; returns a list of differences."""
    if isinstance(a, dict) and isinstance(b, dict):
        diffs = []
        if set(a) != set(b):
            diffs.append("%s: keys %s vs %s" % (where, sorted(a), sorted(b)))
        for k in set(a) & set(b):
            q = quaternion or (k == "keys" and a.get("type") == "quaternion")
            diffs += equal(a[k], b[k], where + "." + str(k), q)
        return diffs
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return ["%s: length %d vs %d" % (where, len(a), len(b))]
        if quaternion and len(a) == 4 and all(isinstance(x, (int, float)) for x in a + b):
            same = all(math.isclose(x, y, abs_tol=1e-9) for x, y in zip(a, b))
            flipped = all(math.isclose(x, -y, abs_tol=1e-9) for x, y in zip(a, b))
            return [] if same or flipped else ["%s: quaternion %s vs %s" % (where, a, b)]
        diffs = []
        for i, (x, y) in enumerate(zip(a, b)):
            diffs += equal(x, y, "%s[%d]" % (where, i), quaternion)
        return diffs
    if isinstance(a, bool) or isinstance(b, bool):
        return [] if a is b else ["%s: %r vs %r" % (where, a, b)]
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return [] if math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9) else ["%s: %r vs %r" % (where, a, b)]
    if isinstance(a, umsgpack.Ext) and isinstance(b, umsgpack.Ext):
        return [] if (a.type, a.data) == (b.type, b.data) else ["%s: ext %d/%d bytes differ" % (where, a.type, b.type)]
    return [] if a == b else ["%s: %r vs %r" % (where, a, b)]


def expected(case, inputs, anim_frames):
    pts = np.array(inputs["points"], dtype=np.float32).T
    if case == "box":
        return mc.SetObject(g.Box([1.0, 2.0, 3.0]), g.MeshPhongMaterial(color=0xFF0000), mpath("/a/box"))
    if case == "sphere":
        return mc.SetObject(g.Sphere(0.25), g.MeshPhongMaterial(color=0x00FF00, opacity=0.5), mpath("/a/sphere"))
    if case == "cylinder":
        return mc.SetObject(g.Cylinder(0.4, radius=0.1), g.MeshPhongMaterial(color=0x0000FF), mpath("/a/cylinder"))
    if case == "obj_mesh":
        return mc.SetObject(g.MeshGeometry(inputs["obj"], "obj"), g.MeshPhongMaterial(color=0x808080), mpath("/a/obj"))
    if case == "triangles":
        t = inputs["triangles"]
        geom = g.TriangularMeshGeometry(np.array(t["positions"]), np.array(t["faces"]))
        lowered = geom.lower

        def with_normals(object_data):
            data = lowered(object_data)
            data["data"]["attributes"]["normal"] = g.pack_numpy_array(np.array(t["normals"], dtype=np.float32).T)
            return data

        geom.lower = with_normals
        return mc.SetObject(geom, g.MeshPhongMaterial(color=0x5050E0), mpath("/a/triangles"))
    if case == "line":
        return mc.SetObject(g.Line(g.PointsGeometry(pts), g.LineBasicMaterial(color=0x12A33A)), path=mpath("/a/line"))
    if case == "points":
        colors = np.array(inputs["colors"], dtype=np.float32).T
        return mc.SetObject(g.Points(g.PointsGeometry(pts, colors), g.PointsMaterial(size=0.01)), path=mpath("/a/points"))
    if case == "transform":
        return mc.SetTransform(np.array(inputs["transform"]), mpath("/a/box"))
    if case == "visible":
        return mc.SetProperty("visible", False, mpath("/a/box"))
    if case == "color":
        return mc.SetProperty("color", [1.0, 0.5, 0.0, 1.0], mpath("/a/box"))
    if case == "delete":
        return mc.Delete(mpath("/a"))
    if case == "animation":
        a = anim.Animation(default_framerate=anim_frames["fps"])
        for path, keys in anim_frames["paths"].items():
            for k in keys:
                frame = anim.AnimationFrameVisualizer(a, mpath(path), k["frame"])
                frame.set_transform(np.array(k["matrix"]))
        return mc.SetAnimation(a, play=True, repetitions=1)
    raise KeyError(case)


def main():
    root = Path(sys.argv[1])
    inputs = json.loads((root / "cases.json").read_text())
    anim_frames = json.loads((root / "animation.json").read_text())
    files = sorted(root.glob("*.msgpack"))
    failures = []
    for f in files:
        ours = normalise(umsgpack.unpackb(f.read_bytes()), {})
        # meshcat-python's classes lower to dicts; round-trip through its own packer.
        theirs = normalise(umsgpack.unpackb(umsgpack.packb(expected(f.stem, inputs, anim_frames).lower())), {})
        for cmd in (ours, theirs):
            # One clip per path: their order carries no meaning.
            if cmd.get("type") == "set_animation":
                cmd["animations"].sort(key=lambda a: a["path"])
        diffs = equal(ours, theirs, f.stem)
        if diffs:
            failures.append((f.stem, diffs[:5]))
    print("%d of %d commands equal" % (len(files) - len(failures), len(files)))
    for name, diffs in failures:
        print("DIFF %s:\n  %s" % (name, "\n  ".join(diffs)))
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
