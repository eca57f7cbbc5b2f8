"""Simulation of the patrol under the surveillance guard (paper VII-A, VII-B).

One round from the agent at l with knowledge b and the target truly at t:

1. at a decision point (no planned steps left) the planner picks a vantage point in R*(l, b) and
   its witness path (or the baseline follows a winning strategy that keeps still when it can);
   when R* is empty the patrolling agent reacts: after the target's move it takes the winning
   move of highest gain;
2. the target moves t -> t' (its policy); the observation is made from l: b' = "seen at t'" if
   vis(l, t'), else the belief successor of (l, b);
3. the agent takes the next planned step l' (or a strategy move).

With liveness goals (GF p_k, GF agent in R) the planner decides only at a state where the current
goal holds; between decision points the agent follows the GR(1) strategy's progress moves.  Plans
are finite and the strategy reaches the next goal in finitely many steps, so every goal still
holds infinitely often.

The runtime guard asserts that every visited state (l', b') is in W; a planned step that would
leave W is replaced by a strategy move and counted in ``guard_violations`` (R* makes this
impossible, so any count is a bug the caller should see).  Metrics: the receding gain of paper
VII-A on the vantage map (newly seen cells, not seen in the last K steps, over free cells, per
step) and the planner's decision times.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field

import numpy as np

from synth.model.gain import receding_gain
from synth.model.game import BeliefGame
from synth.model.grid import GridMap
from synth.plan.planner import Decision, PatrolPlanner, vantage_cells
from synth.plan.targets import TargetPolicy
from synth.solve.explicit import Solution


@dataclass
class SimulationResult:
    agent: list[int]
    target: list[int]
    values: list[int]
    decisions: list[tuple[int, Decision]]
    guard_violations: int
    receding: np.ndarray
    cells: np.ndarray = field(repr=False)

    @property
    def steps(self) -> int:
        return len(self.agent) - 1

    def to_json(self) -> dict:
        secs = [d.seconds for _, d in self.decisions]
        return {
            "steps": self.steps,
            "guard_violations": self.guard_violations,
            "receding_gain_sum": float(self.receding.sum()),
            "receding_gain_mean": float(self.receding.mean()) if len(self.receding) else 0.0,
            "decisions": len(self.decisions),
            "decision_seconds_median": statistics.median(secs) if secs else 0.0,
            "decision_seconds_max": max(secs) if secs else 0.0,
            "target_lost_steps": int(sum(1 for v in self.values if v >= len(self.cells))),
        }


def observe(game: BeliefGame, agent: int, value: int, target_next: int) -> int:
    """The successor value of (agent, value) when the target moved to ``target_next``."""
    succ = game.env_successors(agent, value)
    if game.arena.vis[agent, target_next]:
        v2 = target_next
    else:
        beliefs = succ[succ >= game.n]
        if len(beliefs) == 0:  # pragma: no cover - the target left its knowledge set
            raise AssertionError("target move inconsistent with the agent's knowledge")
        v2 = int(beliefs[0])
    if v2 not in set(succ.tolist()):  # pragma: no cover
        raise AssertionError("target move inconsistent with the agent's knowledge")
    return v2


def simulate(game: BeliefGame, solution: Solution, vantage_map: GridMap, steps: int,
             target_policy: TargetPolicy, planner: PatrolPlanner | None = None,
             K: int = 5, seed: int = 0, progress=None) -> SimulationResult:
    rng = np.random.default_rng(seed)
    W = solution.winning
    agent = game.init_agent
    starts = game.target_start
    target = int(rng.choice(starts))
    if len(starts) == 1:
        value = int(game.init_values[0])
    else:
        value = target if game.arena.vis[agent, target] else int(game.init_values[-1])
    agents, targets, values = [agent], [target], [value]
    decisions: list[tuple[int, Decision]] = []
    plan: list[int] = []
    guard = 0
    goal = 0
    for step in range(steps):
        at_goal = not solution.goal_ranks or solution.goal_ranks[goal][agent, value] <= 1
        if planner is not None and not plan and at_goal:
            if solution.goal_ranks:  # this goal holds now: the plan ends by pursuing the next
                goal = (goal + 1) % len(solution.goal_ranks)
            d = planner.decide(agent, value, agents)
            decisions.append((step, d))
            plan = list(d.path)
        target_next = target_policy(game, target, agent, rng)
        value_next = observe(game, agent, value, target_next)
        nxt = plan.pop(0) if plan else None
        if nxt is None or not W[nxt, value_next]:
            if nxt is not None:
                guard += 1
                plan = []
            if planner is not None and not solution.goal_ranks:
                moves = solution.safe_moves(agent, value_next)
                nxt = planner.reactive_move(agent, value_next, moves, agents)
            else:
                nxt = solution.agent_move(agent, value_next, goal=goal, value=value)
            if solution.goal_ranks and solution.goal_ranks[goal][agent, value] <= 1:
                goal = (goal + 1) % len(solution.goal_ranks)
        if not W[nxt, value_next]:
            guard += 1
        agent, value, target = int(nxt), int(value_next), int(target_next)
        agents.append(agent)
        targets.append(target)
        values.append(value)
        if progress is not None:
            progress(step + 1, steps)
    cells = vantage_cells(game, vantage_map)
    path = [tuple(cells[loc]) for loc in agents]
    rec = receding_gain(vantage_map.free, path, K)
    return SimulationResult(agents, targets, values, decisions, guard, rec, cells)
