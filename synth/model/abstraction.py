"""The spatial abstraction of paper section VI: a game over blocks of a fine map.

Reading fixed here (docs/semantics.md, "Spatial abstraction"): a block size s partitions the fine
map into s x s blocks; every block with at least one free cell is an abstract location.  Speeds are
given in blocks per step, so one abstract step stands for one concrete step in which the agent
moves up to ``s * v_a`` fine cells and the target up to ``s * v_t``.  With fine relations
succ_a, succ_t (at those speeds) and fine visibility vis:

* agent ("for all"):   A -> A'  iff  for every free a in A there is a' in A' with a' in succ_a(a);
* target ("exists"):   T -> T'  iff  some free t in T has some t' in T' with t' in succ_t(t);
* visibility ("for all"): vis_psi(A, T) iff vis(a, t) for every free a in A and t in T.

These are the theorem's rules with the agent's "either A' or A" folded in (staying is a move).  The
abstract game under-approximates the agent and over-approximates the target and its hiding, so an
abstract win is a concrete win; :mod:`synth.region.soundness` states and checks the exact claim.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from synth.errors import GameError
from synth.model.arena import Arena
from synth.model.grid import GridMap
from synth.model.moves import reach_within
from synth.model.visibility import VisibilityModel, visibility_table


def block_partition(grid: GridMap, block: int) -> tuple[np.ndarray, np.ndarray]:
    """Block index of every free fine cell and the (block row, block col) of every used block.

    Returns ``(block_of_free, coords)``: ``block_of_free[i]`` is the abstract location of the i-th
    free cell; ``coords[b]`` the block coordinates of location b (row-major order of blocks).
    """
    if block < 1:
        raise GameError(f"block size must be >= 1, got {block}")
    cells = grid.free_cells()
    r, c = np.divmod(cells, grid.width)
    bw = -(-grid.width // block)
    raw = (r // block) * bw + (c // block)
    used, block_of_free = np.unique(raw, return_inverse=True)
    coords = np.stack(np.divmod(used, bw), axis=1).astype(np.int64)
    return block_of_free, coords


def block_arena(
    grid: GridMap,
    block: int,
    agent_speed: int,
    target_speed: int,
    visibility: VisibilityModel | None = None,
) -> Arena:
    """The abstract arena over ``block`` x ``block`` blocks of ``grid`` (rules in module doc)."""
    if agent_speed < 1 or target_speed < 1:
        raise GameError(f"speeds must be >= 1 (agent {agent_speed}, target {target_speed})")
    block_of_free, coords = block_partition(grid, block)
    nf, nb = len(block_of_free), len(coords)
    member = sp.csr_matrix(
        (np.ones(nf, dtype=np.int32), (np.arange(nf), block_of_free)), shape=(nf, nb)
    )
    size = np.bincount(block_of_free, minlength=nb)

    fine_agent = reach_within(grid.free, agent_speed * block).astype(np.int32)
    reaches_block = (fine_agent @ member) > 0  # a -> some cell of B'
    agent_count = member.T @ reaches_block.astype(np.int32)  # how many a in A reach B'
    agent_count = sp.csr_matrix(agent_count)
    rows, cols = agent_count.nonzero()
    keep = np.asarray(agent_count[rows, cols]).ravel() == size[rows]
    agent_moves = sp.csr_matrix(
        (np.ones(int(keep.sum()), bool), (rows[keep], cols[keep])), shape=(nb, nb)
    )

    fine_target = reach_within(grid.free, target_speed * block).astype(np.int32)
    target_moves = ((member.T @ fine_target @ member) > 0).tocsr()

    table = visibility_table(grid.free, visibility)
    order = np.argsort(block_of_free, kind="stable")
    starts = np.searchsorted(block_of_free[order], np.arange(nb))
    vis = np.zeros((nb, nb), dtype=bool)
    for b in range(nb):
        rows_b = np.flatnonzero(block_of_free == b)
        seen_by_all = np.bitwise_and.reduce(table.bits[rows_b], axis=0)
        seen = np.unpackbits(seen_by_all, count=nf).astype(bool)[order]
        vis[b] = np.logical_and.reduceat(seen, starts)
    vis &= vis.T  # already symmetric (vis is); keeps the invariant explicit

    cells = grid.free_cells()
    members = tuple(cells[order[starts[b] : (starts[b + 1] if b + 1 < nb else nf)]]
                    for b in range(nb))
    shape = (-(-grid.height // block), -(-grid.width // block))
    return Arena(
        shape=shape,
        coords=coords,
        agent_moves=agent_moves.tocsr(),
        target_moves=target_moves,
        vis=vis,
        name=f"{grid.name}/{block}",
        block=block,
        fine_shape=grid.shape,
        members=members,
    )
