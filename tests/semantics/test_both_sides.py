"""Both sides of the verdict, the unit of k, and splits that never lose a won state
(docs/semantics.md: "The unit of k", "Both sides of the verdict", "Splits never lose a won
state").

On random small maps and random quadtrees of blocks: the must game's win and the may game's loss
agree with the explicit concrete game (no abstraction, the fine speeds, k counted in the
original blocks) whenever they decide; the refinement's ending equals the concrete verdict
whenever it is not a limit; a split closed under the agent's moves keeps every won state won;
the unit counts equal a brute force over sets."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from support import random_grid, random_tree

from synth.compile.problem import assemble_problem, load_problem
from synth.compile.spec import parse_spec
from synth.errors import SpecError
from synth.model.arena import grid_arena
from synth.model.game import hidden_unit_counts
from synth.model.grid import GridMap, save_ascii
from synth.refine.arena import ArenaBuilder
from synth.refine.cegar import (
    RefineOptions,
    RoundGames,
    _leaf_regions,
    agent_consistent,
    refine,
)
from synth.refine.quadtree import Quadtree
from synth.refine.specfile import refined_spec
from synth.solve.explicit import solve_problem

SPEC = """map "map.txt"
abstraction {abstraction}
agent speed {va} start ({ar}, {ac})
target speed {vt} start ({tr}, {tc})
belief partition {partition}
{unit}{objective}
"""


def specs(grid: GridMap, unit: int, va: int, vt: int, partition: str, objective: str
          ) -> tuple[Path, Path]:
    """The spec at ``abstraction block unit`` and its concrete game (no abstraction, speeds
    in cells, ``belief unit block unit``): agent on the first free cell, target on the last."""
    cells = np.argwhere(grid.free)
    d = Path(tempfile.mkdtemp(prefix="sides-"))
    save_ascii(grid, d / "map.txt")
    fmt = dict(ar=cells[0][0], ac=cells[0][1], tr=cells[-1][0], tc=cells[-1][1],
               partition=partition, objective=objective)
    (d / "a.surv").write_text(SPEC.format(abstraction=f"block {unit}", va=va, vt=vt, unit="",
                                          **fmt))
    (d / "c.surv").write_text(SPEC.format(abstraction="none", va=va * unit, vt=vt * unit,
                                          unit=f"belief unit block {unit}\n", **fmt))
    return d / "a.surv", d / "c.surv"


def concrete_truth(problem, c_path: Path) -> bool:
    """The concrete game's verdict, with the abstract spec's belief partition pulled back to
    the cells (every region a union of whole blocks: the concrete game of the theorem)."""
    conc = load_problem(c_path)
    block = -np.ones(problem.grid.height * problem.grid.width, dtype=np.int64)
    for b, m in enumerate(problem.arena.members):
        block[m] = b
    coords = conc.arena.coords
    regions = problem.game.regions[block[coords[:, 0] * problem.grid.width + coords[:, 1]]]
    conc = assemble_problem(conc.spec, conc.grid, conc.arena, conc.visibility, regions=regions)
    return bool(solve_problem(conc).realizable)


def tree_game(problem, builder: ArenaBuilder, tree: Quadtree, side: str):
    """The spec's game on the blocks of ``tree`` with k in the spec's own blocks, as the
    refinement builds it."""
    speeds = (int(problem.spec.agent_speed.value) * problem.block,
              int(problem.spec.target_speed.value) * problem.block)
    spec_r, _ = refined_spec(problem, speeds, "x.png", None, problem.spec.base_dir)
    arena, block_of_leaf = builder.arena(tree, "t", side=side)
    leaf_of_block = np.empty(arena.n, dtype=np.int64)
    leaf_of_block[block_of_leaf] = np.arange(tree.n)
    regions = _leaf_regions(problem, tree)[leaf_of_block]
    return assemble_problem(spec_r, problem.grid, arena, problem.visibility, regions=regions,
                            side=side), leaf_of_block


OBJECTIVES = ["always belief <= 1", "always belief <= 2", "always eventually belief <= 1",
              "always belief <= 2\nalways eventually belief <= 1"]


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(6, 10), st.sampled_from([2, 3]),
       st.integers(0, 3), st.sampled_from(["one", "grid 2 x 2"]), st.sampled_from(OBJECTIVES),
       st.integers(1, 2))
def test_both_one_sided_verdicts_agree_with_the_concrete_game(seed, size, unit, splits,
                                                              partition, objective, va):
    """A must win is a concrete win; a may loss is a concrete loss (any quadtree of blocks)."""
    grid = random_grid(seed, size, size, 0.25)
    a_path, c_path = specs(grid, unit, va, 1, partition, objective)
    problem = load_problem(a_path)
    truth = concrete_truth(problem, c_path)
    fine = grid_arena(grid, va * unit, unit)
    builder = ArenaBuilder(grid, fine)
    tree = random_tree(grid, np.random.default_rng(seed), unit, splits)
    must, _ = tree_game(problem, builder, tree, "must")
    may, _ = tree_game(problem, builder, tree, "may")
    must_wins = solve_problem(must).realizable
    may_wins = solve_problem(may).realizable
    if must_wins:
        assert truth
    if not may_wins:
        assert not truth
    assert may_wins or not must_wins  # the must game is never easier than the may game


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.integers(6, 10), st.sampled_from([2, 3]),
       st.sampled_from(["one", "grid 2 x 2"]), st.sampled_from(OBJECTIVES[:2]))
def test_the_refinement_ending_is_the_concrete_verdict(seed, size, unit, partition, objective):
    grid = random_grid(seed, size, size, 0.25)
    a_path, c_path = specs(grid, unit, 2, 1, partition, objective)
    problem = load_problem(a_path)
    truth = concrete_truth(problem, c_path)
    ref = refine(problem, RefineOptions(max_rounds=40))
    assert ref.ending in ("realizable", "unrealizable", "limit")
    if ref.ending != "limit":
        assert ref.realizable == truth
    else:
        assert ref.realizable is None
    if ref.ending == "unrealizable":
        assert ref.counterplay is not None and ref.counterplay.validated


def _cells(game, v: int) -> frozenset[int]:
    arena = game.arena
    return frozenset(int(c) for loc in np.flatnonzero(game.gamma(v))
                     for c in arena.members[loc])


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.integers(6, 11), st.sampled_from([2, 3, 4]),
       st.integers(1, 3), st.sampled_from(["one", "grid 2 x 2"]), st.sampled_from(OBJECTIVES[:2]))
def test_a_closed_split_never_loses_a_won_state(seed, size, unit, splits, partition,
                                                objective):
    """W after a split closed under the agent's moves contains every state related to a state
    of W before it: a refined agent block inside a winning one, with knowledge inside the
    winning one's (cells of gamma)."""
    grid = random_grid(seed, size, size, 0.2)
    a_path, _ = specs(grid, unit, 2, 1, partition, objective)
    problem = load_problem(a_path)
    builder = ArenaBuilder(grid, grid_arena(grid, 2 * unit, unit))
    rng = np.random.default_rng(seed)
    tree = random_tree(grid, rng, unit, 1)
    old, lob = tree_game(problem, builder, tree, "must")
    old_sol = solve_problem(old)
    cand = [i for i in range(tree.n) if tree.splittable(i)]
    if not cand:
        return
    pick = {int(i) for i in rng.choice(cand, size=min(len(cand), splits), replace=False)}
    new_tree, _ = tree.split(pick)
    new_tree, _ = agent_consistent(builder, RoundGames(tree, None, old, old_sol, lob),  # type: ignore[arg-type]
                                   new_tree)
    new, _ = tree_game(problem, builder, new_tree, "must")
    new_sol = solve_problem(new)
    og, ng = old.game, new.game
    old_block = {}
    for b, m in enumerate(old.arena.members):
        for c in m:
            old_block[int(c)] = b
    won = {}
    for A, w in np.argwhere(old_sol.winning):
        won.setdefault(int(A), []).append(_cells(og, int(w)))
    for a in range(ng.n):
        A = old_block[int(new.arena.members[a][0])]
        if A not in won:
            continue
        for v in range(ng.n_values):
            cv = _cells(ng, v)
            if any(cv <= cw for cw in won[A]):
                assert new_sol.winning[a, v], (a, v)
    if old_sol.realizable:
        assert new_sol.realizable


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.integers(3, 8), st.integers(1, 4), st.integers(1, 5))
def test_hidden_unit_counts_equal_a_brute_force(seed, n, regions, units):
    rng = np.random.default_rng(seed)
    v = rng.random((n, n)) < 0.5
    vis = v | v.T
    reg = rng.integers(0, regions, n)
    _, reg = np.unique(reg, return_inverse=True)
    m = int(reg.max()) + 1
    unit = rng.integers(0, units, n)
    beliefs = np.unique(rng.integers(1, 2 ** m, 6).astype(np.uint64))
    got = hidden_unit_counts(vis, reg, m, beliefs, unit)
    for i, mask in enumerate(beliefs):
        locs = [t for t in range(n) if int(mask) >> int(reg[t]) & 1]
        for a in range(n):
            want = len({int(unit[t]) for t in locs if not vis[a, t]})
            assert got[a, i] == want


