"""A team of mobile agents on one arena: the joint positions of the centralized game.

Issue 28; S. Bharadwaj, R. Dimitrova, U. Topcu, "Distributed Synthesis of Surveillance Strategies
for Mobile Sensors" (2019) for the setting; the game is the paper's belief-set game with the
agent replaced by the team (docs/semantics.md, "Teams").

m agents share the locations L and the target's moves of one arena; agent i has its own moves
succ_i and its own visibility vis_i (its speed and range; the static sensors are folded into
every vis_i, so they count once in the union).  A joint position is p = (l_1, ..., l_m) in

    P = L^m                                 (collision allowed)
    P = { p in L^m : l_i != l_j for i < j } (collision forbidden: no two agents share a location)

numbered in lexicographic order.  The team moves together, each agent by its own relation,

    succ_team(p) = { p' in P : l'_i in succ_i(l_i) for every i },

and the team sees what any of its members sees:

    vis_team(p, t) = vis_1(l_1, t) or ... or vis_m(l_m, t).

The belief-set game of the team is the paper's game with (P, succ_team, vis_team) in place of
the agent's (L, succ_a, vis): the target, the beliefs and p_k are unchanged, and under the
``forbidden`` collision rule the target must not be known on any agent's location.  With m = 1
it is the single-agent game exactly (tested).

The symbolic lowering never builds the joint relations: it takes the product of the members'
(:mod:`synth.compile.relations`).  The dense ``vis`` and the sparse ``moves`` here are for the
explicit solver and the IR's arrays; ``vis_rows`` gives vis_team a chunk of positions at a time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from synth.errors import GameError
from synth.model.arena import Arena

#: the most joint positions a team may have (the explicit arrays grow with them)
MAX_POSITIONS = 4_000_000


@dataclass(frozen=True, eq=False)
class Team:
    """m agents on one arena: ``arenas[i]`` holds agent i's moves and visibility (every arena
    has the same locations and target moves), ``positions[p]`` the location of each agent in
    joint position p (an (nP, m) int64 array, lexicographic)."""

    names: tuple[str, ...]
    arenas: tuple[Arena, ...] = field(repr=False)
    collision: str = "allowed"

    @cached_property
    def positions(self) -> np.ndarray:
        """P (module docstring), built on first use (a decentralized solve never needs it);
        a :class:`GameError` when there are more than :data:`MAX_POSITIONS`."""
        out = joint_positions(self.n, self.m, self.collision)
        out.setflags(write=False)
        return out

    @property
    def m(self) -> int:
        return len(self.names)

    @property
    def n_positions(self) -> int:
        return len(self.positions)

    @property
    def n(self) -> int:
        """The number of locations (of the target and of each agent)."""
        return self.arenas[0].n

    def index(self, locations) -> int:
        """The joint position of the agents at ``locations`` (one per agent); -1 if none."""
        locs = np.asarray(locations, dtype=np.int64).reshape(1, -1)
        out = self.indices(locs)
        return int(out[0])

    def indices(self, locations: np.ndarray) -> np.ndarray:
        """The joint positions of rows of agents' locations (-1 where a row is not one)."""
        locs = np.asarray(locations, dtype=np.int64)
        key = self._key(locs)
        i = np.searchsorted(self._keys, key)
        i = np.minimum(i, len(self._keys) - 1)
        return np.where(self._keys[i] == key, i, -1)

    def _key(self, locs: np.ndarray) -> np.ndarray:
        key = np.zeros(len(locs), dtype=np.int64)
        for j in range(self.m):
            key = key * self.n + locs[:, j]
        return key

    @cached_property
    def _keys(self) -> np.ndarray:
        return self._key(self.positions)

    def vis_rows(self, p0: int, p1: int) -> np.ndarray:
        """vis_team of positions p0..p1-1, a (p1 - p0, n) boolean matrix."""
        pos = self.positions[p0:p1]
        out = self.arenas[0].vis[pos[:, 0]].copy()
        for j in range(1, self.m):
            out |= self.arenas[j].vis[pos[:, j]]
        return out

    @cached_property
    def vis(self) -> np.ndarray:
        """vis_team as a dense (nP, n) boolean matrix (the explicit arrays' operand)."""
        out = np.empty((self.n_positions, self.n), dtype=bool)
        for p0 in range(0, self.n_positions, 4096):
            out[p0:p0 + 4096] = self.vis_rows(p0, min(self.n_positions, p0 + 4096))
        out.setflags(write=False)
        return out

    @cached_property
    def moves(self) -> sp.csr_matrix:
        """succ_team as a boolean (nP, nP) CSR matrix: the product of the members' moves,
        restricted to joint positions."""
        rows, cols = [], []
        for p0 in range(0, self.n_positions, 4096):
            pos = self.positions[p0:p0 + 4096]
            # the successors of each member, crossed: (position, combination) pairs
            src = np.arange(len(pos), dtype=np.int64)
            dst = np.zeros((len(pos), 0), dtype=np.int64)
            for j in range(self.m):
                am = self.arenas[j].agent_moves
                deg = np.diff(am.indptr)[pos[src, j]]
                starts = am.indptr[pos[src, j]]
                rep = np.repeat(np.arange(len(src)), deg)
                offs = np.arange(len(rep)) - np.repeat(np.cumsum(deg) - deg, deg)
                nxt = am.indices[starts[rep] + offs]
                src = src[rep]
                dst = np.concatenate([dst[rep], nxt[:, None]], axis=1)
            idx = self.indices(dst)
            keep = idx >= 0
            rows.append(p0 + src[keep])
            cols.append(idx[keep])
        r, c = np.concatenate(rows), np.concatenate(cols)
        out = sp.csr_matrix((np.ones(len(r), dtype=bool), (r, c)),
                            shape=(self.n_positions, self.n_positions))
        out.sort_indices()
        return out

    def successors(self, p: int) -> np.ndarray:
        """succ_team(p), ascending: the product of the members' successors of position p,
        enumerated for this position alone (the joint relation is not built)."""
        import itertools

        per = []
        for i, arena in enumerate(self.arenas):
            am = arena.agent_moves
            loc = int(self.positions[p, i])
            per.append(am.indices[am.indptr[loc]:am.indptr[loc + 1]])
        combos = np.array(list(itertools.product(*per)), dtype=np.int64).reshape(-1, self.m)
        idx = self.indices(combos)
        return np.sort(idx[idx >= 0])

    def containing(self, location: int) -> np.ndarray:
        """The joint positions with some agent on ``location``, ascending."""
        return np.flatnonzero((self.positions == location).any(axis=1))

    def describe(self, p: int, describe_location) -> str:
        return ", ".join(f"{nm} at {describe_location(int(loc))}"
                         for nm, loc in zip(self.names, self.positions[p], strict=True))


