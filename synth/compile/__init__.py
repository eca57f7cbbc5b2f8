"""The spec language and the lowerings to the slugs formats (DESIGN.md sections 1, 4).

* :mod:`synth.compile.spec` -- the lark grammar (``spec.lark``), parsing and checks;
* :mod:`synth.compile.problem` -- spec -> arena, belief game IR, objective, goals;
* :mod:`synth.compile.encoding` -- the bit layout shared by both outputs, and the manifest;
* :mod:`synth.compile.relations` -- the IR factored into relations, truth tables, BDDs;
* :mod:`synth.compile.to_structured` / :mod:`synth.compile.to_slugsin` -- the two lowerings;
* :mod:`synth.slugs.structured` -- our structuredslugs -> slugsin translation;
* :mod:`synth.compile.compiler` -- everything together, written atomically.
"""

from synth.compile.compiler import Compiled, compile_problem
from synth.compile.problem import Problem, build_problem, load_problem
from synth.compile.spec import Spec, load_spec, parse_spec

__all__ = ["Compiled", "Problem", "Spec", "build_problem", "compile_problem", "load_problem",
           "load_spec", "parse_spec"]
