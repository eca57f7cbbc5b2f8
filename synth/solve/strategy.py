"""The agent's strategy known from a winning region alone (a slugs backend's W on a large game).

For the safety objective ``G p_k`` W is all a strategy needs: after the target's move to v', any
agent move l -> l' with (l', v') in W keeps the game winning (W is a fixpoint of CPre), so the
strategy is "stay in W" (DESIGN.md section 2, "Planner"; paper V-A).  For objectives with goals
(``GF``, agent goals) staying in W is not enough: a winning strategy also needs the GR(1)
fixpoint's ranks, which only the explicit solver keeps; :attr:`RegionSolution.has_strategy` says
which case holds.

:class:`RegionSolution` offers the part of :class:`synth.solve.explicit.Solution`'s interface
that a winning region can answer, asking every question through
:class:`synth.region.winning.WinningRegion`.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from synth.model.game import BeliefGame
from synth.region.winning import WinningRegion


class RegionSolution:
    """W (as a :class:`WinningRegion`) with the strategy it determines (module docstring)."""

    goal_ranks: list = []
    removed_at = None
    has_ranks = False  # no counter-strategy ranks: the target's adversary plays inside W only

    def __init__(self, game: BeliefGame, region: WinningRegion, objective: str,
                 has_goals: bool, seconds: float = 0.0) -> None:
        self.game = game
        self.region = region
        self.objective = objective
        self.seconds = seconds
        self.has_strategy = objective == "G" and not has_goals

    @property
    def winning(self) -> WinningRegion:
        """W itself (a region, not a matrix: every consumer asks through it)."""
        return self.region

    @cached_property
    def realizable(self) -> bool:
        return all(self.region.contains(a, v) for a, v in self.game.initial_states())

    @cached_property
    def winning_states(self) -> int:
        return self.region.count()

    @cached_property
    def safe(self) -> np.ndarray:
        """p_k on every state (the game's own k)."""
        return self.game.safe

    def safe_moves(self, agent: int, value_next: int, goal: int | None = None,
                   value: int | None = None) -> np.ndarray:
        """Agent moves l' with (l', v') in W (goals are not tracked: see the module)."""
        succ = self.game.agent_successors(agent)
        return succ[self.region.winning_for_all(np.array([value_next]), among=succ)]

    def agent_move(self, agent: int, value_next: int, goal: int = 0,
                   value: int | None = None, prefer_stay: bool = True) -> int:
        """One move inside W (staying when allowed and ``prefer_stay``, else the lowest)."""
        moves = self.safe_moves(agent, value_next)
        if len(moves) == 0:
            raise ValueError(f"no winning move from location {agent} for value {value_next}")
        if prefer_stay and agent in moves:
            return agent
        return int(moves[0])
