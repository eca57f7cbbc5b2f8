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

import dataclasses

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
        self._seen_any: dict[Leaf, np.ndarray] = {}
        self._zone_a: dict[Leaf, np.ndarray] = {}
        self._zone_t: dict[Leaf, np.ndarray] = {}
        self.computed = 0  # leaves whose S and Z were computed (the others were reused)
        self._last: tuple[tuple, Arena, np.ndarray] | None = None  # the last arena built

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
        rows = self.fine.vis[cells]
        self._seen[leaf] = np.logical_and.reduce(rows, axis=0)
        self._seen_any[leaf] = np.logical_or.reduce(rows, axis=0)
        self._zone_a[leaf] = np.unique(self._am[cells].indices)
        self._zone_t[leaf] = np.unique(self._tm[cells].indices)
        self.computed += 1

    def forget(self, keep: list[Leaf]) -> None:
        """Drop what is known about leaves not in ``keep`` (memory)."""
        k = set(keep)
        for d in (self._seen, self._seen_any, self._zone_a, self._zone_t):
            for leaf in [x for x in d if x not in k]:
                del d[leaf]

    def arena(self, tree: Quadtree, name: str, side: str = "must") -> tuple[Arena, np.ndarray]:
        """The abstract arena of ``tree`` and ``block_of_leaf`` (blocks numbered as by
        :func:`~synth.model.abstraction.label_partition`).  ``side="may"`` flips the
        quantifiers (agent "exists", target "for all", visibility "some pair"), as
        :func:`~synth.model.abstraction.partition_arena` does: A -> B for the agent iff A meets
        Z_a(B), for the target iff A lies inside Z_t(B); vis(A, T) iff T meets S_any(A), the
        cells some cell of A sees."""
        key = (tuple(tree.leaves), side)
        if self._last is not None and self._last[0] == key:  # e.g. the closed split's tree
            _, arena, block_of_leaf = self._last
            return dataclasses.replace(arena, name=name), block_of_leaf
        must = side == "must"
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
            inside_a = np.bincount(block_of[self._zone_a[leaf]], minlength=nb)
            inside_t = np.bincount(block_of[self._zone_t[leaf]], minlength=nb)
            # "for all": every cell of the source is in the zone; "exists": some cell is
            src_a = np.flatnonzero(inside_a == sizes if must else inside_a > 0)
            src_t = np.flatnonzero(inside_t > 0 if must else inside_t == sizes)
            rows_a.append(src_a)
            cols_a.append(np.full(len(src_a), b))
            rows_t.append(src_t)
            cols_t.append(np.full(len(src_t), b))
        agent = _csr(rows_a, cols_a, nb)
        target = _csr(rows_t, cols_t, nb)
        order = np.argsort(block_of, kind="stable")
        starts = np.searchsorted(block_of[order], np.arange(nb))
        known = self._seen if must else self._seen_any
        seen = np.stack([known[tree.leaves[leaf_of_block[b]]] for b in range(nb)])
        # the fine table's quantified rows are the block relation itself: symmetric when the
        # fine one is, the team's (docs/semantics.md, "Static sensors") when it is sensed
        if must:
            vis = np.logical_and.reduceat(seen[:, order], starts, axis=1)
        else:
            vis = np.logical_or.reduceat(seen[:, order], starts, axis=1)
        arena = Arena(shape=part.shape, coords=part.coords.copy(), agent_moves=agent,
                      target_moves=target, vis=vis, name=name, block=1,
                      fine_shape=self.grid.shape, members=part.members(self.grid),
                      sensed=self.fine.sensed)
        self._last = (key, arena, block_of_leaf)
        return arena, block_of_leaf


def _csr(rows: list[np.ndarray], cols: list[np.ndarray], n: int) -> sp.csr_matrix:
    r, c = np.concatenate(rows), np.concatenate(cols)
    out = sp.csr_matrix((np.ones(len(r), dtype=bool), (r, c)), shape=(n, n))
    out.sort_indices()
    return out
