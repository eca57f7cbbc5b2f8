"""The block abstraction of paper section VI against a brute-force reading of its rules."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from support import random_grid

from synth.model.abstraction import block_arena, block_partition
from synth.model.moves import reach_within
from synth.model.visibility import visibility_table


@given(st.integers(0, 10_000), st.integers(3, 10), st.integers(3, 10), st.integers(1, 3),
       st.integers(1, 2), st.integers(1, 2))
def test_block_rules_by_brute_force(seed, h, w, block, va, vt):
    grid = random_grid(seed, h, w, density=0.3)
    arena = block_arena(grid, block, va, vt)
    block_of, coords = block_partition(grid, block)
    fine_a = reach_within(grid.free, va * block).toarray()
    fine_t = reach_within(grid.free, vt * block).toarray()
    vis = visibility_table(grid.free).matrix()
    nb = len(coords)
    members = [np.flatnonzero(block_of == b) for b in range(nb)]
    for A in range(nb):
        for B in range(nb):
            mA, mB = members[A], members[B]
            agent = all(fine_a[a, mB].any() for a in mA)  # for all a in A, some move into B
            target = any(fine_t[t, mB].any() for t in mA)  # some t in A moves into B
            seen = vis[np.ix_(mA, mB)].all()  # every pair visible
            assert arena.agent_moves[A, B] == agent
            assert arena.target_moves[A, B] == target
            assert arena.vis[A, B] == seen
    # members are the free cells of each block, in flat fine indices
    cells = grid.free_cells()
    for b in range(nb):
        assert sorted(arena.members[b].tolist()) == sorted(cells[members[b]].tolist())


def test_block_one_is_the_concrete_arena():
    from synth.model.arena import grid_arena

    grid = random_grid(4, 6, 7)
    a1, a0 = block_arena(grid, 1, 2, 1), grid_arena(grid, 2, 1)
    assert (a1.agent_moves != a0.agent_moves).nnz == 0
    assert (a1.target_moves != a0.target_moves).nnz == 0
    assert np.array_equal(a1.vis, a0.vis)


def test_parallel_block_visibility_is_identical(monkeypatch):
    from synth.model.generators import city_map

    grid = city_map(32, seed=2)
    monkeypatch.setenv("SYNTH_WORKERS", "1")
    one = block_arena(grid, 2, 1, 1)
    monkeypatch.setenv("SYNTH_WORKERS", "2")
    two = block_arena(grid, 2, 1, 1)
    assert one.n >= 64 and np.array_equal(one.vis, two.vis)


@given(st.integers(0, 10_000), st.integers(3, 22), st.integers(3, 22), st.integers(2, 5),
       st.floats(0.0, 0.45))
def test_block_visibility_on_shrinking_windows_equals_every_cells_whole_view(seed, h, w, s,
                                                                           density):
    """vis_psi by "for all pairs", computed with each block's views after the first on the
    window of what the intersection still holds, equals the intersection of every cell's
    view of the whole map (the definition)."""
    from synth.model.abstraction import partition_visibility, uniform_partition
    from synth.model.visibility import visible_from

    grid = random_grid(seed, h, w, density)
    part = uniform_partition(grid, s)
    got = partition_visibility(grid, part.block_of_free, part.n, None, "all")
    cells = grid.free_cells()
    nb = part.n
    want = np.zeros((nb, nb), dtype=bool)
    for b in range(nb):
        mine = cells[part.block_of_free == b]
        acc = np.ones(grid.free.shape, dtype=bool)
        for x in mine:
            acc &= visible_from(grid.free, divmod(int(x), grid.width))
        seen = acc.ravel()[cells]
        for t in range(nb):
            want[b, t] = bool(seen[part.block_of_free == t].all())
    want &= want.T
    assert (got == want).all()
