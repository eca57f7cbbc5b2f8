"""Benchmark of the native slugs-compatible solver on the shared corpus (and extra specs).

    .venv/bin/python bench/bench_slugs.py            # corpus without basicEvasion (seconds)
    .venv/bin/python bench/bench_slugs.py --all      # + basicEvasion (about a minute or more)
    .venv/bin/python bench/bench_slugs.py --surveillance 16,32,64   # + compiled rooms NxN games
    .venv/bin/python bench/bench_slugs.py --case-study              # + specs/case_study.surv
    .venv/bin/python bench/bench_slugs.py --spec out/x/x.slugsin --options "--partitioned"
    SLUGS=/path/to/upstream/slugs .venv/bin/python bench/bench_slugs.py --upstream

Prints one row per spec: verdict, |W| check against expected.json, wall-clock seconds and
peak memory (from the solver's --json summary).  With --upstream the upstream binary's time
is measured in the same run.  A benchmark, not a test: nothing here asserts times.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus" / "slugs-examples"
NATIVE = ROOT / "tools" / "slugs" / "build" / "slugs"


def corpus_specs(include_big: bool) -> list[tuple[Path, dict | None]]:
    expected = json.loads((CORPUS / "expected.json").read_text())
    out = []
    for e in expected:
        f = e["file"]
        if f.endswith(".structuredslugs"):
            f = f[: -len(".structuredslugs")] + ".compiled.slugsin"
        if "basicEvasion" in f and not include_big:
            continue
        out.append((CORPUS / f, e))
    return out


def surveillance_specs(sizes: list[int], tmp: Path) -> list[tuple[Path, None]]:
    """Compile rooms NxN surveillance games (as bench/bench_compile.py: agent speed 2, target
    speed 1 anywhere, one belief region, always belief <= 2) to .slugsin files in ``tmp``."""
    sys.path.insert(0, str(ROOT))
    from synth.compile import compile_problem, parse_spec
    from synth.compile.problem import build_problem
    from synth.model.generators import generate
    from synth.model.grid import save_ascii

    out = []
    for n in sizes:
        grid = generate("rooms", n, seed=0)
        r, c = (int(v[0]) for v in grid.free.nonzero())
        d = tmp / f"rooms{n}"
        d.mkdir()
        save_ascii(grid, d / "m.txt")
        text = (f'map "m.txt"\nagent speed 2 start ({r}, {c})\n'
                "target speed 1 start anywhere\nbelief partition one\nalways belief <= 2\n")
        problem = build_problem(parse_spec(text, str(d / "b.surv")))
        f = d / f"surveillance_rooms_{n}x{n}.slugsin"
        f.write_text(compile_problem(problem, structured=False).slugsin)
        out.append((f, None))
    return out


def case_study_spec(tmp: Path) -> list[tuple[Path, None]]:
    """specs/case_study.surv (the paper's case study) compiled to .slugsin."""
    sys.path.insert(0, str(ROOT))
    from synth.compile import compile_problem, load_problem

    f = tmp / "case_study.slugsin"
    f.write_text(compile_problem(load_problem(ROOT / "specs" / "case_study.surv"),
                                 structured=False).slugsin)
    return [(f, None)]


def run_native(spec: Path, options: list[str]) -> dict:
    p = subprocess.run([str(NATIVE), "--json", *options, str(spec)], capture_output=True,
                       text=True)
    if p.returncode != 0:
        return {"error": p.stderr.strip().splitlines()[-1] if p.stderr.strip() else "failed"}
    return json.loads(p.stdout.strip().splitlines()[-1])


def run_upstream(binary: str, spec: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([binary, str(spec)], capture_output=True, text=True)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--all", action="store_true", help="include basicEvasion (slow)")
    ap.add_argument("--spec", nargs="*", default=[], help="extra .slugsin files")
    ap.add_argument("--options", default="", help="extra options for the native solver")
    ap.add_argument("--upstream", action="store_true", help="also time $SLUGS")
    ap.add_argument("--no-corpus", action="store_true")
    ap.add_argument("--surveillance", default="", help="rooms map sizes, e.g. 16,32,64")
    ap.add_argument("--case-study", action="store_true", help="+ specs/case_study.surv")
    args = ap.parse_args()
    if not NATIVE.exists():
        subprocess.run(["make", "-s", "-C", str(ROOT / "tools" / "slugs")], check=True)
    upstream = os.environ.get("SLUGS") if args.upstream else None
    specs = [] if args.no_corpus or not CORPUS.exists() else corpus_specs(args.all)
    specs += [(Path(s), None) for s in args.spec]
    tmpdir = tempfile.TemporaryDirectory(prefix="bench-slugs-")
    if args.surveillance:
        sizes = [int(x) for x in args.surveillance.split(",")]
        specs += surveillance_specs(sizes, Path(tmpdir.name))
    if args.case_study:
        specs += case_study_spec(Path(tmpdir.name))
    options = shlex.split(args.options)
    head = (f"{'spec':<62} {'verdict':<8} {'|W| check':<10} {'wall s':>9} {'cpu s':>9} "
            f"{'peak MB':>8} {'|W|':>12}")
    if upstream:
        head += f" {'upstream s':>10}"
    print(head)
    print("-" * len(head))
    total = cpu = 0.0
    for spec, exp in specs:
        r = run_native(spec, options)
        name = spec.name.replace(".compiled.slugsin", "").replace(".slugsin", "")
        if "error" in r:
            print(f"{name:<62} ERROR {r['error']}")
            continue
        check = "-"
        if exp is not None:
            good = (r["realizable"] == exp["realizable_default"]
                    and r["winning_all_encodings"] == exp["winning_all_encodings"]
                    and r["winning_valid_range"] == exp["winning_valid_range"])
            check = "ok" if good else "MISMATCH"
        verdict = "real" if r["realizable"] else "unreal"
        row = (f"{name[:62]:<62} {verdict:<8} {check:<10} {r['seconds']:>9.3f} "
               f"{r['cpu_seconds']:>9.3f} {r['peak_memory_mb']:>8.1f} "
               f"{r['winning_valid_range']:>12}")
        if upstream:
            row += f" {run_upstream(upstream, spec):>10.3f}"
        total += r["seconds"]
        cpu += r["cpu_seconds"]
        print(row, flush=True)
    print(f"total native: wall {total:.2f} s, cpu {cpu:.2f} s "
          f"(options: {args.options or 'defaults'})")
    tmpdir.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
