"""Refinement (CEGAR) of the spatial and the belief abstraction, and the soundness of non-uniform
blocks (docs/refinement.md, docs/semantics.md).

Properties on random small maps: the incremental arena of a quadtree equals the partition arena
of the same blocks; a refinement only splits, and its blocks partition the free cells; the written
refined spec is the game the loop solved (same locations, verdict and W); refined abstractions,
and random non-uniform partitions, are checked sound exhaustively by ``synth check``'s policy,
and an unsound non-uniform abstraction is caught."""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from support import membership, random_grid, random_tree, with_arena

from synth.check.claims import CERTIFIED, EXHAUSTIVE
from synth.check.policy import CheckOptions, check_problem
from synth.compile.problem import build_problem, load_problem
from synth.compile.spec import load_spec
from synth.model.abstraction import label_partition, partition_arena
from synth.model.arena import grid_arena
from synth.model.grid import GridMap, save_ascii
from synth.refine.arena import ArenaBuilder
from synth.refine.cegar import RefineOptions, refine
from synth.refine.quadtree import Quadtree
from synth.refine.run import run
from synth.refine.specfile import label_colours, png_bytes
from synth.solve.explicit import solve_problem

SPEC = """map "map.txt"
abstraction {abstraction}
agent speed {va} start ({ar}, {ac})
target speed {vt} start ({tr}, {tc})
belief partition {partition}
{objective}
"""


def write_spec(grid: GridMap, abstraction: str, va: int = 2, vt: int = 1,
               partition: str = "one", objective: str = "always belief <= 1",
               folder: Path | None = None) -> Path:
    """A spec on ``grid``: agent on the first free cell, target on the last."""
    cells = np.argwhere(grid.free)
    d = folder or Path(tempfile.mkdtemp(prefix="refine-"))
    save_ascii(grid, d / "map.txt")
    path = d / "s.surv"
    path.write_text(SPEC.format(abstraction=abstraction, va=va, vt=vt, ar=cells[0][0],
                                ac=cells[0][1], tr=cells[-1][0], tc=cells[-1][1],
                                partition=partition, objective=objective))
    return path


# the quadtree's arena ------------------------------------------------------------------------
@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.integers(4, 11), st.integers(4, 11), st.sampled_from([2, 3, 4]),
       st.integers(0, 4), st.integers(1, 4), st.integers(1, 3))
def test_incremental_arena_equals_partition_arena(seed, h, w, unit, splits, va, vt):
    """ArenaBuilder (S(A), Z(B) per leaf, reused across splits) gives the arena
    partition_arena computes by fields of view and dilations, on every split of the way."""
    grid = random_grid(seed, h, w, 0.3)
    rng = np.random.default_rng(seed)
    builder = ArenaBuilder(grid, grid_arena(grid, va, vt))
    tree = Quadtree.uniform(grid, unit)
    for _ in range(splits + 1):
        got, block_of_leaf = builder.arena(tree, "t")
        part, _ = tree.partition()
        want = partition_arena(grid, part, va, vt)
        assert (got.agent_moves != want.agent_moves).nnz == 0
        assert (got.target_moves != want.target_moves).nnz == 0
        assert (got.vis == want.vis).all()
        assert (got.coords == want.coords).all()
        assert all((a == b).all() for a, b in zip(got.members, want.members, strict=True))
        tree = tree.split({int(i) for i in rng.choice(tree.n, size=min(tree.n, 2),
                                                      replace=False)})[0]


# the loop ------------------------------------------------------------------------------------
def leaves_cells(grid: GridMap, leaves) -> list[set[int]]:
    out = []
    for r0, c0, h, w in leaves:
        rr, cc = np.mgrid[r0:r0 + h, c0:c0 + w]
        flat = (rr * grid.width + cc).ravel()
        out.append({int(x) for x in flat if grid.free.ravel()[x]})
    return out


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(7, 12), st.sampled_from([2, 3, 4]),
       st.sampled_from(["one", "grid 2 x 2"]))
