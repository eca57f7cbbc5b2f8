"""The target's winning counter-strategy, and the plays it forces from a losing initial state.

References: R. Bloem, B. Jobstmann, N. Piterman, A. Pnueli, Y. Sa'ar, "Synthesis of Reactive(1)
designs", Journal of Computer and System Sciences 78(3), 2012 (the GR(1) game and its dual);
S. Bharadwaj, R. Dimitrova, U. Topcu, "Synthesis of Surveillance Strategies via Belief
Abstraction", CDC 2018 (abstract counterexamples on belief games).

A state outside W is losing: the target has a strategy that defeats the objective whatever the
agent does.  The explicit solver keeps its ranks (:class:`synth.solve.explicit.Solution`):

* ``G S``: ``removed_at[s]`` = r, the iteration at which s left the fixpoint; the target's move
  (:meth:`~synth.solve.explicit.Solution.counter_move`) is a value after which every agent move
  lands at a rank below r, so S fails within r rounds;
* GR(1): the dual fixpoint's rank and the goal j the target keeps unvisited
  (:meth:`~synth.solve.explicit.Solution.counter_move_gr1`); a play either reaches a state
  violating S or loops without visiting g_j (a lasso).

:class:`TargetStrategy` puts both behind one interface with the target's memory (the goal it
avoids).  A *counter-play* follows it from a losing initial state with the agent's best defence
(the move of highest rank: the defeat as late as possible; ties: stay, then the lowest index).
The *counter-tree* collects every state the strategy meets when the agent plays any of its best
defences, up to a number of states; each of its *escapes* is a round in which the target's move
takes it out of the agent's sight (its successor is a belief).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from synth.model.game import BeliefGame
from synth.solve.explicit import UNREACHED, Solution


class TargetStrategy:
    """The target's counter-strategy of an explicit :class:`Solution` (module docstring)."""

    def __init__(self, solution: Solution) -> None:
        self.solution = solution
        self.game: BeliefGame = solution.game
        self.safety = solution.removed_at is not None
        if self.safety:
            self.rank = solution.removed_at
            self._ymask = None
        else:
            self.rank, self._ymask = solution.env_ranks()

    def losing(self, agent: int, value: int) -> bool:
        return int(self.rank[agent, value]) != int(UNREACHED)

    def violated(self, agent: int, value: int) -> bool:
        """The state violates the safety part S of the objective."""
        return not bool(self.solution.safe[agent, value])

    def memory(self, agent: int, value: int, old: int = 0) -> int:
        """The goal the target avoids from this state (0 for safety objectives)."""
        if self.safety or self._ymask is None:
            return 0
        m = int(self._ymask[agent, value])
        return (m & -m).bit_length() - 1 if m else old

    def move(self, agent: int, value: int, goal: int) -> tuple[int, int]:
        """The target's move (a successor value) and its memory after the move."""
        if self.safety:
            return self.solution.counter_move(agent, value), 0
        v2, _ = self.solution.counter_move_gr1(agent, value, goal)
        return v2, goal

    def best_defences(self, agent: int, value_next: int) -> np.ndarray:
        """The agent's moves of highest rank after the target moved to ``value_next``."""
        succ = self.game.agent_successors(agent)
        r = self.rank[succ, value_next]
        return succ[r == r.max()]

    def defence(self, agent: int, value_next: int) -> int:
        """One best defence: staying when it is one, else the lowest location."""
        best = self.best_defences(agent, value_next)
        return int(agent) if agent in best else int(best[0])

    def goal_name(self, goal: int, labels: list[str]) -> str:
        return labels[goal] if goal < len(labels) else f"goal {goal}"


@dataclass
class Round:
    """One round of a counter-play: from (agent, value) the target moves to ``value_next`` and
    the agent answers with ``agent_next``."""

    agent: int
    value: int
    value_next: int
    agent_next: int

    @property
    def state(self) -> tuple[int, int]:
        return self.agent, self.value


