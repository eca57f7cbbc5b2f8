"""Soundness at scale: concrete plays on the fine map driven by the abstract strategy.

Solving the concrete game explicitly (:func:`synth.check.soundness.check_soundness`) is feasible
only for small fine maps (it has (fine cells)^2 states).  For the case study's 128 x 128 arena we
check the same claim along plays instead: a concrete target moves on the fine map (random or
evasive, up to s * v_t cells per step), the concrete agent tracks its exact belief B (a set of fine
cells), and copies the abstract strategy: the abstract agent picks a block A' with (A', w') in W,
the concrete agent walks to a cell of A' within s * v_a steps.  Every step checks

* the simulation relation: B is contained in gamma_psi(w) (the abstract knowledge covers the
  concrete one), and a concrete move into A' exists (the "for all" rule);
* the concrete surveillance predicate p^psi_k(a, B): at most k blocks hold a possible, hidden
  target cell, and its consequence |B minus V(a)| <= k * s^2.

Any failure is counted as a violation with the step where it happened.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from synth.model.abstraction import block_partition
from synth.model.game import BeliefGame
from synth.model.grid import GridMap
from synth.model.visibility import VisibilityModel, visible_from
from synth.solve.explicit import Solution

CROSS = ndimage.generate_binary_structure(2, 1)


@dataclass
class PlayReport:
    plays: int
    steps: int
    violations: int
    first_violations: list[str] = field(default_factory=list)
    max_hidden_blocks: int = 0
    max_hidden_cells: int = 0

    @property
    def sound(self) -> bool:
        return self.violations == 0

    def to_json(self) -> dict:
        return {"plays": self.plays, "steps": self.steps, "violations": self.violations,
                "sound": self.sound, "first_violations": self.first_violations,
                "max_hidden_blocks": self.max_hidden_blocks,
                "max_hidden_cells": self.max_hidden_cells}


def _ball(free: np.ndarray, seed: np.ndarray, radius: int) -> np.ndarray:
    return ndimage.binary_dilation(seed, CROSS, iterations=radius, mask=free) | seed


class _Fine:
    """The fine map as the plays see it: free cells, the block of every cell (-1 off free
    cells), and fields of view computed once per cell."""

    def __init__(self, fine: GridMap, block: int, visibility: VisibilityModel | None) -> None:
        self.free = fine.free
        self.width = fine.width
        self.visibility = visibility
        block_of_free, _ = block_partition(fine, block)
        grid = -np.ones(self.free.size, dtype=np.int64)
        grid[fine.free_cells()] = block_of_free
        self.block_of = grid.reshape(self.free.shape)
        self._views: dict[tuple[int, int], np.ndarray] = {}

    def V(self, cell: tuple[int, int]) -> np.ndarray:
        if cell not in self._views:
            self._views[cell] = visible_from(self.free, cell, self.visibility)
        return self._views[cell]

    def singleton(self, cell: tuple[int, int]) -> np.ndarray:
        out = np.zeros_like(self.free)
        out[cell] = True
        return out


def _pick(rng: np.random.Generator, cells: np.ndarray) -> tuple[int, int]:
    return tuple(int(x) for x in cells[rng.integers(len(cells))])  # type: ignore[return-value]


def _initial_state(fm: _Fine, game: BeliefGame, start_cells: np.ndarray, target_start,
                   rng: np.random.Generator):
    """A concrete start (agent cell a in the start block, target cell t in the start set), the
    agent's exact belief B, and the related abstract state (A, w)."""
    A = game.init_agent
    members = game.arena.members[A]
    a = divmod(int(members[rng.integers(len(members))]), fm.width)
    t = _pick(rng, start_cells)
    if len(start_cells) == 1:
        return a, t, fm.singleton(t), A, int(game.init_values[0])
    Va = fm.V(a)
    B = fm.singleton(t) if Va[t] else target_start & fm.free & ~Va
    T = int(fm.block_of[t])
    w = T if game.arena.vis[A, T] else int(game.init_values[-1])
    return a, t, B, A, w


def _target_move(fm: _Fine, t: tuple[int, int], Va: np.ndarray, reach: int, evasive: bool,
                 rng: np.random.Generator) -> tuple[int, int]:
    """The concrete target's move: any cell within ``reach`` steps (an evasive target prefers
    the cells hidden from the agent)."""
    options = np.argwhere(_ball(fm.free, fm.singleton(t), reach))
    if evasive:
        hidden = options[~Va[options[:, 0], options[:, 1]]]
        options = hidden if len(hidden) else options
    return _pick(rng, options)


