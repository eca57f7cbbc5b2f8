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
    (ascending).  From the IR's CSR arrays when they are built; otherwise from the rule, for all
    states at once: with T = U_s succ_t(gamma(s)) (the target's image), a cell c' of T is a
    successor iff some l sees it, and each (l, s)'s hidden part alpha(succ_t(gamma(s)) minus
    V(l)) is a belief successor.  Only an agent that misses a cell of T hides anything, since
    succ_t(gamma(s)) lies in T for every s."""
    agents = np.asarray(agents, dtype=np.int64)
    values = np.asarray(values, dtype=np.int64)
    out = np.zeros(game.n_values, dtype=bool)
    if "env_ptr" in game.__dict__:
        states = (agents[:, None] * game.n_values + values[None, :]).ravel()
        _, succ = _csr_rows(game.env_ptr, game.env_succ, states)
        out[succ] = True
        return np.flatnonzero(out)
    tm = game.arena.target_moves
    image = np.zeros(game.n, dtype=bool)
    image[_csr_rows(tm.indptr, tm.indices, values[values < game.n])[1]] = True
    for b in values[values >= game.n].tolist():
        image |= game.target_successors(b)
    image = np.flatnonzero(image)
    sees = game.arena.vis[np.ix_(agents, image)]
    out[image[sees.any(axis=0)]] = True
    leaky = agents[~sees.all(axis=1)]
    if len(leaky):
        out[_belief_image(game, leaky, values)] = True
    return np.flatnonzero(out)


def _belief_image(game: BeliefGame, agents: np.ndarray, values: np.ndarray) -> list[int]:
    """The belief successors of the states (l, s), l in ``agents``, s in ``values``.  A value s
    is skipped once every belief whose mask is a nonempty submask of alpha(succ_t(gamma(s)))
    (the only ones it can produce) has been found."""
    found: set[int] = set()
    possible: dict[int, set[int]] = {}
    for s in values.tolist():
        mask = game.successor_regions(s)
        can = possible.get(mask)
        if can is None:
            can = possible[mask] = {v for v in map(game.value_of_mask, _submasks(mask))
                                    if v >= 0}
        if can <= found:
            continue
        beliefs = game.belief_successors(s, agents)
        found.update(np.unique(beliefs[beliefs >= 0]).tolist())
    return sorted(found)


def _submasks(mask: int) -> list[int]:
    """The nonempty submasks of ``mask``."""
    out, sub = [], mask
    while sub:
        out.append(sub)
        sub = (sub - 1) & mask
    return out


def _csr_rows(indptr: np.ndarray, indices: np.ndarray, rows: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """``(lengths, entries)``: the entries of the CSR rows ``rows`` one after the other, in the
    order of ``rows``, and how many each row has."""
    starts, stops = indptr[rows], indptr[rows + 1]
    lengths = stops - starts
    offsets = np.repeat(starts - np.cumsum(lengths) + lengths, lengths)
    return lengths, indices[offsets + np.arange(int(lengths.sum()))].astype(np.int64)


def _successors(moves, locations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(succ, parent)``: every location one move of the CSR relation ``moves`` away from
    ``locations`` (ascending), and for each its smallest source among ``locations``."""
    sub = moves[locations].tocsc()  # column d: the positions in ``locations`` that reach d
    sub.sort_indices()
    counts = np.diff(sub.indptr)
    succ = np.flatnonzero(counts)
    return succ, np.asarray(locations, dtype=np.int64)[sub.indices[sub.indptr[succ]]]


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
        cand, first = _successors(am, R)
        ok = winning.winning_for_all(S_next, among=cand)
        R_next = cand[ok]
        parent = dict(zip(R_next.tolist(), first[ok].tolist(), strict=True))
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
