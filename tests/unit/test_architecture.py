"""The house rules of the layout (docs/architecture.md), held on the real import graph.

Every import counts, lazy ones included: no cycle under ``synth/`` and ``gain_model/``, each stage
imports only the stages above it in the data flow (``synth/compile`` nothing from ``synth/solve``),
exactly one module imports tcod, and the docs name every package of the tree.
"""

from __future__ import annotations

import re
import sys

import pytest
from support import ROOT

sys.path.insert(0, str(ROOT / "tools"))
import import_graph  # noqa: E402


def test_the_layout_keeps_every_house_rule() -> None:
    assert import_graph.violations() == []


def test_no_import_cycle_lazy_imports_included() -> None:
    internal, _ = import_graph.imports()
    assert import_graph.cycles(internal) == []
    # the walk sees imports inside functions: the CLI's subcommands import their stages lazily
    assert "synth.check.policy" in internal["synth.cli.check"]


def test_compile_imports_nothing_from_solve_and_one_module_imports_tcod() -> None:
    internal, external = import_graph.imports()
    assert not [(m, t) for m, ts in internal.items() for t in ts
                if m.startswith("synth.compile") and t.startswith("synth.solve")]
    assert [m for m, libs in external.items() if "tcod" in libs] == ["synth.model.visibility"]
    assert not [m for m, ts in internal.items() for t in ts
                if not m.startswith(("synth.cli", "gain_model")) and t.startswith("gain_model")]


def test_the_rules_have_teeth(tmp_path) -> None:
    """A copy of the tree with a forbidden import, a cycle and a second tcod user breaks them."""
    import shutil

    for pkg in import_graph.PACKAGES:
        shutil.copytree(ROOT / pkg, tmp_path / pkg)
    problem = tmp_path / "synth" / "compile" / "problem.py"
    problem.write_text(problem.read_text() + "\n\ndef _f():\n    import synth.solve.explicit\n")
    grid = tmp_path / "synth" / "model" / "grid.py"
    grid.write_text(grid.read_text() + "\n\ndef _g():\n    import tcod\n"
                    "    from synth.model import game\n")
    found = "\n".join(import_graph.violations(tmp_path))
    assert "synth.compile must not import synth.solve (synth.compile.problem)" in found
    assert "import cycle" in found
    assert "tcod must be imported by synth.model.visibility only" in found


@pytest.mark.parametrize("doc", ["docs/architecture.md", "README.md"])
def test_the_docs_name_every_package(doc: str) -> None:
    text = (ROOT / doc).read_text()
    packages = sorted(p.parent.relative_to(ROOT).as_posix()
                      for pkg in import_graph.PACKAGES for p in (ROOT / pkg).rglob("__init__.py"))
    missing = [p for p in packages if f"`{p}/`" not in text]
    assert not missing, f"{doc} does not name {missing}"


def test_the_architecture_doc_names_every_module() -> None:
    text = (ROOT / "docs" / "architecture.md").read_text()
    names = sorted({p.name for m, p in import_graph.modules().items()
                    if p.name not in ("__init__.py",)})
    missing = [n for n in names if not re.search(rf"[`/]{re.escape(n)}`", text)]
    assert not missing, missing
