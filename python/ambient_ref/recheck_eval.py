"""Rechecks an `ambient eval` output folder with SciPy (independent of the Rust code).

usage: python recheck_eval.py EVAL_DIR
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
"""

import json
import os
import sys

import numpy as np
from safetensors.numpy import load_file

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from check_metrics import smoothness  # noqa: E402


def main():
    d = load_file(os.path.join(sys.argv[1], "plans.safetensors"))
    with open(os.path.join(sys.argv[1], "eval.json")) as f:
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
    }
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