@dataclass
class CounterPlay:
    """A play forced by the target from ``start``: ``rounds`` until ``end`` (the last state).
    ``ends``: ``"violation"`` (S fails at ``end``), ``"loop"`` (the play returns to ``end`` and
    the goal ``goal`` is never visited: a lasso) or ``"cut"`` (stopped after ``max_rounds``)."""

    start: tuple[int, int]
    rounds: list[Round]
    end: tuple[int, int]
    ends: str
    goal: int = 0
    loop_from: int | None = None

    @property
    def states(self) -> list[tuple[int, int]]:
        return [r.state for r in self.rounds] + [self.end]


def losing_initial_state(strategy: TargetStrategy) -> tuple[int, int] | None:
    """The first initial state outside W (None when the spec is realizable)."""
    for a, v in strategy.game.initial_states():
        if strategy.losing(a, v):
            return a, v
    return None


def counter_play(strategy: TargetStrategy, start: tuple[int, int], max_rounds: int = 200
                 ) -> CounterPlay:
    """The target's strategy against the agent's best defence from the losing state ``start``."""
    agent, value = start
    goal = strategy.memory(agent, value)
    rounds: list[Round] = []
    seen: dict[tuple[int, int, int], int] = {}
    while True:
        if strategy.violated(agent, value):
            return CounterPlay(start, rounds, (agent, value), "violation", goal)
        key = (agent, value, goal)
        if key in seen:
            return CounterPlay(start, rounds, (agent, value), "loop", goal, seen[key])
        if len(rounds) >= max_rounds:
            return CounterPlay(start, rounds, (agent, value), "cut", goal)
        seen[key] = len(rounds)
        old_rank = strategy.rank[agent, value]
        v2, goal = strategy.move(agent, value, goal)
        a2 = strategy.defence(agent, v2)
        rounds.append(Round(agent, value, v2, a2))
        agent, value = a2, v2
        if strategy.rank[agent, value] < old_rank:  # a new rank: a new goal to avoid
            goal = strategy.memory(agent, value, goal)
            seen.clear()


@dataclass
class Escape:
    """A round of the counter-tree in which the target leaves the agent's sight: from
    (agent, value) its move ends in the belief ``value_next``; ``hidden`` are the target's
    successor locations hidden from the agent."""

    agent: int
    value: int
    value_next: int
    hidden: np.ndarray
    replies: np.ndarray  # the agent's best defences after the escape


@dataclass
class CounterTree:
    """The states the target's strategy meets against every best defence (module docstring),
    at most ``limit`` of them (``complete`` when none was left out), and its escapes."""

    states: set[tuple[int, int]]
    escapes: list[Escape]
    violations: list[tuple[int, int]]
    complete: bool
    rounds: list[Round] = field(default_factory=list)


def counter_tree(strategy: TargetStrategy, start: tuple[int, int], limit: int = 3000,
                 defences: int = 8) -> CounterTree:
    """Breadth-first over the target's strategy and up to ``defences`` best agent defences per
    state, from ``start``."""
    game = strategy.game
    n = game.n
    frontier = [(start[0], start[1], strategy.memory(*start))]
    seen = {frontier[0]}
    escapes: list[Escape] = []
    violations: list[tuple[int, int]] = []
    rounds: list[Round] = []
    complete = True
    while frontier:
        nxt = []
        for agent, value, goal in frontier:
            if strategy.violated(agent, value):
                violations.append((agent, value))
                continue
            v2, goal2 = strategy.move(agent, value, goal)
            replies = strategy.best_defences(agent, v2)[:defences]
            if v2 >= n:
                hidden = np.flatnonzero(game.target_successors(value) & ~game.agent_vis[agent])
                escapes.append(Escape(agent, value, v2, hidden, replies))
            for a2 in replies.tolist():
                rounds.append(Round(agent, value, v2, a2))
                g2 = strategy.memory(a2, v2, goal2) \
                    if strategy.rank[a2, v2] < strategy.rank[agent, value] else goal2
                s = (int(a2), int(v2), int(g2))
                if s in seen:
                    continue
                if len(seen) >= limit:
                    complete = False
                    continue
                seen.add(s)
                nxt.append(s)
        frontier = nxt
    return CounterTree({(a, v) for a, v, _ in seen}, escapes, violations, complete, rounds)
