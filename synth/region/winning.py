"""The winning region W as an object that answers the queries the rest of the toolkit needs.

A state is (l, v): the agent's location l and the target knowledge v (a value of the IR,
:mod:`synth.model.game`).  W is read as the explicit solver defines it (W & S on valid encodings,
docs/semantics-compile.md).  Every consumer (R*, the planner's guard, the simulation, the
pictures) asks through :class:`WinningRegion`, so W may be a dense matrix (small games, the
explicit solver) or a BDD (large games, the symbolic backends) without the consumer knowing:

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


def as_region(winning: WinningRegion | np.ndarray) -> WinningRegion:
    """A :class:`WinningRegion` for a region object or a dense matrix."""
    if isinstance(winning, np.ndarray):
        return DenseRegion(winning)
    return winning
