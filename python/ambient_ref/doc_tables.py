"""The Markdown table of each JSON shape the results documents tie a table to.

`render_docs.py` finds a table's JSON files by the marker line above it and asks this
module for the table; the first entry of `RENDERERS` whose shape test accepts the data
renders it. A renderer takes a list of `Source`s (one per file the marker names, in the
marker's order); the single-file renderers refuse more than one. Add a shape here when a
new benchmark or evaluation writes JSON a document shows.

>>> fuzz = {"targets": [{"target": "urdf", "inputs": 10, "inputs_per_second": 2.4,
...          "accepted": 1, "rejected_clearly": 9, "rejected_unclearly": 0, "panics": 0}]}
>>> print(render([Source("fuzz.json", fuzz)]).splitlines()[2])
| `urdf` | 10 | 2 | 1 | 9 | 0 | 0 |
>>> spread([1.0, 3.0, 2.0], lambda x: f"{x:.1f}")
'2.0 (1.0–3.0)'
"""

import os
import sys
from dataclasses import dataclass

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import eval_table  # noqa: E402


@dataclass
class Source:
    """One JSON file a marker names: its path (for messages and labels) and its data."""
    path: str
    data: object


class RenderError(Exception):
    """A marker's files that no renderer accepts, or too many for the one that does."""


def thousands(x):
    """An integer with thousands separators: 1,000,000."""
    return f"{round(x):,}"


def micros(x):
    """A time in µs as the documents print it: one decimal below 1 ms, whole µs above."""
    return f"{x:.1f}" if x < 1000 else thousands(x)


def spread(values, fmt):
    """A figure over runs: `a–b` for two (smallest and largest), `m (a–b)` for three or
    more (the median, then the range), one figure where they agree once formatted."""
    lo, hi = fmt(min(values)), fmt(max(values))
    if lo == hi:
        return lo
    if len(values) < 3:
        return f"{lo}–{hi}"
    v = sorted(values)
    mid = len(v) // 2
    median = v[mid] if len(v) % 2 else (v[mid - 1] + v[mid]) / 2
    return f"{fmt(median)} ({lo}–{hi})"


def table(head, rows, align=None):
    """Markdown table lines; `align` is `l` / `r` per column (default: first left, rest right)."""
    align = align or "l" + "r" * (len(head) - 1)
    rule = "|" + "|".join("---" if a == "l" else "---:" for a in align) + "|"
    return "\n".join(["| " + " | ".join(head) + " |", rule]
                     + ["| " + " | ".join(r) + " |" for r in rows]) + "\n"


def one(sources):
    if len(sources) != 1:
        raise RenderError(f"this table is rendered from one JSON file, the marker names {len(sources)}")
    return sources[0].data


# --- eval_table.py: paired evaluations -------------------------------------------------

def eval_table_shape(d):
    """eval_table.py's output: a reference evaluation and rows paired against it."""
    return (isinstance(d, dict) and isinstance(d.get("reference"), dict)
            and "success_ci" in d["reference"] and isinstance(d.get("rows"), list))


def eval_table_markdown(sources):
    return eval_table.markdown(one(sources))


# --- ambient bench best-of ---------------------------------------------------------------

def best_of_bench_shape(d):
    """`ambient bench best-of --out`: per planner and N, the medians of one run."""
    return (isinstance(d, dict) and isinstance(d.get("planners"), list) and d["planners"]
            and all("median_total_ms" in p for p in d["planners"]))


def best_of_bench_markdown(sources):
    """One row per planner and N; the bound's columns where the run timed them."""
    d = one(sources)
    bound = all("median_bound_ms" in p for p in d["planners"])
    head = ["planner", "calls", "best of", "median per query", "p95", "sampling", "picking"]
    if bound:
        head += ["of which the bound", "the bound by f64 distances", "bound speed-up"]
    head += ["checking all (reference)", "certified", "selected plans that succeed"]
    rows = []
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
        rows.append(row)
    return table(head, rows)


# --- probe_denoiser.py --paired ------------------------------------------------------------

def paired_probe_shape(d):
    """`probe_denoiser.py --paired`: two networks on the same noised plans, per step."""
    return (isinstance(d, dict) and {"a", "b", "data_roughness"} <= d.keys()
            and isinstance(d.get("steps"), list) and d["steps"]
            and all("roughness" in s and "x0_mse" in s for s in d["steps"]))


def paired_probe_markdown(sources):
    """One row per probed step: each network's mean roughness and x0 MSE (normalised
    units), on how many inputs A's estimate is the smoother / the closer, and Wilcoxon's p."""
    d = one(sources)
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


# --- ambient bench fuzz ----------------------------------------------------------------------

