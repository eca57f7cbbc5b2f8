"""The game's relations as functions of the bits: decomposition of the IR, truth tables, BDDs.

The environment relation of the IR, E(a, t, t') iff t' is in ``env_successors(a, t)``, is
decomposed into three factors that both lowerings write (``n`` locations, ``nv`` values):

    TM(t, t')   iff  t' >= n  or  t' in succ_t(gamma(t))            the target moves
    OBS(a, t')  iff  t' >= n  or  vis(a, t')                        a seen target is visible
    BEL(a, t, t') iff t' < n  or  t' = beta(a, t)                   the one belief successor

    E = TM & OBS & BEL     on valid encodings (t' in range)

where beta(a, t) = alpha(succ_t(gamma(t)) minus V(a)) when that set is nonempty (undefined
otherwise: then no belief successor).  The factors are *derived from the IR's arrays* (TM as the
projection of E's concrete part onto (t, t'), OBS onto (a, t')) and the factorisation is
*checked* by counting: |E_concrete| = sum over c of |{t : TM(t, c)}| * |{a : OBS(a, c)}| exactly
when E_concrete = TM & OBS (it always includes it), so a change of the IR's observation model
that breaks the product form is reported instead of compiled wrongly.

The system's relation is AM(a, a') (agent moves); safety is S = p_k as a relation on (a, t).

Truth tables are numpy boolean arrays with one axis per integer variable, of length
``2**nbits`` (out-of-range encodings included); :func:`table_to_bdd` turns a table into a
dd.cudd BDD bottom-up in the manager's variable order (a reduction by ``np.unique`` per
level, one ``ite`` per BDD node), :func:`bdd_to_table` is its inverse.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from dd import cudd

from synth.compile.encoding import Encoding
from synth.compile.problem import Problem
from synth.slugs.intvar import IntVar

Axis = tuple[IntVar, bool]  # (variable, primed)


class CompileError(RuntimeError):
    """An internal inconsistency between the IR and its lowering (a bug, not bad input)."""


# the IR decomposed ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Decomposition:
    """The factors of the game, as dense boolean matrices over valid values.

    * ``tm[v, c]``: a target with knowledge v can be seen next at location c;
    * ``obs[l, c]``: a target at c is seen from location l;
    * ``beta[l, v]``: the belief successor value of (l, v), or -1;
    * ``am[l, l2]``: agent moves; ``safe[l, v]``: S = p_k; ``init_values``, ``init_agent``.
    """

    tm: np.ndarray
    obs: np.ndarray
    beta: np.ndarray
    am: np.ndarray
    safe: np.ndarray | None
    liveness: list[tuple[str, np.ndarray]]
    init_values: np.ndarray
    init_agent: int


def decompose(problem: Problem) -> Decomposition:
    game = problem.game
    n, nv = game.n, game.n_values
    counts = np.diff(game.env_ptr)
    owner = np.repeat(np.arange(n * nv, dtype=np.int64), counts)
    a_of, v_of = np.divmod(owner, nv)
    succ = game.env_succ.astype(np.int64)
    conc = succ < n
    tm = np.zeros((nv, n), dtype=bool)
    tm[v_of[conc], succ[conc]] = True
    obs = np.zeros((n, n), dtype=bool)
    obs[a_of[conc], succ[conc]] = True
    product = int((tm.sum(axis=0).astype(np.int64) * obs.sum(axis=0)).sum())
    if product != int(conc.sum()):
        raise CompileError("the IR's concrete successors are not TM(t, t') & OBS(a, t'); "
                           "the lowering's factorisation no longer applies")
    bel = ~conc
    beta = -np.ones(n * nv, dtype=np.int64)
    if np.bincount(owner[bel], minlength=n * nv).max(initial=0) > 1:
        raise CompileError("a state of the IR has more than one belief successor")
    beta[owner[bel]] = succ[bel]
    am = problem.arena.agent_moves.toarray().astype(bool)
    return Decomposition(tm=tm, obs=obs, beta=beta.reshape(n, nv), am=am,
                         safe=problem.safety(), liveness=problem.liveness(),
                         init_values=np.asarray(game.init_values, dtype=np.int64),
                         init_agent=int(game.init_agent))


# truth tables -------------------------------------------------------------------------------
def _padded(m: np.ndarray, shape: tuple[int, ...], fill: bool = False) -> np.ndarray:
    out = np.full(shape, fill, dtype=bool)
    out[tuple(slice(0, k) for k in m.shape)] = m
    return out


@dataclass(frozen=True)
class Tables:
    """The truth tables written to the slugs files (axes named in ``axes``)."""

    enc: Encoding
    dec: Decomposition

    # shapes
    def _sz(self, *vs: IntVar) -> tuple[int, ...]:
        return tuple(v.size for v in vs)

    def target_moves(self) -> np.ndarray:
        """TM over (t, t'): valid t rows; t' >= n (beliefs and out of range) is 1."""
        t, n = self.enc.target, self.enc.n
        out = np.zeros(self._sz(t, t), dtype=bool)
        out[: self.enc.n_values, :n] = self.dec.tm
        out[: self.enc.n_values, n:] = True
        return out

    def observation(self) -> np.ndarray:
        """OBS over (a, t'): valid a rows; t' >= n is 1."""
        a, t, n = self.enc.agent, self.enc.target, self.enc.n
        out = np.zeros(self._sz(a, t), dtype=bool)
        out[:n, :n] = self.dec.obs
        out[:n, n:] = True
        return out

    def belief_function(self) -> np.ndarray:
        """beta over (a, t) as an int table (-1: no belief successor or invalid)."""
        a, t = self.enc.agent, self.enc.target
        out = -np.ones(self._sz(a, t), dtype=np.int64)
        out[: self.enc.n, : self.enc.n_values] = self.dec.beta
        return out

    def agent_moves(self) -> np.ndarray:
        a = self.enc.agent
        return _padded(self.dec.am, self._sz(a, a))

    def safety(self) -> np.ndarray | None:
        """S over (a, t) on valid encodings (0 elsewhere)."""
        if self.dec.safe is None:
            return None
        return _padded(self.dec.safe, self._sz(self.enc.agent, self.enc.target))

    def liveness(self) -> list[tuple[str, np.ndarray]]:
        return [(label, _padded(m, self._sz(self.enc.agent, self.enc.target)))
                for label, m in self.dec.liveness]

    def init_target(self) -> np.ndarray:
        out = np.zeros(self.enc.target.size, dtype=bool)
        out[self.dec.init_values] = True
        return out

    def init_agent(self) -> np.ndarray:
        out = np.zeros(self.enc.agent.size, dtype=bool)
        out[self.dec.init_agent] = True
        return out


# BDDs ---------------------------------------------------------------------------------------
def new_manager(enc: Encoding) -> cudd.BDD:
    """A dd.cudd manager with the slugs solver's variable order and no reordering."""
    bdd = cudd.BDD()
    bdd.configure(reordering=False)
    bdd.declare(*enc.manager_order())
    return bdd


def _bit_axes(axes: list[Axis]) -> list[str]:
    """Names of the bit axes of a table reshaped to (2,)*N: per variable, MSB first."""
    names = []
    for v, primed in axes:
        names += [v.bit(j, primed) for j in reversed(range(v.nbits))]
    return names


def table_to_bdd(bdd: cudd.BDD, table: np.ndarray, axes: list[Axis]) -> cudd.Function:
    """The BDD of a boolean table (axis i = value of integer variable ``axes[i]``).

    Bottom-up reduction: after transposing the bits into the manager's order (top first),
    the table of level i is a vector of node ids; pairs (low, high) of equal ids collapse, the
    distinct remaining pairs become nodes ``ite(var_i, high, low)``.
    """
    if table.shape != tuple(v.size for v, _ in axes):
        raise ValueError(f"table shape {table.shape} does not match the axes")
    names = _bit_axes(axes)
    if not names:
        return bdd.true if bool(table.reshape(-1)[0]) else bdd.false
    if not table.any():
        return bdd.false
    if table.all():
        return bdd.true
    levels = [bdd.level_of_var(x) for x in names]
    perm = list(np.argsort(levels))
    order = [names[i] for i in perm]
    ids = np.transpose(table.reshape((2,) * len(names)), perm).reshape(-1).astype(np.int64)
    funcs: list[cudd.Function] = [bdd.false, bdd.true]
    for var in reversed(order):
        pairs = ids.reshape(-1, 2)
        lo, hi = pairs[:, 0], pairs[:, 1]
        diff = lo != hi
        out = lo.copy()
        if diff.any():
            m = len(funcs)
            keys, inv = _unique(lo[diff] * m + hi[diff], m * m)
            x = bdd.var(var)
            for key in keys.tolist():
                low, high = divmod(key, m)
                funcs.append(bdd.ite(x, funcs[high], funcs[low]))
            out[diff] = m + inv
        ids = out
    return funcs[int(ids[0])]


def _unique(keys: np.ndarray, space: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(keys, return_inverse=True)``, by a dense table when the key space is small
    (the lower levels of a BDD, where the arrays are largest)."""
    if space <= max(1 << 22, 4 * len(keys)):
        present = np.zeros(space, dtype=bool)
        present[keys] = True
        uniq = np.flatnonzero(present)
        rank = np.cumsum(present) - 1
        return uniq, rank[keys]
    return np.unique(keys, return_inverse=True)


def function_to_bdd(bdd: cudd.BDD, fn: np.ndarray, args: list[Axis], result: Axis
                    ) -> cudd.Function:
    """The relation ``result = fn(args)`` (false where ``fn < 0``): defined & AND_j (r_j <->
    bit_j(fn))."""
    rv, primed = result
    defined = fn >= 0
    out = table_to_bdd(bdd, defined, args)
    safe_fn = np.where(defined, fn - rv.lo, 0)
    cache: dict[bytes, cudd.Function] = {defined.tobytes(): out}
    for j in range(rv.nbits):
        tab = ((safe_fn >> j) & 1).astype(bool)
        key = tab.tobytes()
        bit = cache.get(key)
        if bit is None:
            bit = cache[key] = table_to_bdd(bdd, tab, args)
        out &= ~bdd.apply("xor", bdd.var(rv.bit(j, primed)), bit)
    return out


def bdd_to_table(bdd: cudd.BDD, f: cudd.Function, axes: list[Axis]) -> np.ndarray:
    """The truth table of ``f`` over the given integer variables (its support must be among
    their bits)."""
    names = _bit_axes(axes)
    extra = set(f.support) - set(names)
    if extra:
        raise ValueError(f"function depends on {sorted(extra)} outside the axes")
    levels = [bdd.level_of_var(x) for x in names]
    perm = list(np.argsort(levels))
    order = [names[i] for i in perm]
    order_levels = [levels[i] for i in perm]
    memo: dict[tuple[int, int], np.ndarray] = {}
    N = len(order)

    def tab(u: cudd.Function, i: int) -> np.ndarray:
        if u == bdd.true:
            return np.ones(1 << (N - i), dtype=bool)
        if u == bdd.false:
            return np.zeros(1 << (N - i), dtype=bool)
        key = (int(u), i)
        hit = memo.get(key)
        if hit is not None:
            return hit
        if u.level == order_levels[i]:
            neg = u.negated
            low, high = u.low, u.high
            if neg:
                low, high = ~low, ~high
            res = np.concatenate([tab(low, i + 1), tab(high, i + 1)])
        else:
            sub = tab(u, i + 1)
            res = np.concatenate([sub, sub])
        memo[key] = res
        return res

    flat = tab(f, 0)
    # flat is indexed by the bits in manager order, the top bit most significant
    arr = flat.reshape((2,) * N) if N else flat.reshape(())
    inv = np.argsort(perm)
    arr = np.transpose(arr, inv) if N else arr
    return arr.reshape(tuple(v.size for v, _ in axes))
