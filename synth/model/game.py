"""The belief-set game IR (paper section II-C; DESIGN.md section 2): the single source of truth.

References: S. Bharadwaj, R. Ly, B. Wu, R. Tsai, U. Topcu, "Strategy Synthesis for
Surveillance-Evasion Games with Learning-Enabled Visibility Optimization", CDC 2019 (the paper);
S. Bharadwaj, R. Dimitrova, U. Topcu, "Synthesis of Surveillance Strategies via Belief
Abstraction", CDC 2018 (belief sets over a partition of the locations).

A state is (l_a, v): the agent's location and the agent's knowledge v of the target, a *value*:

* ``0 <= v < n``: the target was seen at location v (a concrete value, knowledge {v});
* ``n <= v < n + nb``: an abstract belief, a set A of regions of the partition Q, stored as a
  bit mask (bit q set iff region q is in A); gamma(A) is the union of its regions.

One round from (l_a, v) (the target moves first; the observation is judged from the agent's
current, pre-move location l_a):

    T       = succ_t(gamma(v))                          target successors (gamma(c) = {c})
    values' = { c' : c' in T, vis(l_a, c') }            each visible successor is seen exactly
            u { alpha(T minus V(l_a)) } if nonempty     all hidden ones: one belief successor
    then the agent moves l_a -> l_a' in succ_a(l_a), knowing the new value.

``p_k`` holds in (l_a, v) iff |gamma(v) minus V(l_a)| <= k (and, under the ``forbidden``
collision rule, not gamma(v) = {l_a}: the target is known to stand on the agent's cell).  With
*units* (``units[l]``, the unit of location l; the spec's ``belief unit``, docs/spec-language.md)
the count is of units instead of locations: p_k holds iff at most k units hold a location of
gamma(v) hidden from l_a.  Without units every location is its own unit.
Only beliefs that can actually arise are values: the closure of alpha(T minus V(l)) over all
states, seeded with the initial knowledge.

Arrays (all immutable numpy):

* ``beliefs``: uint64 masks of the nb beliefs, ascending (at most 64 regions);
* ``belief_hidden``: |gamma(b) minus V(l)| as an (n, nb) int32 matrix;
* ``init_agent`` and ``init_values``: the initial states (init_agent, v) for v in init_values;
  the environment picks one of them (an initial observation of a set-valued target start).

Computed on first use, since they grow with the number of states (n * n_values) rather than
with the arena (a symbolic backend never needs them):

* ``env_ptr``, ``env_succ``: CSR over states s = l_a * n_values + v listing the successor values
  (ascending; concrete ones first, the belief last);
* ``hidden``: |gamma(v) minus V(l_a)| as an (n, n_values) int32 matrix; p_k is
  ``hidden <= k`` (:meth:`BeliefGame.p`, :attr:`BeliefGame.safe`).

:meth:`BeliefGame.env_successors` of a single state needs neither.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from synth.errors import GameError
from synth.model.arena import Arena
from synth.model.team import Team

MAX_REGIONS = 64
COLLISION_RULES = ("allowed", "forbidden")


@dataclass(frozen=True, eq=False)
class BeliefGame:
    arena: Arena
    regions: np.ndarray
    n_regions: int
    k: int
    collision: str
    beliefs: np.ndarray
    belief_hidden: np.ndarray
    init_agent: int
    init_values: np.ndarray
    target_start: np.ndarray = field(repr=False)
    chunk: int = 256
    units: np.ndarray | None = field(default=None, repr=False)
    team: Team | None = field(default=None, repr=False)

    # sizes -------------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.arena.n

    @property
    def n_values(self) -> int:
        return self.arena.n + len(self.beliefs)

    @property
    def n_agent(self) -> int:
        """The agent's positions: the locations, or a team's joint positions."""
        return self.n if self.team is None else self.team.n_positions

    @property
    def agent_vis(self) -> np.ndarray:
        """vis(l_a, t) as an (n_agent, n) boolean matrix (a team's: vis_team)."""
        return self.arena.vis if self.team is None else self.team.vis

    @property
    def agent_moves(self) -> sp.csr_matrix:
        """succ_a over the agent's positions (a team's: succ_team)."""
        return self.arena.agent_moves if self.team is None else self.team.moves

    @property
    def n_states(self) -> int:
        return self.n_agent * self.n_values

    def state(self, agent: int, value: int) -> int:
        return agent * self.n_values + value

    # values ------------------------------------------------------------------------------------
    def belief_regions(self, value: int) -> list[int]:
        mask = int(self.beliefs[value - self.n])
        return [q for q in range(self.n_regions) if mask >> q & 1]

    def gamma(self, value: int) -> np.ndarray:
        """gamma(v) as a boolean mask over locations."""
        if value < self.n:
            out = np.zeros(self.n, dtype=bool)
            out[value] = True
            return out
        mask = np.uint64(self.beliefs[value - self.n])
        return ((mask >> self.regions.astype(np.uint64)) & np.uint64(1)).astype(bool)

    def value_of_mask(self, mask: int) -> int:
        """The value index of the belief with region mask ``mask``; -1 if it never arises."""
        i = int(np.searchsorted(self.beliefs, np.uint64(mask)))
        if i < len(self.beliefs) and int(self.beliefs[i]) == mask:
            return self.n + i
        return -1

    def describe_value(self, value: int) -> str:
        if value < self.n:
            r, c = self.arena.coords[value]
            return f"target seen at ({r}, {c})"
        return "belief over regions {" + ", ".join(map(str, self.belief_regions(value))) + "}"

    def env_successors(self, agent: int, value: int) -> np.ndarray:
        """The successor values of (agent, value), ascending (from the CSR arrays when they
        are built, else computed for this state alone)."""
        if "env_ptr" in self.__dict__:
            s = self.state(agent, value)
            return self.env_succ[self.env_ptr[s] : self.env_ptr[s + 1]]
        T = self.target_successors(value)
        vis = self.agent_vis[agent]
        seen = np.flatnonzero(T & vis)
        hidden = T & ~vis
        if not hidden.any():
            return seen
        mask = int(np.bitwise_or.reduce(_region_bits(self.regions[hidden])))
        return np.append(seen, self.value_of_mask(mask)).astype(np.int64)

    def belief_successors(self, value: int, agents: np.ndarray | None = None) -> np.ndarray:
        """For every agent location l (of ``agents``, default all), the belief successor of
        (l, value): the value of alpha(succ_t(gamma(value)) minus V(l)), or -1 where every
        successor is seen; the last element of :meth:`env_successors` where it is a belief,
        for all l at once."""
        T = np.flatnonzero(self.target_successors(value))
        agents = (np.arange(self.n_agent) if agents is None
                  else np.asarray(agents, dtype=np.int64))
        hidden = ~self.agent_vis[np.ix_(agents, T)]
        bits = _region_bits(self.regions[T])
        masks = np.zeros(len(agents), dtype=np.uint64)
        for q_bit in np.unique(bits).tolist():
            cols = bits == np.uint64(q_bit)
            masks |= np.where(hidden[:, cols].any(axis=1), np.uint64(q_bit), np.uint64(0))
        out = np.full(len(agents), -1, dtype=np.int64)
        for m in np.unique(masks).tolist():
            if m:
                out[masks == np.uint64(m)] = self.value_of_mask(int(m))
        return out

    def target_successors(self, value: int) -> np.ndarray:
        """succ_t(gamma(value)) as a boolean mask over locations (a belief's is computed
        once)."""
        out = np.zeros(self.n, dtype=bool)
        tm = self.arena.target_moves
        if value < self.n:
            out[tm.indices[tm.indptr[value] : tm.indptr[value + 1]]] = True
            return out
        cache = self.__dict__.setdefault("_belief_successors", {})
        hit = cache.get(value)
        if hit is None:
            cells = np.flatnonzero(self.gamma(value))
            out[tm[cells].indices] = True
            out.setflags(write=False)
            hit = cache[value] = out
        return hit

    def successor_regions(self, value: int) -> int:
        """alpha(succ_t(gamma(value))) as a region mask: the regions the target may be in after
        one move from ``value``.  Every belief successor of (l, value), for any l, has a mask
        that is a nonempty submask of it (paper section IV-A: the hidden part of succ_t lies
        in succ_t)."""
        if value < self.n:
            return int(self._cell_successor_regions[value])
        T = self.target_successors(value)
        return int(np.bitwise_or.reduce(_region_bits(self.regions[T]))) if T.any() else 0

    @cached_property
    def _cell_successor_regions(self) -> np.ndarray:
        """:meth:`successor_regions` of every "seen at c" value, as uint64 masks."""
        tm = self.arena.target_moves
        bits = _region_bits(self.regions)[tm.indices]
        masks = np.zeros(self.n, dtype=np.uint64)
        rows = np.flatnonzero(np.diff(tm.indptr) > 0)
        if len(rows):
            masks[rows] = np.bitwise_or.reduceat(bits, tm.indptr[rows])
        return masks

    # arrays that grow with the states, built on first use -----------------------------------
    @cached_property
    def _environment(self) -> tuple[np.ndarray, np.ndarray]:
        vis = self.agent_vis
        tm = self.arena.target_moves.tocsr()
        tm.sort_indices()
        steps = _TargetSteps.of(tm, _region_bits(self.regions))
        closure = BeliefClosure(self.beliefs, [self.target_successors(self.n + i)
                                               for i in range(len(self.beliefs))],
                                [_alpha_rows(~vis & self.target_successors(self.n + i)[None, :],
                                             _region_bits(self.regions))
                                 for i in range(len(self.beliefs))])
        env_ptr, env_succ = environment_successors(vis, steps, closure, self.chunk)
        env_ptr.setflags(write=False)
        env_succ.setflags(write=False)
        return env_ptr, env_succ

    @cached_property
    def env_ptr(self) -> np.ndarray:
        return self._environment[0]

    @cached_property
    def env_succ(self) -> np.ndarray:
        return self._environment[1]

    @cached_property
    def hidden(self) -> np.ndarray:
        out = np.empty((self.n_agent, self.n_values), dtype=np.int32)
        out[:, : self.n] = ~self.agent_vis
        out[:, self.n :] = self.belief_hidden
        out.setflags(write=False)
        return out

    def agent_successors(self, agent: int) -> np.ndarray:
        """succ_a(agent) (a team's: succ_team of the joint position, from the members' moves
        unless the joint relation was built already)."""
        if self.team is not None and "moves" not in self.team.__dict__:
            return self.team.successors(agent)
        m = self.agent_moves
        return m.indices[m.indptr[agent] : m.indptr[agent + 1]]

    def p(self, k: int | None = None) -> np.ndarray:
        """The surveillance predicate p_k as an (n, n_values) boolean matrix (default: own k).

        p_k(l_a, v) iff |gamma(v) minus V(l_a)| <= k, and not a collision under the
        ``forbidden`` rule (a team's: the target known on no agent's location).
        """
        k = self.k if k is None else k
        out = np.empty((self.n_agent, self.n_values), dtype=bool)
        # a seen target hides at most its own cell: |{c} minus V(l)| = 1 - vis(l, c)
        out[:, : self.n] = True if k >= 1 else self.agent_vis
        out[:, self.n :] = self.belief_hidden <= k
        if self.collision == "forbidden":
            where = self.singleton_location()
            for v in np.flatnonzero(where >= 0).tolist():
                loc = int(where[v])
                out[loc if self.team is None else self.team.containing(loc), v] = False
        return out

    def holds(self, agent: int, value: int, k: int | None = None) -> bool:
        """p_k at the one state (agent, value) (:meth:`p` without its (n_agent, n_values)
        matrix; default: own k)."""
        k = self.k if k is None else k
        unseen = (int(self.belief_hidden[agent, value - self.n]) if value >= self.n
                  else int(not self.agent_vis[agent, value]))
        if unseen > k:
            return False
        if self.collision == "forbidden":
            loc = int(self._singletons[value])
            here = self.team.positions[agent].tolist() if self.team is not None else [agent]
            return loc not in here
        return True

    @cached_property
    def _singletons(self) -> np.ndarray:
        out = self.singleton_location()
        out.setflags(write=False)
        return out

    def singleton_location(self) -> np.ndarray:
        """For every value, the location l if gamma(v) = {l}, else -1."""
        out = -np.ones(self.n_values, dtype=np.int64)
        out[: self.n] = np.arange(self.n)
        sizes = np.bincount(self.regions, minlength=self.n_regions)
        for i, mask in enumerate(self.beliefs):
            qs = [q for q in range(self.n_regions) if int(mask) >> q & 1]
            if len(qs) == 1 and sizes[qs[0]] == 1:
                out[self.n + i] = int(np.flatnonzero(self.regions == qs[0])[0])
        return out

    @property
    def safe(self) -> np.ndarray:
        """p_k for the game's own k."""
        cached = self.__dict__.get("_safe")
        if cached is None:
            cached = self.p()
            cached.setflags(write=False)
            object.__setattr__(self, "_safe", cached)
        return cached

    def initial_states(self) -> list[tuple[int, int]]:
        return [(self.init_agent, int(v)) for v in self.init_values]


# construction -------------------------------------------------------------------------------
def _region_bits(regions: np.ndarray) -> np.ndarray:
    return np.left_shift(np.uint64(1), regions.astype(np.uint64))


def _alpha_rows(hidden: np.ndarray, bits: np.ndarray) -> np.ndarray:
    """alpha of each row of a boolean (rows x n) matrix of hidden cells, as uint64 masks."""
    out = np.zeros(hidden.shape[0], dtype=np.uint64)
    for q_bit in np.unique(bits):
        cols = bits == q_bit
        out |= np.where(hidden[:, cols].any(axis=1), q_bit, np.uint64(0))
    return out


@dataclass(frozen=True)
class _TargetSteps:
    """succ_t as a padded (n, dmax) table: ``cell[c, j]`` the j-th successor of c (0 where
    ``valid`` is False), ``bits[c, j]`` its region bit."""

    cell: np.ndarray
    padded: np.ndarray
    valid: np.ndarray
    bits: np.ndarray

    @classmethod
    def of(cls, tm: sp.csr_matrix, bits: np.ndarray) -> _TargetSteps:
        n = tm.shape[0]
        deg = np.diff(tm.indptr)
        dmax = int(deg.max())
        padded = np.full((n, dmax), -1, dtype=np.int64)
        for j in range(dmax):
            has = deg > j
            padded[has, j] = tm.indices[tm.indptr[:-1][has] + j]
        valid = padded >= 0
        cell = np.where(valid, padded, 0)
        return cls(cell, padded, valid, np.where(valid, bits[cell], np.uint64(0)))


def hidden_successor_masks(vis: np.ndarray, steps: _TargetSteps, a0: int, a1: int
                           ) -> np.ndarray:
    """alpha(succ_t(c) minus V(l)) for every agent location l in a0..a1-1 and target cell c, an
    (a1 - a0, n) uint64 matrix: the belief after a target seen at c moves out of sight (0:
    none hidden)."""
    hidden = ~vis[a0:a1][:, steps.cell] & steps.valid[None]  # (ch, n, dmax)
    acc = np.zeros((a1 - a0, vis.shape[1]), dtype=np.uint64)
    for j in range(steps.cell.shape[1]):
        acc |= np.where(hidden[:, :, j], steps.bits[None, :, j], np.uint64(0))
    return acc


def seen_belief_masks(vis: np.ndarray, steps: _TargetSteps, chunk: int) -> set[int]:
    """Every nonzero alpha(succ_t(c) minus V(l)) over all (l, c): the beliefs that arise from a
    seen target (one chunk of agents at a time, keeping only the distinct masks).  ``vis``
    may be rectangular (agent positions x locations)."""
    n = vis.shape[0]
    if len(np.unique(steps.bits[steps.valid])) == 1:
        # one region: the only mask is that region's, arising iff some l has some target
        # successor (of any cell) out of sight
        image = np.zeros(vis.shape[1], dtype=bool)
        image[steps.cell[steps.valid]] = True
        hidden = any(not vis[a0:a0 + chunk][:, image].all() for a0 in range(0, n, chunk))
        return {int(steps.bits[steps.valid][0])} if hidden else set()
    out: set[int] = set()
    for a0 in range(0, n, chunk):
        out.update(int(x) for x in np.unique(hidden_successor_masks(vis, steps, a0,
                                                                    min(n, a0 + chunk))) if x)
    return out


@dataclass(frozen=True)
class BeliefClosure:
    """The beliefs that arise, ascending, and per belief A: ``succ_cells[i]`` = succ_t(gamma(A))
    as a location mask, ``hidden_masks[i][l]`` = alpha(succ_t(gamma(A)) minus V(l))."""

    beliefs: np.ndarray
    succ_cells: list[np.ndarray]
    hidden_masks: list[np.ndarray]


def belief_closure(vis: np.ndarray, tm: sp.csr_matrix, regions: np.ndarray,
                   seeds: set[int]) -> BeliefClosure:
    """The least set of region masks that holds ``seeds`` and is closed under
    A -> alpha(succ_t(gamma(A)) minus V(l)) for every agent location l (paper II-C; Bharadwaj,
    Dimitrova, Topcu 2018, section 4)."""
    bits = _region_bits(regions)
    found = set(seeds)
    succ_cells: dict[int, np.ndarray] = {}
    hidden_masks: dict[int, np.ndarray] = {}
    frontier = list(found)
    while frontier:
        new: list[int] = []
        for mask in frontier:
            g = ((np.uint64(mask) >> regions.astype(np.uint64)) & np.uint64(1)).astype(bool)
            T = (sp.csr_matrix(g[None, :].astype(np.int32)) @ tm).toarray().ravel() > 0
            succ_cells[mask] = T
            per_agent = _alpha_rows(~vis & T[None, :], bits)
            hidden_masks[mask] = per_agent
            for x in np.unique(per_agent):
                x = int(x)
                if x and x not in found:
                    found.add(x)
                    new.append(x)
        frontier = new
    beliefs = np.array(sorted(found), dtype=np.uint64)
    return BeliefClosure(beliefs, [succ_cells[int(b)] for b in beliefs],
                         [hidden_masks[int(b)] for b in beliefs])


def environment_successors(vis: np.ndarray, steps: _TargetSteps, closure: BeliefClosure,
                           chunk: int) -> tuple[np.ndarray, np.ndarray]:
    """The successor values of every state (l, v), as CSR arrays ``(env_ptr, env_succ)`` over
    states s = l * n_values + v, successors ascending: every visible c' in succ_t(gamma(v)) as
    "seen at c'", then the belief alpha(succ_t(gamma(v)) minus V(l)) if it is nonempty.

    Built one chunk of agents at a time: keys (state * nv + successor) of a chunk sort locally
    and chunks follow each other in state order, so memory stays at one chunk's worth.
    ``vis`` may be rectangular (agent positions x locations)."""
    n_agent, n = vis.shape
    beliefs = closure.beliefs
    nbel = len(beliefs)
    nv = n + nbel

    def value_index(masks: np.ndarray) -> np.ndarray:
        return n + np.searchsorted(beliefs, masks)

    succ_parts: list[np.ndarray] = []
    counts = np.zeros(n_agent * nv, dtype=np.int64)
    for a0 in range(0, n_agent, chunk):
        a1 = min(n_agent, a0 + chunk)
        ags = np.arange(a0, a1)
        parts = []
        seen = vis[a0:a1][:, steps.cell] & steps.valid[None]  # (ch, n, dmax): visible successors
        ai, ci, ji = np.nonzero(seen)
        s = (ags[ai] * nv + ci).astype(np.int64)
        parts.append(s * nv + steps.padded[ci, ji])
        cm = hidden_successor_masks(vis, steps, a0, a1)
        ai, ci = np.nonzero(cm)
        s = (ags[ai] * nv + ci).astype(np.int64)
        parts.append(s * nv + value_index(cm[ai, ci]))
        for bi in range(nbel):
            v = n + bi
            ai, ci = np.nonzero(vis[a0:a1] & closure.succ_cells[bi][None, :])
            parts.append(((ags[ai]).astype(np.int64) * nv + v) * nv + ci)
            pm = closure.hidden_masks[bi][a0:a1]
            ai = np.flatnonzero(pm)
            parts.append((ags[ai].astype(np.int64) * nv + v) * nv + value_index(pm[ai]))
        keys = np.sort(np.concatenate(parts))
        states, succ = np.divmod(keys, nv)
        counts[a0 * nv : a1 * nv] = np.bincount(states - a0 * nv, minlength=(a1 - a0) * nv)
        succ_parts.append(succ.astype(np.int32))
    env_ptr = np.zeros(n_agent * nv + 1, dtype=np.int64)
    np.cumsum(counts, out=env_ptr[1:])
    return env_ptr, np.concatenate(succ_parts)


def belief_hidden_counts(vis: np.ndarray, regions: np.ndarray, n_regions: int,
                         beliefs: np.ndarray, units: np.ndarray | None = None) -> np.ndarray:
    """The hidden count of every location l and belief b, an (n, nb) int32 matrix:
    |gamma(b) minus V(l)| in locations, or with ``units`` (a unit per location) the number of
    units holding a location of gamma(b) minus V(l) (:func:`hidden_unit_counts`)."""
    if units is not None:
        return hidden_unit_counts(vis, regions, n_regions, beliefs, units)
    n = vis.shape[0]
    out = np.zeros((n, len(beliefs)), dtype=np.int32)
    if len(beliefs):
        region_size = np.bincount(regions, minlength=n_regions)
        visible = np.stack([vis[:, regions == q].sum(axis=1, dtype=np.int64)
                            for q in range(n_regions)], axis=1)  # (agent, region)
        hidden_per_region = region_size[None, :] - visible
        member = ((beliefs[:, None] >> np.arange(n_regions, dtype=np.uint64)[None, :])
                  & np.uint64(1))
        out[:] = hidden_per_region @ member.astype(np.int64).T  # (agent, belief)
    return out


def hidden_unit_counts(vis: np.ndarray, regions: np.ndarray, n_regions: int,
                       beliefs: np.ndarray, units: np.ndarray) -> np.ndarray:
    """For every location l (rows of ``vis``) and belief b: the number of units u such that
    some location t of gamma(b) with ``units[t] == u`` is hidden from l.

    Per region q the units holding a hidden location of q are one boolean (l, unit) matrix
    H_q (an OR over each unit's columns of not-vis, in row chunks); a belief's units are the
    union of H_q over its regions, counted by a popcount of packed bits.  ``vis`` may be
    rectangular (agents x locations)."""
    n = vis.shape[0]
    out = np.zeros((n, len(beliefs)), dtype=np.int32)
    if not len(beliefs):
        return out
    units = np.asarray(units, dtype=np.int64)
    _, units = np.unique(units, return_inverse=True)
    n_units = int(units.max()) + 1
    packed = []
    for q in range(n_regions):
        cols = np.flatnonzero(regions == q)
        cols = cols[np.argsort(units[cols], kind="stable")]  # each unit's columns together
        u = units[cols]
        starts = np.flatnonzero(np.r_[True, u[1:] != u[:-1]])
        hit = np.zeros((n, n_units), dtype=bool)  # (agent, unit)
        for r0 in range(0, n, 2048):
            hidden = ~vis[r0:r0 + 2048][:, cols]
            hit[r0:r0 + 2048, u[starts]] = np.logical_or.reduceat(hidden, starts, axis=1)
        packed.append(np.packbits(hit, axis=1))
    popcount = np.array([bin(i).count("1") for i in range(256)], dtype=np.int32)
    for i, mask in enumerate(beliefs):
        qs = [q for q in range(n_regions) if int(mask) >> q & 1]
        acc = packed[qs[0]].copy()
        for q in qs[1:]:
            acc |= packed[q]
        out[:, i] = popcount[acc].sum(axis=1)
    return out


def initial_belief(vis: np.ndarray, agent_start: int, tstart: np.ndarray, bits: np.ndarray
                   ) -> int:
    """alpha of the start cells hidden from the agent's start (0: none; a single start cell is
    known exactly)."""
    if len(tstart) <= 1:
        return 0
    hidden0 = tstart[~vis[agent_start, tstart]]
    return int(np.bitwise_or.reduce(bits[hidden0])) if len(hidden0) else 0


def initial_values(vis: np.ndarray, agent_start: int, tstart: np.ndarray, bits: np.ndarray,
                   beliefs: np.ndarray) -> np.ndarray:
    """The initial values: each start cell seen from the agent's start concretely, the hidden
    ones together as one belief."""
    if len(tstart) == 1:
        return tstart.copy()
    n = vis.shape[1]
    init = list(tstart[vis[agent_start, tstart]])
    mask = initial_belief(vis, agent_start, tstart, bits)
    if mask:
        init.append(n + int(np.searchsorted(beliefs, np.uint64(mask))))
    return np.array(sorted(init), dtype=np.int64)


def build_game(
    arena: Arena,
    *,
    k: int,
    agent_start: int,
    target_start: np.ndarray | list[int] | int,
    regions: np.ndarray | None = None,
    collision: str = "allowed",
    chunk: int = 256,
    units: np.ndarray | None = None,
    team: Team | None = None,
) -> BeliefGame:
    """Build the belief game IR of ``arena`` (see the module docstring for the semantics).

    ``regions[l]`` is the region of location l (default: one region); ``target_start`` a location
    or a set of locations ("anywhere in it"); ``units[l]`` the unit k counts location l in
    (default: every location its own unit).  With ``team`` (:mod:`synth.model.team`) the agent
    is the team: ``agent_start`` is a joint position and vis, succ_a are the team's.
    """
    n = arena.n
    n_agent = n if team is None else team.n_positions
    if k < 1:
        raise GameError(f"k must be >= 1, got {k}")
    if collision not in COLLISION_RULES:
        known = ", ".join(COLLISION_RULES)
        raise GameError(f"unknown collision rule {collision!r} (known: {known})")
    if not 0 <= agent_start < n_agent:
        raise GameError(f"agent start {agent_start} is not a location")
    if team is not None and team.collision != collision:
        raise GameError(f"the team's collision rule {team.collision!r} is not the game's "
                        f"{collision!r}")
    tstart = np.unique(np.atleast_1d(np.asarray(target_start, dtype=np.int64)))
    if len(tstart) == 0 or tstart.min() < 0 or tstart.max() >= n:
        raise GameError("target start must be a non-empty set of locations")
    regions = np.zeros(n, dtype=np.int64) if regions is None else np.asarray(regions, np.int64)
    if regions.shape != (n,) or regions.min() < 0:
        raise GameError("regions must assign a region index >= 0 to every location")
    _, regions = np.unique(regions, return_inverse=True)  # relabel 0..m-1
    m = int(regions.max()) + 1
    if m > MAX_REGIONS:
        raise GameError(f"at most {MAX_REGIONS} belief regions are supported, got {m}")
    bits = _region_bits(regions)
    vis = arena.vis if team is None else team.vis
    tm = arena.target_moves.tocsr()
    tm.sort_indices()

    steps = _TargetSteps.of(tm, bits)
    seeds = seen_belief_masks(vis, steps, chunk)
    start_mask = initial_belief(vis, agent_start, tstart, bits)
    if start_mask:
        seeds.add(start_mask)
    closure = belief_closure(vis, tm, regions, seeds)
    beliefs = closure.beliefs
    if units is not None:
        units = np.asarray(units, dtype=np.int64)
        if units.shape != (n,) or units.min() < 0:
            raise GameError("units must assign a unit index >= 0 to every location")
        if len(np.unique(units)) == n:
            units = None  # every location its own unit: the plain count
    belief_hidden = belief_hidden_counts(vis, regions, m, beliefs, units)
    init_values = initial_values(vis, agent_start, tstart, bits, beliefs)

    for arr in (beliefs, belief_hidden, init_values, regions, tstart):
        arr.setflags(write=False)
    if units is not None:
        units.setflags(write=False)
    return BeliefGame(
        arena=arena, regions=regions, n_regions=m, k=k, collision=collision, beliefs=beliefs,
        belief_hidden=belief_hidden, init_agent=int(agent_start), init_values=init_values,
        target_start=tstart, chunk=chunk, units=units, team=team,
    )


def block_regions(arena: Arena, rows: int, cols: int) -> np.ndarray:
    """An n x m grid partition of the arena's game grid into ``rows`` x ``cols`` regions."""
    h, w = arena.shape
    r = arena.coords[:, 0] * rows // h
    c = arena.coords[:, 1] * cols // w
    return r * cols + c
