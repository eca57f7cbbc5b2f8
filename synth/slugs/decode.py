"""The winning region W of a slugs backend, decoded from its BDD to the IR's states.

A slugs solver returns W as a BDD over the encoding's unprimed bits (``t@...`` for the target
knowledge, ``a@...`` for the agent's location, least significant bit first; see the encoding
manifest).  :func:`decode_winning` turns it into the IR's (n, n_values) boolean matrix over valid
encodings, so every query (membership, safe moves, R*) runs on the same representation for every
backend.  slugs puts ``G p_k`` into SYS_TRANS, so its W is CPre(W_explicit); ``& p_k`` recovers
the explicit W (docs/semantics.md, "Objectives and the winning region").
"""

from __future__ import annotations

import numpy as np

from synth.slugs.intvar import IntVar


def decode_winning(bdd, winning, agent: IntVar, target: IntVar, n: int, n_values: int
                   ) -> np.ndarray:
    """W as an (n, n_values) boolean matrix (out-of-range encodings dropped).

    The BDD's nodes are copied into arrays (variable, low child, high child; complemented edges
    resolved, since dd.cudd's ``low``/``high`` of a negated function are the children of its
    regular node), then every state walks the diagram at once: one vectorised step per level.
    """
    agent_bits, target_bits = agent.bits(), target.bits()
    col = {b: i for i, b in enumerate(agent_bits + target_bits)}
    true_id, false_id = 0, 1
    ids = {int(bdd.true): true_id, int(bdd.false): false_id}
    var, low, high = [-1, -1], [true_id, false_id], [true_id, false_id]
    pending = []

    def index(u) -> int:
        key = int(u)
        if key not in ids:
            ids[key] = len(var)
            var.append(-1)
            low.append(-1)
            high.append(-1)
            pending.append(u)
        return ids[key]

    root = index(winning)
    while pending:
        u = pending.pop()
        i = ids[int(u)]
        if u.var not in col:
            raise ValueError(f"W depends on a variable outside the encoding: {u.var}")
        var[i] = col[u.var]
        lo, hi = (~u.low, ~u.high) if u.negated else (u.low, u.high)
        low[i], high[i] = index(lo), index(hi)
    var_a, low_a, high_a = np.array(var), np.array(low), np.array(high)
    loc = np.repeat(np.arange(n, dtype=np.int64), n_values) - agent.lo
    value = np.tile(np.arange(n_values, dtype=np.int64), n) - target.lo
    bits = np.zeros((len(col), n * n_values), dtype=bool)
    for j in range(len(agent_bits)):
        bits[j] = (loc >> j) & 1
    for j in range(len(target_bits)):
        bits[len(agent_bits) + j] = (value >> j) & 1
    cur = np.full(n * n_values, root, dtype=np.int64)
    states = np.arange(n * n_values)
    for _ in range(len(col) + 1):
        inner = np.flatnonzero(var_a[cur] >= 0)
        if len(inner) == 0:
            break
        c = cur[inner]
        cur[inner] = np.where(bits[var_a[c], states[inner]], high_a[c], low_a[c])
    return (cur == true_id).reshape(n, n_values)
