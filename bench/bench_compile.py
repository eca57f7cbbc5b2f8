"""Compile time and file sizes of the lowerings, by map size and number of belief regions.

    .venv/bin/python bench/bench_compile.py [--sizes 16,32,48,64] [--regions 1,4,9] [--case-study]

For every size N a rooms map N x N (synth.model.generators, seed 0) is compiled without an
abstraction (the game grid is the map), agent speed 2, target speed 1, G p_2, target start
anywhere, with 1 region (`one`), 4 (`grid 2 x 2`) and 9 (`grid 3 x 3`).  Printed per row: the
game's size, the seconds to build the model (arena and IR, synth.model) and to lower it (direct
slugsin; structuredslugs), the sizes of both files and the number of BDD nodes written.
``--case-study`` adds specs/case_study.surv.  The recorded table is in docs/bench-compile.md.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from synth.compile import compile_problem, load_problem, parse_spec  # noqa: E402
from synth.compile.problem import build_problem  # noqa: E402
from synth.model.generators import generate  # noqa: E402
from synth.model.grid import save_ascii  # noqa: E402

PARTITIONS = {1: "one", 4: "grid 2 x 2", 9: "grid 3 x 3"}


def spec_text(partition: str, start: tuple[int, int]) -> str:
    return (f'map "m.txt"\nagent speed 2 start ({start[0]}, {start[1]})\n'
            f"target speed 1 start anywhere\nbelief partition {partition}\n"
            "always belief <= 2\n")


def row(label: str, problem, build_s: float) -> str:
    t0 = time.perf_counter()
    c = compile_problem(problem)
    total = time.perf_counter() - t0
    g = problem.game
    return (f"| {label} | {g.n} | {g.n_values - g.n} | {g.n_states} | {build_s:.2f} | "
            f"{c.seconds['slugsin']:.2f} | {c.seconds['structured']:.2f} | {total:.2f} | "
            f"{len(c.slugsin.encode()) / 1e6:.2f} | {len(c.structured.encode()) / 1e6:.2f} | "
            f"{c.bdd_nodes} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="16,32,48,64")
    ap.add_argument("--regions", default="1,4,9")
    ap.add_argument("--case-study", action="store_true")
    args = ap.parse_args(argv)
    print("| map | locations | beliefs | states | model s | slugsin s | structured s | "
          "compile s | slugsin MB | structured MB | BDD nodes |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    if args.case_study:
        t0 = time.perf_counter()
        p = load_problem(ROOT / "specs" / "case_study.surv")
        print(row("case study (128^2 / block 4), 1 region", p, time.perf_counter() - t0),
              flush=True)
    for n in (int(x) for x in args.sizes.split(",")):
        grid = generate("rooms", n, seed=0)
        free = [tuple(int(x) for x in rc) for rc in zip(*grid.free.nonzero(), strict=True)]
        with tempfile.TemporaryDirectory() as tmp:
            save_ascii(grid, Path(tmp) / "m.txt")
            for m in (int(x) for x in args.regions.split(",")):
                t0 = time.perf_counter()
                spec = parse_spec(spec_text(PARTITIONS[m], free[0]), str(Path(tmp) / "b.surv"))
                p = build_problem(spec)
                print(row(f"rooms {n}x{n}, {m} region{'s' if m > 1 else ''}", p,
                          time.perf_counter() - t0), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
