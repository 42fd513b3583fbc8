"""Import circles inside each crate of the workspace: file A names B (`use crate::b`,
`super::b`, or a path such as `crate::b::f` in code) and B names A, directly or around a
longer loop.

usage: python import_circles.py [REPO]        exits 1 and lists the circles when any

A module's own children and ancestors do not count (a `mod.rs` re-exporting what its
files define, a file calling a helper of its `mod.rs`): only modules neither of which
contains the other. Comments and doc comments are skipped.
"""

import os
import re
import sys

PATH = re.compile(r"\b(crate|super)((?:::[A-Za-z_][A-Za-z0-9_]*)+)")
GROUP = re.compile(r"\b(crate|super)((?:::[A-Za-z_][A-Za-z0-9_]*)*)::\{([^}]*)\}", re.S)


def modules(src):
    """Module path (tuple) of every .rs file under a crate's src/."""
    out = {}
    for root, _, files in os.walk(src):
        for f in files:
            if not f.endswith(".rs"):
                continue
            rel = os.path.relpath(os.path.join(root, f), src)
            parts = rel[:-3].split(os.sep)
            if parts[-1] in ("lib", "main", "mod"):
                parts = parts[:-1]
            if parts and parts[0] == "bin":
                continue  # binaries are crates of their own
            out[os.path.join(root, f)] = tuple(parts)
    return out


def code(text):
    """The file without comments."""
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return "\n".join(line.split("//")[0] for line in text.split("\n"))


def resolve(known, base, rest):
    """The longest known module prefix of base + rest."""
    path = base + tuple(p for p in rest if p)
    for k in range(len(path), -1, -1):
        if path[:k] in known:
            return path[:k]
    return ()


def edges(files):
    known = set(files.values())
    graph = {m: set() for m in known}
    for path, m in files.items():
        is_dir_module = os.path.basename(path) in ("mod.rs", "lib.rs", "main.rs")
        here = m if is_dir_module else m[:-1]  # what `super` is relative to, plus one
        text = code(open(path, encoding="utf-8").read())
        refs = []
        for root, head, items in GROUP.findall(text):
            for item in items.split(","):
                item = item.strip().split(" as ")[0]
                if item:
                    refs.append((root, (head + "::" + item).split("::")))
        for root, rest in PATH.findall(text):
            refs.append((root, rest.split("::")))
        for root, rest in refs:
            rest = [p for p in rest if p]
            if root == "crate":
                base = ()
            else:
                base = here[:-1] if is_dir_module else here
                while rest and rest[0] == "super":
                    base, rest = base[:-1], rest[1:]
            target = resolve(known, base, [p for p in rest if p not in ("self",)])
            related = target[: len(m)] == m or m[: len(target)] == target
            if not related:
                graph[m].add(target)
    return graph


def circles(graph):
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def crates(repo):
    for root, dirs, files in os.walk(repo):
        dirs[:] = [d for d in dirs if d not in ("target", ".git", "runs", "node_modules")]
        if "Cargo.toml" in files and os.path.isdir(os.path.join(root, "src")):
            yield os.path.relpath(root, repo), os.path.join(root, "src")


def main(argv):
    repo = argv[0] if argv else "."
    found = []
    for name, src in sorted(crates(repo)):
        for comp in circles(edges(modules(src))):
            found.append(f"{name}: " + " <-> ".join("::".join(m) or "(root)" for m in comp))
    for line in found:
        print(line)
    if found:
        sys.exit(1)
    print("no import circles")


if __name__ == "__main__":
    main(sys.argv[1:])
