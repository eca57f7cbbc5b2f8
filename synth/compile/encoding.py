"""The bit encoding shared by both lowerings, and its JSON manifest.

Locations and values are written as (row, column) pairs of the game grid (the map itself, or the
block grid of an abstraction), so that the geometry of moves and visibility stays visible to the
BDDs (DESIGN.md section 4 for the integer conventions).  Four integer variables:

* ``tr``, ``tc`` (INPUTs, the environment's): the target knowledge, the IR's *value* v.  A
  concrete value "seen at location l" is the game cell (r, c) of l; belief number i (value
  n + i) is the virtual cell (R + i div 2^cb, i mod 2^cb) below the grid (R rows, cb the bits of
  the columns), so ``tr >= R`` reads "a belief";
* ``ar``, ``ac`` (OUTPUTs, the system's): the agent's location, its game cell.

Each is a :class:`synth.slugs.intvar.IntVar` (``tr:0...R - 1 + belief rows``, ``tc:0...C - 1``,
``ar:0...R - 1``, ``ac:0...C - 1``, or ``0...2^cb - 1`` for ``tc`` when beliefs use every
column).  Obstacle cells and unused belief cells are encodings inside the ranges that are not
values; the lowerings constrain t' to values (``ENV_TRANS``) and a' to locations (the agent's
moves), so W is read on values only (docs/semantics-compile.md).

Variable order (a slugs solver's BDD order is declaration order, each v followed by v'): every
integer's bits most significant first; with ``order="target-first"`` (the default) all of the
target's bits (tr then tc) above all of the agent's (ar then ac): the agent's moves, the widest
relation, then stay inside each target cofactor.  ``order="interleaved"`` alternates target and
agent bits of equal significance (tr/ar, then tc/ac).  The ``.slugsin`` declares its bits in
that order (repeating ``[INPUT]``/``[OUTPUT]`` sections where needed); the structured file
declares the integers.

The manifest (:func:`manifest`) lists the variables, their bits, and what every code means, so
that any result over the bits decodes to cells and beliefs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synth.compile.problem import Problem
from synth.slugs.intvar import IntVar, bit_width

MANIFEST_FORMAT = "synth-encoding/2"
ORDERS = ("target-first", "interleaved")


@dataclass(frozen=True, eq=False)
class Encoding:
    """The variables of a compiled problem and the code of every location and value.

    ``agent_code[l]`` = (row, col) of location l; ``value_code[v]`` = (tr, tc) of value v.
    """

    tr: IntVar
    tc: IntVar
    ar: IntVar
    ac: IntVar
    n: int
    n_values: int
    rows: int
    agent_code: np.ndarray
    value_code: np.ndarray
    order: str = "target-first"
    team: tuple[tuple[IntVar, IntVar], ...] = ()  # a team's (ar_i, ac_i), the first = (ar, ac)

    @classmethod
    def of(cls, problem: Problem, order: str = "target-first") -> Encoding:
        if order not in ORDERS:
            raise ValueError(f"unknown variable order {order!r} ({', '.join(ORDERS)})")
        game = problem.game
        n, nv = game.n, game.n_values
        R, C = (int(x) for x in problem.arena.shape)
        cb = bit_width(0, C - 1)
        nb = nv - n
        belief_rows = -(-nb // (1 << cb)) if nb else 0
        tc_hi = C - 1 if nb <= C else (1 << cb) - 1
        coords = np.asarray(problem.arena.coords, dtype=np.int64)
        value_code = np.zeros((nv, 2), dtype=np.int64)
        value_code[:n] = coords
        i = np.arange(nb, dtype=np.int64)
        value_code[n:, 0] = R + (i >> cb)
        value_code[n:, 1] = i & ((1 << cb) - 1)
        team: tuple[tuple[IntVar, IntVar], ...] = ()
        agent_code = coords
        if problem.team is not None:  # one pair per agent, the joint position's cells
            names = problem.team.names
            team = tuple((IntVar(f"ar{i + 1}", 0, R - 1, "output", f"agent {names[i]} row"),
                          IntVar(f"ac{i + 1}", 0, C - 1, "output", f"agent {names[i]} column"))
                         for i in range(len(names)))
            agent_code = coords[problem.team.positions].reshape(-1, 2 * len(names))
        for arr in (agent_code, value_code):
            arr.setflags(write=False)
        ar, ac = team[0] if team else (IntVar("ar", 0, R - 1, "output", "agent row"),
                                       IntVar("ac", 0, C - 1, "output", "agent column"))
        return cls(
            tr=IntVar("tr", 0, R - 1 + belief_rows, "input", "target row (>= rows: a belief)"),
            tc=IntVar("tc", 0, tc_hi, "input", "target column"),
            ar=ar, ac=ac,
            n=n, n_values=nv, rows=R, agent_code=agent_code, value_code=value_code,
            order=order, team=team,
        )

    @property
    def pairs(self) -> tuple[tuple[IntVar, IntVar], ...]:
        """The agents' (row, column) pairs: one, or one per member of a team."""
        return self.team or ((self.ar, self.ac),)

    @property
    def variables(self) -> list[IntVar]:
        return [self.tr, self.tc] + [v for pair in self.pairs for v in pair]

    @property
    def target(self) -> tuple[IntVar, IntVar]:
        return self.tr, self.tc

    @property
    def agent(self) -> tuple[IntVar, ...]:
        """The agent's variables: (ar, ac), or every team member's pair in turn; the columns
        of ``agent_code``."""
        return tuple(v for pair in self.pairs for v in pair)

    def declaration(self) -> list[tuple[IntVar, int]]:
        """Every bit as (variable, bit index), in declaration order (most significant first);
        a team's further agents follow the first one's bits in both orders."""
        msb = [[(v, j) for j in reversed(range(v.nbits))] for v in self.variables]
        tr, tc, ar, ac = msb[:4]
        rest = [b for bits in msb[4:] for b in bits]
        if self.order == "target-first":
            return tr + tc + ar + ac + rest
        return _interleave(tr, ar) + _interleave(tc, ac) + rest

    @property
    def inputs(self) -> list[str]:
        return [v.bit(j) for v, j in self.declaration() if v.kind == "input"]

    @property
    def outputs(self) -> list[str]:
        return [v.bit(j) for v, j in self.declaration() if v.kind == "output"]

    def manager_order(self) -> list[str]:
        """Bits in a slugs solver's variable order: each bit followed by its primed copy."""
        out = []
        for v, j in self.declaration():
            out += [v.bit(j), v.bit(j, True)]
        return out

    def declaration_sections(self) -> list[tuple[str, list[str]]]:
        """``[INPUT]``/``[OUTPUT]`` sections in declaration order (consecutive bits of one kind
        share a section)."""
        out: list[tuple[str, list[str]]] = []
        for v, j in self.declaration():
            name = "INPUT" if v.kind == "input" else "OUTPUT"
            if not out or out[-1][0] != name:
                out.append((name, []))
            out[-1][1].append(v.bit(j))
        return out


