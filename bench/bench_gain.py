"""Benchmark: whole-map gain g of paper eq. 1, exact and CNN, 64^2 .. 1024^2 city maps, printed
side by side with the paper's Table I (DESIGN.md section 3; their hardware, ours differs).

Scenario per size: ``city_map(N, seed=1)``, Omega = V(l_0) for one seeded random free cell l_0 (the
first step of an exploration; most cells are unseen, the worst case for the symmetric method).

Columns (seconds):
  exact cold    exact_gain(grid, Omega) from scratch: one field of view per unseen cell (symmetry)
  cold xW       the same summed by --workers processes (exact_gain(..., workers=W); default 2),
                speed-up against the paper's exact column; the pool is started once per process
                (before the table, timed and printed) and reused, as in a planner run
  exact warm    the same with the map's visibility counts |V(l)| precomputed (a per-map, offline
                quantity): one field of view per *seen* cell, g = |V(l)| - |V(l) n Omega|
                (above --max-exact timed with dummy counts: the time does not depend on them)
  exact incr.   GainField.visit: the incremental update of the whole-map gain for one more
                vantage point (one field of view per newly seen cell), median of 5 greedy steps
  R* 500        exact gain on 500 candidate cells only (direct method; the planner's case)
  CNN           GainModel.predict (shipped weights), median of 3 after a warm-up; with
                --symmetries N averaged over N symmetries of the square (N forward passes)
  hybrid        GainModel.refined: the CNN, then the exact gain at its best --k proposals (local
                maxima; one field of view each), median of 3; its argmax is the planner's choice
Runs under 2 s are repeated three times and the median is printed.  Sizes above --max-exact
(default 256) run the cold columns on a sample of 8000 unseen cells (20 random runs of 400
consecutive ones) and extrapolate linearly (marked "~"); pass --full to measure them completely
(1024^2 takes tens of minutes).  The default run takes about 15 minutes, mostly the 1024^2
incremental column; ``--no-exact`` times only the CNN and the hybrid (about a minute).
``python bench/bench_gain.py [--sizes 64 128 ...] [--full] [--workers W] [--threads N] [--no-cnn]
[--no-exact] [--k K] [--symmetries N]``
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gain_model.model import PROPOSALS  # noqa: E402  (torch loads only with the CNN)
from synth.model.gain import (  # noqa: E402
    GainField,
    exact_gain,
    seen_from,
    visibility_counts,
    warm_pool,
)
from synth.model.generators import city_map  # noqa: E402

PAPER = {64: (0.499, 0.058), 128: (2.565, 0.071), 256: (36.234, 0.126), 512: (597.797, 0.334),
         1024: (8105.750, 1.194)}


def timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def timed_median(fn, repeat: int = 3, below: float = 2.0) -> float:
    """Median of ``repeat`` runs when one run takes under ``below`` seconds, else one run."""
    first = timed(fn)
    if first >= below:
        return first
    return statistics.median([first] + [timed(fn) for _ in range(repeat - 1)])


def bench_size(n: int, args, model) -> dict:
    free = city_map(n, seed=1).free
    cells = np.argwhere(free)
    rng = np.random.default_rng(0)
    l0 = tuple(int(v) for v in cells[rng.integers(len(cells))])
    seen = seen_from(free, [l0])
    unseen = np.argwhere(free & ~seen)
    row: dict = {"n": n, "free": len(cells), "unseen": len(unseen)}
    if model is not None:
        model.predict(free, seen)
        row["cnn"] = statistics.median(timed(lambda: model.predict(free, seen)) for _ in range(3))
        row["hybrid"] = statistics.median(timed(lambda: model.refined(free, seen, k=args.k))
                                          for _ in range(3))
    if args.no_exact:
        return row
    if n <= args.max_exact or args.full:
        row["cold"] = timed_median(lambda: exact_gain(free, seen, workers=1))
        row["par"] = timed_median(lambda: exact_gain(free, seen, workers=args.workers))
        row["cold_est"] = False
    else:
        # 20 random runs of 400 consecutive unseen cells (raster order, as the full computation
        # visits them: windows start from the previous cell's extents)
        starts = rng.choice(max(1, len(unseen) - 400), size=20, replace=False)
        sample = np.concatenate([unseen[s0:s0 + 400] for s0 in np.sort(starts)])
        mask = np.zeros(free.shape, dtype=bool)
        mask[sample[:, 0], sample[:, 1]] = True
        scale = len(unseen) / len(sample)
        row["cold"] = scale * timed(lambda: exact_gain(free, ~mask, method="symmetric",
                                                       workers=1))
        row["par"] = scale * timed(lambda: exact_gain(free, ~mask, method="symmetric",
                                                      workers=args.workers))
        row["cold_est"] = True
    # above --max-exact the warm/incremental columns run on dummy counts: their time does not
    # depend on the values (the counts are a per-map, offline quantity: n fields of view)
    counts = (visibility_counts(free) if n <= args.max_exact
              else np.zeros(free.shape, dtype=np.int32))
    row["warm"] = timed(lambda: exact_gain(free, seen, counts=counts, method="complement"))
    field = GainField(free, counts=counts)
    field.visit(l0)
    steps = []
    for _ in range(5):
        nxt = np.unravel_index(int(np.argmax(np.where(free & ~field.seen, 1, 0) *
                                             rng.random(free.shape))), free.shape)
        steps.append(timed(lambda c=nxt: field.visit(c)))
    row["incr"] = statistics.median(steps)
    cand = cells[rng.choice(len(cells), size=min(500, len(cells)), replace=False)]
    row["cand"] = timed(lambda: exact_gain(free, seen, [tuple(c) for c in cand], method="direct"))
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 128, 256, 512, 1024])
    ap.add_argument("--max-exact", type=int, default=256)
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--threads", type=int, default=None, help="CNN threads (default: load-aware)")
    ap.add_argument("--no-cnn", action="store_true")
    ap.add_argument("--workers", type=int, default=2, help="processes of the 'cold xW' column")
    ap.add_argument("--no-exact", action="store_true", help="only the CNN and hybrid columns")
    ap.add_argument("--k", type=int, default=PROPOSALS, help="proposals of the hybrid column")
    ap.add_argument("--symmetries", type=int, default=1,
                    help="CNN averaged over N symmetries of the square (N forward passes)")
    args = ap.parse_args()
    model = None
    if not args.no_cnn:
        from gain_model import GainModel

        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            model = GainModel.load(threads=args.threads, symmetries=args.symmetries)
        print(f"CNN: {model.threads} torch thread(s), {model.symmetries} symmetr"
              f"{'y' if model.symmetries == 1 else 'ies'}")
        if model.backend != "cnn":
            print("no shipped weights: CNN column skipped", *(str(x.message) for x in w))
            model = None
    if args.workers > 1 and not args.no_exact:
        t = timed(lambda: warm_pool(args.workers))
        print(f"process pool of {args.workers}: started in {t:.2f} s (once per process)")
    print(f"{'grid':>6} {'free':>7} {'unseen':>7} | {'paper exact':>11} {'exact cold':>11} "
          f"{'speedup':>8} {f'cold x{args.workers}':>10} {'speedup':>8} {'exact warm':>10} "
          f"{'exact incr':>10} {'R* 500':>8} | {'paper CNN':>9} {'CNN':>7} "
          f"{f'hybrid k={args.k}':>11}")
    for n in args.sizes:
        r = bench_size(n, args, model)
        pe, pc = PAPER.get(n, (float("nan"), float("nan")))
        cnn = f"{r['cnn']:.3f}" if "cnn" in r else "-"
        hyb = f"{r['hybrid']:.3f}" if "hybrid" in r else "-"
        if args.no_exact:
            exact = f"{pe:>11.3f} " + " ".join(f"{'-':>{w}}" for w in (11, 8, 10, 8, 10, 10, 8))
        else:
            est = "~" if r["cold_est"] else " "
            exact = (f"{pe:>11.3f} {est}{r['cold']:>10.3f} {pe / r['cold']:>7.1f}x "
                     f"{est}{r['par']:>9.3f} {pe / r['par']:>7.1f}x {r['warm']:>10.3f} "
                     f"{r['incr']:>10.3f} {r['cand']:>8.3f}")
        print(f"{n:>4}^2 {r['free']:>7} {r['unseen']:>7} | {exact} | {pc:>9.3f} {cnn:>7} "
              f"{hyb:>11}", flush=True)


if __name__ == "__main__":
    main()
