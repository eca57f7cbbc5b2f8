"""The project's shipped maps (``specs/maps/``) and the command that regenerates them.

    python -m synth.model.mapset [--out specs/maps] [--large DIR]

writes every generated map deterministically (fixed seeds).  ``--large DIR`` also writes the
512x512 and 1024x1024 city maps (not committed: 256 KB / 1 MB of ASCII each) into DIR.
Hand-made tiny maps (``tiny_*.txt``) are not generated; they are written by hand and their answers
are checked by hand in the tests.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from synth.model.generators import arena_map, city_map, clutter_map, rooms_map
from synth.model.grid import GridMap, save_ascii, save_png

ARENA_SEED = 0


def case_study_arena() -> GridMap:
    """The 128x128 arena modelled on the paper's Fig. 1; its 4x4 blocks give the 32x32 grid."""
    return arena_map(128, block=4, seed=ARENA_SEED)


def coarse(grid: GridMap, block: int) -> GridMap:
    """A block is free iff all its cells are free (exact for block-aligned maps)."""
    h, w = grid.height // block, grid.width // block
    free = grid.free[: h * block, : w * block].reshape(h, block, w, block).all(axis=(1, 3))
    return GridMap(free, name=f"{grid.name}_coarse{block}")


def shipped_maps() -> dict[str, GridMap]:
    arena = case_study_arena()
    return {
        "arena_128": arena,
        "arena_32": coarse(arena, 4),
        "city_32": city_map(32, seed=1),
        "city_64": city_map(64, seed=2),
        "city_128": city_map(128, seed=3),
        "city_256": city_map(256, seed=4),
        "rooms_64": rooms_map(64, seed=5),
        "clutter_32": clutter_map(32, seed=6),
    }


def large_maps() -> dict[str, GridMap]:
    return {"city_512": city_map(512, seed=7), "city_1024": city_map(1024, seed=8)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="specs/maps")
    ap.add_argument("--large", default=None, help="also write 512/1024 city maps into this folder")
    ap.add_argument("--png", action="store_true", help="write a PNG beside every map")
    args = ap.parse_args(argv)
    todo = [(Path(args.out), shipped_maps())]
    if args.large:
        todo.append((Path(args.large), large_maps()))
    for folder, maps in todo:
        for name, grid in maps.items():
            save_ascii(grid, folder / f"{name}.txt")
            if args.png:
                save_png(grid, folder / f"{name}.png")
            print(f"{folder / name}.txt  {grid.height}x{grid.width}  free={grid.n_free}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
