"""Paired comparison of two `ambient eval` outputs on the same held-out queries (SciPy).

usage: python paired_tests.py EVAL_A EVAL_B
       python paired_tests.py --export EVAL_DIR OUT.json
Reads each folder's plans.safetensors (the selected candidate per query), or an export of
one, and prints JSON:
- success: the queries only A solves, only B solves and both, with the exact McNemar
  test (two-sided binomial test of the discordant pairs, `scipy.stats.binomtest`);
- smoothness on the queries both solve: each one's median, how often A is the smoother,
  and the Wilcoxon signed-rank test (`scipy.stats.wilcoxon`).
The two evaluations must share their queries (same count, starts and goals).

`--export` writes what a comparison needs of one evaluation (each query's outcome and
smoothness, and a SHA-256 of its queries) to a small JSON file that can stand for the
folder later, after the folder itself is gone: docs/results keeps these for the runs
that later sessions compare against.
"""

import hashlib
import json
import os
import sys

import numpy as np
from safetensors.numpy import load_file
from scipy.stats import binomtest, wilcoxon


EXPORT_FORMAT = "ambient-paired-outcomes"


def queries_digest(starts, goals):
    """SHA-256 of the queries: shape, then the starts' and goals' float32 bytes."""
    h = hashlib.sha256()
    for a in (starts, goals):
        a = np.ascontiguousarray(a, dtype=np.float32)
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def selected(source):
    """(queries digest, success, smoothness) of each query's selected candidate, from an
    evaluation folder or an `export` of one."""
    source = str(source)
    if os.path.isfile(source):
        with open(source) as f:
            e = json.load(f)
        if e.get("format") != EXPORT_FORMAT:
            raise ValueError(f"{source}: format is {e.get('format')!r}, not {EXPORT_FORMAT!r}")
        return (
            e["queries_sha256"],
            np.array(e["success"], bool),
            np.array(e["smoothness"], np.float64),
        )
    d = load_file(os.path.join(source, "plans.safetensors"))
    sel = d["selected"].astype(np.int64)
    i = np.arange(len(sel))
    return (
        queries_digest(d["starts"], d["goals"]),
        d["success"][i, sel].astype(bool),
        d["smoothness"][i, sel].astype(np.float64),
    )


def export(folder, out):
    """Writes `folder`'s selected outcomes as a JSON file that `selected` reads back."""
    digest, ok, smooth = selected(folder)
    e = {
        "format": EXPORT_FORMAT,
        "source": str(folder),
        "queries": int(len(ok)),
        "queries_sha256": digest,
        "success": [int(v) for v in ok],
        # repr round-trips a float64 exactly; NaN (no smoothness) is written as null.
        "smoothness": [None if np.isnan(v) else float(v) for v in smooth],
    }
    tmp = out + ".tmp"
    with open(tmp, "w") as f:
        json.dump(e, f)
    os.replace(tmp, out)


def compare(a, b):
    """The paired figures of two `selected` tuples."""
    qa, oka, ma = a
    qb, okb, mb = b
    if len(oka) != len(okb) or qa != qb:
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
    if len(sys.argv) == 4 and sys.argv[1] == "--export":
        export(sys.argv[2], sys.argv[3])
        return
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    print(json.dumps(compare(selected(sys.argv[1]), selected(sys.argv[2]))))


if __name__ == "__main__":
    main()
