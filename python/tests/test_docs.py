"""The results documents' tables are renderings of the JSON beside them
(python/ambient_ref/render_docs.py): the check passes on the repository as it is, and
catches a figure typed by hand into a copy."""

import shutil
import subprocess
import sys

import pytest

from conftest import REPO

SCRIPT = REPO / "python" / "ambient_ref" / "render_docs.py"


def run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True)


def test_every_tied_table_equals_its_json_rendering():
    r = run("--check")
    assert r.returncode == 0, r.stdout + r.stderr
    tied = int(r.stdout.strip().splitlines()[-1].split()[0])
    assert tied >= 8, r.stdout


def test_a_hand_edited_figure_is_caught_and_rendered_back(tmp_path):
    docs = tmp_path / "docs"
    shutil.copytree(REPO / "docs" / "results", docs / "results")
    (docs / "notebook").mkdir()
    doc = docs / "notebook" / "distillation.md"
    text = (REPO / "docs" / "notebook" / "distillation.md").read_text()
    marker = "<!-- table: ../results/distill/shelf-ambient-best-of-1.json -->\n"
    assert marker in text
    head, tail = text.split(marker, 1)
    table, rest = tail.split("\n\n", 1)
    assert "28.8 % [26.0, 31.7]" in table
    doc.write_text(head + marker + table.replace("28.8 % [26.0, 31.7]", "38.8 % [26.0, 31.7]", 1) + "\n\n" + rest)
    r = run("--check", doc)
    assert r.returncode == 1, r.stdout
    assert "distillation.md" in r.stdout and "shelf-ambient-best-of-1.json" in r.stdout and "38.8 %" in r.stdout
    # A twin .md edited by hand is caught too.
    twin = docs / "results" / "distill" / "shelf-cotrain-best-of-1.md"
    twin.write_text(twin.read_text().replace("|", "| ", 1))
    r = run("--check", doc)
    assert "shelf-cotrain-best-of-1.md" in r.stdout, r.stdout
    # Rendering writes both back from the JSON; the check then passes.
    assert run(doc).returncode == 0
    assert run("--check", doc).returncode == 0
    assert "38.8 %" not in doc.read_text()


def test_a_marker_naming_no_file_is_an_error(tmp_path):
    doc = tmp_path / "DOC.md"
    doc.write_text("# x\n\n<!-- table: results/nope.json -->\n| a |\n|---|\n")
    for args in ((doc,), ("--check", doc)):
        r = run(*args)
        assert r.returncode == 1 and "results/nope.json: no such file" in r.stdout, r.stdout


def test_best_of_bench_json_renders_with_the_bound_columns_only_where_timed():
    import json
    sys.path.insert(0, str(SCRIPT.parent))
    import render_docs
    new = REPO / "docs" / "results" / "distill" / "bench-best-of-batched-bound.json"
    old = REPO / "docs" / "results" / "distill" / "bench-best-of.json"
    for path, timed in [(new, True), (old, False)]:
        data = json.loads(path.read_text())
        table = render_docs.render(path).splitlines()
        assert len(table) == 2 + len(data["planners"])
        assert ("the bound by f64 distances" in table[0]) == timed
        for row, p in zip(table[2:], data["planners"]):
            cells = [c.strip() for c in row.strip("|").split("|")]
            assert cells[2] == str(p["n"]) and cells[3] == f"{p['median_total_ms']:.1f} ms"
            assert cells[-1] == f"{p['selected_successes']} of {p['queries']}"


def test_a_paired_probe_renders_one_row_per_step_and_the_data_row():
    import json
    sys.path.insert(0, str(SCRIPT.parent))
    import render_docs
    path = REPO / "docs" / "results" / "probe" / "shelf-ambient-vs-cotrain-heldout-dp.json"
    data = json.loads(path.read_text())
    table = render_docs.render(path).splitlines()
    assert len(table) == 2 + len(data["steps"]) + 1
    for row, s in zip(table[2:], data["steps"]):
        cells = [c.strip() for c in row.strip("|").split("|")]
        n = sum(s["roughness"][k] for k in ("a_lower", "b_lower", "equal"))
        assert cells[0] == str(s["t"])
        assert cells[3].startswith(f"{s['roughness']['a_lower']} of {n} ")
        assert cells[5].startswith(f"{s['x0_mse']['a_lower']} of {n} ")
    assert f"{data['data_roughness']:.3g}" in table[-1] and data["a"] in table[-1]


def test_several_runs_render_as_median_and_range_and_filters_select_rows():
    import json
    sys.path.insert(0, str(SCRIPT.parent))
    import doc_tables
    results = REPO / "docs" / "results"
    runs = [results / f"mbm-native-seed7-halton-epyc-avx512-2026-12-25-{i}.json" for i in range(1, 6)]
    sources = [doc_tables.Source(str(p), json.loads(p.read_text())) for p in runs]
    table = doc_tables.render(sources).splitlines()
    cage = next(r for r in table if "| cage |" in r)
    medians = sorted(s.data["vamp"]["scenarios"]["cage"]["plan_us"]["median"] for s in sources)
    want = f"{medians[2]:.1f} ({medians[0]:.1f}–{medians[-1]:.1f})"
    assert f"| {want} |" in cage, cage
    assert "| 5 |" in cage  # the runs column
    # Two runs give a plain range, one run a single figure.
    two = doc_tables.render(sources[:2]).splitlines()
    assert "–" in next(r for r in two if "| cage |" in r)
    # key=value keeps the rows of a JSON list that match, and naming none is an error.
    members = json.loads((results / "bench-members.json").read_text())
    src = [doc_tables.Source("bench-members.json", members)]
    rows = doc_tables.render(src, {"horizon": "161"}).splitlines()[2:]
    assert len(rows) == sum(1 for r in members if r["horizon"] == 161)
    with pytest.raises(doc_tables.RenderError, match="no row has"):
        doc_tables.render(src, {"horizon": "7"})