def test_refinement_only_splits_and_partitions_the_free_cells(seed, size, unit, partition):
    grid = random_grid(seed, size, size, 0.25)
    problem = load_problem(write_spec(grid, f"block {unit}", va=1, partition=partition))
    ref = refine(problem, RefineOptions(max_rounds=8))
    free = set(int(x) for x in grid.free_cells())
    assert len(ref.history) == len(ref.rounds) >= 1
    for leaves in ref.history:  # every round's blocks partition the free cells
        cells = leaves_cells(grid, leaves)
        assert all(cells)
        assert sum(len(c) for c in cells) == len(free) and set().union(*cells) == free
    for old, new in zip(ref.history, ref.history[1:], strict=False):  # only splits
        old_cells = leaves_cells(grid, old)
        for c in leaves_cells(grid, new):
            assert any(c <= o for o in old_cells)
    # regions only split too: every region of the last round lies inside one of the first's
    lab = ref.region_labels()
    orig = np.full(grid.shape, -1)
    for loc, m in enumerate(problem.arena.members):
        orig.ravel()[m] = problem.game.regions[loc]
    for q in np.unique(lab[lab >= 0]):
        assert len(np.unique(orig[lab == q])) == 1
    assert ref.problem.game.n == ref.tree.n
    assert ref.rounds[-1].realizable == ref.realizable == bool(ref.solution.realizable)


def soundness_only(problem) -> dict:
    """The check's claims without backend agreement (the explicit solution given, no slugs
    backend: the native compile of these map-sized game grids dominates the tests' time);
    every abstraction claim must be certified or exhaustive and hold."""
    out = check_problem(problem, CheckOptions(plays=0), solved=(solve_problem(problem), {}))
    claims = [c for c in out["claims"] if not c["claim"].startswith("backend agreement")]
    assert len(claims) >= 4
    assert all(c["status"] in (CERTIFIED, EXHAUSTIVE) and c["held"] for c in claims), out
    return out


def canonical(problem, winning: np.ndarray) -> set:
    """W as (agent's representative cell, the representative cells of the knowledge, seen)."""
    game, coords = problem.game, problem.arena.coords
    out = set()
    for a, v in np.argwhere(winning):
        locs = np.flatnonzero(game.gamma(int(v)))
        out.add((tuple(coords[a]), frozenset(tuple(coords[x]) for x in locs), bool(v < game.n)))
    return out


def example_11() -> GridMap:
    """A 12 x 12 random map where block 2 is unrealizable, the concrete game too (the may game
    proves it at once), and a refinement with belief-region splits is realizable."""
    return random_grid(11, 12, 12, 0.25)


def concrete_spec(spec_path: Path, unit: int, va: int, vt: int) -> Path:
    """The concrete game of a ``block unit`` spec written by :func:`write_spec`: no abstraction,
    the fine speeds, k counted in the original blocks (``belief unit block unit``)."""
    text = spec_path.read_text()
    text = text.replace(f"abstraction block {unit}", "abstraction none")
    text = text.replace(f"agent speed {va} ", f"agent speed {va * unit} ")
    text = text.replace(f"target speed {vt} ", f"target speed {vt * unit} ")
    text = text.replace("belief partition", f"belief unit block {unit}\nbelief partition")
    out = spec_path.with_name("concrete.surv")
    out.write_text(text)
    return out


def test_unrealizable_is_proved_with_a_concrete_counterplay():
    grid = example_11()
    spec_path = write_spec(grid, "block 2", va=2, vt=1, partition="one")
    truth = solve_problem(load_problem(concrete_spec(spec_path, 2, 2, 1)))
    assert not truth.realizable
    out = Path(tempfile.mkdtemp(prefix="refine-out-")) / "r"
    out.mkdir()
    res = run(load_problem(spec_path), out)
    ref = res.refinement
    assert ref.ending == "unrealizable" and res.realizable is False
    assert ref.counterplay is not None and ref.counterplay.validated
    assert ref.counterplay.hidden_units > ref.counterplay.k
    j = res.to_json()
    assert j["ending"] == "unrealizable" and j["realizable"] is False
    assert j["counterplay"] and Path(j["counterplay"]).exists()
    assert (out / "counterplay.png").exists()
    assert res.spec_agrees


