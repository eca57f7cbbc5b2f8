"""The fine map as a concrete play sees it: free cells, the block of every cell, fields of view
computed once per cell, and the cells a mover reaches in a number of steps.

Shared by the sampled plays of ``synth check`` (:mod:`synth.check.concrete_play`) and the fine
run beside a simulation (:mod:`synth.plan.fine_track`).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from synth.model.abstraction import blocks_of_cells
from synth.model.arena import Arena
from synth.model.grid import GridMap
from synth.model.visibility import VisibilityModel, visible_from, watched_cells

CROSS = ndimage.generate_binary_structure(2, 1)


def ball(free: np.ndarray, seed: np.ndarray, radius: int) -> np.ndarray:
    """The free cells within ``radius`` 4-connected steps of ``seed`` (through free cells)."""
    return ndimage.binary_dilation(seed, CROSS, iterations=radius, mask=free) | seed


class FineView:
    """The fine map as the plays see it: free cells, the block of every cell (-1 off free
    cells), and fields of view computed once per cell (shared by every claim's plays).  A view
    is the team's: the agent's own and the cells the static sensors watch."""

    def __init__(self, fine: GridMap, abstract: Arena, visibility: VisibilityModel | None
                 ) -> None:
        self.free = fine.free
        self.width = fine.width
        self.visibility = visibility
        block_of_free = blocks_of_cells(abstract, fine)
        grid = -np.ones(self.free.size, dtype=np.int64)
        grid[fine.free_cells()] = block_of_free
        self.block_of = grid.reshape(self.free.shape)
        self.watched = watched_cells(self.free, visibility)
        self._views: dict[tuple[int, int], np.ndarray] = {}

    def V(self, cell: tuple[int, int]) -> np.ndarray:
        if cell not in self._views:
            self._views[cell] = visible_from(self.free, cell, self.visibility) | self.watched
        return self._views[cell]

    def singleton(self, cell: tuple[int, int]) -> np.ndarray:
        out = np.zeros_like(self.free)
        out[cell] = True
        return out

    def reach(self, cell: tuple[int, int], radius: int) -> np.ndarray:
        """The free cells a mover on ``cell`` reaches within ``radius`` steps."""
        return ball(self.free, self.singleton(cell), radius)

    def initial_belief(self, agent: tuple[int, int], target: tuple[int, int],
                       start: np.ndarray) -> np.ndarray:
        """The target's exact belief at the start: its cell when the agent sees it or when it
        has one start cell, else the start cells (``start``, free) the agent does not see."""
        Va = self.V(agent)
        if Va[target] or int(start.sum()) == 1:
            return self.singleton(target)
        return start & self.free & ~Va

    def next_belief(self, belief: np.ndarray, agent: tuple[int, int],
                    target: tuple[int, int], radius: int) -> np.ndarray:
        """The exact belief after the target moved to ``target`` (``radius``: its reach),
        observed from ``agent``: the target's cell when seen, else the cells within reach of
        ``belief`` that the agent does not see."""
        Va = self.V(agent)
        if Va[target]:
            return self.singleton(target)
        return ball(self.free, belief, radius) & ~Va

    def unit_grid(self, units: np.ndarray | None) -> np.ndarray:
        """The unit k counts of every cell (-1 off free cells): ``units[b]`` of the cell's block
        b (the spec's ``belief unit``), or the block itself when ``units`` is None."""
        if units is None:
            return self.block_of
        return np.where(self.block_of >= 0, units[np.maximum(self.block_of, 0)], -1)

    def cells_of_blocks(self, blocks: np.ndarray) -> np.ndarray:
        """The free cells of the blocks where ``blocks`` (a mask over blocks) is True."""
        return blocks[np.maximum(self.block_of, 0)] & (self.block_of >= 0)


def pick(rng: np.random.Generator, cells: np.ndarray) -> tuple[int, int]:
    """One of ``cells`` (rows of (r, c)) uniformly at random."""
    return tuple(int(x) for x in cells[rng.integers(len(cells))])  # type: ignore[return-value]
