"""A game a person plays in the browser: the target moves by the arrow keys, the agent answers
with the receding-horizon planner (or the paper's) under the runtime guard, as in the paper's
experiment (section VII-A: "The target is controlled by a human moving it with the arrow keys").

A key moves the target one location of the game grid (a block under an abstraction): up, down,
left, right, or stay.  A move that is not one of succ_t(target) (a wall, the map's edge) is
refused and the round is not played.  Each accepted move is one round of
:class:`~synth.plan.episode.Episode`.

The state the page draws after each round (:meth:`PlaySession.state`): the agent's vantage cell
and what it sees (V of that cell on the fine map), the target, the agent's knowledge (the target
seen, or the belief gamma(v)), W for the current knowledge (the locations l with (l, v) in W), R*
from the current state (paper V-B) and the path the planner has in mind, the receding gain step
by step, the guard's count, and whether the target escaped (the state breaks p_k, which the guard
says cannot happen).  Grids travel as packed bits in base64, row-major, eight cells to a byte.
"""

from __future__ import annotations

import base64
import threading

import numpy as np

from synth.model.grid import GridMap
from synth.plan.episode import Controller, Episode
from synth.plan.planner import Decision
from synth.region.reach import maximal_reach_set
from synth.solve.explicit import Solution

DIRECTIONS = {"up": (-1, 0), "down": (1, 0), "left": (0, -1), "right": (0, 1), "stay": (0, 0)}


class IllegalMove(ValueError):
    """A direction the target cannot take from where it stands."""


def directions(arena, target: int, moves: set[int]) -> dict[str, int]:
    """The arrow-key directions (and ``stay``) that lead from ``target`` to a location of
    ``moves``, with that location."""
    r, c = (int(x) for x in arena.coords[target])
    out = {}
    for name, (dr, dc) in DIRECTIONS.items():
        loc = target if name == "stay" else arena.location_of(r + dr, c + dc)
        if loc >= 0 and loc in moves:
            out[name] = int(loc)
    return out


def pack(mask: np.ndarray) -> str:
    """A boolean grid as base64 of its packed bits (row-major)."""
    return base64.b64encode(np.packbits(np.asarray(mask, dtype=bool).ravel()).tobytes()).decode()


class PlaySession:
    """One game at a time, shared by every request (a lock orders them); :meth:`reset` starts
    over.  ``controller_factory()`` makes a fresh controller for every game."""

    def __init__(self, game, solution: Solution, vantage_map: GridMap, controller_factory,
                 K: int = 5, seed: int = 0, visibility=None, title: str = "",
                 objective: str = "") -> None:
        self.game = game
        self.solution = solution
        self.vantage_map = vantage_map
        self.factory = controller_factory
        self.K = K
        self.seed = seed
        self.visibility = visibility
        self.title = title
        self.objective = objective or f"G p_{game.k}"
        self.lock = threading.Lock()
        self.games = 0
        self.reset()

    def reset(self) -> dict:
        with self.lock:
            controller: Controller = self.factory()
            self.episode = Episode(self.game, self.solution, self.vantage_map, controller,
                                   K=self.K, seed=self.seed + self.games,
                                   visibility=self.visibility)
            self.games += 1
            self.decision: Decision | None = None
            self.refused = 0
            return self._state()

    # the static part ---------------------------------------------------------------------------
    def map_info(self) -> dict:
        arena = self.game.arena
        return {
            "title": self.title,
            "height": self.vantage_map.height,
            "width": self.vantage_map.width,
            "free": pack(self.vantage_map.free),
            "block": arena.block,
            "game_shape": list(arena.shape),
            "locations": arena.coords.tolist(),
            "k": self.game.k,
            "objective": self.objective,
            "K": self.K,
            "planner": getattr(self.episode.controller, "name", "?"),
            **self._sensors(),
        }

    def _sensors(self) -> dict:
        """The static sensors' cells (map cells), drawn on the page."""
        sensors = self.episode.views.model.sensors
        return {"cameras": [list(c.cell) for c in sensors.cameras] if sensors else [],
                "alarms": [list(a) for a in sensors.alarms] if sensors else []}

    # one round --------------------------------------------------------------------------------
    def legal(self) -> dict[str, int]:
        """The directions the target may take now, with the location each leads to."""
        ep = self.episode
        return directions(self.game.arena, ep.target, set(ep.legal_target_moves().tolist()))

    def move(self, direction: str) -> dict:
        """Play one round with the target moving ``direction`` (``KeyError`` for an unknown
        direction, :class:`IllegalMove` for one it cannot take)."""
        if direction not in DIRECTIONS:
            raise KeyError(direction)
        with self.lock:
            legal = self.legal()
            if direction not in legal:
                self.refused += 1
                here = tuple(int(x) for x in self.game.arena.coords[self.episode.target])
                raise IllegalMove(f"the target cannot move {direction} from {here}")
            rnd = self.episode.step(legal[direction])
            if rnd.decision is not None:
                self.decision = rnd.decision
            return self._state()

    def state(self) -> dict:
        with self.lock:
            return self._state()

    def _planned(self) -> list[int]:
        """The rest of the path the planner has in mind, after the agent's location: the
        paper's witness path still to walk, or the receding planner's last look-ahead."""
        remaining = getattr(self.episode.controller, "plan", None)
        if isinstance(remaining, list):
            return [int(x) for x in remaining]
        if self.decision is None:
            return []
        return [int(x) for x in self.decision.path[1:]]

    def _state(self) -> dict:
        ep = self.episode
        game = self.game
        coords = game.arena.coords
        cells = ep.cells
        value = ep.value
        seen_target = value < game.n
        knowledge = np.flatnonzero(game.gamma(value))
        winning = np.flatnonzero(ep.shield.region.column(value))
        reach = maximal_reach_set(game, ep.shield.region, ep.agent, value, max_depth=32)
        plan = self._planned()
        return {
            "game": self.games,
            "step": ep.steps,
            "agent": cells[ep.agent].tolist(),
            "agent_location": coords[ep.agent].tolist(),
            "target_location": coords[ep.target].tolist(),
            "target_seen": bool(seen_target),
            "belief": coords[knowledge].tolist(),
            "sees": pack(ep.views.visible(ep.agent) | ep.views.watched),  # the team's view
            "winning": coords[winning].tolist(),
            "reach": coords[reach.cells].tolist(),
            "plan": cells[[ep.agent] + plan].tolist() if plan else [],
            "receding": [round(float(x), 6) for x in ep.receding],
            "receding_sum": float(np.sum(ep.receding)),
            "in_w": bool(ep.in_winning_region),
            "escaped": bool(ep.escaped),
            "guard_violations": ep.guard_violations,
            "refused": self.refused,
            "legal": sorted(self.legal()),
        }
