"""Benchmark: the timing goals of the certificates issue, each measured the way the goal names it:
the command a user runs, end to end, in a fresh process, under a stated cache state.

    .venv/bin/python bench/bench_goals.py                 # the quick goals (about 4 minutes)
    .venv/bin/python bench/bench_goals.py --repeat 3      # medians of 3
    .venv/bin/python bench/bench_goals.py --chicago       # + make synth MAP=<the shared map>
    .venv/bin/python bench/bench_goals.py --concrete      # + the concrete game's W certificate
                                                          #   (two native solves: 15 minutes)
    .venv/bin/python bench/bench_goals.py --large         # + synth check on city_256 and 1024^2

Cache states (``$SYNTH_CACHE``, a fresh folder per state so nothing else leaks in):

* ``cold``: empty (arenas, concrete relations and stage results are all built);
* ``arenas``: the game's own arena built (as after ``synth solve`` on the same spec), nothing
  else (the fine map's arena and the concrete relations of the check are not);
* ``warm``: after one run of the same command (arenas, relations and, for ``synth main``, the
  stage store).

Rows: the command, the cache state, the median wall seconds over ``--repeat`` runs (``--repeat``
fresh processes; for ``cold`` each run gets its own empty cache; the wall time includes Python's
start), the peak resident memory of the last run (its own, read by a wrapper process), its exit
code, and the goal.  A benchmark, not a test: nothing here asserts times.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SYNTH = [sys.executable, "-m", "synth"]
CHICAGO = ROOT.parent / "shared" / "reference" / "maps" / "chicago4_45_2454_5673_128.png"


# a wrapper process whose only child is the command: its children's peak RSS is the command's
# (and the wall time around it alone, without the wrapper's own start)
WRAP = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
        "r = subprocess.run(sys.argv[1:], capture_output=True); t = time.perf_counter() - t; "
        "print(t, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, r.returncode)")


def timed(cmd: list[str], cache: Path, cwd: Path = ROOT) -> tuple[float, int, float]:
    """One fresh process: (wall seconds, exit code, its peak RSS in GiB)."""
    env = {**os.environ, "SYNTH_CACHE": str(cache)}
    r = subprocess.run([sys.executable, "-c", WRAP, *cmd], cwd=cwd, env=env,
                       capture_output=True, text=True)
    secs, peak_kib, rc = r.stdout.split()[-3:]
    return float(secs), int(rc), int(peak_kib) / 2**20


def measure(name: str, cmd: list[str], states: list[str], repeat: int, goal: str,
            work: Path, prepare: list[str] | None = None) -> list[dict]:
    """``cmd`` under each cache state of ``states`` (module docstring)."""
    rows = []
    for state in states:
        secs, rc, peak = [], 0, 0.0
        shared = Path(tempfile.mkdtemp(prefix=f"{state}-", dir=work))
        if state == "arenas" and prepare:
            timed(prepare, shared)
        if state == "warm":
            timed(cmd, shared)
        for _ in range(repeat):
            cache = Path(tempfile.mkdtemp(prefix="cold-", dir=work)) if state == "cold" \
                else shared
            s, rc, peak = timed(cmd, cache)
            secs.append(s)
        rows.append({"command": name, "cache": state, "seconds": statistics.median(secs),
                     "rc": rc, "peak_gib": peak, "goal": goal})
        print(f"  {name} [{state}]: {statistics.median(secs):.2f} s (rc {rc})", file=sys.stderr,
              flush=True)
    return rows


def block2_spec(work: Path) -> Path:
    """The case study at block 2 on the arena (the solve goal's game, about 1.1 x 10^7
    states)."""
    text = (ROOT / "specs" / "case_study.surv").read_text()
    text = text.replace('"maps/arena_128.txt"', f'"{(ROOT / "specs/maps/arena_128.txt")}"')
    text = text.replace("abstraction block 4", "abstraction block 2")
    path = work / "case_study_b2.surv"
    path.write_text(text)
    return path


def bad_spec(work: Path) -> Path:
    path = work / "bad.surv"
    path.write_text('map "x.txt"\nabstraction blok 4\n')
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--chicago", action="store_true")
    ap.add_argument("--concrete", action="store_true")
    ap.add_argument("--large", action="store_true")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench-goals-"))
    case = str(ROOT / "specs" / "case_study.surv")
    rows: list[dict] = []
    try:
        rows += measure("synth --help", SYNTH + ["--help"], ["warm"], max(args.repeat, 5),
                        "<= 0.5 s", work)
        rows += measure("synth solve BAD.surv (an error)", SYNTH + ["solve", str(bad_spec(work))],
                        ["warm"], max(args.repeat, 5), "<= 0.5 s", work)
        b2 = str(block2_spec(work))
        for backend in ("explicit", "native"):
            rows += measure(f"synth solve b2 --backend {backend}",
                            SYNTH + ["solve", b2, "--backend", backend], ["warm"], args.repeat,
                            "native <= 0.5 x explicit", work)
        rows += measure("synth check case_study", SYNTH + ["check", case],
                        ["cold", "arenas", "warm"], args.repeat, "<= 30 s", work,
                        prepare=SYNTH + ["solve", case])
        out = work / "out"
        rows += measure("synth main (make synth)", SYNTH + ["main", "--out", str(out)],
                        ["cold", "warm"], args.repeat, "<= 60 s; rerun <= 20 s", work)
        if args.chicago:
            rows += measure("synth main --map chicago", SYNTH + ["main", "--map", str(CHICAGO),
                                                                 "--out", str(work / "chi")],
                            ["arenas", "warm"], 1, "<= 120 s", work,
                            prepare=SYNTH + ["solve", case, "--map", str(CHICAGO)])
        if args.concrete:
            rows += concrete_certificate(work)
        if args.large:
            for spec in large_specs(work):
                rows += measure(f"synth check {spec.stem}", SYNTH + ["check", str(spec)],
                                ["cold"], 1, "an answer, no traceback, <= 8 GB", work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print("| command | cache | median s | peak GiB | exit | goal |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['command']} | {r['cache']} | {r['seconds']:.2f} | {r['peak_gib']:.2f} | "
              f"{r['rc']} | {r['goal']} |")
    explicit = [r for r in rows if r["command"].endswith("explicit")]
    native = [r for r in rows if r["command"].endswith("native")]
    if explicit and native:
        print(f"\nsynth solve at block 2: native / explicit = "
              f"{native[0]['seconds'] / explicit[0]['seconds']:.2f}")


CERTIFICATE_CHILD = r"""
import json, sys, time
from synth.check.solver_certificate import native_certificate_claim
from synth.compile.problem import load_problem
from synth.solve.backends import winning_region
p = load_problem(sys.argv[1])
t = time.perf_counter(); res = winning_region(p, "native"); solve = time.perf_counter() - t
t = time.perf_counter(); c = native_certificate_claim(p, res); cert = time.perf_counter() - t
print(json.dumps({"solve": solve, "certificate": cert, "held": c.held, "status": c.status}))
"""


def concrete_certificate(work: Path) -> list[dict]:
    """The native W of the concrete 128 x 128 game certified after its solve (the goal's own
    measure: the certificate's seconds, not the solve's), with the concrete relations cold and
    then warm (after ``synth check specs/case_study.surv``, whose concrete game has the same
    relations)."""
    import json

    spec = str(ROOT / "specs" / "case_study_concrete.surv")
    rows = []
    cache = Path(tempfile.mkdtemp(prefix="concrete-", dir=work))
    for state in ("cold", "warm"):
        if state == "warm":
            timed(SYNTH + ["check", str(ROOT / "specs" / "case_study.surv")], cache)
        env = {**os.environ, "SYNTH_CACHE": str(cache)}
        r = subprocess.run([sys.executable, "-c", CERTIFICATE_CHILD, spec], cwd=ROOT, env=env,
                           capture_output=True, text=True)
        out = json.loads(r.stdout.strip().splitlines()[-1])
        rows.append({"command": f"certificate of the concrete W (solve {out['solve']:.0f} s, "
                                f"{out['status']}, held {out['held']})", "cache": state,
                     "seconds": out["certificate"], "rc": r.returncode, "peak_gib": 0.0,
                     "goal": "<= 60 s after its solve"})
        print(f"  concrete certificate [{state}]: {out['certificate']:.1f} s", file=sys.stderr,
              flush=True)
    return rows


def large_specs(work: Path) -> list[Path]:
    """city_256 at block 2 and a generated 1024 x 1024 city at block 8 (the case-study
    settings)."""
    import numpy as np

    sys.path.insert(0, str(ROOT))
    from synth.model.generators import city_map
    from synth.model.grid import load_map, save_ascii

    save_ascii(city_map(1024, seed=0), work / "city_1024.txt")
    out = []
    for name, map_path, block in (("city_256_b2", ROOT / "specs/maps/city_256.txt", 2),
                                  ("city_1024_b8", work / "city_1024.txt", 8)):
        free = np.argwhere(load_map(map_path).free)
        a, t = free[0], free[len(free) // 2]
        spec = work / f"{name}.surv"
        spec.write_text(f'map "{map_path}"\nabstraction block {block}\nagent speed 4 start '
                        f"({a[0]}, {a[1]})\ntarget speed 1 start ({t[0]}, {t[1]})\n"
                        "visibility permissive\nbelief partition one\nalways belief <= 1\n"
                        "collision allowed\n")
        out.append(spec)
    return out


if __name__ == "__main__":
    main()
