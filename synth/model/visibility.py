"""Visibility vis(a, t): the symmetric line-of-sight predicate of paper section II-B.

Reading fixed here (docs/semantics.md, "Visibility"):

* ``permissive`` (default): python-tcod's ``FOV_PERMISSIVE_8`` on the map's free cells, obstacles
  opaque.  A cell t is visible from a iff some unobstructed line joins a point of cell a to a point
  of cell t (permissive field of view).  tcod's implementation is measured symmetric (DESIGN.md
  section 5); we symmetrise anyway (``vis(a, t) and vis(t, a)``) wherever a full table is built, so
  symmetry holds by construction, and the tests count how often the symmetrisation changes a pair.
* ``los``: exact centre-to-centre line of sight: the open segment between the two cell centres does
  not meet the interior of an obstacle cell (touching a corner does not block).  Exact geometry in
  pure numpy, symmetric by construction, slow: for small maps and as the brute-force reference.
* Range: with ``radius = r`` a pair is visible only if additionally the Euclidean distance between
  the cell centres is at most r (a symmetric condition).  ``None`` is unlimited.

Only free cells see or are seen; ``visible_from`` returns False on obstacles.

This module is the project's only door to tcod: :func:`permissive_fov` (one field of view),
:class:`FovKernel` (many fields of view on one map, the map structure built once) and
:func:`grown_fov` (a field of view on a window grown until nothing visible touches its border)
all give the same sets (tested), every tcod call inside an obstacle border (:func:`fov_padding`:
libtcod's permissive FOV corrupts memory on small cluttered maps without it).
:data:`VISIBILITY_VERSION` and tcod's version key every cache of visibility results.

Visible sets of every free cell are stored as packed bitsets (:class:`VisibilityTable`): row i is
the set V(l_i) over the map's free cells in index order, packed with ``np.packbits`` (bit order
"big"), the form synthesis and the gain both use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import tcod
import tcod.constants
import tcod.map

from synth.errors import GameError
from synth.model.pool import process_pool, resolve_workers

MODELS = ("permissive", "los")
VISIBILITY_VERSION = 1  # bump whenever a visibility result may change
TCOD_VERSION = tcod.__version__


@dataclass(frozen=True)
class Camera:
    """A static camera on a free cell: it sees its field of view (the spec's line-of-sight
    model, its own ``radius``; None: unlimited) at every step."""

    cell: tuple[int, int]
    radius: float | None = None


@dataclass(frozen=True)
class Sensors:
    """The static sensors of a team (docs/semantics.md, "Static sensors"): cameras, and alarm
    cells (the target is seen whenever it stands on one).  Hashable so it keys caches."""

    cameras: tuple[Camera, ...] = ()
    alarms: tuple[tuple[int, int], ...] = ()

    def __bool__(self) -> bool:
        return bool(self.cameras or self.alarms)


@dataclass(frozen=True)
class VisibilityModel:
    """Which line-of-sight rule and which range; hashable so it can key caches.

    ``sensors``: the static sensors whose watched cells C (:func:`watched_cells`) every
    location's team sees besides its own view: vis_team(a, t) = vis(a, t) or t in C.  The
    agent's own view (:func:`visible_from`) never includes them."""

    model: str = "permissive"
    radius: float | None = None
    sensors: Sensors | None = None

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise GameError(f"unknown visibility model {self.model!r} (known: {', '.join(MODELS)})")
        if self.radius is not None and self.radius < 0:
            raise GameError(f"visibility range must be >= 0, got {self.radius}")

    @property
    def sensed(self) -> bool:
        """Whether static sensors watch some cells (then vis_team is not symmetric)."""
        return bool(self.sensors)

    def agent_only(self) -> VisibilityModel:
        """The same line of sight without the static sensors."""
        return VisibilityModel(self.model, self.radius)


def watched_cells(free: np.ndarray, model: VisibilityModel | None) -> np.ndarray:
    """C: the free cells the static sensors see at every step, as a boolean grid (all False
    without sensors): the union of every camera's field of view (the model's line of sight,
    the camera's range) and the alarm cells."""
    out = np.zeros(free.shape, dtype=bool)
    if model is None or not model.sensors:
        return out
    for cam in model.sensors.cameras:
        out |= visible_from(free, cam.cell, VisibilityModel(model.model, cam.radius))
    for r, c in model.sensors.alarms:
        out[r, c] = True
    return out & free


def _range_mask(shape: tuple[int, int], cell: tuple[int, int], radius: float | None) -> np.ndarray:
    h, w = shape
    r0, c0 = cell
    rr = np.arange(h)[:, None] - r0
    cc = np.arange(w)[None, :] - c0
    if radius is None:
        return np.ones(shape, dtype=bool)
    return rr * rr + cc * cc <= radius * radius + 1e-9


