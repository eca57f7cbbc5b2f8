"""Benchmark of the native slugs-compatible solver: defaults against the static order and upstream.

    .venv/bin/python bench/bench_slugs.py                 # corpus without basicEvasion
    .venv/bin/python bench/bench_slugs.py --all --benchmarks --families small \\
        --surveillance 16,32,64 --case-study             # the tables of docs/native-solver.md
    .venv/bin/python bench/bench_slugs.py --no-corpus --families large --static-timeout 0
    .venv/bin/python bench/bench_slugs.py --spec out/x/x.slugsin --config mono=--monolithic
    .venv/bin/python bench/bench_slugs.py --benchmarks --repeat 5 --static-timeout 0
    .venv/bin/python bench/bench_slugs.py --no-corpus --families large --static-timeout 0 \\
        --config verdict=--verdictOnly           # + the verdict alone (W not needed)
    SLUGS=/path/to/upstream/slugs .venv/bin/python bench/bench_slugs.py --upstream

Sources: the shared corpus (``../shared/corpus/slugs-examples``, expected.json: verdicts,
winning counts, upstream seconds), the six shared benchmark specs (``--benchmarks``,
``../shared/corpus/slugs-benchmarks``: upstream verdict and seconds), the generated families
of ``bench/families`` (``--families small|large`` or ``--families moving_obstacle:16x4,32x8``),
compiled surveillance games and the case study.

One row per spec: verdict, check against the expected verdict and counts, wall seconds of the
solver process with the defaults, with ``--staticOrder`` and with every ``--config`` (same
machine; with ``--repeat N`` each column runs N times, the columns interleaved so that a
change of load hits them alike, and the median is shown; ``>T`` when it ran past the time
limit), whether every column found the same verdict and counts, the number of reorderings,
upstream seconds (recorded, or measured with ``--upstream``) and the ratio default /
upstream.  A column run with ``--verdictOnly`` may stop before W is known: its counts are null,
``check`` then says ``ok (verdict)`` and ``same`` compares what both runs computed.  A last
table gives per-family medians and the goal counts.  Progress on stderr.
A benchmark, not a test: nothing here asserts times.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "corpus"
CORPUS = SHARED / "slugs-examples"
BENCHMARKS = SHARED / "slugs-benchmarks"
NATIVE = ROOT / "tools" / "slugs" / "build" / "slugs"
sys.path.insert(0, str(Path(__file__).resolve().parent))

from families import GENERATORS, PRESETS  # noqa: E402
from families import surveillance as surveillance_family  # noqa: E402


class Item:
    """One spec to run: where it is, its family, what is expected of it."""

    def __init__(self, path: Path, family: str, expected: dict | None = None,
                 upstream: float | None = None) -> None:
        self.path, self.family, self.expected, self.upstream = path, family, expected, upstream

    @property
    def name(self) -> str:
        return self.path.name.replace(".compiled.slugsin", "").replace(".slugsin", "")


def corpus_items(include_big: bool) -> list[Item]:
    out = []
    for e in json.loads((CORPUS / "expected.json").read_text()):
        f = e["file"]
        if f.endswith(".structuredslugs"):
            f = f[: -len(".structuredslugs")] + ".compiled.slugsin"
        if "basicEvasion" in f and not include_big:
            continue
        out.append(Item(CORPUS / f, "corpus", e, e.get("upstream_seconds_default")))
    return out


def benchmark_items() -> list[Item]:
    expected = json.loads((BENCHMARKS / "expected.json").read_text())
    return [Item(BENCHMARKS / f, "benchmarks (" + e["family"] + ")",
                 {"realizable_default": e["realizable_default"]}, e.get("upstream_seconds"))
            for f, e in sorted(expected.items())]


def parse_families(arg: str) -> dict[str, list[tuple]]:
    """``small``, ``large``, or ``family:AxB,CxD;family2:...`` (parameters joined by x)."""
    if arg in PRESETS:
        return PRESETS[arg]
    out: dict[str, list[tuple]] = {}
    for part in arg.split(";"):
        fam, _, sizes = part.partition(":")
        out[fam] = [tuple(int(v) for v in s.split("x")) for s in sizes.split(",") if s]
    return out


def family_items(families: dict[str, list[tuple]], tmp: Path) -> list[Item]:
    out = []
    for fam, members in families.items():
        for params in members:
            if fam == "surveillance":
                path = surveillance_family.generate(params[0], tmp / f"surv{params[0]}")
            else:
                gen = GENERATORS[fam]
                path = tmp / (gen.name(*params) + ".slugsin")
                path.write_text(gen.generate(*params))
            out.append(Item(path, fam))
    return out


def case_study_item(tmp: Path) -> Item:
    """specs/case_study.surv compiled by ``synth compile``."""
    synth = Path(sys.executable).parent / "synth"
    subprocess.run([str(synth), "compile", str(ROOT / "specs" / "case_study.surv"), "-o",
                    str(tmp / "cs")], check=True, capture_output=True, cwd=ROOT)
    return Item(tmp / "cs" / "case_study.slugsin", "case study")


METRIC = {"name": "wall"}  # "cpu": the solver's own CPU seconds stand in for wall seconds


def run_native(spec: Path, options: list[str], timeout: float) -> dict:
    """Run the solver with --json; adds ``wall`` (process wall seconds, or its CPU seconds
    with ``--metric cpu``; the measured wall seconds stay under ``wall_measured``)."""
    cmd = [str(NATIVE), "--json", *options, str(spec)]
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"timeout": timeout}
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        return {"error": p.stderr.strip().splitlines()[-1] if p.stderr.strip() else "failed"}
    r = json.loads(p.stdout.strip().splitlines()[-1])
    r["wall_measured"] = wall
    r["wall"] = r["cpu_seconds"] if METRIC["name"] == "cpu" else wall
    return r


def run_upstream(binary: str, spec: Path, timeout: float) -> float | None:
    t0 = time.perf_counter()
    try:
        subprocess.run([binary, str(spec)], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None
    return time.perf_counter() - t0


def check(item: Item, r: dict) -> str:
    e = item.expected
    if e is None or "realizable" not in r:
        return "-"
    good = r["realizable"] == e["realizable_default"]
    unknown = False  # counts null: --verdictOnly stopped before W was computed
    for key in ("winning_all_encodings", "winning_valid_range"):
        if key in e:
            if r.get(key) is None:
                unknown = True
            else:
                good = good and r[key] == e[key]
    if not good:
        return "MISMATCH"
    return "ok (verdict)" if unknown else "ok"


def same(a: dict, b: dict) -> str:
    if "realizable" not in a or "realizable" not in b:
        return "-"
    keys = ("realizable", "winning_all_encodings", "winning_valid_range")
    # a count is compared only where both runs computed it (null: --verdictOnly stopped early)
    keys = [k for k in keys if a.get(k) is not None and b.get(k) is not None]
    return "same" if all(a[k] == b[k] for k in keys) else "DIFF"


def seconds(r: dict) -> str:
    if "timeout" in r:
        return f">{r['timeout']:g}"
    if "error" in r:
        return "error"
    return f"{r['wall']:.3f}"


def above_one(native: float, upstream: float) -> bool:
    """Slower than upstream, counting a difference under 0.2 s as equal below 0.5 s."""
    if upstream < 0.5 and native - upstream < 0.2:
        return False
    return native > upstream


def parse_configs(static_timeout: float, extra: list[str]) -> list[tuple[str, list[str], float]]:
    """The comparison columns: ``static`` (``--staticOrder``) unless its time limit is 0, then
    every ``--config NAME=OPTIONS``."""
    out = []
    if static_timeout > 0:
        out.append(("static", ["--staticOrder"], static_timeout))
    for c in extra:
        name, sep, opts = c.partition("=")
        if not sep or not name:
            raise SystemExit(f"--config needs NAME=OPTIONS, got {c!r}")
        out.append((name, shlex.split(opts), -1.0))
    return out


def median_run(runs: list[dict]) -> dict:
    """The run of median wall time (a time-out or error if any run had one), with the list
    of all wall times under ``walls``."""
    bad = [r for r in runs if "wall" not in r]
    if bad:
        return bad[0]
    ordered = sorted(runs, key=lambda r: r["wall"])
    r = dict(ordered[(len(ordered) - 1) // 2])
    r["wall"] = statistics.median(x["wall"] for x in runs)
    r["walls"] = [x["wall"] for x in runs]
    return r


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--all", action="store_true", help="include basicEvasion in the corpus")
    ap.add_argument("--no-corpus", action="store_true")
    ap.add_argument("--benchmarks", action="store_true", help="the six shared benchmark specs")
    ap.add_argument("--families", default="", help="small, large or family:AxB,...;...")
    ap.add_argument("--surveillance", default="", help="rooms map sizes, e.g. 16,32,64")
    ap.add_argument("--case-study", action="store_true", help="+ specs/case_study.surv")
    ap.add_argument("--spec", nargs="*", default=[], help="extra .slugsin files")
    ap.add_argument("--options", default="", help="extra options for the default column")
    ap.add_argument("--timeout", type=float, default=300, help="seconds per default run")
    ap.add_argument("--static-timeout", type=float, default=60,
                    help="seconds per --staticOrder run (0: skip that column)")
    ap.add_argument("--config", action="append", default=[], metavar="NAME=OPTIONS",
                    help="one more column: the solver with OPTIONS (time limit --timeout)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="runs per spec and column, interleaved; the median is shown")
    ap.add_argument("--json-out", default="", help="also write every run's summary here")
    ap.add_argument("--metric", choices=("wall", "cpu"), default="wall",
                    help="time shown: process wall seconds, or the solver's CPU seconds (less "
                         "sensitive to a loaded machine; no upstream ratio then)")
    ap.add_argument("--upstream", action="store_true", help="also time $SLUGS")
    args = ap.parse_args()
    METRIC["name"] = args.metric
    if not NATIVE.exists():
        subprocess.run(["make", "-s", "-C", str(ROOT / "tools" / "slugs")], check=True)
    upstream = os.environ.get("SLUGS") if args.upstream else None
    tmpdir = tempfile.TemporaryDirectory(prefix="bench-slugs-")
    tmp = Path(tmpdir.name)
    items = [] if args.no_corpus or not CORPUS.exists() else corpus_items(args.all)
    if args.benchmarks and BENCHMARKS.exists():
        items += benchmark_items()
    if args.families:
        items += family_items(parse_families(args.families), tmp)
    if args.surveillance:
        sizes = [(int(x),) for x in args.surveillance.split(",")]
        items += family_items({"surveillance": sizes}, tmp)
    if args.case_study:
        items.append(case_study_item(tmp))
    items += [Item(Path(s), "extra") for s in args.spec]
    options = shlex.split(args.options)
    configs = parse_configs(args.static_timeout, args.config)
    names = [c[0] for c in configs]

    head = ("| spec | family | verdict | check | default s | "
            + "".join(f"{n} s | " for n in names)
            + ("same | " if names else "") + "reorders | upstream s | ratio |")
    print(head)
    print("|" + "---|" * (8 + len(names) + (1 if names else 0)))
    rows = []
    raw = []
    for k, it in enumerate(items):
        print(f"[{k + 1}/{len(items)}] {it.name}", file=sys.stderr, flush=True)
        runs: dict[str, list[dict]] = {"default": []} | {n: [] for n in names}
        for _ in range(max(1, args.repeat)):
            runs["default"].append(run_native(it.path, options, args.timeout))
            for n, opts, limit in configs:
                runs[n].append(run_native(it.path, opts, args.timeout if limit < 0 else limit))
        med = {n: median_run(rs) for n, rs in runs.items()}
        raw.append({"spec": it.name, "family": it.family, "runs": runs})
        r = med["default"]
        up = it.upstream if args.metric == "wall" else None
        if upstream and args.metric == "wall":
            up = run_upstream(upstream, it.path, args.timeout)
        verdict = ("real" if r["realizable"] else "unreal") if "realizable" in r else "-"
        ratio = (r["wall"] / up) if ("wall" in r and up) else None
        rows.append((it, r, med, up, ratio))
        reorders = r.get("reorder", {}).get("count", "-") if "realizable" in r else "-"
        agree = [same(r, med[n]) for n in names]
        agree_s = ("DIFF" if "DIFF" in agree else "same" if "same" in agree else "-")
        print(f"| {it.name} | {it.family} | {verdict} | {check(it, r)} | {seconds(r)} | "
              + "".join(f"{seconds(med[n])} | " for n in names)
              + (f"{agree_s} | " if names else "")
              + f"{reorders} | {'-' if up is None else f'{up:.3f}'} | "
              f"{'-' if ratio is None else f'{ratio:.2f}'} |", flush=True)

    print()
    print("| family | specs | median default s | "
          + "".join(f"median {n} s | " for n in names)
          + "median ratio | ratio > 1 | failed (default) |")
    print("|" + "---|" * (6 + len(names)))

    def wall(r: dict, limit: float) -> float:
        return r["wall"] if "wall" in r else limit  # a time-out counts as its limit

    limits = {n: (args.timeout if lim < 0 else lim) for n, _, lim in configs}
    groups: dict[str, list] = {}
    for row in rows:
        groups.setdefault(row[0].family, []).append(row)
    if any(r[0].family == "corpus" for r in rows) and any(
            r[0].family.startswith("benchmarks") for r in rows):
        groups["corpus + benchmarks (the goal)"] = [
            r for r in rows if r[0].family == "corpus" or r[0].family.startswith("benchmarks")]
    for fam, rs in groups.items():
        d = statistics.median(wall(r[1], args.timeout) for r in rs)
        cols = "".join(f"{statistics.median(wall(r[2][n], limits[n]) for r in rs):.3f} | "
                       for n in names)
        ratios = [r[4] for r in rs if r[4] is not None]
        med_ratio = f"{statistics.median(ratios):.2f}" if ratios else "-"
        above = sum(1 for r in rs if r[4] is not None and above_one(r[1]["wall"], r[3]))
        failed = sum(1 for r in rs if "wall" not in r[1])
        print(f"| {fam} | {len(rs)} | {d:.3f} | {cols}{med_ratio} | "
              f"{above if ratios else '-'} | {failed} |")
    print(f"\noptions of the default column: {args.options or '(none)'}; "
          + "".join(f"{n}: {' '.join(o)}; " for n, o, _ in configs)
          + f"time limits {args.timeout:g} s (default), {args.static_timeout:g} s (static); "
          f"median of {max(1, args.repeat)} run(s) each, interleaved; "
          f"{'CPU' if args.metric == 'cpu' else 'wall'} seconds")
    if args.json_out:
        Path(args.json_out).write_text(json.dumps(raw, indent=1))
    tmpdir.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
