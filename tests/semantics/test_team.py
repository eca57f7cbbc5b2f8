"""Teams of agents: the joint game (docs/teams.md) against its definition and across solvers.

* a team of one is the single-agent game, array for array;
* the IR's team game equals an exact team game written from the definitions (tests/oracles/team);
* both lowerings (direct .slugsin, structured) describe the IR's team game state by state, and
  the native solver's W equals the explicit W (W_native = CPre(W_explicit));
* a second agent never loses a state the first agent wins alone (collisions allowed);
* a team spec is refused, with its position, by the commands that do not handle teams.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from oracles.lowering import check_slugsin, cpre
from oracles.team import ir_belief, team_safety
from support import random_grid

import synth.solve.backends as backends
from synth.cli import main
from synth.compile import compile_problem, parse_spec
from synth.compile.encoding import Encoding, manifest
from synth.compile.problem import build_problem
from synth.model.arena import grid_arena
from synth.model.game import build_game
from synth.model.grid import save_ascii
from synth.model.team import build_team
from synth.model.visibility import VisibilityModel
from synth.slugs.decode import Codes, decode_winning
from synth.slugs.structured import translate_structured
from synth.solve.explicit import solve, solve_problem
from synth.solve.slugs_backend import NATIVE_BINARY, solve_slugsin

needs_native = pytest.mark.skipif(not NATIVE_BINARY.exists(), reason="native solver not built")
collisions = st.sampled_from(["allowed", "forbidden"])


def _arena(grid, speed: int, radius: float | None):
    return grid_arena(grid, speed, 1, VisibilityModel("los", radius))


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 5), st.integers(2, 5), st.integers(1, 2),
       st.integers(1, 3), collisions)
def test_a_team_of_one_is_the_single_agent_game(seed, h, w, speed, k, collision):
    grid = random_grid(seed, h, w)
    arena = _arena(grid, speed, 2.5)
    regions = np.arange(arena.n) % 3
    tstart = np.arange(arena.n)
    single = build_game(arena, k=k, agent_start=0, target_start=tstart, regions=regions,
                        collision=collision)
    team = build_game(arena, k=k, agent_start=0, target_start=tstart, regions=regions,
                      collision=collision, team=build_team(["a"], [arena], collision))
    assert team.n_states == single.n_states
    assert np.array_equal(team.beliefs, single.beliefs)
    assert np.array_equal(team.env_ptr, single.env_ptr)
    assert np.array_equal(team.env_succ, single.env_succ)
    assert np.array_equal(team.safe, single.safe)
    assert np.array_equal(solve(team).winning, solve(single).winning)


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 3), st.integers(2, 4), st.integers(1, 2),
       st.integers(1, 2), collisions)
def test_the_team_game_is_the_exact_team_game(seed, h, w, speed2, k, collision):
    """W of the IR's team game (every location its own region: exact beliefs) equals W of the
    team game written from the definitions, state by state."""
    grid = random_grid(seed, h, w, 0.3)
    arenas = [_arena(grid, 1, 1.5), _arena(grid, speed2, None)]
    if collision == "forbidden" and arenas[0].n < 2:
        return
    team = build_team(["a1", "a2"], arenas, collision)
    game = build_game(arenas[0], k=k, agent_start=0, target_start=np.arange(arenas[0].n),
                      regions=np.arange(arenas[0].n), collision=collision, team=team)
    W = solve(game).winning
    exact, positions = team_safety(arenas, k, collision)
    assert [tuple(p) for p in team.positions.tolist()] == positions
    for p in range(game.n_agent):
        for v in range(game.n_values):
            assert W[p, v] == ((positions[p], ir_belief(game, v)) in exact), (p, v)


def _team_spec(grid, rng, objective: str, collision: str, partition: str = "one") -> str:
    free = np.argwhere(grid.free)
    a, b, t = (free[rng.integers(len(free))] for _ in range(3))
    if collision == "forbidden":
        while len(free) > 1 and (a == b).all():
            b = free[rng.integers(len(free))]
    goal = free[rng.integers(len(free))]
    goal_line = (f"always eventually agent in ({goal[0]}, {goal[1]})\n"
                 if rng.random() < 0.4 else "")
    return (f'map "m.txt"\nabstraction none\nvisibility los\n'
            f"agent a1 speed 1 start ({a[0]}, {a[1]}) range 1.5\n"
            f"agent a2 speed {int(rng.integers(1, 3))} start ({b[0]}, {b[1]})\n"
            f"target speed 1 start ({t[0]}, {t[1]})\nbelief partition {partition}\n"
            f"collision {collision}\n{objective}\n{goal_line}")


def _problem(grid, text: str, tmp: Path):
    save_ascii(grid, tmp / "m.txt")
    return build_problem(parse_spec(text, str(tmp / "s.surv")), command="compile")


objectives = st.sampled_from(["always belief <= 1", "always eventually belief <= 1",
                              "always belief <= 2\nalways eventually belief <= 1"])


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 3), st.integers(2, 3), objectives, collisions)
def test_both_lowerings_of_a_team_describe_its_game(seed, h, w, objective, collision):
    """Every section of the direct .slugsin and of the structured file, at every code of the
    team's variables and the target's, is the IR's (tests/oracles/lowering.py), and the GR(1)
    fixpoint in dd on each gives W = CPre(W_explicit)."""
    grid = random_grid(seed, h, w, 0.2)
    if grid.n_free < 2:
        return
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory() as d:
        problem = _problem(grid, _team_spec(grid, rng, objective, collision), Path(d))
        compiled = compile_problem(problem, structured=True)
        assert check_slugsin(problem, compiled.slugsin) == []
        assert check_slugsin(problem, translate_structured(compiled.structured)) == []


@needs_native
@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(3, 5), st.integers(3, 5), objectives, collisions,
       st.sampled_from(["one", "grid 2 x 2"]))
def test_the_native_solver_gives_the_explicit_w_of_a_team(seed, h, w, objective, collision,
                                                          partition):
    grid = random_grid(seed, h, w)
    if grid.n_free < 2:
        return
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        problem = _problem(grid, _team_spec(grid, rng, objective, collision, partition), tmp)
        assert problem.team is not None and problem.game.n_agent == problem.team.n_positions
        sol = solve_problem(problem)
        compiled = compile_problem(problem, structured=True)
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
        assert native.realizable == sol.realizable


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000), st.integers(3, 5), st.integers(3, 5), st.integers(1, 3))
def test_a_second_agent_never_loses_a_won_state(seed, h, w, k):
    """If the first agent wins (l, v) alone, the team wins ((l, l2), v) for every l2 (with
    collisions allowed the second agent only adds sight): W_single(l, v) implies
    W_team((l, l2), v), beliefs matched by their regions."""
    grid = random_grid(seed, h, w)
    a1, a2 = _arena(grid, 1, 1.5), _arena(grid, 1, 2.5)
    regions = np.arange(a1.n) % 2
    tstart = np.arange(a1.n)
    single = build_game(a1, k=k, agent_start=0, target_start=tstart, regions=regions)
    team = build_team(["a1", "a2"], [a1, a2])
    tgame = build_game(a1, k=k, agent_start=0, target_start=tstart, regions=regions, team=team)
    Ws, Wt = solve(single).winning, solve(tgame).winning
    for v in range(single.n_values):
        tv = v if v < single.n else tgame.value_of_mask(int(single.beliefs[v - single.n]))
        if tv < 0:
            continue  # that belief never arises with the team's sight
        won = np.flatnonzero(Ws[:, v])
        rows = Wt[:, tv].reshape(a1.n, a1.n)  # positions (l, l2) in lexicographic order
        assert rows[won].all(), v


def test_the_ring_needs_k_7_alone_and_k_1_with_a_second_agent(tmp_path):
    """tests/test_hand_games.py's ring: one agent needs k = 7; two agents on opposite corners
    see every cell of the ring between them."""
    ring = Path(__file__).resolve().parents[2] / "specs" / "maps" / "tiny_ring.txt"
    spec = tmp_path / "ring.surv"
    spec.write_text(f'map "{ring}"\nabstraction none\nvisibility los\n'
                    "agent a1 speed 1 start (0, 0)\nagent a2 speed 1 start (4, 4)\n"
                    "target speed 1 start (4, 0)\nalways belief <= 1\n")
    problem = build_problem(parse_spec(spec.read_text(), str(spec)), command="solve")
    assert solve_problem(problem).realizable
    assert problem.game.n_agent == 16 * 16


def test_the_manifest_and_the_structured_file_declare_every_agent(tmp_path):
    grid = random_grid(3, 3, 3, 0.0)
    problem = _problem(grid, _team_spec(grid, np.random.default_rng(0), "always belief <= 1",
                                        "allowed"), tmp_path)
    enc = Encoding.of(problem)
    assert [v.name for v in enc.agent] == ["ar1", "ac1", "ar2", "ac2"]
    assert enc.agent_code.shape == (problem.team.n_positions, 4)
    man = manifest(problem, enc)
    assert [a["name"] for a in man["agent"]["team"]] == ["a1", "a2"]
    text = compile_problem(problem, structured=True).structured
    for name in ("ar1", "ac1", "ar2", "ac2"):
        assert f"\n{name}:" in text


def test_compile_and_solve_name_the_team(tmp_path, capsys):
    import json

    spec = Path(__file__).resolve().parents[2] / "specs" / "tiny_ring_team.surv"
    for cmd in (["compile", str(spec), "-o", str(tmp_path / "c"), "--json"],
                ["solve", str(spec), "--json"]):
        assert main(cmd) == 0
        out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
        assert out["agents"] == ["a1", "a2"] and out["agent_positions"] == 256


@pytest.mark.parametrize("command", ["refine"])
def test_a_command_without_teams_refuses_a_team_at_the_second_agent(tmp_path, capsys, command):
    ring = Path(__file__).resolve().parents[2] / "specs" / "maps" / "tiny_ring.txt"
    spec = tmp_path / "team.surv"
    spec.write_text(f'map "{ring}"\nabstraction none\n'
                    "agent a1 speed 1 start (0, 0)\nagent a2 speed 1 start (4, 4)\n"
                    "target speed 1 start (4, 0)\nalways belief <= 1\n")
    args = [command, str(spec)]
    if command == "refine":
        args += ["--out", str(tmp_path / "out")]
    rc = main(args)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err
    lines = [x for x in err.splitlines() if x.startswith(f"{spec}:")]
    assert len(lines) == 1 and lines[0].startswith(
        f"{spec}:4:1: `synth {command}` does not handle a team"), err
    assert not (tmp_path / "out").exists()


def test_explain_proposes_one_more_agent_and_the_team_is_realizable(tmp_path, capsys):
    """On the ring (one agent needs k = 7) explain's search proposes a second agent; the team
    spec it names, built and solved here with the explicit solver, is realizable, and every
    agent candidate it solved unrealizable is unrealizable here too."""
    import json

    ring = Path(__file__).resolve().parents[2] / "specs" / "tiny_ring.surv"
    rc = main(["explain", str(ring), "--budget", "60", "--out", str(tmp_path / "ex"),
               "--json"])
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rc == 0
    flips = [f for f in out["flips"] if f["parameter"] == "agent"]
    assert flips and flips[0]["value"] == [t for t in out["tried"]
                                           if t["parameter"] == "agent"][-1]["value"]
    base = ring.read_text().replace('"maps/', f'"{ring.parent}/maps/')
    base = base.replace("agent speed 1 start (0, 0)", "agent a1 speed 1 start (0, 0)")
    for t in (t for t in out["tried"] if t["parameter"] == "agent"):
        text = base.replace("target speed", f"agent a2 speed 1 start {t['value']}\n"
                                            "target speed", 1)
        spec = tmp_path / "team.surv"
        spec.write_text(text)
        p = build_problem(parse_spec(text, str(spec)), command="solve")
        assert p.team is not None
        assert solve_problem(p).realizable is t["realizable"], t


def test_the_team_picture_of_an_agent_flip_marks_the_agent_and_its_view(tmp_path):
    from synth.explain.explanation import _team_picture
    from synth.explain.search import Flip, Search

    ring = Path(__file__).resolve().parents[2] / "specs" / "tiny_ring.surv"
    problem = build_problem(parse_spec(ring.read_text(), str(ring)))
    search = Search(1.0, flips=[Flip("agent", "1 agent", "(4, 4)", False)])
    path = _team_picture(problem, search, tmp_path)
    assert path is not None and path.exists() and path.stat().st_size > 1000


def test_a_sweep_over_the_number_of_agents(tmp_path):
    """``agents`` as a grid key: 1 (the spec's agent), 2 (one more on the farthest free cell)
    and an explicit start cell; each point's verdict equals the explicit solver's on the same
    team spec, and a team point with a task other than solve is a failed point that says so."""
    import csv
    import json

    from synth.sweep.params import spread_starts

    ring = Path(__file__).resolve().parents[2] / "specs" / "tiny_ring.surv"
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'specs = ["{ring}"]\ntasks = ["solve"]\n[grid]\n'
                     "agents = [1, 2, [[0, 4]]]\nk = [1]\n")
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "out")]) == 0
    rows = {r["agents"]: r for r in csv.DictReader(open(tmp_path / "out" / "table.csv"))}
    grid = build_problem(parse_spec(ring.read_text(), str(ring))).grid
    assert spread_starts(grid.free, (0, 0), 1) == [(4, 4)]
    base = ring.read_text().replace('"maps/', f'"{ring.parent}/maps/').replace(
        "always belief <= 6", "always belief <= 1")
    for key, second in (("1", None), ("2", (4, 4)), ("[[0, 4]]", (0, 4))):
        text = base if second is None else base.replace(
            "agent speed 1 start (0, 0)",
            f"agent a1 speed 1 start (0, 0)\nagent a2 speed 1 start {second}")
        p = build_problem(parse_spec(text, str(tmp_path / "t.surv")), command="solve")
        assert rows[key]["realizable"] == str(solve_problem(p).realizable), key
        assert rows[key]["team_size"] == ("1" if second is None else "2")
        assert int(rows[key]["states"]) == p.game.n_states
    for n, (tasks, grid_line, words) in enumerate((
            ('["solve", "reach"]', "agents = [2]", "do not handle teams"),
            ('["solve"]', 'agents = [2]\nblock = ["refined"]', "does not handle teams"))):
        sweep.write_text(f'specs = ["{ring}"]\ntasks = {tasks}\n[grid]\n{grid_line}\n')
        main(["sweep", str(sweep), "--out", str(tmp_path / f"bad{n}")])
        rec = [json.loads(x) for x in open(tmp_path / f"bad{n}" / "results.jsonl")]
        assert rec and all(r["status"] != "done" for r in rec)
        assert words in json.dumps(rec)


# decentralized synthesis ------------------------------------------------------------------------
def _decentralized_spec(grid, rng, watch_all: bool) -> str | None:
    """A random two-agent team split at a column, with alarms on every crossing of the split
    (``watch_all``) or on a random half of them."""
    from synth.model.local import boundary

    h, w = grid.shape
    cut = int(rng.integers(1, w))
    left = np.zeros(grid.shape, dtype=bool)
    left[:, :cut] = True
    arena = grid_arena(grid, 1, 1)
    region = left.ravel()[arena.coords[:, 0] * w + arena.coords[:, 1]]
    if region.all() or not region.any():
        return None
    cross = set()
    for mask in (region, ~region):
        entries, exits = boundary(arena.target_moves, mask)
        cross |= {tuple(arena.coords[i]) for i in np.flatnonzero(entries | exits)}
    cross = sorted(cross)
    if not watch_all:
        cross = [c for c in cross if rng.random() < 0.5]
    a = arena.coords[rng.choice(np.flatnonzero(region))]
    b = arena.coords[rng.choice(np.flatnonzero(~region))]
    t = arena.coords[rng.integers(arena.n)]
    alarms = "".join(f"alarm at ({r}, {c})\n" for r, c in cross)
    return (f'map "m.txt"\nabstraction none\nvisibility los\n{alarms}'
            f"region west = rect (0, 0) to ({h - 1}, {cut - 1})\n"
            f"region east = rect (0, {cut}) to ({h - 1}, {w - 1})\n"
            f"agent a1 speed {int(rng.integers(1, 3))} start ({a[0]}, {a[1]}) range 1.5 in west\n"
            f"agent a2 speed 1 start ({b[0]}, {b[1]}) in east\n"
            f"target speed 1 start ({t[0]}, {t[1]})\n"
            f"collision {rng.choice(['allowed', 'forbidden'])}\n"
            f"always belief <= {int(rng.integers(1, 3))}\n")


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 4), st.integers(2, 5), st.booleans())
def test_local_wins_imply_a_joint_win(seed, h, w, watch_all):
    """The composition theorem on random maps: whenever its premises hold and every local game
    is won, the team's joint game with exact beliefs is won too (and the claim is never
    contradicted); without the premises no claim is made."""
    from synth.solve.decentralized import solve_decentralized

    grid = random_grid(seed, h, w, 0.15)
    rng = np.random.default_rng(seed)
    text = _decentralized_spec(grid, rng, watch_all)
    if text is None:
        return
    with tempfile.TemporaryDirectory() as d:
        try:
            problem = _problem(grid, text, Path(d))
        except Exception as exc:  # a start clash under collision forbidden: not a team
            assert "collisions are forbidden" in str(exc)
            return
        out = solve_decentralized(problem)
    assert out["claim"] != "contradicted", out
    assert out["joint"]["status"] == "solved"
    if out["claim"] == "holds":
        assert out["joint"]["realizable"], out
    else:
        assert not all(p["holds"] for p in out["premises"]) or not all(
            g["realizable"] for g in out["local_games"])


def test_the_local_game_is_the_region_with_an_outside(tmp_path):
    """The local arena of the ring's top rows: the target leaves only from the region's
    crossings into ``out`` and enters only at them; ``out`` is always seen."""
    from synth.model.local import boundary, local_arena

    spec = tmp_path / "r.surv"
    ring = Path(__file__).resolve().parents[2] / "specs" / "maps" / "tiny_ring.txt"
    text = (f'map "{ring}"\nabstraction none\nregion top = rect (0, 0) to (1, 4)\n'
            "region rest = rect (2, 0) to (4, 4)\nagent a1 speed 1 start (0, 0) in top\n"
            "agent a2 speed 1 start (4, 4) in rest\ntarget speed 1 start (4, 0)\n"
            "always belief <= 1\n")
    spec.write_text(text)
    p = build_problem(parse_spec(text, str(spec)), command="solve")
    top = p.responsibility[0]
    assert sorted(tuple(p.arena.coords[i]) for i in np.flatnonzero(top)) == \
        [(0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (1, 0), (1, 4)]
    la, L = local_arena(p.team.arenas[0], top)
    out = la.n - 1
    assert np.array_equal(L, np.flatnonzero(top))  # no sensors: nothing outside is watched
    entries, exits = boundary(p.arena.target_moves, top)
    cells = {tuple(p.arena.coords[L[j]]) for j in la.target_moves[:, out].nonzero()[0]
             if j != out}
    assert cells == {(1, 0), (1, 4)} == {tuple(p.arena.coords[i])
                                         for i in np.flatnonzero(entries)}
    assert {tuple(p.arena.coords[i]) for i in np.flatnonzero(exits)} == {(2, 0), (2, 4)}
    assert la.vis[:, out].all() and not la.agent_moves[:out, out].nnz


@pytest.mark.parametrize("text,msg", [
    ("agent a1 speed 1 start (0, 0) in top\nagent a2 speed 1 start (4, 4)\n",
     "agent a2 has no region of responsibility"),
    ("agent a1 speed 1 start (0, 0) in top\nagent a2 speed 1 start (4, 4) in top\n",
     "regions of responsibility must not share a location"),
    ("agent a1 speed 1 start (4, 4) in top\nagent a2 speed 1 start (0, 0) in rest\n",
     "starts outside its region"),
    ("agent a1 speed 1 start (0, 0) in top\nagent a2 speed 1 start (4, 4) in (4, 4)\n",
     "must cover the map's free cells"),
])
def test_bad_regions_of_responsibility(tmp_path, capsys, text, msg):
    ring = Path(__file__).resolve().parents[2] / "specs" / "maps" / "tiny_ring.txt"
    spec = tmp_path / "r.surv"
    spec.write_text(f'map "{ring}"\nabstraction none\nregion top = rect (0, 0) to (1, 4)\n'
                    f"region rest = rect (2, 0) to (4, 4)\n{text}"
                    "target speed 1 start (4, 0)\nalways belief <= 1\n")
    rc = main(["solve", str(spec), "--decentralized"])
    err = capsys.readouterr().err
    assert rc == 2 and msg in err and "Traceback" not in err, err


# the team's patrol ------------------------------------------------------------------------------
@settings(max_examples=8, deadline=None)
@given(st.integers(0, 10_000), st.integers(3, 5), st.integers(3, 5), collisions,
       st.sampled_from(["random", "evasive"]))
def test_the_team_patrol_stays_in_w(seed, h, w, collision, target):
    """On random realizable team specs the patrol's every joint move is a team move into W
    (checked here again, state by state, against the explicit W), p_k holds at every step, and
    the gains are the team's: the union of the agents' views over the window."""
    from synth.plan.team_patrol import TeamPatrol, patrol

    grid = random_grid(seed, h, w)
    if grid.n_free < 2:
        return
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory() as d:
        problem = _problem(grid, _team_spec(grid, rng, "always belief <= 2", collision),
                           Path(d))
    sol = solve_problem(problem)
    if not sol.realizable:
        return
    tp = TeamPatrol(problem, sol.winning)
    run = patrol(problem, sol.winning, 40, target=target, seed=seed, team=tp)
    assert run.guard_violations == 0 and run.escapes == 0
    game = problem.game
    pos = [int(tp.team.index(row)) for row in run.positions]
    for i in range(1, len(pos)):
        assert pos[i] in set(game.agent_successors(pos[i - 1]).tolist())
        assert sol.winning[pos[i], run.values[i]] and game.safe[pos[i], run.values[i]]
    views = tp.views
    omega = views.omega([int(x) for row in run.positions[:1] for x in row])
    union = views.packed(run.positions[1]).__or__(0)
    union = np.bitwise_or.reduce(union, axis=0)
    assert run.receding[1] == pytest.approx(
        np.bitwise_count(union & ~omega).sum() / views.n_free)


def test_the_guard_counts_moves_out_of_w(tmp_path):
    """The ring alone at k = 6 is lost from its start: the patrol's guard counts violations."""
    from synth.plan.team_patrol import patrol

    ring = Path(__file__).resolve().parents[2] / "specs" / "tiny_ring.surv"
    problem = build_problem(parse_spec(ring.read_text(), str(ring)))
    sol = solve_problem(problem)
    assert not sol.realizable
    run = patrol(problem, sol.winning, 30, target="evasive", seed=0)
    assert run.guard_violations > 0


