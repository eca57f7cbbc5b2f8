"""The paper's planner in simulation: W is never left, it beats standing still, and liveness
goals keep being visited."""

from __future__ import annotations

import numpy as np

from synth.model.arena import grid_arena
from synth.model.gain import exact_gain
from synth.model.game import build_game
from synth.model.grid import parse_ascii
from synth.plan.episode import PaperController, StillController
from synth.plan.planner import PatrolPlanner
from synth.plan.simulate import simulate
from synth.plan.targets import EvasiveTarget, flee_target, random_target
from synth.plan.views import ViewTable
from synth.solve.explicit import solve

MAP = parse_ascii(
    "..........\n"
    "..##..##..\n"
    "..........\n"
    "..##..##..\n"
    "..........\n"
)


def gain(free, seen, cand):
    return exact_gain(free, seen, cand)


def test_patrol_stays_in_w_and_beats_standing_still():
    arena = grid_arena(MAP, 3, 1)
    game = build_game(arena, k=1, agent_start=0, target_start=1)
    sol = solve(game, "G")
    assert sol.realizable
    views = ViewTable(MAP, arena.coords)
    for policy in (random_target, flee_target, EvasiveTarget(sol, views)):
        planner = PatrolPlanner(game, sol.winning, MAP, gain, K=3)
        res = simulate(game, sol, MAP, 40, policy, PaperController(planner, sol), K=3, seed=1)
        still = simulate(game, sol, MAP, 40, policy, StillController(sol), K=3, seed=1)
        assert res.guard_violations == 0 and still.guard_violations == 0
        assert all(sol.winning[a, v] for a, v in zip(res.agent, res.values, strict=True))
        assert len(res.decisions) > 0
        assert res.receding.sum() > still.receding.sum()


def test_liveness_goals_keep_being_visited():
    """G p_12 and GF agent at (1, 0), GF agent at (3, 9): patrolling between decisions must not
    starve the goals; both corners are visited again and again."""
    arena = grid_arena(MAP, 3, 1)
    goals = []
    for rc in ((1, 0), (3, 9)):
        m = np.zeros(arena.n, dtype=bool)
        m[arena.location_of(*rc)] = True
        goals.append(m)
    game = build_game(arena, k=12, agent_start=arena.location_of(2, 4),
                      target_start=arena.location_of(2, 5))
    sol = solve(game, "G", agent_goals=goals)
    assert sol.realizable
    planner = PatrolPlanner(game, sol.winning, MAP, gain, K=3)
    res = simulate(game, sol, MAP, 120, random_target, PaperController(planner, sol), K=3,
                   seed=2)
    assert res.guard_violations == 0
    assert all(sol.winning[a, v] for a, v in zip(res.agent, res.values, strict=True))
    for m in goals:
        visits = [i for i, a in enumerate(res.agent) if m[a]]
        assert len(visits) >= 3, visits
    assert len(res.decisions) > 0
