"""The sweep engine on a real local Dask cluster of two workers (one cluster for the module):
results, errors recorded and retried once, input errors not retried, the time and memory
limits enforced by restarting the worker, a worker that dies losing nothing; the gain model's
training data through the engine equal to the local path; ``synth sweep --scheduler`` on the
running cluster, its figures equal to the library's."""

from __future__ import annotations

import sys
import time

import cloudpickle
import numpy as np
import pytest
from support import SPECS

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


def suicide(x: int) -> int:
    import os
    import signal

    os.kill(os.getpid(), signal.SIGKILL)
    return x


@pytest.fixture(scope="module")
def engine():
    with Engine(workers=2, seconds=3.0, memory=MEMORY) as e:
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
    assert out.error.startswith("RuntimeError: boom 3 (test_sweep_engine.py:")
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
    assert slow.error == "over the time limit of 3 s"
    assert engine.restarts >= 2
    # the restarted workers take new tasks
    assert run(engine, square, [("after", 7)])["after"].value == 49


def test_the_memory_limit_stops_the_task(engine) -> None:
    out = run(engine, hungry, [("fat", int(MEMORY / 2**20) + 20)])["fat"]
    assert (out.status, out.kind, out.attempts) == ("failed", "memory", 2)
    assert out.error.startswith("over the memory limit of 600 MiB (the worker held ")
    assert run(engine, square, [("after", 5)])["after"].value == 25


def test_a_worker_that_dies_loses_no_result(engine) -> None:
    out = run(engine, square, [(f"s{i}", i) for i in range(6)])
    assert len(out) == 6
    out = run(engine, suicide, [("dies", 1)])["dies"]
    assert (out.status, out.kind, out.attempts) == ("failed", "worker died", 2)
    # the next run brings the cluster back to its size and loses nothing
    out = run(engine, sleepy, [(f"t{i}", 0.02 * (i % 5)) for i in range(30)])
    assert sorted(o.value for o in out.values()) == sorted(0.02 * (i % 5) for i in range(30))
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


def test_synth_sweep_on_a_running_scheduler(engine, tmp_path, capsys) -> None:
    import json

    from synth.compile import load_problem
    from synth.solve.explicit import solve_problem

    sweep = tmp_path / "s.toml"
    sweep.write_text(f'specs = ["{SPECS / "tiny_ring.surv"}"]\nbackend = "explicit"\n'
                     'tasks = ["solve", "reach"]\n[grid]\nk = [6, 7]\n')
    from synth.cli import main

    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--scheduler", engine.cluster.scheduler_address,
                 "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert (summary["tasks"], summary["done"], summary["scheduler"]) == \
        (2, 2, engine.cluster.scheduler_address)
    records = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    for rec in records:
        # the same spec with k written into it, solved by the library directly
        k = rec["params"]["k"]
        text = (SPECS / "tiny_ring.surv").read_text().replace("always belief <= 6",
                                                              f"always belief <= {k}")
        spec = tmp_path / f"ring_{k}.surv"
        spec.write_text(text.replace('map "maps/', f'map "{SPECS}/maps/'))
        sol = solve_problem(load_problem(spec))
        assert rec["figures"]["winning_states"] == sol.winning_states
        assert rec["figures"]["realizable"] == bool(sol.realizable) == (k == 7)
