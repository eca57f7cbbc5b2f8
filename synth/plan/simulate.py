"""Simulation: an :class:`~synth.plan.episode.Episode` played against a target policy for a number
of steps (paper VII-A, VII-B), and its metrics.

Metrics: the receding gain of paper VII-A on the vantage map (cells newly seen, not seen in the
last K steps, over the free cells, per step; step 0 counts 0), the runtime guard's count, the
decision times (one re-plan of the receding planner, one R* and argmax of the paper's), and the
steps at which the target was not seen.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from synth.model.game import BeliefGame
from synth.model.grid import GridMap
from synth.model.visibility import VisibilityModel
from synth.plan.episode import Controller, Episode
from synth.plan.fine_track import FineReport, FineRun
from synth.plan.planner import Decision
from synth.plan.targets import TargetPolicy
from synth.plan.views import ViewTable
from synth.solve.explicit import Solution


@dataclass
class SimulationResult:
    agent: list[int]
    target: list[int]
    values: list[int]
    decisions: list[tuple[int, Decision]]
    guard_violations: int
    receding: np.ndarray
    cells: np.ndarray = field(repr=False)
    controller: str = "still"
    escapes: int = 0
    #: the run tracked on the fine map (:class:`~synth.plan.fine_track.FineReport`), if it was
    fine: FineReport | None = None

    @property
    def steps(self) -> int:
        return len(self.agent) - 1

    def to_json(self) -> dict:
        secs = [d.seconds for _, d in self.decisions]
        return {
            "steps": self.steps,
            "planner": self.controller,
            "guard_violations": self.guard_violations,
            "escapes": self.escapes,
            "receding_gain_sum": float(self.receding.sum()),
            "receding_gain_mean": float(self.receding[1:].mean()) if self.steps else 0.0,
            "decisions": len(self.decisions),
            "decision_seconds_median": statistics.median(secs) if secs else 0.0,
            "decision_seconds_p95": float(np.percentile(secs, 95)) if secs else 0.0,
            "decision_seconds_max": max(secs) if secs else 0.0,
            "target_lost_steps": int(sum(1 for v in self.values if v >= len(self.cells))),
            "fine_map": (self.fine.to_json() if self.fine is not None else
                         {"claim": "the spec's requirement held on the fine map at every "
                                   "tracked step", "held": None,
                          "untracked": "the game is played on the map itself (abstraction "
                                       "none), or no fine run was asked for"}),
        }


def simulate(game: BeliefGame, solution: Solution, vantage_map: GridMap, steps: int,
             target_policy: TargetPolicy, controller: Controller, K: int = 5, seed: int = 0,
             progress: Callable[[int, int], None] | None = None,
             visibility: VisibilityModel | None = None, guard: bool = True,
             views: ViewTable | None = None, fine: FineRun | None = None) -> SimulationResult:
    """Play ``steps`` rounds of ``controller`` against ``target_policy`` from the initial state
    (the target's start and its random choices from ``seed``); with ``fine`` the run is played
    on the fine map beside the abstract one and checked there (:mod:`synth.plan.fine_track`)."""
    ep = Episode(game, solution, vantage_map, controller, K=K, seed=seed, visibility=visibility,
                 guard=guard, views=views, fine=fine)
    escapes = 0
    for i in range(steps):
        ep.step(target_policy(ep, ep.rng))
        escapes += ep.escaped
        if progress is not None:
            progress(i + 1, steps)
    return SimulationResult(ep.agents, ep.targets, ep.values, ep.decisions, ep.guard_violations,
                            np.array(ep.receding), ep.cells, controller.name, escapes,
                            fine.report if fine is not None else None)
