"""The abstraction theorem of paper section VI, checked against the explicit concrete game, and the
check itself: claims, exact counts against brute force, and teeth (unsound rules are caught)."""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from support import membership, random_grid, with_arena

from synth.check.claims import (
    CERTIFIED,
    EXHAUSTIVE,
    NOT_CHECKED,
    SAMPLED,
    ClaimResult,
    verdict,
)
from synth.check.policy import CheckOptions, check_problem
from synth.check.soundness import (
    check_soundness,
    concrete_counterpart,
    related_pairs,
    relation,
)
from synth.compile.problem import load_problem
from synth.model.abstraction import block_arena
from synth.model.arena import grid_arena
from synth.model.game import block_regions, build_game
from synth.model.generators import arena_map, city_map
from synth.model.grid import GridMap, save_ascii

SPEC = """map "map.txt"
abstraction block {block}
agent speed {va} start {agent}
target speed 1 start {target}
belief partition {partition}
{objective}
collision {collision}
"""


def make_problem(grid: GridMap, block: int = 2, va: int = 1, objective: str = "always belief <= 1",
                 partition: str = "one", target: str | None = None, collision: str = "allowed"):
    """A problem on ``grid`` from a spec text (agent on the first free cell, target on the last
    unless ``target`` is a set)."""
    cells = np.argwhere(grid.free)
    d = Path(tempfile.mkdtemp(prefix="soundness-"))
    save_ascii(grid, d / "map.txt")
    agent = f"({cells[0][0]}, {cells[0][1]})"
    target = target or f"({cells[-1][0]}, {cells[-1][1]})"
    (d / "s.surv").write_text(SPEC.format(block=block, va=va, agent=agent, target=target,
                                          partition=partition, objective=objective,
                                          collision=collision))
    return load_problem(d / "s.surv")


def claims_of(out: dict) -> dict[str, dict]:
    return {c["claim"]: c for c in out["claims"]}


# the theorem on random maps -------------------------------------------------------------------
@settings(max_examples=12)
@given(st.integers(0, 50), st.sampled_from([2, 3]), st.integers(1, 3), st.integers(1, 2),
       st.booleans(), st.sampled_from(["G", "GF", "G+GF"]))
def test_abstract_win_is_concrete_win(seed, block, va, k, split_regions, objective):
    fine = city_map(18, seed=seed)
    regions = block_regions(block_arena(fine, block, va, 1), 2, 2) if split_regions else None
    report = check_soundness(fine, block, va, 1, k, agent_start=0, target_start=1,
                             regions=regions, objective=objective, k_live=k + 1)
    assert report.violations == 0, report
    assert report.related_pairs >= report.winning_pairs > 0 or report.abstract_winning == 0
    if report.abstract_realizable:
        assert report.concrete_realizable


@settings(max_examples=15)
@given(st.integers(0, 10_000), st.integers(4, 9), st.integers(4, 9), st.sampled_from([2, 3]),
       st.booleans())
def test_relation_equals_its_definition_on_cells(seed, h, w, block, finest):
    """R[v, w] iff gamma(v) lies inside the cells of gamma_psi(w), computed cell by cell; with one
    region per block, concrete beliefs inside one block relate to "seen at T"."""
    fine = random_grid(seed, h, w)
    abstract = block_arena(fine, block, 1, 1)
    if abstract.n < 2:
        return
    regions = block_regions(abstract, *abstract.shape) if finest else None
    game_psi = build_game(abstract, k=1, agent_start=0, target_start=list(range(abstract.n)),
                          regions=regions)
    conc = concrete_counterpart(fine, game_psi, grid_arena(fine, block, block))
    R = relation(game_psi, conc)
    cells_of = [np.isin(conc.block_of, np.flatnonzero(game_psi.gamma(x)))
                for x in range(game_psi.n_values)]
    for v in range(conc.game.n_values):
        g = conc.game.gamma(v)
        for x in range(game_psi.n_values):
            assert R[v, x] == bool(np.all(cells_of[x][g])), (v, x)


