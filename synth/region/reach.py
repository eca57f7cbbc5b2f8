"""The maximal reach set R* (paper section V-B, eq. 2; the reading of DESIGN.md section 2).

The paper's recursion has typos; we read it as follows.  From the current state (l_a, b):

    R^0 = {l_a},  S_0 = {b}
    S_j = U { succ_env(l, s) : l in R^(j-1), s in S_(j-1) }          (what the target may know)
    R^j = { l' in succ_a(l) for some l in R^(j-1) : (l', s') in W for every s' in S_j }

R* is the union of R^1, R^2, ... up to the first j where R^j is empty or (R^j, S_j) equals
(R^(j-1), S_(j-1)).  Every l' in R^j has a parent in R^(j-1); the chain of parents is its witness
path.  Following a witness path without reacting to the target keeps every visited state in W:
after j steps the agent stands on some l' in R^j and the target's knowledge is some s' in S_j
(S_j over-approximates it, whatever path the agent took), and (l', s') is in W by construction.

This is conservative on purpose: the same l' must be safe for every s' in S_j, where S_j also
collects what the target may know when the agent had walked *another* path.

``mode="path"`` is a tighter version that stays sound: every location l' in R^j keeps one
witness path and its own knowledge set, computed along that path only,

    S_j(l') = U { succ_env(l, s) : s in S_(j-1)(l) }     for the chosen parent l of l',

and l' enters R^j when (l', s') is in W for every s' in S_j(l'); among several parents the one
with the smallest knowledge set is kept.  Following the witness path, the true knowledge after
i steps lies in S_i of the path's i-th location, so every visited state is in W.  Both readings are
tested for exactly that property (tests/test_reach.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from synth.model.game import BeliefGame
from synth.region.winning import WinningRegion, as_region


@dataclass
class ReachSet:
    """R* with its layers and witness paths."""

    layers: list[np.ndarray]
    knowledge: list[np.ndarray]
    parent: list[dict[int, int]] = field(repr=False)

    @property
    def cells(self) -> np.ndarray:
        """R* itself: every location in some layer R^j, j >= 1 (sorted)."""
        if not self.layers:
            return np.zeros(0, dtype=np.int64)
        return np.unique(np.concatenate(self.layers))

    @property
    def depth(self) -> int:
        return len(self.layers)

    def first_layer(self, loc: int) -> int:
        """The smallest j >= 1 with loc in R^j (-1 if loc is not in R*)."""
        for j, layer in enumerate(self.layers, start=1):
            if loc in set(layer.tolist()):
                return j
        return -1

    def path_to(self, loc: int, layer: int | None = None) -> list[int]:
        """Witness path [l_1, ..., l_j = loc] with l_i in R^i (l_0, the start, not included)."""
        j = self.first_layer(loc) if layer is None else layer
        if j < 1:
            raise KeyError(f"location {loc} is not in R*")
        path = [loc]
        for i in range(j, 1, -1):  # parent[i] maps R^i to R^(i-1)
            path.append(self.parent[i][path[-1]])
        return path[::-1]


def env_image(game: BeliefGame, agents: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The set of successor values of all states (l, s), l in ``agents``, s in ``values``
    (ascending).  From the IR's CSR arrays when they are built; otherwise straight from the
    rule, per value s: T = succ_t(gamma(s)); every c' in T seen from some l is a successor, and
    each l's hidden part alpha(T minus V(l)) its belief successor."""
    agents = np.asarray(agents, dtype=np.int64)
    values = np.asarray(values, dtype=np.int64)
    out = np.zeros(game.n_values, dtype=bool)
    if "env_ptr" in game.__dict__:
        states = (agents[:, None] * game.n_values + values[None, :]).ravel()
        _, succ = _csr_rows(game.env_ptr, game.env_succ, states)
        out[succ] = True
        return np.flatnonzero(out)
    vis = game.arena.vis[agents]
    for s in values.tolist():
        cells = np.flatnonzero(game.target_successors(s))
        out[cells[vis[:, cells].any(axis=0)]] = True
        beliefs = game.belief_successors(s, agents)
        out[beliefs[beliefs >= 0]] = True
    return np.flatnonzero(out)


