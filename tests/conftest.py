"""Shared test helpers: paths to external data and small random maps for property tests."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import settings

from synth.model.generators import largest_component
from synth.model.grid import GridMap

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
REFERENCE_MAPS = SHARED / "reference" / "maps"
CORPUS = SHARED / "corpus" / "slugs-examples"
SPECS = ROOT / "specs"
MAPS = SPECS / "maps"

# the arena cache (synth/model/cache.py) lives in a fresh folder per test session, removed after
if "SYNTH_CACHE" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="synth-cache-")
    os.environ["SYNTH_CACHE"] = _cache
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)

settings.register_profile("ci", deadline=None, max_examples=40, derandomize=True)
settings.load_profile("ci")


def random_grid(seed: int, h: int, w: int, density: float = 0.25) -> GridMap:
    """A small random map whose free space is connected (at least two free cells)."""
    rng = np.random.default_rng(seed)
    for _ in range(100):
        free = largest_component(rng.random((h, w)) >= density)
        if free.sum() >= 2:
            return GridMap(free, name=f"rand{seed}")
        density *= 0.7
    free = np.ones((h, w), dtype=bool)
    return GridMap(free, name=f"rand{seed}")
