"""``synth solve --decentralized``: the local games of a team, their premises and the global claim.

Each agent's local game (:mod:`synth.model.local`) is solved on its own by the explicit solver
(the oracle; local games are small), the premises P0 and P2 are checked on every location, and
the composition theorem (docs/teams.md, "Decentralized synthesis") gives the global claim.  It
says that the team's exact knowledge never holds more than k hidden locations (units) when every
premise holds and every local game is won.  Where the team's joint game with exact beliefs fits
(every location its own belief region: at most 64 locations), that joint game is solved too.
Its verdict must then agree with the claim: a won claim with a lost joint game would contradict
the theorem.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from synth.errors import GameError
from synth.model.game import MAX_REGIONS, build_game
from synth.model.local import local_games, premises
from synth.solve.explicit import solve

JOINT_STATE_LIMIT = 5_000_000  # the exact joint game is solved (explicitly) up to these states


def solve_local(game) -> dict:
    """One local game solved by the explicit solver: its verdict, |W| and seconds (a
    module-level function, so that a Dask worker can run it by reference)."""
    sol = solve(game)
    return {"states": int(game.n_states), "realizable": bool(sol.realizable),
            "winning_states": int(sol.winning.sum()), "seconds": float(sol.seconds)}


def solve_decentralized(problem, joint: bool = True,
                        map_locals: Callable[[list], list[dict]] | None = None) -> dict:
    """The JSON of ``synth solve --decentralized`` (module docstring); ``map_locals`` solves
    the local games (a list of games to a list of :func:`solve_local` results; default: one
    after the other here; the CLI passes the sweep engine's Dask cluster when asked)."""
    t0 = time.perf_counter()
    prem = premises(problem)
    games = local_games(problem)
    solved = (map_locals or (lambda gs: [solve_local(g) for g in gs]))([lg.game for lg in games])
    locals_ = [{"agent": lg.name, "locations": int(len(lg.locations)), **res}
               for lg, res in zip(games, solved, strict=True)]
    local_seconds = time.perf_counter() - t0
    holds = all(p.holds for p in prem) and all(x["realizable"] for x in locals_)
    out = {
        "spec": problem.spec.file, "name": problem.name, "agents": list(problem.team.names),
        "k": problem.k, "premises": [p.__dict__ for p in prem], "local_games": locals_,
        "claim": ("holds" if holds else "not shown"),
        "claim_text": (f"the team's exact knowledge never holds more than k = {problem.k} "
                       "hidden " + ("units" if problem.game.units is not None else
                                    "locations") + " (the composition theorem)"),
        "local_seconds": local_seconds,
    }
    out["joint"] = _joint(problem) if joint else {"status": "not run"}
    if holds and out["joint"].get("realizable") is False:
        out["claim"] = "contradicted"  # the theorem's premises hold, yet the joint game is lost
    out["seconds"] = time.perf_counter() - t0
    return out


def _joint(problem) -> dict:
    """The team's joint game with exact beliefs, where it fits."""
    game = problem.game
    n = game.n
    if n > MAX_REGIONS:
        return {"status": "not checked",
                "why": f"{n} locations: exact beliefs need at most {MAX_REGIONS}"}
    t0 = time.perf_counter()
    try:
        start = problem.team.index(problem.team_starts)
    except GameError as exc:
        return {"status": "not checked", "why": str(exc)}
    exact = build_game(problem.arena, k=game.k, agent_start=start,
                       target_start=game.target_start, regions=np.arange(n),
                       collision=game.collision, units=game.units, team=problem.team)
    if exact.n_states > JOINT_STATE_LIMIT:
        return {"status": "not checked",
                "why": f"{exact.n_states:,} joint states, over {JOINT_STATE_LIMIT:,}"}
    sol = solve(exact)
    return {"status": "solved", "realizable": bool(sol.realizable),
            "states": int(exact.n_states), "seconds": time.perf_counter() - t0}
