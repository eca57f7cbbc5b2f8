"""The explanation of an unrealizable spec (docs/explanation.md), on random small maps and specs.

The counter-play is a real play of the game from an initial state (every target move is an
environment successor, every agent move an agent successor), it never enters W, and for ``G``
objectives it ends in the first state violating p_k (for GR(1) goals: a violation of the safety
part, or a lasso on which the avoided goal never holds).  The least k is least: the spec with
that k is realizable and with k - 1 it is not, both built from the spec text and solved from
scratch.  Each reported flip flips: the spec with that one line changed is realizable.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st
from support import SPECS, random_grid

from synth.compile.problem import build_problem, load_problem
from synth.compile.spec import load_spec
from synth.errors import SynthError
from synth.explain import explain
from synth.explain.cells import MapCells
from synth.model.grid import GridMap, save_ascii
from synth.solve.explicit import solve_problem
from synth.solve.slugs_backend import NATIVE_BINARY

SPEC = """map "map.txt"
abstraction {abstraction}
agent speed {va} start ({ar}, {ac})
target speed {vt} start ({tr}, {tc})
visibility {visibility}
belief partition {partition}
collision {collision}
{objective}
{goal}
{camera}
"""


def spec_text(grid: GridMap, p: dict) -> str:
    cells = np.argwhere(grid.free)
    t = cells[p["target_cell"] % len(cells)]
    k = p["k"]
    objective = {"G": f"always belief <= {k}", "GF": f"always eventually belief <= {k}",
                 "G+GF": f"always belief <= {k}\nalways eventually belief <= 1"}[p["objective"]]
    goal = ""
    if p["goal"]:
        r, c = cells[len(cells) // 2]
        goal = f"always eventually agent in {{({r}, {c})}}"
    text = SPEC.format(abstraction=p["abstraction"], va=p["va"], vt=p["vt"], ar=cells[0][0],
                       ac=cells[0][1], tr=t[0], tc=t[1], visibility=p["visibility"],
                       partition=p["partition"], objective=objective, goal=goal,
                       collision=p.get("collision", "allowed"), camera=p.get("camera", ""))
    if "agent2" in p:  # one more agent (explain's team flip): a team of two named agents
        first = f"agent speed {p['va']} start ({cells[0][0]}, {cells[0][1]})"
        text = text.replace(first, f"agent a1 speed {p['va']} start ({cells[0][0]}, "
                                   f"{cells[0][1]})\nagent a2 speed {p['va']} start "
                                   f"{p['agent2']}")
    return text


def write(grid: GridMap, p: dict, folder: Path) -> Path:
    save_ascii(grid, folder / "map.txt")
    path = folder / f"s{abs(hash(tuple(sorted(p.items())))) % 10**8}.surv"
    path.write_text(spec_text(grid, p))
    return path


def realizable(grid: GridMap, p: dict, folder: Path) -> bool:
    spec = load_spec(write(grid, p, folder))
    return bool(solve_problem(build_problem(spec, command="solve")).realizable)


# biased towards unrealizable specs: a slow agent, a short sight, the tightest bounds
params = st.fixed_dictionaries({
    "abstraction": st.sampled_from(["none", "none", "block 2"]),
    "va": st.integers(1, 2), "vt": st.integers(1, 2),
    "visibility": st.sampled_from(["los", "permissive range 1", "permissive range 2"]),
    "partition": st.sampled_from(["one", "one", "grid 2 x 2"]),
    "objective": st.sampled_from(["G", "G", "G", "GF", "G+GF"]),
    "k": st.sampled_from([1, 1, 2]), "goal": st.booleans(),
    "target_cell": st.integers(0, 10**6),
    "collision": st.sampled_from(["allowed", "allowed", "forbidden"]),
})


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10_000), st.integers(4, 8), st.integers(4, 8), params)
def test_the_counter_play_is_a_real_losing_play(seed, h, w, p) -> None:
    grid = random_grid(seed, h, w)
    with tempfile.TemporaryDirectory() as d:
        try:
            problem = load_problem(write(grid, p, Path(d)))
        except SynthError:  # a spec the random map cannot hold (one location)
            assume(False)
        ex = explain(problem, None, budget=0.0)  # pictures: tests/cli/test_explain.py
        sol = solve_problem(problem)
        assert ex.realizable == bool(sol.realizable)
        game = problem.game
        event("realizable" if ex.realizable else f"unrealizable, {ex.play.ends}")
        if ex.realizable:
            assert ex.play is None and ex.pictures == []
            return
        play = ex.play
        assert play is not None
        assert play.start in game.initial_states()
        for r in play.rounds:
            assert r.value_next in game.env_successors(r.agent, r.value).tolist()
            assert r.agent_next in game.agent_successors(r.agent).tolist()
        for (a, v), r in zip(play.states[1:], play.rounds, strict=True):
            assert (a, v) == (r.agent_next, r.value_next)
        assert not any(sol.winning[a, v] for a, v in play.states)
        safe = problem.safety()
        if problem.objective == "G" and not problem.goals:
            assert play.ends == "violation"
        if play.ends == "violation":
            assert safe is not None and not safe[play.end]
            assert all(safe[s] for s in play.states[:-1])
            if not ex.reason.collision:
                assert ex.reason.unseen > problem.k
        elif play.ends == "loop":
            assert play.states[play.loop_from] == play.end
            _, mask = problem.liveness()[play.goal]
            assert not any(mask[s] for s in play.states[play.loop_from:])
        # the escape is in map cells: free cells, hidden from the agent in its round
        cells = MapCells(problem)
        for r, c in cells.cells(ex.reason.escape):
            assert grid.free[r, c]
        if ex.reason.escape_round is not None:
            rnd = play.rounds[ex.reason.escape_round - 1]
            assert rnd.value < game.n <= rnd.value_next
            assert not game.arena.vis[rnd.agent, ex.reason.escape].any()


G_PARAMS = st.fixed_dictionaries({
    "abstraction": st.sampled_from(["none", "block 2"]), "va": st.just(1),
    "vt": st.integers(1, 2), "visibility": st.sampled_from(["los", "permissive range 1"]),
    "partition": st.sampled_from(["one", "grid 2 x 2"]),
    "objective": st.sampled_from(["G", "G", "G+GF"]), "k": st.sampled_from([1, 1, 2]),
    "goal": st.booleans(), "target_cell": st.integers(0, 10**6),
})


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10_000), st.integers(4, 7), st.integers(4, 7), G_PARAMS)
def test_least_k_is_least_and_every_flip_flips(seed, h, w, p) -> None:
    grid = random_grid(seed, h, w)
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        try:
            problem = load_problem(write(grid, p, folder))
        except SynthError:
            assume(False)
        ex = explain(problem, None, budget=0.8)
        s = ex.search
        event(f"least k {s.least_k_status}, {len(s.flips)} flips")
        if s.least_k_status == "found":
            assert realizable(grid, {**p, "k": s.least_k}, folder)
            if s.least_k > 1:
                assert not realizable(grid, {**p, "k": s.least_k - 1}, folder)
            if ex.realizable:
                assert s.least_k <= p["k"]
            else:
                assert s.least_k > p["k"]
        elif s.least_k_status == "none":
            assert not ex.realizable
            assert not realizable(grid, {**p, "k": problem.game.n}, folder)
        for f in s.flips:
            change = {"k": {"k": f.value}, "k_live": None,
                      "block": {"abstraction": f"block {f.value}"},
                      "partition": {"partition": f.value},
                      "agent speed": {"va": f.value}, "target speed": {"vt": f.value},
                      "camera": {"camera": f"camera at {f.value}"},
                      "cameras": {"camera": "\n".join(f"camera at {c}"
                                                       for c in str(f.value).split(" + "))},
                      "agent": {"agent2": f.value},
                      }[f.parameter]
            if change is None:
                continue  # k_live is fixed at 1 by the template
            assert realizable(grid, {**p, **change}, folder), f
            # the target's speed is not proven monotone: its flip is never called the least
            assert not (f.least and f.parameter == "target speed"), f
            if f.least and f.parameter in ("agent speed", "target speed"):
                nearer = f.value - 1 if f.parameter == "agent speed" else f.value + 1
                key = {"agent speed": "va", "target speed": "vt"}[f.parameter]
                assert not realizable(grid, {**p, key: nearer}, folder)


def test_tiny_ring_least_k_is_seven_as_its_spec_says() -> None:
    problem = load_problem(SPECS / "tiny_ring.surv")
    ex = explain(problem, None, budget=0.5)
    assert not ex.realizable and ex.least_k == 7
    assert ex.play is not None and ex.play.ends == "violation"
    assert "7 > k = 6" in ex.words


def test_tiny_ring_flips_by_a_finer_partition_and_the_spec_text_agrees(tmp_path) -> None:
    """The flips of tiny_ring.surv, each applied to the spec's text and solved from scratch."""
    problem = load_problem(SPECS / "tiny_ring.surv")
    ex = explain(problem, None, budget=5.0)
    text = (SPECS / "tiny_ring.surv").read_text().replace('"maps/', f'"{SPECS}/maps/')
    lines = {"k": ("always belief <= 6", "always belief <= {}"),
             "partition": ("belief partition one", "belief partition {}"),
             "agent speed": ("agent speed 1", "agent speed {}"),
             "camera": ("always belief", "camera at {}\nalways belief"),
             "agent": ("agent speed 1 start (0, 0)",
                       "agent a1 speed 1 start (0, 0)\nagent a2 speed 1 start {}")}
    found = {f.parameter for f in ex.search.flips}
    assert {"k", "camera", "partition"} <= found
    for f in ex.search.flips:
        old, new = lines[f.parameter]
        path = tmp_path / f"{f.parameter.replace(' ', '_')}.surv"
        path.write_text(text.replace(old, new.format(f.value)))
        flipped = build_problem(load_spec(path), command="solve")  # a team for "agent"
        assert solve_problem(flipped).realizable, f
    assert not solve_problem(load_problem(SPECS / "tiny_ring.surv")).realizable


