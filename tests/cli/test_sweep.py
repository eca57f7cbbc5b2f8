"""``synth sweep`` end to end on a real local cluster of two workers: a small sweep completes
with the library's own answers, a rerun does nothing, and neither a killed worker nor an
interrupted sweep loses a result (the rerun finishes exactly the rest)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
from support import MAPS, ROOT, SPECS

from synth.cli import main


def records(out: Path) -> list[dict]:
    path = out / "results.jsonl"
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.endswith("}")]


def solved_with_k(spec: Path, k: int, tmp: Path):
    """The spec with ``k`` written into its text (not through the sweep's overrides), solved
    by the library."""
    from synth.compile import load_problem
    from synth.solve.explicit import solve_problem

    lines = spec.read_text().splitlines()
    lines = [f"always belief <= {k}" if ln.startswith("always belief <=") else ln
             for ln in lines]
    lines = [ln.replace('map "maps/', f'map "{MAPS}/') for ln in lines]
    path = tmp / f"{spec.stem}_k{k}.surv"
    path.write_text("\n".join(lines) + "\n")
    problem = load_problem(path)
    return problem, solve_problem(problem)


def test_a_small_sweep_completes_and_a_rerun_does_nothing(tmp_path, capsys) -> None:
    from synth.region.reach import maximal_reach_set

    sweep = tmp_path / "small.toml"
    sweep.write_text(f'specs = ["{SPECS / "tiny_room.surv"}", "{SPECS / "tiny_ring.surv"}"]\n'
                     'tasks = ["solve", "reach"]\nbackend = "explicit"\n[grid]\nk = [1, 6, 7]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), "--workers", "2", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert {k: summary[k] for k in ("tasks", "done", "failed", "ran", "skipped")} == \
        {"tasks": 6, "done": 6, "failed": 0, "ran": 6, "skipped": 0}
    recs = records(out)
    assert len(recs) == 6 and len({r["point"] for r in recs}) == 6
    for rec in recs:
        problem, sol = solved_with_k(ROOT / rec["spec"] if not Path(rec["spec"]).is_absolute()
                                     else Path(rec["spec"]), rec["params"]["k"], tmp_path)
        figs = rec["figures"]
        assert figs["winning_states"] == sol.winning_states
        assert figs["realizable"] == bool(sol.realizable)
        assert figs["states"] == problem.game.n_states
        game = problem.game
        R = maximal_reach_set(game, sol.winning, game.init_agent, int(game.init_values[0]))
        assert figs["reach_locations"] == len(R.cells)
    ring = {r["params"]["k"]: r["figures"]["realizable"] for r in recs if "ring" in r["spec"]}
    assert ring == {1: False, 6: False, 7: True}  # tiny_ring.surv: 7 is the least k
    table = (out / "table.csv").read_text().splitlines()
    assert len(table) == 7
    assert table[0].startswith("point,status,spec,map,k,")
    for col in ("realizable", "winning_states", "reach_locations", "solve_seconds",
                "peak_rss_mib", "error"):
        assert col in table[0].split(",")
    for name in ("realizability", "conservatism", "solve_time"):
        assert (out / "img" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"

    log = (out / "results.jsonl").read_bytes()
    assert main(["sweep", str(sweep), "--out", str(out), "--json"]) == 0
    captured = capsys.readouterr()
    again = json.loads(captured.out)
    assert (again["ran"], again["skipped"], again["done"]) == (0, 6, 6)
    assert "nothing to run" in captured.err
    assert (out / "results.jsonl").read_bytes() == log


def test_an_edited_spec_makes_new_points(tmp_path) -> None:
    from synth.sweep.points import expand
    from synth.sweep.sweepfile import load_sweep

    spec = tmp_path / "s.surv"
    spec.write_text((SPECS / "tiny_room.surv").read_text().replace('"maps/', f'"{MAPS}/'))
    sweep = tmp_path / "s.toml"
    sweep.write_text('specs = ["s.surv"]\n[grid]\nk = [1, 2]\n')
    before = [p.id for p in expand(load_sweep(sweep), [])]
    spec.write_text(spec.read_text() + "# a comment\n")
    after = [p.id for p in expand(load_sweep(sweep), [])]
    assert len(set(before)) == 2 and not set(before) & set(after)


def _workers(proc: subprocess.Popen) -> list[psutil.Process]:
    """The sweep's worker processes (children spawned by multiprocessing, not its trackers)."""
    try:
        kids = psutil.Process(proc.pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []
    out = []
    for p in kids:
        try:
            cmd = " ".join(p.cmdline())
        except psutil.Error:
            continue
        if "spawn_main" in cmd and "resource_tracker" not in cmd:
            out.append(p)
    return out


def _wait_for(cond, proc: subprocess.Popen, seconds: float = 120) -> None:
    deadline = time.monotonic() + seconds
    while not cond() and proc.poll() is None:
        assert time.monotonic() < deadline, "the sweep made no progress"
        time.sleep(0.05)


def test_a_killed_worker_and_an_interrupted_sweep_lose_no_result(tmp_path, capsys) -> None:
    spec = tmp_path / "any_map.surv"
    spec.write_text(f'map "{MAPS / "tiny_room.txt"}"\nabstraction block 2\n'
                    'agent speed 2 start (0, 0)\ntarget speed 1 start (0, 1)\n'
                    'always belief <= 1\n')
    sweep = tmp_path / "cities.toml"
    sweep.write_text('specs = ["any_map.surv"]\nbackend = "explicit"\n'
                     '[[generate]]\nfamily = "city"\nsize = 24\ncount = 30\n'
                     '[grid]\nk = [2, 6]\nagent_start = "first free"\n'
                     'target_start = "last free"\n')
    out = tmp_path / "out"
    err = open(tmp_path / "stderr.txt", "w")  # noqa: SIM115 - closed below
    proc = subprocess.Popen([sys.executable, "-m", "synth", "sweep", str(sweep), "--out",
                             str(out), "--workers", "2", "--json"], stdout=subprocess.DEVNULL,
                            stderr=err, cwd=tmp_path)
    try:
        _wait_for(lambda: len(records(out)) >= 2 and len(_workers(proc)) == 2, proc)
        workers = _workers(proc)
        victim = workers[0]
        victim.send_signal(signal.SIGKILL)
        first = len(records(out))
        _wait_for(lambda: len(records(out)) >= first + 6, proc)
        proc.send_signal(signal.SIGTERM)
        rc = proc.wait(60)
    finally:
        if proc.poll() is None:  # pragma: no cover - only when an assertion above failed
            proc.kill()
        err.close()
    assert rc == 130, (tmp_path / "stderr.txt").read_text()[-2000:]
    assert "Traceback" not in (tmp_path / "stderr.txt").read_text()
    # every worker process ended with the sweep (the killed one and its replacement too)
    gone, alive = psutil.wait_procs(workers, timeout=30)
    assert not alive
    done = records(out)
    assert len({r["point"] for r in done}) == len(done)
    assert all(r["status"] == "done" for r in done), [r["error"] for r in done]
    assert 0 < len(done) < 60

    assert main(["sweep", str(sweep), "--out", str(out), "--workers", "2", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert (summary["tasks"], summary["skipped"], summary["ran"]) == (60, len(done),
                                                                      60 - len(done))
    assert (summary["done"], summary["failed"]) == (60, 0)
    final = records(out)
    assert len(final) == 60 == len({r["point"] for r in final})
    assert sorted((out / "maps").iterdir()) == sorted(out / "maps" / f"city_24_s{s}.txt"
                                                      for s in range(30))
    assert not os.path.exists(out / "results.jsonl.tmp")


def test_overrides_follow_the_documented_readings() -> None:
    """docs/sweeps.md, "The grid: what each key overrides"."""
    import numpy as np

    from synth.compile.spec import load_spec
    from synth.sweep.params import ParameterError, apply

    both = load_spec(SPECS / "city_blocks.surv")      # G p_40 & GF p_8
    live = load_spec(SPECS / "tiny_corridor.surv")    # GF p_1 only
    safe = load_spec(SPECS / "tiny_room.surv")        # G p_1 only

    def bounds(spec, **params):
        s = apply(spec, params)
        return (None if s.safety_k is None else s.safety_k.value,
                None if s.liveness_k is None else s.liveness_k.value)

    assert bounds(both, k=3) == (3, 8)
    assert bounds(both, k_live=2) == (40, 2)
    assert bounds(live, k=5) == (None, 5)
    assert bounds(safe, objective="GF") == (None, 1)
    assert bounds(safe, objective="G+GF", k=4) == (4, 4)
    assert bounds(both, objective="G") == (40, None)
    assert bounds(both, objective="GF", k=9) == (None, 9)
    assert bounds(both, objective="GF", k=9, k_live=3) == (None, 3)
    for bad in ({"k_live": 2}, {"objective": "G", "k_live": 2}):
        try:
            apply(safe, bad)
        except ParameterError:
            continue
        raise AssertionError(bad)
    s = apply(both, {"block": "none", "partition": "3x2", "agent_speed": 3,
                     "range": "none", "visibility": "los", "steps": 7})
    assert s.block is None and s.partition.value == ("grid", 3, 2)
    assert s.agent_speed.value == 3 and s.visibility.value == ("los", None)
    assert s.planner_defaults["steps"] == 7 and s.planner_defaults["seed"] == 3
    free = np.array([[False, True, True], [True, True, False]])
    s = apply(safe, {"agent_start": "first free", "target_start": "last free"}, free=free)
    cell = s.agent_start.single_cell()
    assert (cell.row, cell.col) == (0, 1)
    cell = s.target_start.single_cell()
    assert (cell.row, cell.col) == (1, 1)
    assert apply(safe, {"target_start": "anywhere"}).target_start.text == "anywhere"


def test_an_override_gives_the_game_of_the_spec_that_says_it(tmp_path_factory) -> None:
    """On random small maps: the point's overrides (k, block, agent speed) give exactly the
    winning region of a spec file that writes the same values."""
    import numpy as np
    from hypothesis import given, settings
    from hypothesis import strategies as st
    from support import random_grid

    from synth.compile.problem import build_problem
    from synth.compile.spec import load_spec
    from synth.model.grid import save_ascii
    from synth.solve.explicit import solve_problem
    from synth.sweep.params import apply

    tmp = tmp_path_factory.mktemp("overrides")

    @settings(max_examples=15)
    @given(seed=st.integers(0, 10_000), h=st.integers(3, 6), w=st.integers(3, 6),
           k=st.integers(1, 6), block=st.sampled_from(["none", 2]), speed=st.integers(1, 2))
    def check(seed: int, h: int, w: int, k: int, block, speed: int) -> None:
        grid = random_grid(seed, h, w)
        map_path = tmp / f"m{seed}_{h}_{w}.txt"
        save_ascii(grid, map_path)
        if block == 2 and -(-h // 2) * -(-w // 2) < 2:
            return
        base = tmp / "base.surv"
        base.write_text(f'map "{map_path}"\nagent speed 1 start (0, 0)\n'
                        'target speed 1 start (0, 0)\nalways belief <= 1\n')
        r, c = (int(x) for x in np.argwhere(grid.free)[0])
        r2, c2 = (int(x) for x in np.argwhere(grid.free)[-1])
        abstraction = "" if block == "none" else f"abstraction block {block}\n"
        written = tmp / "written.surv"
        written.write_text(f'map "{map_path}"\n{abstraction}agent speed {speed} start ({r}, {c})'
                           f'\ntarget speed 1 start ({r2}, {c2})\nalways belief <= {k}\n')
        params = {"k": k, "block": block, "agent_speed": speed, "agent_start": "first free",
                  "target_start": "last free"}
        over = build_problem(apply(load_spec(base), params, free=grid.free))
        direct = build_problem(load_spec(written))
        a, b = solve_problem(over), solve_problem(direct)
        assert over.game.n_states == direct.game.n_states
        assert np.array_equal(a.winning, b.winning)
        assert a.realizable == b.realizable

    check()
