"""Benchmark of the sweep engine (docs/sweeps.md, "Measured"): two goals of issue 18.

1. A 40-task sweep with 2 workers in <= 0.55 x the time of 1 worker: 40 real points (20
   generated 48 x 48 cities x k in {2, 8}, 2 x 2 blocks, solve and reach, explicit solver), the
   arena cache off so both runs do the same work.
2. Scheduling overhead per task <= 50 ms: trivial tasks (``abs``) through the engine; the
   overhead is the time a worker spends per task, ``wall x workers / tasks``.

"workers busy" is the tasks' own seconds summed over ``wall x workers``: how much of the
workers' time the engine kept filled (on a shared machine the tasks themselves run slower with
two workers, which this separates from the engine's cost).

Times are of :meth:`Engine.run` alone (the cluster's start-up is its own row), medians over
``--repeat`` runs alternating the worker counts, with the load average before and after::

    .venv/bin/python bench/bench_sweep.py [--repeat 3] [--trivial 400]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ["SYNTH_CACHE"] = "off"  # the workers inherit it: every run builds its arenas

ROOT = Path(__file__).resolve().parents[1]
SWEEP = """specs = ["{spec}"]
tasks = ["solve", "reach"]
backend = "explicit"
[[generate]]
family = "city"
size = 48
count = 20
[grid]
k = [2, 8]
block = [2]
agent_start = "first free"
target_start = "last free"
"""


def points(folder: Path) -> list:
    from synth.sweep.points import expand, write_generated
    from synth.sweep.sweepfile import load_sweep

    path = folder / "bench.toml"
    path.write_text(SWEEP.format(spec=ROOT / "specs" / "sweeps" / "maps_k_block.surv"))
    sf = load_sweep(path)
    return expand(sf, write_generated(sf.generate, folder / "maps"))


def timed_run(engine, fn, items) -> tuple[float, int, float]:
    """Wall seconds of the run, failed tasks, and the tasks' own seconds summed."""
    failed, busy = [0], [0.0]

    def count(o) -> None:
        failed[0] += o.status != "done"
        busy[0] += o.seconds or 0.0

    t0 = time.perf_counter()
    engine.run(fn, items, count)
    return time.perf_counter() - t0, failed[0], busy[0]


def main(argv: list[str] | None = None) -> int:
    from synth.sweep.engine import Engine
    from synth.sweep.stages import run_point

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--trivial", type=int, default=400)
    args = ap.parse_args(argv)
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        pts = points(Path(tmp))
        items = [(p.id, p.task) for p in pts]
        sweep_t: dict[int, list[float]] = {1: [], 2: []}
        busy_t: dict[int, list[float]] = {1: [], 2: []}
        start_t: dict[int, list[float]] = {1: [], 2: []}
        trivial_t: dict[int, list[float]] = {1: [], 2: []}
        failures = 0
        for r in range(args.repeat):
            for w in (1, 2) if r % 2 == 0 else (2, 1):
                t0 = time.perf_counter()
                with Engine(workers=w, seconds=600) as engine:
                    start_t[w].append(time.perf_counter() - t0)
                    timed_run(engine, run_point, items[:2 * w])  # imports on every worker
                    seconds, failed, busy = timed_run(engine, run_point, items)
                    sweep_t[w].append(seconds)
                    busy_t[w].append(busy)
                    failures += failed
                    timed_run(engine, abs, [(f"warm{i}", -i) for i in range(4 * w)])
                    trivial = [(f"t{i}", -i) for i in range(args.trivial)]
                    trivial_t[w].append(timed_run(engine, abs, trivial)[0])
                print(f"  run {r + 1}, {w} worker(s): sweep {sweep_t[w][-1]:.2f} s, trivial "
                      f"{trivial_t[w][-1]:.2f} s", file=sys.stderr)
    load1 = os.getloadavg()
    med = {w: statistics.median(v) for w, v in sweep_t.items()}
    print(f"\nload average before {load0[0]:.2f} / {load0[1]:.2f}, after {load1[0]:.2f} / "
          f"{load1[1]:.2f} (1 / 5 min), {os.cpu_count()} cores; medians of {args.repeat} runs\n")
    print("| workers | cluster start s | 40-task sweep s | ratio to 1 worker | task seconds "
          "summed | workers busy | trivial tasks s | per task ms (wall / tasks) | overhead per "
          "task ms (wall x workers / tasks) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for w in (1, 2):
        triv = statistics.median(trivial_t[w])
        busy = statistics.median(busy_t[w])
        print(f"| {w} | {statistics.median(start_t[w]):.2f} | {med[w]:.2f} | "
              f"{med[w] / med[1]:.2f} | {busy:.2f} | {100 * busy / (w * med[w]):.0f} % | "
              f"{triv:.2f} | {1000 * triv / args.trivial:.1f} | "
              f"{1000 * triv * w / args.trivial:.1f} |")
    print(f"\n{len(items)} points per sweep ({failures} failed in all runs); {args.trivial} "
          "trivial tasks; goals: ratio <= 0.55, overhead <= 50 ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