def _interleave(xs: list, ys: list) -> list:
    """Alternate two lists aligned at their ends (bits of equal significance side by side)."""
    k = max(len(xs), len(ys))
    xs = [None] * (k - len(xs)) + xs
    ys = [None] * (k - len(ys)) + ys
    return [b for pair in zip(xs, ys, strict=True) for b in pair if b is not None]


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
        {"location": i, "cell": [int(x) for x in problem.arena.coords[i]],
         "map_cells": _bounds(problem, i),
         "free_cells": (1 if problem.arena.members is None
                        else int(len(problem.arena.members[i]))),
         "region": int(game.regions[i])}
        for i in range(n)
    ]
    values = [{"value": v, "kind": "seen", "location": v,
               "code": [int(x) for x in enc.value_code[v]]} for v in range(n)]
    for v in range(n, game.n_values):
        regs = game.belief_regions(v)
        values.append({"value": v, "kind": "belief", "regions": regs,
                       "mask": hex(int(game.beliefs[v - n])),
                       "locations": int(game.gamma(v).sum()),
                       "code": [int(x) for x in enc.value_code[v]]})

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
        "variable_order": enc.order,
        "declaration_order": [v.bit(j) for v, j in enc.declaration()],
        "manager_order": enc.manager_order(),
        "agent": ({"variables": ["ar", "ac"],
                   "meaning": "(ar, ac) = the game cell of the agent's location",
                   "locations": locations} if problem.team is None else
                  {"variables": [v.name for v in enc.agent],
                   "meaning": "a team: (ar_i, ac_i) = the game cell of agent i's location; a "
                              "joint position is every agent's location (docs/teams.md)",
                   "team": [{"name": nm, "variables": [r.name, c.name]}
                            for nm, (r, c) in zip(problem.team.names, enc.pairs, strict=True)],
                   "collision": problem.team.collision,
                   "joint_positions": problem.team.n_positions,
                   "locations": locations}),
        "target": {
            "variables": ["tr", "tc"],
            "meaning": "value v < n: target seen at location v, code = its game cell; v >= n: "
                       f"a belief (code tr >= {enc.rows}), the set of regions listed (gamma = "
                       "union of their locations)",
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
