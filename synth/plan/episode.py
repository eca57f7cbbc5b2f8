"""One play of the belief game, round by round, under the runtime guard (paper VII-A, VII-B).

One round from the agent at l with knowledge v, the target truly at t:

1. the controller may decide before the target moves (the paper's planner decides here, at its
   decision points, from (l, v));
2. the target moves t -> t' (a policy, a script, a person); the observation is made from l:
   v' = "seen at t'" if vis(l, t'), else the belief successor of (l, v) (:func:`observe`);
3. the controller names the agent's move l' (the receding planner decides here, knowing v').

The runtime guard checks every move before it is made: l' must be in succ_a(l) with (l', v') in
W.  A move that fails is counted in ``guard_violations`` and replaced by a move of the winning
strategy (the shielded planners make this impossible, so any count is a bug the caller should
see).  ``guard=False`` executes the move anyway, still counting it: the tests use it to show what
the adversary does to an agent without a shield.

Controllers: :class:`PaperController` (R* and witness paths, paper V-B), :class:`RecedingController`
(re-plans under the shield after every observation, :mod:`synth.plan.receding`) and
:class:`StillController` (the surveillance-only baseline: a winning strategy that keeps still when
it can).  The receding gain of paper VII-A is kept step by step on the vantage map.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from synth.model.game import BeliefGame
from synth.model.grid import GridMap
from synth.model.visibility import VisibilityModel
from synth.plan.fine_track import FineRun
from synth.plan.planner import Decision, PatrolPlanner, vantage_cells
from synth.plan.receding import RecedingPlanner
from synth.plan.shield import Shield, observe, target_moves
from synth.plan.views import ViewTable
from synth.solve.explicit import Solution


class Controller(Protocol):
    """Chooses the agent's moves; ``name`` labels it in results."""

    name: str

    def prepare(self, ep: Episode) -> Decision | None: ...

    def move(self, ep: Episode, value_next: int) -> tuple[int, Decision | None]: ...


@dataclass
class Round:
    """What one round did: the target's move, the new value, the agent's move, the guard."""

    step: int
    target: int
    value: int
    agent: int
    receding_gain: float
    guard_fired: bool
    decision: Decision | None = None


class Episode:
    """A play from the game's initial state (``target``: the target's start, default a random
    one of the game's starts)."""

    def __init__(self, game: BeliefGame, solution: Solution, vantage_map: GridMap,
                 controller: Controller, K: int = 5, seed: int = 0, target: int | None = None,
                 visibility: VisibilityModel | None = None, guard: bool = True,
                 views: ViewTable | None = None, fine: FineRun | None = None) -> None:
        self.game = game
        self.fine = fine
        self.solution = solution
        self.controller = controller
        self.K = K
        self.guard = guard
        self.rng = np.random.default_rng(seed)
        self.shield = Shield(game, solution.winning)
        self.cells = vantage_cells(game, vantage_map)
        self.views = views or ViewTable(vantage_map, self.cells, visibility)
        agent = game.init_agent
        starts = game.target_start
        if target is None:
            target = int(self.rng.choice(starts))
        if len(starts) == 1:
            value = int(game.init_values[0])
        else:
            value = target if game.arena.vis[agent, target] else int(game.init_values[-1])
        self.agents, self.targets, self.values = [agent], [int(target)], [value]
        if fine is not None:
            fine.start(int(target), value)
        self.receding = [0.0]
        self.decisions: list[tuple[int, Decision]] = []
        self.guard_violations = 0

    # the situation a target policy sees ---------------------------------------------------------
    @property
    def agent(self) -> int:
        return self.agents[-1]

    @property
    def target(self) -> int:
        return self.targets[-1]

    @property
    def value(self) -> int:
        return self.values[-1]

    @property
    def steps(self) -> int:
        return len(self.agents) - 1

    @property
    def window(self) -> list[int]:
        """The agent's last K locations: the window Omega of g^K for its next vantage point."""
        return self.agents[-self.K :]

    @property
    def in_winning_region(self) -> bool:
        return self.shield.contains(self.agent, self.value)

    @property
    def escaped(self) -> bool:
        """The surveillance requirement p_k fails in the current state."""
        return not bool(self.solution.safe[self.agent, self.value])

    def legal_target_moves(self) -> np.ndarray:
        """succ_t(target); with a fine run, the blocks the concrete target's cell reaches
        (:meth:`~synth.plan.fine_track.FineRun.target_moves`)."""
        moves = target_moves(self.game, self.target)
        return moves if self.fine is None else self.fine.target_moves(moves)

    # one round ---------------------------------------------------------------------------------
    def step(self, target_next: int) -> Round:
        """Play one round with the target moving to ``target_next`` (``ValueError`` if that is
        not one of succ_t(target))."""
        if int(target_next) not in set(target_moves(self.game, self.target).tolist()):
            raise ValueError(f"location {target_next} is not a target move from {self.target}")
        i = self.steps
        before = self.controller.prepare(self)
        if before is not None:
            self.decisions.append((i, before))
        value_next = observe(self.game, self.agent, self.value, int(target_next))
        nxt, decision = self.controller.move(self, value_next)
        if decision is not None:
            self.decisions.append((i, decision))
        legal = int(nxt) in set(self.game.agent_successors(self.agent).tolist())
        fired = not (legal and self.shield.contains(int(nxt), value_next))
        if fired:
            self.guard_violations += 1
            if self.guard:
                nxt = self._fallback(value_next)
        gain = self.views(self.window, np.array([int(nxt)]))[0] / self.views.n_free
        self.agents.append(int(nxt))
        self.targets.append(int(target_next))
        self.values.append(int(value_next))
        self.receding.append(float(gain))
        if self.fine is not None:
            self.fine.advance(i + 1, int(target_next), int(value_next), int(nxt))
        return Round(i + 1, int(target_next), value_next, int(nxt), float(gain), fired,
                     decision or before)

    def _fallback(self, value_next: int) -> int:
        """The strategy's move (staying if no winning move exists: the state was lost already)."""
        safe = self.shield.moves(self.agent, value_next)
        if len(safe) == 0:
            return self.agent
        return int(self.agent if self.agent in set(safe.tolist()) else safe[0])


