"""``synth sweep`` and its engine on real local Dask clusters of two workers.

One cluster for the module (the ``cluster`` fixture, an :class:`Engine`): results, errors
recorded and retried once, input errors not retried, the time and memory limits enforced by
ending the worker, a worker that dies losing nothing; the gain model's training data through
the engine equal to the local path; ``synth sweep --scheduler`` on it, its figures equal to the
library's, and a rerun that does nothing.  One more cluster, started by ``synth sweep`` itself
in a subprocess: a killed worker and an interrupted sweep lose no result, and the rerun
finishes exactly the rest.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cloudpickle
import numpy as np
import psutil
import pytest
from support import MAPS, SPECS

from synth.cli import main
from synth.errors import SynthError
from synth.sweep.engine import Engine

# the workers cannot import this test module: its functions travel by value
cloudpickle.register_pickle_by_value(sys.modules[__name__])

MEMORY = 600 * 2**20


def square(x: int) -> int:
    return x * x


def boom(x: int) -> int:
    raise RuntimeError(f"boom {x}")


def bad_input(x: int) -> int:
    raise SynthError("the point makes no sense", file="p.surv", line=1, col=2)


def sleepy(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def hungry(mib: int) -> int:
    """Hold memory until the process is above ``mib`` MiB, then wait."""
    import psutil

    proc, held = psutil.Process(), []
    while proc.memory_info().rss < mib * 2**20:
        held.append(np.ones(32 * 2**20 // 8))
    time.sleep(30)
    return len(held)


def suicide(marker: str) -> str:
    """Kill the worker the first time (``marker`` does not exist yet), then succeed.  It dies
    after a moment: the start event travels ahead of it (a worker that dies within
    milliseconds of the start may take its event with it, and the try is not counted)."""
    if not os.path.exists(marker):
        Path(marker).touch()
        time.sleep(0.3)
        os.kill(os.getpid(), signal.SIGKILL)
    return marker


@pytest.fixture(scope="module")
def engine():
    with Engine(workers=2, seconds=2.0, memory=MEMORY) as e:
        yield e


def run(engine: Engine, fn, items) -> dict:
    out: dict = {}
    engine.run(fn, items, lambda o: out.__setitem__(o.key, o))
    return out


def test_results_errors_and_retries(engine) -> None:
    assert engine.n_workers == 2
    out = run(engine, square, [(f"s{i}", i) for i in range(12)])
    assert {k: o.value for k, o in out.items()} == {f"s{i}": i * i for i in range(12)}
    assert all(o.status == "done" and o.attempts == 1 and o.peak_rss > 0 for o in out.values())
    out = run(engine, boom, [("b", 3)])["b"]
    assert (out.status, out.kind, out.attempts) == ("failed", "error", 2)
    assert out.error.startswith("RuntimeError: boom 3 (test_sweep.py:")
    assert [f["attempt"] for f in out.failures] == [1, 2]
    out = run(engine, bad_input, [("i", 0)])["i"]  # deterministic: not tried again
    assert (out.status, out.kind, out.attempts) == ("failed", "input", 1)
    assert out.error == "p.surv:1:2: the point makes no sense"


def test_the_time_limit_stops_the_task_and_the_sweep_goes_on(engine) -> None:
    t0 = time.monotonic()
    out = run(engine, sleepy, [("slow", 60.0), ("quick", 0.1)])
    assert time.monotonic() - t0 < 40  # never the 60 s of the slow task
    assert out["quick"].status == "done"
    slow = out["slow"]
    assert (slow.status, slow.kind, slow.attempts) == ("failed", "timeout", 2)
    assert slow.error == "over the time limit of 2 s"
    assert engine.restarts >= 2
    # the restarted workers take new tasks
    assert run(engine, square, [("after", 7)])["after"].value == 49


def test_the_memory_limit_stops_the_task(engine) -> None:
    engine.seconds = None  # the memory limit alone, however slowly the machine allocates
    try:
        out = run(engine, hungry, [("fat", int(MEMORY / 2**20) + 20)])["fat"]
    finally:
        engine.seconds = 2.0
    assert (out.status, out.kind, out.attempts) == ("failed", "memory", 2)
    assert out.error.startswith("over the memory limit of 600 MiB (the worker held ")
    assert run(engine, square, [("after", 5)])["after"].value == 25


def test_a_worker_that_dies_loses_no_result(engine, tmp_path) -> None:
    marker = str(tmp_path / "died")
    items = [(f"s{i}", 0.02 * (i % 5)) for i in range(20)]
    out = run(engine, suicide, [("dies", marker)])["dies"]
    assert (out.status, out.value, out.attempts) == ("done", marker, 2)
    assert [f["kind"] for f in out.failures] == ["worker died"]
    # the next run brings the cluster back to its size and loses nothing
    out = run(engine, sleepy, items)
    assert sorted(o.value for o in out.values()) == sorted(v for _, v in items)
    assert all(o.status == "done" for o in out.values())


def test_training_data_through_the_engine_equals_the_local_path(engine) -> None:
    from gain_model.data import generate

    address = engine.cluster.scheduler_address
    local = generate(6, 16, 40, families=("city", "rooms"), chunk=2, progress=False)
    dask = generate(6, 16, 40, families=("city", "rooms"), chunk=2, progress=False,
                    scheduler=address)
    default = generate(6, 16, 40, families=("city", "rooms"), progress=False)
    assert len(local["seen"]) > 6
    for key in local:
        np.testing.assert_array_equal(local[key], dask[key])
        np.testing.assert_array_equal(local[key], default[key])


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


def test_a_small_sweep_completes_and_a_rerun_does_nothing(engine, tmp_path, capsys) -> None:
    from synth.region.reach import maximal_reach_set

    sweep = tmp_path / "small.toml"
    sweep.write_text(f'specs = ["{SPECS / "tiny_room.surv"}", "{SPECS / "tiny_ring.surv"}"]\n'
                     'tasks = ["solve", "reach"]\nbackend = "explicit"\n[grid]\nk = [1, 6, 7]\n')
    out = tmp_path / "out"
    address = engine.cluster.scheduler_address
    assert main(["sweep", str(sweep), "--out", str(out), "--scheduler", address, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert {k: summary[k] for k in ("tasks", "done", "failed", "ran", "skipped", "scheduler")} \
        == {"tasks": 6, "done": 6, "failed": 0, "ran": 6, "skipped": 0, "scheduler": address}
    recs = records(out)
    assert len(recs) == 6 and len({r["point"] for r in recs}) == 6
    for rec in recs:
        problem, sol = solved_with_k(Path(rec["spec"]).resolve(), rec["params"]["k"], tmp_path)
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


def test_a_file_the_spec_names_or_the_code_changes_the_points(tmp_path, monkeypatch) -> None:
    """The resume key covers the spec's own map (no map in the sweep), and the code: editing
    the map or a changed source digest makes new points."""
    import synth.sweep.points as points
    from synth.sweep.sweepfile import load_sweep

    (tmp_path / "room.txt").write_text((MAPS / "tiny_room.txt").read_text())
    spec = tmp_path / "s.surv"
    spec.write_text((SPECS / "tiny_room.surv").read_text().replace('"maps/tiny_room.txt"',
                                                                   '"room.txt"'))
    sweep = tmp_path / "s.toml"
    sweep.write_text('specs = ["s.surv"]\n[grid]\nk = [1, 2]\n')
    before = {p.id for p in points.expand(load_sweep(sweep), [])}
    text = (tmp_path / "room.txt").read_text()
    (tmp_path / "room.txt").write_text(text.replace(".", "#", 1))
    edited = {p.id for p in points.expand(load_sweep(sweep), [])}
    assert len(before) == 2 and not before & edited
    monkeypatch.setattr(points, "code_digests", lambda: {"source": "other", "solver": None})
    assert not {p.id for p in points.expand(load_sweep(sweep), [])} & edited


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


def test_a_killed_worker_and_an_interrupted_sweep_lose_no_result(engine, tmp_path,
                                                                  capsys) -> None:
    spec = tmp_path / "any_map.surv"
    spec.write_text(f'map "{MAPS / "tiny_room.txt"}"\nabstraction block 2\n'
                    'agent speed 2 start (0, 0)\ntarget speed 1 start (0, 1)\n'
                    'always belief <= 1\n')
    sweep = tmp_path / "cities.toml"
    sweep.write_text('specs = ["any_map.surv"]\nbackend = "explicit"\n'
                     '[[generate]]\nfamily = "city"\nsize = 16\ncount = 12\n'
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
        _wait_for(lambda: len(records(out)) >= first + 3, proc)
        kids = psutil.Process(proc.pid).children(recursive=True)  # the replacement included
        proc.send_signal(signal.SIGTERM)
        rc = proc.wait(60)
    finally:
        if proc.poll() is None:  # pragma: no cover - only when an assertion above failed
            proc.kill()
        err.close()
    assert rc == 130, (tmp_path / "stderr.txt").read_text()[-2000:]
    assert "Traceback" not in (tmp_path / "stderr.txt").read_text()
    # every worker process ended with the sweep (the killed one and its replacement too)
    gone, alive = psutil.wait_procs([*workers, *kids], timeout=30)
    assert not alive, alive
    done = records(out)
    assert len({r["point"] for r in done}) == len(done)
    assert all(r["status"] == "done" for r in done), [r["error"] for r in done]
    assert 0 < len(done) < 24

    # the rest, on the module's cluster (resuming does not depend on where the tasks run)
    assert main(["sweep", str(sweep), "--out", str(out), "--scheduler",
                 engine.cluster.scheduler_address, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert (summary["tasks"], summary["skipped"], summary["ran"]) == (24, len(done),
                                                                      24 - len(done))
    assert (summary["done"], summary["failed"]) == (24, 0)
    final = records(out)
    assert len(final) == 24 == len({r["point"] for r in final})
    assert sorted((out / "maps").iterdir()) == sorted(out / "maps" / f"city_16_s{s}.txt"
                                                      for s in range(12))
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


def test_check_and_simulate_tasks_say_what_the_commands_say(engine, tmp_path, capsys) -> None:
    """The check and simulate stages are the code of ``synth check`` and ``synth simulate``:
    the same verdict and the same run; an unrealizable point is not simulated, and says so."""
    sweep = tmp_path / "all.toml"
    sweep.write_text(f'specs = ["{SPECS / "tiny_ring.surv"}"]\nbackend = "explicit"\n'
                     'tasks = ["solve", "reach", "check", "simulate"]\n'
                     '[grid]\nk = [6, 7]\nsteps = 5\n[check]\nplays = 2\nsteps = 5\n')
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), "--scheduler",
                 engine.cluster.scheduler_address, "--json"]) == 0
    capsys.readouterr()
    figs = {r["params"]["k"]: r["figures"] for r in records(out)}
    assert figs[6]["sim_skipped"].startswith("unrealizable from the start")
    assert "sim_receding_gain_sum" not in figs[6]
    solved_with_k(SPECS / "tiny_ring.surv", 7, tmp_path)  # writes tiny_ring_k7.surv
    spec7 = tmp_path / "tiny_ring_k7.surv"
    assert main(["check", str(spec7), "--backend", "native", "--plays", "2", "--steps", "5",
                 "--json"]) in (0, 1)
    check = json.loads(capsys.readouterr().out)
    assert figs[7]["check_sound"] == check["sound"]
    assert figs[7]["check_exhaustive"] == check["claims_exhaustive"]
    assert main(["simulate", str(spec7), "--steps", "5", "--no-pictures", "--json", "--out",
                 str(tmp_path / "sim")]) == 0
    sim = json.loads(capsys.readouterr().out)
    for key in ("steps", "guard_violations", "receding_gain_sum", "decisions",
                "target_lost_steps"):
        assert figs[7][f"sim_{key}"] == sim[key], key
    assert figs[7]["sim_gain"] == sim["gain"] == "exact"


def test_camera_sets_are_a_grid_key(engine, tmp_path, capsys) -> None:
    """``cameras``: one camera set per value; tiny_ring.surv (k = 6) is unrealizable with no
    camera and realizable with one at (0, 4), as ``synth explain`` proposes; a list of cells
    alone is one set, and a camera on an obstacle fails its point, not the sweep."""
    from synth.sweep.points import expand
    from synth.sweep.sweepfile import load_sweep

    sweep = tmp_path / "cams.toml"
    sweep.write_text(f'specs = ["{SPECS / "tiny_ring.surv"}"]\ntasks = ["solve"]\n'
                     'backend = "explicit"\n[grid]\ncameras = [[], [[0, 4]], [[2, 2]]]\n')
    out = tmp_path / "out"
    address = engine.cluster.scheduler_address
    assert main(["sweep", str(sweep), "--out", str(out), "--scheduler", address, "--json"]) == 0
    capsys.readouterr()
    recs = {json.dumps(r["params"]["cameras"]): r for r in records(out)}
    assert recs["[]"]["figures"]["realizable"] is False
    assert recs["[[0, 4]]"]["figures"]["realizable"] is True
    assert recs["[[2, 2]]"]["status"] == "failed"
    assert "obstacle" in recs["[[2, 2]]"]["error"]
    one = tmp_path / "one.toml"
    one.write_text(f'specs = ["{SPECS / "tiny_ring.surv"}"]\n[grid]\ncameras = [[0, 4], [4, 0]]\n')
    (point,) = expand(load_sweep(one), [])
    assert point.params["cameras"] == [[0, 4], [4, 0]]
