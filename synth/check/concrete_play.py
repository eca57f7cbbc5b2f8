"""The soundness claim sampled along concrete plays, where the concrete game is too large to solve.

Solving the concrete game explicitly (:mod:`synth.check.soundness`) needs memory in proportion
to its environment edges, about (fine cells)^2 times the target's moves.  Above that we sample the
steps of the simulation argument of docs/semantics.md instead: a concrete target moves on the fine
map (random or evasive, up to s * v_t cells per step), the concrete agent tracks its exact belief
B (a set of fine cells) and copies the abstract strategy: the abstract agent picks a block A'
with (A', w') in W_psi (for GR(1) objectives a move that makes progress towards the current goal
when there is one), the concrete agent walks to a random cell of A' within s * v_a steps.  Every
step checks

* the relation: B lies inside the cells of gamma_psi(w') and the observation has an abstract
  counterpart ("exists" rule); a concrete move into A' exists ("for all" rule);
* each conjunct's label: where the abstract label holds at (A', w'), the concrete one holds at
  (a', B) (p^psi_k: at most k blocks hold a possible, hidden target cell; a goal: a' is a cell
  of a goal block).

A failure is a violation, recorded with its play as a counter-play.  Plays start at the initial
state when it is winning, else at random winning abstract states (then with the agent on a random
cell of its block and the largest related belief).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from synth.model.fine_view import FineView, pick
from synth.model.game import BeliefGame
from synth.model.grid import GridMap
from synth.model.visibility import VisibilityModel
from synth.solve.explicit import Solution

HOW = ("plays from the initial state (or random abstract winning states when it is not winning); "
       "the target random on even plays, evasive (prefers hidden cells) on odd ones; the agent "
       "copies a random winning abstract move (towards the current goal for GR(1) objectives) "
       "to a random cell of the chosen block")


@dataclass
class PlayReport:
    plays: int
    steps: int
    violations: int
    first_violations: list[str] = field(default_factory=list)
    counter_play: dict | None = None
    max_hidden_blocks: int = 0
    max_hidden_cells: int = 0

    @property
    def sound(self) -> bool:
        return self.violations == 0

    def to_json(self) -> dict:
        return {"plays": self.plays, "steps": self.steps, "violations": self.violations,
                "first_violations": self.first_violations,
                "max_hidden_blocks": self.max_hidden_blocks,
                "max_hidden_cells": self.max_hidden_cells}


@dataclass(frozen=True)
class Label:
    """A conjunct's label on both sides: the abstract matrix, and the concrete test
    ``holds(fine_view, agent_cell, belief) -> bool``."""

    name: str
    abstract: np.ndarray
    holds: Callable[[FineView, tuple[int, int], np.ndarray], bool]


def surveillance_label(name: str, abstract: np.ndarray, k: int, units: np.ndarray | None
                       ) -> Label:
    """p_k abstractly, p^psi_k concretely: at most k units (``units[b]`` of each location b, the
    spec's ``belief unit``; the locations themselves when None) hold a cell of the belief that
    the agent does not see."""
    grids: dict[int, np.ndarray] = {}

    def holds(fv: FineView, a: tuple[int, int], B: np.ndarray) -> bool:
        if id(fv) not in grids:
            grids[id(fv)] = fv.unit_grid(units)
        unit = grids[id(fv)]
        hidden = B & ~fv.V(a)
        return len(np.unique(unit[hidden])) <= k

    return Label(name, abstract, holds)


def goal_label(name: str, abstract_mask: np.ndarray, n_values: int) -> Label:
    """``agent in S`` abstractly (blocks inside S), the agent on a cell of such a block
    concretely."""

    def holds(fv: FineView, a: tuple[int, int], B: np.ndarray) -> bool:
        return bool(abstract_mask[fv.block_of[a]])

    return Label(name, np.repeat(abstract_mask[:, None], n_values, axis=1), holds)


class _Play:
    """One concrete play with its abstract companion."""

    def __init__(self, fv: FineView, game: BeliefGame, solution: Solution,
                 rng: np.random.Generator) -> None:
        self.fv, self.game, self.solution, self.rng = fv, game, solution, rng
        self.goal = 0
        self.trace: list[dict] = []

    def start_initial(self, agent_cell: tuple[int, int], start_cells: np.ndarray,
                      target_start: np.ndarray) -> None:
        """The concrete initial state and its related abstract initial state."""
        fv, game = self.fv, self.game
        self.a, self.A = agent_cell, game.init_agent
        self.t = pick(self.rng, start_cells)
        if len(start_cells) == 1:
            self.B, self.w = fv.singleton(self.t), int(game.init_values[0])
            return
        self.B = fv.initial_belief(self.a, self.t, target_start)
        T = int(fv.block_of[self.t])
        self.w = T if game.arena.vis[self.A, T] else int(game.init_values[-1])

    def start_anywhere(self, winning: np.ndarray) -> None:
        """A random winning abstract state and a related concrete one."""
        fv, game = self.fv, self.game
        states = np.argwhere(winning)
        A, w = (int(x) for x in states[self.rng.integers(len(states))])
        self.A, self.w = A, w
        self.a = pick(self.rng, np.argwhere(fv.block_of == A))
        self.B = fv.cells_of_blocks(game.gamma(w))
        self.t = pick(self.rng, np.argwhere(self.B))
        if w < game.n:
            self.B = fv.singleton(self.t)

    def record(self) -> None:
        self.trace.append({"agent": list(self.a), "target": list(self.t),
                           "abstract_agent_block": [int(x) for x in
                                                    self.game.arena.coords[self.A]],
                           "abstract_knowledge": self.game.describe_value(self.w)})

    def _observe(self, T: int) -> tuple[int | None, str]:
        """The abstract successor value matching the concrete observation of a target now in
        block T ("seen at T" if vis_psi(A, T), else the belief successor)."""
        game = self.game
        succ = game.env_successors(self.A, self.w)
        if game.arena.vis[self.A, T]:
            w2 = T
        else:
            beliefs = succ[succ >= game.n]
            if len(beliefs) == 0:
                return None, "the target hides concretely, but the abstract game has no belief"
            w2 = int(beliefs[0])
        if w2 not in set(succ.tolist()):
            return None, "the observation has no abstract counterpart"
        return w2, ""

    def _abstract_move(self, w2: int) -> int | None:
        sol, A = self.solution, self.A
        moves = sol.safe_moves(A, w2)
        if sol.goal_ranks:
            n_goals = len(sol.goal_ranks)
            if sol.goal_ranks[self.goal][A, self.w] <= 1:
                self.goal = (self.goal + 1) % n_goals
            progress = sol.safe_moves(A, w2, goal=self.goal, value=self.w)
            moves = progress if len(progress) else moves
        if len(moves) == 0:
            return None
        return int(moves[self.rng.integers(len(moves))])

    def step(self, target_reach: int, agent_reach: int, evasive: bool, labels: list[Label]
             ) -> list[str]:
        """One round; returns the failures (empty when every check passed)."""
        fv = self.fv
        Va = fv.V(self.a)
        options = np.argwhere(fv.reach(self.t, target_reach))
        if evasive:
            hidden = options[~Va[options[:, 0], options[:, 1]]]
            options = hidden if len(hidden) else options
        self.t = pick(self.rng, options)
        self.B = fv.next_belief(self.B, self.a, self.t, target_reach)
        w2, why = self._observe(int(fv.block_of[self.t]))
        if w2 is None:
            return [why]
        failures = []
        if not fv.cells_of_blocks(self.game.gamma(w2))[self.B].all():
            failures.append("the concrete belief is not inside the abstract one")
        A2 = self._abstract_move(w2)
        if A2 is None:
            return failures + ["the abstract state has no winning move (it left W_psi)"]
        cand = np.argwhere(fv.reach(self.a, agent_reach) & (fv.block_of == A2))
        if len(cand) == 0:
            return failures + ["no concrete move into the chosen block (the 'for all' rule)"]
        self.a, self.A, self.w = pick(self.rng, cand), A2, w2
        self.record()
        for lab in labels:
            if lab.abstract[self.A, self.w] and not lab.holds(fv, self.a, self.B):
                failures.append(f"{lab.name} holds abstractly but not concretely")
        return failures


def concrete_plays(fine: GridMap, game: BeliefGame, solution: Solution, agent_speed: int,
                   target_speed: int, labels: list[Label],
                   visibility: VisibilityModel | None = None, plays: int = 4, steps: int = 40,
                   seed: int = 0, target_start: np.ndarray | None = None,
                   agent_cell: tuple[int, int] | None = None, fine_view: FineView | None = None,
                   progress=None) -> PlayReport:
    """Run ``plays`` concrete plays of ``steps`` steps (module docstring) copying the abstract
    strategy of ``solution`` and checking the relation and every label of ``labels``."""
    s = game.arena.block
    fv = fine_view or FineView(fine, game.arena, visibility)
    W = solution.winning
    rng = np.random.default_rng(seed)
    report = PlayReport(plays, 0, 0)
    if target_start is None:
        target_start = fv.cells_of_blocks(np.isin(np.arange(game.n), game.target_start))
    start_cells = np.argwhere(target_start & fv.free)
    if agent_cell is None:
        agent_cell = divmod(int(game.arena.members[game.init_agent][0]), fv.width)
    from_initial = solution.realizable
    for i in range(plays):
        play = _Play(fv, game, solution, rng)
        if from_initial:
            play.start_initial(agent_cell, start_cells, target_start)
        else:
            play.start_anywhere(W)
        play.record()
        for step in range(steps):
            report.steps += 1
            failures = play.step(s * target_speed, s * agent_speed, i % 2 == 1, labels)
            hidden = play.B & ~fv.V(play.a)
            report.max_hidden_blocks = max(report.max_hidden_blocks,
                                           len(np.unique(fv.block_of[hidden])))
            report.max_hidden_cells = max(report.max_hidden_cells, int(hidden.sum()))
            if failures:
                report.violations += len(failures)
                if len(report.first_violations) < 5:
                    report.first_violations.append(
                        f"play {i} step {step}: {'; '.join(failures)}")
                if report.counter_play is None:
                    report.counter_play = {"play": play.trace, "failures": failures,
                                           "target_policy": "evasive" if i % 2 else "random",
                                           "seed": seed, "play_index": i}
                break
        if progress is not None:
            progress(i + 1, plays)
    return report
