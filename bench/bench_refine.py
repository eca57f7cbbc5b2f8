"""Benchmark of the refinement (``synth refine``) against the concrete game's own verdict.

    .venv/bin/python bench/bench_refine.py                       # every map, truth included
    .venv/bin/python bench/bench_refine.py --only quadrants,generated --truth-seconds 300
    .venv/bin/python bench/bench_refine.py --only real --truth skip

The maps (issue 24): the shared real map (``/work/shared/reference/maps/
chicago4_45_2454_5673_128.png``), maps made from it (turned by 90, 180 and 270 degrees, mirrored
left-right and up-down, its four 64 x 64 quadrants) and generated maps (``oblique`` and
``caves`` at 64 and 128 cells, seed 0).  The settings are the case study's at block 4: agent 4
blocks and target 1 block per step, one belief region, ``always belief <= 1`` with k counted in
4 x 4 blocks of map cells; the agent on the first free cell, the target on the free cell
nearest four cells to its right.

Per map, each in a fresh process:

* **truth**: the concrete game solved directly (``abstraction none``, speeds 16 and 4 cells,
  ``belief unit block 4``: the original label), explicitly up to 2 x 10^6 states, else by the
  native solver; cached by the spec's and map's content under ``$SYNTH_CACHE`` (it takes minutes at
  128 x 128), limited to ``--truth-seconds``;
* **uniform block 2** (the same concrete speeds: 8 and 2 blocks): realizable or not, and its
  locations (the goal's yardstick: a realizable verdict with at most half of them);
* **refine**: ``synth refine``'s ending (realizable, unrealizable or limit), what proved it, its
  blocks (locations), rounds and seconds, and whether the ending equals the truth.

A benchmark, not a test: nothing here asserts; the table says per map whether the goals were
met (the verdict proved and equal to the truth, within 3 minutes, with at most half of uniform
block 2's locations where that is realizable).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REAL = Path("/work/shared/reference/maps/chicago4_45_2454_5673_128.png")
GROUPS = ("real", "derived", "quadrants", "generated")
GOAL_SECONDS = 180.0

SPEC = """map "{map}"
{abstraction}
agent speed {va} start ({ar}, {ac})
target speed {vt} start ({tr}, {tc})
belief partition one
{unit}
always belief <= 1
"""

CHILD = r"""
import json, sys, time
from pathlib import Path
kind, spec, out = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
from synth.compile.problem import load_problem
t0 = time.perf_counter()
p = load_problem(spec)
row = {"locations": p.game.n, "states": p.game.n_states}
if kind == "solve":
    from synth.solve.slugs_backend import NATIVE_BINARY
    if p.game.n_states <= 2_000_000 or not NATIVE_BINARY.exists():
        from synth.solve.explicit import solve_problem
        sol = solve_problem(p)
        row.update(realizable=bool(sol.realizable), method="explicit")
    else:
        from synth.solve.backends import winning_region
        res = winning_region(p, "native", dense=False)
        row.update(realizable=bool(res.info["realizable"]), method="native")
    row["seconds"] = time.perf_counter() - t0
else:
    from synth.refine.cegar import RefineOptions
    from synth.refine.run import run
    res = run(p, out, options=RefineOptions(seconds=float(sys.argv[4])), pictures=False)
    r = res.to_json()
    row.update(ending=r["ending"], realizable=r["realizable"], locations=r["locations"],
               rounds=r["rounds"], seconds=r["refine_seconds"],
               stopped=r["stopped"], fine=r["reached_fine_map"],
               validated=r.get("counterplay_validated"), proved_by=r.get("proved_by"),
               spec_agrees=r["spec_check"].get("same_verdict"))
