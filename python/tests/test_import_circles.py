"""No crate of the workspace has an import circle inside it (issue 39): the checker
(python/ambient_ref/import_circles.py) passes on the repository, and finds a circle
built on purpose — directly, around three files, and through a `super::` path — while
a module naming its own parent is not one."""

import subprocess
import sys

from conftest import REPO

SCRIPT = REPO / "python" / "ambient_ref" / "import_circles.py"


def run(repo):
    return subprocess.run([sys.executable, str(SCRIPT), str(repo)], capture_output=True, text=True)


def test_the_workspace_has_no_import_circle():
    r = run(REPO)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "no import circles" in r.stdout


def crate(root, files):
    (root / "src").mkdir(parents=True)
    (root / "Cargo.toml").write_text('[package]\nname = "t"\n')
    for name, text in files.items():
        path = root / "src" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_constructed_circles_are_found_and_a_parent_is_not_one(tmp_path):
    crate(
        tmp_path / "loops",
        {
            "lib.rs": "pub mod a;\npub mod b;\npub mod c;\npub mod d;\npub mod e;\n",
            "a.rs": "use crate::b::B;\npub struct A;\n",
            "b.rs": "pub struct B;\nfn f() { let _ = crate::a::A; }\n",
            "c.rs": "use super::d::{D, self};\npub struct C;\n",
            "d.rs": "pub use crate::e::E;\npub struct D;\n",
            "e.rs": "// use crate::a::A; (a comment is not an import)\nuse super::c::C;\npub struct E;\n",
        },
    )
    r = run(tmp_path / "loops")
    assert r.returncode == 1
    assert "a <-> b" in r.stdout and "c <-> d <-> e" in r.stdout, r.stdout
    crate(
        tmp_path / "tree",
        {
            "lib.rs": "pub mod h;\npub use h::x::X;\n",
            "h/mod.rs": "pub mod x;\npub fn helper() {}\npub use x::X;\n",
            "h/x.rs": "pub struct X;\nfn f() { super::helper(); crate::h::helper(); }\n",
        },
    )
    r = run(tmp_path / "tree")
    assert r.returncode == 0 and "no import circles" in r.stdout, r.stdout
