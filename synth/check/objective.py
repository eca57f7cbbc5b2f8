"""The objective as conjuncts, and each conjunct's label on the abstract and the concrete side.

A problem's objective (:class:`synth.compile.problem.Problem`) is a conjunction of

* ``G p_k`` (objectives ``G`` and ``G+GF``): the safety conjunct;
* ``GF p_k'`` (objectives ``GF`` and ``G+GF``): a liveness conjunct;
* ``GF agent in S_j``, one per agent goal: further liveness conjuncts.

Each conjunct has a *label*: a predicate on states.  On the abstract game G_psi it is the game's
own (``p_k`` counts hidden blocks of the belief; the goal holds on the blocks inside S_j).  On the
concrete game G of the soundness theorem (docs/semantics.md, "Spatial abstraction (paper VI) and
its soundness") it is

* for ``p_k``: p^psi_k(a, B), at most k blocks contain a cell of B hidden from a
  (:func:`block_predicate`);
* for a goal: the agent stands on a fine cell of a goal block (a cell of S_j).

:func:`solve_objective` solves a list of labelled conjuncts on a game:
W = nu Z. S & CPre(Z) when every conjunct is ``G``, else the GR(1) fixpoint with the ``GF``
labels as goals and the conjunction of the ``G`` labels as S (:mod:`synth.solve.explicit`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synth.compile.problem import Problem
from synth.model.game import BeliefGame, hidden_unit_counts
from synth.solve.explicit import Solution, solve_gr1, solve_safety


@dataclass(frozen=True)
class Conjunct:
    """One conjunct of the objective: ``kind`` ``"G"`` or ``"GF"``, and either a surveillance
    bound ``k`` (the label p_k) or the index ``goal`` of an agent goal."""

    kind: str
    name: str
    k: int | None = None
    goal: int | None = None


def conjuncts(problem: Problem) -> list[Conjunct]:
    """The conjuncts of the problem's objective, in the order of the spec's GR(1) goals."""
    out: list[Conjunct] = []
    if problem.objective in ("G", "G+GF"):
        out.append(Conjunct("G", f"G p_{problem.k}", k=problem.k))
    if problem.objective in ("GF", "G+GF"):
        assert problem.k_live is not None
        out.append(Conjunct("GF", f"GF p_{problem.k_live}", k=problem.k_live))
    for j, g in enumerate(problem.goals):
        out.append(Conjunct("GF", f"GF agent in {g.text}", goal=j))
    return out


def objective_name(parts: list[Conjunct]) -> str:
    return " & ".join(c.name for c in parts)


def abstract_label(problem: Problem, c: Conjunct) -> np.ndarray:
    """The conjunct's label on the problem's own game, an (n, n_values) boolean matrix."""
    game = problem.game
    if c.k is not None:
        return game.p(c.k)
    assert c.goal is not None
    return np.repeat(problem.goals[c.goal].mask[:, None], game.n_values, axis=1)


def block_predicate(game: BeliefGame, block_of_cell: np.ndarray, k: int) -> np.ndarray:
    """p^psi_k on a concrete game: at most k blocks hold a possible, hidden target cell.

    ``block_of_cell[l]`` is the block (or unit: the spec's ``belief unit``) of the concrete
    location l; beliefs are sets of regions (any partition, not necessarily of whole blocks).
    A concrete value "seen at c" hides at most one block, and k >= 1.  The counts are
    :func:`~synth.model.game.hidden_unit_counts`, the same function the abstract game's label
    is computed with."""
    n = game.n
    out = np.ones((n, game.n_values), dtype=bool)
    counts = hidden_unit_counts(game.arena.vis, game.regions, game.n_regions, game.beliefs,
                                block_of_cell)
    out[:, n:] = counts <= k
    return out


def unit_of(problem: Problem, block_of: np.ndarray) -> np.ndarray:
    """The unit k counts (the spec's ``belief unit``; default the abstraction's blocks) of every
    concrete location whose block is ``block_of[l]``."""
    units = problem.game.units
    return block_of if units is None else units[block_of]


def concrete_label(problem: Problem, c: Conjunct, game: BeliefGame, block_of: np.ndarray
                   ) -> np.ndarray:
    """The conjunct's label on the concrete game ``game`` whose location l lies in block
    ``block_of[l]`` of the problem's abstraction."""
    if c.k is not None:
        return block_predicate(game, unit_of(problem, block_of), c.k)
    assert c.goal is not None
    mask = problem.goals[c.goal].mask[block_of]
    return np.repeat(mask[:, None], game.n_values, axis=1)


def solve_objective(game: BeliefGame, parts: list[tuple[str, np.ndarray]]) -> Solution:
    """W of the conjunction of labelled conjuncts ``(kind, label)`` on ``game``."""
    safety = [m for kind, m in parts if kind == "G"]
    goals = [m for kind, m in parts if kind == "GF"]
    safe = np.logical_and.reduce(safety) if safety else None
    if not goals:
        return solve_safety(game, safe=safe)
    return solve_gr1(game, goals, safe=safe, objective="GR1")