def test_synth_simulate_patrols_a_team(tmp_path, capsys):
    import json

    spec = Path(__file__).resolve().parents[2] / "specs" / "tiny_ring_team.surv"
    rc = main(["simulate", str(spec), "--steps", "20", "--target", "evasive", "--out",
               str(tmp_path / "sim"), "--json"])
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rc == 0 and out["guard_violations"] == 0 and out["agents"] == ["a1", "a2"]
    for name in ("team_run.png", "team_run.gif", "team_run_gain.png", "team_run.json"):
        assert (tmp_path / "sim" / name).stat().st_size > 0
    rc = main(["simulate", str(spec), "--baseline", "still", "--out", str(tmp_path / "b")])
    assert rc == 2 and "for one agent" in capsys.readouterr().err


@needs_native
def test_synth_check_certifies_a_teams_w_and_says_what_it_did_not_check(tmp_path, capsys):
    """On a team: the native W agrees with the explicit one state by state and is certified on
    the compiled relations; under an abstraction the concrete claim is "not checked", so the
    verdict is not "sound"."""
    import json

    spec = Path(__file__).resolve().parents[2] / "specs" / "tiny_ring_team.surv"
    assert main(["check", str(spec), "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    status = {c["claim"]: (c["status"], c["held"]) for c in out["claims"]}
    assert status["winning region certificate (native)"] == ("certified", True)
    assert status["backend agreement (native vs explicit)"] == ("exhaustive", True)
    assert out["sound"] is True
    city = Path(__file__).resolve().parents[2] / "specs" / "maps" / "city_32.txt"
    block = tmp_path / "b.surv"
    block.write_text(f'map "{city}"\nabstraction block 4\nagent a1 speed 2 start (0, 0)\n'
                     "agent a2 speed 2 start (31, 16)\ntarget speed 1 start (0, 4)\n"
                     "belief partition grid 2 x 2\nalways belief <= 4\n")
    assert main(["check", str(block), "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    team_claim = [c for c in out["claims"] if c["claim"].endswith("(team)")]
    assert team_claim and team_claim[0]["status"] == "not checked"
    assert out["sound"] is None


@needs_native
def test_the_main_job_runs_a_team_end_to_end(tmp_path, capsys):
    """``synth main`` on a team spec: compiled, solved by both solvers (agreeing), checked
    (the native W certified), the team's patrol with no guard violation, the pictures."""
    import json

    spec = Path(__file__).resolve().parents[2] / "specs" / "tiny_ring_team.surv"
    out = tmp_path / "main"
    assert main(["main", "--spec", str(spec), "--out", str(out), "--steps", "20",
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert s["agents"] == ["a1", "a2"] and s["realizable"] is True
    assert s["check"]["sound"] is True and s["check"]["backends_agree"] is True
    assert s["simulation"]["team"]["guard_violations"] == 0
    assert s["reach"]["size"] is None
    for name in ("map.png", "winning_region.png", "team.png", "team.gif", "report.md"):
        assert (out / name).stat().st_size > 0
    assert "a team of 2: a1, a2" in (out / "report.md").read_text()


def test_a_person_plays_the_target_against_the_team(tmp_path):
    """``synth play`` on a team spec serves the same page: each move is one round of the team's
    patrol (the guard's count 0, the state in W), every agent is in the state, and "sees" is the
    union of the agents' views."""
    import base64
    import http.client
    import json
    import threading

    from synth.play.server import PlayServer
    from synth.play.team_session import TeamPlaySession

    spec = Path(__file__).resolve().parents[2] / "specs" / "tiny_ring_team.surv"
    problem = build_problem(parse_spec(spec.read_text(), str(spec)), command="play")
    sol = solve_problem(problem)
    session = TeamPlaySession(problem, sol.winning, problem.grid, K=problem.patrol_window)
    srv = PlayServer(session, "127.0.0.1", 0)
    thread = threading.Thread(target=srv.serve_forever, kwargs={"poll_interval": 0.05},
                              daemon=True)
    thread.start()
    try:
        host, port = srv.server_address[:2]

        def call(method, path, body=None):
            conn = http.client.HTTPConnection(host, port, timeout=10)
            conn.request(method, path, body=body, headers={"Content-Type": "application/json"})
            data = conn.getresponse().read()
            conn.close()
            return json.loads(data)

        info = call("GET", "/api/map")
        assert info["agents"] == ["a1", "a2"]
        state = call("GET", "/api/state")
        for _ in range(6):
            state = call("POST", "/api/move", json.dumps({"move": state["legal"][0]}).encode())
        assert state["step"] == 6 and state["guard_violations"] == 0 and state["in_w"]
        assert len(state["agents"]) == 2 and not state["escaped"]
        p = session.path[-1]
        h, w = problem.grid.shape
        sees = np.unpackbits(np.frombuffer(base64.b64decode(state["sees"]), dtype=np.uint8),
                             count=h * w).reshape(h, w).astype(bool)
        want = session.views.watched.copy()
        for loc in session.patrol.positions[p].tolist():
            want |= session.views.visible(int(loc))
        assert np.array_equal(sees, want)
        assert sol.winning[p, session.values[-1]]
        # W on the page: a location where one agent could stand, the others staying, in W
        v = session.values[-1]
        here = session.patrol.positions[p]
        want_w = set()
        for i in range(2):
            for loc in range(problem.game.n):
                row = here.copy()
                row[i] = loc
                q = session.patrol.team.index(row)
                if q >= 0 and sol.winning[q, v]:
                    want_w.add(tuple(problem.arena.coords[loc]))
        assert set(map(tuple, state["winning"])) == want_w and want_w
    finally:
        srv.shutdown()
        srv.server_close()


def _ring_split(folder: Path, alarms: bool = True) -> Path:
    """The ring split between two agents (the top two rows, the rest), with alarms on the four
    cells where the split crosses the ring (or none): a decentralized team spec."""
    ring = Path(__file__).resolve().parents[2] / "specs" / "maps" / "tiny_ring.txt"
    spec = folder / "dec.surv"
    spec.write_text(f'map "{ring}"\nabstraction none\nvisibility los\n'
                    + ("alarm at (1, 0) + (2, 0) + (1, 4) + (2, 4)\n" if alarms else "")
                    + "region top = rect (0, 0) to (1, 4)\nregion rest = rect (2, 0) to (4, 4)\n"
                    "agent a1 speed 1 start (0, 0) in top\n"
                    "agent a2 speed 1 start (4, 4) in rest\n"
                    "target speed 1 start (4, 0)\nalways belief <= 1\n")
    return spec


def test_the_local_games_on_dask_give_the_same_claim(tmp_path, capsys):
    """``--workers 1``: the local games solved by the sweep engine on a local Dask cluster give
    what the sequential solve gives, local game by local game."""
    import json

    spec = _ring_split(tmp_path)
    outs = []
    for extra in ([], ["--workers", "1"]):
        assert main(["solve", str(spec), "--decentralized", "--json", *extra]) == 0
        outs.append(json.loads(capsys.readouterr().out.strip().splitlines()[-1]))
    seq, dask = outs
    assert seq["claim"] == dask["claim"] == "holds" and "dask" in dask
    strip = [{k: v for k, v in g.items() if k != "seconds"} for g in seq["local_games"]]
    assert strip == [{k: v for k, v in g.items() if k != "seconds"}
                     for g in dask["local_games"]]
    assert seq["joint"]["realizable"] is True


def test_the_report_says_when_the_explicit_solver_did_not_run():
    """A game over the explicit solver's size (the two agents' case study): the report's solve
    rows say "not run" and "not compared" instead of failing on the missing figures."""
    from synth.cli.report import report_markdown

    s = {"spec": "s.surv", "map": "m.txt", "locations": 829, "states": 570_410_030,
         "objective": "G", "k": 1, "abstraction": "4 x 4 blocks", "agents": ["a1", "a2"],
         "values": 830, "build_seconds": 1.0, "realizable": True,
         "compile": {"bytes": {"slugsin": 1e6}, "seconds": 1.0},
         "solve": {"explicit": {"ran": False, "reason": "570,410,030 states"},
                   "native": {"realizable": True, "winning_states": 5, "seconds": 2.0}},
         "reach": {"size": None, "note": "R* is not computed for a team"},
         "check": {"sound": None, "violations": 0, "conservatism": None, "seconds": 1.0,
                   "claims": []},
         "simulation": {}, "seconds": 9.0}
    text = report_markdown(s)
    assert "| solve (explicit) | not run: 570,410,030 states |" in text
    assert "not compared (no explicit W)" in text and "a team of 2: a1, a2" in text


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([6, 8]), st.sampled_from([6, 8]),
       st.sampled_from(["always belief <= 2", "always belief <= 3", "always belief <= 4"]),
       collisions)
def test_an_abstract_team_win_is_a_concrete_team_win(seed, h, w, objective, collision):
    """The abstraction argument for teams (docs/teams.md, "The game"), tested: the team's game
    at block 2 (must-side moves and sight per agent) realizable implies the same team on the map
    itself realizable (speeds in cells, k in the same 2 x 2 blocks: ``belief unit block 2``).
    The bounds are loose enough that most abstract games are won (about 3 in 4 in a 40-seed
    run), so the implication is exercised."""
    grid = random_grid(seed, h, w, 0.2)
    rng = np.random.default_rng(seed)
    free = np.argwhere(grid.free)
    a, b, t = (free[rng.integers(len(free))] for _ in range(3))
    if collision == "forbidden" and (a // 2 == b // 2).all():
        return
    va = int(rng.integers(1, 3))

    def text(block: bool) -> str:
        s = 1 if block else 2  # speeds in blocks of 2, or in cells
        return (f'map "m.txt"\n{"abstraction block 2" if block else "abstraction none"}\n'
                f"visibility permissive\nbelief unit block 2\n"
                f"agent a1 speed {va * s} start ({a[0]}, {a[1]})\n"
                f"agent a2 speed {s} start ({b[0]}, {b[1]})\n"
                f"target speed {s} start ({t[0]}, {t[1]})\ncollision {collision}\n{objective}\n")
    with tempfile.TemporaryDirectory() as d:
        abstract = _problem(grid, text(True), Path(d))
        concrete = _problem(grid, text(False), Path(d))
    if solve_problem(abstract).realizable:
        assert solve_problem(concrete).realizable


def test_explain_on_a_team_spec(tmp_path, capsys):
    """``synth explain`` on an unrealizable team spec: the counter-play is the team's (every
    agent in the words and the JSON), and every flip it reports, written into the spec's text
    and solved from scratch by the explicit solver, is realizable (one more agent is a third)."""
    import json

    ring = Path(__file__).resolve().parents[2] / "specs" / "maps" / "tiny_ring.txt"
    text = (f'map "{ring}"\nabstraction none\nvisibility los\n'
            "agent a1 speed 1 start (0, 0)\nagent a2 speed 1 start (0, 1)\n"
            "target speed 1 start (4, 4)\nalways belief <= 1\n")
    spec = tmp_path / "team.surv"
    spec.write_text(text)
    assert main(["explain", str(spec), "--budget", "30", "--out", str(tmp_path / "ex"),
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["realizable"] is False and out["least_k"] == 7
    assert "the agents a1 at (0, 0) and a2 at (0, 1)" in out["reason"]
    assert out["initial_state"]["agents"] == [[0, 0], [0, 1]]
    assert all(len(r["agents"]) == 2 for r in out["counterplay"])
    edits = {"k": lambda v: text.replace("belief <= 1", f"belief <= {v}"),
             "agent speed": lambda v: text.replace("speed 1 start (0", f"speed {v} start (0"),
             "camera": lambda v: text + f"camera at {v}\n",
             "agent": lambda v: text.replace("target speed", f"agent a3 speed 1 start {v}\n"
                                                           "target speed"),
             "partition": lambda v: text + f"belief partition {v}\n"}
    flips = out["flips"]
    assert {"k", "agent"} <= {f["parameter"] for f in flips}
    for f in flips:
        changed = edits[f["parameter"]](f["value"])
        p = build_problem(parse_spec(changed, str(spec)), command="solve")
        assert solve_problem(p).realizable, f
        if f["parameter"] == "agent":
            assert p.team.m == 3
    assert (tmp_path / "ex" / "counterplay.png").stat().st_size > 0


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([6, 8]), st.sampled_from([6, 8]),
       st.sampled_from(["random", "evasive"]))
def test_the_teams_run_holds_on_the_fine_map(seed, h, w, target):
    """A team's patrol at block 2 played beside on the fine map (every agent on a cell of its
    block, the exact belief under the union of the agents' fine views): the spec's requirement
    holds at every tracked step, as the abstraction argument says."""
    from synth.cli.simulate import team_fine_run
    from synth.plan.team_patrol import TeamPatrol, patrol

    grid = random_grid(seed, h, w, 0.2)
    rng = np.random.default_rng(seed)
    free = np.argwhere(grid.free)
    a, b, t = (free[rng.integers(len(free))] for _ in range(3))
    text = (f'map "m.txt"\nabstraction block 2\nvisibility permissive\nbelief unit block 2\n'
            f"agent a1 speed 2 start ({a[0]}, {a[1]}) range 4\n"
            f"agent a2 speed 1 start ({b[0]}, {b[1]})\n"
            f"target speed 1 start ({t[0]}, {t[1]})\nalways belief <= 3\n")
    with tempfile.TemporaryDirectory() as d:
        problem = _problem(grid, text, Path(d))
    sol = solve_problem(problem)
    if not sol.realizable:
        return
    tp = TeamPatrol(problem, sol.winning)
    fine = team_fine_run(problem, tp.views.cells, seed=seed)
    run = patrol(problem, sol.winning, 40, target=target, seed=seed, team=tp, fine=fine)
    report = run.to_json()["fine_map"]
    assert run.guard_violations == 0
    assert report["held"] is True, report
    assert report["steps_tracked"] >= 1


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.integers(3, 4), st.integers(3, 5),
       st.sampled_from(["random", "evasive"]))
def test_the_decentralized_team_keeps_its_global_claim_in_play(seed, h, w, target):
    """Where the composition theorem's claim holds, the agents playing their local strategies
    (each seeing only its local game) keep the team's exact knowledge within k at every step of
    the real play, and every agent's local observation is a move of its local game."""
    from synth.plan.local_patrol import play_decentralized
    from synth.solve.decentralized import solve_decentralized

    grid = random_grid(seed, h, w, 0.15)
    rng = np.random.default_rng(seed)
    text = _decentralized_spec(grid, rng, True)
    if text is None:
        return
    with tempfile.TemporaryDirectory() as d:
        try:
            problem = _problem(grid, text, Path(d))
        except Exception as exc:
            assert "collisions are forbidden" in str(exc)
            return
    if solve_decentralized(problem, joint=False)["claim"] != "holds":
        return
    run = play_decentralized(problem, 60, target=target, seed=seed)
    out = run.to_json()
    assert out["held"], out


def test_synth_simulate_decentralized(tmp_path, capsys):
    import json

    spec = _ring_split(tmp_path)
    rc = main(["simulate", str(spec), "--decentralized", "--steps", "50", "--target",
               "evasive", "--out", str(tmp_path / "d"), "--json"])
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rc == 0 and out["held"] and out["steps"] == 50
    assert (tmp_path / "d" / "decentralized_run.json").exists()
    no_regions = tmp_path / "plain.surv"
    no_regions.write_text(spec.read_text().replace(" in top", "").replace(" in rest", ""))
    assert main(["simulate", str(no_regions), "--decentralized"]) == 2
    assert "region of responsibility" in capsys.readouterr().err


@needs_native
def test_an_explain_trial_over_the_explicit_limit_is_solved_natively(monkeypatch):
    """A candidate game over the explicit solver's size is solved by the native solver in the
    trial (its note says so), with the explicit solver's verdict."""
    import multiprocessing as mp

    import synth.explain.search as search

    ring = Path(__file__).resolve().parents[2] / "specs" / "tiny_ring.surv"
    problem = build_problem(parse_spec(ring.read_text(), str(ring)))
    from synth.compile.spec import Value

    for k, want in ((6, False), (7, True)):
        monkeypatch.setattr(search, "EXPLICIT_PREFERRED", 10)
        recv, send = mp.Pipe(duplex=False)
        search._evaluate(send, problem, {"safety_k": Value(k, None)}, False)
        out = {}
        while recv.poll(1):
            out.update(recv.recv())
            if "seconds" in out:
                break
        assert out["note"] == "native solver" and out["realizable"] is want, out


def test_synth_check_on_a_team_with_regions_checks_the_composition(tmp_path, capsys):
    """``synth check`` on a team with regions of responsibility: the local games, the premises
    and the theorem's claim, all exhaustive (sound), with the joint exact game as a cross-check
    where it fits; without the alarms a premise fails and no claim is made (sound null)."""
    import json

    spec = _ring_split(tmp_path)
    assert main(["check", str(spec), "--json", "--out", str(tmp_path / "c")]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    status = {c["claim"]: (c["status"], c["held"]) for c in out["claims"]}
    assert out["sound"] is True
    assert status["the team's exact knowledge within k = 1 (composition theorem)"] == (
        "exhaustive", True)
    assert status["joint game with exact beliefs won"] == ("exhaustive", True)
    assert (tmp_path / "c" / "check.json").exists()
    spec = _ring_split(tmp_path, alarms=False)
    assert main(["check", str(spec), "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    theorem = [c for c in out["claims"] if "composition theorem" in c["claim"]][0]
    assert out["sound"] is None and theorem["status"] == "not checked"
    assert "P2 crossings seen" in theorem["reason"]


def test_a_joint_game_too_large_is_a_positioned_error_with_the_way_out(capsys):
    """The four agents' case study has 4.7 x 10^11 joint positions: ``synth solve`` (the joint
    game) says so at the last agent and points to the decentralized commands."""
    spec = Path(__file__).resolve().parents[2] / "specs" / "case_study_decentralized.surv"
    assert main(["solve", str(spec)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{spec}:20:1: the team's joint game is too large") and \
        "--decentralized" in err and "Traceback" not in err


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), collisions, st.booleans(), st.integers(1, 2))
def test_p_k_at_one_state_is_the_ir_matrix(seed, collision, as_team, k):
    """``BeliefGame.holds`` (p_k at one state: the patrols, the explanation's pictures) equals
    the IR's p_k matrix, for one agent and for a team."""
    grid = random_grid(seed, 4, 5)
    arena = _arena(grid, 1, 1.5)
    team = build_team(["a", "b"], [arena, arena], collision) if as_team else None
    game = build_game(arena, k=k, agent_start=0, target_start=np.arange(arena.n),
                      regions=np.arange(arena.n) % 3, collision=collision, team=team)
    P = game.p()
    assert all(game.holds(a, v) == P[a, v]
               for a in range(game.n_agent) for v in range(game.n_values))
