"""BDDs from sparse point sets (synth.compile.nodes) against dd.cudd built cube by cube."""

from __future__ import annotations

import numpy as np
from dd import cudd
from hypothesis import given
from hypothesis import strategies as st

from synth.compile.nodes import FALSE, TRUE, NodeTable, keys_of
from synth.slugs.slugsin import parse_slugsin
from synth.solve import gr1_dd

NAMES = [f"x{i}" for i in range(10)]


@given(st.integers(0, 10_000))
def test_reduced_bdd_of_a_point_set_equals_the_union_of_its_cubes(seed: int) -> None:
    rng = np.random.default_rng(seed)
    width = int(rng.integers(1, 10))
    levels = sorted(rng.choice(10, width, replace=False).tolist())
    points = np.unique(rng.integers(0, 1 << width, int(rng.integers(0, 1 << width) + 1)))
    if seed % 7 == 0:
        points = points[:0]
    table = NodeTable(NAMES)
    root = table.reduce(points.astype(np.uint64), levels)
    bdd = cudd.BDD()
    bdd.declare(*NAMES)
    want = bdd.false
    for k in points.tolist():
        want |= bdd.cube({NAMES[levels[p]]: bool(k >> (width - 1 - p) & 1)
                          for p in range(width)})
    assert table.to_dd(bdd, root) == want
    text = "[INPUT]\n" + "\n".join(NAMES) + "\n[ENV_INIT]\n" + table.slugsin_line(root) + "\n"
    game = gr1_dd.build_game(parse_slugsin(text))
    assert game.init_env == table.to_dd(game.bdd, root)


def test_nodes_are_shared_and_reduced() -> None:
    table = NodeTable(NAMES)
    a = table.reduce(np.array([0, 1], dtype=np.uint64), [3])  # both values of x3: TRUE
    assert a == TRUE and table.reduce(np.zeros(0, dtype=np.uint64), [1]) == FALSE
    f = table.reduce(np.array([1, 3], dtype=np.uint64), [2, 5])  # x5, x2 free
    g = table.reduce(np.array([1], dtype=np.uint64), [5])
    assert f == g and table.size(f) == 1


def test_leaves_build_on_functions_already_built() -> None:
    table = NodeTable(NAMES)
    low = table.reduce(np.array([1], dtype=np.uint64), [9])  # x9
    f = table.reduce(np.array([0, 1], dtype=np.uint64), [0], leaves=np.array([low, TRUE]))
    bdd = cudd.BDD()
    bdd.declare(*NAMES)
    assert table.to_dd(bdd, f) == bdd.add_expr(r"x0 \/ x9")


def test_keys_place_each_bit_where_it_is_told() -> None:
    keys = keys_of([np.array([0b10]), np.array([0b01])], [2, 2], [[3, 0], [2, 1]])
    # variable 0 = 0b10: bit 0 (0) at the bottom, bit 1 (1) at the top; variable 1 = 0b01:
    # bit 0 (1) third from the top, bit 1 (0) second
    assert int(keys[0]) == 0b1010
