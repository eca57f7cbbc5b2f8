"""The team's patrol: every agent moves each round, the joint move shielded by the team's W.

One round from the joint position p with knowledge v, the target truly at t (as for one agent,
:mod:`synth.plan.episode`):

1. the target moves t -> t'; the team observes v' = "seen at t'" if some agent sees t' from its
   pre-move location (vis_team), else the belief successor (:func:`observe`);
2. the planner picks p' in Shield(p, v') = { p' in succ_team(p) : (p', v') in W }, the joint
   move of largest team gain

       g^K(p'; Omega) = |(V(p'_1) u ... u V(p'_m)) minus Omega|,

   Omega the cells every agent saw over the last K rounds and the static sensors' cells (paper
   eq. 1 with the team's sight); ties prefer the joint position where most agents stay, then the
   lowest index;
3. the runtime guard checks p' against succ_team(p) and W independently of the planner, and
   counts any violation (none can happen: the planner only proposes moves in the shield).

succ_team(p) is the product of the members' successors, enumerated for the current p only
(the joint relation is never built), so this runs on the symbolic W of large joint games.  A
single agent is the team of one.  The receding gain of paper VII-A is this gain over the number
of free cells, per round.  The target policies are ``random`` and ``evasive``: the target move
after which the team's best safe gain is least, then with the fewest safe joint moves, then
hidden (the single agent's evasive patrol keys, :class:`synth.plan.targets.EvasiveTarget`).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from synth.plan.views import ViewTable
from synth.region.winning import as_region


@dataclass
class TeamRun:
    """A team's run: ``positions[i]`` each agent's location at round i (rows)."""

    names: tuple[str, ...]
    positions: np.ndarray
    targets: list[int]
    values: list[int]
    receding: np.ndarray
    guard_violations: int
    escapes: int
    decision_seconds: list[float]
    target_policy: str
    fine: object | None = None  # the FineReport of the run on the fine map, if it was tracked

    def to_json(self) -> dict:
        secs = self.decision_seconds
        return {
            "planner": "team greedy (one round ahead, joint moves in W)",
            "agents": list(self.names), "steps": len(self.targets) - 1,
            "target": self.target_policy,
            "guard_violations": self.guard_violations, "escapes": self.escapes,
            "receding_gain_sum": float(self.receding.sum()),
            "receding_gain_mean": float(self.receding[1:].mean()) if len(secs) else 0.0,
            "decisions": len(secs),
            "decision_seconds_median": statistics.median(secs) if secs else 0.0,
            "decision_seconds_p95": float(np.percentile(secs, 95)) if secs else 0.0,
            "fine_map": (self.fine.to_json() if self.fine is not None else
                         {"held": None, "untracked": "the game is played on the map itself "
                                                     "(abstraction none), or no fine run was "
                                                     "asked for"}),
        }


class TeamPatrol:
    """The joint positions, moves, sight and W of a problem's team (or of its one agent)."""

    def __init__(self, problem, winning, views: ViewTable | None = None) -> None:
        from synth.plan.planner import vantage_cells

        self.problem = problem
        self.game = game = problem.game
        team = problem.team
        self.arenas = team.arenas if team is not None else (problem.arena,)
        self.names = team.names if team is not None else ("agent",)
        self.positions = (team.positions if team is not None
                          else np.arange(game.n, dtype=np.int64)[:, None])
        self.team = team
        self.region = as_region(winning)
        self.views = views or ViewTable(problem.grid, vantage_cells(game, problem.grid),
                                        problem.visibility)

    # the joint game, one position at a time ----------------------------------------------------
    def successors(self, p: int) -> np.ndarray:
        """succ_team(p), ascending joint positions (:meth:`synth.model.team.Team.successors`)."""
        if self.team is None:
            am = self.arenas[0].agent_moves
            return np.sort(am.indices[am.indptr[p]:am.indptr[p + 1]])
        return self.team.successors(p)

    def sees(self, p: int, t: int) -> bool:
        return any(bool(a.vis[int(self.positions[p, i]), t]) for i, a in enumerate(self.arenas))

    def observe(self, p: int, v: int, t_next: int) -> int:
        """v' after the target moved to ``t_next`` (the team's pre-move sight)."""
        if self.sees(p, t_next):
            return int(t_next)
        succ = self.game.env_successors(p, v)
        beliefs = succ[succ >= self.game.n]
        if len(beliefs) == 0:
            raise ValueError("the target's move is inconsistent with the team's knowledge")
        return int(beliefs[0])

    def round(self, p: int, v: int, t_next: int, window: list[int]
              ) -> tuple[int, int, float, bool, float]:
        """One round after the target moved to ``t_next``: ``(p', v', receding gain, guard
        held, the decision's seconds)``; the runtime guard checks p' against succ_team(p) and
        W independently of the planner."""
        v_next = self.observe(p, v, t_next)
        t0 = time.perf_counter()
        nxt = self.decide(p, v_next, window)
        seconds = time.perf_counter() - t0
        guarded = nxt in set(self.successors(p).tolist()) and self.region.contains(nxt, v_next)
        gain = float(self.gains(self.omega(window), np.array([nxt]))[0]) / self.views.n_free
        return nxt, v_next, gain, bool(guarded), seconds

    def shield(self, p: int, v_next: int) -> np.ndarray:
        succ = self.successors(p)
        return succ[self.region.winning_for_all(np.array([v_next]), among=succ)]

    def p_k(self, p: int, v: int) -> bool:
        """The requirement in one state (:meth:`synth.model.game.BeliefGame.holds`)."""
        return self.game.holds(p, v)

    # the gain ------------------------------------------------------------------------------------
    def omega(self, window: list[int]) -> np.ndarray:
        return self.views.omega([int(x) for p in window for x in self.positions[p]])

    def gains(self, omega: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        """|V(p'_1) u ... u V(p'_m) minus Omega| for every candidate joint position."""
        rows = self.views.packed(self.positions[candidates, 0])
        for i in range(1, self.positions.shape[1]):
            rows = rows | self.views.packed(self.positions[candidates, i])
        return np.bitwise_count(rows & ~omega).sum(axis=1, dtype=np.int64)

    def decide(self, p: int, v_next: int, window: list[int]) -> int:
        """The safe joint move of largest team gain (module docstring); ``p`` itself when the
        shield is empty (the state was lost already: only a guard violation gets there)."""
        safe = self.shield(p, v_next)
        if len(safe) == 0:
            return p
        g = self.gains(self.omega(window), safe)
        stay = (self.positions[safe] == self.positions[p]).sum(axis=1)
        best = np.lexsort((safe, -stay, -g))[0]
        return int(safe[best])


def patrol(problem, winning, steps: int, target: str = "random", seed: int = 0,
           progress: Callable[[int, int], None] | None = None,
           team: TeamPatrol | None = None, fine=None) -> TeamRun:
    """``steps`` rounds of the team against ``target`` (``random`` or ``evasive``); with
    ``fine`` (a :class:`~synth.plan.fine_track.TeamFineRun`,
    :func:`synth.cli.simulate.team_fine_run`) the run is also played and checked on the fine
    map."""
    if target not in ("random", "evasive"):
        raise ValueError(f"a team patrols against a random or an evasive target, not {target!r}")
    tp = team or TeamPatrol(problem, winning)
    game = problem.game
    rng = np.random.default_rng(seed)
    K = problem.patrol_window
    p = int(game.init_agent)
    starts = game.target_start
    t = int(rng.choice(starts))
    v = int(game.init_values[0]) if len(starts) == 1 else (
        t if tp.sees(p, t) else int(game.init_values[-1]))
    path, targets, values, gains, secs = [p], [t], [v], [0.0], []
    violations = escapes = 0
    tm = game.arena.target_moves
    if fine is not None:
        fine.start(t, v)
    for i in range(steps):
        moves = tm.indices[tm.indptr[t]:tm.indptr[t + 1]]
        if fine is not None:
            moves = fine.target_moves(moves)
        if target == "random":
            t_next = int(rng.choice(moves))
        else:
            t_next = _evasive(tp, p, v, moves, path[-K:], rng)
        nxt, v_next, gain, guarded, seconds = tp.round(p, v, t_next, path[-K:])
        secs.append(seconds)
        violations += not guarded
        gains.append(gain)
        p, t, v = nxt, t_next, v_next
        if fine is not None:
            fine.advance(i + 1, t, v, tp.positions[p])
        escapes += not tp.p_k(p, v)
        path.append(p)
        targets.append(t)
        values.append(v)
        if progress is not None:
            progress(i + 1, steps)
    return TeamRun(tp.names, tp.positions[np.array(path)], targets, values, np.array(gains),
                   violations, escapes, secs, target,
                   fine.report if fine is not None else None)


def _evasive(tp: TeamPatrol, p: int, v: int, moves: np.ndarray, window: list[int],
             rng: np.random.Generator) -> int:
    omega = tp.omega(window)
    keys = []
    for t2 in moves.tolist():
        v2 = tp.observe(p, v, int(t2))
        safe = tp.shield(p, v2)
        top = int(tp.gains(omega, safe).max()) if len(safe) else -1
        keys.append((top, len(safe), v2 < tp.game.n))
    best = min(keys)
    return int(rng.choice([int(t2) for t2, k in zip(moves, keys, strict=True) if k == best]))
