"""A BDD over integer variables evaluated at many points at once, and W decoded to the IR's states.

A slugs solver returns W as a BDD over the unprimed bits of the compiled integers (names as in
:class:`synth.slugs.intvar.IntVar`).  :class:`Evaluator` copies the BDD's nodes into arrays
(variable, low child, high child; complemented edges resolved, since dd.cudd's ``low``/``high``
of a negated function are the children of its regular node) and walks the diagram for a whole
array of points at once, one vectorised step per level.  :class:`Codes` says where the rows
(agent locations) and columns (values) of the IR's (n, n_values) state matrix sit in the code
space: each is a pair of integer variables and an (m, 2) array of codes.

:func:`decode_winning` is the matrix of W on states, for games small enough to hold it;
symbolic queries on large games evaluate only the points they need
(:class:`synth.region.winning.SymbolicRegion`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synth.slugs.intvar import IntVar

CHUNK = 1 << 22  # points per vectorised walk


@dataclass(frozen=True, eq=False)
class Codes:
    """Rows: ``row_vars`` (a pair of integers) take ``row_codes[i]`` at row i; columns alike."""

    row_vars: tuple[IntVar, ...]
    col_vars: tuple[IntVar, ...]
    row_codes: np.ndarray
    col_codes: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.row_codes), len(self.col_codes)


class Evaluator:
    """f(x) for arrays of points x over the bits of some integer variables (each an
    :class:`IntVar`, or ``(IntVar, primed)`` for its primed copy)."""

    def __init__(self, bdd, f, variables: list) -> None:
        pairs = [v if isinstance(v, tuple) else (v, False) for v in variables]
        names = [v.bit(j, p) for v, p in pairs for j in range(v.nbits)]
        self.variables = [v for v, _ in pairs]
        col = {b: i for i, b in enumerate(names)}
        true_id, false_id = 0, 1
        ids = {int(bdd.true): true_id, int(bdd.false): false_id}
        var, low, high = [-1, -1], [true_id, false_id], [true_id, false_id]
        pending = []

        def index(u) -> int:
            key = int(u)
            if key not in ids:
                ids[key] = len(var)
                var.append(-1)
                low.append(-1)
                high.append(-1)
                pending.append(u)
            return ids[key]

        self.root = index(f)
        while pending:
            u = pending.pop()
            i = ids[int(u)]
            if u.var not in col:
                raise ValueError(f"the function depends on a variable outside the encoding: "
                                 f"{u.var}")
            var[i] = col[u.var]
            lo, hi = (~u.low, ~u.high) if u.negated else (u.low, u.high)
            low[i], high[i] = index(lo), index(hi)
        self.var, self.low, self.high = np.array(var), np.array(low), np.array(high)
        self.depth = len(names)
        self.offsets = np.cumsum([0] + [v.nbits for v in self.variables])

    def __call__(self, values: list[np.ndarray]) -> np.ndarray:
        """f at the points whose variable g has ``values[g][i]`` (arrays of equal length)."""
        m = len(values[0]) if values else 1
        out = np.empty(m, dtype=bool)
        for s in range(0, m, CHUNK):
            out[s:s + CHUNK] = self._walk([np.asarray(x[s:s + CHUNK], dtype=np.int64)
                                           for x in values])
        return out

    def _walk(self, values: list[np.ndarray], start: np.ndarray | int | None = None,
              only: np.ndarray | None = None) -> np.ndarray:
        """The node each point reaches from ``start`` (default: the root), following only the
        bits in ``only`` (a mask over bits; default all): TRUE is node 0."""
        m = len(values[0]) if values else 1
        bits = np.zeros((self.depth, m), dtype=bool)
        for g, (v, x) in enumerate(zip(self.variables, values, strict=True)):
            enc = x - v.lo
            for j in range(v.nbits):
                bits[self.offsets[g] + j] = (enc >> j) & 1
        cur = np.full(m, self.root if start is None else 0, dtype=np.int64)
        if start is not None:
            cur[:] = start
        follow = np.ones(self.depth + 1, dtype=bool) if only is None else np.append(only, False)
        points = np.arange(m)
        for _ in range(self.depth + 1):
            inner = np.flatnonzero(follow[self.var[cur]] & (self.var[cur] >= 0))
            if len(inner) == 0:
                break
            c = cur[inner]
            cur[inner] = np.where(bits[self.var[c], points[inner]], self.high[c], self.low[c])
        return cur if only is not None or start is not None else cur == 0


def decode_winning(bdd, winning, codes: Codes) -> np.ndarray:
    """W as an (n, n_values) boolean matrix: row i, column j is W at (row_codes[i],
    col_codes[j]).

    When every column bit lies above every row bit in the BDD's order (the encoding's
    target-first order), each column's cofactor is found once by walking its bits, and the rows
    are walked once per distinct cofactor; otherwise every state walks the whole diagram."""
    ev = Evaluator(bdd, winning, list(codes.row_vars) + list(codes.col_vars))
    n, nv = codes.shape
    if columns_on_top(bdd, codes):
        return _decode_by_columns(ev, codes, sum(v.nbits for v in codes.row_vars))
    return _decode_by_states(ev, codes)


def columns_on_top(bdd, codes: Codes) -> bool:
    """Whether every column bit lies above every row bit in ``bdd``'s order."""
    row_bits = [v.bit(j) for v in codes.row_vars for j in range(v.nbits)]
    col_bits = [v.bit(j) for v in codes.col_vars for j in range(v.nbits)]
    return max(bdd.level_of_var(x) for x in col_bits) < min(bdd.level_of_var(x)
                                                            for x in row_bits)


