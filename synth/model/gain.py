"""The exact visibility gain g^K of paper eq. 1 (section IV-A) and the receding gain metric (VII-A).

Definitions (DESIGN.md section 2, "Gain"):

* ``V(l)`` is the visible set of the free cell l under the project's one visibility model
  (:mod:`synth.model.visibility`; ``permissive`` = tcod ``FOV_PERMISSIVE_8`` by default).
* ``Omega`` is the set of cells seen from the last K vantage points, ``Omega = V(l_{i-K}) u ... u
  V(l_{i-1})`` (paper eq. 1 writes the union up to ``j = i``, which would include the candidate
  ``l_i`` itself and make every gain zero; we read it as the K vantage points *before* the
  candidate, as DESIGN does).  ``K = None`` means K = infinity (everything seen so far).
* ``g(l) = |V(l) u Omega| - |Omega| = |V(l) \\ Omega|`` for free l; ``g = 0`` on obstacles.  Only
  free cells count (obstacle cells in ``seen`` are ignored: V(l) holds free cells only).

How it is computed (timings in docs/gain-model.md, from ``bench/bench_gain.py``):

* **symmetry**: visibility is symmetric, so ``g(l) = #{u in U : l in V(u)}`` with ``U = L \\ Omega``
  the unseen free cells: one field of view per *unseen* cell, summed, gives the gain at *every* l.
* **direct**: one field of view per candidate l, counting its unseen cells; cheaper when the
  candidate set (for example the planner's reach set R*) is smaller than U.
  :func:`exact_gain` picks whichever needs fewer fields of view.
* **incremental updates** (:class:`GainField`): when a vantage point is added, only the cells that
  become seen change the gain, ``g <- g - sum_{u newly seen} 1[V(u)]``; when a vantage point leaves
  the receding window, ``g <- g + sum_{u newly unseen} 1[V(u)]``.  A whole greedy exploration costs
  about two fields of view per free cell in total instead of |L| per step.
* **windowed fields of view** (:func:`visible_window`): on large maps the field of view of u is
  :func:`~synth.model.visibility.grown_fov`, computed on a rectangle around u grown while visible
  cells touch its border (equal to :func:`~synth.model.visibility.visible_from`, tested), which
  saves the whole-map copy and summation per field of view.
* **processes** (``workers=``): the sums over cells are split into contiguous runs of cells, each
  summed in its own process; addition commutes, so the result does not depend on the number of
  processes (tested).  The pool (:func:`synth.model.pool.shared_pool`) is started on first use and
  kept for the life of the process, so its start-up is paid once, not per call.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence

import numpy as np

from synth.model.pool import resolve_workers, shared_pool
from synth.model.visibility import FovKernel, VisibilityModel, grown_fov, visible_from

Cell = tuple[int, int]

_WINDOW_START = 32  # initial half-size of a field-of-view window
_WINDOW_MIN_MAP = 256 * 256  # up to this area the whole map is as cheap as a window
_PARALLEL_MIN_CELLS = 4000  # fewer fields of view than this are summed in one process


# input validation ----------------------------------------------------------------------------
def as_free_grid(grid: object) -> np.ndarray:
    """The free-cell mask of ``grid`` (a GridMap or a 2-D boolean array), validated.

    Raises ``TypeError`` for a non-boolean array and ``ValueError`` for a wrong shape or NaNs.
    """
    free = getattr(grid, "free", grid)
    arr = np.asarray(free)
    if arr.dtype.kind == "f" and np.isnan(arr).any():
        raise ValueError("the map contains NaN; expected a boolean array (True = free)")
    if arr.dtype != np.bool_:
        raise TypeError(f"the map must be a boolean array (True = free), got dtype {arr.dtype}")
    if arr.ndim != 2 or arr.size == 0:
        raise ValueError(f"the map must be a non-empty 2-D array, got shape {arr.shape}")
    return arr


def as_seen_mask(seen: object, shape: tuple[int, ...]) -> np.ndarray:
    """Validate the seen set Omega: a boolean array of the map's shape."""
    arr = np.asarray(seen)
    if arr.dtype.kind == "f" and np.isnan(arr).any():
        raise ValueError("the seen set contains NaN; expected a boolean array (True = seen)")
    if arr.dtype != np.bool_:
        raise TypeError(
            f"the seen set must be a boolean array (True = seen), got dtype {arr.dtype}")
    if arr.shape != tuple(shape):
        raise ValueError(f"the seen set has shape {arr.shape}, the map has shape {tuple(shape)}")
    return arr


