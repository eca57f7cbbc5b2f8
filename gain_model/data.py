"""Training data: greedy exact-gain explorations of generated maps (paper section V-C).

For each training map a random start l_0 is drawn and the agent explores greedily,
``l_i = argmax_l g(l; Omega_0^{i-1})`` (the paper's rule), the exact gain being kept up to date
incrementally by :class:`synth.model.gain.GainField`.  Every state along the way gives one pair
(inputs of Omega, normalized exact gain).  Two documented additions diversify the states:

* with probability ``explore_eps`` (default 0.2) the next vantage point is instead drawn uniformly
  from the free cells of positive gain;
* a fraction ``window_frac`` (default 0.3) of the explorations use the receding window K = 5 of
  the planner (paper VII-A) instead of K = infinity, so the network also sees windowed seen sets.

An exploration stops at 99.5 % coverage or after ``max_steps`` vantage points (default 40; 25 with
K = 5); maps that need more, such as rooms and clutter at 128x128, reach their last, sparse unseen
pockets only with a larger ``max_steps``.  Maps come from the families
named by ``families`` in turn (map ``i`` from ``families[i % len(families)]``), each generated at a
random size ``size..2 size`` seeded by ``seed + i``, cropped at random to ``size x size`` and
reduced to its largest connected free component:

* ``city``: ``city_map`` with a random block scale 0.6..1.4 (streets, squares, footprints);
* ``rooms``: ``rooms_map`` with a random minimal room size 4..8 (one-cell walls with doors);
* ``clutter``: ``clutter_map`` with a random obstacle density 0.05..0.25;
* ``oblique``: ``oblique_city_map`` (a city turned by a random angle) with a random block scale
  0.6..1.4;
* ``caves``: ``caves_map`` with a random initial rock fill 0.40..0.47.

The shipped weights train on ``city``, ``rooms`` and ``clutter`` at 64x64 (stage 1), then on
those and ``oblique`` at 128x128 (stage 2); ``caves`` and the authors' real maps are kept for
evaluation (families never used in training).  Stored compactly in one ``.npz``: the free masks
and seen masks bit-packed, the labels as uint8 (``round(255 g / max g)``), the index of each
sample's map.  Deterministic for a given seed.
"""

from __future__ import annotations

import argparse
import io
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synth.model.gain import GainField
from synth.model.generators import (
    caves_map,
    city_map,
    clutter_map,
    largest_component,
    oblique_city_map,
    rooms_map,
)
from synth.model.grid import atomic_write_bytes
from synth.model.pool import process_pool

from .features import normalized_label


@dataclass
class Exploration:
    """A greedy exploration: vantage points, and before each of them the seen set and the gain."""

    path: list[tuple[int, int]]
    seen: list[np.ndarray]
    gain: list[np.ndarray]
    coverage: list[float]


def greedy_exploration(free: np.ndarray, start: tuple[int, int], *, K: int | None = None,
                       max_steps: int = 40, stop_coverage: float = 0.995,
                       rng: np.random.Generator | None = None,
                       explore_eps: float = 0.0) -> Exploration:
    """Explore from ``start`` with l_i = argmax g (exact); records the states after each visit."""
    field = GainField(free, K)
    out = Exploration([], [], [], [])
    cell = start
    for _ in range(max_steps):
        field.visit(cell)
        out.path.append(cell)
        out.coverage.append(field.coverage)
        gain = field.gain
        if gain.max() <= 0 or (K is None and field.coverage >= stop_coverage):
            break
        out.seen.append(field.seen)
        out.gain.append(gain)
        if rng is not None and explore_eps > 0 and rng.random() < explore_eps:
            pos = np.argwhere(gain > 0)
            cell = tuple(int(v) for v in pos[rng.integers(len(pos))])
        else:
            cell = tuple(int(v) for v in np.unravel_index(int(np.argmax(gain)), gain.shape))
    return out


# each family's generator with its randomised parameters (module docstring)
_FAMILY_MAPS = {
    "city": lambda size, seed, rng: city_map(size, seed=seed, scale=float(rng.uniform(0.6, 1.4))),
    "rooms": lambda size, seed, rng: rooms_map(size, seed=seed, min_room=int(rng.integers(4, 9))),
    "clutter": lambda size, seed, rng: clutter_map(size, seed=seed,
                                                   density=float(rng.uniform(0.05, 0.25))),
    "oblique": lambda size, seed, rng: oblique_city_map(size, seed=seed,
                                                        scale=float(rng.uniform(0.6, 1.4))),
    "caves": lambda size, seed, rng: caves_map(size, seed=seed,
                                               fill=float(rng.uniform(0.40, 0.47))),
}
FAMILIES = tuple(_FAMILY_MAPS)