def joint_positions(n: int, m: int, collision: str) -> np.ndarray:
    """P in lexicographic order: every m-tuple of locations (``forbidden``: pairwise distinct)."""
    total = n ** m
    if total > MAX_POSITIONS * (1 if collision == "allowed" else 2):
        raise GameError(f"a team of {m} agents on {n:,} locations has {total:,} joint positions, "
                        f"over the limit of {MAX_POSITIONS:,}")
    grids = np.indices((n,) * m).reshape(m, -1).T.astype(np.int64)
    if collision == "forbidden":
        distinct = np.ones(len(grids), dtype=bool)
        for i in range(m):
            for j in range(i + 1, m):
                distinct &= grids[:, i] != grids[:, j]
        grids = grids[distinct]
    if len(grids) > MAX_POSITIONS:
        raise GameError(f"a team of {m} agents on {n:,} locations has {len(grids):,} joint "
                        f"positions, over the limit of {MAX_POSITIONS:,}")
    return grids


def build_team(names, arenas, collision: str = "allowed") -> Team:
    """The team of agents ``names`` with arenas ``arenas`` (same locations, same target)."""
    names, arenas = tuple(names), tuple(arenas)
    if not names or len(names) != len(arenas):
        raise GameError("a team needs one arena per agent")
    if len(set(names)) != len(names):
        raise GameError(f"agent names must differ: {', '.join(names)}")
    a0 = arenas[0]
    for a in arenas[1:]:
        if a.n != a0.n or not np.array_equal(a.coords, a0.coords):
            raise GameError("the agents of a team must share the locations of one arena")
        if (a.target_moves != a0.target_moves).nnz:
            raise GameError("the agents of a team must share the target's moves")
    return Team(names, arenas, collision)
