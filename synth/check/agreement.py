"""Backend agreement: every slugs backend's W equals the explicit solver's, state by state.

The explicit solver on the IR is the oracle (:mod:`synth.solve.explicit`); a slugs backend's W
is decoded to the IR's states (W & S on valid encodings, docs/semantics-compile.md) and compared
as a set, not only by its verdict or its size.
"""

from __future__ import annotations

import numpy as np

from synth.compile.problem import Problem
from synth.solve.backends import winning_region
from synth.solve.explicit import Solution, solve_problem
from synth.solve.slugs_backend import NATIVE_BINARY

REPORTED = ("realizable", "winning_states", "seconds", "decode_seconds")


def solve_all(problem: Problem, backend: str | None = None) -> tuple[Solution, dict]:
    """The explicit solution (always: the oracle) and, for ``backend`` (default: native when
    built), its W compared with the explicit one.  Returns ``(solution, report)``, the report
    keyed by backend name, each slugs entry with ``agrees_with_explicit`` (and
    ``disagreeing_states`` when it does not)."""
    sol = solve_problem(problem)
    report: dict = {"explicit": {"realizable": bool(sol.realizable),
                                 "winning_states": sol.winning_states,
                                 "seconds": sol.seconds}}
    wanted = [backend] if backend and backend != "explicit" else []
    if backend is None and NATIVE_BINARY.exists():
        wanted = ["native"]
    for b in wanted:
        res = winning_region(problem, b)
        agree = bool(np.array_equal(res.winning, sol.winning))
        report[b] = {**{k: res.info[k] for k in REPORTED}, "agrees_with_explicit": agree}
        if not agree:
            report[b]["disagreeing_states"] = int((res.winning != sol.winning).sum())
    return sol, report
