"""The belief game IR against the exact-belief reference game, and the IR's invariants."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from oracles.exact import build_exact_game, exact_buchi, exact_safety, ir_value_set
from support import random_grid

from synth.model.arena import grid_arena
from synth.model.game import block_regions, build_game
from synth.model.serialize import load_game, save_game
from synth.solve.explicit import solve

seeds = st.integers(0, 100_000)
small = st.integers(2, 4)
speeds = st.integers(1, 2)
ks = st.integers(1, 3)


def make(seed, h, w, va, vt, k, regions=None, collision="allowed"):
    grid = random_grid(seed, h, w, density=0.3)
    arena = grid_arena(grid, va, vt)
    if regions == "finest":
        regions = np.arange(arena.n)
    elif regions is not None:
        regions = np.asarray(regions)[: arena.n] % max(1, arena.n)
    game = build_game(arena, k=k, agent_start=0, target_start=arena.n - 1, regions=regions,
                      collision=collision)
    return arena, game


def exact_index(egame):
    return {(a, b) for (a, b) in egame.states()}


@given(seeds, small, small, speeds, speeds, ks, st.sampled_from(["allowed", "forbidden"]))
def test_finest_partition_equals_exact_beliefs(seed, h, w, va, vt, k, collision):
    """With one region per cell, alpha and gamma are identities: the IR is the exact game."""
    arena, game = make(seed, h, w, va, vt, k, "finest", collision)
    egame = build_exact_game(arena, k, collision)
    eset = {b for b in egame.beliefs if len(b) > 0}
    irset = {ir_value_set(game, v) for v in range(game.n_values)}
    assert irset == eset  # the same beliefs arise (singletons are the concrete values)
    for objective, ew in (("G", exact_safety(egame)), ("GF", exact_buchi(egame))):
        sol = solve(game, objective)
        for a in range(game.n):
            for v in range(game.n_values):
                assert sol.winning[a, v] == ((a, ir_value_set(game, v)) in ew), (objective, a, v)


@given(seeds, small, small, speeds, speeds, ks, st.lists(st.integers(0, 3), min_size=16,
                                                         max_size=16))
def test_abstract_win_implies_exact_win(seed, h, w, va, vt, k, labels):
    """Coarser partitions over-approximate the belief: an abstract win is an exact win."""
    arena, game = make(seed, h, w, va, vt, k, labels)
    egame = build_exact_game(arena, k)
    ew = exact_safety(egame)
    sol = solve(game, "G")
    for a in range(game.n):
        for c in range(game.n):
            if sol.winning[a, c]:
                assert (a, frozenset([c])) in ew
    for b in egame.beliefs:
        mask = 0
        for cell in b:
            mask |= 1 << int(game.regions[cell])
        v = game.value_of_mask(mask)
        if v < 0:
            continue
        for a in range(game.n):
            if sol.winning[a, v]:
                assert (a, b) in ew


def _check_closed(game, W):
    for a in range(game.n):
        succ_a = game.agent_successors(a)
        for v in range(game.n_values):
            if W[a, v]:
                for v2 in game.env_successors(a, v):
                    assert W[succ_a, v2].any(), (a, v, v2)


@given(seeds, st.integers(2, 6), st.integers(2, 6), speeds, speeds, ks,
       st.sampled_from(["one", "grid"]))
def test_winning_region_is_closed_and_safe(seed, h, w, va, vt, k, part):
    grid = random_grid(seed, h, w)
    arena = grid_arena(grid, va, vt)
    regions = None if part == "one" else block_regions(arena, 2, 2)
    game = build_game(arena, k=k, agent_start=0, target_start=list(range(arena.n)),
                      regions=regions)
    for objective in ("G", "GF", "G+GF"):
        sol = solve(game, objective, k_live=k)
        if objective != "GF":
            assert not (sol.winning & ~game.safe).any()
        _check_closed(game, sol.winning)


@given(seeds, st.integers(2, 6), st.integers(2, 6), speeds, speeds, st.booleans())
def test_environment_successors_follow_the_observation_rule(seed, h, w, va, vt, csr):
    """Both roads to a state's successors (the CSR arrays of all states, and one state computed
    alone, as large games do) follow the rule and agree."""
    grid = random_grid(seed, h, w)
    arena = grid_arena(grid, va, vt)
    game = build_game(arena, k=1, agent_start=0, target_start=0, regions=block_regions(arena, 2, 2))
    alone = build_game(arena, k=1, agent_start=0, target_start=0,
                       regions=block_regions(arena, 2, 2))
    if csr:
        assert len(game.env_ptr) == game.n_states + 1  # build the CSR first
    tm = arena.target_moves
    for v in range(game.n_values):  # every location's belief successor at once
        want = [int(x[-1]) if len(x) and x[-1] >= game.n else -1
                for x in (game.env_successors(a, v) for a in range(game.n))]
        assert alone.belief_successors(v).tolist() == want
    for a in range(game.n):
        for v in range(game.n_values):
            succ = game.env_successors(a, v)
            assert np.array_equal(succ, alone.env_successors(a, v))
            T = (game.gamma(v).astype(int) @ tm.toarray()) > 0
            assert np.all(np.diff(succ) > 0)
            concrete = succ[succ < game.n]
            assert set(concrete.tolist()) == set(np.flatnonzero(T & arena.vis[a]).tolist())
            hidden = T & ~arena.vis[a]
            beliefs = succ[succ >= game.n]
            assert len(beliefs) == int(hidden.any())
            if hidden.any():
                assert set(game.belief_regions(int(beliefs[0]))) == set(
                    game.regions[hidden].tolist())
    assert "env_ptr" not in alone.__dict__  # a single state never builds the arrays of all


def test_p_k_counts_hidden_cells():
    grid = random_grid(3, 6, 6)
    arena = grid_arena(grid, 1, 1)
    game = build_game(arena, k=2, agent_start=0, target_start=0, regions=block_regions(arena, 2, 2))
    for v in range(game.n, game.n_values):
        g = game.gamma(v)
        hidden = (g[None, :] & ~arena.vis).sum(axis=1)
        assert np.array_equal(game.hidden[:, v], hidden)
        assert np.array_equal(game.p(2)[:, v], hidden <= 2)


def test_initial_observation_of_a_target_set():
    grid = random_grid(11, 6, 6)
    arena = grid_arena(grid, 1, 1)
    everywhere = list(range(arena.n))
    game = build_game(arena, k=1, agent_start=0, target_start=everywhere)
    seen = set(np.flatnonzero(arena.vis[0]).tolist())
    concrete = {int(v) for v in game.init_values if v < game.n}
    assert concrete == seen
    assert (len(game.init_values) - len(concrete)) == int(len(seen) < arena.n)


def test_serialisation_round_trip(tmp_path):
    grid = random_grid(2, 7, 7)
    arena = grid_arena(grid, 2, 1)
    game = build_game(arena, k=1, agent_start=1, target_start=[0, 2],
                      regions=block_regions(arena, 2, 3), collision="forbidden")
    save_game(game, tmp_path / "g.npz")
    back = load_game(tmp_path / "g.npz")
    for field in ("regions", "beliefs", "env_ptr", "env_succ", "hidden", "init_values"):
        assert np.array_equal(getattr(game, field), getattr(back, field)), field
    assert np.array_equal(game.arena.vis, back.arena.vis)
    assert (game.arena.agent_moves != back.arena.agent_moves).nnz == 0
    assert back.k == 1 and back.collision == "forbidden" and back.init_agent == 1
    assert np.array_equal(solve(game).winning, solve(back).winning)


def test_arena_cache_round_trip(tmp_path, monkeypatch):
    from synth.model.abstraction import block_arena
    from synth.model.cache import cached_arena

    monkeypatch.setenv("SYNTH_CACHE", str(tmp_path))
    grid = random_grid(9, 8, 8)
    calls = []

    def build():
        calls.append(1)
        return block_arena(grid, 2, 1, 1)

    name = f"{grid.name}/2"
    a = cached_arena(grid, build, "block", 2, 1, 1, name=name)
    b = cached_arena(grid, build, "block", 2, 1, 1, name=name)
    assert len(calls) == 1 and b.name == a.name == name and b.block == 2
    assert np.array_equal(a.vis, b.vis) and (a.agent_moves != b.agent_moves).nnz == 0
    assert all(np.array_equal(x, y) for x, y in zip(a.members, b.members, strict=True))
    assert cached_arena(grid, build, "block", 2, 1, 1, name="other").name == "other"
    entry = next(tmp_path.glob("arena-*.npz"))
    good = entry.read_bytes()
    for damaged in (b"damaged", good[: len(good) // 2], b""):  # not a zip, truncated, empty
        entry.write_bytes(damaged)
        before = len(calls)
        cached_arena(grid, build, "block", 2, 1, 1, name=name)
        assert len(calls) == before + 1  # a damaged entry is rebuilt
    # an entry that loads but was built for another map (copied under this key) is rebuilt
    other = random_grid(10, 8, 8)
    cached_arena(other, lambda: block_arena(other, 2, 1, 1), "block", 2, 1, 1, name="o")
    foreign = [e for e in tmp_path.glob("arena-*.npz") if e != entry][0]
    entry.write_bytes(foreign.read_bytes())
    before = len(calls)
    got = cached_arena(grid, build, "block", 2, 1, 1, name=name)
    assert len(calls) == before + 1 and sum(len(m) for m in got.members) == grid.n_free
    monkeypatch.setenv("SYNTH_CACHE", "off")
    before = len(calls)
    cached_arena(grid, build, "block", 2, 1, 1, name=name)
    assert len(calls) == before + 1


def test_arena_cache_key_holds_the_code_and_tcod_versions(monkeypatch):
    import synth.model.cache as cache

    grid = random_grid(9, 8, 8)
    key = cache.arena_key(grid, "block", 2)
    for attr in ("ARENA_VERSION", "VISIBILITY_VERSION", "TCOD_VERSION"):
        old = getattr(cache, attr)
        monkeypatch.setattr(cache, attr, old + 1 if isinstance(old, int) else old + "x")
        assert cache.arena_key(grid, "block", 2) != key, attr
        monkeypatch.setattr(cache, attr, old)
