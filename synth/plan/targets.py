"""Target behaviours for simulation and play: random, evasive (an adversary), flee, scripted,
keyboard.

A policy sees the situation before the target's move (the game, the target's true location, the
agent's location and knowledge, the agent's recent vantage points) and returns the target's next
location, one of succ_t(location) (in a simulation on a block abstraction, only the blocks the
concrete target's cell reaches: `Situation.legal_target_moves`, synth.plan.fine_track).

**evasive** is an adversary of the surveillance game (paper section II-D; the dual fixpoint of
:func:`synth.solve.explicit.dual_fixpoint`):

* from a state outside W (the agent made a mistake, or the game started there) it plays the
  target's counter-strategy: among the values its true location can produce, the one after which
  the agent's best answer has the least dual rank (the safety game's ``removed_at``, the GR(1)
  game's target rank; :meth:`Solution.counter_move_gr1` first where it applies), so every agent
  move lands closer to a violation of the objective, and a violation is forced within the rank;
* from a state in W no target behaviour can defeat the objective, so it plays against the patrol:
  the move after which the best gain g^K(l'; Omega) over the agent's whole shield is least (a
  one-step minimax on the agent's loss of view, Omega the agent's window), then the move that
  leaves the agent the fewest safe moves, then a hidden move; ties at random.

**flee** is the heuristic that was called evasive before: it prefers moves hidden from the agent's
current location, then the move farthest from it.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Protocol, TextIO

import numpy as np

from synth.errors import SynthError
from synth.model.game import BeliefGame
from synth.plan.shield import Shield, observe, target_moves
from synth.plan.views import ViewTable
from synth.solve.explicit import UNREACHED, Solution

KEYS = {"w": (-1, 0), "s": (1, 0), "a": (0, -1), "d": (0, 1), "": (0, 0), ".": (0, 0)}
TARGETS = ("random", "evasive", "flee", "keyboard", "scripted:FILE")


class Situation(Protocol):
    """What a target policy sees before its move."""

    game: BeliefGame
    target: int
    agent: int
    value: int

    @property
    def window(self) -> list[int]: ...

    def legal_target_moves(self) -> np.ndarray: ...


class TargetPolicy(Protocol):
    def __call__(self, s: Situation, rng: np.random.Generator) -> int: ...


def random_target(s: Situation, rng: np.random.Generator) -> int:
    """A uniform choice among succ_t(target)."""
    return int(rng.choice(s.legal_target_moves()))


def flee_target(s: Situation, rng: np.random.Generator) -> int:
    """Hidden moves first, then the farthest from the agent (Manhattan on the game grid)."""
    game = s.game
    moves = s.legal_target_moves()
    hidden = moves[~game.arena.vis[s.agent, moves]]
    pool = hidden if len(hidden) else moves
    coords = game.arena.coords
    d = np.abs(coords[pool] - coords[s.agent]).sum(axis=1)
    return int(rng.choice(pool[d == d.max()]))


class EvasiveTarget:
    """The adversary (module docstring): the counter-strategy outside W, minimax on the agent's
    gain inside it."""

    def __init__(self, solution: Solution, views: ViewTable, shield: Shield | None = None
                 ) -> None:
        self.solution = solution
        self.views = views
        self.shield = shield or Shield(solution.game, solution.winning)

    def __call__(self, s: Situation, rng: np.random.Generator) -> int:
        game = s.game
        moves = s.legal_target_moves()
        values = np.array([observe(game, s.agent, s.value, int(t)) for t in moves])
        if self.shield.contains(s.agent, s.value) or not getattr(self.solution, "has_ranks",
                                                                   True):
            keys = self._patrol_keys(s, values)
        else:
            keys = self._counter_keys(s, values)
        best = min(keys)
        pool = [int(t) for t, k in zip(moves, keys, strict=True) if k == best]
        return int(rng.choice(pool))

    def _patrol_keys(self, s: Situation, values: np.ndarray) -> list[tuple]:
        omega = self.views.omega(s.window)
        keys = []
        for v in values.tolist():
            safe = self.shield.moves(s.agent, v)
            top = int(self.views.gain_given(omega, safe).max()) if len(safe) else -1
            keys.append((top, len(safe), v < s.game.n))
        return keys

    def _counter_keys(self, s: Situation, values: np.ndarray) -> list[tuple]:
        sol = self.solution
        succ_a = s.game.agent_successors(s.agent)
        if sol.removed_at is not None:
            rank = sol.removed_at
            preferred = None
        else:
            rank, ymask = sol.env_ranks()
            bits = int(ymask[s.agent, s.value])
            goal = (bits & -bits).bit_length() - 1 if bits else 0
            preferred = sol.counter_move_gr1(s.agent, s.value, goal)[0] \
                if rank[s.agent, s.value] != UNREACHED else None
        keys = []
        for v in values.tolist():
            escape = int(rank[succ_a, v].max())
            keys.append((v != preferred, escape))
        return keys


class ScriptedTarget:
    """Follows a file of ``row col`` lines (one location per step; the last one repeats).

    Format (docs/spec-language.md, "patrol window and planner"): UTF-8 text (a leading
    byte-order mark is accepted), one game-grid cell per line as ``row col`` or ``row, col``
    (blocks under an abstraction), ``#`` starts a comment, blank lines are skipped.  The line of
    step i is the target's i-th move, so it must be a legal target move from the location before
    (the first from the target's start); a listed location that is not is an error naming the
    file and line.  At most :data:`MAX_SCRIPT_LINES` lines.
    """

    MAX_SCRIPT_LINES = 1_000_000

    def __init__(self, path: str) -> None:
        self.path = path
        from synth.inputs import input_problem

        why = input_problem(path, 64 << 20)
        if why is not None and why.kind != "folder":
            raise SynthError(f"cannot read target script: {why}", file=path)
        try:
            data = Path(path).read_bytes()
            if b"\x00" in data[:4096]:
                raise SynthError("binary data, not a target script ('row col' lines)",
                                 file=path)
            lines = data.decode("utf-8-sig").splitlines()
        except IsADirectoryError:
            raise SynthError("cannot read target script: it is a folder", file=path) from None
        except OSError as exc:
            raise SynthError(f"cannot read target script: {exc.strerror or exc}",
                             file=path) from None
        except UnicodeDecodeError:
            raise SynthError("cannot read target script: not UTF-8 text", file=path) from None
        if len(lines) > self.MAX_SCRIPT_LINES:
            raise SynthError(f"the target script has {len(lines):,} lines; at most "
                             f"{self.MAX_SCRIPT_LINES:,}", file=path)
        self.cells: list[tuple[int, int, int]] = []
        for i, line in enumerate(lines, start=1):
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
            parts = text.replace(",", " ").split()
            if len(parts) != 2 or not all(p.lstrip("-").isdigit() for p in parts):
                raise SynthError(f"expected 'row col', got {text[:40]!r}", file=path, line=i,
                                 col=1)
            self.cells.append((i, int(parts[0]), int(parts[1])))
        if not self.cells:
            raise SynthError("empty target script", file=path, line=1, col=1)
        self.step = 0

    def __call__(self, s: Situation, rng: np.random.Generator) -> int:
        line, r, c = self.cells[min(self.step, len(self.cells) - 1)]
        self.step += 1
        game = s.game
        loc = game.arena.location_of(r, c)
        if loc < 0 or loc not in set(target_moves(game, s.target).tolist()):
            raise SynthError(f"({r}, {c}) is not a legal target move from "
                             f"{tuple(int(x) for x in game.arena.coords[s.target])}",
                             file=self.path, line=line, col=1)
        return loc


class KeyboardTarget:
    """Reads one key per step from ``keys`` (standard input): w/a/s/d moves one cell on the game
    grid, Enter or '.' stays; a move that is not legal (a wall, the map's edge) stays too.  At the
    end of the input the target stays."""

    def __init__(self, keys: TextIO | None = None, prompt: TextIO | None = None) -> None:
        self.keys = keys if keys is not None else sys.stdin
        self.prompt = prompt if prompt is not None else sys.stderr

    def __call__(self, s: Situation, rng: np.random.Generator) -> int:
        coords = s.game.arena.coords
        r, c = (int(x) for x in coords[s.target])
        a = tuple(int(x) for x in coords[s.agent])
        self.prompt.write(f"target at ({r}, {c}), agent at {a}; move [w/a/s/d, Enter stays]: ")
        self.prompt.flush()
        key = self.keys.readline().strip().lower()[:1]
        dr, dc = KEYS.get(key, (0, 0))
        loc = s.game.arena.location_of(r + dr, c + dc)
        legal = set(target_moves(s.game, s.target).tolist())
        return loc if loc >= 0 and loc in legal else s.target


def make_target_policy(name: str, solution: Solution | None = None,
                       views: ViewTable | None = None) -> TargetPolicy:
    """The policy named ``name`` (:data:`TARGETS`); ``evasive`` needs the solution and the agent's
    view table."""
    if name == "random":
        return random_target
    if name == "flee":
        return flee_target
    if name == "evasive":
        if solution is None or views is None:
            raise ValueError("the evasive target needs the solution and the view table")
        return EvasiveTarget(solution, views)
    if name == "keyboard":
        return KeyboardTarget()
    if name.startswith("scripted:"):
        return ScriptedTarget(name.split(":", 1)[1])
    raise SynthError(f"unknown target behaviour {name!r} ({', '.join(TARGETS)})")
