"""Benchmark of the native slugs-compatible solver on the shared corpus (and extra specs).

    .venv/bin/python bench/bench_slugs.py            # corpus without basicEvasion (seconds)
    .venv/bin/python bench/bench_slugs.py --all      # + basicEvasion (about a minute or more)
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
    args = ap.parse_args()
    if not NATIVE.exists():
        subprocess.run(["make", "-s", "-C", str(ROOT / "tools" / "slugs")], check=True)
    upstream = os.environ.get("SLUGS") if args.upstream else None
    specs = [] if args.no_corpus or not CORPUS.exists() else corpus_specs(args.all)
    specs += [(Path(s), None) for s in args.spec]
    options = shlex.split(args.options)
    head = f"{'spec':<62} {'verdict':<8} {'|W| check':<10} {'seconds':>9} {'peak MB':>8}"
    if upstream:
        head += f" {'upstream s':>10}"
    print(head)
    print("-" * len(head))
    total = 0.0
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
        row = f"{name[:62]:<62} {verdict:<8} {check:<10} {r['seconds']:>9.3f} " \
              f"{r['peak_memory_mb']:>8.1f}"
        if upstream:
            row += f" {run_upstream(upstream, spec):>10.3f}"
        total += r["seconds"]
        print(row, flush=True)
    print(f"total native seconds: {total:.2f}  (options: {args.options or 'defaults'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
