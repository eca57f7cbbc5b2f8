"""The run on the fine map: a simulation's play tracked cell by cell beside the abstract one.

A simulation (:mod:`synth.plan.simulate`) plays the abstract game: the agent at a block l, the
target at a block t, the knowledge v.  The abstraction theorem (docs/semantics.md) says that a
concrete play related to it keeps the spec's requirement on the map itself.  This module plays
that concrete play and checks it at every step, so that a run's "0 guard violations" (which
holds by construction: the planners move inside W) has an independent companion measured on the
fine map:

* the concrete target stands on a cell c of its block; its moves are the blocks of the cells it
  reaches within s * v_t steps on the free cells (a subset of succ_t(t) by the target rule,
  "some cell of the block"), and a policy that is handed :meth:`FineRun.target_moves` picks among
  those.  Inside the chosen block it goes to a reachable cell hidden from the agent when there is
  one (the harder case for the belief), else to any reachable cell;
* the concrete agent stands on a cell a of its block; when the abstract agent moves to l' it goes
  to the cell of l' within s * v_a steps nearest to l''s vantage cell (one exists by the agent
  rule, "for all cells of the block");
* the exact belief B (a set of fine cells) follows the fine observation from a: B' = {c'} when
  a sees c' (fine visibility), else (the cells within s * v_t of B) minus the cells a sees;
* every step checks the relation, B' inside the cells of gamma(v'), and the spec's
  requirement on the fine state (a', B'): for each ``G p_k`` conjunct, at most k units (the
  spec's ``belief unit``, else its blocks) hold a cell of B' that a' does not see (p^psi_k).

A check that fails is a violation of the theorem on this run (a bug to report); a move that the
concrete target cannot make (a scripted or keyboard target naming a block its cell does not
reach) ends the tracking, said in :attr:`FineReport.untracked`, and is not a violation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from synth.model.fine_view import FineView, pick
from synth.model.game import BeliefGame


@dataclass
class FineReport:
    """What the fine-map tracking of one run found."""

    requirement: list[str]
    steps: int = 0
    violations: int = 0
    first_violations: list[str] = field(default_factory=list)
    untracked: str | None = None
    max_hidden_units: int = 0
    max_hidden_cells: int = 0

    @property
    def held(self) -> bool:
        return self.violations == 0

    def to_json(self) -> dict:
        return {"claim": "the spec's requirement held on the fine map at every tracked step",
                "requirement": self.requirement, "held": self.held,
                "steps_tracked": self.steps, "violations": self.violations,
                "first_violations": self.first_violations, "untracked": self.untracked,
                "max_hidden_units": self.max_hidden_units,
                "max_hidden_cells": self.max_hidden_cells}


class FineRun:
    """The concrete companion of one :class:`~synth.plan.episode.Episode` (module docstring).

    ``ks``: the bounds k of the objective's ``G p_k`` conjuncts; ``unit_of_location``: the unit k
    counts of every abstract location (None: the blocks themselves); ``agent_reach`` and
    ``target_reach``: s * v_a and s * v_t in cells; ``vantage``: the vantage cell of every
    location (:func:`~synth.plan.planner.vantage_cells`)."""

    def __init__(self, fv: FineView, game: BeliefGame, ks: list[int],
                 unit_of_location: np.ndarray | None, agent_reach: int, target_reach: int,
                 agent_cell: tuple[int, int], target_start: np.ndarray, vantage: np.ndarray,
                 seed: int = 0) -> None:
        self.fv, self.game, self.ks = fv, game, ks
        self.unit = fv.unit_grid(unit_of_location)
        self.agent_reach, self.target_reach = agent_reach, target_reach
        self.vantage = vantage
        self.rng = np.random.default_rng(seed)
        self.a = agent_cell
        self.target_start = target_start & fv.free
        self.c: tuple[int, int] | None = None
        self.B = np.zeros_like(fv.free)
        self.report = FineReport([f"G p_{k}" for k in ks])
        self._reach: np.ndarray | None = None

    @property
    def tracking(self) -> bool:
        return self.report.untracked is None

    # the start -----------------------------------------------------------------------------
    def start(self, target_block: int, value: int) -> None:
        """The concrete target on a start cell of ``target_block``; its exact belief from the
        agent's start cell; checked against the abstract initial value ``value``."""
        fv = self.fv
        cells = np.argwhere(self.target_start & (fv.block_of == target_block))
        if len(cells) == 0:
            self.report.untracked = (f"no start cell of the target lies in its start block "
                                     f"{self._where(target_block)}")
            return
        self.c = pick(self.rng, cells)
        self.B = fv.initial_belief(self.a, self.c, self.target_start)
        self._check(0, value)

    # one round -----------------------------------------------------------------------------
    def target_moves(self, abstract_moves: np.ndarray) -> np.ndarray:
        """The abstract moves the concrete target can make: blocks of cells within its reach."""
        if not self.tracking or self.c is None:
            return abstract_moves
        self._reach = self.fv.reach(self.c, self.target_reach)
        reached = np.unique(self.fv.block_of[self._reach])
        return abstract_moves[np.isin(abstract_moves, reached)]

    def advance(self, step: int, target_block: int, value: int, agent_block: int) -> None:
        """Round ``step``: the target into ``target_block``, the observation from the agent's
        cell, the agent into ``agent_block``; then the checks against ``value``."""
        if not self._move_target(step, target_block):
            return
        cell = self._follow(step, self.a, self.agent_reach, agent_block, "the agent")
        if cell is None:
            return
        self.a = cell
        self._check(step, value)

    def _move_target(self, step: int, target_block: int) -> bool:
        """The concrete target into ``target_block`` (a hidden cell when it can) and the exact
        belief observed from the agent's cell ``self.a``; False when the tracking ends."""
        if not self.tracking or self.c is None:
            return False
        fv = self.fv
        reach = self._reach if self._reach is not None else fv.reach(self.c, self.target_reach)
        self._reach = None
        into = reach & (fv.block_of == target_block)
        if not into.any():
            self.report.untracked = (f"step {step}: the target's move to block "
                                     f"{self._where(target_block)} has no concrete counterpart "
                                     f"from cell {self.c}")
            return False
        hidden = into & ~fv.V(self.a)
        self.c = pick(self.rng, np.argwhere(hidden if hidden.any() else into))
        self.B = fv.next_belief(self.B, self.a, self.c, self.target_reach)
        return True

    def _follow(self, step: int, here: tuple[int, int], reach: int, block: int, who: str
                ) -> tuple[int, int] | None:
        """The cell of ``block`` within ``reach`` of ``here`` nearest the block's vantage cell;
        None (a failed agent rule, the tracking ends) when there is none."""
        cand = np.argwhere(self.fv.reach(here, reach) & (self.fv.block_of == block))
        if len(cand) == 0:
            self._fail(step, f"no cell of block {self._where(block)} within {who}'s reach from "
                             f"{here} (the agent rule)")
            self.report.untracked = f"step {step}: the concrete agent cannot follow"
            return None
        d = np.abs(cand - self.vantage[block]).sum(axis=1)
        return tuple(int(x) for x in cand[int(np.argmin(d))])  # type: ignore[return-value]

    # the checks ----------------------------------------------------------------------------
    def _check(self, step: int, value: int) -> None:
        fv, rep = self.fv, self.report
        rep.steps += 1
        if not fv.cells_of_blocks(self.game.gamma(value))[self.B].all():
            self._fail(step, "the concrete belief is not inside the abstract one "
                             f"({self.game.describe_value(value)})")
        hidden = self.B & ~fv.V(self.a)
        units = len(np.unique(self.unit[hidden]))
        rep.max_hidden_units = max(rep.max_hidden_units, units)
        rep.max_hidden_cells = max(rep.max_hidden_cells, int(hidden.sum()))
        for k in self.ks:
            if units > k:
                self._fail(step, f"G p_{k}: {units} units hold a possible target cell hidden "
                                 f"from the agent at {self.a}")

    def _fail(self, step: int, why: str) -> None:
        self.report.violations += 1
        if len(self.report.first_violations) < 5:
            self.report.first_violations.append(f"step {step}: {why}")

    def _where(self, block: int) -> tuple[int, ...]:
        return tuple(int(x) for x in self.game.arena.coords[block])