def candidate_mask(candidates: object, free: np.ndarray) -> np.ndarray:
    """Candidates as a boolean mask over the map (a mask, or an iterable of (row, col))."""
    if isinstance(candidates, np.ndarray) and candidates.dtype == np.bool_:
        if candidates.shape != free.shape:
            raise ValueError(
                f"the candidate mask has shape {candidates.shape}, the map has {free.shape}"
            )
        return candidates & free
    mask = np.zeros(free.shape, dtype=bool)
    cells = np.asarray(list(candidates), dtype=np.int64).reshape(-1, 2)  # type: ignore[arg-type]
    h, w = free.shape
    bad = (cells[:, 0] < 0) | (cells[:, 0] >= h) | (cells[:, 1] < 0) | (cells[:, 1] >= w)
    if bad.any():
        raise ValueError(f"candidate cell {tuple(cells[bad][0])} is outside the {h}x{w} map")
    mask[cells[:, 0], cells[:, 1]] = True
    return mask & free


# fields of view ------------------------------------------------------------------------------
def visible_window(
    free: np.ndarray, cell: Cell, model: VisibilityModel | None = None
) -> tuple[tuple[slice, slice], np.ndarray]:
    """V(cell) as ``(window, mask)``: ``mask`` is V(cell) restricted to ``free[window]`` and V(cell)
    is empty outside the window.  Equal to :func:`visible_from` (see the module docstring)."""
    model = model or VisibilityModel()
    h, w = free.shape
    r, c = cell
    if model.model != "permissive" or h * w <= _WINDOW_MIN_MAP:
        return (slice(0, h), slice(0, w)), visible_from(free, cell, model)
    if model.radius is not None:  # the range bounds the window; no growth needed
        k = int(np.ceil(model.radius)) + 1
        win = (slice(max(0, r - k), min(h, r + k + 1)), slice(max(0, c - k), min(w, c + k + 1)))
        sub = visible_from(free[win], (r - win[0].start, c - win[1].start), model)
        return win, sub
    if not free[r, c]:
        return (slice(r, r + 1), slice(c, c + 1)), np.zeros((1, 1), dtype=bool)
    win, sub, _ = grown_fov(free, r, c, (_WINDOW_START,) * 4)
    return win, sub


def warm_pool(workers: int | None = None) -> int:
    """Start the process pool of the parallel sums now (each process computes a few fields of
    view), so that a later timed gain does not pay for the start; returns the process count.
    A no-op for one process."""
    workers = resolve_workers(workers)
    if workers > 1:
        probe = np.ones((8, 8), dtype=bool)
        job = (probe, np.argwhere(probe)[:4], VisibilityModel())
        shared_pool(workers).map(_partial_sum, [job] * workers)
    return workers


def _partial_sum(job: tuple[np.ndarray, np.ndarray, VisibilityModel]) -> np.ndarray:
    free, cells, model = job
    part = np.zeros(free.shape, dtype=np.int32)
    _accumulate(part, free, cells, +1, model)
    return part


def _accumulate(total: np.ndarray, free: np.ndarray, cells: np.ndarray, sign: int,
                model: VisibilityModel, workers: int = 1) -> None:
    """``total += sign * sum_{u in cells} 1[V(u)]`` (int32 grid), one field of view per cell;
    with ``workers > 1`` (and enough cells) summed by that many processes."""
    if workers > 1 and len(cells) >= _PARALLEL_MIN_CELLS:
        chunks = np.array_split(cells, 4 * workers)  # contiguous: raster order kept per chunk
        jobs = [(free, ch, model) for ch in chunks if len(ch)]
        for part in shared_pool(workers).imap_unordered(_partial_sum, jobs):
            if sign > 0:
                total += part
            else:
                total -= part
        return
    h, w = free.shape
    if model.model == "permissive" and model.radius is None and h * w <= _WINDOW_MIN_MAP:
        _accumulate_small(total, free, cells, sign)
        return
    if model.model == "permissive" and model.radius is None:
        # cells come in raster order: start each window from the previous cell's visible extents
        ext = (_WINDOW_START,) * 4
        for r, c in cells.tolist():
            if not free[r, c]:
                continue
            start = tuple(max(_WINDOW_START, e + 4) for e in ext)
            win, sub, ext = grown_fov(free, r, c, start)  # type: ignore[arg-type]
            if sign > 0:
                total[win] += sub
            else:
                total[win] -= sub
        return
    for r, c in cells:
        win, sub = visible_window(free, (int(r), int(c)), model)
        if sign > 0:
            total[win] += sub
        else:
            total[win] -= sub


