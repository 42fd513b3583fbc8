"""How a maze evaluation's failed plans fail: grazing a wall, or crossing it.

usage: python wall_crossings.py SCENE.json EVAL_DIR [EVAL_DIR ...]
SCENE.json is `ambient scene maze --out SCENE.json` (the scene the planner was evaluated
on); EVAL_DIR an `ambient eval --checkpoint` folder (plans.safetensors). For the selected
plan of every failed query, the segments between waypoints are sampled every 1/20 of
their length and checked against the unpadded walls (axis-aligned boxes). Printed per
folder: the success rate and, over failed plans, quantiles of how far along a wall's long
axis, from its nearest end, the plan's deepest entry lies (m). Cutting a corner enters a
wall near its end (a few cm); taking the wrong corridor crosses it far from both ends.
Walls are the scene's merged boxes, so a crossing near a junction reads as near an end.
"""

import json
import os
import sys

import numpy as np
from safetensors.numpy import load_file

SUBSTEPS = 20


def walls(scene_path):
    scene = json.load(open(scene_path))
    return [(np.array(w["center"]), np.array(w["half_extents"])) for w in scene["walls"]]


def distance_from_wall_end(plan, boxes):
    """Largest distance from a wall's nearest end, along its long axis, of any sampled
    point of `plan [H, 2]` inside that wall; 0 if none is inside."""
    s = np.linspace(0.0, 1.0, SUBSTEPS)[None, :, None]
    points = (plan[:-1, None] * (1 - s) + plan[1:, None] * s).reshape(-1, 2)
    best = 0.0
    for center, half in boxes:
        offset = np.abs(points - center)
        inside = (offset < half).all(axis=1)
        if inside.any():
            axis = int(np.argmax(half))
            best = max(best, float((half[axis] - offset[inside, axis]).max()))
    return best


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    boxes = walls(sys.argv[1])
    for folder in sys.argv[2:]:
        d = load_file(os.path.join(folder, "plans.safetensors"))
        chosen = d["selected"]
        plans = d["plans"][np.arange(len(chosen)), chosen]
        success = d["success"][np.arange(len(chosen)), chosen].astype(bool)
        depth = np.array([distance_from_wall_end(p, boxes) for p in plans[~success]])
        q = np.quantile(depth, [0.1, 0.25, 0.5, 0.75, 0.9]) if len(depth) else []
        print(
            json.dumps(
                {
                    "eval": folder,
                    "success_rate": float(success.mean()),
                    "failed": int((~success).sum()),
                    "from_wall_end_m_quantiles_10_25_50_75_90": [round(float(x), 3) for x in q],
                }
            )
        )


if __name__ == "__main__":
    main()
