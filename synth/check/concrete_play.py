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


def concrete_plays(fine: GridMap, game: BeliefGame, solution: Solution, agent_speed: int,
                   target_speed: int, k: int, visibility: VisibilityModel | None = None,
                   plays: int = 4, steps: int = 40, seed: int = 0,
                   target_start: np.ndarray | None = None, progress=None) -> PlayReport:
    """Run ``plays`` concrete plays of ``steps`` steps from the game's initial state."""
    arena = game.arena
    s = arena.block
    free = fine.free
    block_of_free, _ = block_partition(fine, s)
    block_grid = -np.ones(free.size, dtype=np.int64)
    block_grid[fine.free_cells()] = block_of_free
    block_grid = block_grid.reshape(free.shape)
    W = solution.winning
    rng = np.random.default_rng(seed)
    report = PlayReport(plays, 0, 0)
    vis_cache: dict[tuple[int, int], np.ndarray] = {}

    def V(cell: tuple[int, int]) -> np.ndarray:
        if cell not in vis_cache:
            vis_cache[cell] = visible_from(free, cell, visibility)
        return vis_cache[cell]

    def violation(msg: str) -> None:
        report.violations += 1
        if len(report.first_violations) < 5:
            report.first_violations.append(msg)

    if target_start is None:
        target_start = np.isin(block_grid, game.target_start)
    start_cells = np.argwhere(target_start & free)
    for play in range(plays):
        A = game.init_agent
        members = arena.members[A]
        a = divmod(int(members[rng.integers(len(members))]), fine.width)
        t = tuple(int(x) for x in start_cells[rng.integers(len(start_cells))])
        if len(start_cells) == 1:
            B = np.zeros_like(free)
            B[t] = True
            w = int(game.init_values[0])
        else:
            Va = V(a)
            if Va[t]:
                B = np.zeros_like(free)
                B[t] = True
            else:
                B = target_start & free & ~Va
            T = int(block_grid[t])
            w = T if arena.vis[A, T] else int(game.init_values[-1])
        if not W[A, w]:
            violation(f"play {play}: initial abstract state not winning")
            continue
        evasive = play % 2 == 1
        for step in range(steps):
            report.steps += 1
            Va = V(a)
            # 1. the concrete target moves
            seed_t = np.zeros_like(free)
            seed_t[t] = True
            options = np.argwhere(_ball(free, seed_t, s * target_speed))
            if evasive:
                hidden = options[~Va[options[:, 0], options[:, 1]]]
                options = hidden if len(hidden) else options
            t = tuple(int(x) for x in options[rng.integers(len(options))])
            # 2. observations: concrete (exact belief) and abstract
            if Va[t]:
                B = np.zeros_like(free)
                B[t] = True
            else:
                B = _ball(free, B, s * target_speed) & ~Va
            T = int(block_grid[t])
            succ = game.env_successors(A, w)
            if arena.vis[A, T]:
                w2 = T
            else:
                beliefs = succ[succ >= game.n]
                if len(beliefs) == 0:
                    violation(f"play {play} step {step}: target hidden concretely-abstractly "
                              "inconsistent (no abstract belief successor)")
                    break
                w2 = int(beliefs[0])
            if w2 not in set(succ.tolist()):
                violation(f"play {play} step {step}: abstract successor missing")
                break
            gamma = game.gamma(w2)
            covered = gamma[block_grid[B]].all() if B.any() else True
            if not covered:
                violation(f"play {play} step {step}: concrete belief not covered by the abstract")
            # 3. the abstract strategy and its concrete copy
            moves = solution.safe_moves(A, w2)
            if len(moves) == 0:
                violation(f"play {play} step {step}: abstract state lost")
                break
            A2 = int(moves[rng.integers(len(moves))])
            seed_a = np.zeros_like(free)
            seed_a[a] = True
            reach = _ball(free, seed_a, s * agent_speed) & (block_grid == A2)
            cand = np.argwhere(reach)
            if len(cand) == 0:
                violation(f"play {play} step {step}: no concrete move into the chosen block")
                break
            a = tuple(int(x) for x in cand[rng.integers(len(cand))])
            A, w = A2, w2
            # 4. the concrete surveillance predicate at the new state
            hidden = B & ~V(a)
            hidden_blocks = len(np.unique(block_grid[hidden]))
            report.max_hidden_blocks = max(report.max_hidden_blocks, hidden_blocks)
            report.max_hidden_cells = max(report.max_hidden_cells, int(hidden.sum()))
            if hidden_blocks > k or hidden.sum() > k * s * s:
                violation(f"play {play} step {step}: {hidden_blocks} blocks / "
                          f"{int(hidden.sum())} cells hidden > k = {k}")
        if progress is not None:
            progress(play + 1, plays)
    return report
