"""Symbolic scale: the case-study arena and the authors' real map at block 4, 2 and 1.

    .venv/bin/python bench/bench_scale.py                      # every row (about 15 minutes)
    .venv/bin/python bench/bench_scale.py --rows arena:2       # one map and block
    .venv/bin/python bench/bench_scale.py --reach 20           # + R* queries on the native W

Each row is one game: the case-study spec (G p_1, one belief region, agent 4 blocks and target
1 block per step) on a map at block 4 or 2, and at block 1 the map itself with agent 16 and
target 4 cells per step.  Each backend runs in a fresh process (so peak memory is its own):

* native: build the problem, compile (both files' factors, the slugsin), solve with
  ``tools/slugs`` (its own seconds and peak memory), import W as a BDD (W & p_k, the exact
  count); the end-to-end seconds are compile + solver wall + import;
* explicit: build, solve on the IR (skipped above :data:`EXPLICIT_LIMIT` states).

Where both run, the native W is decoded and compared with the explicit W state by state (the
``agree`` column; ``decode`` its seconds).  With ``--reach N`` the native row also times N R*
queries from random winning states (median milliseconds).  A benchmark, not a test: nothing is
asserted about times.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REAL_MAP = ROOT.parent / "shared" / "reference" / "maps" / "chicago4_45_2454_5673_128.png"
MAPS = {"arena": ROOT / "specs" / "maps" / "arena_128.txt", "chicago": REAL_MAP}
EXPLICIT_LIMIT = 30_000_000  # states: beyond, the explicit solver needs more than 8 GB


def spec_text(map_path: Path, block: int) -> str:
    """The case-study spec on ``map_path`` at ``block`` (1: no abstraction), the agent on the
    map's first free cell (row-major), the target anywhere."""
    import numpy as np

    from synth.model.grid import load_map

    r, c = (int(x) for x in np.argwhere(load_map(map_path).free)[0])
    if block == 1:
        abstraction, va, vt = "abstraction none", 16, 4
    else:
        abstraction, va, vt = f"abstraction block {block}", 4, 1
    return (f'map "{map_path}"\n{abstraction}\nagent speed {va} start ({r}, {c})\n'
            f"target speed {vt} start anywhere\nvisibility permissive\nbelief partition one\n"
            "always belief <= 1\n")


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def one(name: str, block: int, backend: str, reach: int, compare: bool) -> dict:
    """One backend on one game, in this process; returns the row's figures."""
    import numpy as np

    import synth.solve.backends as backends
    from synth.compile import parse_spec
    from synth.compile.problem import build_problem

    backends.DENSE_LIMIT = 0  # the matrix is made below, timed apart, only to compare
    t0 = time.perf_counter()
    spec = parse_spec(spec_text(MAPS[name], block), str(ROOT / "specs" / "scale.surv"))
    problem = build_problem(spec)
    out = {"map": name, "block": block, "backend": backend, "locations": problem.game.n,
           "states": problem.game.n_states, "build": time.perf_counter() - t0}
    t1 = time.perf_counter()
    res = backends.winning_region(problem, backend)
    out["total"] = time.perf_counter() - t1
    info = res.info
    out.update(solve=info["seconds"], winning=info["winning_states"],
               realizable=info["realizable"])
    if backend == "native":
        out.update(compile=info["compile_seconds"], imp=info["import_seconds"],
                   solver_mb=float(info.get("solver_peak_mb") or 0),
                   slugsin_mb=info["slugsin_bytes"] / 1e6)
        if reach:
            out["reach_ms"] = reach_queries(problem, res.region, reach)
        if compare:
            t2 = time.perf_counter()
            matrix = res.region.to_matrix()
            out["decode"] = time.perf_counter() - t2
            np.save(Path(compare_path(name, block)), matrix)
    elif compare:
        np.save(Path(compare_path(name, block, "explicit")), res.winning)
    out["peak_mb"] = peak_mb()
    return out


def reach_queries(problem, region, count: int) -> float:
    """Median milliseconds of R* from ``count`` random winning states (seen targets)."""
    import numpy as np

    from synth.region.reach import maximal_reach_set

    game = problem.game
    rng = np.random.default_rng(0)
    times = []
    tries = 0
    while len(times) < count and tries < 100 * count:
        tries += 1
        a, v = int(rng.integers(game.n)), int(rng.integers(game.n))
        if not region.contains(a, v):
            continue
        t0 = time.perf_counter()
        maximal_reach_set(game, region, a, v)
        times.append(time.perf_counter() - t0)
    return 1000 * float(np.median(times)) if times else float("nan")


def compare_path(name: str, block: int, backend: str = "native") -> str:
    return f"/tmp/bench_scale_{name}_{block}_{backend}.npy"


def run_child(name: str, block: int, backend: str, reach: int, compare: bool) -> dict:
    cmd = [sys.executable, __file__, "--one", f"{name}:{block}:{backend}", "--reach", str(reach)]
    if compare:
        cmd.append("--compare")
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        return {"map": name, "block": block, "backend": backend,
                "error": (proc.stderr.strip().splitlines() or ["failed"])[-1]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", default="arena:4,arena:2,arena:1,chicago:4,chicago:2,chicago:1",
                    help="map:block list (maps: arena, chicago)")
    ap.add_argument("--reach", type=int, default=0, help="R* queries per native row")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    ap.add_argument("--compare", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        name, block, backend = args.one.split(":")
        print(json.dumps(one(name, int(block), backend, args.reach, args.compare)))
        return
    import numpy as np

    rows = []
    for item in args.rows.split(","):
        name, block = item.split(":")
        b = int(block)
        probe = run_child(name, b, "native", args.reach, compare=False)
        both = "states" in probe and probe["states"] <= EXPLICIT_LIMIT
        if both:
            probe = run_child(name, b, "native", args.reach, compare=True)
            exp = run_child(name, b, "explicit", 0, compare=True)
            agree = bool(np.array_equal(np.load(compare_path(name, b)),
                                        np.load(compare_path(name, b, "explicit"))))
            probe["agree"] = agree
            rows += [probe, exp]
        else:
            rows.append(probe)
        print(f"  done {item}", file=sys.stderr, flush=True)
    head = ("| map | block | backend | locations | states | build s | compile s | solve s | "
            "import s | end-to-end s | peak MB (python / solver) | W states | agree | "
            "decode s | R* ms |")
    print(head)
    print("|" + "---|" * 15)
    for r in rows:
        if "error" in r:
            print(f"| {r['map']} | {r['block']} | {r['backend']} | {r['error']} |" + " |" * 11)
            continue
        nat = r["backend"] == "native"
        e2e = r["total"]
        print(f"| {r['map']} | {r['block']} | {r['backend']} | {r['locations']:,} | "
              f"{r['states']:,} | {r['build']:.1f} | "
              + (f"{r['compile']:.1f}" if nat else "") + f" | {r['solve']:.1f} | "
              + (f"{r['imp']:.2f}" if nat else "") + f" | {e2e:.1f} | "
              + f"{r['peak_mb']:.0f}" + (f" / {r['solver_mb']:.0f}" if nat else "") + " | "
              + f"{r['winning']:,} | " + ("yes" if r.get("agree") else
                                           ("NO" if r.get("agree") is False else "")) + " | "
              + (f"{r['decode']:.1f}" if "decode" in r else "") + " | "
              + (f"{r['reach_ms']:.1f}" if "reach_ms" in r else "") + " |")


if __name__ == "__main__":
    main()
