"""An independent reference for `ambient eval --spline-control-points K`: the plan's
least-squares clamped cubic B-spline with K control points and pinned ends, built from
SciPy's B-spline basis and solved as an equality-constrained least-squares problem
(its KKT system), not as the Rust code's closed form.

usage: python spline_projection.py RAW_EVAL_DIR PROJECTED_EVAL_DIR K
Prints JSON: the largest difference between each projected plan and this reference's
projection of the same raw plan (m or rad), the largest end displacement of the
projected plans, and their mean smoothness against the raw ones' (recomputed with
scipy.interpolate.CubicSpline, as recheck_eval.py does).
"""

import json
import sys

import numpy as np
from safetensors.numpy import load_file
from scipy.interpolate import BSpline, CubicSpline


def design(h, k):
    """B (h × k): the clamped uniform cubic basis at s = i / (h − 1)."""
    inner = np.linspace(0.0, 1.0, k - 2)
    knots = np.r_[[0.0] * 3, inner, [1.0] * 3]
    return BSpline.design_matrix(np.linspace(0.0, 1.0, h), knots, 3).toarray()


def project(plan, k):
    """argmin_c ||B c − plan||² subject to c_0 = plan[0], c_{k−1} = plan[−1], per joint."""
    h, dof = plan.shape
    b = design(h, k)
    # KKT: [2BᵀB Aᵀ; A 0] [c; λ] = [2Bᵀx; ends], A picks c_0 and c_{k−1}.
    a = np.zeros((2, k))
    a[0, 0] = a[1, -1] = 1.0
    kkt = np.block([[2 * b.T @ b, a.T], [a, np.zeros((2, 2))]])
    out = np.empty_like(plan)
    for j in range(dof):
        rhs = np.r_[2 * b.T @ plan[:, j], plan[0, j], plan[-1, j]]
        c = np.linalg.solve(kkt, rhs)[:k]
        out[:, j] = b @ c
    return out


def smoothness(plan):
    s = np.linspace(0.0, 1.0, len(plan))
    acc = CubicSpline(s, plan, bc_type="not-a-knot")(s, 2)
    return float(np.mean(np.sum(acc ** 2, axis=1)))


def main(raw_dir, projected_dir, k):
    raw = load_file(f"{raw_dir}/plans.safetensors")["plans"].astype(np.float64)
    got = load_file(f"{projected_dir}/plans.safetensors")["plans"].astype(np.float64)
    if raw.shape != got.shape:
        raise SystemExit(f"plans: shapes {raw.shape} and {got.shape} differ")
    h, dof = raw.shape[-2:]
    raw, got = raw.reshape(-1, h, dof), got.reshape(-1, h, dof)
    want = np.stack([project(p, k) for p in raw])
    print(json.dumps({
        "plans": len(raw),
        "max_difference": float(np.abs(got - want).max()),
        "max_end_displacement": float(max(np.abs(got[:, 0] - raw[:, 0]).max(),
                                          np.abs(got[:, -1] - raw[:, -1]).max())),
        "smoothness_raw": float(np.mean([smoothness(p) for p in raw])),
        "smoothness_projected": float(np.mean([smoothness(p) for p in got])),
    }))


if __name__ == "__main__":
    if len(sys.argv) != 4:
        raise SystemExit(__doc__)
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]))
