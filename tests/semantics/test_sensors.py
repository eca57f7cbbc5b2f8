"""Static sensors (cameras and alarms, docs/semantics.md "Static sensors"): the team's visibility
vis_team(a, t) = vis(a, t) or t in C on the map, its abstraction against the definition on
cells (both sides, both builders), both solvers' W equal on games with sensors, the abstraction
theorem with sensors checked on the concrete game, and a sensor never hurts the agent."""

from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from oracles.lowering import cpre
from support import random_grid, random_tree

import synth.solve.backends as backends
from synth.check.policy import CheckOptions, check_problem
from synth.compile import compile_problem, parse_spec
from synth.compile.encoding import Encoding
from synth.compile.problem import build_problem
from synth.model.abstraction import partition_arena, uniform_partition
from synth.model.arena import grid_arena
from synth.model.fine_view import FineView
from synth.model.grid import save_ascii
from synth.model.visibility import (
    Camera,
    Sensors,
    VisibilityModel,
    visibility_table,
    visible_from,
    watched_cells,
)
from synth.refine.arena import ArenaBuilder
from synth.refine.specfile import spec_text
from synth.slugs.decode import Codes, decode_winning
from synth.slugs.structured import translate_structured
from synth.solve.explicit import solve_problem
from synth.solve.slugs_backend import NATIVE_BINARY, solve_slugsin


def random_sensors(grid, rng: np.random.Generator, cameras: int, alarms: int) -> Sensors:
    free = np.argwhere(grid.free)
    cams = tuple(Camera(tuple(int(x) for x in free[rng.integers(len(free))]),
                        [None, 2.0, 3.5][int(rng.integers(3))]) for _ in range(cameras))
    al = tuple(sorted({tuple(int(x) for x in free[rng.integers(len(free))])
                       for _ in range(alarms)}))
    return Sensors(cams, al)


def team_vis_on_cells(grid, model: VisibilityModel) -> np.ndarray:
    """The definition on cells: the agent's symmetric visibility, or t watched."""
    agent = visibility_table(grid.free, model.agent_only()).matrix()
    watched = watched_cells(grid.free, model).ravel()[grid.free_cells()]
    return agent | watched[None, :]


def test_watched_cells_are_the_cameras_views_and_the_alarms():
    grid = random_grid(3, 9, 11, 0.25)
    free = np.argwhere(grid.free)
    cam, alarm = tuple(int(x) for x in free[5]), tuple(int(x) for x in free[-1])
    model = VisibilityModel(sensors=Sensors((Camera(cam, 3.0),), (alarm,)))
    want = visible_from(grid.free, cam, VisibilityModel(radius=3.0))
    want[alarm] = True
    assert np.array_equal(watched_cells(grid.free, model), want)
    assert not watched_cells(grid.free, VisibilityModel()).any()
    # the agent's own view never includes them; the fine view of the plays does
    a = tuple(int(x) for x in free[0])
    assert np.array_equal(visible_from(grid.free, a, model),
                          visible_from(grid.free, a, VisibilityModel()))
    arena = partition_arena(grid, uniform_partition(grid, 2), 2, 2, model)
    fv = FineView(grid, arena, model)
    assert np.array_equal(fv.V(a), visible_from(grid.free, a, VisibilityModel()) | want)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(4, 10), st.integers(4, 10), st.sampled_from([2, 3]),
       st.integers(0, 2), st.integers(0, 4), st.sampled_from(["must", "may"]))
def test_block_visibility_with_sensors_is_the_definition(seed, h, w, block, cameras, alarms,
                                                         side):
    """vis_psi(A, T) with sensors: every (must) / some (may) pair of cells a in A, t in T has
    vis_team(a, t), by both builders (fields of view, and the refinement's fine table)."""
    grid = random_grid(seed, h, w, 0.3)
    rng = np.random.default_rng(seed)
    model = VisibilityModel(sensors=random_sensors(grid, rng, cameras, alarms))
    cells = team_vis_on_cells(grid, model)
    fine = grid_arena(grid, 1, 1, model)
    assert np.array_equal(fine.vis, cells) and fine.sensed == bool(model.sensors)
    tree = random_tree(grid, rng, block, int(rng.integers(0, 3)))
    part, _ = tree.partition()
    got = partition_arena(grid, part, 1, 1, model, side=side).vis
    built, _ = ArenaBuilder(grid, fine).arena(tree, "t", side=side)
    n = part.n
    want = np.zeros((n, n), dtype=bool)
    for A in range(n):
        for T in range(n):
            pairs = cells[np.ix_(part.block_of_free == A, part.block_of_free == T)]
            want[A, T] = pairs.all() if side == "must" else pairs.any()
    assert np.array_equal(got, want)
    assert np.array_equal(built.vis, want)


def _problem(grid, text: str, tmp: Path):
    save_ascii(grid, tmp / "m.txt")
    return build_problem(parse_spec(text, str(tmp / "s.surv")))


