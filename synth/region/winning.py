"""The winning region W as an object that answers the queries the rest of the toolkit needs.

A state is (l, v): the agent's location l and the target knowledge v (a value of the IR,
:mod:`synth.model.game`).  W is read as the explicit solver defines it (W & S on valid encodings,
docs/semantics-compile.md).  Every consumer (R*, the planner's guard, the simulation, the
pictures) asks through :class:`WinningRegion`, so W may be a dense matrix (:class:`DenseRegion`:
small games, the explicit solver) or a BDD (:class:`SymbolicRegion`: large games, the symbolic
backends) without the consumer knowing:

* ``contains(l, v)``: is (l, v) winning;
* ``winning_for_all(values, among)``: for every location l (or every l in ``among``), whether
  (l, v) is in W for every v in ``values`` (the test of R*'s recursion, paper section V-B);
* ``column(v)``: the locations l with (l, v) in W;
* ``count()``: |W|;
* ``share_seen()``: for every l, the share of "target seen at c" values c with (l, c) in W
  (the per-location picture).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from dd import cudd

from synth.slugs.decode import (
    Codes,
    Evaluator,
    column_cofactors,
    columns_on_top,
    rows_of,
)


@runtime_checkable
class WinningRegion(Protocol):
    n: int
    n_values: int

    def contains(self, agent: int, value: int) -> bool: ...

    def winning_for_all(self, values: np.ndarray, among: np.ndarray | None = None
                        ) -> np.ndarray: ...

    def column(self, value: int) -> np.ndarray: ...

    def count(self) -> int: ...

    def share_seen(self) -> np.ndarray: ...


class DenseRegion:
    """W as an (n, n_values) boolean matrix."""

    def __init__(self, matrix: np.ndarray) -> None:
        self.matrix = np.asarray(matrix, dtype=bool)
        self.n, self.n_values = self.matrix.shape

    def contains(self, agent: int, value: int) -> bool:
        return bool(self.matrix[agent, value])

    def winning_for_all(self, values: np.ndarray, among: np.ndarray | None = None
                        ) -> np.ndarray:
        rows = self.matrix if among is None else self.matrix[np.asarray(among, dtype=np.int64)]
        return rows[:, np.asarray(values, dtype=np.int64)].all(axis=1)

    def column(self, value: int) -> np.ndarray:
        return self.matrix[:, value].copy()

    def count(self) -> int:
        return int(self.matrix.sum())

    def share_seen(self) -> np.ndarray:
        return self.matrix[:, : self.n].mean(axis=1)

    def to_matrix(self) -> np.ndarray:
        return self.matrix


class SymbolicRegion:
    """W as a BDD over the codes of the states (a slugs backend's W, read with ``& S``), queried
    by evaluating only the points a query needs (:class:`synth.slugs.decode.Evaluator`).

    ``f`` is W & S; ``valid`` the BDD of "a location and a value" (for the exact count).
    """

    def __init__(self, bdd, f, codes: Codes, valid) -> None:
        self.bdd, self.f, self.codes, self.valid = bdd, f, codes, valid
        self.n, self.n_values = codes.shape
        self._ev = Evaluator(bdd, f, list(codes.row_vars) + list(codes.col_vars))
        self._on_top = columns_on_top(bdd, codes)
        self._columns: dict[int, np.ndarray] = {}  # value -> its column
        self._rows: dict[int, np.ndarray] = {}  # cofactor node -> its rows (values share them)
        self._col_bits = [v.bit(j) for v in codes.col_vars for j in range(v.nbits)]
        self._cubes: dict[int, object] = {}  # value -> the cube of its code
        self._col_code_bits = np.concatenate(  # (n_values, column bits): each value's code
            [(codes.col_codes[:, [g]] - var.lo) >> np.arange(var.nbits) & 1
             for g, var in enumerate(codes.col_vars)], axis=1).astype(bool)
        self._last_set: tuple[np.ndarray | None, object] = (None, bdd.false)

    def _points(self, agents: np.ndarray, values: np.ndarray) -> list[np.ndarray]:
        rc = self.codes.row_codes[agents]
        cc = self.codes.col_codes[values]
        return [rc[:, g] for g in range(rc.shape[1])] + [cc[:, g] for g in range(cc.shape[1])]

    def contains(self, agent: int, value: int) -> bool:
        return bool(self._ev(self._points(np.array([agent]), np.array([value])))[0])

    def column(self, value: int) -> np.ndarray:
        col = self._columns.get(value)
        if col is None:
            if self._on_top:
                node = int(column_cofactors(self._ev, self.codes, np.array([value]))[0])
                col = self._rows.get(node)
                if col is None:
                    col = rows_of(self._ev, self.codes, node)
                    if len(self._rows) < 4096:
                        self._rows[node] = col
            else:
                agents = np.arange(self.n)
                col = self._ev(self._points(agents, np.full(self.n, value)))
            if len(self._columns) < 4096:
                self._columns[value] = col
        return col.copy()

    def winning_for_all(self, values: np.ndarray, among: np.ndarray | None = None
                        ) -> np.ndarray:
        """One BDD operation for all ``values`` at once: with V the set of their codes,

            A(l) = forall t. (V(t) -> f(l, t))

        (CUDD's fused or-forall on ~V and f), a function of the row bits alone, then evaluated
        at the rows asked for."""
        values = np.asarray(values, dtype=np.int64)
        rows = np.arange(self.n) if among is None else np.asarray(among, dtype=np.int64)
        if len(values) == 0:
            return np.ones(len(rows), dtype=bool)
        for_all = cudd.or_forall(~self._value_set(values), self.f, self._col_bits)
        if for_all == self.bdd.false or for_all == self.bdd.true:
            return np.full(len(rows), for_all == self.bdd.true)
        ev = Evaluator(self.bdd, for_all, list(self.codes.row_vars))
        rc = self.codes.row_codes[rows]
        return ev([rc[:, g] for g in range(rc.shape[1])])

    def _value_set(self, values: np.ndarray):
        """The BDD of the codes of ``values`` (over the column bits): the union of one cube per
        value (each built once), grown from the last set asked for when it is a subset (R*'s
        knowledge sets mostly grow from one layer to the next)."""
        last_values, last_set = self._last_set
        if last_values is not None and len(last_values) <= len(values) and \
                np.isin(last_values, values).all():
            new, union = values[~np.isin(values, last_values)], last_set
        else:
            new, union = values, self.bdd.false
        for v in new.tolist():
            cube = self._cubes.get(v)
            if cube is None:
                point = dict(zip(self._col_bits, self._col_code_bits[v].tolist(), strict=True))
                cube = self._cubes[v] = self.bdd.cube(point)
            union |= cube
        self._last_set = (values.copy(), union)
        return union

    def count(self) -> int:
        g = self.f & self.valid
        if g == self.bdd.false:
            return 0
        nvars = sum(v.nbits for v in list(self.codes.row_vars) + list(self.codes.col_vars))
        return int(self.bdd.count(g, nvars=nvars))

    def share_seen(self) -> np.ndarray:
        """With the target's bits on top: one cofactor per seen value, each distinct one
        evaluated at every location and weighted by how many values share it; otherwise every
        state of the seen values is evaluated."""
        n = self.n
        if self._on_top:
            node = column_cofactors(self._ev, self.codes, np.arange(n))
            uniq, counts = np.unique(node, return_counts=True)
            total = np.zeros(n)
            for u, c in zip(uniq.tolist(), counts.tolist(), strict=True):
                if u != 1:  # FALSE adds nothing
                    total += c * rows_of(self._ev, self.codes, u)
            return total / n
        out = np.zeros(n)
        step = max(1, (1 << 22) // max(1, n))
        for a0 in range(0, n, step):
            a1 = min(n, a0 + step)
            agents = np.repeat(np.arange(a0, a1), n)
            values = np.tile(np.arange(n), a1 - a0)
            out[a0:a1] = self._ev(self._points(agents, values)).reshape(a1 - a0, n).mean(axis=1)
        return out

    def to_matrix(self) -> np.ndarray:
        """W on every state, decoded (for games small enough to hold it)."""
        from synth.slugs.decode import decode_winning

        return decode_winning(self.bdd, self.f, self.codes)


def as_region(winning: WinningRegion | np.ndarray) -> WinningRegion:
    """A :class:`WinningRegion` for a region object or a dense matrix."""
    if isinstance(winning, np.ndarray):
        return DenseRegion(winning)
    return winning
