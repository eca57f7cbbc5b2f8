"""The abstract arena of a quadtree, rebuilt after every split from what the blocks it keeps
already know.

The rules are those of every partition (paper section VI; :mod:`synth.model.abstraction`):
agent moves "for all" cells of the block, target moves "exists", visibility "for all" pairs.  They
are read off the fine arena (the map at the fine speeds, its visibility table), one block at a
time:

* the cells seen by every cell of a block, S(A) = AND over a in A of V(a); then
  vis_psi(A, T) iff T lies inside S(A);
* the cells with a fine move into a block, Z(B) = the union of succ(b) over b in B (moves are
  symmetric); then A -> B for the agent iff A lies inside Z_a(B), and for the target iff A meets
  Z_t(B).

S and Z depend on the block alone, so they are kept per leaf: after a split only the new leaves
are computed, and the relations of the whole partition are counted again from them (sparse
counts, no field of view).  The result equals :func:`~synth.model.abstraction.partition_arena`
of the same partition (tested), which computes the same rules by other means (fields of view
and dilations).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from synth.model.arena import Arena
from synth.model.grid import GridMap
from synth.refine.quadtree import Leaf, Quadtree


class ArenaBuilder:
    """Abstract arenas of successive quadtrees over one fine arena (module docstring).

    ``fine`` is the concrete arena of ``grid`` at the fine speeds (locations = free cells in
    ``grid.free_cells()`` order)."""

    def __init__(self, grid: GridMap, fine: Arena) -> None:
        self.grid = grid
        self.fine = fine
        self.cells = grid.free_cells()
        self.pos = -np.ones(grid.height * grid.width, dtype=np.int64)
        self.pos[self.cells] = np.arange(len(self.cells))
        self._am = fine.agent_moves.tocsr()
        self._tm = fine.target_moves.tocsr()
        self._seen: dict[Leaf, np.ndarray] = {}
        self._zone_a: dict[Leaf, np.ndarray] = {}
        self._zone_t: dict[Leaf, np.ndarray] = {}
        self.computed = 0  # leaves whose S and Z were computed (the others were reused)

    def leaf_cells(self, leaf: Leaf) -> np.ndarray:
        """The positions (in free-cell order) of the leaf's free cells."""
        r0, c0, h, w = leaf
        rr, cc = np.mgrid[r0:r0 + h, c0:c0 + w]
        p = self.pos[(rr * self.grid.width + cc).ravel()]
        return p[p >= 0]

    def _learn(self, leaf: Leaf) -> None:
        if leaf in self._seen:
            return
        cells = self.leaf_cells(leaf)
        self._seen[leaf] = np.logical_and.reduce(self.fine.vis[cells], axis=0)
        self._zone_a[leaf] = np.unique(self._am[cells].indices)
        self._zone_t[leaf] = np.unique(self._tm[cells].indices)
        self.computed += 1

    def forget(self, keep: list[Leaf]) -> None:
        """Drop what is known about leaves not in ``keep`` (memory)."""
        k = set(keep)
        for d in (self._seen, self._zone_a, self._zone_t):
            for leaf in [x for x in d if x not in k]:
                del d[leaf]

    def arena(self, tree: Quadtree, name: str) -> tuple[Arena, np.ndarray]:
        """The abstract arena of ``tree`` and ``block_of_leaf`` (blocks numbered as by
        :func:`~synth.model.abstraction.label_partition`)."""
        part, block_of_leaf = tree.partition()
        nb = part.n
        for leaf in tree.leaves:
            self._learn(leaf)
        block_of = part.block_of_free
        sizes = np.bincount(block_of, minlength=nb)
        leaf_of_block = np.empty(nb, dtype=np.int64)
        leaf_of_block[block_of_leaf] = np.arange(tree.n)
        rows_a, cols_a, rows_t, cols_t = [], [], [], []
        for b in range(nb):
            leaf = tree.leaves[leaf_of_block[b]]
            ca = np.bincount(block_of[self._zone_a[leaf]], minlength=nb)
            src = np.flatnonzero(ca == sizes)
            rows_a.append(src)
            cols_a.append(np.full(len(src), b))
            src = np.unique(block_of[self._zone_t[leaf]])
            rows_t.append(src)
            cols_t.append(np.full(len(src), b))
        agent = _csr(rows_a, cols_a, nb)
        target = _csr(rows_t, cols_t, nb)
        order = np.argsort(block_of, kind="stable")
        starts = np.searchsorted(block_of[order], np.arange(nb))
        seen = np.stack([self._seen[tree.leaves[leaf_of_block[b]]] for b in range(nb)])
        vis = np.logical_and.reduceat(seen[:, order], starts, axis=1)
        vis &= vis.T
        arena = Arena(shape=part.shape, coords=part.coords.copy(), agent_moves=agent,
                      target_moves=target, vis=vis, name=name, block=1,
                      fine_shape=self.grid.shape, members=part.members(self.grid))
        return arena, block_of_leaf


def _csr(rows: list[np.ndarray], cols: list[np.ndarray], n: int) -> sp.csr_matrix:
    r, c = np.concatenate(rows), np.concatenate(cols)
    out = sp.csr_matrix((np.ones(len(r), dtype=bool), (r, c)), shape=(n, n))
    out.sort_indices()
    return out