def _csr_rows(indptr: np.ndarray, indices: np.ndarray, rows: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """``(lengths, entries)``: the entries of the CSR rows ``rows`` one after the other, in the
    order of ``rows``, and how many each row has."""
    starts, stops = indptr[rows], indptr[rows + 1]
    lengths = stops - starts
    offsets = np.repeat(starts - np.cumsum(lengths) + lengths, lengths)
    return lengths, indices[offsets + np.arange(int(lengths.sum()))].astype(np.int64)


def _moves_from(moves, locations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(src, dst)``: every move of the CSR relation ``moves`` out of ``locations``, grouped by
    source in the order of ``locations``."""
    lengths, dst = _csr_rows(moves.indptr, moves.indices, locations)
    return np.repeat(locations, lengths), dst


def maximal_reach_set(game: BeliefGame, winning: WinningRegion | np.ndarray, agent: int,
                      value: int, max_depth: int | None = None, mode: str = "paper") -> ReachSet:
    """R*(l_a, b) over the winning region ``winning`` (a :class:`WinningRegion`, or W as an
    (n, n_values) boolean matrix).

    ``mode``: ``"paper"`` (the reading above) or ``"path"`` (per-path knowledge, tighter).
    """
    winning = as_region(winning)
    if mode == "path":
        return _path_reach_set(game, winning, agent, value, max_depth or 64)
    if mode != "paper":
        raise ValueError(f"unknown R* mode {mode!r}")
    am = game.arena.agent_moves
    R = np.array([agent], dtype=np.int64)
    S = np.array([value], dtype=np.int64)
    layers: list[np.ndarray] = []
    knowledge: list[np.ndarray] = []
    parents: list[dict[int, int]] = [{}]
    max_depth = max_depth or game.n + 1
    for _ in range(max_depth):
        S_next = env_image(game, R, S)
        src, dst = _moves_from(am, R)  # every agent move out of R^(j-1), R ascending
        cand = np.unique(dst)
        ok_for_all = np.zeros(game.n, dtype=bool)
        ok_for_all[cand] = winning.winning_for_all(S_next, among=cand)
        keep = ok_for_all[dst]
        # each successor's parent: its first source in R's order (the smallest location)
        R_next, first = np.unique(dst[keep], return_index=True)
        parent = dict(zip(R_next.tolist(), src[keep][first].tolist(), strict=True))
        if len(R_next) == 0:
            break
        if layers and np.array_equal(R_next, R) and np.array_equal(S_next, S):
            break
        layers.append(R_next)
        knowledge.append(S_next)
        parents.append(parent)
        R, S = R_next, S_next
    return ReachSet(layers, knowledge, parents)


def _path_reach_set(game: BeliefGame, winning: WinningRegion, agent: int, value: int,
                    max_depth: int) -> ReachSet:
    am = game.arena.agent_moves
    frontier: dict[int, np.ndarray] = {agent: np.array([value], dtype=np.int64)}
    layers: list[np.ndarray] = []
    knowledge: list[np.ndarray] = []
    parents: list[dict[int, int]] = [{}]
    for _ in range(max_depth):
        best: dict[int, tuple[int, np.ndarray]] = {}
        for loc, S in frontier.items():
            S_next = env_image(game, np.array([loc]), S)
            succ = am.indices[am.indptr[loc] : am.indptr[loc + 1]]
            ok = succ[winning.winning_for_all(S_next, among=succ)]
            for nxt in ok.tolist():
                old = best.get(nxt)
                if old is None or len(S_next) < len(old[1]):
                    best[nxt] = (loc, S_next)
        if not best:
            break
        new_frontier = {loc: S for loc, (_, S) in best.items()}
        if frontier.keys() == new_frontier.keys() and all(
            np.array_equal(frontier[k], new_frontier[k]) for k in frontier
        ):
            break
        layers.append(np.array(sorted(best), dtype=np.int64))
        all_s = np.unique(np.concatenate(list(new_frontier.values())))
        knowledge.append(all_s)
        parents.append({loc: par for loc, (par, _) in best.items()})
        frontier = new_frontier
    return ReachSet(layers, knowledge, parents)