def test_a_unit_finer_than_the_blocks_is_refused(tmp_path):
    grid = random_grid(3, 8, 8, 0.1)
    a_path, _ = specs(grid, 4, 1, 1, "one", "always belief <= 1")
    text = a_path.read_text().replace("belief partition one",
                                      "belief partition one\nbelief unit block 2")
    a_path.write_text(text)
    try:
        load_problem(a_path)
    except SpecError as exc:
        msg = str(exc)
        assert "finer than the abstraction" in msg and ":6:" in msg
    else:  # pragma: no cover
        raise AssertionError("a unit finer than the blocks was accepted")


def test_the_unit_statement_parses_and_is_given_once():
    base = ('map "m.txt"\nagent speed 1 start (0, 0)\ntarget speed 1 start (0, 1)\n'
            'always belief <= 1\n')
    for line, value in (("belief unit block 4", ("block", 4)),
                        ('belief unit blocks "u.png"', ("blocks", "u.png")),
                        ("belief unit cells", ("cells",))):
        assert parse_spec(base + line + "\n").unit.value == value
    try:
        parse_spec(base + "belief unit cells\nbelief unit block 2\n")
    except SpecError as exc:
        assert "given twice" in str(exc)
    else:  # pragma: no cover
        raise AssertionError("two units accepted")


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(6, 10), st.sampled_from([2, 3]),
       st.sampled_from(["one", "grid 2 x 2"]), st.sampled_from(OBJECTIVES))
