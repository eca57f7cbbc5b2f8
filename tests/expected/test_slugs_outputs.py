"""Native solver outputs: JSON summary, exit codes, limits, and the strategies, each checked
for what it claims (strategies are verified to win, not compared with upstream text)."""

from __future__ import annotations

import itertools
import json
import subprocess
from pathlib import Path

import networkx as nx
import pytest
from support import CORPUS

from synth.slugs.dddmp import load_dddmp, read_header
from synth.slugs.slugsin import read_slugsin
from synth.solve import gr1_dd
from synth.solve.slugs_backend import (
    SlugsError,
    SlugsLimitError,
    ensure_native,
    solve_slugsin,
)

BASIC = CORPUS / "EvasionOnGrid__basicEvasion.compiled.slugsin"
pytestmark = pytest.mark.skipif(not CORPUS.exists(), reason="shared corpus not present")

REALIZABLE_SMALL = ["simple_safety_example.slugsin", "semantics_diference.slugsin",
                    "firefighting.slugsin", "water_reservoir.compiled.slugsin",
                    "optimisticRecoveryTest.slugsin", "maximallyPermissiveTest.compiled.slugsin",
                    "specification_debugging_examples__single_robot_scenario.compiled.slugsin",
                    "twoDimensionalCost__simple4.slugsin"]
UNREALIZABLE_SMALL = ["unrealizable1.slugsin", "unrealizable_waiter.slugsin",
                      "unrealizable_waiter2.slugsin", "baby_network.slugsin",
                      "example_outermost_fixed_point_unrealizability.slugsin",
                      "specification_debugging_examples__section_3_2_errorneous_spec."
                      "compiled.slugsin"]


@pytest.fixture(scope="module")
def slugs() -> Path:
    return ensure_native()


