"""Tiny games whose answers are checked by hand (the reasoning is in each docstring)."""

from __future__ import annotations

import numpy as np
from support import MAPS

from synth.model.arena import grid_arena
from synth.model.game import build_game
from synth.model.grid import load_map
from synth.model.visibility import VisibilityModel
from synth.solve.explicit import solve

LOS = VisibilityModel("los")


def ring_game(k: int, agent=(0, 0), target=(4, 4), speed=1):
    grid = load_map(MAPS / "tiny_ring.txt")
    arena = grid_arena(grid, speed, speed, LOS)
    return arena, build_game(arena, k=k, agent_start=arena.location_of(*agent),
                             target_start=arena.location_of(*target))


def test_open_room_is_all_winning():
    """Every cell of a convex room sees every cell: no belief arises, p_k always holds."""
    grid = load_map(MAPS / "tiny_room.txt")
    arena = grid_arena(grid, 1, 1)
    game = build_game(arena, k=1, agent_start=0, target_start=list(range(arena.n)))
    assert len(game.beliefs) == 0
    sol = solve(game, "G")
    assert sol.winning.all() and sol.realizable


def test_ring_hidden_counts_by_hand():
    """Ring of 16 cells around a 3x3 pillar, exact line of sight: a corner sees its row and its
    column (9 cells, 7 hidden); a side's middle cell sees only its own side (5 cells, 11 hidden)."""
    arena, game = ring_game(k=1)
    counts = arena.vis.sum(axis=1)
    assert counts[arena.location_of(0, 0)] == 9
    assert counts[arena.location_of(0, 2)] == 5
    # (4,3) sees row 4 and, through the lattice corner (4,4), the cell (3,4): 5 + 1
    assert counts[arena.location_of(4, 3)] == 6
    assert arena.n == 16


def test_ring_target_can_always_hide():
    """Agent at (0,0), target at (4,4) behind the pillar, both speed 1, k = 1: the target's first
    move goes to a cell hidden from (0,0); the belief then covers >= 7 hidden cells:
    unrealizable."""
    _, game = ring_game(k=1)
    sol = solve(game, "G")
    assert not sol.realizable


def test_ring_shadowing_from_the_same_cell_wins():
    """Starting on the target's cell, the agent sees every target move (adjacent cells are visible)
    and steps onto it: G p_1 holds forever."""
    _, game = ring_game(k=1, agent=(0, 0), target=(0, 0))
    assert solve(game, "G").realizable


def test_ring_k_threshold():
    """From corner (0,0) at most 7 cells are hidden, so for k >= 7 the agent may stay there forever;
    every cell hides >= 7, so for k <= 6 any belief is unsafe and the verdict of the hiding game
    flips exactly between k = 6 and k = 7."""
    verdicts = {k: solve(ring_game(k=k)[1], "G").realizable for k in range(1, 12)}
    assert verdicts == {k: k >= 7 for k in range(1, 12)}


def test_ring_counter_play_forces_a_violation():
    """The target's counter-play from the losing start ends in a state violating p_1."""
    _, game = ring_game(k=1)
    sol = solve(game, "G")
    a, v = game.initial_states()[0]
    path = sol.counter_play(a, v)
    assert len(path) >= 2
    assert not game.safe[path[-1]]
    assert all(game.safe[s] for s in path[:-1])


def test_corridor_pocket():
    """Corridor with a two-cell pocket below its middle; agent speed 2, target speed 1.  Standing on
    the pocket's mouth (1,3) the agent sees the whole corridor and the pocket: it can shadow the
    target anywhere, so G p_1 is realizable from there with the target anywhere."""
    grid = load_map(MAPS / "tiny_corridor.txt")
    arena = grid_arena(grid, 2, 1, LOS)
    mouth = arena.location_of(1, 3)
    assert arena.vis[mouth].all()
    game = build_game(arena, k=1, agent_start=mouth, target_start=list(range(arena.n)))
    sol = solve(game, "G")
    assert sol.realizable
    assert np.array_equal(game.init_values, np.arange(arena.n))  # every start is seen at once
