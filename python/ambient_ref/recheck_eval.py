"""Rechecks an `ambient eval` output folder with SciPy (independent of the Rust code).

usage: python recheck_eval.py EVAL_DIR [--scene SCENE.json]
Reads EVAL_DIR/plans.safetensors and prints JSON with, for the selected plan of each
query: the number of successes (from the stored per-candidate flags), the mean smoothness
over successful plans recomputed with scipy.interpolate.CubicSpline, and the largest
distance of a selected plan's first/last waypoint from its query. Over every candidate:
whether each success flag equals "no colliding check and both ends within the report's
tolerances" (end errors recomputed here from the plans), and whether each selected index
follows the best-of-N rule (fewest colliding checks, then smallest maximum penetration,
then lowest smoothness, then the first).

An evaluation that fully checked only the candidates that could still win (`ambient eval
--pick-only`) stores a `certified` flag per candidate, and for the others their lower
bounds (colliding checks, penetration) with success 0. Success flags are then compared
on the certified candidates, and the rule holds when the selected candidate is the best
of the certified ones and every other candidate's bound already ranks after it.

Collisions are decided here too, without the Rust checker (`independent_*` in the
output), on the scene the evaluation names (the built-in maze or shelf scene file in
`scenes/assets/`, or `--scene`):
- the maze: every waypoint and every segment against the unpadded walls (axis-aligned
  boxes) and the bounds, exactly — a segment's depth inside a box is the lower envelope
  of four linear functions of its parameter, whose maximum lies at an end or where two
  of them cross — so each candidate's count of colliding checks must equal the stored
  one (checks with a positive depth within 1e-9 m of the threshold are edge cases, left
  out);
- the arm: Drake's signed distance (the venv's pydrake, a MultibodyPlant of the same
  spherized Panda and the scene's primitives, the SRDF's disabled pairs filtered) at
  every waypoint and every ARM_STEP rad of joint motion between, so each candidate's
  success must equal the stored one wherever the sampled penetration is not within
  ARM_EDGE of the threshold (sampling can miss depth between samples that the certified
  check finds).
"""

import json
import os
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from safetensors.numpy import load_file

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from check_metrics import smoothness  # noqa: E402


REPO = Path(__file__).resolve().parents[2]
BUILT_IN = {"maze": REPO / "scenes/assets/maze-seed0.json", "arm": REPO / "scenes/assets/shelf-seed0.json"}
# The arm's samples between waypoints: at most this much motion of any joint apart (rad).
ARM_STEP = 0.005
# Candidates whose sampled penetration lies this close to the threshold (m) are edge cases.
ARM_EDGE = 0.005
MAZE_EDGE = 1e-9


def scene_of(report, eval_dir, override):
    kind = report["scene"].get("kind", "maze")
    path = Path(override) if override else BUILT_IN[kind]
    scene = json.loads(path.read_text())
    if scene.get("name") != report["scene"]["name"]:
        sys.exit(f"{path}: scene {scene.get('name')!r}, but {eval_dir}/eval.json was evaluated on "
                 f"{report['scene']['name']!r}: pass --scene FILE")
    return kind, scene


def out_of_bounds(p, lower, upper):
    """Distance (m) of each point of p [M, 2] outside the bounds."""
    gap = np.maximum(np.maximum(lower - p, p - upper), 0.0)
    return np.sqrt((gap**2).sum(axis=1))


def maze_point_violation(p, walls, lower, upper):
    """Depth (m) of each point of p [M, 2] inside the deepest wall, or outside the bounds."""
    depth = np.zeros(len(p))
    for c, h in walls:
        depth = np.maximum(depth, (h - np.abs(p - c)).min(axis=1))
    return np.maximum(depth, out_of_bounds(p, lower, upper))


def maze_segment_violation(a, b, walls, lower, upper):
    """The largest violation along each segment a[i]-b[i] ([M, 2] each), exactly: inside
    a box the depth at a + t (b - a) is min over four lines alpha_k + beta_k t, whose
    maximum on [0, 1] is at t = 0, t = 1 or where two lines cross."""
    d = b - a
    depth = np.zeros(len(a))
    for c, h in walls:
        alpha = np.stack([h[0] - (a[:, 0] - c[0]), h[0] + (a[:, 0] - c[0]),
                          h[1] - (a[:, 1] - c[1]), h[1] + (a[:, 1] - c[1])], axis=1)
        beta = np.stack([-d[:, 0], d[:, 0], -d[:, 1], d[:, 1]], axis=1)
        ts = [np.zeros(len(a)), np.ones(len(a))]
        for j in range(4):
            for k in range(j + 1, 4):
                den = beta[:, j] - beta[:, k]
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = np.where(den != 0, (alpha[:, k] - alpha[:, j]) / den, 0.0)
                ts.append(np.clip(t, 0.0, 1.0))
        for t in ts:
            depth = np.maximum(depth, (alpha + beta * t[:, None]).min(axis=1))
    oob = np.maximum(out_of_bounds(a, lower, upper), out_of_bounds(b, lower, upper))
    return np.maximum(depth, oob)


