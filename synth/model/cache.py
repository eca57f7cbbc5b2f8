"""A content-addressed on-disk cache for arenas (the costly part of building a game).

Building the block abstraction of a large map needs one field of view per fine free cell.  Every
later run with the same map content, block size, speeds and visibility model loads the arena from
``$SYNTH_CACHE`` (default ``~/.cache/surveillance-synth``) instead; ``SYNTH_CACHE=off`` disables
the cache.  The key holds the map's content, the request, :data:`ARENA_VERSION` (bumped whenever
the arena construction changes), a digest of the source of the modules that build arenas
(:func:`code_digest`, so a change nobody bumped for still misses the cache),
:data:`~synth.model.visibility.VISIBILITY_VERSION` and tcod's version.  Entries are written
atomically; an entry that cannot be read for any reason (not a zip, truncated, a folder, arrays
that do not make an arena) is rebuilt, and a cache that cannot be written is not an error.  The
arena's name comes from the request, never from the entry.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import os
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

import numpy as np

from synth.model.arena import Arena
from synth.model.grid import GridMap, atomic_write_bytes
from synth.model.visibility import TCOD_VERSION, VISIBILITY_VERSION

ARENA_VERSION = 2
# the modules whose code builds an arena: any change to their source is a new key
ARENA_MODULES = ("synth.model.grid", "synth.model.moves", "synth.model.visibility",
                 "synth.model.arena", "synth.model.abstraction", "synth.model.serialize",
                 "synth.model.cache")


def source_digest(paths: list[Path]) -> str:
    """SHA-256 of the files' bytes (empty where a file cannot be read)."""
    h = hashlib.sha256()
    for path in paths:
        try:
            h.update(path.read_bytes())
        except OSError:
            h.update(b"?")
    return h.hexdigest()[:16]


@lru_cache(maxsize=1)
def code_digest() -> str:
    """The digest of the :data:`ARENA_MODULES` sources, so that a change to the arena's code
    cannot be served an entry built by the old code, whether or not ARENA_VERSION was bumped."""
    import importlib

    return source_digest([Path(importlib.import_module(m).__file__ or "")
                          for m in ARENA_MODULES])


def cache_dir() -> Path | None:
    value = os.environ.get("SYNTH_CACHE", "")
    if value.lower() in ("off", "0", "no"):
        return None
    return Path(value) if value else Path.home() / ".cache" / "surveillance-synth"


def least_recent(paths, keep: int) -> list[Path]:
    """All but the ``keep`` most recently used (modified) of ``paths``: what a cache prunes
    (the relations, the main job's stages and the ``.slugsin`` texts each keep a few)."""
    entries = []
    for path in paths:
        try:
            entries.append((path.stat().st_mtime, path))
        except OSError:
            continue
    entries.sort(key=lambda e: e[0], reverse=True)
    return [path for _, path in entries[keep:]]


def arena_key(grid: GridMap, *parts: object) -> str:
    h = hashlib.sha256()
    h.update(f"arena{ARENA_VERSION}|code{code_digest()}|vis{VISIBILITY_VERSION}|"
             f"tcod{TCOD_VERSION}|{grid.shape}|".encode())
    h.update(np.packbits(grid.free).tobytes())
    h.update(repr(parts).encode())
    return h.hexdigest()[:32]


def cached_arena(grid: GridMap, build: Callable[[], Arena], *parts: object, name: str) -> Arena:
    """``build()``, or the cached arena for (map content, ``parts``); named ``name`` either way
    (the request's name, never the entry's or ``build()``'s)."""
    folder = cache_dir()
    if folder is None:
        return _named(build(), name)
    path = folder / f"arena-{arena_key(grid, *parts)}.npz"
    if path.exists():
        try:
            with np.load(path, allow_pickle=False) as f:
                d = {k: f[k] for k in f.files}
            arena = Arena.from_arrays(d, name=name)
            if fits(arena, grid):
                return arena
        except Exception:  # noqa: BLE001 - any damaged entry (truncated zip, bad arrays) is rebuilt
            pass
    arena = build()
    buf = io.BytesIO()
    np.savez_compressed(buf, **arena.to_arrays())
    try:
        atomic_write_bytes(path, buf.getvalue())
    except OSError:
        pass  # a read-only cache is not an error
    return _named(arena, name)


def fits(arena: Arena, grid: GridMap) -> bool:
    """Whether an arena read from the cache belongs to ``grid``: a concrete arena's locations
    are exactly the map's free cells, an abstraction's blocks partition them.  An entry that
    loads but was built for another map (a file copied or renamed into the cache) is rebuilt
    instead of failing later with an index out of range."""
    free = grid.free
    if arena.members is None:
        coords = np.asarray(arena.coords)
        if tuple(arena.shape) != free.shape or len(coords) != grid.n_free:
            return False
        inside = ((coords >= 0) & (coords < np.array(free.shape))).all()
        return bool(inside and free[coords[:, 0], coords[:, 1]].all())
    if arena.fine_shape is not None and tuple(arena.fine_shape) != free.shape:
        return False
    cells = np.concatenate([np.asarray(m) for m in arena.members]) if arena.members else \
        np.zeros(0, dtype=np.int64)
    return bool(len(cells) == grid.n_free and (cells >= 0).all() and (cells < free.size).all()
                and free.ravel()[cells].all() and len(np.unique(cells)) == len(cells))


def _named(arena: Arena, name: str) -> Arena:
    return arena if arena.name == name else dataclasses.replace(arena, name=name)