def fuzz_shape(d):
    """`ambient bench fuzz --out`: one record per reader fuzzed."""
    return (isinstance(d, dict) and isinstance(d.get("targets"), list) and d["targets"]
            and all("rejected_clearly" in t for t in d["targets"]))


def fuzz_markdown(sources):
    """One row per target: inputs, inputs per second, and how each input ended."""
    rows = [[f"`{t['target']}`", thousands(t["inputs"]), thousands(t["inputs_per_second"]),
             thousands(t["accepted"]), thousands(t["rejected_clearly"]),
             thousands(t["rejected_unclearly"]), thousands(t["panics"])]
            for t in one(sources)["targets"]]
    return table(["target", "inputs", "per second", "accepted", "rejected clearly",
                  "unclear", "panics"], rows)


# --- ambient bench nmp --members -----------------------------------------------------------

def members_shape(d):
    """`ambient bench nmp --out` rows (a list of them): K members against one run alone."""
    return (isinstance(d, list) and d
            and all(isinstance(r, dict) and "together_s_per_step" in r for r in d))


def members_markdown(sources):
    """One row per K, smallest first: the together and solo step times, K solo steps, the
    speed-up of training together."""
    rows = sorted(one(sources), key=lambda r: r["members"])
    return table(
        ["K", "together, s per step", "one alone, s per step", "K runs one after another",
         "speed-up"],
        [[str(r["members"]), f"{r['together_s_per_step']:.3f}", f"{r['separate_s_per_step']:.3f}",
          f"{r['members'] * r['separate_s_per_step']:.3f}", f"{r['speedup']:.2f}×"]
         for r in rows], "rrrrr")


# --- ambient bench mbm -------------------------------------------------------------------

def mbm_shape(d):
    """`ambient bench mbm --out`: per-scenario plan times of one run."""
    return (isinstance(d, dict) and {"config", "summary", "planner"} <= d.keys()
            and "plan_us" in d["summary"])


def mbm_sampler(d):
    return d["config"]["plan"]["rrt_connect"]["sampler"]


def mbm_cpu(d):
    cpu = d.get("cpu") or {}
    simd = {"avx512": "AVX-512", "avx2": "AVX2"}.get(cpu.get("simd"), cpu.get("simd", "?"))
    return f"{cpu.get('model', '?')} ({simd})"


def mbm_vamp_markdown(sources):
    """Runs beside VAMP's recorded times: one row per CPU, sample sequence and scenario
    (and one for all problems), each figure the spread over that group's runs."""
    groups = {}
    for s in sources:
        if not s.data.get("vamp"):
            raise RenderError(f"{s.path}: no `vamp` comparison (run `bench mbm` on the MotionBenchMaker problems)")
        groups.setdefault((mbm_cpu(s.data), mbm_sampler(s.data)), []).append(s.data)
    rows = []
    for (cpu, sampler), runs in groups.items():
        vamp = runs[0]["vamp"]
        for name in vamp["scenarios"]:
            sc = [r["vamp"]["scenarios"][name] for r in runs]
            ours = lambda k: spread([c["plan_us"][k] for c in sc], micros)  # noqa: E731
            v = sc[0]["vamp_plan_us"]
            rows.append([cpu, sampler, str(len(runs)), name, str(sc[0]["problems"]),
                         ours("median"), ours("mean"), ours("p95"),
                         micros(v["median"]), micros(v["mean"]), micros(v["p95"]),
                         spread([c["plan_median_ratio"] for c in sc], lambda x: f"{x:.2f}") + "×"])
        summ = lambda k: spread([r["summary"]["plan_us"][k] for r in runs], micros)  # noqa: E731
        v = vamp["vamp_plan_us"]
        rows.append([cpu, sampler, str(len(runs)), "**all**", str(vamp["problems"]),
                     summ("median"), summ("mean"), summ("p95"),
                     micros(v["median"]), micros(v["mean"]), micros(v["p95"]),
                     "**" + spread([r["vamp"]["plan_median_ratio"] for r in runs],
                                   lambda x: f"{x:.2f}") + "×**"])
    return table(["CPU (SIMD)", "samples", "runs", "scenario", "problems", "ours median µs",
                  "mean", "p95", "VAMP median µs", "mean", "p95", "ours / VAMP (median)"],
                 rows, "lllllrrrrrrr")