def test_beliefs_inside_one_block_are_related_pairs():
    """soundness.py used to leave out concrete beliefs lying in one block (related to "seen at
    T"): with one region per block they occur, and they are counted."""
    fine = city_map(12, seed=3)
    abstract = block_arena(fine, 2, 1, 1)
    game_psi = build_game(abstract, k=1, agent_start=0, target_start=list(range(abstract.n)),
                          regions=block_regions(abstract, *abstract.shape))
    conc = concrete_counterpart(fine, game_psi, grid_arena(fine, 2, 2))
    R = relation(game_psi, conc)
    n_c, n_a = conc.game.n, game_psi.n
    assert R[n_c:, :n_a].any()


@settings(max_examples=20)
@given(st.integers(0, 10_000), st.integers(0, 10_000))
def test_pair_counts_equal_brute_force(seed, wseed):
    """related_pairs counts pairs, violations and certified states exactly (random W on both
    sides, so violations occur)."""
    fine = random_grid(seed, 6, 6)
    abstract = block_arena(fine, 2, 1, 1)
    if abstract.n < 2:
        return
    game_psi = build_game(abstract, k=1, agent_start=0, target_start=list(range(abstract.n)),
                          regions=block_regions(abstract, 2, 2))
    conc = concrete_counterpart(fine, game_psi, grid_arena(fine, 2, 2))
    R = relation(game_psi, conc)
    rng = np.random.default_rng(wseed)
    w_psi = rng.random((game_psi.n, game_psi.n_values)) < 0.3
    w_c = rng.random((conc.game.n, conc.game.n_values)) < 0.7
    pc = related_pairs(w_psi, w_c, R, conc.block_of)
    related = winning = bad = 0
    certified = np.zeros_like(w_c)
    for a in range(conc.game.n):
        A = conc.block_of[a]
        for v in range(conc.game.n_values):
            for x in range(game_psi.n_values):
                if R[v, x]:
                    related += 1
                    winning += int(w_psi[A, x])
                    bad += int(w_psi[A, x] and not w_c[a, v])
                    certified[a, v] |= w_psi[A, x]
    assert (pc.related_pairs, pc.winning_pairs, pc.violations) == (related, winning, bad)
    assert pc.certified == certified.sum()
    if bad:
        A, x, a, v = pc.witness
        assert w_psi[A, x] and R[v, x] and not w_c[a, v] and conc.block_of[a] == A


# teeth: unsound rules are caught ------------------------------------------------------------
def agent_moves_by_exists(fine: GridMap, abstract, va: int):
    """The unsound agent rule: A -> A' when *some* cell of A has a move into A'."""
    P = membership(fine, abstract)
    fm = grid_arena(fine, va * abstract.block, 1).agent_moves.astype(float)
    moves = sp.csr_matrix((P.T @ fm @ P) > 0)
    moves.sort_indices()
    return dataclasses.replace(abstract, agent_moves=moves)


def visibility_by_exists(fine: GridMap, abstract):
    """The unsound visibility rule: vis_psi(A, T) when *some* pair of cells sees each other."""
    P = membership(fine, abstract)
    vis = grid_arena(fine, 1, 1).vis.astype(float)
    return dataclasses.replace(abstract, vis=np.asarray((P.T @ vis @ P) > 0))


RULE = {"agent": "abstraction rule: agent moves (for all cells of the block)",
        "visibility": "abstraction rule: visibility (for all pairs of cells)"}


@settings(max_examples=12)
@given(st.integers(0, 10_000), st.integers(5, 10), st.integers(5, 10), st.sampled_from([2, 3]),
       st.integers(1, 2), st.sampled_from(["agent", "visibility"]))
def test_the_check_catches_an_unsound_rule_on_random_maps(seed, h, w, block, va, cheat):
    """Agent moves or visibility by "exists" instead of "for all": wherever the cheat changes the
    abstract arena, the check reports its rule violated, sound = false, with a witness; the
    soundness claims' counts stay exact (equal to the brute force above), so whatever the
    concrete game refutes is reported."""
    fine = random_grid(seed, h, w, 0.3)
    problem = make_problem(fine, block=block, va=va)
    honest = problem.arena
    bad = (agent_moves_by_exists(fine, honest, va) if cheat == "agent"
           else visibility_by_exists(fine, honest))
    differs = ((bad.agent_moves != honest.agent_moves).nnz > 0 if cheat == "agent"
               else bool((bad.vis != honest.vis).any()))
    out = check_problem(with_arena(problem, bad), CheckOptions(plays=0))
    claim = claims_of(out)[RULE[cheat]]
    assert claim["status"] == EXHAUSTIVE
    assert claim["held"] is (not differs)
    if differs:
        assert out["sound"] is False and claim["violations"] > 0 and claim["counter_play"]
    honest_out = check_problem(problem, CheckOptions(plays=0))
    assert honest_out["sound"] is True, honest_out


