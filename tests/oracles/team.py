"""The exact belief-set game of a team, straight from the definitions (docs/teams.md).

Independent of :mod:`synth.model.team` and :mod:`synth.model.game`: plain Python tuples and
sets.  A state is (p, B): p a tuple of the agents' locations, B a frozenset of locations (the
exact belief, every location its own region).  The team sees t iff some agent i sees t from
p[i] (vis_i, its own arena's); from (p, B) the target moves to T = succ_t(B), each visible t in T
gives {t}, the invisible rest (if nonempty) one belief; then every agent i moves by its own
succ_i, and under ``collision forbidden`` no two agents share a location and p_k fails where B
is one agent's location.
"""

from __future__ import annotations

import itertools

import numpy as np

Belief = frozenset[int]


def team_safety(arenas, k: int, collision: str = "allowed"
                ) -> tuple[set[tuple[tuple[int, ...], Belief]], list[tuple[int, ...]]]:
    """W = nu Z. p_k & CPre(Z) of the exact team game, and its positions."""
    n = arenas[0].n
    m = len(arenas)
    positions = [p for p in itertools.product(range(n), repeat=m)
                 if collision == "allowed" or len(set(p)) == m]
    pos_set = set(positions)
    tsucc = {c: set(arenas[0].target_moves[c].indices.tolist()) for c in range(n)}
    asucc = [{a: arenas[i].agent_moves[a].indices.tolist() for a in range(n)} for i in range(m)]

    def sees(p, t) -> bool:
        return any(arenas[i].vis[p[i], t] for i in range(m))

    moves = {p: [q for q in itertools.product(*(asucc[i][p[i]] for i in range(m)))
                 if q in pos_set] for p in positions}
    todo = [frozenset([c]) for c in range(n)]
    beliefs: set[Belief] = set(todo)
    env: dict = {}
    while todo:
        b = todo.pop()
        T = set().union(*(tsucc[c] for c in b))
        for p in positions:
            hidden = frozenset(t for t in T if not sees(p, t))
            succ = [frozenset([t]) for t in sorted(T) if sees(p, t)] + ([hidden] if hidden else [])
            env[(p, b)] = succ
            for b2 in succ:
                if b2 not in beliefs:
                    beliefs.add(b2)
                    todo.append(b2)

    def p_k(p, b) -> bool:
        if collision == "forbidden" and len(b) == 1 and next(iter(b)) in p:
            return False
        return sum(1 for t in b if not sees(p, t)) <= k

    Z = {(p, b) for p in positions for b in beliefs if p_k(p, b)}
    while True:
        Znew = {(p, b) for (p, b) in Z
                if all(any((q, b2) in Z for q in moves[p]) for b2 in env[(p, b)])}
        if Znew == Z:
            return Z, positions
        Z = Znew


def ir_belief(game, value: int) -> Belief:
    return frozenset(np.flatnonzero(game.gamma(value)).tolist())
