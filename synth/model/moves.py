"""Moves of a player of speed v (DESIGN.md section 2, "Moves").

Per step a player at a free cell moves to any free cell at graph distance <= v through free cells
of the 4-connected grid (staying is allowed).  This equals "exactly v actions from {stay, N, S, W,
E}", the upstream authors' encoding.

Relations are scipy CSR matrices over the free cells in index order (``GridMap.free_cells()``):
``M[i, j]`` is True iff cell j is reachable from cell i in one move.  They are symmetric.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from synth.errors import GameError


def step_adjacency(free: np.ndarray) -> sp.csr_matrix:
    """One elementary step (stay, N, S, W, E) between free cells, as a boolean CSR matrix."""
    h, w = free.shape
    cells = np.flatnonzero(free.ravel())
    pos = -np.ones(h * w, dtype=np.int64)
    pos[cells] = np.arange(len(cells))
    rows, cols = [np.arange(len(cells))], [np.arange(len(cells))]
    r, c = np.divmod(cells, w)
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        rr, cc = r + dr, c + dc
        ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
        tgt = np.full(len(cells), -1)
        tgt[ok] = pos[rr[ok] * w + cc[ok]]
        good = tgt >= 0
        rows.append(np.flatnonzero(good))
        cols.append(tgt[good])
    rr_, cc_ = np.concatenate(rows), np.concatenate(cols)
    n = len(cells)
    return sp.csr_matrix((np.ones(len(rr_), dtype=bool), (rr_, cc_)), shape=(n, n))


def reach_within(free: np.ndarray, speed: int) -> sp.csr_matrix:
    """Cells reachable in at most ``speed`` elementary steps: the move relation of speed v."""
    if speed < 1:
        raise GameError(f"speed must be >= 1, got {speed}")
    step = step_adjacency(free).astype(np.int32)
    reach = step
    for _ in range(speed - 1):
        reach = reach @ step
        reach.data[:] = 1  # keep counts bounded
    out = reach.astype(bool).tocsr()
    out.sort_indices()
    return out