def _accumulate_small(total: np.ndarray, free: np.ndarray, cells: np.ndarray, sign: int,
                      batch: int = 64) -> None:
    """The hot loop of :func:`_accumulate` on small maps: the very call of
    :func:`~synth.model.visibility.visible_from` for the permissive model (tcod, obstacles opaque
    and never lit), with the per-call numpy work batched: fields of view are stacked and summed
    ``batch`` at a time, and the mask ``& free`` is applied once to the sum."""
    buf = np.empty((batch,) + free.shape, dtype=bool)
    fov = FovKernel(free)
    part = np.zeros(free.shape, dtype=np.int32)
    k = 0
    for r, c in cells.tolist():
        buf[k] = fov(r, c)
        k += 1
        if k == batch:
            part += buf.sum(axis=0, dtype=np.int32)
            k = 0
    if k:
        part += buf[:k].sum(axis=0, dtype=np.int32)
    part[~free] = 0
    if sign > 0:
        total += part
    else:
        total -= part


def visibility_counts(grid: object, model: VisibilityModel | None = None, *,
                      workers: int | None = None) -> np.ndarray:
    """``|V(l)|`` for every cell (0 on obstacles): the gain for an empty seen set, an int32 grid.

    It depends on the map only, so it can be computed once per map (offline) and handed to
    :class:`GainField` or :func:`exact_gain` (``counts=``): then ``g = |V(l)| - |V(l) n Omega|``
    needs one field of view per *seen* cell only.  ``workers``: processes (see :func:`exact_gain`).
    """
    free = as_free_grid(grid)
    total = np.zeros(free.shape, dtype=np.int32)
    _accumulate(total, free, np.argwhere(free), +1, model or VisibilityModel(),
                resolve_workers(workers))
    return total


def exact_gain(
    grid: object,
    seen: object,
    candidates: object | None = None,
    *,
    model: VisibilityModel | None = None,
    counts: np.ndarray | None = None,
    method: str = "auto",
    workers: int | None = None,
) -> np.ndarray:
    """The exact gain ``g(l) = |V(l) \\ Omega|`` of paper eq. 1 at every free cell (or candidate).

    ``grid``: boolean array (True = free) or a GridMap; ``seen``: boolean array of the same shape,
    the set Omega.  ``candidates``: optional boolean mask or iterable of (row, col); the result is
    then only computed there (zero elsewhere).  ``counts``: optional :func:`visibility_counts` of
    the map (enables the ``complement`` method).  ``method``: ``auto`` (fewest fields of view),
    ``symmetric`` (one per unseen cell), ``direct`` (one per candidate) or ``complement`` (one per
    seen cell, needs ``counts``).  ``workers``: processes for the ``symmetric`` and ``complement``
    sums (default ``$SYNTH_WORKERS``, else 1; sums of fewer than 4000 fields of view always use
    one; the result does not depend on it).  Returns a float64 array of the map's shape, zero off
    free cells.
    """
    free = as_free_grid(grid)
    workers = resolve_workers(workers)
    seen_mask = as_seen_mask(seen, free.shape)
    model = model or VisibilityModel()
    unseen = free & ~seen_mask
    cand = free if candidates is None else candidate_mask(candidates, free)
    n_unseen, n_cand, n_seen = int(unseen.sum()), int(cand.sum()), int((free & seen_mask).sum())
    if counts is not None and counts.shape != free.shape:
        raise ValueError(f"counts has shape {counts.shape}, the map has shape {free.shape}")
    if method == "auto":
        costs = {"symmetric": n_unseen, "direct": n_cand}
        if counts is not None:
            costs["complement"] = n_seen
        method = min(costs, key=costs.__getitem__)
    if method == "symmetric":
        total = np.zeros(free.shape, dtype=np.int32)
        _accumulate(total, free, np.argwhere(unseen), +1, model, workers)
    elif method == "complement":
        if counts is None:
            raise ValueError("method 'complement' needs counts=visibility_counts(grid)")
        total = counts.astype(np.int32, copy=True)
        _accumulate(total, free, np.argwhere(free & seen_mask), -1, model, workers)
    elif method == "direct":
        total = np.zeros(free.shape, dtype=np.int32)
        for r, c in np.argwhere(cand):
            win, sub = visible_window(free, (int(r), int(c)), model)
            total[r, c] = np.count_nonzero(sub & unseen[win])
    else:
        raise ValueError(f"unknown method {method!r} (auto, symmetric, direct, complement)")
    out = total.astype(np.float64)
    out[~cand] = 0.0
    return out


def seen_from(grid: object, vantage_points: Iterable[Cell],
              model: VisibilityModel | None = None) -> np.ndarray:
    """``Omega = union of V(l_j)`` over the given vantage points (boolean grid)."""
    free = as_free_grid(grid)
    out = np.zeros(free.shape, dtype=bool)
    for cell in vantage_points:
        win, sub = visible_window(free, tuple(cell), model)
        out[win] |= sub
    return out