def test_a_loop_at_its_limit_is_decided_by_the_concrete_game(seed, size, unit, partition,
                                                             objective):
    """One round and no fine-map step: where the loop stops at its limit, ``run`` solves the
    concrete game natively (synth/refine/concrete_game.py); its ending equals the explicit
    concrete game's verdict, a realizable one with its W certified, and ``concrete.surv`` is
    the user's requirement on the map itself."""
    from synth.refine.run import run
    from synth.solve.slugs_backend import NATIVE_BINARY

    if not NATIVE_BINARY.exists():
        return
    grid = random_grid(seed, size, size, 0.25)
    a_path, c_path = specs(grid, unit, 2, 1, partition, objective)
    problem = load_problem(a_path)
    truth = concrete_truth(problem, c_path)
    out = Path(tempfile.mkdtemp(prefix="concrete-"))
    res = run(problem, out, options=RefineOptions(max_rounds=1, fine_after=None, may=False),
              pictures=False)
    if res.refinement.ending != "limit":
        return  # decided in its one round
    assert res.concrete is not None
    assert res.ending in ("realizable", "unrealizable")
    assert res.realizable == truth
    if truth:
        assert res.concrete.certified is True and "certified" in res.proved_by
    written = load_problem(out / "concrete.surv")
    assert written.block is None and written.game.n == grid.n_free
    assert bool(solve_problem(written).realizable) == truth or partition != "one"
    j = res.to_json()
    assert j["ending"] == res.ending and j["loop_ending"] == "limit" and j["concrete"]
