"""The spatial abstraction of paper section VI: a game over blocks of a fine map.

Reference: S. Bharadwaj, R. Ly, B. Wu, R. Tsai, U. Topcu, "Strategy Synthesis for
Surveillance-Evasion Games with Learning-Enabled Visibility Optimization", CDC 2019 (the paper),
section VI; the belief abstraction it builds on: S. Bharadwaj, R. Dimitrova, U. Topcu, "Synthesis
of Surveillance Strategies via Belief Abstraction", CDC 2018.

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
abstract win is a concrete win; :mod:`synth.check.soundness` states and checks the exact claim.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy import ndimage

from synth.errors import GameError
from synth.model.arena import Arena, check_speeds
from synth.model.grid import GridMap
from synth.model.pool import process_pool, resolve_workers
from synth.model.visibility import VisibilityModel, permissive_fov, visible_from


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
    check_speeds(agent_speed, target_speed)
    block_of_free, coords = block_partition(grid, block)
    nf, nb = len(block_of_free), len(coords)

    agent_moves = _block_moves(grid, block_of_free, coords, block, agent_speed * block, "all")
    target_moves = _block_moves(grid, block_of_free, coords, block, target_speed * block, "any")

    vis = _block_visibility(grid, block_of_free, nb, visibility)

    cells = grid.free_cells()
    order = np.argsort(block_of_free, kind="stable")
    starts = np.searchsorted(block_of_free[order], np.arange(nb))
    members = tuple(cells[order[starts[b] : (starts[b + 1] if b + 1 < nb else nf)]]
                    for b in range(nb))
    shape = (-(-grid.height // block), -(-grid.width // block))
    return Arena(
        shape=shape,
        coords=coords,
        agent_moves=agent_moves,
        target_moves=target_moves,
        vis=vis,
        name=f"{grid.name}/{block}",
        block=block,
        fine_shape=grid.shape,
        members=members,
    )


def _block_moves(grid: GridMap, block_of_free: np.ndarray, coords: np.ndarray, block: int,
                 reach: int, quantifier: str) -> sp.csr_matrix:
    """Abstract moves B -> B' under the "all" (agent) or "any" (target) rule.

    Moves are symmetric on the fine grid, so a fine cell a reaches some cell of B' within
    ``reach`` steps iff a lies in the ``reach``-step dilation of B' through free cells.  One
    masked dilation per target block B' (inside a window around it) gives a whole column of the
    abstract relation.
    """
    nb = len(coords)
    h, w = grid.shape
    block_grid = -np.ones(h * w, dtype=np.int64)
    block_grid[grid.free_cells()] = block_of_free
    block_grid = block_grid.reshape(h, w)
    size = np.bincount(block_of_free, minlength=nb)
    cross = ndimage.generate_binary_structure(2, 1)
    rows, cols = [], []
    for b2 in range(nb):
        br, bc = coords[b2]
        r0, r1 = max(0, br * block - reach), min(h, (br + 1) * block + reach)
        c0, c1 = max(0, bc * block - reach), min(w, (bc + 1) * block + reach)
        win_blocks = block_grid[r0:r1, c0:c1]
        seed = win_blocks == b2
        zone = ndimage.binary_dilation(seed, cross, iterations=reach, mask=win_blocks >= 0)
        hit = win_blocks[zone]
        counts = np.bincount(hit, minlength=nb)
        src = np.flatnonzero(counts == size) if quantifier == "all" else np.flatnonzero(counts)
        rows.append(src)
        cols.append(np.full(len(src), b2))
    r, c = np.concatenate(rows), np.concatenate(cols)
    out = sp.csr_matrix((np.ones(len(r), dtype=bool), (r, c)), shape=(nb, nb))
    out.sort_indices()
    return out


def _block_visibility(grid: GridMap, block_of_free: np.ndarray, nb: int,
                      visibility: VisibilityModel | None) -> np.ndarray:
    """vis_psi(A, T) iff every free a in A sees every free t in T ("for all" rule).

    Per block A the visible sets V(a) of its cells are intersected on the grid; T is then fully
    seen iff all its cells are in the intersection.  Memory stays O(fine cells), one field of view
    per fine free cell.  ``SYNTH_WORKERS=2`` splits the blocks over two processes (same result).
    """
    workers = resolve_workers()
    if workers > 1 and nb >= 64:
        bounds = np.linspace(0, nb, 2 * workers + 1).astype(int)
        jobs = [(grid, block_of_free, nb, visibility, int(lo), int(hi))
                for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)]
        with process_pool(workers) as pool:
            vis = np.concatenate(pool.map(_block_visibility_job, jobs))
    else:
        vis = _block_visibility_rows(grid, block_of_free, nb, visibility, 0, nb)
    return vis & vis.T


def _block_visibility_job(args: tuple) -> np.ndarray:
    return _block_visibility_rows(*args)


def _block_visibility_rows(grid: GridMap, block_of_free: np.ndarray, nb: int,
                           visibility: VisibilityModel | None, lo: int, hi: int) -> np.ndarray:
    """Rows ``lo:hi`` of vis_psi (see :func:`_block_visibility`)."""
    cells = grid.free_cells()
    order = np.argsort(block_of_free, kind="stable")
    starts = np.searchsorted(block_of_free[order], np.arange(nb))
    ordered_cells = cells[order]
    rr, cc = np.divmod(ordered_cells, grid.width)
    vis = np.zeros((hi - lo, nb), dtype=bool)
    free = grid.free
    direct = visibility is None or (visibility.model == "permissive" and visibility.radius is None)

    def seen(i: int) -> np.ndarray:
        if direct:  # the hot path: tcod straight, masked to free cells below
            return permissive_fov(free, rr[i], cc[i])
        return visible_from(free, (int(rr[i]), int(cc[i])), visibility)

    for b in range(lo, hi):
        stop = starts[b + 1] if b + 1 < nb else len(cells)
        acc = seen(starts[b])
        for i in range(starts[b] + 1, stop):
            acc &= seen(i)
        vis[b - lo] = np.logical_and.reduceat(acc.ravel()[ordered_cells], starts)
    return vis