def run(slugs: Path, *args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([str(slugs), *args], capture_output=True, text=True, timeout=timeout)


def test_json_summary_fields(slugs):
    p = run(slugs, "--json", str(CORPUS / "water_reservoir.compiled.slugsin"))
    s = json.loads(p.stdout.strip().splitlines()[-1])
    for key in ("realizable", "winning_states", "winning_all_encodings", "total_all_encodings",
                "winning_valid_range", "total_valid_range", "bdd_nodes", "phase_seconds",
                "seconds", "peak_memory_mb", "backend", "iterations"):
        assert key in s
    assert s["range_limits"] == 1 and s["total_valid_range"] == 840
    assert set(s["phase_seconds"]) >= {"parse", "build", "fixpoint", "realizability"}
    assert s["bdd_nodes"]["winning_region"] > 0 and s["peak_memory_mb"] > 0


def test_exit_codes(slugs):
    real, unreal = CORPUS / REALIZABLE_SMALL[0], CORPUS / UNREALIZABLE_SMALL[0]
    assert run(slugs, str(real)).returncode == 0
    assert run(slugs, str(unreal)).returncode == 0
    assert run(slugs, "--distinctExitCodes", str(real)).returncode == 10
    assert run(slugs, "--distinctExitCodes", str(unreal)).returncode == 20


def test_time_limit(slugs):
    p = run(slugs, "--timeLimit", "0.2", str(BASIC))
    assert p.returncode == 1 and "time limit" in p.stderr and "RESULT" not in p.stderr
    assert run(slugs, "--timeLimit", "0.2", "--distinctExitCodes", str(BASIC)).returncode == 3
    with pytest.raises(SlugsLimitError):
        solve_slugsin(BASIC, extra_args=["--timeLimit", "0.2"])


def test_memory_limit(slugs):
    p = run(slugs, "--memoryLimit", "8", "--timeLimit", "60", "--distinctExitCodes", str(BASIC))
    assert p.returncode == 4 and "memory limit" in p.stderr, p.stderr


def test_front_end_errors(tmp_path):
    with pytest.raises(SlugsError):
        solve_slugsin(CORPUS / "unrealizable1.slugsin", slugs_path=tmp_path / "missing")
    with pytest.raises(SlugsError):
        solve_slugsin(CORPUS / "unrealizable1.slugsin", backend="slugs",
                      slugs_path=tmp_path / "missing")


def test_upstream_binary_from_env(slugs, monkeypatch):
    monkeypatch.setenv("SLUGS", str(slugs))
    r = solve_slugsin(CORPUS / "water_reservoir.compiled.slugsin", backend="slugs")
    assert r.realizable and r.winning_states == 726 and r.winning_states_valid == 726


def test_winning_region_file_header(slugs, tmp_path):
    w = tmp_path / "w.dddmp"
    run(slugs, "--winning-region", str(w), str(CORPUS / "firefighting.slugsin"))
    hdr = read_header(w)
    assert hdr.nroots == 1
    assert hdr.varnames == read_slugsin(CORPUS / "firefighting.slugsin").variables
    bdd, u, _ = load_dddmp(w)
    assert bdd.count(u, nvars=len(hdr.varnames)) == 496


def _game(name: str):
    spec = read_slugsin(CORPUS / name)
    return spec, gr1_dd.build_game(spec)


def _assign(names, values, primed=False):
    return {n + ("'" if primed else ""): bool(v) for n, v in zip(names, values, strict=True)}


def _holds(game, u, a: dict) -> bool:
    return game.bdd.let(a, u) == game.bdd.true


@pytest.mark.parametrize("name", REALIZABLE_SMALL)
def test_explicit_strategy_wins(slugs, tmp_path, name):
    out = tmp_path / "strategy.json"
    p = run(slugs, "--explicitStrategy", "--jsonOutput", str(CORPUS / name), str(out))
    assert p.returncode == 0, p.stderr
    data = json.loads(out.read_text())
    spec, game = _game(name)
    names = data["variables"]
    assert names == spec.variables
    nodes = {int(k): v for k, v in data["nodes"].items()}
    bdd = game.bdd
    g = nx.DiGraph()
    env_only = [v for v in spec.variables if v in spec.inputs]
    for i, node in nodes.items():
        cur = _assign(names, node["state"])
        succ_inputs = set()
        for t in node["trans"]:
            nxt = _assign(names, nodes[t]["state"], primed=True)
            edge = {**cur, **nxt}
            assert _holds(game, game.trans_env, edge) and _holds(game, game.trans_sys, edge)
            succ_inputs.add(tuple(nxt[v + "'"] for v in env_only))
            labels = {("A", k) for k, a in enumerate(game.env_live) if _holds(game, a, edge)}
            labels |= {("G", k) for k, gl in enumerate(game.sys_live) if _holds(game, gl, edge)}
            g.add_edge(i, t, labels=labels)
        # every input the environment may choose is answered
        for xs in itertools.product([False, True], repeat=len(env_only)):
            a = {**cur, **{v + "'": x for v, x in zip(env_only, xs, strict=True)}}
            legal = bdd.let(a, game.trans_env) != bdd.false
            assert legal == (xs in succ_inputs)
    # GR(1) check: for each goal, no SCC of the goal-free edges meets every assumption.
    for j in range(len(game.sys_live)):
        h = nx.DiGraph([(u, v) for u, v, d in g.edges(data=True) if ("G", j) not in d["labels"]])
        for comp in nx.strongly_connected_components(h):
            sub = h.subgraph(comp)
            if sub.number_of_edges() == 0:
                continue
            seen = set().union(*(g.edges[e]["labels"] for e in sub.edges))
            assert not all(("A", k) in seen for k in range(len(game.env_live))), (name, j)


@pytest.mark.parametrize("name", REALIZABLE_SMALL)
def test_symbolic_strategy(slugs, tmp_path, name):
    out = tmp_path / "s.dddmp"
    assert run(slugs, "--symbolicStrategy", str(out), str(CORPUS / name)).returncode == 0
    lines = out.read_text().splitlines()
    assert lines[0].startswith("# Num goals: ")
    stripped = tmp_path / "plain.dddmp"
    stripped.write_text("\n".join(x for x in lines if not x.startswith("#")) + "\n")
    spec, game = _game(name)
    bdd = game.bdd
    _, s, header = load_dddmp(stripped, bdd)
    assert header[: 2 * len(spec.variables)] == [v + p for v in spec.variables for p in ("", "'")]
    assert header[-1] == "strat_type"
    res = solve_slugsin(CORPUS / name)
    w = res.bdd.copy(res.winning, bdd)
    ngoals = int(lines[0].split(":")[1])
    jbits = [h for h in header if h.startswith("_jx_b")]
    ys = [v + "'" for v in spec.outputs]
    for j in range(ngoals):
        sj = bdd.let({b: bool((j >> k) & 1) for k, b in enumerate(jbits)}, s)
        sj = bdd.exist(["strat_type"], sj)
        assert (sj & ~game.trans_sys) == bdd.false  # only legal moves
        answered = bdd.exist(ys, sj)
        assert (w & game.trans_env & ~answered) == bdd.false  # every input answered in W


@pytest.mark.parametrize("name", UNREALIZABLE_SMALL)
def test_counterstrategy_stays_losing(slugs, name):
    p = run(slugs, "--counterStrategy", str(CORPUS / name))
    assert p.returncode == 0 and "Warning" not in p.stderr
    res = solve_slugsin(CORPUS / name)
    spec, game = _game(name)
    w = res.bdd.copy(res.winning, game.bdd)
    states = {}
    for block in p.stdout.strip().split("\n\n"):
        head, succ = block.strip().splitlines()
        sid = int(head.split()[1])
        vals = head.split("<")[1].rstrip(">").split(", ")
        states[sid] = ({kv.split(":")[0]: kv.split(":")[1] == "1" for kv in vals},
                       [int(x) for x in succ.split(":")[1].replace(",", " ").split()])
    assert states
    for cur, succ in states.values():
        assert not _holds(game, w, cur)  # the play never enters W
        for t in succ:
            edge = {**cur, **{k + "'": v for k, v in states[t][0].items()}}
            assert _holds(game, game.trans_env, edge) and _holds(game, game.trans_sys, edge)


@pytest.mark.parametrize("name", REALIZABLE_SMALL + UNREALIZABLE_SMALL)
def test_early_termination_keeps_the_verdict(slugs, name):
    full = json.loads(run(slugs, "--json", str(CORPUS / name)).stdout.splitlines()[-1])
    early = json.loads(run(slugs, "--json", "--earlyTermination",
                           str(CORPUS / name)).stdout.splitlines()[-1])
    assert early["realizable"] == full["realizable"]
    if full["realizable"]:
        assert not early["stopped_early"]
        assert early["winning_all_encodings"] == full["winning_all_encodings"]
    else:
        assert early["winning_all_encodings"] >= full["winning_all_encodings"]
