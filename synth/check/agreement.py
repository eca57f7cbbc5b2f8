"""Backend agreement: every slugs backend's W equals the explicit solver's, state by state.

The explicit solver on the IR is the oracle (:mod:`synth.solve.explicit`); a slugs backend's W
is decoded to the IR's states (W & S on valid encodings, docs/semantics-compile.md) and compared
as a set, not only by its verdict or its size.  The comparison covers every state of the game, so
the claim ``backend agreement`` is checked exhaustively whenever a backend ran.
"""

from __future__ import annotations

import numpy as np

from synth.compile.problem import Problem
from synth.solve.backends import winning_region
from synth.solve.explicit import Solution, solve_problem
from synth.solve.slugs_backend import NATIVE_BINARY

REPORTED = ("realizable", "winning_states", "seconds", "decode_seconds")


def solve_all(problem: Problem, backend: str | None = None, slugs_path: str | None = None
              ) -> tuple[Solution, dict]:
    """The explicit solution (always: the oracle) and, for ``backend`` (default: native when
    built), its W compared with the explicit one.  Returns ``(solution, report)``, the report
    keyed by backend name, each slugs entry with ``agrees_with_explicit``, ``compared_states``
    and, when they differ, ``disagreeing_states`` and ``first_disagreement``."""
    sol = solve_problem(problem)
    report: dict = {"explicit": {"realizable": bool(sol.realizable),
                                 "winning_states": sol.winning_states,
                                 "seconds": sol.seconds}}
    wanted = [backend] if backend and backend != "explicit" else []
    if backend is None and NATIVE_BINARY.exists():
        wanted = ["native"]
    game = problem.game
    for b in wanted:
        res = winning_region(problem, b, slugs_path)
        differ = res.winning != sol.winning
        agree = not differ.any()
        report[b] = {**{k: res.info[k] for k in REPORTED}, "agrees_with_explicit": bool(agree),
                     "compared_states": int(differ.size)}
        if not agree:
            a, v = (int(x) for x in np.argwhere(differ)[0])
            report[b]["disagreeing_states"] = int(differ.sum())
            report[b]["first_disagreement"] = {
                "agent": problem.describe_location(a), "knowledge": game.describe_value(v),
                "explicit": bool(sol.winning[a, v]), b: bool(res.winning[a, v])}
    return sol, report