def window_seen(grid: object, history: Sequence[Cell], K: int | None,
                model: VisibilityModel | None = None) -> np.ndarray:
    """Omega of eq. 1 for the next vantage point: the union of V(l_j) over the last K points of
    ``history`` (all of them for ``K = None``)."""
    pts = list(history) if K is None else list(history)[max(0, len(history) - K):]
    return seen_from(grid, pts, model)


# incremental updates -------------------------------------------------------------------------
class GainField:
    """The exact gain g^K over all free cells, kept up to date as vantage points are added.

    State: the multiplicity ``m(x)`` = number of vantage points in the window that see x, so
    ``Omega = {m > 0}``, and the gain grid ``g(l) = #{u in L : m(u) = 0, l in V(u)}``.  Visiting l
    adds V(l) to ``m``; every cell whose multiplicity goes 0 -> 1 subtracts its V(u) from g.  With a
    finite window K the oldest vantage point then leaves: cells going 1 -> 0 add their V(u) back.
    Exact at every step (tested against :func:`exact_gain`).
    """

    def __init__(self, grid: object, K: int | None = None, *,
                 model: VisibilityModel | None = None, counts: np.ndarray | None = None) -> None:
        self.free = as_free_grid(grid)
        if K is not None and K < 1:
            raise ValueError(f"the window K must be >= 1 or None (infinite), got {K}")
        self.K = K
        self.model = model or VisibilityModel()
        if counts is None:
            counts = visibility_counts(self.free, self.model)
        elif counts.shape != self.free.shape:
            raise ValueError(f"counts has shape {counts.shape}, the map has {self.free.shape}")
        self._g = counts.astype(np.int32, copy=True)
        self._m = np.zeros(self.free.shape, dtype=np.int32)
        self._window: deque[tuple[Cell, tuple[slice, slice], np.ndarray]] = deque()
        self.n_free = int(self.free.sum())

    @property
    def gain(self) -> np.ndarray:
        """g(l) for the next vantage point, float64, zero off free cells (a copy)."""
        return self._g.astype(np.float64)

    @property
    def seen(self) -> np.ndarray:
        """Omega: the cells seen from the vantage points in the window."""
        return self._m > 0

    @property
    def coverage(self) -> float:
        return float(np.count_nonzero(self._m)) / self.n_free

    def visit(self, cell: Cell) -> int:
        """Add the vantage point ``cell``; returns the number of newly seen cells (= g(cell))."""
        r, c = int(cell[0]), int(cell[1])
        if not (0 <= r < self.free.shape[0] and 0 <= c < self.free.shape[1]) or not self.free[r, c]:
            raise ValueError(f"vantage point {(r, c)} is not a free cell of the map")
        win, sub = visible_window(self.free, (r, c), self.model)
        m = self._m[win]
        new = sub & (m == 0)
        m += sub
        rows, cols = np.nonzero(new)
        newly = np.stack([rows + win[0].start, cols + win[1].start], axis=1)
        _accumulate(self._g, self.free, newly, -1, self.model)
        self._window.append(((r, c), win, sub))
        if self.K is not None and len(self._window) > self.K:
            _, owin, osub = self._window.popleft()
            om = self._m[owin]
            om -= osub
            rows, cols = np.nonzero(osub & (om == 0))
            lost = np.stack([rows + owin[0].start, cols + owin[1].start], axis=1)
            _accumulate(self._g, self.free, lost, +1, self.model)
        return len(newly)


# the receding gain metric (paper VII-A) ------------------------------------------------------
def receding_gain(grid: object, path: Sequence[Cell], K: int = 5,
                  model: VisibilityModel | None = None) -> np.ndarray:
    """Per time step i: ``|V(l_i) \\ (V(l_{i-K}) u ... u V(l_{i-1}))| / |L|`` (paper VII-A).

    Step 0 has no history and is 0 by convention (the paper's plot starts at 0).  Consecutive equal
    cells (the agent standing still) count as separate time steps, so after standing still for K
    steps the surroundings count as unseen again, as in the paper's discussion of its spikes.
    """
    free = as_free_grid(grid)
    n_free = int(free.sum())
    cache: dict[Cell, tuple[tuple[slice, slice], np.ndarray]] = {}
    m = np.zeros(free.shape, dtype=np.int32)
    out = np.zeros(len(path))
    views: deque[tuple[tuple[slice, slice], np.ndarray]] = deque()
    for i, cell in enumerate(path):
        key = (int(cell[0]), int(cell[1]))
        if key not in cache:
            cache[key] = visible_window(free, key, model)
        win, sub = cache[key]
        if i > 0:
            out[i] = np.count_nonzero(sub & (m[win] == 0)) / n_free
        m[win] += sub
        views.append((win, sub))
        if len(views) > K:
            owin, osub = views.popleft()
            m[owin] -= osub
    return out