def assert_units_counted(problem) -> None:
    """p^psi_1 of the sampled plays on a belief hiding one cell in each of two refined blocks
    of one unit: it holds (one unit), where counting the blocks would say it fails."""
    from synth.check.concrete_play import surveillance_label
    from synth.model.fine_view import FineView

    game = problem.game
    fv = FineView(problem.grid, problem.arena, problem.visibility)
    unit_of = fv.unit_grid(game.units)
    label = surveillance_label("G p_1", game.p(1), 1, game.units)
    by_blocks = surveillance_label("blocks", game.p(1), 1, None)
    for u in np.unique(game.units):
        blocks = np.flatnonzero(game.units == u)
        if len(blocks) < 2:
            continue
        cells = [tuple(np.argwhere(fv.block_of == b)[0]) for b in blocks[:2]]
        B = np.zeros_like(fv.free)
        for c in cells:
            B[c] = True
        for a in map(tuple, np.argwhere(fv.free)):
            if not (fv.V(a) & B).any():
                assert unit_of[cells[0]] == unit_of[cells[1]] == u
                assert label.holds(fv, a, B) and not by_blocks.holds(fv, a, B)
                return
    raise AssertionError("no unit with two refined blocks hidden from some cell")


def test_region_splits_reach_a_realizable_spec_and_the_written_spec_is_that_game():
    """With ``split_regions`` (a finer belief partition: the exact belief game's guarantee) the
    loop reaches a realizable spec; the written spec is that game."""
    grid = example_11()
    spec_path = write_spec(grid, "block 2", va=2, vt=1, partition="one")
    problem = load_problem(spec_path)
    assert not solve_problem(problem).realizable
    out = Path(tempfile.mkdtemp(prefix="refine-out-")) / "r"
    out.mkdir()
    res = run(problem, out, options=RefineOptions(split_regions=True))
    ref = res.refinement
    assert res.realizable and ref.ending == "realizable"
    assert all(r.may_realizable is None for r in ref.rounds)  # no may game with region splits
    assert any(r.split_blocks for r in ref.rounds) and any(r.split_regions for r in ref.rounds)
    assert ref.problem.game.n_regions > 1 and res.regions_path is not None
    assert res.spec_check is not None and res.spec_agrees
    # read back independently: same locations, verdict and W
    written = build_problem(load_spec(res.spec_path))
    sol = solve_problem(written)
    assert sol.realizable
    assert (written.arena.coords == ref.problem.arena.coords).all()
    assert canonical(written, sol.winning) == canonical(ref.problem, ref.solution.winning)
    assert written.spec.unit is not None and written.spec.unit.value == ("block", 2)
    # the refined abstraction is sound, every claim exhaustive
    chk = check_problem(written, CheckOptions(plays=0))
    assert chk["sound"] is True, chk
    assert all(c["status"] in (CERTIFIED, EXHAUSTIVE) for c in chk["claims"])
    # the sampled plays judge p^psi_k in the spec's unit too, not in the refined blocks
    chk = check_problem(written, CheckOptions(full="no", plays=6, steps=40))
    assert chk["sound"] is not False and all(c.get("violations", 0) == 0
                                              for c in chk["claims"]), chk
    assert_units_counted(written)
    j = res.to_json()
    assert j["k_counts"].startswith("the original spec's unit")
    assert {"realizable", "ending", "counterplay", "locations", "regions", "rounds", "seconds",
            "spec"} <= set(j)


@settings(max_examples=5, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([2, 3]), st.sampled_from(["one", "grid 2 x 2"]),
       st.sampled_from(["always belief <= 1", "always eventually belief <= 1",
                        "always belief <= 2\nalways eventually belief <= 1"]))
def test_any_refinement_writes_its_own_game_and_is_sound(seed, unit, partition, objective):
    """Whatever the verdict, the written spec is the loop's last game (same W), and its
    abstraction is checked sound exhaustively on the explicit concrete game."""
    grid = random_grid(seed, 10, 10, 0.25)
    problem = load_problem(write_spec(grid, f"block {unit}", va=2, vt=1, partition=partition,
                                      objective=objective))
    out = Path(tempfile.mkdtemp(prefix="refine-out-"))
    res = run(problem, out, options=RefineOptions(max_rounds=5), check_spec=False,
              pictures=False)
    written = build_problem(load_spec(res.spec_path))
    sol = solve_problem(written)
    ref = res.refinement
    assert sol.realizable == res.realizable
    assert canonical(written, sol.winning) == canonical(ref.problem, ref.solution.winning)
    soundness_only(written)


