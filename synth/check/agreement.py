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
from synth.solve.strategy import RegionSolution

REPORTED = ("realizable", "winning_states", "seconds", "decode_seconds")
EXPLICIT_LIMIT = 30_000_000  # states up to which the explicit solver runs (about 3 GB)


def solve_all(problem: Problem, backend: str | None = None, slugs_path: str | None = None,
              results: dict | None = None, explicit: Solution | None = None
              ) -> tuple[Solution | RegionSolution, dict]:
    """The explicit solution (the oracle, on games of at most :data:`EXPLICIT_LIMIT` states)
    and, for ``backend`` (default: native when built), its W compared with the explicit one.
    Returns ``(solution, report)``: the explicit solution, or the slugs backend's
    :class:`~synth.solve.strategy.RegionSolution` where the explicit solver does not fit; the
    report is keyed by backend name, each slugs entry with ``agrees_with_explicit``,
    ``compared_states`` and, when they differ, ``disagreeing_states`` and
    ``first_disagreement`` (or, with no explicit solution, ``compared_states: 0`` and
    ``not_compared``: why).  ``results``, when given, receives each slugs backend's
    :class:`~synth.solve.backends.BackendResult` by name (for its certificate).  ``explicit``:
    the problem's explicit solution when the caller has it already (not solved again)."""
    game = problem.game
    wanted = [backend] if backend and backend != "explicit" else []
    if backend is None and NATIVE_BINARY.exists():
        wanted = ["native"]
    if game.n_states > EXPLICIT_LIMIT and wanted:
        why = (f"the explicit solver does not fit: {game.n_states:,} states (it runs up to "
               f"{EXPLICIT_LIMIT:,})")
        report: dict = {"explicit": {"ran": False, "reason": why}}
        primary = None
        for b in wanted:
            res = winning_region(problem, b, slugs_path)
            if results is not None:
                results[b] = res
            report[b] = {**{k: res.info[k] for k in REPORTED if k in res.info},
                         "compared_states": 0, "not_compared": why}
            primary = primary or res.solution
        return primary, report
    sol = explicit if explicit is not None else solve_problem(problem)
    report = {"explicit": {"realizable": bool(sol.realizable),
                           "winning_states": sol.winning_states,
                           "seconds": sol.seconds}}
    for b in wanted:
        res = winning_region(problem, b, slugs_path)
        if results is not None:
            results[b] = res
        differ = res.winning != sol.winning
        agree = not differ.any()
        report[b] = {**{k: res.info[k] for k in REPORTED if k in res.info},
                     "agrees_with_explicit": bool(agree),
                     "compared_states": int(differ.size)}
        if not agree:
            a, v = (int(x) for x in np.argwhere(differ)[0])
            report[b]["disagreeing_states"] = int(differ.sum())
            report[b]["first_disagreement"] = {
                "agent": problem.describe_location(a), "knowledge": game.describe_value(v),
                "explicit": bool(sol.winning[a, v]), b: bool(res.winning[a, v])}
    return sol, report
