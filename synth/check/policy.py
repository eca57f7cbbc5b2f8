"""The check policy: which checks run on a problem, and what they add up to.

* backend agreement (:mod:`synth.check.agreement`), always;
* with a spatial abstraction: the concrete game solved explicitly when the fine map is small
  (:mod:`synth.check.soundness`, up to :data:`FULL_CHECK_LIMIT` fine free cells), and concrete
  plays driven by the abstract strategy for realizable ``G p_k`` specs without agent goals
  (:mod:`synth.check.concrete_play`).
"""

from __future__ import annotations

import time

from synth.check.agreement import solve_all
from synth.compile.problem import Problem

FULL_CHECK_LIMIT = 2500  # fine free cells up to which the concrete game is solved explicitly


def check_problem(problem: Problem, full: str = "auto", plays: int = 8, steps: int = 60,
                  seed: int = 0, backend: str | None = None, solved: tuple | None = None,
                  progress=None) -> dict:
    """Backend agreement and abstraction soundness; ``solved`` reuses a :func:`solve_all`;
    ``progress(i, n)`` is called along the concrete plays."""
    from synth.check.concrete_play import concrete_plays
    from synth.check.soundness import check_soundness

    t0 = time.perf_counter()
    sol, backends = solved if solved is not None else solve_all(problem, backend)
    agree = all(v.get("agrees_with_explicit", True) for v in backends.values())
    out: dict = {"backends": backends, "backends_agree": agree}
    violations = 0
    conservatism = None
    if problem.block is not None:
        b = problem.block
        va, vt = int(problem.spec.agent_speed.value), int(problem.spec.target_speed.value)
        do_full = full == "yes" or (full == "auto" and problem.grid.n_free <= FULL_CHECK_LIMIT)
        if do_full and problem.game.collision == "allowed":
            rep = check_soundness(problem.grid, b, va, vt, problem.k,
                                  agent_start=problem.game.init_agent,
                                  target_start=problem.game.target_start,
                                  regions=problem.game.regions, visibility=problem.visibility)
            out["concrete_game"] = rep.to_json()
            violations += rep.violations
            conservatism = rep.conservatism
        if sol.realizable and problem.objective == "G" and not problem.goals:
            rep2 = concrete_plays(problem.grid, problem.game, sol, va, vt, problem.k,
                                  problem.visibility, plays=plays, steps=steps, seed=seed,
                                  target_start=problem.target_start_mask,
                                  progress=progress)
            out["concrete_plays"] = rep2.to_json()
            violations += rep2.violations
    else:
        out["abstraction"] = "none (the game is played on the map itself)"
    out.update(sound=violations == 0, violations=violations, conservatism=conservatism,
               seconds=time.perf_counter() - t0)
    return out
