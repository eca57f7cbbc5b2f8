"""The winning region W as a shield (paper V-A, V-B): which agent moves are safe, now and, as a
forecast, a few steps ahead.

One round from the state (l, v): the target moves, the agent observes the new value v' (from l,
:func:`observe`), then moves.  The shield after the observation is

    Shield(l, v') = { l' in succ_a(l) : (l', v') in W }.

If (l, v) is in W then, for every v' the target can produce, Shield(l, v') is not empty (W is a
winning region: every environment move has a winning answer), and whatever the agent picks in
it, the next state is in W again.  A planner that only ever moves inside the shield therefore
never leaves W, against every target, however it chooses among the safe moves: this is the
freedom the receding-horizon planner (:mod:`synth.plan.receding`) uses, where the paper's planner
commits to a whole witness path of R* (:mod:`synth.region.reach`).

The forecast rates moves that lie further ahead, after target moves not seen yet.  Under the
target model "a uniform random walk on succ_t" (the one of maximal entropy when nothing is known of
the target's intent), the target's location j steps ahead has a distribution p_j, p_0 the point
mass on the location seen (uniform over gamma(v') for a belief), p_(j+1) = p_j P with P the
row-normalised succ_t.  The forecast of location l at j steps is

    F_j(l) = sum_t p_j(t) [(l, "seen at t") in W],

the probability that l will still be safe then (read on the concrete values of W).  It only
weighs the planner's choices; safety never rests on it: every executed move is checked against
the shield of the value actually observed.

The same model gives the distribution of the *next observation*: from the agent at l' with
knowledge v', the target at t ~ p_0 moves to t' uniform on succ_t(t), and the agent observes
w = "seen at t'" if vis(l', t'), else the belief successor of (l', v'),

    P(w | l', v') = sum_t p_0(t) |{t' in succ_t(t) : observe(l', v', t') = w}| / |succ_t(t)|,

the chance node of the planner's closed-loop look-ahead (:mod:`synth.plan.receding`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from synth.model.game import BeliefGame
from synth.region.winning import WinningRegion, as_region


def observe(game: BeliefGame, agent: int, value: int, target_next: int) -> int:
    """The successor value of (agent, value) when the target moved to ``target_next``: "seen at
    target_next" if it is visible from ``agent`` (the pre-move location), else the belief
    successor.  Raises ``ValueError`` when the move is inconsistent with the knowledge."""
    succ = game.env_successors(agent, value)
    if game.arena.vis[agent, target_next]:
        nxt = int(target_next)
    else:
        beliefs = succ[succ >= game.n]
        if len(beliefs) == 0:
            raise ValueError("the target's move is inconsistent with the agent's knowledge")
        nxt = int(beliefs[0])
    if nxt not in set(succ.tolist()):
        raise ValueError("the target's move is inconsistent with the agent's knowledge")
    return nxt


def target_moves(game: BeliefGame, target: int) -> np.ndarray:
    """succ_t(target): the target's locations after one move."""
    tm = game.arena.target_moves
    return tm.indices[tm.indptr[target] : tm.indptr[target + 1]]


class Shield:
    """The shield of W for one game: safe moves and the forecast F_j."""

    def __init__(self, game: BeliefGame, winning: WinningRegion | np.ndarray) -> None:
        self.game = game
        self.region = as_region(winning)
        tm = game.arena.target_moves.tocsr().astype(np.float64)
        degree = np.asarray(tm.sum(axis=1)).ravel()
        self._walk_t = (sp.diags(1.0 / degree) @ tm).T.tocsr()  # p_(j+1) = P^T p_j

    def contains(self, agent: int, value: int) -> bool:
        return self.region.contains(agent, value)

    def moves(self, agent: int, value_next: int) -> np.ndarray:
        """Shield(agent, value_next): the agent's moves into W after the observation."""
        succ = self.game.agent_successors(agent)
        return succ[self.region.winning_for_all(np.array([value_next]), among=succ)]

    def knowledge(self, value: int) -> np.ndarray:
        """p_0 for the value v: the point mass on "seen at v", uniform over gamma(v) else."""
        p = self.game.gamma(value).astype(np.float64)
        return p / p.sum()

    def next_values(self, agent: int, value: int) -> tuple[np.ndarray, np.ndarray]:
        """The next observations w from (agent, value) and P(w | agent, value) under the random
        walk (module docstring), values ascending, probabilities summing to 1."""
        p = self.knowledge(value)
        prob: dict[int, float] = {}
        belief = -1
        for t in np.flatnonzero(p > 0).tolist():
            moves = target_moves(self.game, t)
            seen = self.game.arena.vis[agent, moves]
            for t2 in moves[seen].tolist():
                prob[t2] = prob.get(t2, 0.0) + p[t] / len(moves)
            if not seen.all():
                if belief < 0:
                    belief = observe(self.game, agent, value, int(moves[~seen][0]))
                prob[belief] = prob.get(belief, 0.0) + p[t] * (~seen).sum() / len(moves)
        values = np.array(sorted(prob), dtype=np.int64)
        return values, np.array([prob[v] for v in values.tolist()])

    def forecast(self, value: int, steps: int) -> list[np.ndarray]:
        """[F_1, ..., F_steps]: F_j(l) for every location l (see the module docstring)."""
        p = self.knowledge(value)
        out = []
        for _ in range(steps):
            p = self._walk_t @ p
            f = np.zeros(self.game.n)
            for t in np.flatnonzero(p > 0).tolist():
                f += p[t] * self.region.column(t)
            out.append(f)
        return out
