"""Test data for maps of any size: the authors' real footprints tiled into mosaics, and the
generated families at a given size.

    .venv/bin/python bench/large_maps.py OUT_DIR [--sizes 256 512 1024]

* ``chicago_mosaic(size)``: the shared map (``../shared/reference/maps``, 128 x 128) tiled
  ``size / 128`` times each way, every tile one of its eight symmetries (the four rotations,
  each mirrored or not, in a fixed order), so streets continue across some tile edges and not
  others, like a real district;
* ``family_map(family, size)``: the generators' city, oblique city, rooms and caves families
  (``synth.model.generators.generate``), each kept to its largest connected component.

Read in place by ``bench/bench_large.py``; nothing here is copied into the project.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from synth.model.generators import generate, largest_component  # noqa: E402
from synth.model.grid import GridMap, load_map, save_ascii  # noqa: E402

CHICAGO = ROOT.parent / "shared" / "reference" / "maps" / "chicago4_45_2454_5673_128.png"
FAMILIES = ("city", "oblique", "rooms", "caves")


def symmetries(free: np.ndarray) -> list[np.ndarray]:
    """The eight symmetries of a square grid: rotations by 0, 90, 180, 270 degrees, then the
    same of its mirror image."""
    out = [np.rot90(free, k) for k in range(4)]
    return out + [np.rot90(np.fliplr(free), k) for k in range(4)]


def chicago_mosaic(size: int) -> GridMap:
    """The shared map tiled into a ``size`` x ``size`` mosaic (``size`` a multiple of 128), the
    tile at (i, j) the symmetry (3 i + j) mod 8, then kept to its largest component."""
    tile = load_map(CHICAGO).free
    side = tile.shape[0]
    if size % side:
        raise ValueError(f"the mosaic's size must be a multiple of {side}, got {size}")
    sym = symmetries(tile)
    n = size // side
    rows = [np.concatenate([sym[(3 * i + j) % 8] for j in range(n)], axis=1) for i in range(n)]
    return GridMap(largest_component(np.concatenate(rows, axis=0)), name=f"chicago_mosaic_{size}")


def family_map(family: str, size: int, seed: int = 0) -> GridMap:
    """A generated map of ``family`` at ``size`` x ``size``, its largest component."""
    g = generate(family, size, size, seed=seed)
    return GridMap(largest_component(g.free), name=f"{family}_{size}")


def write_all(out: Path, sizes: list[int]) -> list[Path]:
    """Every mosaic and family map at ``sizes``, as ASCII map files under ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for size in sizes:
        maps = [chicago_mosaic(size)] if size % 128 == 0 else []
        maps += [family_map(f, size) for f in FAMILIES]
        for g in maps:
            path = out / f"{g.name}.txt"
            save_ascii(g, path)
            paths.append(path)
    return paths


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--sizes", type=int, nargs="+", default=[256, 512, 1024])
    args = ap.parse_args()
    for path in write_all(args.out, args.sizes):
        print(path)


if __name__ == "__main__":
    main()
