"""The abstraction theorem of paper section VI, checked against the explicit concrete game."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from synth.check.soundness import check_soundness
from synth.model.abstraction import block_arena
from synth.model.game import block_regions
from synth.model.generators import arena_map, city_map


@settings(max_examples=12)
@given(st.integers(0, 50), st.sampled_from([2, 3]), st.integers(1, 3), st.integers(1, 2),
       st.booleans())
def test_abstract_win_is_concrete_win(seed, block, va, k, split_regions):
    fine = city_map(18, seed=seed)
    regions = None
    if split_regions:
        regions = block_regions(block_arena(fine, block, va, 1), 2, 2)
    report = check_soundness(fine, block, va, 1, k, agent_start=0, target_start=1,
                             regions=regions)
    assert report.sound, report
    assert report.violations == 0
    if report.abstract_realizable:
        assert report.concrete_realizable


def test_the_check_has_teeth():
    """An optimistic abstraction (visibility by "exists" instead of "for all": any pair visible)
    is unsound, and the check finds it."""
    fine = city_map(24, seed=0)
    honest = block_arena(fine, 2, 2, 1)
    report = check_soundness(fine, 2, 2, 1, 1, agent_start=0, target_start=1)
    assert report.sound and report.abstract_winning > 0
    import numpy as np

    from synth.model.visibility import visibility_table

    table = visibility_table(fine.free).matrix()
    members = [np.searchsorted(fine.free_cells(), m) for m in honest.members]
    some_pair = np.array([[table[np.ix_(a, b)].any() for b in members] for a in members])
    cheat = dataclasses.replace(honest, vis=some_pair)
    report = check_soundness(fine, 2, 2, 1, 1, agent_start=0, target_start=1, abstract=cheat)
    assert not report.sound and report.violations > 0


@pytest.mark.parametrize("seed", [0, 1])
def test_arena_case_study_scale_down(seed):
    """The case-study configuration (agent 3 blocks, target 1, k = 1, one region) on a 32x32
    arena with 4x4 blocks: sound, and the abstraction keeps a good share of the winning states."""
    fine = arena_map(32, block=4, seed=seed)
    report = check_soundness(fine, 4, 3, 1, 1, agent_start=0, target_start=1)
    assert report.sound
    assert 0.0 <= report.conservatism < 1.0


def _plays(fine, arena, k=1, plays=6, steps=30):
    from synth.check.concrete_play import concrete_plays
    from synth.model.game import build_game
    from synth.solve.explicit import solve_safety

    game = build_game(arena, k=k, agent_start=0, target_start=1)
    sol = solve_safety(game)
    assert sol.realizable
    return concrete_plays(fine, game, sol, 2, 1, k, plays=plays, steps=steps)


def test_concrete_plays_find_nothing_on_an_honest_abstraction():
    fine = city_map(24, seed=0)
    report = _plays(fine, block_arena(fine, 2, 2, 1))
    assert report.sound and report.steps == 6 * 30


def test_concrete_plays_catch_an_optimistic_abstraction():
    import numpy as np

    from synth.model.visibility import visibility_table

    fine = city_map(24, seed=0)
    honest = block_arena(fine, 2, 2, 1)
    table = visibility_table(fine.free).matrix()
    members = [np.searchsorted(fine.free_cells(), m) for m in honest.members]
    some_pair = np.array([[table[np.ix_(a, b)].any() for b in members] for a in members])
    cheat = dataclasses.replace(honest, vis=some_pair)
    report = _plays(fine, cheat, plays=8, steps=60)
    assert not report.sound and report.violations > 0 and report.first_violations
