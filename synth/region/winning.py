"""The winning region W imported from a slugs backend, decoded to the IR's states.

A slugs solver returns W as a BDD over the encoding's unprimed bits (``t@...`` for the target
knowledge, ``a@...`` for the agent's location, least significant bit first; see the encoding
manifest).  :func:`decode_winning` turns it into the IR's (n, n_values) boolean matrix over valid
encodings, so every query (membership, safe moves, R*) runs on the same representation for every
backend.  slugs puts ``G p_k`` into SYS_TRANS, so its W is CPre(W_explicit); ``& p_k`` recovers
the explicit W (docs/semantics.md, "Objectives and the winning region").
"""

from __future__ import annotations

import numpy as np


def decode_int(assignment: dict[str, bool], bits: list[str]) -> int:
    return sum(1 << j for j, b in enumerate(bits) if assignment.get(b, False))


def decode_winning(bdd, winning, agent_bits: list[str], target_bits: list[str], n: int,
                   n_values: int) -> np.ndarray:
    """W as an (n, n_values) boolean matrix (out-of-range encodings dropped).

    The agent bits are cofactored away one location at a time; the remaining function over the
    target bits is enumerated with ``pick_iter`` (cube by cube, expanded to values).
    """
    out = np.zeros((n, n_values), dtype=bool)
    t_weights = np.array([1 << j for j in range(len(target_bits))], dtype=np.int64)
    for a in range(n):
        assign = {b: bool(a >> j & 1) for j, b in enumerate(agent_bits)}
        f = bdd.let(assign, winning)
        if f == bdd.false:
            continue
        for cube in bdd.pick_iter(f, care_vars=set(target_bits)):
            fixed = sum(1 << j for j, b in enumerate(target_bits) if cube.get(b, False))
            if len(cube) == len(target_bits):
                values = np.array([fixed])
            else:
                free_j = [j for j, b in enumerate(target_bits) if b not in cube]
                combos = np.arange(1 << len(free_j))
                values = np.full(len(combos), fixed, dtype=np.int64)
                for i, j in enumerate(free_j):
                    values += ((combos >> i) & 1) * t_weights[j]
            values = values[values < n_values]
            out[a, values] = True
    return out
