"""The bit encoding shared by both lowerings, and its JSON manifest.

Two integer variables (DESIGN.md section 4, upstream structuredslugs conventions):

* ``t:0...nv-1`` (an INPUT, the environment's): the target knowledge, the IR's *value* v --
  ``v < n``: the target was seen at location v; ``v >= n``: a belief, a set of regions;
* ``a:0...n-1`` (an OUTPUT, the system's): the agent's location, the IR's location index.

Both are :class:`synth.slugs.intvar.IntVar` (bits, names and range constraints there).  Range
constraints go unprimed to ``ENV_INIT``/``SYS_INIT`` and primed to ``ENV_TRANS``/``SYS_TRANS``.

Declaration order (and so the order of variables in a slugs solver's BDD manager, each ``v``
followed by ``v'``) is ``t``'s bits, then ``a``'s bits, both least significant first.

The manifest (:func:`manifest`) lists the variables, their bits, and what every value means, so
that any result over the bits decodes to cells and beliefs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synth.compile.problem import Problem
from synth.slugs.intvar import IntVar

MANIFEST_FORMAT = "synth-encoding/1"


@dataclass(frozen=True)
class Encoding:
    """The variables of a compiled problem: ``t`` (input) and ``a`` (output)."""

    target: IntVar
    agent: IntVar
    n: int
    n_values: int

    @classmethod
    def of(cls, problem: Problem) -> Encoding:
        n, nv = problem.game.n, problem.game.n_values
        return cls(
            target=IntVar("t", 0, nv - 1, "input", "target knowledge"),
            agent=IntVar("a", 0, n - 1, "output", "agent location"),
            n=n, n_values=nv,
        )

    @property
    def variables(self) -> list[IntVar]:
        return [self.target, self.agent]

    @property
    def inputs(self) -> list[str]:
        return self.target.bits()

    @property
    def outputs(self) -> list[str]:
        return self.agent.bits()

    def manager_order(self) -> list[str]:
        """Bits in a slugs solver's variable order: each bit followed by its primed copy."""
        out = []
        for v in self.variables:
            for j in range(v.nbits):
                out += [v.bit(j), v.bit(j, True)]
        return out


def _bounds(problem: Problem, loc: int) -> list[int]:
    """[r0, c0, r1, c1]: the map cells covered by a location (inclusive)."""
    r, c = (int(x) for x in problem.arena.coords[loc])
    b = problem.block
    if b is None:
        return [r, c, r, c]
    h, w = problem.grid.shape
    return [r * b, c * b, min(h, (r + 1) * b) - 1, min(w, (c + 1) * b) - 1]


def manifest(problem: Problem, enc: Encoding) -> dict:
    """The JSON encoding manifest: variables, bit order, and the meaning of every value."""
    game = problem.game
    n = game.n
    locations = [
        {"value": i, "cell": [int(x) for x in problem.arena.coords[i]],
         "map_cells": _bounds(problem, i),
         "free_cells": (1 if problem.arena.members is None
                        else int(len(problem.arena.members[i]))),
         "region": int(game.regions[i])}
        for i in range(n)
    ]
    values = [{"value": v, "kind": "seen", "location": v,
               "cell": [int(x) for x in problem.arena.coords[v]]} for v in range(n)]
    for v in range(n, game.n_values):
        regs = game.belief_regions(v)
        values.append({"value": v, "kind": "belief", "regions": regs,
                       "mask": hex(int(game.beliefs[v - n])),
                       "locations": int(game.gamma(v).sum())})

    def var_json(v: IntVar) -> dict:
        return {"name": v.name, "kind": v.kind, "role": v.role, "min": v.lo, "max": v.hi,
                "declaration": v.declaration(), "bits": v.bits(), "lsb_first": True,
                "range_constraint": v.needs_limit}

    spec = problem.spec
    return {
        "format": MANIFEST_FORMAT,
        "name": problem.name,
        "spec": spec.file,
        "map": str(spec.map_path.value),
        "map_shape": list(problem.grid.shape),
        "block": problem.block,
        "game_grid_shape": [int(x) for x in problem.arena.shape],
        "variables": [var_json(v) for v in enc.variables],
        "declaration_order": enc.inputs + enc.outputs,
        "manager_order": enc.manager_order(),
        "agent": {"variable": "a", "meaning": "value i = location i", "locations": locations},
        "target": {
            "variable": "t",
            "meaning": "value v < n: target seen at location v; v >= n: a belief, the set "
                       "of regions listed (gamma = union of their locations)",
            "n": n, "values": values,
        },
        "regions": {"count": int(game.n_regions),
                    "sizes": np.bincount(game.regions, minlength=game.n_regions).tolist()},
        "objective": problem.objective,
        "k": problem.k,
        "k_live": problem.k_live,
        "collision": game.collision,
        "liveness": [label for label, _ in problem.liveness()],
        "initial": {"agent": int(game.init_agent),
                    "target_values": [int(v) for v in game.init_values]},
        "winning_region": (
            "slugs' W over valid encodings equals CPre(W_explicit); W_explicit = W & p_k "
            "(objectives G, G+GF) or W (GF); see docs/semantics-compile.md"),
        "patrol_window": problem.patrol_window,
        "planner": problem.planner,
    }
