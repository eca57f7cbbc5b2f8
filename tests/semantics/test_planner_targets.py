"""Target behaviours: the adversary is a real one (it wins wherever the game says it can), the
keyboard and scripted targets do what they are told."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import random_grid

from synth.errors import SynthError
from synth.model.arena import grid_arena
from synth.model.gain import exact_gain
from synth.model.game import block_regions, build_game
from synth.model.grid import GridMap
from synth.plan.episode import Episode, StillController
from synth.plan.shield import observe, target_moves
from synth.plan.targets import (
    EvasiveTarget,
    KeyboardTarget,
    ScriptedTarget,
    flee_target,
    make_target_policy,
)
from synth.solve.explicit import solve


class UnshieldedAgent:
    """Ignores W: a random legal move, or the move that stays longest outside the violation
    (the largest removed_at), which is the best an agent can do from a losing state."""

    def __init__(self, stubborn: bool) -> None:
        self.name = "unshielded"
        self.stubborn = stubborn

    def prepare(self, ep):
        return None

    def move(self, ep, value_next):
        succ = ep.game.agent_successors(ep.agent)
        if self.stubborn:
            return int(succ[np.argmax(ep.solution.removed_at[succ, value_next])]), None
        return int(ep.rng.choice(succ)), None


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 100_000), st.integers(3, 6), st.integers(4, 6), st.integers(1, 2),
       st.integers(1, 2), st.booleans(), st.booleans())
def test_adversary_forces_a_violation_from_a_losing_state(seed, h, w, va, k, coarse, stubborn):
    """From a losing initial state of G p_k the adversary's counter-strategy breaks p_k within
    removed_at rounds, whatever the (unshielded) agent does."""
    grid = random_grid(seed, h, w)
    arena = grid_arena(grid, va, 1)
    rng = np.random.default_rng(seed)
    a, t = (int(x) for x in rng.integers(0, arena.n, size=2))
    game = build_game(arena, k=k, agent_start=a, target_start=t,
                      regions=block_regions(arena, 2, 2) if coarse else None)
    sol = solve(game, "G")
    if sol.realizable:
        return
    ep = Episode(game, sol, grid, UnshieldedAgent(stubborn), K=3, seed=seed, guard=False)
    adversary = EvasiveTarget(sol, ep.views)
    rounds = int(sol.removed_at[ep.agent, ep.value])
    for _ in range(rounds):
        if ep.escaped:
            break
        ep.step(adversary(ep, ep.rng))
    assert ep.escaped


def test_adversary_minimises_the_best_gain_inside_w():
    """Inside W the adversary's move leaves the agent the least best gain over its shield
    (recomputed here with exact_gain on the full grid), on a map where its choice matters."""
    grid = random_grid(12, 7, 8, 0.2)
    arena = grid_arena(grid, 2, 1)
    a, t = (int(x) for x in np.random.default_rng(12).integers(0, arena.n, size=2))
    game = build_game(arena, k=1, agent_start=a, target_start=t)
    sol = solve(game)
    assert sol.realizable
    ep = Episode(game, sol, grid, StillController(sol), K=3, seed=0)
    adversary = EvasiveTarget(sol, ep.views)
    mattered = 0
    for _ in range(12):
        seen = np.zeros(grid.shape, dtype=bool)
        for x in ep.window:
            seen |= ep.views.visible(x)
        g = exact_gain(grid.free, seen)
        best = {}
        for t in target_moves(game, ep.target).tolist():
            v = observe(game, ep.agent, ep.value, t)
            succ = game.agent_successors(ep.agent)
            safe = succ[sol.winning[succ, v]]
            best[t] = max(g[tuple(arena.coords[x])] for x in safe.tolist())
        choice = adversary(ep, ep.rng)
        assert best[choice] == min(best.values())
        mattered += len(set(best.values())) > 1
        ep.step(choice)
    assert mattered > 0


def test_flee_target_prefers_hidden_then_far():
    grid = GridMap(np.ones((1, 7), dtype=bool), name="line")
    arena = grid_arena(grid, 1, 1)
    game = build_game(arena, k=6, agent_start=0, target_start=3)
    sol = solve(game)
    ep = Episode(game, sol, grid, StillController(sol), K=3, seed=0)
    assert flee_target(ep, ep.rng) == arena.location_of(0, 4)


def line_game():
    grid = GridMap(np.array([[True, True, False, True, True]]), name="wall")
    arena = grid_arena(grid, 1, 1)
    game = build_game(arena, k=4, agent_start=arena.location_of(0, 0),
                      target_start=arena.location_of(0, 1))
    sol = solve(game)
    return grid, arena, game, sol


def test_keyboard_target_reads_keys():
    grid, arena, game, sol = line_game()
    keys = io.StringIO("d\na\n\nd\nx\n")
    prompt = io.StringIO()
    kb = KeyboardTarget(keys, prompt)
    ep = Episode(game, sol, grid, StillController(sol), K=3, seed=0)
    got = []
    for _ in range(6):  # the wall, a move back, Enter, the wall, an unknown key, end of input
        t = kb(ep, ep.rng)
        got.append(tuple(int(x) for x in arena.coords[t]))
        ep.step(t)
    assert got == [(0, 1), (0, 0), (0, 0), (0, 1), (0, 1), (0, 1)]
    assert prompt.getvalue().count("move [w/a/s/d") == 6


def test_scripted_target_errors_name_the_line(tmp_path):
    grid, arena, game, sol = line_game()
    f = tmp_path / "t.txt"
    f.write_text("# a comment\n0 0\n0 4\n")
    policy = ScriptedTarget(str(f))
    ep = Episode(game, sol, grid, StillController(sol), K=3, seed=0)
    ep.step(policy(ep, ep.rng))
    with pytest.raises(SynthError) as err:
        policy(ep, ep.rng)
    assert f"{f}:3:1" in str(err.value) and "not a legal target move" in str(err.value)
    f.write_text("0 zero\n")
    with pytest.raises(SynthError, match="expected 'row col'"):
        ScriptedTarget(str(f))


def test_unknown_target_is_an_error():
    with pytest.raises(SynthError, match="unknown target"):
        make_target_policy("sneaky")
    with pytest.raises(ValueError):
        make_target_policy("evasive")
