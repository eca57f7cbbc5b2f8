"""The points of a sweep: every spec on every map (or its own), times the product of the grid.

A point is identified by a digest (:func:`point_id`) of what determines its result: the spec's
path and bytes, the map's path and bytes, every other file the spec names (its own map, block,
region and unit images, a scripted target), its values, its tasks, the backend, the check's
options, the toolkit's source digest and the native solver binary's.  A rerun therefore skips
exactly the points whose inputs did not change, and reruns the points of a spec, a file it
names, a map or the code that was edited (docs/sweeps.md, "Resuming").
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
             backend: str | None, check: dict, digests: dict[Path, str],
             named: dict[str, str] | None = None, code: dict | None = None) -> str:
    """The digest of a point: the spec's and the map's bytes, ``named`` (role -> digest of
    every other file the spec names: its own map, block, region and unit images, a scripted
    target), the grid values, tasks, backend and check options, and ``code`` (the toolkit's
    source digest and the native solver's), so that editing any of them reruns the point."""
    blob = json.dumps({"spec": [str(spec), digests[spec]],
                       "map": None if map_path is None else [str(map_path), digests[map_path]],
                       "named": named or {}, "code": code or {},
                       "params": params, "tasks": list(tasks), "backend": backend,
                       "check": check}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def code_digests() -> dict:
    """The toolkit's source digest and the native solver binary's (None when not built)."""
    from synth.check.provenance import file_digest, source_digest
    from synth.solve.slugs_backend import NATIVE_BINARY

    return {"source": source_digest(), "solver": file_digest(NATIVE_BINARY)}


def named_digests(spec) -> dict[str, str]:
    """role -> SHA-256 of each file the spec names (None where it cannot be read)."""
    from synth.check.provenance import file_digest, spec_files

    return {role: f"{path}:{file_digest(path)}" for role, path in spec_files(spec).items()}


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
    code = code_digests()
    for spec_path in sf.specs:
        spec = load_spec(spec_path)
        digests[spec_path] = _digest(spec_path)
        named = named_digests(spec)
        for params in combos:
            try:
                check_against(spec, params)
            except ParameterError as exc:
                key = str(exc).split(":", 1)[0]
                raise sf.error(str(exc).split(": ", 1)[-1], "grid",
                               key if key in sf.grid else None) from None
            for m in maps:
                pid = point_id(spec_path, m, params, sf.tasks, sf.backend, sf.check, digests,
                               named, code)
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