@pytest.mark.skipif(not NATIVE_BINARY.exists(), reason="the native solver is not built")
def test_no_counter_play_without_the_explicit_solver_and_it_says_why() -> None:
    problem = load_problem(SPECS / "tiny_ring.surv")
    ex = explain(problem, None, backend="native")
    assert not ex.realizable and ex.play is None and ex.search is None
    out = ex.to_json()
    assert out["counterplay_drawn"] is False and out["least_k"] is None
    assert "No counter-play was drawn" in out["reason"] and out["pictures"] == []


def test_two_cameras_when_no_single_camera_flips(tmp_path) -> None:
    """A map where every single camera candidate was solved unrealizable and a pair of them
    flips: the flip is "two more cameras", and the spec with both is realizable."""
    grid = random_grid(15, 8, 9, 0.3)
    p = {"abstraction": "none", "va": 2, "vt": 1, "visibility": "permissive range 3",
         "partition": "one", "objective": "G", "k": 2, "goal": False, "target_cell": 105,
         "collision": "allowed"}
    ex = explain(load_problem(write(grid, p, tmp_path)), None, budget=30)
    singles = [t for t in ex.search.trials if t.parameter == "camera"]
    assert singles and all(t.realizable is False for t in singles)
    (flip,) = [f for f in ex.search.flips if f.parameter == "cameras"]
    assert flip.change().startswith("two more cameras at ") and not flip.least
    lines = "\n".join(f"camera at {c}" for c in str(flip.value).split(" + "))
    assert realizable(grid, {**p, "camera": lines}, tmp_path)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 9), st.integers(2, 9))
def test_the_speed_ceiling_bounds_the_diameter(seed, h, w) -> None:
    """diameter_bound is at least every shortest path between two cells of one component, so
    the agent's moves at that speed equal those at any higher one (the search stops there)."""
    from scipy.sparse.csgraph import shortest_path

    from synth.explain.search import diameter_bound
    from synth.model.moves import reach_within

    grid = random_grid(seed, h, w, 0.35)
    bound = diameter_bound(grid.free)
    one = reach_within(grid.free, 1).astype(float)
    dist = shortest_path(one, unweighted=True)
    finite = dist[np.isfinite(dist)]
    assert bound >= (finite.max() if len(finite) else 0)
    assert (reach_within(grid.free, bound) != reach_within(grid.free, bound + 7)).nnz == 0