# non-uniform blocks: the checker on random partitions ----------------------------------------
def random_labels(grid: GridMap, rng: np.random.Generator, kind: str) -> np.ndarray:
    """A random partition of the map: a random quadtree, or random blobs (blocks of any shape,
    not even connected)."""
    if kind == "quadtree":
        return random_tree(grid, rng, int(rng.integers(2, 5)), 3).label_grid()
    n = int(rng.integers(2, max(3, grid.n_free // 3)))
    return rng.integers(0, n, size=grid.shape)


def blocks_spec(grid: GridMap, labels: np.ndarray, va: int, objective: str) -> Path:
    d = Path(tempfile.mkdtemp(prefix="blocks-"))
    (d / "b.png").write_bytes(png_bytes(label_colours(np.where(grid.free, labels, -1))))
    return write_spec(grid, 'blocks "b.png"', va=va, vt=1, objective=objective, folder=d)


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000), st.integers(5, 10), st.integers(5, 10),
       st.sampled_from(["quadtree", "blobs"]), st.integers(1, 3),
       st.sampled_from(["always belief <= 1", "always eventually belief <= 1"]))
def test_random_non_uniform_abstractions_are_sound(seed, h, w, kind, va, objective):
    grid = random_grid(seed, h, w, 0.3)
    rng = np.random.default_rng(seed)
    labels = random_labels(grid, rng, kind)
    problem = load_problem(blocks_spec(grid, labels, va, objective))
    assert problem.game.n == label_partition(grid, labels).n
    soundness_only(problem)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(6, 10), st.sampled_from(["quadtree", "blobs"]),
       st.integers(1, 3), st.sampled_from(["agent", "visibility"]))
def test_the_check_catches_a_broken_non_uniform_abstraction(seed, size, kind, va, cheat):
    """Agent moves or visibility by "exists" instead of "for all" on non-uniform blocks: where
    the cheat changes the arena, its rule is reported violated (exhaustive, with a witness) and
    sound is false; the honest abstraction is sound."""
    grid = random_grid(seed, size, size, 0.3)
    labels = random_labels(grid, np.random.default_rng(seed), kind)
    problem = load_problem(blocks_spec(grid, labels, va, "always belief <= 1"))
    honest = problem.arena
    P = membership(grid, honest)
    fine = grid_arena(grid, va, 1)
    if cheat == "agent":
        moves = sp.csr_matrix((P.T @ fine.agent_moves.astype(float) @ P) > 0)
        moves.sort_indices()
        bad = dataclasses.replace(honest, agent_moves=moves)
        differs = (bad.agent_moves != honest.agent_moves).nnz > 0
        rule = "abstraction rule: agent moves (for all cells of the block)"
    else:
        vis = np.asarray((P.T @ fine.vis.astype(float) @ P) > 0)
        bad = dataclasses.replace(honest, vis=vis)
        differs = bool((bad.vis != honest.vis).any())
        rule = "abstraction rule: visibility (for all pairs of cells)"
    bad_problem = with_arena(problem, bad)
    out = check_problem(bad_problem, CheckOptions(plays=0),
                        solved=(solve_problem(bad_problem), {}))
    claim = {c["claim"]: c for c in out["claims"]}[rule]
    assert claim["status"] == EXHAUSTIVE and claim["held"] is (not differs)
    if differs:
        assert out["sound"] is False and claim["violations"] > 0 and claim["counter_play"]
    soundness_only(problem)


def test_the_concrete_game_refutes_a_broken_non_uniform_visibility():
    """The soundness claim itself (not only the rule) fails for optimistic visibility on a
    refined quadtree, with a concrete witness."""
    grid = example_11()
    problem = load_problem(write_spec(grid, "block 2", va=2, vt=1))
    res = run(problem, Path(tempfile.mkdtemp(prefix="refine-out-")), check_spec=False,
              pictures=False, options=RefineOptions(split_regions=True))
    written = build_problem(load_spec(res.spec_path))
    P = membership(grid, written.arena)
    vis = np.asarray((P.T @ grid_arena(grid, 1, 1).vis.astype(float) @ P) > 0)
    bad = with_arena(written, dataclasses.replace(written.arena, vis=vis))
    out = check_problem(bad, CheckOptions(plays=0), solved=(solve_problem(bad), {}))
    g = {c["claim"]: c for c in out["claims"]}["abstraction soundness: G p_1"]
    assert g["status"] == EXHAUSTIVE and g["held"] is False and g["violations"] > 0


