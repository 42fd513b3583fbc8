"""Paired comparison of two `ambient eval` outputs on the same held-out queries (SciPy).

usage: python paired_tests.py EVAL_DIR_A EVAL_DIR_B
Reads each folder's plans.safetensors (the selected candidate per query) and prints JSON:
- success: the queries only A solves, only B solves and both, with the exact McNemar
  test (two-sided binomial test of the discordant pairs, `scipy.stats.binomtest`);
- smoothness on the queries both solve: each one's median, how often A is the smoother,
  and the Wilcoxon signed-rank test (`scipy.stats.wilcoxon`).
The two evaluations must share their queries (same count, starts and goals).
"""

import json
import os
import sys

import numpy as np
from safetensors.numpy import load_file
from scipy.stats import binomtest, wilcoxon


def selected(folder):
    """(starts, goals, success, smoothness) of each query's selected candidate."""
    d = load_file(os.path.join(folder, "plans.safetensors"))
    sel = d["selected"].astype(np.int64)
    i = np.arange(len(sel))
    return d["starts"], d["goals"], d["success"][i, sel].astype(bool), d["smoothness"][i, sel]


def compare(a, b):
    """The paired figures of two `selected` tuples."""
    sa, ga, oka, ma = a
    sb, gb, okb, mb = b
    if sa.shape != sb.shape or not (np.array_equal(sa, sb) and np.array_equal(ga, gb)):
        raise ValueError("the two evaluations do not share their queries")
    only_a, only_b = int((oka & ~okb).sum()), int((~oka & okb).sum())
    out = {
        "queries": int(len(oka)),
        "success": {
            "a": int(oka.sum()),
            "b": int(okb.sum()),
            "only_a": only_a,
            "only_b": only_b,
            "both": int((oka & okb).sum()),
            "mcnemar_exact_p": (
                float(binomtest(only_b, only_a + only_b, 0.5).pvalue) if only_a + only_b else 1.0
            ),
        },
    }
    both = oka & okb
    x, y = ma[both].astype(np.float64), mb[both].astype(np.float64)
    smooth = {"queries": int(both.sum())}
    if both.sum() > 0:
        smooth.update(
            median_a=float(np.median(x)),
            median_b=float(np.median(y)),
            a_smoother=int((x < y).sum()),
        )
    if both.sum() > 0 and np.any(x != y):
        smooth["wilcoxon_p"] = float(wilcoxon(x, y).pvalue)
    out["smoothness_both_solve"] = smooth
    return out


def main():
    print(json.dumps(compare(selected(sys.argv[1]), selected(sys.argv[2]))))


if __name__ == "__main__":
    main()