def fov_padding(h: int, w: int) -> int:
    """The obstacle border every tcod call gets: the least p >= 1 with
    (h + 2p)(w + 2p) >= 2 (h + 1)(w + 1).

    libtcod's permissive FOV keeps its view bumps in a pool of width x height entries per
    quadrant, and a quadrant adds at most two bumps per square it visits (its part of the map and
    the first ring of obstacles around it).  On small, cluttered maps (a 2 x 2 map with one free
    cell, say) that overflows the pool and corrupts memory; with this border the pool is at least
    twice the squares a quadrant can visit.  A border of obstacles changes no visibility inside
    the map (visibility between two cells depends only on their bounding box), and tcod sees only
    the source cell on a map one cell high or wide, which the border also repairs (tested)."""
    p = 1
    while (h + 2 * p) * (w + 2 * p) < 2 * (h + 1) * (w + 1):
        p += 1
    return p


def permissive_fov(free: np.ndarray, r: int, c: int, radius: int = 0) -> np.ndarray:
    """tcod's ``FOV_PERMISSIVE_8`` from (r, c), walls not lit, on ``free`` inside the border of
    :func:`fov_padding`."""
    p = fov_padding(*free.shape)
    padded = np.pad(free, p, constant_values=False)
    out = tcod.map.compute_fov(padded, (int(r) + p, int(c) + p), radius=radius,
                               light_walls=False, algorithm=tcod.constants.FOV_PERMISSIVE_8)
    return out[p:-p, p:-p]


class FovKernel:
    """:func:`permissive_fov` (unlimited range) for many viewpoints on one map.

    The libtcod map structure is built once (inside the border of :func:`fov_padding`) and
    reused: the same libtcod call on the same cells as ``tcod.map.compute_fov`` (tcod's own
    implementation, minus the per-call allocation and copy); libtcod clears the ``fov`` flags at
    the start of every computation.
    """

    def __init__(self, free: np.ndarray) -> None:
        from tcod._libtcod import ffi, lib

        self._pad = fov_padding(*free.shape)
        grid = np.pad(free, self._pad, constant_values=False)
        h, w = grid.shape
        self._buf = np.empty(grid.shape, dtype=[("transparent", bool), ("walkable", bool),
                                                ("fov", bool)])
        self._buf["transparent"] = grid
        self._buf["walkable"] = grid
        self._cdata = ffi.new("struct TCOD_Map*", (
            w, h, w * h, ffi.from_buffer("struct TCOD_MapCell*", self._buf)))
        self._compute = lib.TCOD_map_compute_fov
        self._algo = tcod.constants.FOV_PERMISSIVE_8
        p = self._pad
        self.fov = self._buf["fov"][p:-p, p:-p]

    def __call__(self, r: int, c: int) -> np.ndarray:
        """V((r, c)) as a view that the next call overwrites (False on obstacles)."""
        self._compute(self._cdata, c + self._pad, r + self._pad, 0, False, self._algo)
        return self.fov


def grown_fov(free: np.ndarray, r: int, c: int, start: tuple[int, int, int, int]
              ) -> tuple[tuple[slice, slice], np.ndarray, tuple[int, int, int, int]]:
    """Permissive V((r, c)) (unlimited range) on a window of ``free``, as ``(window, mask,
    extents)``: ``mask`` is V((r, c)) restricted to ``free[window]``, and V((r, c)) is empty
    outside the window.

    The window starts at the half-sizes ``start`` (up, down, left, right) and grows fourfold on
    every side where a visible cell touches an inner border.  Permissive visibility between two
    cells depends only on the cells of any rectangle holding both (a rectangle is convex), and a
    visible cell outside the window implies a visible cell on its border, so the result equals
    :func:`visible_from` whatever ``start`` is (tested).  ``extents`` are the visible cells'
    distances from (r, c) per side: a good ``start`` for a neighbouring cell.
    """
    h, w = free.shape
    up, down, left, right = start
    while True:
        r0, r1 = max(0, r - up), min(h, r + down + 1)
        c0, c1 = max(0, c - left), min(w, c + right + 1)
        sub = permissive_fov(free[r0:r1, c0:c1], r - r0, c - c0)
        grow = False
        if r0 > 0 and sub[0].any():
            up, grow = up * 4, True
        if r1 < h and sub[-1].any():
            down, grow = down * 4, True
        if c0 > 0 and sub[:, 0].any():
            left, grow = left * 4, True
        if c1 < w and sub[:, -1].any():
            right, grow = right * 4, True
        if not grow:
            sub &= free[r0:r1, c0:c1]
            rows = np.flatnonzero(sub.any(axis=1))
            cols = np.flatnonzero(sub.any(axis=0))
            if len(rows) == 0:  # (r, c) is an obstacle: nothing is visible
                return (slice(r0, r1), slice(c0, c1)), sub, (0, 0, 0, 0)
            ext = (r - r0 - int(rows[0]), int(rows[-1]) + r0 - r,
                   c - c0 - int(cols[0]), int(cols[-1]) + c0 - c)
            return (slice(r0, r1), slice(c0, c1)), sub, ext


