"""Shared test helpers: paths to external data and small random maps for property tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from synth.model.generators import largest_component
from synth.model.grid import GridMap

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
REFERENCE_MAPS = SHARED / "reference" / "maps"
CORPUS = SHARED / "corpus" / "slugs-examples"
SPECS = ROOT / "specs"
MAPS = SPECS / "maps"
FLAWED = ROOT / "tests" / "flawed"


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
