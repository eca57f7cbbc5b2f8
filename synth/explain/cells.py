"""Game locations in map coordinates: where a user finds a location of the game on the map.

A location is a free cell of the map (no abstraction) or a block of free cells (paper section VI:
uniform s x s blocks, or the non-uniform blocks of ``abstraction blocks "FILE"``).  Every
explanation names locations by *map* cells (row, col), never by game-grid indices: a block by its
representative cell (the free cell of the block nearest the centre of its bounding box) and its
bounding box of map rows and columns.
"""

from __future__ import annotations

import numpy as np

from synth.compile.problem import Problem


class MapCells:
    """The map cells of every location of ``problem``'s arena."""

    def __init__(self, problem: Problem) -> None:
        grid, arena = problem.grid, problem.arena
        self.team = problem.team  # a team: the agent's index is a joint position
        self.shape = grid.shape
        self.free = grid.free
        h, w = grid.shape
        label = -np.ones(h * w, dtype=np.int64)
        if arena.members is None:  # the game grid is the map: locations are cells
            label[arena.coords[:, 0] * w + arena.coords[:, 1]] = np.arange(arena.n)
        else:
            for i, m in enumerate(arena.members):
                label[np.asarray(m, dtype=np.int64)] = i
        self.label = label.reshape(h, w)
        self.abstract = arena.members is not None
        rep = np.zeros((arena.n, 2), dtype=np.int64)
        box = np.zeros((arena.n, 4), dtype=np.int64)
        rr, cc = np.nonzero(self.label >= 0)
        owner = self.label[rr, cc]
        order = np.argsort(owner, kind="stable")
        rr, cc, owner = rr[order], cc[order], owner[order]
        starts = np.searchsorted(owner, np.arange(arena.n))
        ends = np.searchsorted(owner, np.arange(arena.n), side="right")
        for i in range(arena.n):
            r, c = rr[starts[i]:ends[i]], cc[starts[i]:ends[i]]
            box[i] = (r.min(), c.min(), r.max(), c.max())
            cr, cc0 = (r.min() + r.max()) / 2, (c.min() + c.max()) / 2
            j = int(np.argmin((r - cr) ** 2 + (c - cc0) ** 2))
            rep[i] = (r[j], c[j])
        self.rep = rep
        self.box = box
        self.size = ends - starts

    @property
    def unit(self) -> str:
        """What a location is, in words (plural)."""
        return "blocks" if self.abstract else "cells"

    def cell(self, loc: int) -> list[int]:
        """The representative map cell of ``loc`` as [row, col]."""
        return [int(x) for x in self.rep[loc]]

    def cells(self, locs) -> list[list[int]]:
        return [self.cell(int(i)) for i in np.asarray(locs, dtype=np.int64).ravel()]

    def name(self, loc: int) -> str:
        """``(r, c)`` for a cell; ``the block at map rows a..b, cols c..d`` for a block (the
        bounding box of its free cells)."""
        r, c = self.cell(loc)
        if not self.abstract:
            return f"({r}, {c})"
        r0, c0, r1, c1 = (int(x) for x in self.box[loc])
        return f"the block at map rows {r0}..{r1}, cols {c0}..{c1}"

    def agent_locations(self, agent: int) -> list[int]:
        """The locations of the agent's position: itself, or each team member's."""
        if self.team is None:
            return [int(agent)]
        return [int(x) for x in self.team.positions[agent]]

    def agent_cells(self, agent: int) -> list[list[int]]:
        return [self.cell(x) for x in self.agent_locations(agent)]

    def agent_name(self, agent: int) -> str:
        """``the agent at X``, or for a team ``the agents a1 at X and a2 at Y``."""
        if self.team is None:
            return f"the agent at {self.name(agent)}"
        parts = [f"{nm} at {self.name(x)}"
                 for nm, x in zip(self.team.names, self.agent_locations(agent), strict=True)]
        return "the agents " + ", ".join(parts[:-1]) + " and " + parts[-1]

    def mask(self, locs: np.ndarray) -> np.ndarray:
        """The map cells of a boolean mask (or index list) of locations, as an (h, w) mask."""
        locs = np.asarray(locs)
        if locs.dtype != bool:
            m = np.zeros(len(self.rep), dtype=bool)
            m[locs.astype(np.int64)] = True
            locs = m
        lab = self.label
        return np.where(lab >= 0, locs[np.maximum(lab, 0)], False)
