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

Visible sets of every free cell are stored as packed bitsets (:class:`VisibilityTable`): row i is
the set V(l_i) over the map's free cells in index order, packed with ``np.packbits`` (bit order
"big"), the form synthesis and the gain both use.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import tcod.map

from synth.errors import GameError

MODELS = ("permissive", "los")


@dataclass(frozen=True)
class VisibilityModel:
    """Which line-of-sight rule and which range; hashable so it can key caches."""

    model: str = "permissive"
    radius: float | None = None

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise GameError(f"unknown visibility model {self.model!r} (known: {', '.join(MODELS)})")
        if self.radius is not None and self.radius < 0:
            raise GameError(f"visibility range must be >= 0, got {self.radius}")


def _range_mask(shape: tuple[int, int], cell: tuple[int, int], radius: float | None) -> np.ndarray:
    h, w = shape
    r0, c0 = cell
    rr = np.arange(h)[:, None] - r0
    cc = np.arange(w)[None, :] - c0
    if radius is None:
        return np.ones(shape, dtype=bool)
    return rr * rr + cc * cc <= radius * radius + 1e-9


def permissive_fov(free: np.ndarray, r: int, c: int, radius: int = 0) -> np.ndarray:
    """tcod's ``FOV_PERMISSIVE_8`` from (r, c), walls not lit.

    tcod sees only the source cell on a map one cell high or wide; such maps are padded with an
    obstacle border first (which changes nothing elsewhere: tested on random maps).
    """
    if min(free.shape) > 1:
        return tcod.map.compute_fov(free, (int(r), int(c)), radius=radius, light_walls=False,
                                    algorithm=tcod.constants.FOV_PERMISSIVE_8)
    padded = np.pad(free, 1, constant_values=False)
    out = tcod.map.compute_fov(padded, (int(r) + 1, int(c) + 1), radius=radius,
                               light_walls=False, algorithm=tcod.constants.FOV_PERMISSIVE_8)
    return out[1:-1, 1:-1]


def visible_from(
    free: np.ndarray, cell: tuple[int, int], model: VisibilityModel | None = None
) -> np.ndarray:
    """The visible set V(cell) as a boolean grid (False on obstacles; False everywhere if ``cell``
    is an obstacle)."""
    model = model or VisibilityModel()
    r, c = cell
    if not free[r, c]:
        return np.zeros(free.shape, dtype=bool)
    if model.model == "permissive":
        radius = 0 if model.radius is None else int(np.ceil(model.radius)) + 1
        seen = permissive_fov(free, r, c, radius)
    else:
        seen = los_visible_from(free, cell)
    seen &= free
    if model.radius is not None:
        seen &= _range_mask(free.shape, cell, model.radius)
    return seen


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
    ``vis(cells[i], cells[j])`` for all j.  Symmetric by construction.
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


def process_pool(workers: int):
    """A pool of ``workers`` processes: forked, or from a fork server once torch (whose threads
    make a plain fork unsafe) is loaded."""
    import multiprocessing as mp
    import sys

    return mp.get_context("forkserver" if "torch" in sys.modules else "fork").Pool(workers)


def _rows(free: np.ndarray, model: VisibilityModel, cells: np.ndarray, lo: int, hi: int
          ) -> np.ndarray:
    w = free.shape[1]
    out = np.zeros((hi - lo, len(cells)), dtype=bool)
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
    if workers is None:
        workers = int(os.environ.get("SYNTH_WORKERS", "1"))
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
    return VisibilityTable(free.shape, cells, np.packbits(dense, axis=1), model)


def asymmetric_pairs(free: np.ndarray, model: VisibilityModel | None = None) -> int:
    """Number of ordered pairs with vis(a, t) != vis(t, a) before symmetrisation (diagnostics)."""
    table = visibility_table(free, model, symmetrise=False)
    m = table.matrix()
    return int((m != m.T).sum())