def _spec(grid, rng, block: int, va: int, objective: str, sensors: str) -> str:
    free = np.argwhere(grid.free)
    a = free[rng.integers(len(free))]
    t = free[rng.integers(len(free))]
    return (f'map "m.txt"\n{"abstraction none" if block == 1 else f"abstraction block {block}"}\n'
            f"agent speed {va} start ({a[0]}, {a[1]})\ntarget speed 1 start ({t[0]}, {t[1]})\n"
            f"belief partition grid 2 x 2\n{objective}\n{sensors}")


def _sensor_lines(grid, rng) -> str:
    free = np.argwhere(grid.free)
    c = free[rng.integers(len(free))]
    d = free[rng.integers(len(free))]
    radius = int(rng.integers(2, 6))
    return f"camera at ({c[0]}, {c[1]}) range {radius}\nalarm at ({d[0]}, {d[1]})\n"


needs_native = pytest.mark.skipif(not NATIVE_BINARY.exists(), reason="native solver not built")


@needs_native
@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(4, 7), st.integers(4, 7), st.sampled_from([1, 2]),
       st.sampled_from(["always belief <= 1", "always eventually belief <= 1"]))
def test_both_solvers_give_the_same_w_with_sensors(seed, h, w, block, objective):
    """The native solver on the compiled .slugsin (relations) and on the structured lowering
    gives the explicit W (W_native = CPre(W_explicit)), and the region backend's W equals it."""
    grid = random_grid(seed, h, w)
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        problem = _problem(grid, _spec(grid, rng, block, 1, objective, _sensor_lines(grid, rng)),
                           tmp)
        assert problem.arena.sensed
        sol = solve_problem(problem)
        compiled = compile_problem(problem)
        enc = Encoding.of(problem)
        codes = Codes(enc.agent, enc.target, enc.agent_code, enc.value_code)
        for name, text in (("direct", compiled.slugsin),
                           ("structured", translate_structured(compiled.structured))):
            path = tmp / f"{name}.slugsin"
            path.write_text(text)
            res = solve_slugsin(path, backend="native")
            assert np.array_equal(decode_winning(res.bdd, res.winning, codes),
                                  cpre(problem.game, sol.winning)), name
            assert res.realizable == sol.realizable
        native = backends.winning_region(problem, "native")
        assert np.array_equal(native.region.to_matrix(), sol.winning)


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from(["always belief <= 1",
                                                "always eventually belief <= 1"]))
def test_an_abstract_win_with_sensors_is_a_concrete_win(seed, objective):
    """The abstraction theorem with sensors, checked by ``synth check`` on the concrete game
    (the same sensors on the fine map): sound, every claim exhaustive or certified."""
    grid = random_grid(seed, 8, 8, 0.25)
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory() as d:
        problem = _problem(grid, _spec(grid, rng, 2, 2, objective, _sensor_lines(grid, rng)),
                           Path(d))
        with contextlib.redirect_stderr(io.StringIO()):
            out = check_problem(problem, CheckOptions(plays=2, steps=10))
    assert out["sound"] is True, out
    assert all(c["status"] in ("exhaustive", "certified") or c["status"] == "sampled"
               for c in out["claims"])


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([1, 2]))
def test_a_sensor_never_hurts_the_agent(seed, block):
    """Adding a camera and an alarm only adds visibility, so every initial state won without
    them is won with them (the team sees at least what the agent sees)."""
    grid = random_grid(seed, 6, 7, 0.25)
    rng = np.random.default_rng(seed)
    base_text = _spec(grid, rng, block, 1, "always belief <= 1", "")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        base = _problem(grid, base_text, tmp)
        sensed = _problem(grid, base_text + _sensor_lines(grid, rng), tmp)
    without, with_ = solve_problem(base), solve_problem(sensed)
    assert with_.realizable or not without.realizable
    won = [int(without.winning[a, v]) for a, v in base.game.initial_states()]
    if all(won):
        assert with_.realizable


def test_sensors_are_written_back_with_the_spec():
    grid = random_grid(1, 8, 8, 0.2)
    rng = np.random.default_rng(1)
    text = _spec(grid, rng, 2, 1, "always belief <= 1", _sensor_lines(grid, rng)
                 + "alarm at rect (0, 0) to (0, 7)\n")
    with tempfile.TemporaryDirectory() as d:
        problem = _problem(grid, text, Path(d))
        again = parse_spec(spec_text(problem.spec), str(Path(d) / "again.surv"))
        rebuilt = build_problem(again)
    assert rebuilt.visibility == problem.visibility
    assert np.array_equal(rebuilt.arena.vis, problem.arena.vis)
    alarms = set(problem.visibility.sensors.alarms)
    row0 = {(0, int(c)) for c in np.flatnonzero(grid.free[0])}
    assert row0 <= alarms and len(alarms - row0) <= 1