def column_cofactors(ev: Evaluator, codes: Codes, columns: np.ndarray | None = None
                     ) -> np.ndarray:
    """With the column bits on top: the node each column's code leads to (its cofactor, a
    function of the row bits), for ``columns`` (default all)."""
    cc = np.asarray(codes.col_codes)
    if columns is not None:
        cc = cc[np.asarray(columns, dtype=np.int64)]
    m = len(cc)
    zeros_r = [np.zeros(m, dtype=np.int64)] * len(codes.row_vars)
    n_row_bits = sum(v.nbits for v in codes.row_vars)
    only = np.zeros(ev.depth, dtype=bool)
    only[n_row_bits:] = True  # the column bits come after the row bits in the evaluator
    return ev._walk(zeros_r + [cc[:, g] for g in range(cc.shape[1])], only=only)


def rows_of(ev: Evaluator, codes: Codes, node: int) -> np.ndarray:
    """A cofactor (a node over the row bits) evaluated at every row."""
    rc = np.asarray(codes.row_codes)
    n = len(rc)
    zeros_c = [np.zeros(n, dtype=np.int64)] * len(codes.col_vars)
    return ev._walk([rc[:, g] for g in range(rc.shape[1])] + zeros_c, start=node) == 0


def _decode_by_columns(ev: Evaluator, codes: Codes, n_row_bits: int) -> np.ndarray:
    n, nv = codes.shape
    node = column_cofactors(ev, codes)
    out = np.empty((n, nv), dtype=bool)
    for u in np.unique(node).tolist():
        out[:, node == u] = rows_of(ev, codes, u)[:, None]
    return out


def _decode_by_states(ev: Evaluator, codes: Codes) -> np.ndarray:
    n, nv = codes.shape
    out = np.empty((n, nv), dtype=bool)
    step = max(1, CHUNK // max(1, nv))
    cc = np.asarray(codes.col_codes)
    for r0 in range(0, n, step):
        r1 = min(n, r0 + step)
        rc = np.repeat(np.asarray(codes.row_codes)[r0:r1], nv, axis=0)
        ct = np.tile(cc, (r1 - r0, 1))
        vals = [rc[:, g] for g in range(rc.shape[1])] + [ct[:, g] for g in range(ct.shape[1])]
        out[r0:r1] = ev(vals).reshape(r1 - r0, nv)
    return out
