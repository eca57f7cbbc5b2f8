"""The game's relations over the encoding's bits, built from the arena's sparse relations.

Both lowerings write the IR's game (:mod:`synth.model.game`) as these factors, over the codes of
:mod:`synth.compile.encoding` (t = (tr, tc) the target knowledge, a = (ar, ac) the agent; R the
game grid's rows, so ``tr >= R`` is the belief part of the code space)::

    ENV_TRANS   TM(t, t')      t a value  ->  t' a target successor of gamma(t), or tr' >= R
                OBS(a, t')     a a location  ->  t' visible from a, or tr' >= R
                BEL(a, t, t')  t a value, a a location, tr' >= R  ->  t' = beta(a, t)
                VALUE(t')      t' is a value;     the range constraint of t'
    SYS_TRANS   AM(a, a')      a a location  ->  a' in succ_a(a);   the range constraint of a'
                S(a', t')      p_k: t' = b a belief  ->  |gamma(b) minus V(a')| <= k
                               (and, collision forbidden, not the target on the agent's cell)
    ENV_INIT    VALUE of the initial knowledge, the range constraint of t
    SYS_INIT    a = a0, S(a, t), the range constraint of a
    SYS_LIVENESS  p_k_live; each agent goal

Every factor constrains only the codes it names (an implication, as the readable
``.structuredslugs`` lines of :mod:`synth.compile.to_structured` read), and the range constraints
are upstream's, so both files describe the same game on every encoding inside the ranges; on
values, E = TM & OBS & BEL & VALUE' is exactly "t' in env_successors(a, t)".

Nothing here enumerates states: TM, OBS and AM are the arena's sparse relations (pairs of cells),
reduced to BDDs by :class:`synth.compile.nodes.NodeTable`; beta is computed symbolically,

    H_q(a, t) = exists t'. TM_q(t, t') & not VIS(a, t')      (a successor in region q is hidden)
    beta(a, t) = b   iff   AND_q (H_q(a, t) <-> q in b)

(TM_q: the target's moves to seen cells of region q), with dd.cudd's relational product; p_k
holds on every seen value (a seen target hides at most its own cell, k >= 1) and on a belief
whose hidden count is at most k, from the IR's per-belief counts.  :func:`check_environment`
counts E against the IR's environment edges where the IR's arrays are small enough to build.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from dd import cudd

from synth.compile.encoding import Encoding
from synth.compile.nodes import NodeTable, keys_of
from synth.compile.problem import Problem
from synth.slugs.intvar import IntVar

CHECK_LIMIT = 2_000_000  # states up to which the IR's environment edges are counted


class CompileError(RuntimeError):
    """An internal inconsistency between the IR and its lowering (a bug, not bad input)."""


Var = tuple[IntVar, bool]  # (integer variable, primed)


class Relations:
    """Builds the factors of one problem as dd.cudd functions in the solver's variable order."""

    def __init__(self, problem: Problem, enc: Encoding, bdd: cudd.BDD | None = None) -> None:
        """``bdd``: build in this manager (for example one holding a solver's W), declaring
        whatever of the encoding's bits it lacks; by default a new one in the solver's order."""
        self.problem = problem
        self.enc = enc
        self.game = problem.game
        if bdd is None:
            bdd = cudd.BDD()
            bdd.configure(reordering=False)
        self.bdd = bdd
        missing = [x for x in enc.manager_order() if x not in bdd.vars]
        if missing:
            bdd.declare(*missing)
        self.table = NodeTable(enc.manager_order())
        self._dd_cache: dict[int, cudd.Function] = {}
        self.T = [(enc.tr, False), (enc.tc, False)]
        self.Tp = [(enc.tr, True), (enc.tc, True)]
        self.A = [(v, False) for v in enc.agent]
        self.Ap = [(v, True) for v in enc.agent]
        self.team = problem.team

    # sets of points -> BDDs ------------------------------------------------------------------
    def points(self, support: list[Var], codes: list[np.ndarray]) -> cudd.Function:
        """The set of points whose variables ``support[g]`` take ``codes[g][i]`` for some i."""
        names = [v.bit(j, p) for v, p in support for j in range(v.nbits)]
        levels = sorted(self.table.level[x] for x in names)
        keys = self._key(support, codes)
        keys.sort()
        if len(keys) > 1:
            keys = keys[np.concatenate([[True], keys[1:] != keys[:-1]])]
        root = self.table.reduce(keys, levels)
        return self.table.to_dd(self.bdd, root, self._dd_cache)

    def cells(self, pair: list[Var], codes: np.ndarray) -> cudd.Function:
        """A set of (row, col) codes of one integer pair (or of a team's pairs: a row of
        codes per joint position)."""
        codes = np.asarray(codes, dtype=np.int64).reshape(-1, len(pair))
        return self.points(pair, [codes[:, g] for g in range(len(pair))])

    def pairs(self, left: list[Var], right: list[Var], lcodes: np.ndarray, rcodes: np.ndarray
              ) -> cudd.Function:
        """A relation given by aligned (row, col) codes of two integer pairs (or of a team's
        pairs and one pair)."""
        lc = np.asarray(lcodes, dtype=np.int64).reshape(-1, len(left))
        rc = np.asarray(rcodes, dtype=np.int64).reshape(-1, len(right))
        return self.points(left + right, [lc[:, g] for g in range(len(left))]
                           + [rc[:, g] for g in range(len(right))])

    def member(self, i: int, primed: bool = False) -> list[Var]:
        """Agent i's (row, col) pair of a team (the agent's pair without one)."""
        r, c = self.enc.pairs[i]
        return [(r, primed), (c, primed)]

    # the factors ------------------------------------------------------------------------------
    def values(self, primed: bool, which: np.ndarray | None = None) -> cudd.Function:
        """VALUE(t) (or VALUE(t')): t is the code of a value (of ``which`` values only)."""
        codes = self.enc.value_code if which is None else self.enc.value_code[which]
        return self.cells(self.Tp if primed else self.T, codes)

    def beliefs(self, primed: bool) -> cudd.Function:
        return self.values(primed, np.arange(self.game.n, self.game.n_values))

    def belief_rows(self, primed: bool) -> cudd.Function:
        """tr >= R: the belief part of the code space (every encoding, values or not)."""
        tr = self.enc.tr
        codes = np.arange(self.enc.rows, tr.lo + tr.size)
        if len(codes) == 0:
            return self.bdd.false
        return self.points([(tr, primed)], [codes])

    def locations(self, primed: bool, which: np.ndarray | None = None) -> cudd.Function:
        codes = self.enc.agent_code if which is None else self.enc.agent_code[which]
        return self.cells(self.Ap if primed else self.A, codes)

    def range_constraint(self, pair: list[Var]) -> cudd.Function:
        """Upstream's range constraint ``lo <= x <= hi`` of each variable of ``pair``."""
        f = self.bdd.true
        for v, p in pair:
            if v.needs_limit:
                f &= self.points([(v, p)], [np.arange(v.lo, v.hi + 1)])
        return f

    def _csr_pairs(self, m, left_codes: np.ndarray, right_codes: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        m = m.tocsr()
        rows = np.repeat(np.arange(m.shape[0]), np.diff(m.indptr))
        return left_codes[rows], right_codes[m.indices]

    def target_pairs(self, region: int | None = None) -> cudd.Function:
        """The pairs (t, t' = c') with c' a target successor of gamma(t) (with ``region``: in
        that region only)."""
        game, enc = self.game, self.enc
        n = game.n
        tm = game.arena.target_moves.tocsr()
        src, dst = self._csr_pairs(tm, enc.value_code[:n], enc.value_code[:n])
        if region is not None:
            keep = game.regions[tm.indices] == region
            src, dst = src[keep], dst[keep]
        srcs, dsts = [src], [dst]
        for v in range(n, game.n_values):  # a belief's successors: succ_t(gamma(b))
            succ = np.flatnonzero(game.target_successors(v))
            if region is not None:
                succ = succ[game.regions[succ] == region]
            srcs.append(np.repeat(enc.value_code[v:v + 1], len(succ), axis=0))
            dsts.append(enc.value_code[succ])
        return self.pairs(self.T, self.Tp, np.concatenate(srcs), np.concatenate(dsts))

    def target_moves(self) -> cudd.Function:
        """TM(t, t') = t a value -> (t' a target successor of gamma(t), or tr' >= R)."""
        return ~self.values(False) | self.target_pairs() | self.belief_rows(True)

    def visibility(self) -> cudd.Function:
        """VIS(a, t'): a location a and a seen t' = c' visible from a.

        When every t' bit lies above every a bit (the target-first order) the relation is built
        one chunk of targets at a time: each target's column (the locations that see it) is
        reduced over the a bits, then the columns are joined over the t' bits; memory stays at
        one chunk's pairs.

        A team's is OR_i VIS_i(a_i, t'), each member's over its own pair (docs/teams.md); the
        joint positions' (nP x n) table is never built."""
        if self.team is not None:
            f = self.bdd.false
            for i, arena in enumerate(self.team.arenas):
                f |= self._visibility_of(arena, self.member(i), arena.coords)
            return f
        return self._visibility_of(self.game.arena, self.A, self.enc.agent_code)

    def _visibility_of(self, arena, A: list[Var], agent_code: np.ndarray) -> cudd.Function:
        """VIS of one arena's ``vis`` over the agent pair ``A`` (codes ``agent_code``)."""
        enc, table = self.enc, self.table
        # who_sees[c, a] = vis(a, c): vis itself when symmetric, its transpose with sensors
        who_sees = np.ascontiguousarray(arena.vis.T) if arena.sensed else np.asarray(arena.vis)
        n = len(who_sees)
        t_names = [v.bit(j, True) for v, _ in self.Tp for j in range(v.nbits)]
        a_names = [v.bit(j) for v, _ in A for j in range(v.nbits)]
        t_levels = [table.level[x] for x in t_names]
        a_levels = [table.level[x] for x in a_names]
        if max(t_levels) > min(a_levels):  # interleaved: one reduction over all pairs
            src, dst = [], []
            for c0 in range(0, n, 1024):
                ci, ai = np.nonzero(who_sees[c0:c0 + 1024])
                src.append(agent_code[ai])
                dst.append(enc.value_code[c0 + ci])
            return self.pairs(A, self.Tp, np.concatenate(src), np.concatenate(dst))
        a_key = self._key(A, [agent_code[:, 0], agent_code[:, 1]])
        a_order = np.argsort(a_key)
        a_sorted = a_key[a_order]
        columns = np.zeros(n, dtype=np.int64)  # FALSE where no location sees the target
        chunk = 512
        for c0 in range(0, n, chunk):
            block = who_sees[c0:c0 + chunk][:, a_order]
            ci, ai = np.nonzero(block)
            keys = (ci.astype(np.uint64) << np.uint64(len(a_names))) | a_sorted[ai]
            pref, ids = table.reduce_low(keys, sorted(a_levels))
            columns[c0 + pref.astype(np.int64)] = ids
        t_key = self._key(self.Tp, [enc.value_code[:n, 0], enc.value_code[:n, 1]])
        order = np.argsort(t_key)
        root = table.reduce(t_key[order], sorted(t_levels), leaves=columns[order])
        return table.to_dd(self.bdd, root, self._dd_cache)

    def state_set(self, value_group: np.ndarray, location_sets: list[np.ndarray],
                  primed: bool = False) -> cudd.Function:
        """The set of states (a, t) with t the code of a value v of group ``g = value_group[v]
        >= 0`` and a the code of a location in ``location_sets[g]`` (boolean masks over
        locations); false on every other code.  A set of states given by groups of values
        that share their locations (the concretization of an abstract winning region:
        :mod:`synth.check.concretize`).

        In the target-first order (every t bit above every a bit) each group's locations are
        reduced once over the a bits and the values joined over the t bits with those roots as
        leaves, so the work is one reduction per group, not one point per state."""
        enc, table = self.enc, self.table
        A, T = (self.Ap, self.Tp) if primed else (self.A, self.T)
        t_names = [v.bit(j, p) for v, p in T for j in range(v.nbits)]
        a_names = [v.bit(j, p) for v, p in A for j in range(v.nbits)]
        t_levels = sorted(table.level[x] for x in t_names)
        a_levels = sorted(table.level[x] for x in a_names)
        value_group = np.asarray(value_group, dtype=np.int64)
        if max(t_levels) > min(a_levels):  # interleaved: one set of states per group
            f = self.bdd.false
            for g, mask in enumerate(location_sets):
                vals = np.flatnonzero(value_group == g)
                if len(vals) and mask.any():
                    f |= self.values(primed, vals) & self.locations(primed,
                                                                    np.flatnonzero(mask))
            return f
        a_key = self._key(A, [enc.agent_code[:, g] for g in range(len(A))])
        roots = np.zeros(len(location_sets), dtype=np.int64)
        for g, mask in enumerate(location_sets):
            keys = np.sort(a_key[np.flatnonzero(mask)])
            roots[g] = table.reduce(keys, a_levels)
        vals = np.flatnonzero(value_group >= 0)
        t_key = self._key(T, [enc.value_code[vals, 0], enc.value_code[vals, 1]])
        order = np.argsort(t_key)
        root = table.reduce(t_key[order], t_levels, leaves=roots[value_group[vals]][order])
        return table.to_dd(self.bdd, root, self._dd_cache)

    def _key(self, support: list[Var], codes: list[np.ndarray]) -> np.ndarray:
        """The keys of points over ``support`` alone (its bits in manager order)."""
        names = [v.bit(j, p) for v, p in support for j in range(v.nbits)]
        levels = sorted(self.table.level[x] for x in names)
        rank = {lv: i for i, lv in enumerate(levels)}
        positions = [[rank[self.table.level[v.bit(j, p)]] for j in range(v.nbits)]
                     for v, p in support]
        shifted = [np.asarray(c, dtype=np.int64) - v.lo for c, (v, _) in zip(codes, support,
                                                                                strict=True)]
        return keys_of(shifted, [v.nbits for v, _ in support], positions)

    def observation(self, vis: cudd.Function) -> cudd.Function:
        """OBS(a, t') = a a location -> (VIS(a, t') or tr' >= R)."""
        return ~self.locations(False) | vis | self.belief_rows(True)

    def hidden_in_region(self, region: int, vis: cudd.Function) -> cudd.Function:
        """H_q(a, t) = exists t'. TM_q(t, t') & not VIS(a, t')."""
        tp = [v.bit(j, True) for v, _ in self.Tp for j in range(v.nbits)]
        return cudd.and_exists(self.target_pairs(region), ~vis, tp)

    def belief_successor(self, vis: cudd.Function) -> cudd.Function:
        """BEL(a, t, t') = (t a value, a a location, tr' >= R) -> t' = beta(a, t)."""
        game = self.game
        beta = self.bdd.false
        if game.n_values > game.n:
            hidden = [self.hidden_in_region(q, vis) for q in range(game.n_regions)]
            for i, mask in enumerate(game.beliefs.tolist()):
                same = self.bdd.true
                for q, h in enumerate(hidden):
                    same &= h if mask >> q & 1 else ~h
                beta |= self.values(True, np.array([game.n + i])) & same
        guard = self.values(False) & self.locations(False) & self.belief_rows(True)
        return ~guard | beta

    def agent_moves(self) -> cudd.Function:
        """AM(a, a') = a a location -> a' in succ_a(a).

        A team's: a a joint position -> a' a joint position and AND_i AM_i(a_i, a_i'), the
        members' relations over their own pairs (the joint relation is never enumerated)."""
        if self.team is not None:
            f = self.locations(True)
            for i, arena in enumerate(self.team.arenas):
                coords = arena.coords
                src, dst = self._csr_pairs(arena.agent_moves, coords, coords)
                f &= self.pairs(self.member(i), self.member(i, True), src, dst)
            return ~self.locations(False) | f
        src, dst = self._csr_pairs(self.game.arena.agent_moves, self.enc.agent_code,
                                   self.enc.agent_code)
        return ~self.locations(False) | self.pairs(self.A, self.Ap, src, dst)

    def same_cell(self, primed: bool) -> cudd.Function:
        """ar = tr and ac = tc, on every encoding (a team's: some agent's pair equals t)."""
        enc = self.enc
        T = self.Tp if primed else self.T
        f = self.bdd.false
        for i, (ar, ac) in enumerate(enc.pairs):
            rows = np.arange(min(ar.size, enc.tr.size))
            cols = np.arange(min(ac.size, enc.tc.size))
            rr, cc = np.meshgrid(rows, cols, indexing="ij")
            codes = np.stack([rr.ravel(), cc.ravel()], axis=1)
            f |= self.pairs(self.member(i, primed), T, codes, codes)
        return f

    def surveillance(self, k: int, primed: bool) -> cudd.Function:
        """p_k(a, t) (primed: p_k(a', t')), the IR's ``p`` on locations and values: a belief
        t = b needs |gamma(b) minus V(a)| <= k; under ``collision forbidden`` the target must
        not be known on the agent's cell (seen there, or a belief of that one cell)."""
        game, enc = self.game, self.enc
        if k < 1:
            raise CompileError(f"p_k is lowered for k >= 1, got {k}")
        A, T = (self.Ap, self.Tp) if primed else (self.A, self.T)
        n = game.n
        ok = game.belief_hidden <= k  # (n, nb)
        f = self.bdd.true
        if game.collision == "forbidden":
            f = self.belief_rows(primed) | ~self.same_cell(primed)
            singleton = game.singleton_location()
            for i in range(len(game.beliefs)):
                loc = int(singleton[n + i])
                if loc >= 0:
                    ok[loc if self.team is None else self.team.containing(loc), i] = False
        if len(game.beliefs):
            li, bi = np.nonzero(ok)
            good = self.pairs(A, T, enc.agent_code[li], enc.value_code[n + bi])
            f &= ~self.values(primed, np.arange(n, game.n_values)) | good
        return f

    def agent_goal(self, mask: np.ndarray) -> cudd.Function:
        return self.locations(False, np.flatnonzero(mask))

    def label(self, table: np.ndarray, primed: bool) -> cudd.Function:
        """A label given as an (n, n_values) boolean matrix over the states (the soundness
        check's concrete labels), as an implication on states like the other factors: a
        label constant over the values is a set of locations; one true on every seen value is
        a condition on beliefs; anything else is its false states, excluded one by one."""
        game, enc = self.game, self.enc
        A, T = (self.Ap, self.Tp) if primed else (self.A, self.T)
        n = game.n
        table = np.asarray(table, dtype=bool)
        states = self.cells(A, enc.agent_code) & self.values(primed)
        if (table == table[:, :1]).all():
            where = self.locations(primed, np.flatnonzero(table[:, 0]))
            return ~states | where
        if table[:, :n].all():
            li, bi = np.nonzero(table[:, n:])
            good = self.pairs(A, T, enc.agent_code[li], enc.value_code[n + bi])
            return ~self.values(primed, np.arange(n, game.n_values)) | good
        li, vi = np.nonzero(~table)
        return ~self.pairs(A, T, enc.agent_code[li], enc.value_code[vi])


@dataclass
class Factors:
    """Every section of the lowering as (comment, function) lines."""

    env_init: list[tuple[str, cudd.Function]]
    sys_init: list[tuple[str, cudd.Function]]
    env_trans: list[tuple[str, cudd.Function]]
    sys_trans: list[tuple[str, cudd.Function]]
    sys_liveness: list[tuple[str, cudd.Function]]

    def sections(self) -> dict[str, list[tuple[str, cudd.Function]]]:
        return {"ENV_INIT": self.env_init, "SYS_INIT": self.sys_init,
                "ENV_TRANS": self.env_trans, "SYS_TRANS": self.sys_trans,
                "SYS_LIVENESS": self.sys_liveness}


def factors(problem: Problem, rel: Relations,
            labels: list[tuple[str, str, np.ndarray]] | None = None) -> Factors:
    """The game's sections (module docstring) as BDDs.  ``labels``: instead of the problem's
    objective, the conjunction of ``(kind, name, table)`` with kind ``"G"`` or ``"GF"`` and
    table an (n, n_values) label (:meth:`Relations.label`)."""
    game = problem.game
    vis = rel.visibility()
    sys_init = [(f"the agent starts at {problem.describe_agent(game.init_agent)}",
                 rel.locations(False, np.array([game.init_agent])))]
    if labels is not None:
        return _labelled(problem, rel, vis, sys_init, labels)
    init, trans, live = _objective(problem, rel)
    env_trans = _environment(rel, vis)
    sys_trans = [("agent moves", rel.agent_moves()), *trans]
    return _assemble(game, rel, sys_init + init, env_trans, sys_trans, live)


def _objective(problem: Problem, rel: Relations) -> tuple[list, list, list]:
    """The objective's lines: SYS_INIT (p_k initially), SYS_TRANS (p_k of the next state) and
    SYS_LIVENESS (GF p_k', the agent's goals)."""
    k = problem.k
    init, trans, live = [], [], []
    if problem.objective in ("G", "G+GF"):
        init.append((f"p_{k} holds initially", rel.surveillance(k, False)))
        trans.append((f"G p_{k}: the next state satisfies p_{k}", rel.surveillance(k, True)))
    if problem.objective in ("GF", "G+GF"):
        live.append((f"GF p_{problem.k_live}", rel.surveillance(int(problem.k_live), False)))
    for g in problem.goals:
        live.append((f"GF agent in {g.text}", rel.agent_goal(g.mask)))
    return init, trans, live


def with_objective(problem: Problem, rel: Relations, base: Factors) -> Factors:
    """``base`` (the factors of ``problem``'s game with no objective, ``labels=[]``) with the
    problem's own objective added: the same conjunction as :func:`factors` (its lines in
    another order), for a base read from a cache."""
    init, trans, live = _objective(problem, rel)
    return Factors(env_init=list(base.env_init), sys_init=base.sys_init + init,
                   env_trans=list(base.env_trans), sys_trans=base.sys_trans + trans,
                   sys_liveness=base.sys_liveness + live)


def _environment(rel: Relations, vis: cudd.Function) -> list[tuple[str, cudd.Function]]:
    return [
        ("target moves: a seen t' is a target successor of gamma(t)", rel.target_moves()),
        ("observation: a seen t' is visible from the agent's current location a",
         rel.observation(vis)),
        ("hidden successors: a belief t' is alpha(succ_t(gamma(t)) minus V(a))",
         rel.belief_successor(vis)),
        ("t' is a value (a free cell of the game grid, or a belief)", rel.values(True)),
    ]


def _labelled(problem: Problem, rel: Relations, vis: cudd.Function, sys_init: list,
              labels: list[tuple[str, str, np.ndarray]]) -> Factors:
    safety = [t for kind, _, t in labels if kind == "G"]
    sys_trans = [("agent moves", rel.agent_moves())]
    if safety:
        table = np.logical_and.reduce(safety)
        names = " & ".join(name for kind, name, _ in labels if kind == "G")
        sys_init.append((f"{names} holds initially", rel.label(table, False)))
        sys_trans.append((f"G {names}: the next state satisfies it", rel.label(table, True)))
    live = [(f"GF {name}", rel.label(t, False)) for kind, name, t in labels if kind == "GF"]
    return _assemble(problem.game, rel, sys_init, _environment(rel, vis), sys_trans, live)


def _assemble(game, rel: Relations, sys_init: list, env_trans: list, sys_trans: list,
              live: list) -> Factors:
    """The sections with the initial knowledge and upstream's range constraints."""
    tv = ", ".join(str(int(v)) for v in game.init_values[:8])
    more = " ..." if len(game.init_values) > 8 else ""
    ranges = [
        ("ENV_INIT", rel.T), ("SYS_INIT", rel.A), ("ENV_TRANS", rel.Tp), ("SYS_TRANS", rel.Ap)]
    fac = Factors(
        env_init=[(f"initial target knowledge: values {{{tv}{more}}}",
                   rel.values(False, np.asarray(game.init_values)))],
        sys_init=sys_init, env_trans=env_trans, sys_trans=sys_trans, sys_liveness=live)
    for section, pair in ranges:
        for v, p in pair:  # one line per variable, under upstream's comment
            if v.needs_limit:
                fac.sections()[section].append((v.limit_comment(p),
                                                rel.range_constraint([(v, p)])))
    return fac


def check_environment(problem: Problem, rel: Relations, env_trans: list[cudd.Function]) -> bool:
    """On games of at most :data:`CHECK_LIMIT` states: |E on locations and values| must equal
    the IR's number of environment edges (the factorisation holds).  Returns whether it ran."""
    game = problem.game
    if game.n_states > CHECK_LIMIT:
        return False
    e = rel.bdd.true
    for f in env_trans:
        e &= f
    e &= rel.locations(False) & rel.values(False)
    nvars = sum(v.nbits for v, _ in rel.A + rel.T + rel.Tp)
    count = 0 if e == rel.bdd.false else int(rel.bdd.count(e, nvars=nvars))
    if count != len(game.env_succ):
        raise CompileError(f"ENV_TRANS holds for {count} (a, t, t') on values, the IR has "
                           f"{len(game.env_succ)} environment edges")
    return True


#: the modules whose code builds the relations: any change to their source is a new key
RELATION_MODULES = ("synth.compile.relations", "synth.compile.nodes", "synth.compile.encoding",
                    "synth.slugs.intvar", "synth.model.team")
RELATIONS_VERSION = 2


def relations_key(problem) -> str:
    """A digest of everything :func:`synth.compile.relations.factors` reads of ``problem``'s
    game with no objective (the arena's moves and visibility, the regions, beliefs, the initial
    states, the collision rule, the game grid's shape), of the code that builds them
    (:data:`RELATION_MODULES`, :func:`synth.model.cache.source_digest`) and of dd's version."""
    import hashlib
    import importlib
    from importlib import metadata
    from pathlib import Path

    from synth.model.cache import source_digest

    game = problem.game
    arena = game.arena
    h = hashlib.sha256()
    code = source_digest([Path(importlib.import_module(m).__file__ or "")
                          for m in RELATION_MODULES])
    h.update(f"relations{RELATIONS_VERSION}|{code}|dd{metadata.version('dd')}|"
             f"{tuple(arena.shape)}|{game.collision}|{game.init_agent}|".encode())
    members = [arena] if problem.team is None else list(problem.team.arenas)
    h.update(f"agents{len(members)}|".encode())
    for a in members:  # a team: every member's moves and visibility
        for m in (a.agent_moves.tocsr(), a.target_moves.tocsr()):
            h.update(np.asarray(m.indptr, dtype=np.int64).tobytes())
            h.update(np.asarray(m.indices, dtype=np.int64).tobytes())
        h.update(np.packbits(np.asarray(a.vis, dtype=bool)).tobytes())
    for arr in (arena.coords, game.regions, game.beliefs, game.init_values):
        h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()[:32]