def visible_from(
    free: np.ndarray, cell: tuple[int, int], model: VisibilityModel | None = None
) -> np.ndarray:
    """The visible set V(cell) as a boolean grid (False on obstacles; False everywhere if ``cell``
    is an obstacle)."""
    model = model or VisibilityModel()
    r, c = cell
    if not free[r, c]:
        return np.zeros(free.shape, dtype=bool)
    if model.model == "permissive" and model.radius is not None:
        return _ranged_view(free, (int(r), int(c)), model.radius)
    if model.model == "permissive":
        seen = permissive_fov(free, r, c, 0)
    else:
        seen = los_visible_from(free, cell)
    seen &= free
    if model.radius is not None:
        seen &= _range_mask(free.shape, cell, model.radius)
    return seen


def _ranged_view(free: np.ndarray, cell: tuple[int, int], radius: float) -> np.ndarray:
    """The permissive view of range ``radius`` computed on the window of the map that holds
    every cell within range (visibility between two cells depends only on their bounding box,
    :func:`fov_padding`, so the window changes nothing): O(radius^2) work instead of O(map)."""
    h, w = free.shape
    r, c = cell
    R = int(np.ceil(radius)) + 1
    r0, r1, c0, c1 = max(0, r - R), min(h, r + R + 1), max(0, c - R), min(w, c + R + 1)
    sub = free[r0:r1, c0:c1]
    seen = permissive_fov(sub, r - r0, c - c0, R) & sub
    seen &= _range_mask(sub.shape, (r - r0, c - c0), radius)
    out = np.zeros(free.shape, dtype=bool)
    out[r0:r1, c0:c1] = seen
    return out


#: the measured cost of one field of view (tcod's permissive FOV on generated cities of 128^2 to
#: 2048^2 cells, this 2-core machine): a fixed part and a part per map cell (every view of
#: unlimited range scans the map, and the arena builds combine whole-map grids); a ranged view
#: scans its window only; the exact line-of-sight model tests every free cell in Python
VIEW_SECONDS = 1e-4
VIEW_SECONDS_PER_MAP_CELL = 5e-9
LOS_SECONDS_PER_FREE_CELL = 3e-5


#: a block's views after its first, computed on the window its intersection still holds
#: (synth.model.abstraction._windowed_intersection), cost about this share of a whole-map view:
#: 0.4 measured on generated cities at block 8 (512^2: 53 s; 1024^2: about 520 s for 16,384
#: blocks and 339,643 views)
WINDOWED_VIEW_SHARE = 0.4


def block_views_seconds(free: np.ndarray, model: VisibilityModel | None, views: int,
                        blocks: int) -> float:
    """The estimated seconds of a block abstraction's visibility: ``views`` fields of view of
    which one per block (``blocks``) scans the map and, for the permissive model of unlimited
    range, the others are windowed (:data:`WINDOWED_VIEW_SHARE`); otherwise as
    :func:`views_seconds`."""
    model = model or VisibilityModel()
    if model.model != "permissive" or model.radius is not None:
        return views_seconds(free, model, views)
    blocks = min(blocks, views)
    return (views_seconds(free, model, blocks)
            + WINDOWED_VIEW_SHARE * views_seconds(free, model, views - blocks))


def views_seconds(free: np.ndarray, model: VisibilityModel | None, views: int) -> float:
    """The estimated seconds of ``views`` fields of view on ``free`` (the constants above):
    what an arena build costs before it starts, so that a map too large for it is refused with
    the estimate instead of running for hours."""
    model = model or VisibilityModel()
    if model.model != "permissive":
        return views * LOS_SECONDS_PER_FREE_CELL * int(free.sum())
    per_cell = VIEW_SECONDS_PER_MAP_CELL * free.size
    return views * (VIEW_SECONDS + per_cell)