def test_a_sweep_point_with_the_refined_abstraction():
    """block = "refined" in a sweep's grid: the point's stages run on the refined game, whose
    figures equal synth refine's."""
    from synth.sweep.stages import PointTask, run_point

    grid = example_11()
    spec = write_spec(grid, "block 2", va=2, vt=1)
    figures = run_point(PointTask(str(spec), None, (("block", "refined"),), ("check",),
                                  backend="explicit", check=(("plays", 0),)))
    ref = refine(load_problem(spec))
    assert ref.ending == "unrealizable"  # proved by the may game (the must game loses)
    assert figures["block"] == "refined" and figures["realizable"] is False
    assert figures["refine_ending"] == "unrealizable"
    assert figures["locations"] == ref.problem.game.n
    assert figures["winning_states"] == ref.solution.winning_states
    assert figures["refine_rounds"] == len(ref.rounds) and figures["refine_stopped"] == ref.stopped
    assert figures["check_violations"] == 0 and figures["check_sampled"] == 0


def test_the_library_entry_gives_the_refined_problem(tmp_path):
    """run() for the main job: .problem is the refined game, .load_written() builds the file
    where it lies now (before the output folder is moved) with the same W."""
    grid = example_11()
    problem = load_problem(write_spec(grid, "block 2", va=2, vt=1))
    (tmp_path / "tmp").mkdir()
    res = run(problem, tmp_path / "tmp", final_dir=tmp_path / "elsewhere" / "final",
              check_spec=False, pictures=False)
    assert res.spec_path == tmp_path / "elsewhere" / "final" / "refined.surv"
    assert res.written_at == tmp_path / "tmp" / "refined.surv"
    written = res.load_written()
    sol = solve_problem(written)
    want = canonical(res.problem, res.refinement.solution.winning)
    assert canonical(written, sol.winning) == want
    assert "Refinement (CEGAR)" in res.markdown() and res.to_json()["spec"] == str(res.spec_path)


def test_a_round_over_the_explicit_limit_is_solved_natively(tmp_path, monkeypatch):
    """A round whose must game is over the explicit solver's limit is solved by the native
    solver: a win ends the loop as before (the same blocks and W as the explicit run), the
    written spec is read back natively; a loss there stops the loop at a named limit."""
    import pytest

    from synth.refine import cegar
    from synth.solve.slugs_backend import NATIVE_BINARY

    if not NATIVE_BINARY.exists():
        pytest.skip("native solver not built")
    problem = load_problem(write_spec(random_grid(51, 12, 12, 0.25), "block 2", va=2, vt=1))
    (tmp_path / "a").mkdir()
    explicit = run(problem, tmp_path / "a", pictures=False)
    assert explicit.realizable and len(explicit.refinement.rounds) > 1
    # every round but the last (the won one) fits the explicit solver
    monkeypatch.setattr(cegar, "EXPLICIT_LIMIT", explicit.refinement.rounds[-2].states)
    (tmp_path / "b").mkdir()
    native = run(problem, tmp_path / "b", pictures=False)
    last = native.refinement.rounds[-1]
    assert native.refinement.realizable and last.solver == "native"
    assert [r.solver for r in native.refinement.rounds[:-1]] == \
        ["explicit"] * (len(native.refinement.rounds) - 1)
    assert native.refinement.problem.game.n == explicit.refinement.problem.game.n
    assert canonical(native.problem, native.refinement.solution.winning) == \
        canonical(explicit.problem, explicit.refinement.solution.winning)
    check = native.spec_check
    assert check["same_verdict"] and check["same_winning_region"], check
    # a lost round over the limit: the loop stops at a named limit (the concrete game decides)
    monkeypatch.setattr(cegar, "EXPLICIT_LIMIT", problem.game.n_states)
    (tmp_path / "c").mkdir()
    stopped = run(problem, tmp_path / "c", pictures=False)
    assert stopped.refinement.realizable is None
    assert "the native solver says its must game loses" in stopped.refinement.stopped

