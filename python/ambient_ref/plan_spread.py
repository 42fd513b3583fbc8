"""How far apart a planner's candidate plans for one query are: the diversity best of N draws on.

usage: python plan_spread.py --queries-from EVAL_DIR [--queries 20] [--n 100] [--out JSON] CHECKPOINT...

For each of the first `--queries` queries of an evaluation (`EVAL_DIR/plans.safetensors`,
its `starts` and `goals`), every CHECKPOINT samples `--n` plans (`ambient plan`, seed =
the query's index) and the query's spread is the mean over those plans of each plan's
RMS distance (rad or m, over waypoints and coordinates) from the query's mean plan. A
planner whose candidates collapse onto fewer distinct paths has the smaller spread; the
same queries, seeds and plan count make planners comparable. Prints one line per
planner (mean and median spread over the queries) and writes them, with the per-query
values and the settings, to `--out` (atomically).

Needs `ambient` built (`target/release/ambient`, or `AMBIENT_BIN`).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from safetensors.numpy import load_file


def spread(plans):
    """Mean RMS distance of plans [n, H, dof] from their mean plan."""
    return float(np.sqrt(((plans - plans.mean(0)) ** 2).mean(axis=(1, 2))).mean())


def main(argv):
    parser = argparse.ArgumentParser(usage=__doc__)
    parser.add_argument("--queries-from", required=True)
    parser.add_argument("--queries", type=int, default=20)
    parser.add_argument("--n", type=int, default=100)
    parser.add_argument("--out")
    parser.add_argument("checkpoints", nargs="+")
    a = parser.parse_args(argv)
    binary = os.environ.get("AMBIENT_BIN", "target/release/ambient")
    path = os.path.join(a.queries_from, "plans.safetensors")
    try:
        src = load_file(path)
        starts, goals = src["starts"], src["goals"]
    except (OSError, KeyError) as e:
        sys.exit(f"{path}: no starts and goals of an evaluation ({e})")
    if not 1 <= a.queries <= len(starts):
        sys.exit(f"--queries {a.queries}: {path} holds {len(starts)} queries")
    result = {"queries_from": a.queries_from, "queries": a.queries, "n": a.n, "planners": {}}
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "plans.safetensors")
        for ckpt in a.checkpoints:
            values = []
            for q in range(a.queries):
                cmd = [binary, "plan", "--checkpoint", ckpt,
                       "--start", ",".join(map(str, starts[q])),
                       "--goal", ",".join(map(str, goals[q])),
                       "--n", str(a.n), "--seed", str(q), "--out", out]
                run = subprocess.run(cmd, capture_output=True, text=True)
                if run.returncode != 0:
                    sys.exit(f"{' '.join(cmd)}: {run.stderr.strip()}")
                values.append(spread(load_file(out)["plans"][0]))
            v = np.array(values)
            result["planners"][ckpt] = {"mean": float(v.mean()), "median": float(np.median(v)),
                                        "per_query": values}
            print(f"{ckpt}: spread {v.mean():.4f} (median {np.median(v):.4f}) over {a.queries} queries")
    if a.out:
        tmp = a.out + ".tmp"
        with open(tmp, "w") as f:
            json.dump(result, f, indent=1)
            f.write("\n")
        os.replace(tmp, a.out)


if __name__ == "__main__":
    main(sys.argv[1:])
