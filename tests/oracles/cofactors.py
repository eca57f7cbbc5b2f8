"""Test oracle: W decoded from a BDD by cofactors, a road independent of
:func:`synth.slugs.decode.decode_winning` (which walks all states through the node arrays)."""

from __future__ import annotations

import numpy as np


def _expand(cube: dict[str, bool], bits: list[str]) -> np.ndarray:
    """All integers whose bits agree with a cube (bits missing from the cube are free)."""
    fixed = sum(1 << j for j, b in enumerate(bits) if cube.get(b, False))
    free_j = [j for j, b in enumerate(bits) if b not in cube]
    combos = np.arange(1 << len(free_j), dtype=np.int64)
    values = np.full(len(combos), fixed, dtype=np.int64)
    for i, j in enumerate(free_j):
        values += ((combos >> i) & 1) << j
    return values


def decode_winning_by_cofactors(bdd, winning, agent_bits: list[str], target_bits: list[str],
                                n: int, n_values: int) -> np.ndarray:
    """W as an (n, n_values) matrix, by cofactors (the cross-check of ``decode_winning``).

    The agent bits are fixed one at a time, most significant first (``let``, a binary tree of
    cofactors; false branches and out-of-range prefixes are cut); at a leaf, a function of the
    target bits, the disjoint cubes of ``pick_iter`` are expanded to values.
    """
    out = np.zeros((n, n_values), dtype=bool)
    target_set = set(target_bits)
    order = list(range(len(agent_bits)))[::-1]

    def walk(f, depth: int, prefix: int) -> None:
        if f == bdd.false:
            return
        if depth == len(order):
            for cube in bdd.pick_iter(f):
                if set(cube) - target_set:
                    raise ValueError("W depends on variables outside the encoding: "
                                     f"{sorted(set(cube) - target_set)}")
                values = _expand(cube, target_bits)
                out[prefix, values[values < n_values]] = True
            return
        j = order[depth]
        for bit in (0, 1):
            nxt = prefix | (bit << j)
            if nxt >= n:  # the remaining (lower) bits only add to it
                continue
            walk(bdd.let({agent_bits[j]: bool(bit)}, f), depth + 1, nxt)

    walk(winning, 0, 0)
    return out
