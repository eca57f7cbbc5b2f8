"""The spatial abstraction of paper section VI: a game over blocks of a fine map.

Reference: S. Bharadwaj, R. Ly, B. Wu, R. Tsai, U. Topcu, "Strategy Synthesis for
Surveillance-Evasion Games with Learning-Enabled Visibility Optimization", CDC 2019 (the paper),
section VI; the belief abstraction it builds on: S. Bharadwaj, R. Dimitrova, U. Topcu, "Synthesis
of Surveillance Strategies via Belief Abstraction", CDC 2018.

A *partition* psi of the fine map's free cells into blocks (docs/semantics.md, "Spatial
abstraction"): every block is an abstract location.  The paper's uniform partition cuts the map
into s x s squares (:func:`block_partition`, :func:`block_arena`: speeds in blocks per step, so
one abstract step stands for one concrete step in which the agent moves up to ``s * v_a`` fine
cells and the target up to ``s * v_t``); a non-uniform partition (a label image, the quadtree of
:mod:`synth.refine`) has blocks of any shape and size (:func:`label_partition`,
:func:`partition_arena`: speeds in fine cells per step).  With fine relations succ_a, succ_t (at
the fine speeds) and fine visibility vis, for any partition:

* agent ("for all"):   A -> A'  iff  for every free a in A there is a' in A' with a' in succ_a(a);
* target ("exists"):   T -> T'  iff  some free t in T has some t' in T' with t' in succ_t(t);
* visibility ("for all"): vis_psi(A, T) iff vis(a, t) for every free a in A and t in T.

These are the theorem's rules with the agent's "either A' or A" folded in (staying is a move).  The
abstract game under-approximates the agent and over-approximates the target and its hiding, so an
abstract win is a concrete win; :mod:`synth.check.soundness` states and checks the exact claim.

Game grid.  A uniform arena's locations sit on the block grid (block (R, C) at game cell (R, C)).
A non-uniform arena's game grid is the fine map itself: location i stands at its *representative*
cell, the free cell of the block nearest the centre of its bounding box (ties: the lowest flat
index), and every cell of the block is found through the arena's ``members``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy import ndimage

from synth.errors import GameError
from synth.model.arena import Arena, check_speeds
from synth.model.grid import GridMap
from synth.model.pool import process_pool, resolve_workers
from synth.model.visibility import VisibilityModel, permissive_fov, visible_from, watched_cells

SIDES = ("must", "may")  # the agent's side of the verdict (the paper's rules) and the other


@dataclass(frozen=True, eq=False)
class Partition:
    """A partition psi of a fine map's free cells into blocks.

    ``block_of_free[i]``: the block of the i-th free cell (``grid.free_cells()`` order);
    ``coords[b]``: block b's cell on the game grid of shape ``shape``; ``unit``: the side of a
    uniform block (1 for a non-uniform partition, whose game grid is the map)."""

    block_of_free: np.ndarray
    coords: np.ndarray
    shape: tuple[int, int]
    unit: int = 1

    @property
    def n(self) -> int:
        return len(self.coords)

    def sizes(self) -> np.ndarray:
        return np.bincount(self.block_of_free, minlength=self.n)

    def label_grid(self, grid: GridMap) -> np.ndarray:
        """The block of every map cell as an (h, w) grid, -1 on obstacles."""
        out = -np.ones(grid.height * grid.width, dtype=np.int64)
        out[grid.free_cells()] = self.block_of_free
        return out.reshape(grid.shape)

    def members(self, grid: GridMap) -> tuple[np.ndarray, ...]:
        """The flat fine indices of every block's free cells, ascending."""
        cells = grid.free_cells()
        order = np.argsort(self.block_of_free, kind="stable")
        bounds = np.searchsorted(self.block_of_free[order], np.arange(self.n + 1))
        return tuple(cells[order[bounds[b]:bounds[b + 1]]] for b in range(self.n))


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