def test_the_concrete_game_refutes_optimistic_visibility():
    """The soundness claim itself (not only the rule) fails for visibility by "exists", with a
    concrete counter-play that ends where the concrete label fails."""
    fine = city_map(24, seed=0)
    report = check_soundness(fine, 2, 2, 1, 1, agent_start=0, target_start=1)
    assert report.sound and report.abstract_winning > 0
    cheat = visibility_by_exists(fine, block_arena(fine, 2, 2, 1))
    report = check_soundness(fine, 2, 2, 1, 1, agent_start=0, target_start=1, abstract=cheat)
    assert not report.sound and report.violations > 0
    problem = with_arena(make_problem(fine, block=2, va=2), cheat)
    out = check_problem(problem, CheckOptions(plays=0))
    g = claims_of(out)["abstraction soundness: G p_1"]
    assert g["status"] == EXHAUSTIVE and g["held"] is False and g["violations"] > 0
    play = g["counter_play"]
    assert play["play"][0] == play["concrete_start"]
    assert play["ends"] == "the safety label fails at the last state"


@pytest.mark.parametrize("cheat", ["agent", "visibility"])
def test_concrete_plays_catch_both_cheats(cheat):
    """Sampled plays (the concrete game not solved) find both cheats on a map where they
    matter (the visibility cheat shows only on some plays: a sample, not a proof)."""
    fine = city_map(24, seed=0)
    problem = make_problem(fine, block=2, va=2, target="(0, 5)")
    va = 2
    bad = (agent_moves_by_exists(fine, problem.arena, va) if cheat == "agent"
           else visibility_by_exists(fine, problem.arena))
    out = check_problem(with_arena(problem, bad), CheckOptions(full="no", plays=8, steps=60))
    g = claims_of(out)["abstraction soundness: G p_1"]
    assert g["status"] == SAMPLED and g["held"] is False, g
    assert g["counter_play"]["failures"] and g["first_violations"]
    honest = check_problem(problem, CheckOptions(full="no", plays=8, steps=60))
    assert claims_of(honest)["abstraction soundness: G p_1"]["held"] is True


# claims and the verdict ---------------------------------------------------------------------
def test_verdict_needs_every_claim_exhaustive():
    ok = ClaimResult("a", EXHAUSTIVE, held=True)
    assert verdict([ok, ok]) is True
    assert verdict([ok, ClaimResult("b", SAMPLED, held=True)]) is None
    assert verdict([ok, ClaimResult("b", NOT_CHECKED, reason="why")]) is None
    assert verdict([ok, ClaimResult("b", SAMPLED, held=False, violations=1)]) is False
    assert verdict([]) is None
    with pytest.raises(ValueError):
        ClaimResult("c", NOT_CHECKED, held=True)
    with pytest.raises(ValueError):
        ClaimResult("c", EXHAUSTIVE)


def test_each_conjunct_and_the_whole_objective_is_a_claim():
    fine = city_map(16, seed=1)
    problem = make_problem(fine, block=2, va=2, partition="grid 2 x 2", target="anywhere",
                           objective="always belief <= 12\nalways eventually belief <= 6\n"
                                     "region r = rect (0, 0) to (7, 7)\n"
                                     "always eventually agent in r")
    out = check_problem(problem, CheckOptions(plays=2, steps=5))
    names = [c["claim"] for c in out["claims"]]
    soundness = ["abstraction soundness: G p_12", "abstraction soundness: GF p_6",
                 "abstraction soundness: GF agent in r",
                 "abstraction soundness: the whole objective G p_12 & GF p_6 & GF agent in r"]
    if out["realizable"]:
        assert names[-5:] == soundness + ["every concrete initial state is won"]
    else:
        assert names[-4:] == soundness
    # the goals' claims are certified with their layers pulled back (one per goal)
    by_name = claims_of(out)
    for name, goals in zip(soundness, (0, 1, 1, 2), strict=True):
        c = by_name[name]
        assert c["status"] == CERTIFIED and c["held"], c
        assert len(c["layers"]) == goals
    assert all(c["status"] in (CERTIFIED, EXHAUSTIVE) and c["held"] for c in out["claims"])
    assert out["sound"] is True


