"""What the subcommands share: exit codes, output helpers, loading a spec with ``--map``, cells."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from synth.errors import SynthError
from synth.model.grid import atomic_write_bytes

EXIT_OK, EXIT_CHECK_FAILED, EXIT_USAGE = 0, 1, 2


def progress(label: str):
    """A one-line progress printer on stderr (``label i/n``), silent when not a terminal."""
    t0 = time.perf_counter()
    tty = sys.stderr.isatty()

    def tick(i: int, n: int) -> None:
        if tty:
            end = "\n" if i >= n else ""
            sys.stderr.write(f"\r  {label} {i}/{n} ({time.perf_counter() - t0:.1f} s)" + end)
            sys.stderr.flush()

    return tick


def say(msg: str) -> None:
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()


def emit_json(obj: dict) -> None:
    """One JSON line on stdout."""
    sys.stdout.write(json.dumps(obj) + "\n")


def write_json(path: Path, obj: dict) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=1) + "\n").encode())


def default_out(spec_path: str) -> Path:
    return Path("out") / Path(spec_path).stem


def add_spec_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC", help="a .surv spec file")
    p.add_argument("--map", metavar="FILE", help="use this map instead of the spec's")
    p.add_argument("--json", action="store_true", help="print the result as one JSON line")


def load(args: argparse.Namespace):
    """The problem of ``args.spec``, on ``args.map`` when given."""
    from synth.compile.problem import build_problem
    from synth.compile.spec import Value, load_spec

    spec = load_spec(args.spec)
    if getattr(args, "map", None):
        path = Path(args.map).resolve()
        spec = dataclasses.replace(spec, map_path=Value(str(path), spec.map_path.pos))
    return build_problem(spec)


def parse_cell(text: str, flag: str) -> tuple[int, int]:
    try:
        r, c = (int(x) for x in text.replace("(", "").replace(")", "").split(","))
    except ValueError:
        raise SynthError(f"{flag}: expected ROW,COL, got {text!r}") from None
    return r, c


def location_of_cell(problem, cell: tuple[int, int], flag: str) -> int:
    """The game location holding the map cell ``cell``."""
    r, c = cell
    grid = problem.grid
    if not grid.in_bounds(r, c):
        raise SynthError(f"{flag}: ({r}, {c}) is outside the {grid.height}x{grid.width} map")
    if not grid.free[r, c]:
        raise SynthError(f"{flag}: ({r}, {c}) is an obstacle")
    b = problem.block or 1
    loc = problem.arena.location_of(r // b, c // b)
    if loc < 0:
        raise SynthError(f"{flag}: ({r}, {c}) is not in any location of the game")
    return loc
