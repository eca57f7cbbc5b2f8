"""An independent, exact reference for permissive visibility, from its definition.

Definition (docs/semantics.md, "Visibility"): free cell t is visible from free cell a iff some
segment joins a point of the *open* square of a to a point of the *open* square of t and meets
the interior of no obstacle square.  Obstacles are open unit squares: a segment may touch an
obstacle's corner or run along its edge (two obstacles that touch at a corner leave a gap one
point wide), but it may not enter one.  Cells are open too: a segment that meets a's or t's
square only at a corner does not count.

Exact decision, in integers.  Only obstacles inside the bounding box of a and t matter (the
segment lies in the convex hull of the two squares).  A segment from the open square a to the open
square t exists iff some line L meets both open squares and the part of L between them enters no
obstacle.  As L moves, whether it meets an open square changes only when L crosses a corner of
that square, so the lines fall into the faces of the arrangement of "L passes through corner P"
(P over the corners of a, t and the obstacles in the box), and on each face the answer is
constant (the squares L meets keep their order along L: they are disjoint).  Every face of that
arrangement touches a vertex, a line through two corners P and Q; so the lines through two
corners, each rotated about P by an infinitesimal angle either way and shifted by a smaller
infinitesimal either way (and shifted only), visit every face.  On each such line the side of
every corner is a sign computed exactly (the infinitesimals break ties in a fixed order); a
square is met iff its corners lie strictly on both sides; squares met are ordered along L by the
projection of their centres on L's direction (strictly monotone along a line); the line is good
iff it meets a and t and no obstacle met lies between them.

Pure numpy integer arithmetic, no floating point; slow (for maps of a few dozen cells).
"""

from __future__ import annotations

import numpy as np

BIG = 1 << 20  # lexicographic keys: primary * BIG + secondary (coordinates are small)

# (rotation, shift) perturbations of a line through two corners: the vertex itself, rotations
# about the first corner, rotations followed by a smaller shift, and shifts alone
PERTURBATIONS = [(0, 0), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1), (0, 1), (0, -1)]


def _corners(cells: np.ndarray) -> np.ndarray:
    """The four lattice corners (x, y) of each cell (row, col): shape (n, 4, 2)."""
    r, c = cells[:, 0], cells[:, 1]
    return np.stack([np.stack([c + dx, r + dy], axis=1)
                     for dx, dy in ((0, 0), (1, 0), (0, 1), (1, 1))], axis=1)


def centre_segment_clear(free: np.ndarray, a: tuple[int, int], t: tuple[int, int]) -> bool:
    """The segment between the two centres enters no obstacle (exact, in integers): a sufficient
    condition, used as a shortcut."""
    (r0, c0), (r1, c1) = a, t
    lo_r, lo_c = min(r0, r1), min(c0, c1)
    obst = np.argwhere(~free[lo_r:max(r0, r1) + 1, lo_c:max(c0, c1) + 1]) + [lo_r, lo_c]
    if len(obst) == 0:
        return True
    y0, x0, y1, x1 = 2 * r0 + 1, 2 * c0 + 1, 2 * r1 + 1, 2 * c1 + 1  # doubled centres
    ys = 2 * obst[:, :1] + np.array([[0, 0, 2, 2]])  # doubled corners of each obstacle
    xs = 2 * obst[:, 1:] + np.array([[0, 2, 0, 2]])
    side = (x1 - x0) * (ys - y0) - (y1 - y0) * (xs - x0)
    crosses = (side.min(axis=1) < 0) & (side.max(axis=1) > 0)
    # the segment spans the line's crossing of the open square (its extent overlaps in x and y)
    overlap = ((max(x0, x1) > xs[:, 0]) & (min(x0, x1) < xs[:, 1])
               & (max(y0, y1) > ys[:, 0]) & (min(y0, y1) < ys[:, 2]))
    return not bool((crosses & overlap).any())


