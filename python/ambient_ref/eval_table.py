"""One table of `ambient eval` folders on the same queries, each paired against a reference.

usage: python eval_table.py OUT_STEM --reference NAME=EVAL_DIR --row NAME=EVAL_DIR [...]

Reads each folder's eval.json (success with its Clopper-Pearson interval, smoothness,
the checkpoint and its sampler's calls) and pairs every row with the reference on the
queries both share (paired_tests.py: McNemar's exact test on success, Wilcoxon on the
smoothness of the queries both solve). Writes OUT_STEM.json (every figure, the folders)
and OUT_STEM.md (one row per folder, the reference first): the table docs/RESULTS.md
shows, rendered from the JSON beside it.
"""

import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from paired_tests import compare, selected  # noqa: E402


def sampler_text(s):
    """A sampler record in the CLI's grammar (`ddim:5,grid=karras,final=5`)."""
    if s["kind"] == "ddpm":
        return "ddpm"
    head = {"ddim": "ddim", "dpm_solver2m": "dpm2m"}[s["kind"]] + f":{s['steps']}"
    parts = [head]
    if s.get("grid", "leading") != "leading":
        parts.append(f"grid={s['grid']}")
    if s.get("final_passes", 0):
        parts.append(f"final={s['final_passes']}")
    if s.get("eta", 0.0):
        parts.append(f"eta={s['eta']:g}")
        if s.get("eta_tail") is not None:
            parts.append(f"eta_tail={s['eta_tail']}")
    return ",".join(parts)


def sampler_cell(row):
    """The sampler, and the B-spline its plans were projected onto if any."""
    k = row.get("spline_control_points") or 0
    return f"`{row['sampler']}`" + (f" + B-spline K = {k}" if k else "")


def figures(name, folder):
    with open(os.path.join(folder, "eval.json")) as f:
        report = json.load(f)
    m = report["metrics"]
    config = report["config"]
    # The sampler the evaluation overrode, else the checkpoint's own.
    with open(os.path.join(report["path"], "checkpoint.json")) as f:
        own = json.load(f)["config"]
    sampler = config.get("diffusion_sampler") or own["sampler"]
    # Likewise the B-spline projection of the sampled plans (0 or absent: none).
    spline = config.get("spline_control_points")
    if spline is None:
        spline = (own.get("spline_projection") or {}).get("control_points", 0)
    return {
        "name": name,
        "folder": folder,
        "checkpoint": report["path"],
        "checkpoint_step": report.get("checkpoint_step"),
        "sampler": sampler_text(sampler),
        "spline_control_points": spline,
        "best_of": config["best_of"],
        "seed": config["seed"],
        "queries": m["count"],
        "success_rate": m["success_rate"],
        "success_ci": [m["success_ci"]["lower"], m["success_ci"]["upper"]],
        "smoothness": m["smoothness"]["mean"],
        "smoothness_se": m["smoothness"]["standard_error"],
    }


def number(x):
    """Thousands grouped for large figures (the arm's rad²/s⁴), three digits for small."""
    return f"{x:,.0f}" if abs(x) >= 1000 else f"{x:.3g}"


def markdown(table):
    ref = table["reference"]
    lines = [
        f"| planner | sampler | success [95 % CI] | smoothness ± s.e. | against `{ref['name']}`: "
        "only this / only it solves (McNemar p) | smoother on the queries both solve (Wilcoxon p) |",
        "|---|---|---|---|---|---|",
    ]
    for r in [ref] + table["rows"]:
        lo, hi = r["success_ci"]
        cell = f"{100 * r['success_rate']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"
        smooth = f"{number(r['smoothness'])} ± {number(r['smoothness_se'])}"
        paired = r.get("paired")
        if paired is None:
            a, b = "(reference)", ""
        else:
            s = paired["success"]
            a = f"+{s['only_a']} / −{s['only_b']} (p = {s['mcnemar_exact_p']:.2g})"
            sm = paired["smoothness_both_solve"]
            b = (
                f"{sm.get('a_smoother', 0)} of {sm['queries']} (p = {sm['wilcoxon_p']:.2g})"
                if "wilcoxon_p" in sm
                else f"{sm.get('a_smoother', 0)} of {sm['queries']}"
            )
        lines.append(f"| {r['name']} | {sampler_cell(r)} | {cell} | {smooth} | {a} | {b} |")
    return "\n".join(lines) + "\n"


def main(argv):
    if len(argv) < 3 or argv[1] != "--reference":
        sys.exit(__doc__)
    out, pairs = argv[0], argv[1:]
    reference, rows = None, []
    for flag, value in zip(pairs[::2], pairs[1::2]):
        name, _, folder = value.rpartition("=")
        if not folder or flag not in ("--reference", "--row"):
            sys.exit(f"{flag} {value}: expected --reference NAME=DIR or --row NAME=DIR")
        if flag == "--reference":
            reference = figures(name, folder)
        else:
            rows.append(figures(name, folder))
    base = selected(reference["folder"])
    for r in rows:
        r["paired"] = compare(selected(r["folder"]), base)
    table = {"reference": reference, "rows": rows}
    for path, text in ((out + ".json", json.dumps(table, indent=1)), (out + ".md", markdown(table))):
        tmp = path + ".tmp"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    print(markdown(table))


if __name__ == "__main__":
    main(sys.argv[1:])