def uniform_partition(grid: GridMap, block: int) -> Partition:
    """The paper's s x s blocks (:func:`block_partition`) on the block grid."""
    block_of_free, coords = block_partition(grid, block)
    shape = (-(-grid.height // block), -(-grid.width // block))
    return Partition(block_of_free, coords, shape, unit=block)


def label_partition(grid: GridMap, labels: np.ndarray) -> Partition:
    """The partition whose blocks are the label values of ``labels`` (an (h, w) integer grid) on
    the free cells: one block per distinct label, whether or not its cells are connected.

    Blocks are numbered by their representative cells (module docstring) in row-major order, so
    the numbering depends only on the partition, not on the label values."""
    labels = np.asarray(labels)
    if labels.shape != grid.shape:
        raise GameError(f"a block label grid must have the map's shape {grid.shape}, "
                        f"got {labels.shape}")
    cells = grid.free_cells()
    _, raw = np.unique(labels.ravel()[cells], return_inverse=True)
    reps = representative_cells(grid, raw)
    order = np.argsort(reps, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    block_of_free = rank[raw]
    coords = np.stack(np.divmod(reps[order], grid.width), axis=1).astype(np.int64)
    return Partition(block_of_free, coords, grid.shape, unit=1)


def representative_cells(grid: GridMap, block_of_free: np.ndarray) -> np.ndarray:
    """For every block, the flat index of its free cell nearest the centre of its bounding box
    (squared Euclidean distance; ties: the lowest flat index)."""
    cells = grid.free_cells()
    n = int(block_of_free.max()) + 1 if len(block_of_free) else 0
    r, c = np.divmod(cells, grid.width)
    big = np.iinfo(np.int64).max
    r0 = np.full(n, big)
    np.minimum.at(r0, block_of_free, r)
    c0 = np.full(n, big)
    np.minimum.at(c0, block_of_free, c)
    r1 = np.full(n, -1)
    np.maximum.at(r1, block_of_free, r)
    c1 = np.full(n, -1)
    np.maximum.at(c1, block_of_free, c)
    # doubled coordinates keep the centre integral
    d = ((2 * r - (r0 + r1)[block_of_free]) ** 2 + (2 * c - (c0 + c1)[block_of_free]) ** 2)
    order = np.lexsort((cells, d, block_of_free))
    first = np.ones(len(order), dtype=bool)
    first[1:] = block_of_free[order][1:] != block_of_free[order][:-1]
    out = np.empty(n, dtype=np.int64)
    out[block_of_free[order][first]] = cells[order][first]
    return out


def block_arena(
    grid: GridMap,
    block: int,
    agent_speed: int,
    target_speed: int,
    visibility: VisibilityModel | None = None,
) -> Arena:
    """The abstract arena over ``block`` x ``block`` blocks of ``grid`` (rules in module doc);
    speeds in blocks per step."""
    check_speeds(agent_speed, target_speed)
    part = uniform_partition(grid, block)
    return partition_arena(grid, part, agent_speed * block, target_speed * block, visibility,
                           name=f"{grid.name}/{block}")


def partition_arena(
    grid: GridMap,
    part: Partition,
    agent_reach: int,
    target_reach: int,
    visibility: VisibilityModel | None = None,
    name: str | None = None,
    side: str = "must",
) -> Arena:
    """The abstract arena of any partition (rules in module doc); ``agent_reach`` and
    ``target_reach`` are the fine speeds (cells per step).

    ``side="must"`` (default) is the paper's abstraction, harder for the agent than the map: a
    win proves the spec.  ``side="may"`` flips every quantifier (agent moves "exists", target
    moves "for all" cells, visibility "some pair"): easier for the agent than the map, so a
    loss proves the spec unrealizable (docs/semantics.md, "Both sides of the verdict")."""
    check_speeds(agent_reach, target_reach)
    if side not in SIDES:
        raise GameError(f"side must be one of {SIDES}, got {side!r}")
    agent_q, target_q = ("all", "any") if side == "must" else ("any", "all")
    members = part.members(grid)
    agent_moves = partition_moves(grid, part, agent_reach, agent_q)
    target_moves = partition_moves(grid, part, target_reach, target_q)
    vis = partition_visibility(grid, part.block_of_free, part.n, visibility,
                               "all" if side == "must" else "any")
    return Arena(
        shape=part.shape,
        coords=part.coords.copy(),
        agent_moves=agent_moves,
        target_moves=target_moves,
        vis=vis,
        name=name or f"{grid.name}/blocks",
        block=part.unit,
        fine_shape=grid.shape,
        members=members,
        sensed=bool(visibility is not None and visibility.sensed),
    )


def block_boxes(grid: GridMap, block_of_free: np.ndarray, n: int) -> np.ndarray:
    """The bounding box (r0, r1, c0, c1), inclusive, of every block's free cells, (n, 4)."""
    r, c = np.divmod(grid.free_cells(), grid.width)
    box = np.empty((n, 4), dtype=np.int64)
    box[:, 0] = np.iinfo(np.int64).max
    box[:, 2] = np.iinfo(np.int64).max
    box[:, 1] = -1
    box[:, 3] = -1
    np.minimum.at(box[:, 0], block_of_free, r)
    np.maximum.at(box[:, 1], block_of_free, r)
    np.minimum.at(box[:, 2], block_of_free, c)
    np.maximum.at(box[:, 3], block_of_free, c)
    return box


def move_zone(free: np.ndarray, label: np.ndarray, box: np.ndarray, b: int, reach: int
              ) -> tuple[np.ndarray, tuple[int, int]]:
    """The free cells within ``reach`` steps (through free cells) of block ``b``, as a mask over
    the window of ``b``'s bounding box grown by ``reach``, and the window's top-left corner.
    Moves are symmetric, so these are exactly the cells with a move into ``b``."""
    h, w = free.shape
    r0, r1 = max(0, box[0] - reach), min(h, box[1] + 1 + reach)
    c0, c1 = max(0, box[2] - reach), min(w, box[3] + 1 + reach)
    win = label[r0:r1, c0:c1]
    zone = ndimage.binary_dilation(win == b, _CROSS, iterations=reach, mask=win >= 0)
    return zone, (r0, c0)


_CROSS = ndimage.generate_binary_structure(2, 1)


def partition_moves(grid: GridMap, part: Partition, reach: int, quantifier: str
                    ) -> sp.csr_matrix:
    """Abstract moves B -> B' under the "all" (agent) or "any" (target) rule.

    Moves are symmetric on the fine grid, so a fine cell a reaches some cell of B' within
    ``reach`` steps iff a lies in the ``reach``-step dilation of B' through free cells.  One
    masked dilation per target block B' (inside a window around it) gives a whole column of the
    abstract relation."""
    nb = part.n
    label = part.label_grid(grid)
    size = part.sizes()
    boxes = block_boxes(grid, part.block_of_free, nb)
    rows, cols = [], []
    for b2 in range(nb):
        zone, (r0, c0) = move_zone(grid.free, label, boxes[b2], b2, reach)
        h0, w0 = zone.shape
        counts = np.bincount(label[r0:r0 + h0, c0:c0 + w0][zone], minlength=nb)
        src = np.flatnonzero(counts == size) if quantifier == "all" else np.flatnonzero(counts)
        rows.append(src)
        cols.append(np.full(len(src), b2))
    r, c = np.concatenate(rows), np.concatenate(cols)
    out = sp.csr_matrix((np.ones(len(r), dtype=bool), (r, c)), shape=(nb, nb))
    out.sort_indices()
    return out


def partition_visibility(grid: GridMap, block_of_free: np.ndarray, nb: int,
                         visibility: VisibilityModel | None, quantifier: str = "all"
                         ) -> np.ndarray:
    """vis_psi(A, T) iff every free a in A sees every free t in T ("for all" rule); with
    ``quantifier="any"`` iff some free a in A sees some free t in T (the "may" side).

    Per block A the visible sets V(a) of its cells are intersected (united) on the grid; T is
    then fully (partly) seen iff all (some of) its cells are in it.  Memory stays O(fine
    cells), one field of view per fine free cell.  ``SYNTH_WORKERS=2`` splits the blocks over
    two processes (same result).
    """
    if visibility is not None and visibility.sensed:
        return _sensed_visibility(grid, block_of_free, nb, visibility, quantifier)
    vis = _visibility_table_rows(grid, block_of_free, nb, visibility, quantifier)
    return vis & vis.T if quantifier == "all" else vis | vis.T


def _sensed_visibility(grid: GridMap, block_of_free: np.ndarray, nb: int,
                       visibility: VisibilityModel, quantifier: str) -> np.ndarray:
    """vis_psi of the team: the agent's (symmetric) visibility and the cells C the static
    sensors watch, vis_team(a, t) = vis(a, t) or t in C (docs/semantics.md, "Static sensors").

    "For all": every a in A and t in T with t not in C see each other, i.e. T minus C lies in
    the intersection of A's views and A in the intersection of the views of T minus C: two
    passes of the agent's block rows, the second over the blocks cut down to their unwatched
    cells (a block inside C is seen from everywhere).  "Some pair": some pair sees each other,
    or T meets C."""
    agent = visibility.agent_only()
    watched = watched_cells(grid.free, visibility).ravel()[grid.free_cells()]
    if quantifier == "any":
        vis = _visibility_table_rows(grid, block_of_free, nb, agent, quantifier)
        meets = np.bincount(block_of_free[watched], minlength=nb) > 0
        return vis | vis.T | meets[None, :]
    r1 = _visibility_table_rows(grid, block_of_free, nb, agent, quantifier, count=~watched)
    r2 = _visibility_table_rows(grid, block_of_free, nb, agent, quantifier, source=~watched)
    return r1 & r2.T


def _visibility_table_rows(grid: GridMap, block_of_free: np.ndarray, nb: int,
                           visibility: VisibilityModel | None, quantifier: str,
                           source: np.ndarray | None = None, count: np.ndarray | None = None
                           ) -> np.ndarray:
    """Every row of :func:`_visibility_rows`, in worker processes when asked."""
    workers = resolve_workers()
    if workers > 1 and nb >= 64:
        bounds = np.linspace(0, nb, 2 * workers + 1).astype(int)
        jobs = [(grid, block_of_free, nb, visibility, int(lo), int(hi), quantifier, source,
                 count) for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)]
        with process_pool(workers) as pool:
            return np.concatenate(pool.map(_visibility_job, jobs))
    return _visibility_rows(grid, block_of_free, nb, visibility, 0, nb, quantifier, source,
                            count)


def _visibility_job(args: tuple) -> np.ndarray:
    return _visibility_rows(*args)


def _visibility_rows(grid: GridMap, block_of_free: np.ndarray, nb: int,
                     visibility: VisibilityModel | None, lo: int, hi: int,
                     quantifier: str = "all", source: np.ndarray | None = None,
                     count: np.ndarray | None = None) -> np.ndarray:
    """Rows ``lo:hi`` of vis_psi before symmetrisation (see :func:`partition_visibility`).

    ``source`` and ``count`` (masks over the free cells, "for all" only): the views of a block
    A are those of its cells in ``source`` (all cells seen when there are none), and T is seen
    when its cells in ``count`` are (always when there are none)."""
    masked = source is not None or count is not None
    cells = grid.free_cells()
    order = np.argsort(block_of_free, kind="stable")
    starts = np.searchsorted(block_of_free[order], np.arange(nb))
    ordered_cells = cells[order]
    rr, cc = np.divmod(ordered_cells, grid.width)
    in_source = np.ones(len(cells), dtype=bool) if source is None else source[order]
    vis = np.zeros((hi - lo, nb), dtype=bool)
    for b in range(lo, hi):
        stop = starts[b + 1] if b + 1 < nb else len(cells)
        keep = np.flatnonzero(in_source[starts[b]:stop]) + starts[b]
        if not len(keep):
            vis[b - lo] = True  # no view to intersect: the empty intersection is every cell
            continue
        acc = _block_views(grid.free, rr[keep], cc[keep], visibility, quantifier)
        if masked:
            blind = ~acc.ravel()[cells] if count is None else ~acc.ravel()[cells] & count
            vis[b - lo] = np.bincount(block_of_free[blind], minlength=nb) == 0
        else:
            combine = np.logical_and if quantifier == "all" else np.logical_or
            vis[b - lo] = combine.reduceat(acc.ravel()[ordered_cells], starts)
    return vis


def _block_views(free: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                 visibility: VisibilityModel | None, quantifier: str) -> np.ndarray:
    """The intersection ("all") or union ("any") of the views of the cells (rows, cols): on
    shrinking windows for the permissive model of unlimited range and "all", else view by
    view (tcod straight for the permissive model, masked to free cells by the caller)."""
    direct = visibility is None or (visibility.model == "permissive" and visibility.radius is None)
    if direct and quantifier == "all":
        return _windowed_intersection(free, rows, cols)
    combine = np.logical_and if quantifier == "all" else np.logical_or  # "for all" / "some"

    def seen(r: int, c: int) -> np.ndarray:
        if direct:  # the hot path: tcod straight
            return permissive_fov(free, r, c)
        return visible_from(free, (r, c), visibility)

    acc = seen(int(rows[0]), int(cols[0]))
    for r, c in zip(rows[1:].tolist(), cols[1:].tolist(), strict=True):
        combine(acc, seen(r, c), out=acc)
    return acc


def _windowed_intersection(free: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """The intersection of the permissive views (unlimited range) of the cells (rows, cols),
    each view after the first computed on the window that holds the block's cells and what the
    intersection still contains.  Exact: visibility between two cells depends only on their
    bounding box (:func:`~synth.model.visibility.fov_padding`), and a cell outside the window
    is already out of the intersection; the window only shrinks, so most views scan a small
    part of the map instead of all of it."""
    h, w = free.shape
    acc = permissive_fov(free, int(rows[0]), int(cols[0]))
    b_r0, b_r1 = int(rows.min()), int(rows.max()) + 1  # the block's own bounding box
    b_c0, b_c1 = int(cols.min()), int(cols.max()) + 1
    r0, r1, c0, c1 = 0, h, 0, w  # every True cell of acc lies inside this window
    for r, c in zip(rows[1:].tolist(), cols[1:].tolist(), strict=True):
        part = acc[r0:r1, c0:c1]
        hit_r, hit_c = np.flatnonzero(part.any(axis=1)), np.flatnonzero(part.any(axis=0))
        if not len(hit_r):
            break  # nothing left that every cell sees
        r0, r1 = min(b_r0, r0 + int(hit_r[0])), max(b_r1, r0 + int(hit_r[-1]) + 1)
        c0, c1 = min(b_c0, c0 + int(hit_c[0])), max(b_c1, c0 + int(hit_c[-1]) + 1)
        acc[r0:r1, c0:c1] &= permissive_fov(free[r0:r1, c0:c1], r - r0, c - c0)
    return acc


def block_of_free_cells(arena: Arena, grid: GridMap) -> np.ndarray:
    """The block (location) of every free cell of ``grid`` from an abstract arena's members
    (any partition), in ``grid.free_cells()`` order."""
    if arena.members is None:
        raise GameError("the arena is not an abstraction (it has no members)")
    cells = grid.free_cells()
    out = -np.ones(len(cells), dtype=np.int64)
    for b, m in enumerate(arena.members):
        out[np.searchsorted(cells, m)] = b
    if (out < 0).any():
        raise GameError("the abstraction's blocks do not cover the map's free cells")
    return out


def blocks_of_cells(abstract: Arena, fine: GridMap) -> np.ndarray:
    """The block of every free fine cell (``fine.free_cells()`` order), for any partition: the
    uniform s x s blocks of paper section VI (the block grid) or non-uniform blocks (a label
    image, a quadtree), read from the arena's ``members``.  Raises :class:`GameError` unless
    the members partition the free cells (every free cell in exactly one block)."""
    if abstract.members is None:
        if abstract.block > 1:
            return block_partition(fine, abstract.block)[0]
        raise GameError("the arena is not an abstraction (it has no blocks)")
    listed = np.concatenate([np.asarray(m) for m in abstract.members])
    if len(listed) != fine.n_free or len(np.unique(listed)) != len(listed):
        raise GameError("the abstraction's blocks do not partition the map's free cells "
                        f"({len(listed)} cells listed, {fine.n_free} free)")
    return block_of_free_cells(abstract, fine)
