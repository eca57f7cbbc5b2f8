"""The surveillance-constrained patrol planner (paper V, Problem 2).

At a decision point in state (l, b) the next vantage point is

    l* = argmax_{l' in R*(l, b)} g^K(l'; Omega)

where g^K is the gain of paper eq. 1 over the last K vantage points (exact or from the CNN) and R*
the maximal reach set over the winning region W (:mod:`synth.region.reach`).  The agent walks the
witness path to l* without reacting to the target, then decides again.  If R* is empty the agent
takes a winning-strategy move instead (staying when that is winning).

The planner receives the gain as a function ``gain(free, seen, candidates) -> array`` on the
*vantage map* (``candidates`` is a boolean mask of the cells that will be read; an exact gain
computes only those, a CNN may ignore it, and the hybrid of ``gain_model`` proposes its best cells
among them to the exact gain):
the game's own grid, or for a block abstraction the fine map, where every abstract location is
represented by the free cell of its block nearest the block's centre.  ``synth`` never imports
``gain_model``; the CLI passes the CNN in.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from synth.model.gain import window_seen
from synth.model.game import BeliefGame
from synth.model.grid import GridMap
from synth.region.reach import maximal_reach_set

GainFunction = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def vantage_cells(game: BeliefGame, vantage_map: GridMap) -> np.ndarray:
    """The (row, col) on the vantage map that stands for every location of the game."""
    arena = game.arena
    if arena.members is None:
        return arena.coords.copy()
    out = np.zeros((arena.n, 2), dtype=np.int64)
    s = arena.block
    w = vantage_map.width
    for i, members in enumerate(arena.members):
        r, c = np.divmod(members, w)
        br, bc = arena.coords[i]
        centre = np.array([br * s + (s - 1) / 2, bc * s + (s - 1) / 2])
        d = (r - centre[0]) ** 2 + (c - centre[1]) ** 2
        j = int(np.argmin(d))
        out[i] = (r[j], c[j])
    return out


@dataclass
class Decision:
    goal: int
    path: list[int]
    reach_set: np.ndarray
    gain: float
    seconds: float
    gain_map: np.ndarray | None = None


class PatrolPlanner:
    def __init__(self, game: BeliefGame, winning: np.ndarray, vantage_map: GridMap,
                 gain: GainFunction, K: int = 5, reach_mode: str = "paper",
                 watched: np.ndarray | None = None) -> None:
        self.game = game
        self.watched = watched  # the cells the static sensors see at every step
        self.winning = winning
        self.vantage_map = vantage_map
        self.gain = gain
        self.K = K
        self.reach_mode = reach_mode
        self.cells = vantage_cells(game, vantage_map)

    def seen(self, history: list[int]) -> np.ndarray:
        """Omega: cells of the vantage map seen from the last K vantage points (and those the
        static sensors watch)."""
        pts = [tuple(self.cells[loc]) for loc in history]
        seen = window_seen(self.vantage_map.free, pts, self.K)
        return seen if self.watched is None else seen | self.watched

    def decide(self, agent: int, value: int, history: list[int]) -> Decision:
        t0 = time.perf_counter()
        R = maximal_reach_set(self.game, self.winning, agent, value, mode=self.reach_mode)
        cand = R.cells
        if len(cand) == 0:
            return Decision(agent, [], cand, 0.0, time.perf_counter() - t0)
        scores, gmap = self.scores(cand, history)
        best = int(cand[int(np.argmax(scores))])
        return Decision(best, R.path_to(best), cand, float(scores.max()),
                        time.perf_counter() - t0, gmap)

    def scores(self, locations: np.ndarray, history: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """g^K at the vantage cells of ``locations`` (and the whole gain map computed)."""
        mask = np.zeros(self.vantage_map.shape, dtype=bool)
        mask[self.cells[locations, 0], self.cells[locations, 1]] = True
        gmap = np.asarray(self.gain(self.vantage_map.free, self.seen(history), mask), dtype=float)
        return gmap[self.cells[locations, 0], self.cells[locations, 1]], gmap

    def reactive_move(self, agent: int, value_next: int, moves: np.ndarray,
                      history: list[int]) -> int:
        """When R* is empty: the winning move (already filtered into ``moves``) with most gain."""
        scores, _ = self.scores(moves, history)
        return int(moves[int(np.argmax(scores))])