def sees(free: np.ndarray, a: tuple[int, int], t: tuple[int, int]) -> bool:
    """Whether free cell ``t`` is visible from free cell ``a`` (module docstring)."""
    if a == t:
        return True
    (r0, c0), (r1, c1) = a, t
    lo_r, hi_r = sorted((r0, r1))
    lo_c, hi_c = sorted((c0, c1))
    box = free[lo_r:hi_r + 1, lo_c:hi_c + 1]
    if box.all() or centre_segment_clear(free, a, t):
        return True
    obstacles = np.argwhere(~box) + [lo_r, lo_c]
    squares = np.concatenate([np.array([a, t]), obstacles])  # 0: a, 1: t, then obstacles
    corner_xy = _corners(squares).reshape(-1, 2)
    points, index = np.unique(corner_xy, axis=0, return_inverse=True)
    corner_idx = index.reshape(-1, 4)  # (square, 4) into points
    centres = np.stack([2 * squares[:, 1] + 1, 2 * squares[:, 0] + 1], axis=1)  # doubled
    m = len(points)
    i, j = np.nonzero(~np.eye(m, dtype=bool))
    P, d = points[i], points[j] - points[i]  # pivot and direction of each line
    # a face next to a good line has lines that meet both closed squares: keep those lines only
    ends = points[corner_idx[:2].ravel()]  # the corners of a, then of t
    we = ends[None, :, :] - P[:, None, :]
    ce = np.sign(d[:, None, 0] * we[:, :, 1] - d[:, None, 1] * we[:, :, 0]).reshape(-1, 2, 4)
    touches = ((ce.min(axis=2) <= 0) & (ce.max(axis=2) >= 0)).all(axis=1)
    i, j, P, d = i[touches], j[touches], P[touches], d[touches]
    w = points[None, :, :] - P[:, None, :]  # (lines, m, 2)
    cross = d[:, None, 0] * w[:, :, 1] - d[:, None, 1] * w[:, :, 0]
    dot = d[:, None, 0] * w[:, :, 0] + d[:, None, 1] * w[:, :, 1]
    pivot = np.zeros((len(i), m), dtype=bool)
    pivot[np.arange(len(i)), i] = True
    n = np.stack([-d[:, 1], d[:, 0]], axis=1)
    key0 = d @ centres.T  # (lines, squares): projection of the centres on d
    key1 = n @ centres.T
    is_obstacle = np.arange(len(squares)) >= 2
    for rot, shift in PERTURBATIONS:
        side = np.sign(cross)
        on_line = side == 0
        if rot:
            side = np.where(on_line, np.sign(-rot * dot), side)
            still = side == 0  # only the pivot
            side = np.where(still & pivot, -shift, side)
        else:
            side = np.where(on_line, -shift, side)
        s = side[:, corner_idx]  # (lines, squares, 4)
        met = (s > 0).any(axis=2) & (s < 0).any(axis=2)
        key = key0 * BIG + rot * key1
        ka, kt = key[:, :1], key[:, 1:2]
        between = ((key > np.minimum(ka, kt)) & (key < np.maximum(ka, kt)))
        blocked = (met & between & is_obstacle[None, :]).any(axis=1)
        good = met[:, 0] & met[:, 1] & ~blocked
        if good.any():
            return True
    return False


def visibility_matrix(free: np.ndarray) -> np.ndarray:
    """vis(a, t) for every pair of free cells (index order of ``np.flatnonzero(free)``)."""
    cells = [tuple(int(x) for x in rc) for rc in np.argwhere(free)]
    n = len(cells)
    blocked = np.zeros((free.shape[0] + 1, free.shape[1] + 1), dtype=np.int64)
    blocked[1:, 1:] = np.cumsum(np.cumsum(~free, axis=0), axis=1)  # obstacles in a rectangle
    out = np.eye(n, dtype=bool)
    for x in range(n):
        for y in range(x + 1, n):
            (r0, c0), (r1, c1) = cells[x], cells[y]
            lo_r, hi_r = sorted((r0, r1))
            lo_c, hi_c = sorted((c0, c1))
            inside = (blocked[hi_r + 1, hi_c + 1] - blocked[lo_r, hi_c + 1]
                      - blocked[hi_r + 1, lo_c] + blocked[lo_r, lo_c])
            out[x, y] = out[y, x] = inside == 0 or sees(free, cells[x], cells[y])
    return out


def random_maps(first: int, count: int, max_side: int = 6):
    """Random small maps (2 to ``max_side`` cells a side, 10 to 45 % obstacles, connected free
    space), deterministic in the seed."""
    from support import random_grid

    for seed in range(first, first + count):
        rng = np.random.default_rng(seed)
        h, w = (int(x) for x in rng.integers(2, max_side + 1, 2))
        yield random_grid(seed, h, w, float(rng.uniform(0.1, 0.45)))


def compare(maps, field_of_view) -> tuple[int, int, list]:
    """``field_of_view(free, r, c)`` (a boolean grid) against :func:`visibility_matrix` on every
    ordered pair of every map: (maps, pairs, the maps that differ)."""
    n_maps = pairs = 0
    differ = []
    for g in maps:
        ref = visibility_matrix(g.free)
        cells = np.argwhere(g.free)
        raw = np.array([field_of_view(g.free, int(r), int(c))[g.free] for r, c in cells])
        n_maps += 1
        pairs += ref.size
        if not np.array_equal(raw, ref):
            differ.append(g)
    return n_maps, pairs, differ


if __name__ == "__main__":  # python tests/oracles/visibility.py MAPS MAX_SIDE
    import sys
    import time

    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1]))
    from synth.model.visibility import permissive_fov

    count, side = int(sys.argv[1]), int(sys.argv[2])
    t0 = time.perf_counter()
    n, pairs, differ = compare(random_maps(0, count, side), permissive_fov)
    print(f"{n} maps of 2-{side} cells a side, {pairs:,} ordered pairs: {len(differ)} maps "
          f"differ from tcod's FOV_PERMISSIVE_8 ({time.perf_counter() - t0:.0f} s)")