def _abstract_observation(game: BeliefGame, A: int, w: int, T: int) -> tuple[int | None, str]:
    """The abstract successor value matching the concrete observation of a target now in block
    T: "seen at T" if vis_psi(A, T), else the belief successor; ``(None, why)`` if it is
    missing (a broken simulation)."""
    succ = game.env_successors(A, w)
    if game.arena.vis[A, T]:
        w2 = T
    else:
        beliefs = succ[succ >= game.n]
        if len(beliefs) == 0:
            return None, ("target hidden concretely-abstractly inconsistent (no abstract "
                          "belief successor)")
        w2 = int(beliefs[0])
    if w2 not in set(succ.tolist()):
        return None, "abstract successor missing"
    return w2, ""


def _agent_move(fm: _Fine, solution: Solution, a: tuple[int, int], A: int, w2: int, reach: int,
                rng: np.random.Generator) -> tuple[tuple[int, int] | None, int, str]:
    """The abstract strategy picks a block A' keeping (A', w') in W; the concrete agent walks to
    a cell of A' within ``reach`` steps (the "for all" rule promises one)."""
    moves = solution.safe_moves(A, w2)
    if len(moves) == 0:
        return None, A, "abstract state lost"
    A2 = int(moves[rng.integers(len(moves))])
    cand = np.argwhere(_ball(fm.free, fm.singleton(a), reach) & (fm.block_of == A2))
    if len(cand) == 0:
        return None, A2, "no concrete move into the chosen block"
    return _pick(rng, cand), A2, ""


def concrete_plays(fine: GridMap, game: BeliefGame, solution: Solution, agent_speed: int,
                   target_speed: int, k: int, visibility: VisibilityModel | None = None,
                   plays: int = 4, steps: int = 40, seed: int = 0,
                   target_start: np.ndarray | None = None, progress=None) -> PlayReport:
    """Run ``plays`` concrete plays of ``steps`` steps from the game's initial state (odd plays
    with an evasive target); every step checks the relation and p^psi_k (module docstring)."""
    s = game.arena.block
    fm = _Fine(fine, s, visibility)
    W = solution.winning
    rng = np.random.default_rng(seed)
    report = PlayReport(plays, 0, 0)

    def violation(msg: str) -> None:
        report.violations += 1
        if len(report.first_violations) < 5:
            report.first_violations.append(msg)

    if target_start is None:
        target_start = np.isin(fm.block_of, game.target_start)
    start_cells = np.argwhere(target_start & fm.free)
    for play in range(plays):
        a, t, B, A, w = _initial_state(fm, game, start_cells, target_start, rng)
        if not W[A, w]:
            violation(f"play {play}: initial abstract state not winning")
            continue
        evasive = play % 2 == 1
        for step in range(steps):
            report.steps += 1
            Va = fm.V(a)
            t = _target_move(fm, t, Va, s * target_speed, evasive, rng)
            B = fm.singleton(t) if Va[t] else _ball(fm.free, B, s * target_speed) & ~Va
            w2, why = _abstract_observation(game, A, w, int(fm.block_of[t]))
            if w2 is None:
                violation(f"play {play} step {step}: {why}")
                break
            gamma = game.gamma(w2)
            if B.any() and not gamma[fm.block_of[B]].all():
                violation(f"play {play} step {step}: concrete belief not covered by the abstract")
            a2, A2, why = _agent_move(fm, solution, a, A, w2, s * agent_speed, rng)
            if a2 is None:
                violation(f"play {play} step {step}: {why}")
                break
            a, A, w = a2, A2, w2
            # the concrete surveillance predicate at the new state
            hidden = B & ~fm.V(a)
            hidden_blocks = len(np.unique(fm.block_of[hidden]))
            report.max_hidden_blocks = max(report.max_hidden_blocks, hidden_blocks)
            report.max_hidden_cells = max(report.max_hidden_cells, int(hidden.sum()))
            if hidden_blocks > k or hidden.sum() > k * s * s:
                violation(f"play {play} step {step}: {hidden_blocks} blocks / "
                          f"{int(hidden.sum())} cells hidden > k = {k}")
        if progress is not None:
            progress(play + 1, plays)
    return report
