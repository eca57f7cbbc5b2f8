"""The open-loop look-ahead of the receding planner: a beam search over agent paths for many
roots at once (paper Problem 2, section IV-B; the value J of :mod:`synth.plan.receding`).

A *root* is a situation the planner wants to value: the agent's window of past vantage points,
the moves allowed first, and a forecast F_1 .. F_(H-1) (:meth:`synth.plan.shield.Shield.forecast`).
For a root, a path m_1 .. m_H (m_1 allowed first, m_(j+1) in succ_a(m_j), F_j(m_(j+1)) >= theta)
is worth

    J(m) = sum_{j=1..H} gamma^(j-1) F_(j-1)(m_j) g^K(m_j; Omega_j),        F_0 = 1,

Omega_j the window of the K vantage points before m_j.  At every depth all extensions of the
kept paths are scored and, per root, the B best are kept, at most one per (first move, last
location); ties prefer a first move that stays, then lower locations.  What a root returns is its
last non-empty layer (the longest paths, best first): with a beam wider than the tree it holds the
maximum of J over the longest paths (tested against a brute force).

All roots are searched together, so one gain query (:meth:`ViewTable.batch`) serves every
root's candidates at a depth: the closed-loop stage of the planner values tens of roots per
decision.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from synth.model.game import BeliefGame
from synth.plan.views import WindowGain


@dataclass
class Root:
    """One situation to value: the agent's past locations (the last is where it stands), the
    first moves allowed, and F_1 .. F_(H-1) (arrays over locations)."""

    history: Sequence[int]
    first: np.ndarray
    forecast: Sequence[np.ndarray]


@dataclass
class Layer:
    """A root's longest paths (one per row, best first) and their J."""

    paths: np.ndarray
    scores: np.ndarray

    @property
    def best(self) -> float:
        return float(self.scores[0]) if len(self.scores) else 0.0


def _successors(game: BeliefGame, locations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every agent move out of ``locations``: (index of the source, successor)."""
    m = game.arena.agent_moves
    count = m.indptr[locations + 1] - m.indptr[locations]
    owner = np.repeat(np.arange(len(locations)), count)
    offset = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    return owner, m.indices[np.repeat(m.indptr[locations], count) + offset].astype(np.int64)


def _keep(root: np.ndarray, first: np.ndarray, last: np.ndarray, score: np.ndarray,
          here: np.ndarray, beam: int) -> np.ndarray:
    """Indices of the kept extensions: per root the ``beam`` best, one per (first, last)."""
    order = np.lexsort((last, first, first != here, -score, root))
    m = int(max(first.max(), last.max())) + 1
    key = (root[order] * m + first[order]) * m + last[order]
    _, uniq = np.unique(key, return_index=True)
    order = order[np.sort(uniq)]
    r = root[order]
    rank = np.arange(len(order)) - np.searchsorted(r, r, side="left")
    return order[rank < beam]


def beam_search(game: BeliefGame, gain: WindowGain, roots: Sequence[Root], K: int,
                horizon: int, beam: int, discount: float, threshold: float) -> list[Layer]:
    """The longest paths of every root and their J (module docstring)."""
    n_roots = len(roots)
    windows = np.array([_window(r.history, K) for r in roots], dtype=np.int64).reshape(
        n_roots, K)
    here = np.array([int(r.history[-1]) for r in roots], dtype=np.int64)
    root = np.concatenate([np.full(len(r.first), i, dtype=np.int64)
                           for i, r in enumerate(roots)] + [np.zeros(0, dtype=np.int64)])
    cand = np.concatenate([np.asarray(r.first, dtype=np.int64) for r in roots]
                          + [np.zeros(0, dtype=np.int64)])
    out = [Layer(np.zeros((0, 0), dtype=np.int64), np.zeros(0)) for _ in roots]
    if len(cand) == 0:
        return out
    forecast = None
    if horizon > 1:
        forecast = np.stack([np.stack([np.asarray(f, dtype=float) for f in r.forecast[
            : horizon - 1]]) for r in roots])
    score = np.asarray(gain.batch(windows, cand, root), dtype=float)
    kept = _keep(root, cand, cand, score, here[root], beam)
    paths, root, score = cand[kept][:, None], root[kept], score[kept]
    _record(out, paths, root, score)
    for depth in range(1, horizon):
        src, nxt = _successors(game, paths[:, -1])
        weight = forecast[root[src], depth - 1, nxt]
        ok = weight >= max(threshold, 1e-12)
        src, nxt, weight = src[ok], nxt[ok], weight[ok]
        if len(nxt) == 0:
            break
        state_windows = np.concatenate([windows[root], paths], axis=1)[:, -K:]
        term = weight * np.asarray(gain.batch(state_windows, nxt, src), dtype=float)
        total = score[src] + discount**depth * term
        kept = _keep(root[src], paths[src, 0], nxt, total, here[root[src]], beam)
        paths = np.concatenate([paths[src[kept]], nxt[kept][:, None]], axis=1)
        root, score = root[src[kept]], total[kept]
        _record(out, paths, root, score)
    return out


def _window(history: Sequence[int], K: int) -> list[int]:
    """The last K locations, a shorter history padded with its first (Omega is a union)."""
    h = [int(x) for x in history][-K:]
    return [h[0]] * (K - len(h)) + h


def _record(out: list[Layer], paths: np.ndarray, root: np.ndarray, score: np.ndarray) -> None:
    """Each root with paths at this depth: these are its longest so far (kept best first)."""
    for r in np.unique(root).tolist():
        at = np.flatnonzero(root == r)
        out[r] = Layer(paths[at], score[at])
