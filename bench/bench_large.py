"""Benchmark: the main job on maps of any size, as the user runs it.

    .venv/bin/python bench/bench_large.py                       # 256 x 256 (about 10 minutes)
    .venv/bin/python bench/bench_large.py --sizes 256 512       # and 512 x 512
    .venv/bin/python bench/bench_large.py --maps chicago_mosaic city --check full

Per map (bench/large_maps.py: the shared map's mosaic and the generated families) and size:
the case study's requirement scaled to the map (blocks of size / 32 cells, so the game grid is
the case study's 32 x 32; the agent 4 blocks and the target 1 block per step; one belief region
and G p_1 unless ``--partition`` and ``--k`` say otherwise), run as ``synth main --spec SPEC
--json --check quick`` in a fresh process with its own cache (cold), its peak memory read by
``/usr/bin/time``.  Then ``synth simulate`` on the same
spec with the exact gain and with the CNN (``--gain cnn``, the receding planner asking the
U-Net where it searches), and the baseline, each with the evasive and the random target.

Columns: the abstraction, locations, states, verdict (after the refinement the main job runs on
an unrealizable spec, and its ending), the stages' seconds (compile, solve,
check, total), peak memory, the check's verdict, and per planner the receding gain and the
decision time (median and 95th percentile).  A benchmark, not a test: nothing is asserted.  The
issue's goals: 512^2 end to end <= 5 min and 1024^2 <= 15 min, <= 8 GB; decision median
<= 100 ms at 512^2 and <= 250 ms at 1024^2; the CNN planner's receding gain >= 0.9 x the exact
planner's.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from large_maps import FAMILIES, chicago_mosaic, family_map  # noqa: E402

SYNTH = [sys.executable, "-m", "synth"]
SPEC = """map "{map}"
abstraction block {block}
agent speed 4 start ({ar}, {ac})
target speed 1 start ({tr}, {tc})
visibility permissive
belief partition {partition}
always belief <= {k}
collision allowed
planner steps {steps} gain auto target random seed 0
"""


def timed(args: list[str], env: dict, timeout: float) -> tuple[dict, float, int, float]:
    """One command under ``/usr/bin/time -v``: its JSON line, wall seconds, exit code and peak
    resident memory (GiB); exit 124 when it ran past ``timeout``."""
    t0 = time.perf_counter()
    try:
        out = subprocess.run(["/usr/bin/time", "-v", *SYNTH, *args], capture_output=True,
                             text=True, cwd=ROOT, env=env, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {}, time.perf_counter() - t0, 124, float("nan")
    secs = time.perf_counter() - t0
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", out.stderr)
    peak = int(m.group(1)) / 2**20 if m else float("nan")
    lines = out.stdout.strip().splitlines()
    try:
        data = json.loads(lines[-1]) if lines else {}
    except json.JSONDecodeError:
        data = {}
    return data, secs, out.returncode, peak


def spec_for(map_path: Path, grid, size: int, steps: int, work: Path, k: int = 1,
             partition: str = "one") -> Path:
    import numpy as np

    free = np.argwhere(grid.free)
    a, t = free[0], free[min(len(free) - 1, 50)]
    path = work / f"{map_path.stem}.surv"
    path.write_text(SPEC.format(map=map_path, block=max(1, size // 32), ar=a[0], ac=a[1],
                                tr=t[0], tc=t[1], steps=steps, k=k, partition=partition))
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[256])
    ap.add_argument("--maps", nargs="+", default=["chicago_mosaic", "city"],
                    help=f"chicago_mosaic and any of {', '.join(FAMILIES)}")
    ap.add_argument("--check", choices=["quick", "full"], default="quick")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--timeout", type=float, default=1800.0)
    ap.add_argument("--k", type=int, default=1)
    ap.add_argument("--partition", default="one", help='"one" or "grid R x C"')
    args = ap.parse_args()
    from synth.model.grid import save_ascii

    rows, runs = [], []
    with tempfile.TemporaryDirectory(prefix="bench-large-") as tmp:
        work = Path(tmp)
        for size in args.sizes:
            for name in args.maps:
                grid = chicago_mosaic(size) if name == "chicago_mosaic" else family_map(name,
                                                                                         size)
                map_path = work / f"{grid.name}.txt"
                save_ascii(grid, map_path)
                spec = spec_for(map_path, grid, size, args.steps, work, args.k, args.partition)
                env = {**os.environ, "SYNTH_CACHE": str(work / f"cache-{grid.name}")}
                s, secs, rc, peak = timed(["main", "--spec", str(spec), "--out",
                                           str(work / f"out-{grid.name}"), "--json",
                                           "--check", args.check], env, args.timeout)
                check = s.get("check") or {}
                solve = s.get("solve") or {}
                solve_s = max([v.get("seconds", 0.0) for v in solve.values()
                               if isinstance(v, dict)] or [0.0])
                ending = (s.get("refinement") or {}).get("ending", "")
                rows.append((grid.name, size, s.get("abstraction", "?"), s.get("locations"),
                             s.get("states"), s.get("realizable"), ending or "-",
                             f"{(s.get('compile') or {}).get('seconds', 0):.1f}",
                             f"{solve_s:.1f}", f"{check.get('seconds', 0) or 0:.1f}",
                             f"{secs:.1f}", f"{peak:.2f}", check.get("verdict"), rc))
                if not s.get("realizable"):
                    continue
                for gain, baseline in (("exact", None), ("cnn", None), (None, "still")):
                    for target in ("evasive", "random"):
                        extra = (["--gain", gain] if gain else []) + (
                            ["--baseline", baseline] if baseline else [])
                        r, _, rc, _ = timed(["simulate", str(spec), "--steps", str(args.steps),
                                             "--target", target, "--no-pictures", "--out",
                                             str(work / f"sim-{grid.name}"), "--json", *extra],
                                            env, args.timeout)
                        runs.append((grid.name, size, gain or f"baseline {baseline}", target,
                                     f"{r.get('receding_gain_sum', float('nan')):.2f}",
                                     f"{1000 * r.get('decision_seconds_median', 0):.0f}",
                                     f"{1000 * r.get('decision_seconds_p95', 0):.0f}",
                                     r.get("guard_violations"),
                                     (r.get("fine_map") or {}).get("held"), rc))
    print("| map | size | abstraction | locations | states | realizable | refinement | compile s "
          "| solve s | check s | total s | peak GiB | check | exit |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(str(x) for x in r) + " |")
    print()
    print("| map | size | planner gain | target | receding gain sum | decision median ms "
          "| decision p95 ms | guard violations | fine map held | exit |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in runs:
        print("| " + " | ".join(str(x) for x in r) + " |")


if __name__ == "__main__":
    main()
