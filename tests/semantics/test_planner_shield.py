"""The shield: no planner leaves W, against every target behaviour, on random maps and specs.

The target's moves are drawn by hypothesis (any behaviour at all), played by the adversary, or
enumerated exhaustively to a small depth; the states visited are checked against W directly
(the dense matrix, not through the planner's own queries)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import random_grid

from synth.model.arena import grid_arena
from synth.model.gain import exact_gain
from synth.model.game import block_regions, build_game
from synth.plan.episode import Episode, PaperController, RecedingController, StillController
from synth.plan.planner import PatrolPlanner
from synth.plan.receding import RecedingPlanner, RecedingSettings
from synth.plan.targets import EvasiveTarget, random_target
from synth.solve.explicit import solve

SMALL = RecedingSettings(horizon=3, beam=4)


def exact(free, seen, cand):
    return exact_gain(free, seen, cand)


def winning_game(seed: int, h: int, w: int, va: int, k: int, objective: str, regions: int):
    """A random game whose initial state is winning (None if no start pair is)."""
    grid = random_grid(seed, h, w)
    arena = grid_arena(grid, va, 1)
    rng = np.random.default_rng(seed)
    for _ in range(6):
        a, t = (int(x) for x in rng.integers(0, arena.n, size=2))
        part = block_regions(arena, regions, regions) if regions > 1 else None
        game = build_game(arena, k=k, agent_start=a, target_start=t, regions=part)
        sol = solve(game, objective, k_live=k if objective != "G" else None)
        if sol.realizable:
            return grid, game, sol
    return None


def controllers(game, sol, grid, K=3):
    return [
        RecedingController(RecedingPlanner(game, sol.winning, grid, None, K=K,
                                           settings=SMALL), sol),
        PaperController(PatrolPlanner(game, sol.winning, grid, exact, K=K), sol),
        StillController(sol),
    ]


def assert_in_w(ep: Episode, W: np.ndarray) -> None:
    for a, v in zip(ep.agents, ep.values, strict=True):
        assert W[a, v], (a, v)
    for here, nxt in zip(ep.agents, ep.agents[1:], strict=False):
        assert nxt in set(ep.game.agent_successors(here).tolist())
    assert ep.guard_violations == 0


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.integers(3, 6), st.integers(3, 6), st.integers(1, 2),
       st.integers(1, 3), st.sampled_from(["G", "GF", "G+GF"]), st.sampled_from([1, 2]),
       st.lists(st.integers(0, 1000), min_size=12, max_size=12))
def test_no_planner_leaves_w_whatever_the_target_does(seed, h, w, va, k, objective, regions,
                                                       choices):
    found = winning_game(seed, h, w, va, k, objective, regions)
    if found is None:
        return
    grid, game, sol = found
    for ctrl in controllers(game, sol, grid):
        ep = Episode(game, sol, grid, ctrl, K=3, seed=seed)
        for c in choices:
            moves = ep.legal_target_moves()
            ep.step(int(moves[c % len(moves)]))
        assert_in_w(ep, sol.winning)


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000), st.integers(3, 6), st.integers(3, 6), st.integers(1, 2),
       st.integers(1, 3), st.sampled_from(["G", "G+GF"]))
def test_no_planner_leaves_w_against_the_adversary(seed, h, w, va, k, objective):
    found = winning_game(seed, h, w, va, k, objective, 1)
    if found is None:
        return
    grid, game, sol = found
    for ctrl in controllers(game, sol, grid):
        ep = Episode(game, sol, grid, ctrl, K=3, seed=seed)
        adversary = EvasiveTarget(sol, ep.views)
        for _ in range(15):
            ep.step(adversary(ep, ep.rng))
        assert_in_w(ep, sol.winning)


def test_every_target_behaviour_to_depth_four():
    """All target behaviours of four rounds, enumerated, against the receding planner, on a
    game where the shield has work to do (some agent moves from visited states leave W)."""
    found = winning_game(5, 4, 5, 2, 1, "G", 1)
    assert found is not None
    grid, game, sol = found
    leaves, excluded = 0, 0

    def explore(prefix: list[int]) -> None:
        nonlocal leaves, excluded
        ctrl = RecedingController(RecedingPlanner(game, sol.winning, grid, None, K=3,
                                                  settings=SMALL), sol)
        ep = Episode(game, sol, grid, ctrl, K=3, seed=0, target=int(game.target_start[0]))
        for t in prefix:
            ep.step(t)
            succ = game.agent_successors(ep.agents[-2])
            excluded += int((~sol.winning[succ, ep.value]).sum())
        assert_in_w(ep, sol.winning)
        if len(prefix) == 4:
            leaves += 1
            return
        for t in ep.legal_target_moves().tolist():
            explore(prefix + [t])

    explore([])
    assert leaves >= 3**4
    assert excluded > 0


@pytest.mark.parametrize("choices", [[0] * 30, list(range(30))])
def test_liveness_goals_keep_being_visited_by_the_receding_planner(choices):
    """G p_12 and GF agent at (1, 0), GF agent at (3, 9): free patrol between goal visits must
    not starve the goals; both corners are visited again and again."""
    from synth.model.grid import parse_ascii

    grid = parse_ascii("..........\n..##..##..\n..........\n..##..##..\n..........\n")
    arena = grid_arena(grid, 3, 1)
    goals = []
    for rc in ((1, 0), (3, 9)):
        m = np.zeros(arena.n, dtype=bool)
        m[arena.location_of(*rc)] = True
        goals.append(m)
    game = build_game(arena, k=12, agent_start=arena.location_of(2, 4),
                      target_start=arena.location_of(2, 5))
    sol = solve(game, "G", agent_goals=goals)
    assert sol.realizable
    ctrl = RecedingController(RecedingPlanner(game, sol.winning, grid, None, K=3), sol,
                              patrol_steps=4)
    ep = Episode(game, sol, grid, ctrl, K=3, seed=2)
    for i in range(120):
        moves = ep.legal_target_moves()
        ep.step(int(moves[choices[i % len(choices)] % len(moves)]))
    assert_in_w(ep, sol.winning)
    for m in goals:
        visits = [i for i, a in enumerate(ep.agents) if m[a]]
        assert len(visits) >= 3, visits


def test_random_target_is_a_target_move():
    found = winning_game(3, 5, 5, 2, 1, "G", 1)
    assert found is not None
    grid, game, sol = found
    ep = Episode(game, sol, grid, StillController(sol), K=3, seed=0)
    for _ in range(20):
        t = random_target(ep, ep.rng)
        assert t in set(ep.legal_target_moves().tolist())
        ep.step(t)