def check_families(families: Sequence[str]) -> None:
    """Raise ``ValueError`` naming the first family that is not one of :data:`FAMILIES`."""
    for family in families:
        if family not in FAMILIES:
            raise ValueError(f"unknown map family {family!r} (known: {', '.join(FAMILIES)})")


def family_map(family: str, size: int, seed: int, rng: np.random.Generator) -> np.ndarray:
    """A seeded map of ``family`` with randomised family parameters (module docstring)."""
    check_families([family])
    return _FAMILY_MAPS[family](size, seed, rng).free


def training_map(seed: int, size: int, family: str = "city") -> np.ndarray:
    """One training map: a random crop of a seeded map of ``family`` (module docstring)."""
    rng = np.random.default_rng([seed, 7])
    big = int(rng.integers(size, 2 * size + 1))
    free = family_map(family, big, seed, rng)
    r0, c0 = rng.integers(0, big - size + 1, size=2)
    crop = largest_component(free[r0 : r0 + size, c0 : c0 + size])
    return crop


def _explore_maps(job: tuple) -> tuple[list, list, list, list]:
    """Maps ``lo..hi-1`` of the data set: packed free masks, packed seen sets, labels, map ids."""
    lo, hi, size, seed, families, explore_eps, window_frac, max_steps = job
    frees, seens, labels, map_idx = [], [], [], []
    for i in range(lo, hi):
        free = training_map(seed + i, size, families[i % len(families)])
        if free.sum() < 16:
            continue
        rng = np.random.default_rng([seed + i, 11])
        cells = np.argwhere(free)
        start = tuple(int(v) for v in cells[rng.integers(len(cells))])
        K = 5 if rng.random() < window_frac else None
        ex = greedy_exploration(free, start, K=K, max_steps=25 if K else max_steps, rng=rng,
                                explore_eps=explore_eps)
        frees.append(np.packbits(free))
        for seen, gain in zip(ex.seen, ex.gain, strict=True):
            seens.append(np.packbits(seen & free))
            labels.append(np.round(255 * normalized_label(gain)).astype(np.uint8))
            map_idx.append(len(frees) - 1)
    return frees, seens, labels, map_idx


def generate(n_maps: int, size: int, seed: int, *, families: Sequence[str] = ("city",),
             explore_eps: float = 0.2, window_frac: float = 0.3, max_steps: int = 40,
             workers: int = 1, progress: bool = True, scheduler: str | None = None,
             chunk: int = 20) -> dict[str, np.ndarray]:
    """Generate the data set as arrays (see the module docstring for the layout).

    The maps are explored in chunks of ``chunk``, by ``workers`` processes, or with
    ``scheduler`` as tasks of the sweep engine (:mod:`synth.sweep.engine`: ``"local"`` for a
    local Dask cluster of ``workers`` processes, else a scheduler's address); the chunks are
    put together in their order, so the result depends neither on ``workers`` nor on the
    engine (every map has its own seeds)."""
    from tqdm import tqdm

    check_families(families)
    if chunk < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk}")
    jobs = [(lo, min(lo + chunk, n_maps), size, seed, tuple(families), explore_eps,
             window_frac, max_steps) for lo in range(0, n_maps, chunk)]
    frees, seens, labels, map_idx = [], [], [], []
    bar = tqdm(total=n_maps, desc="maps", unit="map", disable=not progress)

    def collect(part: tuple[list, list, list, list], job: tuple, count: bool = True) -> None:
        offset = len(frees)
        frees.extend(part[0])
        seens.extend(part[1])
        labels.extend(part[2])
        map_idx.extend(offset + m for m in part[3])
        if count:
            bar.update(job[1] - job[0])

    if scheduler is not None:
        for part, job in zip(_explore_on_engine(jobs, scheduler, workers, bar), jobs,
                             strict=True):
            collect(part, job, count=False)
    elif workers > 1:
        with process_pool(workers) as pool:
            for part, job in zip(pool.imap(_explore_maps, jobs), jobs, strict=True):
                collect(part, job)
    else:
        for job in jobs:
            collect(_explore_maps(job), job)
    bar.close()
    return {
        "size": np.array(size),
        "families": np.array(",".join(families)),
        "free": np.stack(frees),
        "seen": np.stack(seens),
        "label": np.stack(labels),
        "map": np.array(map_idx, dtype=np.int32),
    }