class _Goals:
    """The GR(1) goals of a solution, visited in turn: ``current``, ``holds``, ``advance``."""

    def __init__(self, solution: Solution) -> None:
        self.ranks = solution.goal_ranks
        self.current = 0

    def __bool__(self) -> bool:
        return bool(self.ranks)

    def holds(self, agent: int, value: int) -> bool:
        return not self.ranks or self.ranks[self.current][agent, value] <= 1

    def advance(self) -> None:
        if self.ranks:
            self.current = (self.current + 1) % len(self.ranks)


class PaperController:
    """The paper's planner (V-B): at a decision point (no planned steps left, and the current
    goal holds) it takes the argmax of the gain over R* and walks the witness path without
    reacting; with an empty R* it takes the winning move of highest gain after the target's move
    (with goals: the strategy's progress move)."""

    name = "paper"

    def __init__(self, planner: PatrolPlanner, solution: Solution) -> None:
        self.planner = planner
        self.solution = solution
        self.goals = _Goals(solution)
        self.plan: list[int] = []

    def prepare(self, ep: Episode) -> Decision | None:
        if self.plan or not self.goals.holds(ep.agent, ep.value):
            return None
        self.goals.advance()  # this goal holds now: the plan ends by pursuing the next
        d = self.planner.decide(ep.agent, ep.value, ep.agents)
        self.plan = list(d.path)
        return d

    def move(self, ep: Episode, value_next: int) -> tuple[int, Decision | None]:
        if self.plan:
            nxt = self.plan.pop(0)
            if not ep.shield.contains(nxt, value_next):
                self.plan = []  # the guard fires on it (R* makes this impossible)
            return nxt, None
        if self.goals:
            nxt = self.solution.agent_move(ep.agent, value_next, goal=self.goals.current,
                                           value=ep.value)
            if self.goals.holds(ep.agent, ep.value):
                self.goals.advance()
            return nxt, None
        moves = ep.shield.moves(ep.agent, value_next)
        return self.planner.reactive_move(ep.agent, value_next, moves, ep.agents), None


class RecedingController:
    """The receding-horizon planner (:mod:`synth.plan.receding`): a decision after every
    observation.  With goals: free patrol for ``patrol_steps`` rounds after each goal visit,
    then the strategy's progress moves until the goal holds."""

    name = "receding"

    def __init__(self, planner: RecedingPlanner, solution: Solution,
                 patrol_steps: int | None = None) -> None:
        self.planner = planner
        self.solution = solution
        self.goals = _Goals(solution)
        self.patrol_steps = planner.K if patrol_steps is None else patrol_steps
        self.budget = self.patrol_steps

    def prepare(self, ep: Episode) -> Decision | None:
        return None

    def move(self, ep: Episode, value_next: int) -> tuple[int, Decision | None]:
        first = None
        if self.goals:
            if self.goals.holds(ep.agent, ep.value):
                self.goals.advance()
                self.budget = self.patrol_steps
            if self.budget > 0:
                self.budget -= 1
            else:
                first = self.solution.safe_moves(ep.agent, value_next, goal=self.goals.current,
                                                 value=ep.value)
        d = self.planner.plan(ep.agent, value_next, ep.agents, first_moves=first,
                              value=ep.value)
        return d.path[0], d


class StillController:
    """Surveillance only (the paper's baseline): the winning strategy, staying when it can."""

    name = "still"

    def __init__(self, solution: Solution) -> None:
        self.solution = solution
        self.goals = _Goals(solution)

    def prepare(self, ep: Episode) -> Decision | None:
        return None

    def move(self, ep: Episode, value_next: int) -> tuple[int, Decision | None]:
        nxt = self.solution.agent_move(ep.agent, value_next, goal=self.goals.current,
                                       value=ep.value)
        if self.goals and self.goals.holds(ep.agent, ep.value):
            self.goals.advance()
        return nxt, None

