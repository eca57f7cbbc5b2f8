"""Every shipped spec parses, builds, and has its documented verdict (explicit solver)."""

from __future__ import annotations

import pytest
from support import SPECS

from synth.compile import load_problem, load_spec, parse_spec
from synth.compile.problem import build_problem
from synth.solve.explicit import solve_problem

VERDICTS = {
    "tiny_ring.surv": False,
    "tiny_room.surv": True,
    "tiny_corridor.surv": True,
    "city_blocks.surv": True,
    "city_patrol.surv": False,
    "rooms_quadrants.surv": False,
    "case_study_team.surv": True,
    "tiny_ring_team.surv": True,
}


def test_every_shipped_spec_has_a_verdict() -> None:
    shipped = {p.name for p in SPECS.glob("*.surv")}
    # the case studies are solved in tests/expected/test_compile_native.py and
    # docs/symbolic-scale.md (the concrete one takes minutes on the native solver); the two
    # agents' case study (5.7 x 10^8 states) in bench/bench_team.py and docs/teams.md
    assert shipped == set(VERDICTS) | {"case_study.surv", "case_study_concrete.surv",
                                       "case_study_two_agents.surv",
                                       "case_study_decentralized.surv"}


def test_the_decentralized_case_study_holds_its_global_claim() -> None:
    """Four agents, one per quadrant of the case-study arena, alarm lines on the borders: every
    premise holds and every local game is won (docs/teams.md, "Decentralized synthesis")."""
    from synth.solve.decentralized import solve_decentralized

    problem = build_problem(load_spec(SPECS / "case_study_decentralized.surv"),
                            command="solve", joint=False)
    out = solve_decentralized(problem)
    assert out["claim"] == "holds", out
    assert len(out["local_games"]) == 4
    assert out["joint"]["status"] == "not checked"


def test_the_concrete_case_study_is_the_block_case_study_in_cells() -> None:
    block = load_problem(SPECS / "case_study.surv")
    spec = parse_spec((SPECS / "case_study_concrete.surv").read_text(),
                      str(SPECS / "case_study_concrete.surv"))
    assert spec.block is None or spec.block.value is None
    assert int(spec.agent_speed.value) == 4 * int(block.spec.agent_speed.value)
    assert int(spec.target_speed.value) == 4 * int(block.spec.target_speed.value)
    assert spec.map_path.value == block.spec.map_path.value and spec.k == block.k


@pytest.mark.parametrize("name", sorted(VERDICTS))
def test_verdict(name: str) -> None:
    problem = build_problem(load_spec(SPECS / name), command="solve")
    assert solve_problem(problem).realizable is VERDICTS[name]


def test_ring_least_realizable_bound_is_7() -> None:
    text = (SPECS / "tiny_ring.surv").read_text()
    for k, want in ((6, False), (7, True)):
        t = text.replace("always belief <= 6", f"always belief <= {k}")
        p = build_problem(parse_spec(t, str(SPECS / "tiny_ring.surv")))
        assert solve_problem(p).realizable is want


def test_constructs_reach_the_game() -> None:
    room = load_problem(SPECS / "tiny_room.surv")
    assert room.game.collision == "forbidden"
    corridor = load_problem(SPECS / "tiny_corridor.surv")
    assert corridor.objective == "GF" and len(corridor.goals) == 1
    assert corridor.patrol_window == 3
    assert corridor.planner == {"steps": 20, "gain": "exact", "target": "evasive", "seed": 7}
    city = load_problem(SPECS / "city_patrol.surv")
    assert city.objective == "G+GF" and city.arena.shape == (16, 16) and city.game.n_regions == 4
    # corner = block (15, 0) + two cells of block (0, 15): only the whole block is a goal
    assert city.goals[1].mask.sum() == 1
    rooms = load_problem(SPECS / "rooms_quadrants.surv")
    # the scripted target's file is resolved from the spec's folder, and it exists
    moves = SPECS / "rooms_quadrants_moves.txt"
    assert rooms.game.n_regions == 4 and rooms.planner["target"] == f"scripted:{moves}"
    from synth.plan.targets import ScriptedTarget

    assert len(ScriptedTarget(str(moves)).cells) > 10


def test_the_team_case_study_needs_its_camera() -> None:
    """case_study_team.surv is the case study on the shared real map with one camera: without
    the camera line the same spec is unrealizable (the agent alone)."""
    path = SPECS / "case_study_team.surv"
    text = "\n".join(ln for ln in path.read_text().splitlines()
                     if not ln.startswith("camera at"))
    alone = build_problem(parse_spec(text, str(path)))
    assert not alone.visibility.sensed and alone.spec.cameras == []
    assert solve_problem(alone).realizable is False
