"""Renders the tables of the results documents from the JSON they were measured into,
or checks that they still match it.

usage: python render_docs.py [--check] [DOC.md ...]
       (default documents: docs/RESULTS.md, docs/BENCHMARKS.md and docs/notebook/*.md)

A table is tied to its JSON by a marker line just above it,

    <!-- table: results/distill/shelf-ambient-best-of-1.json -->

the path relative to the document's folder; the table is the run of lines starting
with `|` that follows. The JSON's shape picks the renderer (RENDERERS). Without
--check every tied table, and the `.md` twin beside each JSON (the same table, written
when it was measured), is rewritten from its JSON. With --check nothing is written: the
exit status is 1 when any of them differs from its JSON's rendering, and each difference
is printed with the document, the line and the JSON, so a table can never drift from
its data unseen (`cargo xtask docs --check`; `python/tests/test_docs.py` runs it).
"""

import difflib
import json
import os
import re
import sys
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import eval_table  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
DEFAULT_DOCS = ([REPO / "docs" / "RESULTS.md", REPO / "docs" / "BENCHMARKS.md"]
                + sorted((REPO / "docs" / "notebook").glob("*.md")))
MARKER = re.compile(r"^<!-- table: (\S+) -->\s*$")


def eval_table_shape(d):
    """eval_table.py's output: a reference evaluation and rows paired against it."""
    return (isinstance(d, dict) and isinstance(d.get("reference"), dict)
            and "success_ci" in d["reference"] and isinstance(d.get("rows"), list))


def best_of_bench_shape(d):
    """`ambient bench best-of --out`: per planner and N, the medians of one run."""
    return (isinstance(d, dict) and isinstance(d.get("planners"), list) and d["planners"]
            and all("median_total_ms" in p for p in d["planners"]))


def best_of_bench_markdown(d):
    """One row per planner and N; the bound's columns where the run timed them."""
    bound = all("median_bound_ms" in p for p in d["planners"])
    head = ["planner", "calls", "best of", "median per query", "p95", "sampling", "picking"]
    if bound:
        head += ["of which the bound", "the bound by f64 distances", "bound speed-up"]
    head += ["checking all (reference)", "certified", "selected plans that succeed"]
    lines = ["| " + " | ".join(head) + " |",
             "|---|" + "---:|" * (len(head) - 1)]
    for p in d["planners"]:
        ms = lambda k: f"{p[k]:.1f} ms"  # noqa: E731
        row = [f"`{p['checkpoint']}` ({p['sampler']})", str(p["calls"]), str(p["n"]),
               ms("median_total_ms"), ms("p95_total_ms"), ms("median_sample_ms"),
               ms("median_pick_ms")]
        if bound:
            row += [f"{p['median_bound_ms']:.2f} ms", ms("median_bound_reference_ms"),
                    f"{p['median_bound_speedup']:.1f}×"]
        row += [ms("median_check_all_ms"), f"{p['median_certified']:g} of {p['n']}",
                f"{p['selected_successes']} of {p['queries']}"]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def paired_probe_shape(d):
    """`probe_denoiser.py --paired`: two networks on the same noised plans, per step."""
    return (isinstance(d, dict) and {"a", "b", "data_roughness"} <= d.keys()
            and isinstance(d.get("steps"), list) and d["steps"]
            and all("roughness" in s and "x0_mse" in s for s in d["steps"]))


def paired_probe_markdown(d):
    """One row per probed step: each network's mean roughness and x0 MSE (normalised
    units), on how many inputs A's estimate is the smoother / the closer, and Wilcoxon's p."""
    name = lambda path: f"`{path.rstrip('/')}`"  # noqa: E731
    a, b = name(d["a"]), name(d["b"])
    lines = [f"| t | σ_t | roughness of x̂₀: A / B | A smoother on (Wilcoxon p) "
             f"| x̂₀ MSE: A / B | A closer on (Wilcoxon p) |",
             "|---:|---:|---|---|---|---|"]
    for s in d["steps"]:
        r, m = s["roughness"], s["x0_mse"]
        n = r["a_lower"] + r["b_lower"] + r["equal"]
        lines.append(
            f"| {s['t']} | {s['sigma']:.3f} | {r['mean_a']:.3g} / {r['mean_b']:.3g} "
            f"| {r['a_lower']} of {n} (p = {r['wilcoxon_p']:.2g}) "
            f"| {m['mean_a']:.3g} / {m['mean_b']:.3g} "
            f"| {m['a_lower']} of {n} (p = {m['wilcoxon_p']:.2g}) |")
    lines.append(f"| data | | {d['data_roughness']:.3g} | A = {a}, B = {b}, "
                 f"on `{d['data'].rstrip('/')}` | | |")
    return "\n".join(lines) + "\n"


# (does this JSON have the shape, its Markdown table): the first match renders.
RENDERERS = [
    (eval_table_shape, eval_table.markdown),
    (best_of_bench_shape, best_of_bench_markdown),
    (paired_probe_shape, paired_probe_markdown),
]


def render(path):
    """The Markdown table of the JSON file at `path`."""
    with open(path) as f:
        data = json.load(f)
    for fits, markdown in RENDERERS:
        if fits(data):
            return markdown(data)
    raise SystemExit(f"{path}: no renderer knows this JSON's shape (render_docs.RENDERERS)")


def process(doc, check):
    """Renders (or checks) every tied table of `doc`; returns the differences found."""
    lines = doc.read_text().split("\n")
    out, problems, twins, missing = [], [], set(), []
    i = 0
    while i < len(lines):
        out.append(lines[i])
        m = MARKER.match(lines[i])
        i += 1
        if not m:
            continue
        source = (doc.parent / m.group(1)).resolve()
        if not source.exists():
            problems.append(f"{doc}:{i}: {m.group(1)}: no such file")
            missing.append(source)
            continue
        j = i
        while j < len(lines) and lines[j].startswith("|"):
            j += 1
        have = lines[i:j]
        want = render(source).rstrip("\n").split("\n")
        if have != want:
            diff = "\n".join(difflib.unified_diff(have, want, f"{doc}:{i + 1}", str(source), lineterm=""))
            problems.append(diff if have else f"{doc}:{i}: no table after the marker for {m.group(1)}")
        out.extend(want)
        i = j
        twins.add(source)
    for source in sorted(twins):
        twin = source.with_suffix(".md")
        want = render(source)
        if twin.exists() and twin.read_text() != want:
            problems.append(f"{twin}: differs from {source.name}'s rendering")
            if not check:
                twin.write_text(want)
    if not check:
        text = "\n".join(out)
        if text != doc.read_text():
            tmp = doc.with_suffix(doc.suffix + ".tmp")
            tmp.write_text(text)
            os.replace(tmp, doc)
    return problems, len(twins), missing


def main(argv):
    check = "--check" in argv
    docs = [Path(a) for a in argv if a != "--check"] or DEFAULT_DOCS
    total, problems, missing = 0, [], []
    for doc in docs:
        p, n, m = process(doc, check)
        problems += p
        total += n
        missing += m
    for p in problems:
        print(p)
    verb = "checked" if check else "rendered"
    print(f"{total} tables {verb} from their JSON; {len(problems)} differ{'' if check else ' (rewritten)'}")
    # A marker naming no file is an error either way: there is nothing to render.
    return 1 if (problems and check) or missing else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