def maze_verdicts(plans, lengths, scene, threshold):
    """Colliding checks per candidate ([Q, N]) and whether any check is an edge case."""
    walls = [(np.array(w["center"], float), np.array(w["half_extents"], float)) for w in scene["walls"]]
    lower, upper = np.array(scene["bounds"]["lower"], float), np.array(scene["bounds"]["upper"], float)
    q, n = plans.shape[:2]
    colliding = np.zeros((q, n), dtype=np.int64)
    edge = np.zeros((q, n), dtype=bool)
    for i in range(q):
        for j in range(n):
            p = plans[i, j, : lengths[i, j]].astype(np.float64)
            v = np.concatenate([maze_point_violation(p, walls, lower, upper),
                                maze_segment_violation(p[:-1], p[1:], walls, lower, upper)])
            colliding[i, j] = int((v > threshold).sum())
            # A clamped 0 is free space (or touching), decided exactly; a depth within
            # MAZE_EDGE of the threshold is rounding's to decide.
            edge[i, j] = bool(((v > 0) & (np.abs(v - threshold) <= MAZE_EDGE)).any())
    return colliding, edge


def drake_arm(scene):
    sys.path.insert(0, str(REPO / "python"))
    from ambient_bridge.arm_drake import DrakeArm

    urdf = (REPO / "scenes/assets/panda/panda_spherized.urdf").read_text()
    srdf = ET.parse(REPO / "scenes/assets/panda/panda.srdf").getroot()
    disabled = [(e.get("link1"), e.get("link2")) for e in srdf.iter("disable_collisions")]
    base = (scene["robot"]["base"]["position"], scene["robot"]["base"]["quat_xyzw"])
    obstacles = [(o["name"], o["shape"], o["pose"]["position"], o["pose"]["quat_xyzw"])
                 for o in scene["obstacles"]]
    return DrakeArm(urdf, disabled, base, obstacles, "panda_grasptarget")


def arm_penetration(arm, plan, threshold):
    """Deepest penetration (m, >= 0) Drake finds at the waypoints of plan [L, 7] and every
    ARM_STEP rad of joint motion between them."""
    deepest = 0.0
    for k in range(len(plan)):
        qs = [plan[k]]
        if k + 1 < len(plan):
            steps = max(1, int(np.ceil(np.abs(plan[k + 1] - plan[k]).max() / ARM_STEP)))
            qs = [plan[k] + (plan[k + 1] - plan[k]) * (s / steps) for s in range(steps)]
        for q in qs:
            sd, _ = arm.signed_distance(q, threshold + ARM_EDGE + 0.01)
            deepest = max(deepest, -sd)
    return deepest


def arm_verdicts(plans, lengths, certified, scene, threshold):
    """Sampled penetration per certified candidate ([Q, N], NaN where not certified)."""
    arm = drake_arm(scene)
    q, n = plans.shape[:2]
    pen = np.full((q, n), np.nan)
    for i in range(q):
        for j in range(n):
            if certified[i, j]:
                pen[i, j] = arm_penetration(arm, plans[i, j, : lengths[i, j]].astype(np.float64), threshold)
    return pen


