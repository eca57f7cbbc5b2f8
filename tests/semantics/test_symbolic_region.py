"""W kept as a BDD (synth.region.winning.SymbolicRegion, the native backend's) answers every query
exactly as the explicit solver's matrix does, on random maps and specs; and the strategy W alone
determines (synth.solve.strategy.RegionSolution) moves exactly where the explicit one may."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import random_grid

import synth.solve.backends as backends
from synth.compile import parse_spec
from synth.compile.problem import build_problem
from synth.model.grid import save_ascii
from synth.region.reach import maximal_reach_set
from synth.region.winning import DenseRegion, SymbolicRegion
from synth.solve.slugs_backend import NATIVE_BINARY

pytestmark = pytest.mark.skipif(not NATIVE_BINARY.exists(), reason="native solver not built")


@settings(max_examples=12)
@given(st.integers(0, 10_000), st.integers(3, 6), st.integers(3, 6), st.integers(1, 2),
       st.sampled_from(["one", "grid 2 x 2"]), st.sampled_from(["G", "GF"]),
       st.sampled_from(["allowed", "forbidden"]))
def test_symbolic_queries_equal_the_explicit_matrix(seed, h, w, va, partition, objective,
                                                    collision):
    grid = random_grid(seed, h, w)
    free = np.argwhere(grid.free)
    rng = np.random.default_rng(seed)
    a = free[rng.integers(len(free))]
    req = "always belief <= 1" if objective == "G" else "always eventually belief <= 1"
    text = (f'map "m.txt"\nagent speed {va} start ({a[0]}, {a[1]})\n'
            f"target speed 1 start anywhere\nbelief partition {partition}\n{req}\n"
            f"collision {collision}\n")
    with tempfile.TemporaryDirectory() as tmp:
        save_ascii(grid, Path(tmp) / "m.txt")
        problem = build_problem(parse_spec(text, str(Path(tmp) / "s.surv")))
        explicit = backends.winning_region(problem, "explicit")
        native = backends.winning_region(problem, "native")
    dense, sym = DenseRegion(explicit.winning), native.region
    assert isinstance(sym, SymbolicRegion)
    game = problem.game
    assert sym.count() == dense.count() == native.info["winning_states"]
    assert np.array_equal(sym.to_matrix(), explicit.winning)
    assert np.allclose(sym.share_seen(), dense.share_seen())

    def queries_agree() -> None:
        # value sets that grow (the BDD of the set is extended), shrink and jump (rebuilt)
        grown = rng.choice(game.n_values, size=min(game.n_values, 6), replace=False)
        sizes = [1, 2, 4, 6, 3, 1] + [int(rng.integers(1, game.n_values + 1)) for _ in range(3)]
        for i, size in enumerate(sizes):
            values = (grown[:size] if i < 6 else
                      rng.choice(game.n_values, size=size, replace=False))
            among = rng.choice(game.n, size=int(rng.integers(1, game.n + 1)), replace=False)
            assert np.array_equal(sym.winning_for_all(values, among),
                                  dense.winning_for_all(values, among))
        assert np.array_equal(sym.winning_for_all(grown), dense.winning_for_all(grown))

    queries_agree()
    for v in range(game.n_values):
        assert np.array_equal(sym.column(v), dense.column(v))
    queries_agree()  # the columns' caches do not change the answers
    states = np.argwhere(explicit.winning)
    picks = rng.choice(len(states), size=min(4, len(states)), replace=False) if len(states) else []
    for i in picks:
        loc, v = (int(x) for x in states[i])
        assert sym.contains(loc, v)
        r1 = maximal_reach_set(game, sym, loc, v)
        r2 = maximal_reach_set(game, dense, loc, v)
        assert np.array_equal(r1.cells, r2.cells)
        assert all(np.array_equal(x, y) for x, y in zip(r1.layers, r2.layers, strict=True))
        assert r1.parent == r2.parent
    sol, rsol = explicit.solution, native.solution
    assert rsol.realizable == sol.realizable and rsol.winning_states == sol.winning_states
    assert rsol.has_strategy == (objective == "G")
    if rsol.has_strategy:
        for loc in range(game.n):
            for v2 in range(game.n_values):
                assert np.array_equal(rsol.safe_moves(loc, v2), sol.safe_moves(loc, v2))