print(json.dumps(row))
"""


def make_maps(folder: Path, only: set[str]) -> list[tuple[str, str, Path]]:
    """(group, name, path) of every benchmark map, written as ASCII maps into ``folder``."""
    import numpy as np

    from synth.model.generators import generate
    from synth.model.grid import GridMap, load_map, save_ascii

    out = []

    def add(group: str, name: str, free) -> None:
        grid = GridMap(np.ascontiguousarray(free), name=name)
        path = folder / f"{name}.txt"
        save_ascii(grid, path)
        out.append((group, name, path))

    if REAL.exists() and only & {"real", "derived", "quadrants"}:
        free = load_map(REAL).free
        if "real" in only:
            out.append(("real", "chicago (shared)", REAL))
        if "derived" in only:
            for k in (1, 2, 3):
                add("derived", f"chicago rot{90 * k}", np.rot90(free, k))
            add("derived", "chicago mirror lr", free[:, ::-1])
            add("derived", "chicago mirror ud", free[::-1, :])
        if "quadrants" in only:
            h, w = free.shape
            for i, (r, c) in enumerate(((0, 0), (0, w // 2), (h // 2, 0), (h // 2, w // 2))):
                add("quadrants", f"chicago quadrant {i + 1}", free[r:r + h // 2, c:c + w // 2])
    if "generated" in only:
        for family in ("oblique", "caves"):
            for size in (64, 128):
                add("generated", f"{family} {size}", generate(family, size, seed=0).free)
    return out


def starts(path: Path) -> tuple[tuple[int, int], tuple[int, int]]:
    import numpy as np

    from synth.model.grid import load_map

    cells = np.argwhere(load_map(path).free)
    a = cells[0]
    t = cells[np.argmin(((cells - (a + [0, 4])) ** 2).sum(axis=1))]
    return (int(a[0]), int(a[1])), (int(t[0]), int(t[1]))


def spec_text(path: Path, kind: str) -> str:
    (ar, ac), (tr, tc) = starts(path)
    if kind == "truth":
        return SPEC.format(map=path, abstraction="abstraction none", va=16, vt=4, ar=ar, ac=ac,
                           tr=tr, tc=tc, unit="belief unit block 4")
    block = {"b4": 4, "b2": 2}[kind]  # the same concrete speeds (16 and 4 cells) at each block
    return SPEC.format(map=path, abstraction=f"abstraction block {block}", va=16 // block,
                       vt=4 // block, ar=ar, ac=ac, tr=tr, tc=tc, unit="belief unit block 4")


def child(kind: str, spec: Path, out: Path, seconds: float, timeout: float) -> dict:
    try:
        r = subprocess.run([sys.executable, "-c", CHILD, kind, str(spec), str(out), str(seconds)],
                           capture_output=True, text=True, cwd=ROOT, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"realizable": None, "note": f"over {timeout:.0f} s"}
    if r.returncode != 0:
        return {"realizable": None, "note": (r.stderr.strip().splitlines() or ["?"])[-1][:80]}
    return json.loads(r.stdout.strip().splitlines()[-1])


def truth(spec: Path, folder: Path, seconds: float) -> dict:
    """The concrete game's verdict, cached by the spec's text and the map's bytes."""
    from synth.model.cache import cache_dir

    text = spec.read_text()
    map_path = Path(text.split('"')[1])
    rest = text.split("\n", 1)[1]  # the spec without its map line (a temporary path)
    key = hashlib.sha256(rest.encode() + map_path.read_bytes()).hexdigest()[:24]
    cache = cache_dir()
    entry = cache / f"truth-{key}.json" if cache else None
    if entry is not None and entry.exists():
        return {**json.loads(entry.read_text()), "cached": True}
    row = child("solve", spec, folder, 0, seconds)
    if entry is not None and row.get("realizable") is not None:
        entry.parent.mkdir(parents=True, exist_ok=True)
        entry.write_text(json.dumps(row))
    return row


def verdict(x) -> str:
    return {True: "realizable", False: "unrealizable", None: "n/a"}[x]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=",".join(GROUPS),
                    help=f"comma-separated groups of maps ({', '.join(GROUPS)})")
    ap.add_argument("--truth", choices=("solve", "skip"), default="solve")
    ap.add_argument("--truth-seconds", type=float, default=900.0)
    ap.add_argument("--seconds", type=float, default=GOAL_SECONDS,
                    help="the refinement's time limit per map")
    ap.add_argument("--maps", type=int, default=None, help="at most this many maps")
    args = ap.parse_args(argv)
    only = set(args.only.split(","))
    folder = Path(tempfile.mkdtemp(prefix="bench-refine-"))
    print("| map | free cells | truth (concrete game) | s | uniform block 2 | locations | "
          "refine ending | proved by | locations | rounds | s | = truth | goals |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    met = total = 0
    for _group, name, path in make_maps(folder, only)[:args.maps]:
        from synth.model.grid import load_map

        cells = load_map(path).n_free
        specs = {}
        for kind in ("truth", "b4", "b2"):
            specs[kind] = folder / f"{name.replace(' ', '_')}.{kind}.surv"
            specs[kind].write_text(spec_text(path, kind))
        t = (truth(specs["truth"], folder, args.truth_seconds) if args.truth == "solve"
             else {"realizable": None, "note": "skipped"})
        b2 = child("solve", specs["b2"], folder, 0, args.truth_seconds)
        out = folder / f"{name.replace(' ', '_')}.refined"
        out.mkdir()
        t0 = time.perf_counter()
        ref = child("refine", specs["b4"], out, args.seconds, args.seconds + 120)
        wall = time.perf_counter() - t0
        ending = ref.get("ending", "n/a")
        proved = ref.get("proved_by") or ref.get("note", "?")
        if ending == "realizable" and ref.get("spec_agrees") is False:
            proved += " (the read-back DISAGREES)"
        same = (None if t.get("realizable") is None or ref.get("realizable") is None
                else t["realizable"] == ref["realizable"])
        half = (b2.get("realizable") is not True or not ref.get("realizable")
                or ref["locations"] <= b2["locations"] / 2)
        goals = bool(same) and wall <= GOAL_SECONDS and half
        total += 1
        met += goals
        tsec = t.get("seconds")
        print(f"| {name} | {cells:,} | {verdict(t.get('realizable'))}"
              f"{' (' + t['method'] + ')' if 'method' in t else ''}"
              f"{' ' + t['note'] if 'note' in t else ''} | "
              f"{'cached' if t.get('cached') else (f'{tsec:.0f}' if tsec else '')} | "
              f"{verdict(b2.get('realizable'))} | {b2.get('locations', 0):,} | {ending} | "
              f"{proved} | {ref.get('locations', 0):,} | {ref.get('rounds', '')} | "
              f"{wall:.1f} | {'' if same is None else ('yes' if same else 'NO')} | "
              f"{'met' if goals else 'not met'} |", flush=True)
    print(f"\n{met} of {total} maps met every goal (proved, equal to the concrete game's "
          f"verdict, <= {GOAL_SECONDS:.0f} s, at most half of uniform block 2's locations "
          "where that is realizable); a map without a truth counts as not met.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
