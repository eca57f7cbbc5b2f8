"""The explicit solver's strategies: the agent's keeps W, the target's forces a violation."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from support import random_grid

from synth.model.arena import grid_arena
from synth.model.game import block_regions, build_game
from synth.solve.explicit import UNREACHED, solve


def small_game(seed, h, w, va, k):
    grid = random_grid(seed, h, w)
    arena = grid_arena(grid, va, 1)
    return build_game(arena, k=k, agent_start=0, target_start=list(range(arena.n)),
                      regions=block_regions(arena, 2, 2))


@settings(max_examples=25)
@given(st.integers(0, 10_000), st.integers(3, 6), st.integers(3, 6), st.integers(1, 2),
       st.integers(1, 2), st.sampled_from(["G", "GF", "G+GF", "goals"]))
def test_target_counter_play_beats_any_agent(seed, h, w, va, k, objective):
    game = small_game(seed, h, w, va, k)
    goals = None
    if objective == "goals":
        mask = np.zeros(game.n, dtype=bool)
        mask[: max(1, game.n // 3)] = True
        goals, objective = [mask], "G+GF"
    sol = solve(game, objective, k_live=k, agent_goals=goals)
    rng = np.random.default_rng(seed)
    losing = np.argwhere(~sol.winning)
    for i in rng.choice(len(losing), size=min(4, len(losing)), replace=False) \
            if len(losing) else []:
        a, v = map(int, losing[i])

        def random_agent(loc, v2):
            return int(rng.choice(game.agent_successors(loc)))

        path = sol.counter_play(a, v, agent_policy=random_agent)
        for (a0, v0), (a1, v1) in zip(path, path[1:], strict=False):
            assert v1 in set(game.env_successors(a0, v0).tolist())
            assert a1 in set(game.agent_successors(a0).tolist())
        last = path[-1]
        if not sol.safe[last]:
            continue  # a safety violation
        # otherwise a lasso: the loop from the first visit of the last state avoids some goal
        first = path.index(last)
        assert first < len(path) - 1
        loop = path[first:]
        avoided = [j for j, g in enumerate(sol.goals) if not any(g[s] for s in loop)]
        assert avoided, "the loop visits every goal"


@given(st.integers(0, 10_000), st.integers(3, 6), st.integers(3, 6), st.integers(1, 2))
def test_env_ranks_are_the_complement_of_w(seed, h, w, va):
    game = small_game(seed, h, w, va, 1)
    for objective in ("G", "GF", "G+GF"):
        sol = solve(game, objective, k_live=1)
        rank, _ = sol.env_ranks() if objective != "G" else (sol.removed_at, None)
        assert np.array_equal(rank == UNREACHED, sol.winning)


@given(st.integers(0, 10_000), st.integers(3, 6), st.integers(3, 6), st.integers(1, 3))
def test_agent_strategy_keeps_w_and_reaches_goals(seed, h, w, va):
    game = small_game(seed, h, w, va, 1)
    mask = np.zeros(game.n, dtype=bool)
    mask[-1] = True
    sol = solve(game, "G+GF", k_live=1, agent_goals=[mask])
    rng = np.random.default_rng(seed)
    states = np.argwhere(sol.winning)
    if not len(states):
        return
    a, v = map(int, states[rng.integers(len(states))])
    goal, visits = 0, {0: 0, 1: 0}
    for _ in range(4 * game.n_states // max(1, game.n) + 40):
        v2 = int(rng.choice(game.env_successors(a, v)))
        if sol.goal_ranks[goal][a, v] <= 1:
            visits[goal] += 1
            goal = (goal + 1) % len(sol.goal_ranks)
        a = sol.agent_move(a, v2, goal=goal, value=v, prefer_stay=False)
        v = v2
        assert sol.winning[a, v]
    assert visits[0] + visits[1] > 0
