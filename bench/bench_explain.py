"""Benchmark of ``synth explain``: every unrealizable shipped spec and the case study on the
shared real map.

    .venv/bin/python bench/bench_explain.py                 # --repeat 3, --budget 6
    .venv/bin/python bench/bench_explain.py --repeat 5 --budget 6

Each shipped spec whose game the explicit solver takes (at most 5,000,000 states) is solved
first; the unrealizable ones, and the case study on ``../shared/reference/maps/
chicago4_45_2454_5673_128.png``, are explained by the real command (``synth explain --json`` in a
fresh process, arena cache as configured) ``--repeat`` times.  One row per case: locations,
states, the counter-play's rounds, the least k, the flips found, the median wall seconds of the
whole command and the median seconds of its searches.  Specs over the explicit limit are listed
as not run.  A benchmark, not a test: nothing here asserts times.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHICAGO = ROOT.parent / "shared" / "reference" / "maps" / "chicago4_45_2454_5673_128.png"


def cases() -> tuple[list[tuple[str, str | None]], list[str]]:
    sys.path.insert(0, str(ROOT))
    from synth.compile.problem import load_problem
    from synth.solve.backends import EXPLICIT_PREFERRED
    from synth.solve.explicit import solve_problem

    run, skipped = [], []
    for spec in sorted((ROOT / "specs").glob("*.surv")):
        problem = load_problem(spec)
        if problem.game.n_states > EXPLICIT_PREFERRED:
            skipped.append(f"{spec.name}: {problem.game.n_states:,} states, over the explicit "
                           "solver's limit (not run)")
            continue
        if not solve_problem(problem).realizable:
            run.append((str(spec.relative_to(ROOT)), None))
    if CHICAGO.exists():
        run.append(("specs/case_study.surv", str(CHICAGO)))
    else:
        skipped.append(f"{CHICAGO}: not found")
    return run, skipped


def explain_once(spec: str, map_path: str | None, budget: float) -> tuple[dict, float]:
    with tempfile.TemporaryDirectory() as d:
        cmd = [str(ROOT / ".venv" / "bin" / "synth"), "explain", spec, "--json",
               "--out", str(Path(d) / "o"), "--budget", str(budget)]
        if map_path:
            cmd += ["--map", map_path]
        t0 = time.perf_counter()
        res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
    return json.loads(res.stdout), wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--budget", type=float, default=6.0)
    args = ap.parse_args()
    run, skipped = cases()
    print(f"| spec | map | locations | states | rounds | least k (spec k) | flips | "
          f"wall s (median of {args.repeat}) | search s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for spec, map_path in run:
        walls, searches, res = [], [], {}
        for i in range(args.repeat):
            res, wall = explain_once(spec, map_path, args.budget)
            walls.append(wall)
            searches.append(res.get("search_seconds") or 0.0)
            print(f"  {spec} run {i + 1}: {wall:.2f} s", file=sys.stderr)
        flips = ", ".join(f"{f['parameter']} {f['spec_value']} -> {f['value']}"
                          for f in res["flips"]) or "none found"
        lk = res["least_k"] if res["least_k"] is not None else res["least_k_status"]
        print(f"| {spec} | {Path(map_path).name if map_path else 'its own'} | "
              f"{res['locations']:,} | {res['states']:,} | {len(res['counterplay']) - 1} | "
              f"{lk} ({res['k']}) | {flips} | {statistics.median(walls):.2f} | "
              f"{statistics.median(searches):.2f} |")
    for s in skipped:
        print(f"not run: {s}")


if __name__ == "__main__":
    main()
