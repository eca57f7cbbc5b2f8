"""Benchmark: build the belief-game IR and solve G p_1 explicitly (Foundation issue).

    .venv/bin/python bench/bench_game.py [--sizes 16 32 48 64] [--repeat 3] [--markdown FILE]

For every size N the game is the case-study configuration on an N x N abstraction: the Fig.-1-like
arena generator at 4N x 4N (``arena_map(4N, seed=0)``, N = 32 is ``specs/maps/arena_128.txt``),
4 x 4 blocks, agent speed 4, target speed 1, one region, k = 1.  A second table does the same on
N x N concrete grids (``arena_map`` coarsened, no abstraction).  Each configuration runs in a fresh
subprocess so the peak resident memory (ru_maxrss) is its own.  Times are medians over
``--repeat`` runs: wall-clock and the process's CPU time (which a busy second core does not
inflate as much).  The arena cache is bypassed (``SYNTH_CACHE=off``), so "build" is cold.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

CHILD = r"""
import json, resource, sys, time
import numpy as np
from synth.model.generators import arena_map
from synth.model.mapset import coarse
from synth.model.abstraction import block_arena
from synth.model.arena import grid_arena
from synth.model.game import build_game
from synth.solve.explicit import solve
n, mode = int(sys.argv[1]), sys.argv[2]
fine = arena_map(4 * n, block=4, seed=0)
t0 = time.perf_counter()
c0 = time.process_time()
if mode == "abstract":
    arena = block_arena(fine, 4, 4, 1)
else:
    arena = grid_arena(coarse(fine, 4), 4, 1)
t1 = time.perf_counter()
game = build_game(arena, k=1, agent_start=0, target_start=1)
t2 = time.perf_counter()
c2 = time.process_time()
sol = solve(game, "G")
t3 = time.perf_counter()
c3 = time.process_time()
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(dict(locations=arena.n, values=game.n_values, states=game.n_states,
    env_edges=int(len(game.env_succ)), arena_s=t1 - t0, game_s=t2 - t1, build_s=t2 - t0,
    solve_s=t3 - t2, build_cpu_s=c2 - c0, solve_cpu_s=c3 - c2, iterations=sol.iterations,
    winning=sol.winning_states,
    realizable=sol.realizable, peak_mb=peak)))
"""


def run(n: int, mode: str) -> dict:
    env = dict(os.environ, SYNTH_CACHE="off")
    out = subprocess.run([sys.executable, "-c", CHILD, str(n), mode], capture_output=True,
                         text=True, check=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 32, 48, 64])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--markdown", default=None, help="also write the tables to this file")
    args = ap.parse_args()
    lines = []
    for mode in ("abstract", "grid"):
        title = ("N x N abstraction of a 4N x 4N arena (4x4 blocks)" if mode == "abstract"
                 else "N x N concrete grid")
        lines += [f"### {title}", "",
                  "| N | locations | states | env edges | build IR (s) | build CPU (s) "
                  "| solve G p_1 (s) | solve CPU (s) | iterations | winning | peak MB |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for n in args.sizes:
            runs = []
            for i in range(args.repeat):
                runs.append(run(n, mode))
                print(f"[{mode} {n}x{n}] run {i + 1}/{args.repeat}: build "
                      f"{runs[-1]['build_s']:.2f} s, solve {runs[-1]['solve_s']:.2f} s",
                      file=sys.stderr, flush=True)
            r = runs[0]
            build = statistics.median(x["build_s"] for x in runs)
            solve = statistics.median(x["solve_s"] for x in runs)
            build_cpu = statistics.median(x["build_cpu_s"] for x in runs)
            solve_cpu = statistics.median(x["solve_cpu_s"] for x in runs)
            peak = max(x["peak_mb"] for x in runs)
            lines.append(f"| {n} | {r['locations']} | {r['states']:,} | {r['env_edges']:,} | "
                         f"{build:.2f} | {build_cpu:.2f} | {solve:.2f} | {solve_cpu:.2f} | "
                         f"{r['iterations']} | {r['winning']:,} | "
                         f"{peak:.0f} |")
        lines.append("")
    text = "\n".join(lines)
    print(text)
    if args.markdown:
        Path(args.markdown).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