def test_too_large_for_the_budget_is_sampled_and_unchecked():
    """Over the memory budget the soundness claim is sampled (plays x steps, how, why), and
    ``sound`` is null, not true; with no plays it is not checked."""
    problem = make_problem(city_map(16, seed=1), block=2, va=2)
    out = check_problem(problem, CheckOptions(plays=3, steps=7, memory_gib=0.01))
    g = claims_of(out)["abstraction soundness: G p_1"]
    assert g["status"] == SAMPLED and g["plays"] == 3 and g["steps"] <= 21 and g["how"]
    assert "budget" in g["reason"] and out["sound"] is None and out["verdict"] == "unchecked"
    out = check_problem(problem, CheckOptions(plays=0, memory_gib=0.01))
    g = claims_of(out)["abstraction soundness: G p_1"]
    assert g["status"] == NOT_CHECKED and "--plays 0" in g["reason"] and out["sound"] is None
    assert "budget" in g["reason"]


def test_forbidden_collisions_are_not_checked():
    problem = make_problem(city_map(16, seed=1), block=2, va=2, collision="forbidden")
    out = check_problem(problem, CheckOptions(plays=2, steps=5))
    g = claims_of(out)["abstraction soundness: G p_1"]
    assert g["status"] == NOT_CHECKED and "forbidden" in g["reason"] and out["sound"] is None


@pytest.mark.parametrize("family,seed", [("rooms", 0), ("city", 1), ("city", 0)])
def test_an_empty_abstract_region_is_exhaustive_and_vacuous(family, seed):
    """Where the abstract winning region is empty (rooms 0, city 1 with 4 x 4 blocks) and the
    concrete game is not solved, the claim holds on every case there is: none."""
    from synth.model.generators import rooms_map

    fine = (rooms_map if family == "rooms" else city_map)(16, seed=seed)
    problem = make_problem(fine, block=4, va=1, target="anywhere")
    out = check_problem(problem, CheckOptions(plays=0, full="no"))
    g = claims_of(out)["abstraction soundness: G p_1"]
    vacuous = (family, seed) in (("rooms", 0), ("city", 1))
    assert (g["status"], g["held"]) == ((EXHAUSTIVE, True) if vacuous else (CERTIFIED, True))
    if vacuous:
        assert g["method"] == "empty abstract winning region" and g["winning_pairs"] == 0
    else:
        assert g["states"] > 0 and "certificate" in g["method"]
    out = check_problem(problem, CheckOptions(plays=0, full="no", certificate=False))
    g = claims_of(out)["abstraction soundness: G p_1"]
    assert (g["status"], g["held"]) == ((EXHAUSTIVE, True) if vacuous else (NOT_CHECKED, None))
    solved = claims_of(check_problem(problem, CheckOptions(plays=0, certificate=False)))[
        "abstraction soundness: G p_1"]
    assert solved["method"] == "explicit concrete game" and solved["held"] is True
    assert (solved["winning_pairs"] == 0) == vacuous


def test_case_study_configuration_scaled_down():
    """The case-study configuration (agent 3 blocks, target 1, k = 1, one region) on a 32x32
    arena with 4x4 blocks: every claim exhaustive and held."""
    problem = make_problem(arena_map(32, block=4, seed=0), block=4, va=3)
    out = check_problem(problem, CheckOptions(plays=0, cross_check="concrete"))
    assert out["sound"] is True and 0.0 <= out["conservatism"] < 1.0
    by_name = claims_of(out)
    cert = by_name["abstraction soundness: G p_1"]
    cross = by_name["abstraction soundness: G p_1 (cross-check: concrete game solved)"]
    assert cert["status"] == CERTIFIED and cross["status"] == EXHAUSTIVE
    # the certified states are exactly the concrete states related to a winning abstract one
    assert cert["states"] == cross["certified"]


def test_a_reason_shared_by_several_methods_is_said_once():
    """first_applicable joins the methods' reasons, each said once."""
    from synth.check.claims import NOT_CHECKED, Skip, first_applicable

    same = Skip("the abstract winning region is symbolic")
    res = first_applicable("c", [lambda: same, lambda: Skip("other"), lambda: same])
    assert res.status == NOT_CHECKED
    assert res.reason == "the abstract winning region is symbolic; other"
