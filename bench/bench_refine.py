"""Benchmark of the refinement (CEGAR, ``synth refine``) against the uniform blocks.

    .venv/bin/python bench/bench_refine.py                 # the real map, specs/maps, families
    .venv/bin/python bench/bench_refine.py --only real --check   # + the exhaustive check
    .venv/bin/python bench/bench_refine.py --repeat 3 --only real

One row per map, with the case-study settings (agent speed 4, target speed 1 in blocks, k = 1,
one belief region, ``G p_1``; the agent on the first free cell, the target on the free cell
nearest four cells to its right): the uniform 4 x 4 and 2 x 2 abstractions (realizable or not,
locations, seconds to build and solve with the explicit solver) and the refinement from 4 x 4
(:func:`synth.refine.run.run`: realizable or not, locations, regions, rounds, seconds of the
loop, fine arena included, and of the written spec read back and solved).  Maps: the shared real
map (``/work/shared/reference/maps/chicago4_45_2454_5673_128.png``), every map of ``specs/maps/``
with at least 16 cells a side, and the generated families city, rooms, clutter, caves, oblique at
64 x 64, seed 0.  Every row runs in a fresh process with the arena cache off; seconds are the
median over ``--repeat`` runs.  ``--check`` adds ``synth check --json`` on the refined spec (its
seconds, peak memory and every claim's status).  A benchmark, not a test: nothing here asserts
times.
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
REAL = Path("/work/shared/reference/maps/chicago4_45_2454_5673_128.png")
FAMILIES = ("city", "rooms", "clutter", "caves", "oblique")

CHILD = r"""
import json, sys, time
from pathlib import Path
import numpy as np
from synth.compile.problem import load_problem
from synth.model.grid import load_map, save_ascii
from synth.model.generators import generate
from synth.refine.cegar import RefineOptions
from synth.refine.run import run
from synth.solve.explicit import solve_problem

source, d, seconds = sys.argv[1], Path(sys.argv[2]), float(sys.argv[3])
if source.startswith("family:"):
    grid = generate(source.split(":")[1], 64, seed=0)
    save_ascii(grid, d / "map.txt")
    map_path = d / "map.txt"
else:
    map_path = Path(source)
    grid = load_map(map_path)
cells = np.argwhere(grid.free)
a = cells[0]
t = cells[np.argmin(((cells - (a + [0, 4])) ** 2).sum(axis=1))]
row = {"map": grid.name, "cells": int(grid.n_free)}
for block in (4, 2):
    (d / f"b{block}.surv").write_text(
        f'map "{map_path}"\nabstraction block {block}\nagent speed 4 start ({a[0]}, {a[1]})\n'
        f'target speed 1 start ({t[0]}, {t[1]})\nbelief partition one\nalways belief <= 1\n')
    t0 = time.perf_counter()
    p = load_problem(d / f"b{block}.surv")
    if p.game.n_states > 10_000_000:
        row[f"b{block}"] = {"realizable": None, "locations": p.game.n, "seconds": None,
                            "note": f"{p.game.n_states:,} states: not solved"}
        continue
    sol = solve_problem(p)
    row[f"b{block}"] = {"realizable": bool(sol.realizable), "locations": p.game.n,
                        "seconds": time.perf_counter() - t0}
    if block == 4:
        problem4 = p
from synth.errors import SynthError
try:
    res = run(problem4, d / "refined", options=RefineOptions(seconds=seconds), pictures=False)
except SynthError as exc:
    row["refined"] = {"realizable": None, "note": exc.message}
    print(json.dumps(row))
    sys.exit(0)
r = res.to_json()
row["refined"] = {"realizable": r["realizable"], "locations": r["locations"],
                  "regions": r["regions"], "rounds": r["rounds"],
                  "seconds": r["refine_seconds"], "spec_check_seconds": r["spec_check"]["seconds"],
                  "same_W": r["spec_check"]["same_winning_region"], "stopped": r["stopped"],
                  "fine": r["reached_fine_map"], "spec": r["spec"]}
