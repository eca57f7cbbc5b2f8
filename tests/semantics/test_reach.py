"""R*: witness paths keep every visited state in W against every target behaviour."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from support import random_grid

from synth.model.arena import grid_arena
from synth.model.game import block_regions, build_game
from synth.region.reach import env_image, maximal_reach_set
from synth.solve.explicit import solve


def follow(game, W, start, value, path):
    """All knowledge values possible along ``path`` (not reacting); True iff all states in W."""
    K = np.array([value])
    here = start
    for nxt in path:
        assert nxt in set(game.agent_successors(here).tolist()), "illegal witness step"
        K = env_image(game, np.array([here]), K)
        if not W[nxt, K].all():
            return False
        here = nxt
    return True


@settings(max_examples=15)
@given(st.integers(0, 10_000), st.integers(3, 6), st.integers(3, 6), st.integers(1, 3),
       st.integers(1, 2), st.sampled_from(["paper", "path"]))
def test_witness_paths_stay_in_w(seed, h, w, va, k, mode):
    grid = random_grid(seed, h, w)
    arena = grid_arena(grid, va, 1)
    game = build_game(arena, k=k, agent_start=0, target_start=0,
                      regions=block_regions(arena, 2, 2))
    W = solve(game).winning
    rng = np.random.default_rng(seed)
    states = np.argwhere(W)
    picks = rng.choice(len(states), size=min(5, len(states)), replace=False)
    for i in picks if len(states) else []:
        a, v = map(int, states[i])
        R = maximal_reach_set(game, W, a, v, mode=mode)
        for j, layer in enumerate(R.layers, start=1):
            for loc in layer.tolist():
                path = R.path_to(loc, layer=j)
                assert len(path) == j and path[-1] == loc
                assert follow(game, W, a, v, path)


@given(st.integers(0, 10_000), st.integers(3, 6), st.integers(3, 6), st.integers(1, 3))
def test_path_mode_is_tighter_layer_by_layer(seed, h, w, va):
    grid = random_grid(seed, h, w)
    arena = grid_arena(grid, va, 1)
    game = build_game(arena, k=1, agent_start=0, target_start=0)
    W = solve(game).winning
    for a, v in np.argwhere(W)[:5]:
        P = maximal_reach_set(game, W, int(a), int(v), mode="paper")
        Q = maximal_reach_set(game, W, int(a), int(v), mode="path")
        for x, y in zip(P.layers, Q.layers, strict=False):
            assert set(x.tolist()) <= set(y.tolist())


def test_open_room_reaches_everything_in_one_layer():
    from synth.model.grid import parse_ascii

    grid = parse_ascii("....\n....\n....\n")
    arena = grid_arena(grid, 5, 1)
    game = build_game(arena, k=1, agent_start=0, target_start=5)
    W = solve(game).winning
    R = maximal_reach_set(game, W, 0, 5)
    assert set(R.layers[0].tolist()) == set(range(arena.n))
    assert R.path_to(11) == [11]


@given(st.integers(0, 10_000), st.integers(2, 6), st.integers(2, 6), st.integers(1, 2),
       st.integers(1, 4))
def test_env_image_from_the_rule_equals_the_csr(seed, h, w, vt, regions):
    """Large games never build the CSR of all states: R* then takes the successors straight
    from the observation rule, which must give the same sets."""
    grid = random_grid(seed, h, w)
    arena = grid_arena(grid, 1, vt)
    parts = block_regions(arena, regions, 1)
    lazy = build_game(arena, k=1, agent_start=0, target_start=0, regions=parts)
    full = build_game(arena, k=1, agent_start=0, target_start=0, regions=parts)
    assert len(full.env_ptr) == full.n_states + 1
    rng = np.random.default_rng(seed)
    for _ in range(10):
        agents = rng.choice(lazy.n, size=int(rng.integers(1, lazy.n + 1)), replace=False)
        values = rng.choice(lazy.n_values, size=int(rng.integers(1, lazy.n_values + 1)),
                            replace=False)
        assert np.array_equal(env_image(lazy, agents, values), env_image(full, agents, values))
    assert "env_ptr" not in lazy.__dict__


@settings(max_examples=15)
@given(st.integers(0, 10_000), st.integers(3, 6), st.integers(3, 6), st.integers(1, 3),
       st.integers(1, 2), st.integers(1, 4))
def test_layers_and_parents_follow_the_recursion(seed, h, w, va, vt, regions):
    """The paper-mode layers, knowledge sets and parents equal the recursion of the module
    docstring written out with Python sets, one state at a time (the parent of l' being the
    smallest l of R^(j-1) with a move to l')."""
    grid = random_grid(seed, h, w)
    arena = grid_arena(grid, va, vt)
    game = build_game(arena, k=1, agent_start=0, target_start=0,
                      regions=block_regions(arena, regions, 1))
    W = solve(game).winning
    rng = np.random.default_rng(seed)
    states = np.argwhere(W)
    for i in rng.choice(len(states), size=min(4, len(states)), replace=False):
        a, v = map(int, states[i])
        got = maximal_reach_set(game, W, a, v)
        R, S = [a], {v}
        depth = game.n + 1  # the layers R^1 .. R^(n+1) at most
        for j in range(1, game.n + 2):
            S_next = {int(x) for here in R for s in S for x in game.env_successors(here, s)}
            parent = {}
            for here in R:  # ascending
                for there in game.agent_successors(here).tolist():
                    if there not in parent and all(W[there, s] for s in S_next):
                        parent[there] = here
            R_next = sorted(parent)
            if not R_next or (j > 1 and R_next == R and S_next == S):
                depth = j - 1
                break
            assert got.layers[j - 1].tolist() == R_next
            assert got.knowledge[j - 1].tolist() == sorted(S_next)
            assert got.parent[j] == parent
            R, S = R_next, S_next
        assert got.depth == depth