class TeamFineView(FineView):
    """The fine map as a team sees it: one :class:`FineView` per agent (its own line of sight,
    the sensors folded in); a view of a joint position (a tuple of the agents' cells) is the
    union of the agents' views."""

    def __init__(self, members: list[FineView]) -> None:
        first = members[0]
        self.__dict__.update({k: v for k, v in first.__dict__.items() if k != "_views"})
        self.members = members
        self._views = {}

    def V(self, cell) -> np.ndarray:  # type: ignore[override]
        if cell not in self._views:
            out = np.zeros_like(self.free)
            for fv, c in zip(self.members, cell, strict=True):
                out |= fv.V(c)
            self._views[cell] = out
        return self._views[cell]


class TeamFineRun(FineRun):
    """The concrete companion of a team's patrol (:mod:`synth.plan.team_patrol`): the agents on
    cells of their blocks, each following its block within its own reach (``agent_reach[i]``)
    to the cell nearest the block's vantage cell; the exact belief under the team's union of
    views; the same checks as :class:`FineRun`."""

    def __init__(self, fv: TeamFineView, game: BeliefGame, ks: list[int],
                 unit_of_location: np.ndarray | None, agent_reach: list[int],
                 target_reach: int, agent_cells: list[tuple[int, int]],
                 target_start: np.ndarray, vantage: np.ndarray, seed: int = 0) -> None:
        super().__init__(fv, game, ks, unit_of_location, 0, target_reach,
                         tuple(agent_cells), target_start, vantage, seed)  # type: ignore[arg-type]
        self.reaches = list(agent_reach)

    def advance(self, step: int, target_block: int, value: int,  # type: ignore[override]
                agent_blocks) -> None:
        """Round ``step``: the target into ``target_block``, the observation from the agents'
        cells, each agent i into ``agent_blocks[i]``; then the checks against ``value``."""
        if not self._move_target(step, target_block):
            return
        cells = []
        for i, block in enumerate(np.asarray(agent_blocks).tolist()):
            cell = self._follow(step, self.a[i], self.reaches[i], block,  # type: ignore[index]
                                f"agent {i + 1}")
            if cell is None:
                return
            cells.append(cell)
        self.a = tuple(cells)  # type: ignore[assignment]
        self._check(step, value)
