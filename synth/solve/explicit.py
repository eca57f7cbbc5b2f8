"""The explicit-state solver on the belief game IR: the oracle every other backend is checked on.

Notation (one round: the target moves, then the agent answers having seen the new value):

    CPre(Z) = { (l, v) : for every v' in succ_env(l, v)
                          there is l' in succ_a(l) with (l', v') in Z }

Objectives, each a fixpoint (safety: R. Mazala, "Infinite games", in Automata, Logics, and Infinite
Games, LNCS 2500, 2002; GR(1): R. Bloem, B. Jobstmann, N. Piterman, A. Pnueli, Y. Sa'ar,
"Synthesis of Reactive(1) designs", Journal of Computer and System Sciences 78(3), 2012, with
no environment liveness):

* safety ``G S``:          W = nu Z. S & CPre(Z)
* GR(1) ``G S & AND_j GF g_j`` (``GF p_k`` is one goal):
                            W = nu Z. AND_j mu Y. S & ((g_j & CPre(Z)) | CPre(Y))

``S`` holds in the current state, so W here contains only states where S holds *now*; slugs
puts ``G p`` into SYS_TRANS on primed variables, so its W is ``{s : CPre(W) holds}``; the
relation is documented in docs/semantics.md ("Winning region").

Everything is vectorised: CPre is one sparse-dense product (``E = A @ Z`` gives "some agent move
reaches (l', v')" for every (l, v')), a gather of E at the environment successors and a segmented
AND (``np.logical_and.reduceat``) over each state's successor list.  No per-state Python loop runs
inside a fixpoint.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from synth.model.game import BeliefGame

if TYPE_CHECKING:
    from synth.compile.problem import Problem

UNREACHED = np.iinfo(np.int32).max


def _lowest_bit(mask: int) -> int:
    return (mask & -mask).bit_length() - 1


class ControllablePre:
    """CPre(Z) (paper section V-A: the states from which, whatever the target does, the agent
    has a move into Z) for one game, with its operands precomputed; also its parts
    (``exists_agent``, ``forall_agent``) and the dual ``env_pre``, for callers that run their
    own fixpoints (the explanation's early-exit search)."""

    def __init__(self, game: BeliefGame) -> None:
        self.game = game
        self.nv = game.n_values
        am = game.agent_moves.tocsr()
        dtype = np.uint8 if np.diff(am.indptr).max() < 255 else np.int32
        self.agent = sp.csr_matrix(
            (np.ones(am.nnz, dtype=dtype), am.indices, am.indptr), shape=am.shape
        )
        idx = np.int32 if game.n_states < 2**31 else np.int64
        owner = np.repeat(np.arange(game.n_agent, dtype=idx),
                          np.diff(game.env_ptr[:: self.nv]))  # edges per agent
        self.flat = owner * idx(self.nv) + game.env_succ.astype(idx)
        self.starts = game.env_ptr[:-1]

    def exists_agent(self, Z: np.ndarray) -> np.ndarray:
        """E[l, v'] iff some agent move from l reaches (l', v') in Z."""
        return (self.agent @ Z.view(np.uint8)) > 0

    def __call__(self, Z: np.ndarray) -> np.ndarray:
        E = self.exists_agent(Z).ravel()
        return np.logical_and.reduceat(E[self.flat], self.starts).reshape(Z.shape)

    def forall_agent(self, X: np.ndarray) -> np.ndarray:
        """F[l, v'] iff every agent move from l lands in (l', v') in X."""
        return ~self.exists_agent(~X)

    def env_pre(self, X: np.ndarray) -> np.ndarray:
        """EPre(X) = not CPre(not X): the target has a move after which every agent move is in X."""
        F = self.forall_agent(X).ravel()
        return np.logical_or.reduceat(F[self.flat], self.starts).reshape(X.shape)


@dataclass
class Solution:
    """A winning region with the data to play it.

    * ``winning``: W as an (n, n_values) boolean matrix;
    * ``removed_at``: for safety games, the iteration at which a state left Z (0: unsafe;
      ``UNREACHED``: winning) -- the target's ranks for counter-play;
    * ``goal_ranks[j]``: for GR(1) games, the mu-iteration of goal j at which a state of W
      entered Y (1: a goal state that can stay in W) -- the agent's ranks for its strategy.
    """

    game: BeliefGame
    objective: str
    winning: np.ndarray
    safe: np.ndarray
    goals: list[np.ndarray]
    iterations: int
    seconds: float
    removed_at: np.ndarray | None = None
    goal_ranks: list[np.ndarray] = field(default_factory=list)

    @property
    def realizable(self) -> bool:
        return all(self.winning[a, v] for a, v in self.game.initial_states())

    @property
    def winning_states(self) -> int:
        return int(self.winning.sum())

    # the agent's strategy ------------------------------------------------------------------------
    def safe_moves(self, agent: int, value_next: int, goal: int | None = None,
                   value: int | None = None) -> np.ndarray:
        """Agent moves l' that keep (l', v') in W (and, with a goal index and the current value,
        make progress towards goal ``goal``); ``value_next`` is the value after the target's move.
        """
        succ = self.game.agent_successors(agent)
        ok = succ[self.winning[succ, value_next]]
        if goal is None or not self.goal_ranks or value is None:
            return ok
        rank = self.goal_ranks[goal]
        here = rank[agent, value]
        if here <= 1:  # at a goal state: anything inside W will do
            return ok
        return ok[rank[ok, value_next] < here]

    def agent_move(self, agent: int, value_next: int, goal: int = 0,
                   value: int | None = None, prefer_stay: bool = True) -> int:
        """One winning move (the lowest-index one, or staying when allowed and ``prefer_stay``)."""
        moves = self.safe_moves(agent, value_next, goal if self.goal_ranks else None, value)
        if len(moves) == 0:
            raise ValueError(f"no winning move from location {agent} for value {value_next}")
        if prefer_stay and agent in moves:
            return agent
        return int(moves[0])

    # the target's counter-play -----------------------------------------------------------------
    def counter_move(self, agent: int, value: int) -> int:
        """From a losing state of a safety game: a target move (a successor value) after which
        every agent move lands in a state removed earlier, so the violation is forced."""
        if self.removed_at is None:
            raise ValueError("counter-play is computed for safety objectives")
        r = self.removed_at[agent, value]
        if r == UNREACHED:
            raise ValueError("the state is winning for the agent")
        succ_a = self.game.agent_successors(agent)
        for v2 in self.game.env_successors(agent, value):
            if (self.removed_at[succ_a, v2] < r).all():
                return int(v2)
        raise AssertionError("inconsistent ranks")  # pragma: no cover

    # the target's counter-strategy for GR(1) objectives --------------------------------------
    def env_ranks(self) -> tuple[np.ndarray, np.ndarray]:
        """The target's ranks from :func:`dual_fixpoint` (computed once per solution)."""
        cached = self.__dict__.get("_env_ranks")
        if cached is None:
            cached = self._env_ranks = dual_fixpoint(self.game, self.safe, self.goals)
        return cached

    def counter_move_gr1(self, agent: int, value: int, goal: int) -> tuple[int, bool]:
        """A target move from a losing state of a GR(1) game, keeping goal ``goal`` (a bit of the
        state's ymask) unvisited: returns (successor value, whether the rank drops)."""
        rank, ymask = self.env_ranks()
        r = rank[agent, value]
        succ_a = self.game.agent_successors(agent)
        bit = np.uint64(1) << np.uint64(goal)
        stay_ok = None
        for v2 in self.game.env_successors(agent, value):
            nxt_rank = rank[succ_a, v2]
            if (nxt_rank < r).all():
                return int(v2), True
            same = (nxt_rank < r) | ((nxt_rank == r) & ((ymask[succ_a, v2] & bit) != 0))
            if stay_ok is None and same.all():
                stay_ok = int(v2)
        if stay_ok is None:  # pragma: no cover
            raise AssertionError("inconsistent target ranks")
        return stay_ok, False

    def _counter_play_gr1(self, agent: int, value: int, agent_policy, max_steps: int
                          ) -> list[tuple[int, int]]:
        """A play from a losing GR(1) state: it ends in a state violating S, or when a (state,
        goal j) pair repeats without a rank drop in between: the loop avoids g_j forever (a lasso
        showing that GF g_j fails)."""
        rank, ymask = self.env_ranks()
        if rank[agent, value] == UNREACHED:
            raise ValueError("the state is winning for the agent")
        path = [(agent, value)]
        goal = _lowest_bit(int(ymask[agent, value]))
        seen: set[tuple[int, int]] = set()
        while self.safe[agent, value] and len(path) < max_steps:
            if (agent, value) in seen:
                return path
            seen.add((agent, value))
            v2, _ = self.counter_move_gr1(agent, value, goal)
            succ_a = self.game.agent_successors(agent)
            old_rank = rank[agent, value]
            if agent_policy is None:
                agent = int(succ_a[np.argmax(rank[succ_a, v2])])
            else:
                agent = int(agent_policy(agent, v2))
            value = v2
            path.append((agent, value))
            if rank[agent, value] < old_rank:  # a new rank: a new goal to avoid, a fresh check
                m = int(ymask[agent, value])
                goal = _lowest_bit(m) if m else goal
                seen.clear()
        return path

    def counter_play(self, agent: int, value: int, agent_policy=None, max_steps: int = 10_000
                     ) -> list[tuple[int, int]]:
        """A play from a losing state that ends in a violation of S, with the target playing
        :meth:`counter_move` and the agent ``agent_policy(l, v') -> l'`` (default: the move that
        stays longest in Z)."""
        if self.removed_at is None:
            return self._counter_play_gr1(agent, value, agent_policy, max_steps)
        path = [(agent, value)]
        while self.safe[agent, value] and len(path) < max_steps:
            v2 = self.counter_move(agent, value)
            succ_a = self.game.agent_successors(agent)
            if agent_policy is None:
                agent = int(succ_a[np.argmax(self.removed_at[succ_a, v2])])
            else:
                agent = int(agent_policy(agent, v2))
            value = v2
            path.append((agent, value))
        return path


def dual_fixpoint(game: BeliefGame, safe: np.ndarray, goals: list[np.ndarray]
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The dual of the GR(1) fixpoint, for the target's counter-strategy:

        not W = mu Z'. OR_j nu Y'. not S | ((not g_j | EPre(Z')) & EPre(Y'))

    (no goal: the single goal "true", which makes it the safety game's dual).  Returns ``rank``
    (the mu-iteration at which a losing state entered Z'; 0 for states violating S,
    ``UNREACHED`` for winning states) and ``ymask`` (bit j set iff the state is in the nu-set
    Y'_j of its own iteration)."""
    cpre = ControllablePre(game)
    S = safe
    goals = goals or [np.ones_like(S)]
    rank = np.where(S, UNREACHED, 0).astype(np.int32)
    ymask = np.zeros(S.shape, dtype=np.uint64)
    Zp = ~S
    i = 0
    while True:
        i += 1
        ez = cpre.env_pre(Zp)
        Znew = Zp.copy()
        masks = []
        for g in goals:
            Y = np.ones_like(S)
            while True:
                Ynew = ~S | ((~g | ez) & cpre.env_pre(Y))
                if np.array_equal(Ynew, Y):
                    break
                Y = Ynew
            masks.append(Y)
            Znew |= Y
        new = Znew & ~Zp
        if not new.any():
            break
        rank[new] = i
        for j, Y in enumerate(masks):
            ymask[new & Y] |= np.uint64(1) << np.uint64(j)
        Zp = Znew
    return rank, ymask


def solve_safety(game: BeliefGame, safe: np.ndarray | None = None) -> Solution:
    """W = nu Z. S & CPre(Z) with S = p_k (default)."""
    t0 = time.perf_counter()
    S = game.safe if safe is None else safe
    cpre = ControllablePre(game)
    removed_at = np.where(S, UNREACHED, 0).astype(np.int32)
    Z = S.copy()
    it = 0
    while True:
        it += 1
        Znew = Z & cpre(Z)
        dropped = Z & ~Znew
        if not dropped.any():
            break
        removed_at[dropped] = it
        Z = Znew
    return Solution(game, "G", Z, S, [], it, time.perf_counter() - t0, removed_at=removed_at)


def solve_gr1(game: BeliefGame, goals: list[np.ndarray], safe: np.ndarray | None = None,
              objective: str = "GR1") -> Solution:
    """W = nu Z. AND_j mu Y. S & ((g_j & CPre(Z)) | CPre(Y)); S defaults to "true"."""
    t0 = time.perf_counter()
    S = np.ones((game.n_agent, game.n_values), dtype=bool) if safe is None else safe
    if not goals:
        goals = [np.ones_like(S)]
    cpre = ControllablePre(game)
    Z = S.copy()
    it = 0
    while True:
        Znew = S.copy()
        ranks = []
        cz = cpre(Z)
        for g in goals:
            base = S & g & cz
            rank = np.where(base, 1, UNREACHED).astype(np.int32)
            Y = base
            level = 1
            while True:
                it += 1
                level += 1
                Ynew = Y | (S & cpre(Y))
                grown = Ynew & ~Y
                if not grown.any():
                    break
                rank[grown] = level
                Y = Ynew
            Znew &= Y
            ranks.append(rank)
        if np.array_equal(Znew, Z):
            break
        Z = Znew
    return Solution(game, objective, Z, S, goals, it, time.perf_counter() - t0, goal_ranks=ranks)


def solve(game: BeliefGame, objective: str = "G", k_live: int | None = None,
          agent_goals: list[np.ndarray] | None = None) -> Solution:
    """Solve a surveillance objective on the IR.

    ``objective``: ``"G"`` (G p_k), ``"GF"`` (GF p_k), or ``"G+GF"`` (G p_k and GF p_k_live).
    ``agent_goals``: further GR(1) goals as boolean location masks ("GF agent in REGION").
    """
    goal_masks = [np.broadcast_to(m[:, None], (game.n_agent, game.n_values))
                  for m in agent_goals or []]
    if objective == "G" and not goal_masks:
        return solve_safety(game)
    if objective == "G":
        return solve_gr1(game, goal_masks, safe=game.safe, objective="G")
    if objective == "GF":
        return solve_gr1(game, [game.p(k_live)] + goal_masks, objective="GF")
    if objective == "G+GF":
        return solve_gr1(game, [game.p(k_live)] + goal_masks, safe=game.safe, objective="G+GF")
    raise ValueError(f"unknown objective {objective!r}")


def solve_problem(problem: Problem) -> Solution:
    """Solve a problem's objective and agent goals on its IR with :func:`solve`."""
    return solve(problem.game, problem.objective, k_live=problem.k_live,
                 agent_goals=[g.mask for g in problem.goals])
