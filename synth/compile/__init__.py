"""The spec language and the lowerings to the slugs formats (DESIGN.md sections 1, 4).

* :mod:`synth.compile.spec` -- the lark grammar (``spec.lark``), parsing and checks;
* :mod:`synth.compile.problem` -- spec -> arena, belief game IR, objective, goals;
* :mod:`synth.compile.encoding` -- the bit layout shared by both outputs, and the manifest;
* :mod:`synth.compile.relations` -- the IR factored into relations, truth tables, BDDs;
* :mod:`synth.compile.to_structured` / :mod:`synth.compile.to_slugsin` -- the two lowerings;
* :mod:`synth.slugs.structured` -- our structuredslugs -> slugsin translation;
* :mod:`synth.compile.compiler` -- everything together, written atomically.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

# The names are loaded on first use (PEP 562), so that importing the spec parser
# (``synth.compile.spec``) does not load the compiler, dd and the arena code: a bad spec is
# reported before any of them is imported.
_WHERE = {"Compiled": "compiler", "compile_problem": "compiler", "Problem": "problem",
          "build_problem": "problem", "load_problem": "problem", "Spec": "spec",
          "load_spec": "spec", "parse_spec": "spec"}

if TYPE_CHECKING:  # pragma: no cover
    from synth.compile.compiler import Compiled, compile_problem
    from synth.compile.problem import Problem, build_problem, load_problem
    from synth.compile.spec import Spec, load_spec, parse_spec

__all__ = ["Compiled", "Problem", "Spec", "build_problem", "compile_problem", "load_problem",
           "load_spec", "parse_spec"]


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"synth.compile.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'synth.compile' has no attribute {name!r}")
