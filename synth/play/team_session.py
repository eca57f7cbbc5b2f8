"""A game a person plays in the browser against a team (docs/teams.md): the target moves by the
arrow keys, the team answers with its patrol (:mod:`synth.plan.team_patrol`): the joint move of
largest team gain inside the team's W, checked by the runtime guard.

The same interface as :class:`~synth.play.session.PlaySession` (the server and the page are
shared): :meth:`map_info`, :meth:`state`, :meth:`move`, :meth:`reset`.  The state has every
agent's vantage cell (``agents``; ``agent`` is the first's, for the page's single-agent
parts), what the team sees (the union of the agents' views and the sensors' cells), the target
and the team's knowledge, the team's receding gain and the guard's count.  W is drawn as the
locations where one agent could stand, the others staying where they are, with the team still
winning for the current knowledge (the union over the agents); R* is a single agent's
construction and is not drawn.
"""

from __future__ import annotations

import threading

import numpy as np

from synth.model.grid import GridMap
from synth.plan.team_patrol import TeamPatrol
from synth.play.session import DIRECTIONS, IllegalMove, directions, pack


class TeamPlaySession:
    """One game at a time against the team of ``problem`` (W: ``winning``); a lock orders the
    requests."""

    def __init__(self, problem, winning, vantage_map: GridMap, K: int = 5, seed: int = 0,
                 title: str = "", objective: str = "") -> None:
        self.problem = problem
        self.game = problem.game
        self.patrol = TeamPatrol(problem, winning)
        self.views = self.patrol.views
        self.vantage_map = vantage_map
        self.K = K
        self.seed = seed
        self.title = title
        self.objective = objective or f"G p_{self.game.k}"
        self.lock = threading.Lock()
        self.games = 0
        self.reset()

    def reset(self) -> dict:
        with self.lock:
            game = self.game
            rng = np.random.default_rng(self.seed + self.games)
            p = int(game.init_agent)
            t = int(rng.choice(game.target_start))
            v = int(game.init_values[0]) if len(game.target_start) == 1 else (
                t if self.patrol.sees(p, t) else int(game.init_values[-1]))
            self.path, self.targets, self.values = [p], [t], [v]
            self.receding = [0.0]
            self.guard_violations = 0
            self.refused = 0
            self.games += 1
            return self._state()

    def map_info(self) -> dict:
        arena = self.game.arena
        sensors = self.views.model.sensors
        return {
            "title": self.title, "height": self.vantage_map.height,
            "width": self.vantage_map.width, "free": pack(self.vantage_map.free),
            "block": arena.block, "game_shape": list(arena.shape),
            "locations": arena.coords.tolist(), "k": self.game.k,
            "objective": self.objective, "K": self.K, "planner": "team",
            "agents": list(self.patrol.names),
            "cameras": [list(c.cell) for c in sensors.cameras] if sensors else [],
            "alarms": [list(a) for a in sensors.alarms] if sensors else [],
        }

    def legal(self) -> dict[str, int]:
        """The directions the target may take now, with the location each leads to."""
        arena = self.game.arena
        t = self.targets[-1]
        tm = arena.target_moves
        return directions(arena, t, set(tm.indices[tm.indptr[t]:tm.indptr[t + 1]].tolist()))

    def move(self, direction: str) -> dict:
        """One round with the target moving ``direction`` (``KeyError`` for an unknown
        direction, :class:`IllegalMove` for one it cannot take)."""
        if direction not in DIRECTIONS:
            raise KeyError(direction)
        with self.lock:
            legal = self.legal()
            if direction not in legal:
                self.refused += 1
                here = tuple(int(x) for x in self.game.arena.coords[self.targets[-1]])
                raise IllegalMove(f"the target cannot move {direction} from {here}")
            t_next = legal[direction]
            nxt, v_next, gain, guarded, _ = self.patrol.round(self.path[-1], self.values[-1],
                                                           t_next, self.path[-self.K:])
            self.guard_violations += not guarded
            self.receding.append(gain)
            self.path.append(nxt)
            self.targets.append(t_next)
            self.values.append(v_next)
            return self._state()

    def state(self) -> dict:
        with self.lock:
            return self._state()

    def _winning(self, p: int, v: int) -> np.ndarray:
        """The locations l such that moving one agent to l (the others where they are) is a
        joint position in W for the knowledge v (module docstring)."""
        tp, n = self.patrol, self.game.n
        here = tp.positions[p]
        found = np.zeros(n, dtype=bool)
        for i in range(len(here)):
            rows = np.repeat(here[None, :], n, axis=0)
            rows[:, i] = np.arange(n)
            idx = tp.team.indices(rows)
            ok = idx >= 0
            found[np.flatnonzero(ok)[tp.region.winning_for_all(np.array([v]),
                                                                among=idx[ok])]] = True
        return np.flatnonzero(found)

    def _state(self) -> dict:
        tp, game = self.patrol, self.game
        coords, cells = game.arena.coords, self.views.cells
        p, v = self.path[-1], self.values[-1]
        locs = tp.positions[p]
        sees = self.views.watched.copy()
        for loc in locs.tolist():
            sees |= self.views.visible(int(loc))
        return {
            "game": self.games, "step": len(self.path) - 1,
            "agent": cells[locs[0]].tolist(),
            "agents": cells[locs].tolist(),
            "agent_location": coords[locs[0]].tolist(),
            "target_location": coords[self.targets[-1]].tolist(),
            "target_seen": bool(v < game.n),
            "belief": coords[np.flatnonzero(game.gamma(v))].tolist(),
            "sees": pack(sees),
            "winning": coords[self._winning(p, v)].tolist(), "reach": [], "plan": [],
            "receding": [round(float(x), 6) for x in self.receding],
            "receding_sum": float(np.sum(self.receding)),
            "in_w": bool(tp.region.contains(p, v)),
            "escaped": not tp.p_k(p, v),
            "guard_violations": self.guard_violations,
            "refused": self.refused,
            "legal": sorted(self.legal()),
        }
