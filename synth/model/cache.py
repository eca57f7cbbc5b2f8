"""A content-addressed on-disk cache for arenas (the costly part of building a game).

Building the block abstraction of a large map needs one field of view per fine free cell.  Every
later run with the same map content, block size, speeds and visibility model loads the arena from
``$SYNTH_CACHE`` (default ``~/.cache/surveillance-synth``) instead; ``SYNTH_CACHE=off`` disables
the cache.  The key holds the map's content, the request, :data:`ARENA_VERSION` (bumped whenever
the arena construction changes), :data:`~synth.model.visibility.VISIBILITY_VERSION` and tcod's
version.  Entries are written atomically; an entry that cannot be read for any reason is rebuilt.
The arena's name comes from the request, never from the entry.
"""

from __future__ import annotations

import hashlib
import io
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from synth.model.arena import Arena
from synth.model.grid import GridMap, atomic_write_bytes
from synth.model.visibility import TCOD_VERSION, VISIBILITY_VERSION

ARENA_VERSION = 2


def cache_dir() -> Path | None:
    value = os.environ.get("SYNTH_CACHE", "")
    if value.lower() in ("off", "0", "no"):
        return None
    return Path(value) if value else Path.home() / ".cache" / "surveillance-synth"


def arena_key(grid: GridMap, *parts: object) -> str:
    h = hashlib.sha256()
    h.update(f"arena{ARENA_VERSION}|vis{VISIBILITY_VERSION}|tcod{TCOD_VERSION}|"
             f"{grid.shape}|".encode())
    h.update(np.packbits(grid.free).tobytes())
    h.update(repr(parts).encode())
    return h.hexdigest()[:32]


def cached_arena(grid: GridMap, build: Callable[[], Arena], *parts: object, name: str) -> Arena:
    """``build()``, or the cached arena for (map content, ``parts``), named ``name`` (the name
    ``build()`` gives)."""
    folder = cache_dir()
    if folder is None:
        return build()
    path = folder / f"arena-{arena_key(grid, *parts)}.npz"
    if path.exists():
        try:
            with np.load(path, allow_pickle=False) as f:
                d = {k: f[k] for k in f.files}
            return Arena.from_arrays(d, name=name)
        except Exception:  # noqa: BLE001 - any damaged entry (truncated zip, bad arrays) is rebuilt
            pass
    arena = build()
    buf = io.BytesIO()
    np.savez_compressed(buf, **arena.to_arrays())
    try:
        atomic_write_bytes(path, buf.getvalue())
    except OSError:
        pass  # a read-only cache is not an error
    return arena

