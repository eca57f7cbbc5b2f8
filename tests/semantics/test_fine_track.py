"""A simulation tracked on the fine map (synth.plan.fine_track): the theorem on honest abstractions,
its violations on a cheating one, and the exact belief against its definition."""

from __future__ import annotations

import contextlib
import io

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage
from support import random_grid, with_arena
from test_soundness import make_problem, visibility_by_exists

from synth.cli.simulate import fine_run, fine_summary, simulate_problem
from synth.model.fine_view import FineView
from synth.model.visibility import visible_from
from synth.solve.explicit import solve_problem


def _simulate(problem, sol, target: str, baseline: bool, seed: int = 0, steps: int = 30):
    with contextlib.redirect_stderr(io.StringIO()):
        res, _ = simulate_problem(problem, sol, steps=steps, target=target, gain="auto",
                                  baseline=baseline, seed=seed)
    return res


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 60), st.sampled_from([(8, 10), (10, 12)]), st.integers(1, 2),
       st.sampled_from(["random", "flee", "evasive"]), st.booleans())
def test_an_honest_abstraction_keeps_the_requirement_on_the_fine_map(seed, shape, k, target,
                                                                       baseline):
    """The abstraction theorem on simulated runs: every tracked step of a run from W keeps
    p^psi_k on the fine map and the concrete belief inside the abstract one."""
    problem = make_problem(random_grid(seed, *shape, 0.3), block=2, va=1,
                           objective=f"always belief <= {k}")
    sol = solve_problem(problem)
    if not sol.realizable:
        return
    res = _simulate(problem, sol, target, baseline, seed)
    fine = res.to_json()["fine_map"]
    assert fine["held"] is True and fine["violations"] == 0, fine
    assert fine["untracked"] is None and fine["steps_tracked"] == res.steps + 1
    assert fine["max_hidden_units"] <= k


def test_a_cheating_visibility_is_caught_on_the_fine_map():
    """Visibility by "exists" (the abstract agent sees a block when it sees one of its cells)
    is unsound: the fine run of a simulation finds a belief outside the abstract one and more
    hidden blocks than k, and its summary line says so."""
    grid = random_grid(27, 10, 12, 0.3)
    problem = make_problem(grid, block=2, va=1, objective="always belief <= 1")
    cheat = with_arena(problem, visibility_by_exists(grid, problem.arena))
    sol = solve_problem(cheat)
    assert sol.realizable
    fine = _simulate(cheat, sol, "random", baseline=True).to_json()["fine_map"]
    assert fine["held"] is False and fine["violations"] > 0
    text = " ".join(fine["first_violations"])
    assert "not inside the abstract one" in text and "G p_1" in text
    assert "violations of G p_1" in fine_summary(fine)
    assert not solve_problem(problem).realizable  # the honest game: no such win to simulate


def test_the_exact_belief_follows_its_definition():
    """One hidden round by hand: B' = (cells within s * v_t of B) minus what the agent's cell
    sees, and the target moves only to blocks its cell reaches."""
    grid = random_grid(5, 10, 12, 0.3)
    problem = make_problem(grid, block=2, va=1, objective="always belief <= 1")
    game = problem.game
    vantage = game.arena.coords * 2
    run = fine_run(problem, vantage, seed=1)
    assert run is not None
    fv: FineView = run.fv
    free = grid.free
    run.c = tuple(int(x) for x in np.argwhere(free)[-1])
    run.B = fv.singleton(run.c)
    moves = run.target_moves(np.arange(game.n))
    reach = ndimage.binary_dilation(fv.singleton(run.c), ndimage.generate_binary_structure(2, 1),
                                    iterations=run.target_reach, mask=free) | fv.singleton(run.c)
    assert set(moves.tolist()) == set(np.unique(fv.block_of[reach]).tolist())
    before = run.B.copy()
    run.advance(1, int(fv.block_of[run.c]), game.n_values - 1, game.init_agent)
    Va = visible_from(free, problem.agent_start_cell, problem.visibility)  # seen from a
    grown = ndimage.binary_dilation(before, ndimage.generate_binary_structure(2, 1),
                                    iterations=run.target_reach, mask=free) | before
    expected = fv.singleton(run.c) if Va[run.c] else grown & ~Va
    assert (run.B == expected).all()


def test_abstraction_none_is_not_tracked():
    """On ``abstraction none`` the game is the map: there is no fine run beside it."""
    from synth.compile.problem import load_problem

    problem = load_problem("specs/tiny_room.surv")
    assert fine_run(problem, problem.game.arena.coords) is None