# exact centre-to-centre line of sight -----------------------------------------------------------
def segment_clear(free: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """True iff the segment between the centres of cells a and b meets no obstacle interior.

    Exact: the segment is cut at every parameter where it crosses a grid line; each open piece
    of positive length lies inside exactly one cell, found from the piece's midpoint.  A piece
    through a lattice corner has zero length and is skipped, so touching a corner never blocks.
    """
    (r0, c0), (r1, c1) = a, b
    y0, x0, y1, x1 = r0 + 0.5, c0 + 0.5, r1 + 0.5, c1 + 0.5
    dy, dx = y1 - y0, x1 - x0
    ts = [0.0, 1.0]
    if dy:
        lo, hi = sorted((r0, r1))
        ts += [(k - y0) / dy for k in range(lo + 1, hi + 1)]
    if dx:
        lo, hi = sorted((c0, c1))
        ts += [(k - x0) / dx for k in range(lo + 1, hi + 1)]
    t = np.unique(np.asarray(ts))
    mid = (t[:-1] + t[1:]) / 2
    keep = (t[1:] - t[:-1]) > 1e-12
    rows = np.floor(y0 + mid[keep] * dy).astype(int)
    cols = np.floor(x0 + mid[keep] * dx).astype(int)
    return bool(free[rows, cols].all())


def los_visible_from(free: np.ndarray, cell: tuple[int, int]) -> np.ndarray:
    out = np.zeros(free.shape, dtype=bool)
    for r, c in zip(*np.nonzero(free), strict=True):
        out[r, c] = segment_clear(free, cell, (int(r), int(c)))
    return out


# tables of visible sets ---------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class VisibilityTable:
    """V(l) for every free cell l, as packed bitsets over the free cells.

    ``cells`` are the flat indices of the free cells (ascending); ``bits[i]`` packs the boolean row
    ``vis(cells[i], cells[j])`` for all j.  Symmetric by construction, but for the columns of
    the cells the model's static sensors watch (:func:`watched_cells`), which every row sees.
    """

    shape: tuple[int, int]
    cells: np.ndarray
    bits: np.ndarray
    model: VisibilityModel

    @property
    def n(self) -> int:
        return len(self.cells)

    def matrix(self) -> np.ndarray:
        """The dense n x n boolean matrix vis(l_i, l_j)."""
        return np.unpackbits(self.bits, axis=1, count=self.n).astype(bool)

    def row(self, i: int) -> np.ndarray:
        return np.unpackbits(self.bits[i], count=self.n).astype(bool)

    def grid_of(self, i: int) -> np.ndarray:
        """V(cells[i]) as a boolean grid of the map's shape."""
        out = np.zeros(self.shape[0] * self.shape[1], dtype=bool)
        out[self.cells[self.row(i)]] = True
        return out.reshape(self.shape)

    def counts(self) -> np.ndarray:
        """|V(l)| for every free cell."""
        return np.unpackbits(self.bits, axis=1, count=self.n).sum(axis=1)


def _rows(free: np.ndarray, model: VisibilityModel, cells: np.ndarray, lo: int, hi: int
          ) -> np.ndarray:
    w = free.shape[1]
    out = np.zeros((hi - lo, len(cells)), dtype=bool)
    if model.model == "permissive" and model.radius is None:  # one libtcod map for every row
        kernel = FovKernel(free)
        for i in range(lo, hi):
            r, c = divmod(int(cells[i]), w)
            out[i - lo] = kernel(r, c).ravel()[cells]
        return out
    for i in range(lo, hi):
        out[i - lo] = visible_from(free, divmod(int(cells[i]), w), model).ravel()[cells]
    return out


def _rows_job(args: tuple) -> np.ndarray:
    return np.packbits(_rows(*args), axis=1)


def visibility_table(
    free: np.ndarray,
    model: VisibilityModel | None = None,
    *,
    symmetrise: bool = True,
    workers: int | None = None,
) -> VisibilityTable:
    """Compute V(l) of every free cell of ``free`` (memory n^2/8 bytes for n free cells).

    ``workers``: processes for the fields of view (default: the environment variable
    ``SYNTH_WORKERS``, else 1; maps with fewer than 4000 free cells always use 1).  The result
    does not depend on it.
    """
    model = model or VisibilityModel()
    cells = np.flatnonzero(free.ravel())
    n = len(cells)
    workers = resolve_workers(workers)
    if n < 4000:
        workers = 1
    if workers > 1:
        bounds = np.linspace(0, n, 4 * workers + 1).astype(int)
        pairs = zip(bounds[:-1], bounds[1:], strict=True)
        jobs = [(free, model, cells, int(lo), int(hi)) for lo, hi in pairs]
        with process_pool(workers) as pool:
            packed = np.concatenate(pool.map(_rows_job, jobs))
        dense = np.unpackbits(packed, axis=1, count=n).astype(bool)
    else:
        dense = _rows(free, model, cells, 0, n)
    if symmetrise:
        dense &= dense.T
    if model.sensed:  # the team also sees what the static sensors watch (not symmetric)
        dense |= watched_cells(free, model).ravel()[cells][None, :]
    return VisibilityTable(free.shape, cells, np.packbits(dense, axis=1), model)


def asymmetric_pairs(free: np.ndarray, model: VisibilityModel | None = None) -> int:
    """Number of ordered pairs with vis(a, t) != vis(t, a) before symmetrisation (diagnostics)."""
    table = visibility_table(free, model, symmetrise=False)
    m = table.matrix()
    return int((m != m.T).sum())
