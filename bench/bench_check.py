"""Benchmark of the exhaustive abstraction check: time, peak memory and the memory model.

    .venv/bin/python bench/bench_check.py                  # arena maps 32, 48, 64, block 4
    .venv/bin/python bench/bench_check.py --sizes 32,64,80 --repeat 3
    .venv/bin/python bench/bench_check.py --specs          # the shipped specs, `synth check`

One row per map: the case-study configuration (agent 3 blocks, target 1 block, k = 1, one
region, ``G p_1``) on ``arena_map(SIZE, block=4, seed=0)`` checked by
:func:`synth.check.policy.check_problem` with the explicit concrete game forced
(``--full yes``): fine cells, concrete states and environment edges, the median wall seconds
over ``--repeat`` runs (each in a fresh process, arena cache off), the peak resident memory of
that process, and the policy's estimate ``BASE_BYTES + BYTES_PER_EDGE * edges``.  ``--specs``
times ``synth check`` on each shipped spec and prints every claim's status.  A benchmark, not a
test: nothing here asserts times.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, resource, sys, time
from pathlib import Path
from synth.check.policy import BASE_BYTES, BYTES_PER_EDGE, CheckOptions, check_problem
from synth.compile.problem import load_problem
from synth.model.generators import arena_map
from synth.model.grid import save_ascii

size, d = int(sys.argv[1]), Path(sys.argv[2])
save_ascii(arena_map(size, block=4, seed=0), d / "map.txt")
(d / "s.surv").write_text('map "map.txt"\nabstraction block 4\nagent speed 3 start (0, 0)\n'
                          'target speed 1 start (0, 4)\nalways belief <= 1\n')
problem = load_problem(d / "s.surv")
t0 = time.perf_counter()
out = check_problem(problem, CheckOptions(full="yes", plays=0))
secs = time.perf_counter() - t0
claim = [c for c in out["claims"] if c["claim"].startswith("abstraction soundness")][0]
from synth.check.soundness import concrete_arena, concrete_size
size_c = concrete_size(concrete_arena(problem.grid, 4, 3, 1, problem.visibility), problem.game)
print(json.dumps({"cells": problem.grid.n_free, "states": claim["concrete_states"],
                  "edges": size_c["edges"], "seconds": secs, "status": claim["status"],
                  "held": claim["held"], "sound": out["sound"],
                  "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "model_mib": (BASE_BYTES + BYTES_PER_EDGE * size_c["edges"]) / 2**20}))
"""


def run_size(size: int) -> dict:
    with tempfile.TemporaryDirectory() as d:
        env = {**os.environ, "SYNTH_CACHE": "off"}
        p = subprocess.run([sys.executable, "-c", CHILD, str(size), d], capture_output=True,
                           text=True, env=env, cwd=ROOT)
        if p.returncode:
            raise SystemExit(p.stderr)
        return json.loads(p.stdout.splitlines()[-1])


def bench_sizes(sizes: list[int], repeat: int) -> None:
    print("| map | fine cells | concrete states | env. edges | check s (median) | peak MiB | "
          "model MiB | claim |")
    print("|---|---|---|---|---|---|---|---|")
    for size in sizes:
        runs = [run_size(size) for _ in range(repeat)]
        r = runs[0]
        secs = statistics.median(x["seconds"] for x in runs)
        peak = max(x["peak_mib"] for x in runs)
        print(f"| arena {size}x{size} | {r['cells']:,} | {r['states']:,} | {r['edges']:,} | "
              f"{secs:.1f} | {peak:.0f} | {r['model_mib']:.0f} | "
              f"{r['status']}, {'held' if r['held'] else 'VIOLATED'} |", flush=True)


def bench_specs(repeat: int) -> None:
    print("| spec | check s (median) | sound | claims |")
    print("|---|---|---|---|")
    for spec in sorted((ROOT / "specs").glob("*.surv")):
        times, out = [], None
        for _ in range(repeat):
            p = subprocess.run([sys.executable, "-m", "synth", "check", str(spec), "--json"],
                               capture_output=True, text=True, cwd=ROOT)
            out = json.loads(p.stdout)
            times.append(out["seconds"])
        assert out is not None
        statuses = ", ".join(f"{c['status']}" for c in out["claims"])
        print(f"| {spec.name} | {statistics.median(times):.1f} | {out['verdict']} | "
              f"{statuses} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="32,48,64", help="arena map sizes (block 4)")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--specs", action="store_true", help="time synth check on the specs")
    args = ap.parse_args()
    if args.specs:
        bench_specs(args.repeat)
    else:
        bench_sizes([int(x) for x in args.sizes.split(",")], args.repeat)


if __name__ == "__main__":
    main()
