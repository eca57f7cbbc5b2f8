"""The points of a sweep: every spec on every map (or its own), times the product of the grid.

A point is identified by a digest (:func:`point_id`) of what determines its result: the spec's
path and bytes, the map's path and bytes, its values, its tasks, the backend and the check's
options.  A rerun therefore skips exactly the points whose inputs did not change, and reruns the
points of a spec or map that was edited (docs/sweeps.md, "Resuming").
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
from dataclasses import dataclass
from pathlib import Path

from synth.sweep.params import ParameterError, check_against
from synth.sweep.stages import PointTask
from synth.sweep.sweepfile import GeneratedMap, SweepFile


@dataclass(frozen=True)
class Point:
    """One point: its digest, how the table shows its spec and map, and the worker's task."""

    id: str
    spec_label: str
    map_label: str
    task: PointTask

    @property
    def params(self) -> dict[str, object]:
        return dict(self.task.params)


def display(path: Path) -> str:
    """``path`` relative to the working directory when it lies below it."""
    try:
        return os.path.relpath(path) if Path(path).resolve().is_relative_to(Path.cwd()) \
            else str(path)
    except ValueError:  # pragma: no cover - another drive
        return str(path)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def point_id(spec: Path, map_path: Path | None, params: dict, tasks: tuple[str, ...],
             backend: str | None, check: dict, digests: dict[Path, str]) -> str:
    blob = json.dumps({"spec": [str(spec), digests[spec]],
                       "map": None if map_path is None else [str(map_path), digests[map_path]],
                       "params": params, "tasks": list(tasks), "backend": backend,
                       "check": check}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def write_generated(maps: list[GeneratedMap], folder: Path) -> list[Path]:
    """Each generated map as an ASCII map file in ``folder`` (rewritten only when missing or
    different, atomically), so every worker and every rerun reads the same map."""
    from synth.model.generators import generate
    from synth.model.grid import atomic_write_bytes

    out = []
    for g in maps:
        path = (folder / f"{g.name}.txt").resolve()
        data = generate(g.family, g.size, seed=g.seed).to_ascii().encode()
        if not path.exists() or path.read_bytes() != data:
            atomic_write_bytes(path, data)
        out.append(path)
    return out


def expand(sf: SweepFile, generated: list[Path], extras: dict | None = None) -> list[Point]:
    """Every point of ``sf`` (the spec files are parsed and the maps loaded here, so a broken
    input is one error before any task runs; a value that makes no sense on a spec is an
    error at its grid key)."""
    from synth.compile.spec import load_spec
    from synth.model.grid import load_map

    maps: list[Path | None] = [*sf.maps, *generated] or [None]
    digests: dict[Path, str] = {}
    for m in maps:
        if m is not None:
            load_map(m)  # MapError naming the map file
            digests[m] = _digest(m)
    keys = list(sf.grid)
    combos = [dict(zip(keys, values, strict=True))
              for values in itertools.product(*(sf.grid[k] for k in keys))]
    points: list[Point] = []
    seen: set[str] = set()
    for spec_path in sf.specs:
        spec = load_spec(spec_path)
        digests[spec_path] = _digest(spec_path)
        for params in combos:
            try:
                check_against(spec, params)
            except ParameterError as exc:
                key = str(exc).split(":", 1)[0]
                raise sf.error(str(exc).split(": ", 1)[-1], "grid",
                               key if key in sf.grid else None) from None
            for m in maps:
                pid = point_id(spec_path, m, params, sf.tasks, sf.backend, sf.check, digests)
                if pid in seen:
                    continue
                seen.add(pid)
                task = PointTask(str(spec_path), None if m is None else str(m),
                                 tuple(params.items()), sf.tasks, sf.backend,
                                 tuple(sf.check.items()), extras or {})
                points.append(Point(pid, display(spec_path),
                                    "(the spec's)" if m is None else display(m), task))
    return points


__all__ = ["Point", "expand", "point_id", "write_generated"]
