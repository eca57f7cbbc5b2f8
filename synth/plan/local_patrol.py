"""The decentralized team at play: every agent follows its own local game's strategy, and the
composition theorem is checked on the real play, step by step (docs/teams.md, "Decentralized
synthesis").

The play is on the team's arena: the target moves by succ_t (random or evasive), and every agent
i observes it through its local game only:

* its local observation is the target's location when it is in L_i or O_i and agent i sees it
  (O_i always), ``out`` when it is beyond them, else the local belief successor;
* it moves to a local move inside its local W for that observation (:func:`local_move`): the
  one whose view adds most to what it saw over the last K rounds, ties to staying.  No agent
  knows the others' positions or observations.

Checked at every step, independently of the local games:

* **the local model.** Each agent's local observation must be one of its local game's
  environment successors (the projection of the real play is a play of the local game).  A
  mismatch is a violation of the theorem's model;
* **the global claim.** The team's exact knowledge K of the target follows the real play: {t'}
  when some agent sees t', else succ_t(K) minus the team's view.  Its hidden part from the
  agents' new locations must hold at most k units (the spec's ``belief unit``, else locations).
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field

import numpy as np

from synth.model.local import LocalGame, local_games
from synth.solve.explicit import solve


@dataclass
class LocalRun:
    """A decentralized team's play and what the checks found."""

    names: tuple[str, ...]
    steps: int
    target: str
    model_violations: int = 0
    claim_violations: int = 0
    max_hidden: int = 0
    first_violations: list[str] = field(default_factory=list)
    decision_seconds: list[float] = field(default_factory=list)

    def to_json(self) -> dict:
        secs = self.decision_seconds
        return {
            "planner": "decentralized: each agent's local strategy",
            "agents": list(self.names), "steps": self.steps, "target": self.target,
            "claim": "the team's exact knowledge held at most k hidden units at every step",
            "held": self.model_violations == 0 and self.claim_violations == 0,
            "model_violations": self.model_violations,
            "claim_violations": self.claim_violations, "max_hidden_units": self.max_hidden,
            "first_violations": self.first_violations,
            "decision_seconds_median": statistics.median(secs) if secs else 0.0,
        }

    def fail(self, kind: str, why: str) -> None:
        setattr(self, kind, getattr(self, kind) + 1)
        if len(self.first_violations) < 5:
            self.first_violations.append(why)


class LocalAgent:
    """One agent playing its local game (module docstring)."""

    def __init__(self, lg: LocalGame, arena, K: int) -> None:
        self.lg, self.game, self.K = lg, lg.game, K
        self.winning = solve(lg.game).winning
        self.arena = arena  # the agent's own arena on the team's locations (for its views)
        self.local_of = -np.ones(arena.n, dtype=np.int64)
        self.local_of[lg.locations] = np.arange(len(lg.locations))
        self.loc = int(lg.game.init_agent)  # local index
        self.history = [self.loc]

    @property
    def location(self) -> int:
        """The team arena's location of the agent."""
        return int(self.lg.locations[self.loc])

    def observe(self, value: int, t_next: int) -> int:
        """The local observation of the target's move to ``t_next`` (module docstring)."""
        j = int(self.local_of[t_next])
        game = self.game
        if j < 0:
            return self.lg.out
        if game.arena.vis[self.loc, j]:
            return j
        succ = game.env_successors(self.loc, value)
        beliefs = succ[succ >= game.n]
        return int(beliefs[0]) if len(beliefs) else -1

    def move(self, value_next: int) -> int:
        succ = self.game.agent_successors(self.loc)
        safe = succ[self.winning[succ, value_next]]
        if len(safe) == 0:
            return self.loc
        seen = np.zeros(self.arena.n, dtype=bool)
        for x in self.history[-self.K:]:
            seen |= self.arena.vis[int(self.lg.locations[x])]
        gains = np.array([int((self.arena.vis[int(self.lg.locations[x])] & ~seen).sum())
                          for x in safe])
        best = np.lexsort((safe, safe != self.loc, -gains))[0]
        self.loc = int(safe[best])
        self.history.append(self.loc)
        return self.loc


