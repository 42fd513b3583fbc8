"""Renders the tables of the results documents from the JSON they were measured into,
or checks that they still match it.

usage: python render_docs.py [--check] [DOC.md ...]
       (default documents: docs/RESULTS.md, docs/BENCHMARKS.md and docs/notebook/*.md)

A table is tied to its JSON by a marker line just above it,

    <!-- table: results/distill/shelf-ambient-best-of-1.json -->

the path relative to the document's folder; the table is the run of lines starting
with `|` that follows. A marker may name several files (one table from all of them,
e.g. the runs of one benchmark, whose spread it shows) and `key=value` words, which keep
only the rows of a JSON list whose field equals the value:

    <!-- table: results/mbm-a.json results/mbm-b.json -->
    <!-- table: results/bench-members.json horizon=64 -->

The JSON's shape picks the renderer (doc_tables.RENDERERS). Without --check every tied
table, and the `.md` twin beside a single JSON (the same table, written when it was
measured), is rewritten from its JSON. With --check nothing is written: the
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
import doc_tables  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
DEFAULT_DOCS = ([REPO / "docs" / "RESULTS.md", REPO / "docs" / "BENCHMARKS.md"]
                + sorted((REPO / "docs" / "notebook").glob("*.md")))
MARKER = re.compile(r"^<!-- table: (.+?) -->\s*$")


def load(path):
    with open(path) as f:
        return json.load(f)


def render(path, filters=None):
    """The Markdown table of the JSON file at `path` (a list of paths: one table from all)."""
    paths = path if isinstance(path, (list, tuple)) else [path]
    try:
        return doc_tables.render([doc_tables.Source(str(p), load(p)) for p in paths], filters)
    except doc_tables.RenderError as e:
        raise SystemExit(f"{', '.join(map(str, paths))}: {e}")


def process(doc, check):
    """Renders (or checks) every tied table of `doc`; returns the differences found."""
    lines = doc.read_text().split("\n")
    out, problems, twins, missing = [], [], set(), []
    tied = 0
    i = 0
    while i < len(lines):
        out.append(lines[i])
        m = MARKER.match(lines[i])
        i += 1
        if not m:
            continue
        words = m.group(1).split()
        filters = dict(w.split("=", 1) for w in words if "=" in w)
        names = [w for w in words if "=" not in w]
        sources = [(doc.parent / n).resolve() for n in names]
        absent = [(n, s) for n, s in zip(names, sources) if not s.exists()]
        for n, s in absent:
            problems.append(f"{doc}:{i}: {n}: no such file")
            missing.append(s)
        if absent:
            continue
        j = i
        while j < len(lines) and lines[j].startswith("|"):
            j += 1
        have = lines[i:j]
        want = render(sources, filters).rstrip("\n").split("\n")
        if have != want:
            diff = "\n".join(difflib.unified_diff(have, want, f"{doc}:{i + 1}", m.group(1), lineterm=""))
            problems.append(diff if have else f"{doc}:{i}: no table after the marker for {m.group(1)}")
        out.extend(want)
        i = j
        tied += 1
        if len(sources) == 1 and not filters:
            twins.add(sources[0])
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
    return problems, tied, missing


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
