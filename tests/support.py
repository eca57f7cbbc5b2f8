"""Shared test helpers: paths to external data and small random maps for property tests."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from synth.model.game import build_game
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


def random_tree(grid: GridMap, rng: np.random.Generator, unit: int, splits: int):
    """A quadtree of ``unit`` blocks with ``splits`` rounds of 1-3 random leaves split."""
    from synth.refine.quadtree import Quadtree

    tree = Quadtree.uniform(grid, unit)
    for _ in range(splits):
        cand = [i for i in range(tree.n) if tree.splittable(i)]
        if not cand:
            break
        pick = rng.choice(cand, size=min(len(cand), 1 + int(rng.integers(3))), replace=False)
        tree, _ = tree.split({int(i) for i in pick})
    return tree


def membership(grid: GridMap, arena) -> sp.csr_matrix:
    """The (free cells x blocks) 0/1 matrix of an abstract arena's partition (any partition:
    uniform blocks or the refinement's quadtree)."""
    cells = grid.free_cells()
    pos = np.searchsorted(cells, np.concatenate(arena.members))
    blk = np.concatenate([np.full(len(m), b) for b, m in enumerate(arena.members)])
    return sp.csr_matrix((np.ones(len(pos)), (pos, blk)), shape=(len(cells), arena.n))


def with_arena(problem, arena):
    """The problem with its abstract arena replaced (the game rebuilt on it)."""
    g = problem.game
    game = build_game(arena, k=g.k, agent_start=g.init_agent,
                      target_start=g.target_start if len(g.target_start) > 1
                      else int(g.target_start[0]), regions=g.regions, collision=g.collision,
                      units=g.units)
    return dataclasses.replace(problem, arena=arena, game=game)
