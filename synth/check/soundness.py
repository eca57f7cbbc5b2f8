"""Soundness of the spatial abstraction (paper section VI), stated precisely and checked.

Setting.  A fine map, a block size s, speeds v_a, v_t in blocks per step, a partition Q of the
blocks into belief regions, and k.  The *abstract game* G_psi is the belief game on
``block_arena(fine, s, v_a, v_t)`` (rules in :mod:`synth.model.abstraction`).  The *concrete
game* G is the belief game on the fine map itself with the concrete speeds s*v_a and s*v_t (one
abstract step is one concrete step), the fine visibility, and the partition Q pulled back to fine
cells (a fine cell belongs to the region of its block).  On the concrete side the surveillance
predicate is

    p^psi_k(a, B)  iff  at most k blocks T contain a cell of B hidden from a,

which implies the cell-count predicate |B minus V(a)| <= k * s^2 of the concrete game.

Claim (proved in docs/semantics.md, "Soundness of the abstraction").  Relate a concrete state
(a, v) to an abstract state (A, w) when a lies in A and gamma(v) is contained in the cells of
gamma_psi(w), where a concrete "seen at t" relates to an abstract "seen at T" with t in T.  If
(A, w) wins G p_k in G_psi, every related (a, v) wins G p^psi_k in G: the concrete agent at a
copies the abstract strategy (the "for all" rule gives it a concrete move into the chosen block),
every concrete target move and observation has an abstract counterpart ("exists" rule; a pair
hidden concretely is hidden abstractly), and the abstract hidden-block count bounds the concrete
one.

:func:`check_soundness` solves both games explicitly and counts violations of the claim (over all
related pairs), and reports the conservatism: the share of concrete winning states whose
natural abstract image (its block, its block or region set) is not winning.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from synth.errors import GameError
from synth.model.abstraction import block_arena, block_partition
from synth.model.arena import Arena, grid_arena
from synth.model.game import BeliefGame, build_game
from synth.model.grid import GridMap
from synth.model.visibility import VisibilityModel
from synth.solve.explicit import solve_safety


@dataclass
class SoundnessReport:
    sound: bool
    violations: int
    checked_pairs: int
    conservatism: float
    abstract_winning: int
    concrete_winning: int
    certified: int
    seconds: float
    abstract_realizable: bool
    concrete_realizable: bool

    def to_json(self) -> dict:
        return dict(self.__dict__)


def block_predicate(game: BeliefGame, block_of_cell: np.ndarray, n_blocks: int, k: int
                    ) -> np.ndarray:
    """p^psi_k on the concrete game: at most k blocks hold a possible, hidden target cell."""
    n = game.n
    vis = game.arena.vis
    onehot = np.zeros((n, n_blocks), dtype=np.int32)
    onehot[np.arange(n), block_of_cell] = 1
    not_fully_seen = ((~vis).astype(np.int32) @ onehot) > 0  # (agent, block)
    out = np.ones((n, game.n_values), dtype=bool)  # a concrete value hides at most one block
    region_of_block = np.zeros(n_blocks, dtype=np.int64)
    region_of_block[block_of_cell] = game.regions
    bits = np.left_shift(np.uint64(1), region_of_block.astype(np.uint64))
    for i, mask in enumerate(game.beliefs):
        in_belief = (bits & mask) != 0
        out[:, n + i] = not_fully_seen[:, in_belief].sum(axis=1) <= k
    return out


def concrete_counterpart(fine: GridMap, abstract: Arena, game_psi: BeliefGame,
                         visibility: VisibilityModel | None, agent_speed: int,
                         target_speed: int) -> tuple[BeliefGame, np.ndarray]:
    """The concrete game G of the module docstring, and the block of every fine location."""
    s = abstract.block
    block_of_free, _ = block_partition(fine, s)
    arena = grid_arena(fine, agent_speed * s, target_speed * s, visibility)
    regions = game_psi.regions[block_of_free]
    start_block = game_psi.init_agent
    agent_start = int(np.flatnonzero(block_of_free == start_block)[0])
    target_cells = np.flatnonzero(np.isin(block_of_free, game_psi.target_start))
    game = build_game(arena, k=game_psi.k * s * s, agent_start=agent_start,
                      target_start=target_cells, regions=regions)
    return game, block_of_free


def check_soundness(fine: GridMap, block: int, agent_speed: int, target_speed: int, k: int,
                    agent_start: int = 0, target_start: int | list[int] = 0,
                    regions: np.ndarray | None = None,
                    visibility: VisibilityModel | None = None,
                    abstract: Arena | None = None) -> SoundnessReport:
    """Solve G p_k on the abstraction and G p^psi_k on the concrete game; compare (see module).

    ``abstract`` overrides the abstract arena (tests use it to show that a wrong abstraction is
    caught).
    """
    t0 = time.perf_counter()
    if abstract is None:
        abstract = block_arena(fine, block, agent_speed, target_speed, visibility)
    game_psi = build_game(abstract, k=k, agent_start=agent_start, target_start=target_start,
                          regions=regions)
    if game_psi.collision != "allowed":
        raise GameError("the soundness check covers the 'allowed' collision rule")
    w_psi = solve_safety(game_psi).winning
    game, block_of = concrete_counterpart(fine, abstract, game_psi, visibility, agent_speed,
                                          target_speed)
    p_conc = block_predicate(game, block_of, abstract.n, k)
    sol = solve_safety(game, safe=p_conc)
    w = sol.winning

    n, nb = game.n, abstract.n
    region_bit = np.left_shift(np.uint64(1), game.regions.astype(np.uint64))
    conc_mask = np.concatenate([region_bit, game.beliefs])  # region set of every concrete value
    # natural image of every concrete value: the block for "seen at t", the same region set else
    image = np.full(game.n_values, -1, dtype=np.int64)
    image[:n] = block_of
    for i, mask in enumerate(game.beliefs):
        image[n + i] = game_psi.value_of_mask(int(mask))
    certified = np.zeros_like(w)
    has = image >= 0
    certified[:, has] = w_psi[block_of][:, image[has]]
    violations = int((certified & ~w).sum())
    checked = int(has.sum()) * n
    # every further related pair: abstract winning beliefs cover concrete values with a subset
    for j, mask in enumerate(game_psi.beliefs):
        rows = np.flatnonzero(w_psi[:, nb + j])
        if len(rows) == 0:
            continue
        subset = (conc_mask & ~mask) == 0
        agents = np.isin(block_of, rows)
        sub = w[np.ix_(agents, subset)]
        violations += int((~sub).sum())
        checked += sub.size
    concrete_winning = int(w.sum())
    cert_win = int((certified & w).sum())
    conservatism = 1.0 - cert_win / concrete_winning if concrete_winning else 0.0
    return SoundnessReport(
        sound=violations == 0, violations=violations, checked_pairs=checked,
        conservatism=conservatism, abstract_winning=int(w_psi.sum()),
        concrete_winning=concrete_winning, certified=int(certified.sum()),
        seconds=time.perf_counter() - t0,
        abstract_realizable=all(w_psi[a, v] for a, v in game_psi.initial_states()),
        concrete_realizable=all(w[a, v] for a, v in game.initial_states()),
    )
