"""Decoding a winning-region BDD into IR states: two implementations and brute force agree."""

from __future__ import annotations

import numpy as np
from dd import cudd
from hypothesis import given
from hypothesis import strategies as st
from oracles.cofactors import decode_winning_by_cofactors

from synth.slugs.decode import Codes, decode_winning
from synth.slugs.intvar import IntVar

A, T = IntVar("a", 0, 4), IntVar("t", 0, 5)
AGENT, TARGET = A.bits(), T.bits()
CODES = Codes((A,), (T,), np.arange(5)[:, None], np.arange(6)[:, None])


def random_function(bdd, seed: int):
    rng = np.random.default_rng(seed)
    names = AGENT + TARGET
    f = bdd.false
    for _ in range(int(rng.integers(1, 6))):
        picks = rng.choice(names, size=int(rng.integers(1, 4)), replace=False)
        term = bdd.true
        for x in picks:
            term &= bdd.var(x) if rng.random() < 0.5 else ~bdd.var(x)
        f = (f | term) if rng.random() < 0.7 else ((f & ~term) | (~f & term))
    return ~f if rng.random() < 0.5 else f


@given(st.integers(0, 100_000))
def test_decoders_agree_with_brute_force(seed):
    bdd = cudd.BDD()
    bdd.declare(*(AGENT + TARGET))
    f = random_function(bdd, seed)
    n, nv = 5, 6  # out-of-range encodings (agent 5..7, value 6..7) are dropped
    fast = decode_winning(bdd, f, CODES)
    slow = decode_winning_by_cofactors(bdd, f, AGENT, TARGET, n, nv)
    assert np.array_equal(fast, slow)
    for a in range(n):
        for v in range(nv):
            assign = {b: bool(a >> j & 1) for j, b in enumerate(AGENT)}
            assign.update({b: bool(v >> j & 1) for j, b in enumerate(TARGET)})
            assert fast[a, v] == (bdd.let(assign, f) == bdd.true)


def test_constant_functions():
    bdd = cudd.BDD()
    bdd.declare(*(AGENT + TARGET))
    assert decode_winning(bdd, bdd.true, CODES).all()
    assert not decode_winning(bdd, bdd.false, CODES).any()


@given(st.integers(0, 100_000), st.booleans())
def test_pair_codes_decode_to_the_points_they_name(seed, columns_on_top):
    """Rows and columns at arbitrary (row, col) codes of integer pairs, in any order, with the
    column bits above the row bits (decoded column by column) or not (state by state)."""
    ar, ac, tr, tc = (IntVar(x, 0, 3) for x in ("ar", "ac", "tr", "tc"))
    names = [v.bit(j) for v in (ar, ac, tr, tc) for j in range(v.nbits)]
    bdd = cudd.BDD()
    bdd.declare(*(names[4:] + names[:4] if columns_on_top else names))
    rng = np.random.default_rng(seed)
    f = bdd.false
    for _ in range(4):
        f |= bdd.cube({x: bool(rng.integers(2)) for x in rng.choice(names, 3, replace=False)})
    rows = rng.integers(0, 4, (5, 2))
    cols = rng.integers(0, 4, (7, 2))
    got = decode_winning(bdd, f, Codes((ar, ac), (tr, tc), rows, cols))
    for i, (r1, c1) in enumerate(rows.tolist()):
        for j, (r2, c2) in enumerate(cols.tolist()):
            assign = {}
            for v, x in ((ar, r1), (ac, c1), (tr, r2), (tc, c2)):
                assign.update({v.bit(k): bool(x >> k & 1) for k in range(v.nbits)})
            assert got[i, j] == (bdd.let(assign, f) == bdd.true)
