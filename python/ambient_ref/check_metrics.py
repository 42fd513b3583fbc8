"""Independent references for the eval crate's metrics (test-only).

Reads a JSON request {"horizon", "dof", "plans": [[H*dof floats]...], "intervals":
[[k, n]...]} and prints {"smoothness": [...], "intervals": [[lo, hi]...]}:
- smoothness from SciPy's CubicSpline (its default not-a-knot end condition) through the
  waypoints at t_k = k/(H-1), integrating the square of the spline's own piecewise-linear
  second derivative exactly from SciPy's polynomial coefficients;
- 95 % Clopper-Pearson intervals from scipy.stats.beta quantiles.
Usage: python check_metrics.py request.json
"""

import json
import sys

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.stats import beta


def smoothness(plan, horizon, dof, duration=1.0):
    y = np.asarray(plan, dtype=np.float64).reshape(horizon, dof)
    if horizon < 3:
        return 0.0
    t = np.linspace(0.0, duration, horizon)
    acc = CubicSpline(t, y, axis=0).derivative(2)
    # acc.c has shape [2, H-1, dof]: a(s) = c[0] * (s - t_i) + c[1] on interval i.
    slope, offset = acc.c[0], acc.c[1]
    h = np.diff(t)[:, None]
    integral = slope**2 * h**3 / 3.0 + slope * offset * h**2 + offset**2 * h
    return float(integral.sum() / (t[-1] - t[0]))


def clopper_pearson(k, n, confidence=0.95):
    a = 1.0 - confidence
    lo = 0.0 if k == 0 else beta.ppf(a / 2, k, n - k + 1)
    hi = 1.0 if k == n else beta.ppf(1 - a / 2, k + 1, n - k)
    return [float(lo), float(hi)]


def main():
    with open(sys.argv[1]) as f:
        req = json.load(f)
    out = {
        "smoothness": [smoothness(p, req["horizon"], req["dof"]) for p in req["plans"]],
        "intervals": [clopper_pearson(k, n) for k, n in req["intervals"]],
    }
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
