"""Target behaviours for simulation: random, evasive, scripted, keyboard.

A policy maps (game, true target location, agent location, rng) to the target's next location,
one of ``succ_t(location)``.  The evasive target prefers moves hidden from the agent's current
location (the observation is made from there), then the move farthest from the agent.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Protocol

import numpy as np

from synth.errors import SynthError
from synth.model.game import BeliefGame

KEYS = {"w": (-1, 0), "s": (1, 0), "a": (0, -1), "d": (0, 1), "": (0, 0), ".": (0, 0)}


class TargetPolicy(Protocol):
    def __call__(self, game: BeliefGame, target: int, agent: int, rng: np.random.Generator
                 ) -> int: ...


def _moves(game: BeliefGame, target: int) -> np.ndarray:
    tm = game.arena.target_moves
    return tm.indices[tm.indptr[target] : tm.indptr[target + 1]]


def random_target(game: BeliefGame, target: int, agent: int, rng: np.random.Generator) -> int:
    return int(rng.choice(_moves(game, target)))


def evasive_target(game: BeliefGame, target: int, agent: int, rng: np.random.Generator) -> int:
    moves = _moves(game, target)
    hidden = moves[~game.arena.vis[agent, moves]]
    pool = hidden if len(hidden) else moves
    coords = game.arena.coords
    d = np.abs(coords[pool] - coords[agent]).sum(axis=1)
    best = pool[d == d.max()]
    return int(rng.choice(best))


class ScriptedTarget:
    """Follows a file of ``row col`` lines (one location per step; the last one repeats).

    A listed location that is not a legal target move is an error naming the file and line.
    """

    def __init__(self, path: str) -> None:
        self.path = path
        try:
            lines = Path(path).read_text().splitlines()
        except OSError as exc:
            raise SynthError(f"cannot read target script: {exc}", file=path) from None
        self.cells: list[tuple[int, int, int]] = []
        for i, line in enumerate(lines, start=1):
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
            parts = text.replace(",", " ").split()
            if len(parts) != 2 or not all(p.lstrip("-").isdigit() for p in parts):
                raise SynthError("expected 'row col'", file=path, line=i, col=1)
            self.cells.append((i, int(parts[0]), int(parts[1])))
        if not self.cells:
            raise SynthError("empty target script", file=path, line=1, col=1)
        self.step = 0

    def __call__(self, game: BeliefGame, target: int, agent: int, rng: np.random.Generator
                 ) -> int:
        line, r, c = self.cells[min(self.step, len(self.cells) - 1)]
        self.step += 1
        loc = game.arena.location_of(r, c)
        if loc < 0 or loc not in set(_moves(game, target).tolist()):
            raise SynthError(f"({r}, {c}) is not a legal target move from "
                             f"{tuple(game.arena.coords[target])}", file=self.path, line=line,
                             col=1)
        return loc


class KeyboardTarget:
    """Reads one key per step from standard input: w/a/s/d moves, Enter or '.' stays."""

    def __call__(self, game: BeliefGame, target: int, agent: int, rng: np.random.Generator
                 ) -> int:
        r, c = game.arena.coords[target]
        print(f"target at ({r}, {c}), agent at {tuple(game.arena.coords[agent])}; "
              "move [w/a/s/d, Enter stays]: ", end="", file=sys.stderr, flush=True)
        key = sys.stdin.readline().strip().lower()[:1]
        dr, dc = KEYS.get(key, (0, 0))
        loc = game.arena.location_of(int(r) + dr, int(c) + dc)
        return loc if loc >= 0 and loc in set(_moves(game, target).tolist()) else target


def make_target_policy(name: str) -> TargetPolicy:
    if name == "random":
        return random_target
    if name == "evasive":
        return evasive_target
    if name == "keyboard":
        return KeyboardTarget()
    if name.startswith("scripted:"):
        return ScriptedTarget(name.split(":", 1)[1])
    raise SynthError(f"unknown target behaviour {name!r} (random, evasive, keyboard, "
                     "scripted:FILE)")
