"""What the agent sees: the visible sets V(l) of the game's locations on the vantage map, and the
gain g^K of paper eq. 1 (section IV-A) for a window of past vantage points.

For the window of the last K vantage points ``l_{i-K}, ..., l_{i-1}``

    Omega = V(l_{i-K}) u ... u V(l_{i-1}),        g^K(l; Omega) = |V(l) minus Omega|

(:mod:`synth.model.gain` fixes the reading of the window, and the receding gain of paper VII-A
is this gain over the number of free cells, step by step).  A planner that looks several steps
ahead needs g^K under many different windows, one per branch of its search, so the visible sets
are kept packed, eight cells to a byte: Omega is the bitwise OR of K rows and g^K at a set of
candidates one AND-NOT and a population count per candidate.  :class:`ViewTable` is that exact
gain (equal to :func:`synth.model.gain.exact_gain` on the same window, tested);
:class:`FunctionGain` puts any gain function of the planner's interface (``gain(free, seen,
candidates) -> grid``: the exact gain, the CNN of paper V-C, the hybrid) behind the same query.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np

from synth.model.grid import GridMap
from synth.model.visibility import VisibilityModel, visible_from, watched_cells

GainFunction = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


class WindowGain(Protocol):
    """g^K at candidate locations for the window of vantage points ``window`` (locations)."""

    def __call__(self, window: Sequence[int], candidates: np.ndarray) -> np.ndarray: ...

    def batch(self, windows: np.ndarray, candidates: np.ndarray, owner: np.ndarray
              ) -> np.ndarray:
        """g^K(candidates[i]; Omega of windows[owner[i]]) for every i; ``windows`` is an
        (m, K) array of locations (a shorter window repeats its first location)."""
        ...


class ViewTable:
    """V(l) on the vantage map for the vantage cell of every location l, packed, computed on
    first use.  ``cells[l]`` is the (row, col) of location l on the vantage map.  Up to
    ``dense_bytes`` the rows live in one array, above it in a dictionary of the rows computed."""

    def __init__(self, vantage_map: GridMap, cells: np.ndarray,
                 model: VisibilityModel | None = None, dense_bytes: int = 64 << 20) -> None:
        self.free = vantage_map.free
        self.cells = np.asarray(cells, dtype=np.int64)
        self.model = model or VisibilityModel()
        self.n_free = int(self.free.sum())
        n = len(self.cells)
        self._bytes = -(-self.free.size // 64) * 8  # whole 64-bit words (zero padding)
        self.dense = n * self._bytes <= dense_bytes
        self._packed = np.zeros((n if self.dense else 0, self._bytes), dtype=np.uint8)
        self._rows: dict[int, np.ndarray] = {}
        self._known = np.zeros(n, dtype=bool)
        self.watched = watched_cells(self.free, self.model)  # the static sensors' cells
        watched = np.packbits(self.watched.ravel())
        self._watched = np.zeros(self._bytes, dtype=np.uint8)  # C, seen at every step
        self._watched[: len(watched)] = watched

    def packed(self, locations: np.ndarray | Sequence[int]) -> np.ndarray:
        """The packed V(l) of ``locations``, one row each."""
        locs = np.asarray(locations, dtype=np.int64)
        for loc in np.unique(locs[~self._known[locs]]).tolist():
            r, c = self.cells[loc]
            bits = np.packbits(visible_from(self.free, (int(r), int(c)), self.model).ravel())
            row = np.zeros(self._bytes, dtype=np.uint8)
            row[: len(bits)] = bits
            if self.dense:
                self._packed[loc] = row
            else:
                self._rows[loc] = row
            self._known[loc] = True
        if self.dense:
            return self._packed[locs]
        if len(locs) == 0:
            return np.zeros((0, self._bytes), dtype=np.uint8)
        return np.stack([self._rows[loc] for loc in locs.tolist()])

    def fill(self, progress: Callable[[int, int], None] | None = None) -> bool:
        """Compute every V(l) now when the table is dense (else they stay lazy); returns
        whether it did."""
        if not self.dense:
            return False
        todo = np.flatnonzero(~self._known)
        for i, chunk in enumerate(np.array_split(todo, max(1, len(todo) // 64)), start=1):
            self.packed(chunk)
            if progress is not None:
                progress(i, max(1, len(todo) // 64))
        return True

    def omega(self, window: Sequence[int]) -> np.ndarray:
        """Omega of the window and the cells the static sensors watch, packed (C alone for an
        empty window)."""
        if len(window) == 0:
            return self._watched.copy()
        return np.bitwise_or.reduce(self.packed(list(window)), axis=0) | self._watched

    def seen(self, window: Sequence[int]) -> np.ndarray:
        """Omega of the window as a boolean grid of the vantage map's shape."""
        bits = np.unpackbits(self.omega(window), count=self.free.size)
        return bits.reshape(self.free.shape).astype(bool)

    def visible(self, location: int) -> np.ndarray:
        """V(l) as a boolean grid."""
        bits = np.unpackbits(self.packed([location])[0], count=self.free.size)
        return bits.reshape(self.free.shape).astype(bool)

    def gain_given(self, omega: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        """|V(l) minus Omega| for every candidate l, Omega packed (int64)."""
        rows = self.packed(candidates)
        return np.bitwise_count(rows & ~omega).sum(axis=1, dtype=np.int64)

    def __call__(self, window: Sequence[int], candidates: np.ndarray) -> np.ndarray:
        return self.gain_given(self.omega(window), candidates)

    def batch(self, windows: np.ndarray, candidates: np.ndarray, owner: np.ndarray,
              chunk: int = 512) -> np.ndarray:
        """g^K for many (window, candidate) pairs (:class:`WindowGain`), in chunks that stay
        in the cache."""
        windows = np.asarray(windows, dtype=np.int64)
        cand = np.asarray(candidates, dtype=np.int64)
        owner = np.asarray(owner, dtype=np.int64)
        used, at = np.unique(windows, return_inverse=True)
        at = at.reshape(windows.shape)
        if self.dense:
            self.packed(np.union1d(used, cand))  # computed once, then read as words
            table = self._packed.view(np.uint64)
            rows = table[used]
        else:
            rows, table = self.packed(used).view(np.uint64), None
        not_omega = rows[at[:, 0]] | self._watched.view(np.uint64)[None, :]
        for j in range(1, at.shape[1]):
            not_omega |= rows[at[:, j]]
        np.invert(not_omega, out=not_omega)
        out = np.empty(len(cand), dtype=np.int64)
        for s in range(0, len(cand), chunk):
            part = cand[s : s + chunk]
            x = table[part] if table is not None else self.packed(part).view(np.uint64)
            x &= not_omega[owner[s : s + chunk]]
            out[s : s + chunk] = np.bitwise_count(x).sum(axis=1, dtype=np.int64)
        return out


class FunctionGain:
    """A gain function ``gain(free, seen, candidates) -> grid`` (the planner's interface, paper
    section V) asked as a :class:`WindowGain`: Omega comes from the view table, the gain
    function rates the candidates' vantage cells."""

    def __init__(self, gain: GainFunction, views: ViewTable) -> None:
        self.gain = gain
        self.views = views

    def __call__(self, window: Sequence[int], candidates: np.ndarray) -> np.ndarray:
        cand = np.asarray(candidates, dtype=np.int64)
        cells = self.views.cells[cand]
        mask = np.zeros(self.views.free.shape, dtype=bool)
        mask[cells[:, 0], cells[:, 1]] = True
        grid = np.asarray(self.gain(self.views.free, self.views.seen(window), mask), dtype=float)
        return grid[cells[:, 0], cells[:, 1]]

    def batch(self, windows: np.ndarray, candidates: np.ndarray, owner: np.ndarray
              ) -> np.ndarray:
        """One call of the gain function per window (:class:`WindowGain`)."""
        cand = np.asarray(candidates, dtype=np.int64)
        owner = np.asarray(owner, dtype=np.int64)
        out = np.zeros(len(cand), dtype=float)
        for w in np.unique(owner).tolist():
            at = owner == w
            out[at] = self(list(np.asarray(windows[w]).tolist()), cand[at])
        return out
