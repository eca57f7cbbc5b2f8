"""Non-uniform blocks as the leaves of a quadtree over the fine map.

The refinement (:mod:`synth.refine.cegar`) starts from the paper's uniform s x s blocks (section
VI) and splits a block into its four quadrants where a counterexample relies on it.  A *leaf* is
an axis-parallel rectangle of map cells ``(r0, c0, h, w)``; its block is the rectangle's free
cells.  Splitting halves both sides (the first half rounded up; a side of length 1 is not cut),
and a quadrant without a free cell is dropped, so the leaves always partition the free cells.
The finest quadtree has one leaf per free cell: the concrete map.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synth.model.abstraction import Partition, label_partition
from synth.model.grid import GridMap

Leaf = tuple[int, int, int, int]  # (r0, c0, h, w)


def quadrants(leaf: Leaf) -> list[Leaf]:
    """The four (two, for a side of length 1) halves of ``leaf``; ``[leaf]`` for a single cell."""
    r0, c0, h, w = leaf
    hs = [(r0, (h + 1) // 2), (r0 + (h + 1) // 2, h // 2)] if h > 1 else [(r0, 1)]
    ws = [(c0, (w + 1) // 2), (c0 + (w + 1) // 2, w // 2)] if w > 1 else [(c0, 1)]
    return [(r, c, hh, ww) for r, hh in hs for c, ww in ws]


@dataclass
class Quadtree:
    """The leaves of a quadtree of rectangles over ``grid`` that hold a free cell; ``unit`` is the
    side of the uniform blocks it started from."""

    grid: GridMap
    leaves: list[Leaf]
    unit: int

    @classmethod
    def uniform(cls, grid: GridMap, block: int) -> Quadtree:
        """The paper's s x s blocks (clipped at the map's edges) that hold a free cell."""
        h, w = grid.shape
        leaves = [(r, c, min(block, h - r), min(block, w - c))
                  for r in range(0, h, block) for c in range(0, w, block)]
        return cls(grid, [lf for lf in leaves if _has_free(grid, lf)], block)

    @classmethod
    def cells(cls, grid: GridMap) -> Quadtree:
        """The finest quadtree: one leaf per free cell (the fine map itself)."""
        r, c = np.nonzero(grid.free)
        return cls(grid, [(int(a), int(b), 1, 1) for a, b in zip(r, c, strict=True)], 1)

    @classmethod
    def from_labels(cls, grid: GridMap, labels: np.ndarray, unit: int = 1) -> Quadtree | None:
        """The quadtree whose leaves are the blocks of a label grid, when every block is the
        free part of a rectangle that holds no other block's cell (else None)."""
        part = label_partition(grid, labels)
        lab = part.label_grid(grid)
        leaves = []
        for m in part.members(grid):
            r, c = np.divmod(m, grid.width)
            leaf = (int(r.min()), int(c.min()), int(r.max() - r.min() + 1),
                    int(c.max() - c.min() + 1))
            box = lab[leaf[0]:leaf[0] + leaf[2], leaf[1]:leaf[1] + leaf[3]]
            if not (len(np.unique(box[box >= 0])) == 1):
                return None
            leaves.append(leaf)
        return cls(grid, leaves, unit)

    @property
    def n(self) -> int:
        return len(self.leaves)

    def label_grid(self) -> np.ndarray:
        """The leaf index of every map cell (-1 on obstacles and outside every leaf)."""
        out = -np.ones(self.grid.shape, dtype=np.int64)
        for i, (r0, c0, h, w) in enumerate(self.leaves):
            out[r0:r0 + h, c0:c0 + w] = i
        out[~self.grid.free] = -1
        return out

    def partition(self) -> tuple[Partition, np.ndarray]:
        """The partition of the leaves (:func:`~synth.model.abstraction.label_partition`, blocks
        numbered by representative cells) and ``block_of_leaf``."""
        labels = self.label_grid()
        part = label_partition(self.grid, labels)
        cells = self.grid.free_cells()
        flat = labels.ravel()[cells]
        block_of_leaf = np.empty(self.n, dtype=np.int64)
        block_of_leaf[flat] = part.block_of_free
        return part, block_of_leaf

    def split(self, which: set[int] | list[int]) -> tuple[Quadtree, dict[int, list[int]]]:
        """A new quadtree with the leaves ``which`` cut into their quadrants (single cells stay);
        returns it and, per old leaf, the indices of its leaves in the new one."""
        which = set(which)
        new: list[Leaf] = []
        children: dict[int, list[int]] = {}
        for i, leaf in enumerate(self.leaves):
            parts = [q for q in quadrants(leaf) if _has_free(self.grid, q)] \
                if i in which else [leaf]
            children[i] = list(range(len(new), len(new) + len(parts)))
            new.extend(parts)
        return Quadtree(self.grid, new, self.unit), children

    def splittable(self, i: int) -> bool:
        return self.leaves[i][2] > 1 or self.leaves[i][3] > 1

    def sizes(self) -> np.ndarray:
        """The number of free cells of every leaf."""
        return np.array([int(self.grid.free[r:r + h, c:c + w].sum())
                         for r, c, h, w in self.leaves], dtype=np.int64)


def _has_free(grid: GridMap, leaf: Leaf) -> bool:
    r0, c0, h, w = leaf
    return bool(grid.free[r0:r0 + h, c0:c0 + w].any())