def play_decentralized(problem, steps: int, target: str = "random", seed: int = 0
                       ) -> LocalRun:
    """``steps`` rounds of the decentralized team of ``problem`` (its regions of
    responsibility) against a random or an evasive target, with the checks of the module
    docstring.  The evasive target picks the move after which the team's exact knowledge hides
    most units (ties at random)."""
    if target not in ("random", "evasive"):
        raise ValueError(f"a decentralized team plays a random or an evasive target, not "
                         f"{target!r}")
    team, game = problem.team, problem.game
    K = problem.patrol_window
    agents = [LocalAgent(lg, team.arenas[i], K) for i, lg in enumerate(local_games(problem))]
    rng = np.random.default_rng(seed)
    tm = game.arena.target_moves
    units = game.units if game.units is not None else np.arange(game.n)
    run = LocalRun(tuple(team.names), steps, target)
    t = int(rng.choice(game.target_start))

    def team_view(locs: list[int]) -> np.ndarray:
        out = np.zeros(game.n, dtype=bool)
        for a, loc in zip(team.arenas, locs, strict=True):
            out |= a.vis[loc]
        return out

    locs = [a.location for a in agents]
    view = team_view(locs)
    start = np.zeros(game.n, dtype=bool)
    start[game.target_start] = True
    K_team = np.zeros(game.n, dtype=bool)
    if view[t] or len(game.target_start) == 1:
        K_team[t] = True
    else:
        K_team = start & ~view
    values = [int(a.game.init_values[0]) if len(a.game.init_values) == 1 else
              _initial_local(a, t) for a in agents]
    for step in range(1, steps + 1):
        moves = tm.indices[tm.indptr[t]:tm.indptr[t + 1]]
        if target == "random":
            t_next = int(rng.choice(moves))
        else:
            t_next = _evasive(moves, K_team, view, tm, units, rng)
        t0 = time.perf_counter()
        for i, a in enumerate(agents):
            v2 = a.observe(values[i], t_next)
            if v2 < 0 or v2 not in set(a.game.env_successors(a.loc, values[i]).tolist()):
                run.fail("model_violations", f"step {step}: agent {a.lg.name}'s observation "
                                             "is not a move of its local game")
                v2 = max(v2, 0)
            values[i] = v2
            a.move(v2)
        run.decision_seconds.append(time.perf_counter() - t0)
        # the team's exact knowledge, observed from the pre-move view
        if view[t_next]:
            K_team = np.zeros(game.n, dtype=bool)
            K_team[t_next] = True
        else:
            reach = np.asarray(tm[np.flatnonzero(K_team)].sum(axis=0)).ravel() > 0
            K_team = reach & ~view
        locs = [a.location for a in agents]
        view = team_view(locs)
        hidden = len(np.unique(units[K_team & ~view]))
        run.max_hidden = max(run.max_hidden, hidden)
        if hidden > game.k:
            run.fail("claim_violations", f"step {step}: the team's knowledge hides {hidden} "
                                         f"units > k = {game.k}")
        t = t_next
    return run


def _initial_local(a: LocalAgent, t: int) -> int:
    """The local initial value matching the target's real start ``t``."""
    j = int(a.local_of[t])
    vals = a.game.init_values
    if j < 0:
        return a.lg.out
    if j in set(vals.tolist()):
        return j
    beliefs = vals[vals >= a.game.n]
    return int(beliefs[0]) if len(beliefs) else int(vals[0])


def _evasive(moves: np.ndarray, K_team: np.ndarray, view: np.ndarray, tm, units: np.ndarray,
             rng: np.random.Generator) -> int:
    """The target's move after which the team's knowledge (seen from the current view) hides
    most units; a move into the view hides none."""
    scores = []
    reach = np.asarray(tm[np.flatnonzero(K_team)].sum(axis=0)).ravel() > 0
    hidden_units = len(np.unique(units[reach & ~view]))
    for t2 in moves.tolist():
        scores.append(0 if view[t2] else hidden_units)
    best = max(scores)
    return int(rng.choice([t2 for t2, s in zip(moves.tolist(), scores, strict=True)
                           if s == best]))