def _explore_on_engine(jobs: list[tuple], scheduler: str, workers: int, bar) -> list:
    """The parts of ``jobs`` in their order, each chunk one task of the sweep engine (a failed
    chunk, after its retry, is an error: the data set would have a hole)."""
    from synth.sweep.engine import run_tasks

    def arrived(outcome) -> None:
        if outcome.status != "done":
            raise RuntimeError(f"maps {outcome.key}: {outcome.error}")
        job = jobs[int(outcome.key.split("-")[1])]
        bar.update(job[1] - job[0])

    items = [(f"chunk-{i}", job) for i, job in enumerate(jobs)]
    out = run_tasks(_explore_maps, items, scheduler=None if scheduler == "local" else scheduler,
                    workers=workers, on_outcome=arrived)
    return [out[key].value for key, _ in items]


def save(data: dict[str, np.ndarray], path: str | Path) -> None:
    buf = io.BytesIO()
    np.savez_compressed(buf, **data)
    atomic_write_bytes(path, buf.getvalue())


class GainDataset:
    """The stored pairs, unpacked on access: ``x`` (3, S, S) float32 inputs, ``y`` (S, S) labels.

    Several files (of one map size) are read as one data set, in the order given: ``generate(n,
    size, seed)`` followed by ``generate(m, size, seed + n)`` is ``generate(n + m, size, seed)``
    when ``n`` is a multiple of the number of families (every map has its own seeds; tested)."""

    def __init__(self, *paths: str | Path) -> None:
        if not paths:
            raise ValueError("no data file given")
        frees, seens, labels, maps, self.size = [], [], [], [], None
        for path in paths:
            try:
                with np.load(path) as z:
                    size, free, seen = int(z["size"]), z["free"], z["seen"]
                    label, index = z["label"], z["map"]
            except FileNotFoundError:
                raise
            except (OSError, ValueError, KeyError, EOFError) as exc:  # not an .npz, or not ours
                first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise ValueError(f"{path}: not a gain data file ({first})") from None
            if self.size is not None and size != self.size:
                raise ValueError(f"{path}: maps of size {size}, the first file has {self.size}")
            self.size = size
            maps.append(index + sum(len(f) for f in frees))
            frees.append(free)
            seens.append(seen)
            labels.append(label)
        self.free, self.seen = np.concatenate(frees), np.concatenate(seens)
        self.label, self.map = np.concatenate(labels), np.concatenate(maps)

    def __len__(self) -> int:
        return len(self.seen)

    def masks(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        s = self.size
        free = np.unpackbits(self.free[self.map[i]], count=s * s).reshape(s, s).astype(bool)
        seen = np.unpackbits(self.seen[i], count=s * s).reshape(s, s).astype(bool)
        return free, seen

    def label_of(self, i: int) -> np.ndarray:
        return self.label[i].astype(np.float32) / 255.0


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m gain_model.data",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--maps", type=int, default=1500)
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--families", default="city,rooms,clutter",
                    help=f"comma-separated map families, taken in turn ({', '.join(FAMILIES)})")
    ap.add_argument("--max-steps", type=int, default=40,
                    help="vantage points per exploration with K = infinity (K = 5: 25)")
    ap.add_argument("--workers", type=int, default=1, help="processes (the result is the same)")
    ap.add_argument("--scheduler", metavar="ADDRESS", default=None,
                    help="run the chunks on Dask through the sweep engine: 'local' (a local "
                         "cluster of --workers processes) or a scheduler's tcp://host:port "
                         "(the result is the same)")
    ap.add_argument("--out", default="out/gain_data/train.npz")
    args = ap.parse_args(argv)
    families = [f for f in args.families.split(",") if f]
    try:
        check_families(families)
    except ValueError as exc:
        ap.error(f"--families: {exc}")
    if args.max_steps < 1:
        ap.error("--max-steps: must be at least 1")
    t0 = time.perf_counter()
    data = generate(args.maps, args.size, args.seed, families=families,
                    max_steps=args.max_steps, workers=args.workers, scheduler=args.scheduler)
    save(data, args.out)
    print(f"{len(data['seen'])} samples from {len(data['free'])} maps -> {args.out} "
          f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