def main():
    args = sys.argv[1:]
    override = None
    if "--scene" in args:
        k = args.index("--scene")
        override = args[k + 1]
        del args[k : k + 2]
    eval_dir = args[0]
    d = load_file(os.path.join(eval_dir, "plans.safetensors"))
    with open(os.path.join(eval_dir, "eval.json")) as f:
        report = json.load(f)
    plans, sel, ok = d["plans"], d["selected"], d["success"]
    q, n, h, dof = plans.shape
    # Closed-loop rollouts differ in length (padded with their last position) and are
    # timed at the policy's period; full plans are at normalised duration 1 s.
    lengths = d.get("lengths", np.full((q, n), h))[np.arange(q), sel]
    rollout = report.get("rollout")
    chosen = [plans[i, sel[i], : lengths[i]] for i in range(q)]
    chosen_ok = ok[np.arange(q), sel].astype(bool)
    values = np.array(
        [
            smoothness(p.reshape(-1), len(p), dof, (len(p) - 1) * rollout["dt"] if rollout else 1.0)
            for p in chosen
        ]
    )
    stored = d["smoothness"][np.arange(q), sel]
    crit = report["config"]["criteria"]
    all_lengths = d.get("lengths", np.full((q, n), h))
    first = plans[:, :, 0, :]
    last = plans[np.arange(q)[:, None], np.arange(n)[None, :], all_lengths - 1, :]
    start_err = np.linalg.norm(first - d["starts"][:, None, :], axis=2)
    goal_err = np.linalg.norm(last - d["goals"][:, None, :], axis=2)
    colliding = d["colliding_checks"]
    expected_ok = (colliding == 0) & (start_err <= crit["start_tolerance"] + 1e-6) & (goal_err <= crit["goal_tolerance"] + 1e-6)
    # Ends within 1e-6 of a tolerance are float32 rounding, not a disagreement.
    edge = (np.abs(start_err - crit["start_tolerance"]) < 1e-6) | (np.abs(goal_err - crit["goal_tolerance"]) < 1e-6)
    certified = d["certified"].astype(bool) if "certified" in d else np.ones((q, n), dtype=bool)
    flags_agree = bool((((expected_ok == ok.astype(bool)) | edge) | ~certified).all())
    rule = bool(certified[np.arange(q), sel].all())
    if "max_penetration" in d:
        for i in range(q):
            keys = [(int(colliding[i, j]), float(d["max_penetration"][i, j]), float(d["smoothness"][i, j]), j) for j in range(n)]
            # Certified: exact keys; the others: lower bounds, which must rank after the pick.
            rule &= min(keys)[3] == int(sel[i])
    # Collisions decided here, not by the Rust checker.
    kind, scene = scene_of(report, eval_dir, override)
    ends_ok = (start_err <= crit["start_tolerance"] + 1e-6) & (goal_err <= crit["goal_tolerance"] + 1e-6)
    threshold = crit["penetration_threshold"]
    if kind == "maze":
        ind_colliding, ind_edge = maze_verdicts(plans, all_lengths, scene, threshold)
        counts_agree = bool(((ind_colliding == colliding) | ind_edge | ~certified).all())
        ind_ok = (ind_colliding == 0) & ends_ok
        method = "exact segment-box envelope against the unpadded walls and the bounds"
    else:
        pen = arm_verdicts(plans, all_lengths, certified, scene, threshold)
        ind_edge = np.abs(np.nan_to_num(pen, nan=1e9) - threshold) <= ARM_EDGE
        counts_agree = None
        ind_ok = (np.nan_to_num(pen, nan=1e9) <= threshold) & ends_ok
        method = f"Drake signed distance every {ARM_STEP} rad of joint motion"
    compared = certified & ~ind_edge & ~edge
    disagree = compared & (ind_ok != ok.astype(bool))
    out = {
        "queries": int(q),
        "candidates": int(n),
        "successes": int(chosen_ok.sum()),
        "smoothness_successful": float(values[chosen_ok].mean()) if chosen_ok.any() else None,
        "max_rel_diff_stored_smoothness": float(np.max(np.abs(values - stored) / np.maximum(np.abs(values), 1e-12))),
        "max_start_error": float(np.linalg.norm(np.array([p[0] for p in chosen]) - d["starts"], axis=1).max()),
        "max_goal_error": float(np.linalg.norm(np.array([p[-1] for p in chosen]) - d["goals"], axis=1).max()),
        "max_length": int(lengths.max()),
        "selected_in_range": bool(((sel >= 0) & (sel < n)).all()),
        "success_flags_agree": flags_agree,
        "certified": int(certified.sum()),
        "selection_follows_rule": bool(rule),
        "independent_collision": method,
        "independent_compared": int(compared.sum()),
        "independent_edge_cases": int((certified & (ind_edge | edge)).sum()),
        "independent_disagreements": int(disagree.sum()),
        "independent_success_agree": bool(not disagree.any()),
        "independent_colliding_checks_agree": counts_agree,
        "independent_successes": int((ind_ok[np.arange(q), sel] & certified[np.arange(q), sel]).sum()),
    }
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
