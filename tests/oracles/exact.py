"""The exact (unabstracted) belief-set game, straight from the paper's definitions (II-C).

A reference implementation for tiny arenas, deliberately independent of :mod:`synth.model.game`:
plain Python sets, no bit tricks.  States are (l_a, B) with B a frozenset of locations; from
(l_a, B) the target moves to T = succ_t(B); every visible l_t' in T gives B' = {l_t'} (case 1);
the invisible part, if nonempty, gives B' = T minus V(l_a) (case 2); then the agent moves.
p_k(l_a, B) iff |B minus V(l_a)| <= k.  Beliefs are the closure from all singletons.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synth.model.arena import Arena

Belief = frozenset[int]


@dataclass
class ExactGame:
    arena: Arena
    k: int
    beliefs: list[Belief]
    env: dict[tuple[int, Belief], list[Belief]]
    agent: dict[int, list[int]]
    collision: str = "allowed"

    def p(self, a: int, b: Belief, k: int | None = None) -> bool:
        k = self.k if k is None else k
        hidden = sum(1 for t in b if not self.arena.vis[a, t])
        if self.collision == "forbidden" and b == frozenset([a]):
            return False
        return hidden <= k

    def states(self) -> list[tuple[int, Belief]]:
        return [(a, b) for a in range(self.arena.n) for b in self.beliefs]


def build_exact_game(arena: Arena, k: int, collision: str = "allowed",
                     seeds: list[Belief] | None = None) -> ExactGame:
    n = arena.n
    tsucc = {c: set(arena.target_moves[c].indices.tolist()) for c in range(n)}
    asucc = {a: sorted(arena.agent_moves[a].indices.tolist()) for a in range(n)}
    todo = [frozenset([c]) for c in range(n)] + list(seeds or [])
    seen: set[Belief] = set(todo)
    env: dict[tuple[int, Belief], list[Belief]] = {}
    while todo:
        b = todo.pop()
        T = set().union(*(tsucc[c] for c in b))
        for a in range(n):
            visible = sorted(t for t in T if arena.vis[a, t])
            hidden = frozenset(t for t in T if not arena.vis[a, t])
            succ = [frozenset([t]) for t in visible] + ([hidden] if hidden else [])
            env[(a, b)] = succ
            for b2 in succ:
                if b2 not in seen:
                    seen.add(b2)
                    todo.append(b2)
    return ExactGame(arena, k, sorted(seen, key=lambda s: (len(s), sorted(s))), env, asucc,
                     collision)


def exact_safety(game: ExactGame) -> set[tuple[int, Belief]]:
    """W = nu Z. p_k & CPre(Z), by plain iteration."""
    Z = {s for s in game.states() if game.p(*s)}
    while True:
        Znew = {
            (a, b) for (a, b) in Z
            if all(any((a2, b2) in Z for a2 in game.agent[a]) for b2 in game.env[(a, b)])
        }
        if Znew == Z:
            return Z
        Z = Znew


def exact_buchi(game: ExactGame, k_live: int | None = None, safety: bool = False
                ) -> set[tuple[int, Belief]]:
    """W = nu Z. mu Y. S & ((p & CPre(Z)) | CPre(Y)) for GF p_k_live (and G p_k if ``safety``)."""
    all_states = game.states()
    S = {s for s in all_states if game.p(*s)} if safety else set(all_states)
    goal = {s for s in all_states if game.p(*s, k=k_live)}

    def cpre(X: set) -> set:
        return {
            (a, b) for (a, b) in all_states
            if all(any((a2, b2) in X for a2 in game.agent[a]) for b2 in game.env[(a, b)])
        }

    Z = set(S)
    while True:
        cz = cpre(Z)
        Y: set = set()
        while True:
            Ynew = S & ((goal & cz) | cpre(Y))
            if Ynew == Y:
                break
            Y = Ynew
        if Y == Z:
            return Z
        Z = Y


def ir_value_set(game, value: int) -> Belief:
    """The set of locations an IR value stands for (gamma), for comparisons."""
    return frozenset(np.flatnonzero(game.gamma(value)).tolist())