def mbm_side_by_side_markdown(sources):
    """Several runs on the same scenarios side by side (solved, median µs), and the last
    run's median over the first's per scenario."""
    runs = [s.data for s in sources]
    if len(runs) < 2:
        raise RenderError("a side-by-side table needs two runs or more")
    names = list(runs[0]["scenarios"])
    for s in sources[1:]:
        if list(s.data["scenarios"]) != names:
            raise RenderError(f"{s.path}: not the scenarios of {sources[0].path}")
    label = lambda d: f"{d['planner']}, {mbm_sampler(d)}: solved, median µs"  # noqa: E731
    ratio = f"{runs[-1]['planner']} / {runs[0]['planner']} ({mbm_sampler(runs[0])}), median"
    rows = []
    for name in names:
        sc = [r["scenarios"][name] for r in runs]
        rows.append([name] + [f"{c['solved']} / {c['problems']}, {micros(c['plan_us']['median'])}"
                              for c in sc]
                    + [f"{sc[-1]['plan_us']['median'] / sc[0]['plan_us']['median']:.1f}×"])
    summ = [r["summary"] for r in runs]
    rows.append(["**all**"] + [f"{c['solved']} / {c['problems']}, {micros(c['plan_us']['median'])}"
                               for c in summ]
                + [f"{summ[-1]['plan_us']['median'] / summ[0]['plan_us']['median']:.1f}×"])
    return table(["scene"] + [label(r) for r in runs] + [ratio], rows,
                 "l" + "l" * len(runs) + "r")


def mbm_markdown(sources):
    """Beside VAMP when the runs carry its times, else side by side."""
    if all(s.data.get("vamp") for s in sources):
        return mbm_vamp_markdown(sources)
    return mbm_side_by_side_markdown(sources)


# --- ambient bench nearest / rrt ------------------------------------------------------------

def nearest_shape(d):
    """`ambient bench nearest --out`: ns per query of both structures on each tree."""
    return (isinstance(d, dict) and isinstance(d.get("rows"), list) and d["rows"]
            and all("kd_tree_ns" in r for r in d["rows"]))


def nearest_markdown(sources):
    """One row per tree: dimension, spread, size, ns per query of each, the speed-up."""
    rows = [[str(r["dim"]), f"{r['spread']:g}", thousands(r["points"]), thousands(r["kd_tree_ns"]),
             thousands(r["linear_ns"]), f"{r['linear_ns'] / r['kd_tree_ns']:.1f}×"]
            for r in one(sources)["rows"]]
    return table(["dim", "spread", "points", "k-d tree, ns per query", "linear, ns per query",
                  "speed-up"], rows, "rrrrrr")


def rrt_shape(d):
    """`ambient bench rrt --out`: native and OMPL RRT per motion check, and their ratios."""
    return (isinstance(d, dict) and isinstance(d.get("rows"), list) and d["rows"]
            and all("motion_check" in r for r in d["rows"]) and "ratios" in d)


def rrt_markdown(sources):
    """One run: a row per motion check and planner. Several runs: OMPL's median over
    native's per motion check, the spread over the runs."""
    if len(sources) == 1:
        d = sources[0].data
        return table(["motion check", "planner", "solved", "median ms/query", "p90 ms/query",
                      "checks/query"],
                     [[r["motion_check"], r["planner"], str(r["solved"]), f"{r['median_ms']:.4f}",
                       f"{r['p90_ms']:.4f}", f"{r['mean_checks']:.0f}"] for r in d["rows"]],
                     "llrrrr")
    ratios = [dict(s.data["ratios"]) for s in sources]
    checks = list(dict.fromkeys(k.split(", ")[0] for k in ratios[0]))
    x = lambda k: spread([r[k] for r in ratios], lambda v: f"{v:.1f}") + "×"  # noqa: E731
    return table(["motion check", "OMPL solve() / native", "OMPL via Python / native"],
                 [[c, x(f"{c}, solve()"), x(f"{c}, via python")] for c in checks], "lrr")


# (does this JSON have the shape, its Markdown table from the marker's sources).
RENDERERS = [
    (eval_table_shape, eval_table_markdown),
    (best_of_bench_shape, best_of_bench_markdown),
    (paired_probe_shape, paired_probe_markdown),
    (fuzz_shape, fuzz_markdown),
    (members_shape, members_markdown),
    (mbm_shape, mbm_markdown),
    (nearest_shape, nearest_markdown),
    (rrt_shape, rrt_markdown),
]


def select(data, filters):
    """The rows of a list-shaped JSON whose fields equal every `key=value` filter."""
    if not filters:
        return data
    if not isinstance(data, list):
        raise RenderError("a `key=value` filter needs a JSON list of rows")

    def keep(row):
        return all(str(row.get(k)) == v for k, v in filters.items())
    kept = [r for r in data if keep(r)]
    if not kept:
        raise RenderError(f"no row has {filters}")
    return kept


def render(sources, filters=None):
    """The Markdown table of `sources` (every file of one shape), after `filters`."""
    sources = [Source(s.path, select(s.data, filters or {})) for s in sources]
    for fits, markdown in RENDERERS:
        if all(fits(s.data) for s in sources):
            return markdown(sources)
    raise RenderError("no renderer knows this JSON's shape (doc_tables.RENDERERS)")