print(json.dumps(row))
"""


def sources(only: str) -> list[str]:
    out = []
    if only in ("all", "real") and REAL.exists():
        out.append(str(REAL))
    if only in ("all", "maps"):
        from synth.model.grid import load_map

        for p in sorted((ROOT / "specs" / "maps").glob("*.txt")):
            g = load_map(p)
            if min(g.shape) >= 16:
                out.append(str(p))
    if only in ("all", "families"):
        out += [f"family:{f}" for f in FAMILIES]
    return out


def one_row(source: str, seconds: float) -> dict:
    d = Path(tempfile.mkdtemp(prefix="bench-refine-"))
    (d / "refined").mkdir()
    env = {**os.environ, "SYNTH_CACHE": "off"}
    r = subprocess.run([sys.executable, "-c", CHILD, source, str(d), str(seconds)],
                       capture_output=True, text=True, cwd=ROOT, env=env)
    if r.returncode != 0:
        raise SystemExit(f"{source}: {r.stderr.strip().splitlines()[-1]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def check_row(spec: str) -> dict:
    """``synth check --json`` on the refined spec under /usr/bin/time (peak memory)."""
    import time

    t0 = time.perf_counter()
    r = subprocess.run(["/usr/bin/time", "-v", sys.executable, "-m", "synth", "check", spec,
                        "--json"], capture_output=True, text=True, cwd=ROOT)
    secs = time.perf_counter() - t0
    out = json.loads(r.stdout.strip().splitlines()[-1])
    peak = [ln for ln in r.stderr.splitlines() if "Maximum resident" in ln]
    return {"sound": out["sound"], "seconds": secs,
            "peak_mib": int(peak[0].split()[-1]) / 1024 if peak else None,
            "claims": [(c["claim"], c["status"], c.get("held")) for c in out["claims"]]}


def fmt(cell: dict | None) -> str:
    if cell is None or cell.get("realizable") is None:
        return "n/a | " + (f"{cell['locations']:,}" if cell else "") + " | n/a"
    return (f"{'yes' if cell['realizable'] else 'no'} | {cell['locations']:,} | "
            f"{cell['seconds']:.1f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=("all", "real", "maps", "families"), default="all")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=240.0,
                    help="the refinement's time limit per map")
    ap.add_argument("--check", action="store_true", help="synth check the refined specs")
    args = ap.parse_args(argv)
    print("| map | free cells | block 4: realizable | locations | s | block 2: realizable | "
          "locations | s | refined: realizable | locations | regions | rounds | s | "
          "stopped |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    checks = []
    for src in sources(args.only):
        rows = [one_row(src, args.seconds) for _ in range(args.repeat)]
        row = rows[0]
        for key in ("b4", "b2", "refined"):
            vals = [r[key]["seconds"] for r in rows if r[key].get("seconds") is not None]
            if vals:
                row[key]["seconds"] = statistics.median(vals)
        ref = row["refined"]
        if ref.get("realizable") is None:
            print(f"| {row['map']} | {row['cells']:,} | {fmt(row['b4'])} | {fmt(row['b2'])} | "
                  f"n/a | | | | | {ref['note'][:70]} |", flush=True)
            continue
        print(f"| {row['map']} | {row['cells']:,} | {fmt(row['b4'])} | {fmt(row['b2'])} | "
              f"{'yes' if ref['realizable'] else 'no'} | {ref['locations']:,} | "
              f"{ref['regions']} | {ref['rounds']} | {ref['seconds']:.1f} | "
              f"{ref['stopped'][:60]} |", flush=True)
        sys.stderr.write(f"  {row['map']}: written spec read back and solved in "
                         f"{ref['spec_check_seconds']:.1f} s, same W: {ref['same_W']}\n")
        if args.check:
            checks.append((row["map"], check_row(ref["spec"])))
    for name, c in checks:
        print(f"\nsynth check on the refined spec of {name}: sound {c['sound']}, "
              f"{c['seconds']:.0f} s, peak {c['peak_mib']:.0f} MiB")
        for claim, status, held in c["claims"]:
            print(f"  {claim}: {status}, held {held}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
