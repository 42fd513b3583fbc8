"""Success and smoothness of trained planners under several samplers, on the same queries.

usage: python sampler_table.py AMBIENT_BIN OUT_DIR --checkpoint NAME=DIR [...]
           --sampler SPEC [...] [--queries N] [--seed S] [--best-of N]
           [--reference SPEC]

Runs `ambient eval --checkpoint DIR --diffusion-sampler SPEC` for every checkpoint and
sampler (SPEC in the CLI's grammar, e.g. `ddim:10,grid=karras`), each on the same
`--queries` held-out queries of `--seed`, keeps each evaluation under
OUT_DIR/NAME/<spec>, and writes OUT_DIR/sampler-table.json (every figure, the command
lines, the seeds) and OUT_DIR/sampler-table.md (one row per sampler, one column pair per
checkpoint). With `--reference SPEC`, each cell is also paired against that sampler's
evaluation of the same checkpoint (paired_tests.py: McNemar on success, Wilcoxon on
smoothness over the queries both solve). An evaluation already on disk is read back,
so a killed table resumes.
"""

import argparse
import json
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import paired_tests  # noqa: E402


def slug(spec):
    """A folder name for a sampler spec."""
    return re.sub(r"[^A-Za-z0-9.=_-]+", "_", spec)


def evaluate(binary, checkpoint, spec, out, queries, seed, best_of):
    """Runs one evaluation (unless its eval.json exists) and returns (report, argv)."""
    argv = [binary, "eval", "--checkpoint", checkpoint, "--queries", str(queries),
            "--seed", str(seed), "--best-of", str(best_of), "--diffusion-sampler", spec,
            "--out", out]
    report = os.path.join(out, "eval.json")
    if not os.path.exists(report):
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    with open(report) as f:
        return json.load(f), argv


def cell(metrics):
    """`success % [lo, hi], smoothness ± se` as the sweep reports write it."""
    ci = metrics["success_ci"]
    s = metrics.get("smoothness")
    smooth = "—" if s is None else f"{s['mean']:.4g} ± {s['standard_error']:.2g}"
    return (f"{100 * metrics['success_rate']:.1f} % [{100 * ci['lower']:.1f}, "
            f"{100 * ci['upper']:.1f}], {smooth}")


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("binary")
    p.add_argument("out")
    p.add_argument("--checkpoint", action="append", required=True, metavar="NAME=DIR")
    p.add_argument("--sampler", action="append", required=True, metavar="SPEC")
    p.add_argument("--reference", metavar="SPEC")
    p.add_argument("--queries", type=int, default=1000)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--best-of", type=int, default=1)
    a = p.parse_args(argv)
    checkpoints = []
    for item in a.checkpoint:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            p.error(f"--checkpoint {item!r}: expected NAME=DIR")
        checkpoints.append((name, path))
    specs = list(a.sampler)
    if a.reference and a.reference not in specs:
        specs.insert(0, a.reference)
    rows = []
    for spec in specs:
        row = {"sampler": spec, "cells": {}}
        for name, path in checkpoints:
            out = os.path.join(a.out, name, slug(spec))
            report, cmd = evaluate(a.binary, path, spec, out, a.queries, a.seed, a.best_of)
            entry = {"eval": out, "command": cmd, "metrics": report["metrics"],
                     "wall_time_s": report["wall_time_s"]}
            if a.reference and spec != a.reference:
                ref = os.path.join(a.out, name, slug(a.reference))
                entry["paired_with_reference"] = paired_tests.compare(
                    paired_tests.selected(out), paired_tests.selected(ref))
            row["cells"][name] = entry
        rows.append(row)
        print(f"{spec}: " + "; ".join(
            f"{n} {cell(row['cells'][n]['metrics'])}" for n, _ in checkpoints), flush=True)
    table = {"format": "ambient-sampler-table", "queries": a.queries, "seed": a.seed,
             "best_of": a.best_of, "reference": a.reference,
             "checkpoints": dict(checkpoints), "rows": rows}
    os.makedirs(a.out, exist_ok=True)
    tmp = os.path.join(a.out, "sampler-table.json.tmp")
    with open(tmp, "w") as f:
        json.dump(table, f, indent=2)
    os.replace(tmp, os.path.join(a.out, "sampler-table.json"))
    head = "| sampler | " + " | ".join(n for n, _ in checkpoints) + " |\n"
    head += "|---|" + "---|" * len(checkpoints) + "\n"
    lines = []
    for row in rows:
        cells = []
        for n, _ in checkpoints:
            c = row["cells"][n]
            text = cell(c["metrics"])
            pair = c.get("paired_with_reference")
            if pair is not None:
                s, m = pair["success"], pair["smoothness_both_solve"]
                text += f" (vs ref: +{s['only_a']}/−{s['only_b']}, p = {s['mcnemar_exact_p']:.2g}"
                if m.get("queries"):
                    text += (f"; smoother on {m['a_smoother']}/{m['queries']},"
                             f" p = {m.get('wilcoxon_p', 1.0):.2g}")
                text += ")"
            cells.append(text)
        lines.append(f"| `{row['sampler']}` | " + " | ".join(cells) + " |\n")
    tmp = os.path.join(a.out, "sampler-table.md.tmp")
    with open(tmp, "w") as f:
        f.write(head + "".join(lines))
    os.replace(tmp, os.path.join(a.out, "sampler-table.md"))


if __name__ == "__main__":
    main(sys.argv[1:])
