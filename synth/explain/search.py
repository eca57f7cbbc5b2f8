"""The least k, and the single parameter changes that flip the verdict: measured, budgeted searches.

**The least k.**  p_k grows with k (|gamma(v) minus V(l)| <= k), and the fixpoints of
:mod:`synth.solve.explicit` are monotone in the safe set S and in the goals g_j, so W (and the
verdict) is monotone in k (docs/explanation.md).  p_k changes only where k crosses a value of
the hidden count h(l, v) = |gamma(v) minus V(l)|, so the least k lies in the set K of those values
(from 1, the spec language's least k, at which p_k holds for every concrete value): above the
spec's k when it is unrealizable, at or below it when it is realizable.  The search bisects K on
the game already built (its environment relation and beliefs do not depend on k: only S = p_k, or
the liveness goal p_k, is recomputed), probing the neighbour of the spec's k first.  ``k`` is the
game's bound: that of ``always belief <= k`` when the spec has it, else that of ``always
eventually belief <= k``; ``k_live`` (objective ``G+GF``) is searched the same way.

Only the verdict is asked: for ``G`` without agent goals the greatest fixpoint stops as soon as
an initial state leaves an iterate (:func:`safety_verdict`; the iterates contain W).

**Flips.**  Each other candidate is the spec with one line changed, built and solved from scratch
in a child process (forked, so it starts from this process's loaded map, arena and caches; an
arena of another speed or block size comes from :mod:`synth.model.cache` when it was built
before), killed when the budget runs out:

* ``block``: the uniform block sizes below the spec's, largest first (speeds and k keep the
  spec's numbers, as in a sweep's ``block`` key);
* ``agent speed`` upward, up to the speed whose reach in cells is :func:`diameter_bound` (every
  faster agent has the same moves, so the same game), ``target speed`` downward: the agent's
  moves at speed v are among those
  at v + 1 (so W grows with the agent's speed: CPre is monotone in the agent's moves), and a
  slower target is expected to be easier to watch (fewer moves, smaller beliefs; not proven, its
  beliefs are other sets); the search gallops (v + 1, v + 2, v + 4, ...) then bisects, and calls
  a value the least only when its neighbour was solved unrealizable (values between the spec's
  and that neighbour are not all solved: the claim rests on the monotonicity). The agent's
  speed is proven monotone, so its flip can be the least; the target's is not, so its flip is
  reported with ``least: false`` and the reason.
* ``camera``: one more static camera (docs/spec-language.md, "Cameras and alarms"), the smallest
  change in the team: the free cells with the largest fields of view (the camera's model and
  range), at most :data:`CAMERA_CANDIDATES` of them, each at least an eighth of the map's
  shorter side from the others so that the candidates watch different parts of the map (a
  camera only adds visibility, so it never turns a won state into a lost one; which cell helps
  most is not known in advance, so the first that flips is reported, ``least: false``); when
  every single camera was solved and none flips, ``cameras``: two more, the pairs of the best
  :data:`CAMERA_PAIRS_FROM` candidates;
* ``agent``: one more agent like the spec's (its speed and range), starting on one of the
  :data:`AGENT_CANDIDATES` cells the camera search ranks first (not the agent's start): the
  team's joint game (docs/teams.md), solved by the native solver where it is built (the
  explicit one, up to its limit, otherwise); the first that flips is reported, ``least: false``;
* ``partition``: the grid partitions 2 x 2 .. 8 x 8 with more regions than the spec's (the arena
  is reused; only the belief game is rebuilt);

in this order, one budget for all.  Block sizes and partitions are not nested in general, so their
candidates are tried in order and the first that flips is reported.  Everything not tried for lack
of budget is listed.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from synth.compile.problem import Problem, assemble_problem, build_problem, spec_block
from synth.compile.spec import AgentSpec, CameraStmt, Cell, CellSet, Pos, Value
from synth.errors import SynthError
from synth.model.game import MAX_REGIONS
from synth.solve.backends import EXPLICIT_PREFERRED
from synth.solve.explicit import Solution, solve_gr1, solve_safety
from synth.solve.slugs_backend import NATIVE_BINARY

Log = Callable[[str], None]
MIN_START = 0.25  # seconds of budget below which no further candidate is started
CAMERA_CANDIDATES = 8  # cells tried for one more camera
CAMERA_VIEWS = 4000  # fields of view measured (a stride over the free cells) to rank them
CAMERA_PAIRS_FROM = 4  # two more cameras: the pairs of the best candidates
AGENT_CANDIDATES = 4  # start cells tried for one more agent (each a joint game)


@dataclass
class Trial:
    """One solved (or attempted) candidate: ``realizable`` None when it did not finish."""

    parameter: str
    value: object
    realizable: bool | None
    seconds: float
    locations: int | None = None
    states: int | None = None
    note: str = ""

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


@dataclass
class Flip:
    """A single change that makes the verdict flip; ``least``: no nearer value does (its
    neighbour was solved), else ``nearest`` is the nearest value known not to flip."""

    parameter: str
    spec_value: object
    value: object
    least: bool
    note: str = ""

    def to_json(self) -> dict:
        return dataclasses.asdict(self)

    def change(self) -> str:
        """The change in words: ``k 1 -> 3``, ``one more camera at (17, 81)``."""
        if self.parameter == "camera":
            return f"one more camera at {self.value}"
        if self.parameter == "agent":
            return f"one more agent starting at {self.value}"
        if self.parameter == "cameras":
            return f"two more cameras at {self.value}"
        return f"{self.parameter} {self.spec_value} -> {self.value}"

    def words(self) -> str:
        return self.change() + (f" ({self.note})" if self.note else "")


@dataclass
class Search:
    """The searches' results (module docstring)."""

    budget: float
    least_k: int | None = None
    least_k_status: str = "not searched"  # found | none | unfinished | not searched
    least_k_bounds: tuple[int, int | None] = (-1, None)
    least_k_live: int | None = None
    least_k_live_status: str = "not searched"
    trials: list[Trial] = field(default_factory=list)
    flips: list[Flip] = field(default_factory=list)
    not_tried: list[str] = field(default_factory=list)
    no_flip: list[str] = field(default_factory=list)
    seconds: float = 0.0

    def to_json(self) -> dict:
        return {
            "least_k": self.least_k, "least_k_status": self.least_k_status,
            "least_k_bounds": list(self.least_k_bounds),
            "least_k_live": self.least_k_live, "least_k_live_status": self.least_k_live_status,
            "flips": [f.to_json() for f in self.flips],
            "tried": [t.to_json() for t in self.trials],
            "not_tried": self.not_tried, "no_flip": self.no_flip, "search_seconds": self.seconds,
            "budget_seconds": self.budget,
        }


# solving at other bounds on the same game --------------------------------------------------------
def safety_verdict(problem: Problem, k: int) -> bool:
    """Whether every initial state is in W = nu Z. p_k & CPre(Z) (objective ``G`` without agent
    goals), stopping as soon as an initial state leaves Z: the iterates decrease and contain W,
    so an initial state outside one is outside W.  The operands of CPre are built once per game
    and kept on it (they do not depend on k)."""
    from synth.solve.explicit import ControllablePre

    game = problem.game
    cpre = game.__dict__.get("_explain_cpre")
    if cpre is None:
        cpre = ControllablePre(game)
        object.__setattr__(game, "_explain_cpre", cpre)
    init = tuple(np.array(game.initial_states()).T)
    Z = game.p(k)
    while True:
        if not Z[init].all():
            return False
        Znew = Z & cpre(Z)
        if np.array_equal(Znew, Z):
            return True
        Z = Znew


def verdict_at(problem: Problem, k: int | None = None, k_live: int | None = None) -> bool:
    """Realizable with the bounds ``k`` and ``k_live``: :func:`safety_verdict` for ``G``
    without agent goals, else the whole solve (:func:`solve_at`)."""
    if problem.objective == "G" and not problem.goals and k_live is None:
        return safety_verdict(problem, problem.k if k is None else k)
    return bool(solve_at(problem, k, k_live).realizable)


def solve_at(problem: Problem, k: int | None = None, k_live: int | None = None) -> Solution:
    """The explicit solution of ``problem``'s objective with the bounds ``k`` and ``k_live``
    (default: the spec's) on the game already built (what :func:`solve_problem` solves)."""
    game, obj = problem.game, problem.objective
    k = problem.k if k is None else k
    k_live = problem.k_live if k_live is None else k_live
    goals = [np.broadcast_to(g.mask[:, None], (game.n, game.n_values)) for g in problem.goals]
    if obj == "G" and not goals:
        return solve_safety(game, game.p(k))
    if obj == "G":
        return solve_gr1(game, goals, safe=game.p(k), objective="G")
    if obj == "GF":
        return solve_gr1(game, [game.p(k)] + goals, objective="GF")
    return solve_gr1(game, [game.p(k_live)] + goals, safe=game.p(k), objective="G+GF")


MIN_K = 1  # the spec language's least bound (docs/spec-language.md)


def bound_candidates(problem: Problem) -> np.ndarray:
    """The set K of the module docstring, from :data:`MIN_K` on: every value at which p_k can
    change."""
    K = np.union1d(np.array([MIN_K]), np.unique(problem.game.belief_hidden))
    return K[K >= MIN_K]


def least_bound(problem: Problem, which: str, spec_realizable: bool, deadline: float,
                trials: list[Trial], log: Log) -> tuple[int | None, str, tuple[int, int | None]]:
    """The least value of ``which`` (``"k"`` or ``"k_live"``) that makes the spec realizable:
    (value, status, (largest value known unrealizable, least known realizable))."""
    k0 = problem.k if which == "k" else problem.k_live
    assert k0 is not None
    K = bound_candidates(problem)

    def realizable(x: int) -> bool | None:
        if time.perf_counter() > deadline:
            return None
        t = time.perf_counter()
        ok = verdict_at(problem, **{which: int(x)})
        trials.append(Trial(which, int(x), ok, time.perf_counter() - t, problem.n,
                            problem.game.n_states))
        log(f"  {which} = {x}: {'realizable' if ok else 'unrealizable'} "
            f"({time.perf_counter() - t:.2f} s)")
        return ok

    if spec_realizable:
        cands = [int(c) for c in K if c <= k0]
        lo, hi = -1, len(cands) - 1  # cands[hi] realizable (p equals p_k0), cands[lo] not
        probe = hi - 1
    else:
        cands = [int(c) for c in K if c > k0]
        if not cands:
            return None, "none", (k0, None)
        top = realizable(cands[-1])
        if top is None:
            return None, "unfinished", (k0, None)
        if not top:
            return None, "none", (cands[-1], None)
        lo, hi = -1, len(cands) - 1
        probe = 0
    while hi - lo > 1:  # the first step tests the probe (the likeliest answer's neighbour)
        mid = probe if lo < probe < hi else (lo + hi) // 2
        probe = -2
        ok = realizable(cands[mid])
        if ok is None:
            return None, "unfinished", _bounds(cands, lo, hi, k0, spec_realizable)
        if ok:
            hi = mid
        else:
            lo = mid
    return cands[hi], "found", _bounds(cands, lo, hi, k0, spec_realizable)


def _bounds(cands: list[int], lo: int, hi: int, k0: int, spec_realizable: bool
            ) -> tuple[int, int | None]:
    below = cands[lo] if lo >= 0 else (-1 if spec_realizable else k0)
    return below, cands[hi]


# one changed line, solved in a child process ------------------------------------------------------
def _evaluate(conn, problem: Problem, changes: dict, reuse_arena: bool) -> None:
    """In the child: build and solve ``problem``'s spec with ``changes``; send the figures."""
    t = time.perf_counter()
    try:
        spec = dataclasses.replace(problem.spec, **changes)
        if reuse_arena:
            p = assemble_problem(spec, problem.grid, problem.arena, problem.visibility)
        else:
            p = build_problem(spec, team_ok=True)
        if (p.team is not None or p.game.n_states > EXPLICIT_PREFERRED) \
                and NATIVE_BINARY.exists():  # a team or a large game: the symbolic solver
            from synth.solve.backends import winning_region

            res = winning_region(p, "native", dense=False)
            conn.send({"realizable": res.realizable, "locations": p.n,
                       "states": p.game.n_states, "note": "native solver"})
            return
        if p.game.n_states > EXPLICIT_PREFERRED:
            conn.send({"realizable": None, "locations": p.n, "states": p.game.n_states,
                       "note": f"{p.game.n_states:,} states, over the explicit solver's "
                               f"{EXPLICIT_PREFERRED:,}"})
            return
        conn.send({"realizable": verdict_at(p), "locations": p.n,
                   "states": p.game.n_states, "note": ""})
    except SynthError as exc:
        conn.send({"realizable": None, "note": f"not a valid spec: {exc.message}"})
    except MemoryError:
        conn.send({"realizable": None, "note": "out of memory"})
    finally:
        conn.send({"seconds": time.perf_counter() - t})
        conn.close()


def _context():
    """Forked children, or from a fork server once torch (whose threads make a plain fork
    unsafe) is loaded, as :func:`synth.model.pool.process_pool` does; the server preloads this
    module so that a child does not import the solver again."""
    import multiprocessing as mp

    if "torch" not in sys.modules:
        return mp.get_context("fork")
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["synth.explain.search"])
    return ctx


def evaluate(problem: Problem, parameter: str, value: object, changes: dict, deadline: float,
             trials: list[Trial], log: Log, reuse_arena: bool = False) -> Trial:
    """Solve one changed spec in a child process within the budget (killed at ``deadline``)."""
    t0 = time.perf_counter()
    left = deadline - t0
    ctx = _context()
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_evaluate, args=(send, problem, changes, reuse_arena),
                       daemon=True)
    proc.start()
    send.close()
    out: dict = {}
    crashed = False
    try:
        while True:
            if not recv.poll(max(0.0, deadline - time.perf_counter())):
                break
            out.update(recv.recv())
            if "seconds" in out:
                break
    except EOFError:
        crashed = True
    finally:
        killed = proc.is_alive()
        if killed:
            proc.kill()
        proc.join()
        recv.close()
    secs = time.perf_counter() - t0
    if "seconds" not in out:
        out.setdefault("realizable", None)
        if crashed and not killed:
            out["note"] = f"the child process failed (exit code {proc.exitcode})"
        else:
            out["note"] = out.get("note") or (f"stopped at the budget ({left:.1f} s left when "
                                              "it began)")
    trial = Trial(parameter, value, out.get("realizable"), secs, out.get("locations"),
                  out.get("states"), out.get("note", ""))
    trials.append(trial)
    verdict = {True: "realizable", False: "unrealizable", None: trial.note}[trial.realizable]
    log(f"  {parameter} = {value}: {verdict} ({secs:.2f} s)")
    return trial


# the searches ---------------------------------------------------------------------------------
def _monotone(problem: Problem, parameter: str, spec_value: int, values: list[int],
              change: Callable[[int], dict], deadline: float, search: Search, log: Log,
              proven: bool = True) -> None:
    """Gallop then bisect over ``values`` (ordered away from the spec's, the verdict monotone).
    ``proven``: whether that monotonicity is proved; if not, no flip is called the least."""
    if not values:
        search.not_tried.append(f"{parameter}: no value beyond {spec_value} to try")
        return

    def attempt(j: int, left: str) -> bool | None:
        """The verdict at ``values[j]``; None (``left`` listed as not tried, with why) when
        the budget is spent or the trial gave no verdict."""
        if deadline - time.perf_counter() <= MIN_START:
            search.not_tried.append(f"{parameter}: {left} (budget spent)")
            return None
        tr = evaluate(problem, parameter, values[j], change(values[j]), deadline,
                      search.trials, log)
        if tr.realizable is None:
            search.not_tried.append(f"{parameter}: {left} ({tr.note})")
        return tr.realizable

    known: dict[int, bool] = {}
    i, step = 0, 1
    first_true = None
    while i < len(values):
        realizable = attempt(i, f"values from {values[i]} on")
        if realizable is None:
            break
        known[i] = realizable
        if realizable:
            first_true = i
            break
        i += step
        step *= 2
        if i >= len(values) and len(values) - 1 not in known:
            i = len(values) - 1
    if first_true is None:
        if len(values) - 1 in known:
            search.no_flip.append(f"{parameter}: none of {values[0]}..{values[-1]} flips "
                                  f"({len(known)} of them solved, the rest by monotonicity)")
        return
    lo = max([j for j, ok in known.items() if not ok], default=-1)
    hi = first_true
    while hi - lo > 1:
        mid = (lo + hi) // 2
        realizable = attempt(mid, f"{values[lo + 1]}..{values[hi - 1]}")
        if realizable is None:
            break
        if realizable:
            hi = mid
        else:
            lo = mid
    least = hi - lo == 1 and proven
    if least:
        note = "the least, by monotonicity: " + (f"{values[lo]} solved unrealizable"
                                                  if lo >= 0 else "the nearest value")
    elif hi - lo == 1:
        note = ("found by gallop and bisection; not claimed the least: the verdict's "
                "monotonicity in this parameter is not proven")
    else:
        note = f"{values[lo + 1]}..{values[hi - 1]} not solved"
    search.flips.append(Flip(parameter, spec_value, values[hi], least, note))


def _in_order(problem: Problem, parameter: str, spec_value: object,
              candidates: list[tuple[object, dict, bool]], deadline: float, search: Search,
              log: Log) -> None:
    """Try ``candidates`` (value, changes, reuse the arena) in order; the first flip wins."""
    solved = []
    for j, (value, changes, reuse) in enumerate(candidates):
        if deadline - time.perf_counter() <= MIN_START:
            rest = ", ".join(str(v) for v, _, _ in candidates[j:])
            search.not_tried.append(f"{parameter}: {rest} (budget spent)")
            return
        tr = evaluate(problem, parameter, value, changes, deadline, search.trials, log,
                      reuse_arena=reuse and problem.team is None)  # a team: rebuilt whole
        if tr.realizable:
            search.flips.append(Flip(parameter, spec_value, value, False,
                                     "the first that flips in the order tried"))
            return
        if tr.realizable is None and "budget" in tr.note:
            rest = ", ".join(str(v) for v, _, _ in candidates[j + 1:])
            if rest:
                search.not_tried.append(f"{parameter}: {rest} (budget spent)")
            break
        if tr.realizable is False:
            solved.append(str(value))
        elif tr.realizable is None:
            search.not_tried.append(f"{parameter} {value}: {tr.note}")
    if solved:
        search.no_flip.append(f"{parameter}: {', '.join(solved)} solved, none flips")


def _regions_count(problem: Problem) -> int:
    return int(len(np.unique(problem.game.regions)))


def search_flips(problem: Problem, realizable: bool, budget: float, log: Log) -> Search:
    """The least k (and k_live) and, for an unrealizable spec, the single changes that flip it
    (module docstring), within ``budget`` seconds in all."""
    t0 = time.perf_counter()
    deadline = t0 + budget
    search = Search(budget)
    log(f"explain: searching the least k (budget {budget:g} s)")
    search.least_k, search.least_k_status, search.least_k_bounds = least_bound(
        problem, "k", realizable, deadline, search.trials, log)
    if problem.objective == "G+GF":
        search.least_k_live, search.least_k_live_status, _ = least_bound(
            problem, "k_live", realizable, deadline, search.trials, log)
    if realizable:
        search.seconds = time.perf_counter() - t0
        return search
    spec = problem.spec
    if search.least_k is not None:
        below = search.least_k_bounds[0]
        search.flips.append(Flip("k", problem.k, search.least_k, True,
                                 f"the least: k = {below} solved unrealizable, and every k "
                                 f"from {below} to {search.least_k - 1} has the same p_k"
                                 if below < search.least_k - 1 else
                                 f"the least: k = {below} solved unrealizable"))
    if search.least_k_live is not None:
        search.flips.append(Flip("k_live", problem.k_live, search.least_k_live, True,
                                 "the least"))

    # block size
    block = spec_block(spec)
    if block is None:
        search.not_tried.append("block: the spec has no abstraction (it is the map itself)")
    elif problem.blocks_file is not None:
        search.not_tried.append("block: non-uniform blocks (synth refine changes those)")
    elif block == 1:
        search.not_tried.append("block: already 1")
    else:
        cands = [(s, {"block": Value(s, None)}, False) for s in range(block - 1, 0, -1)]
        _in_order(problem, "block", block, cands, deadline, search, log)

    # speeds
    va = int(spec.agent_speed.value)  # type: ignore[arg-type]
    vt = int(spec.target_speed.value)  # type: ignore[arg-type]
    cap = max(1, -(-diameter_bound(problem.grid.free) // (block or 1)))  # the same game above
    if spec.team:  # every agent of the team one speed faster (each can still move as before)
        va = max(int(a.speed.value) for a in spec.agents)  # type: ignore[arg-type]
        _monotone(problem, "agent speed", va, list(range(va + 1, cap + 1)),
                  lambda v: {"agents": [dataclasses.replace(a, speed=Value(
                      max(v, int(a.speed.value)), None)) for a in spec.agents]},  # type: ignore
                  deadline, search, log)
    else:
        _monotone(problem, "agent speed", va, list(range(va + 1, cap + 1)),
                  lambda v: {"agent_speed": Value(v, None)}, deadline, search, log)
    _monotone(problem, "target speed", vt, list(range(vt - 1, 0, -1)),
              lambda v: {"target_speed": Value(v, None)}, deadline, search, log,
              proven=False)  # a slower target has other beliefs: not proven monotone
    # one more camera
    if deadline - time.perf_counter() <= MIN_START:
        search.not_tried.append("camera: one more camera (budget spent)")
    else:
        where = Pos(1, 1)  # candidates are free map cells: no message will point at it

        def more(cells: tuple[tuple[int, int], ...]) -> dict:
            return {"cameras": [*spec.cameras, *(CameraStmt(Cell(r, c, where), None, where)
                                                 for r, c in cells)]}

        cells = camera_candidates(problem)
        have = f"{len(spec.cameras)} cameras"
        _in_order(problem, "camera", have, [(f"({r}, {c})", more(((r, c),)), False)
                                            for r, c in cells], deadline, search, log)
        if not any(f.parameter == "camera" for f in search.flips) \
                and deadline - time.perf_counter() > MIN_START:
            best = cells[:CAMERA_PAIRS_FROM]
            pairs = [(p, q) for i, p in enumerate(best) for q in best[i + 1:]]
            _in_order(problem, "cameras", have,
                      [(" + ".join(f"({r}, {c})" for r, c in pq), more(pq), False)
                       for pq in pairs], deadline, search, log)

    # one more agent
    _one_more_agent(problem, deadline, search, log)

    # belief partition
    m = _regions_count(problem)
    cands = []
    for g in range(2, 9):
        if g * g > m and g * g <= MAX_REGIONS:
            cands.append((f"grid {g} x {g}", {"partition": Value(("grid", g, g), None)}, True))
    if cands:
        _in_order(problem, "partition", "one" if m == 1 else f"{m} regions", cands, deadline,
                  search, log)
    else:
        search.not_tried.append(f"partition: {m} regions already")
    search.seconds = time.perf_counter() - t0
    return search


def _one_more_agent(problem: Problem, deadline: float, search: Search, log: Log) -> None:
    """A second agent like the first (its speed and range), starting on one of the cells with
    the largest views (:func:`agent_candidates`); the team's joint game is solved by the native
    solver (docs/teams.md).  Only one more agent makes the team: it never loses a state the
    first agent wins alone (collisions allowed; tested), so a flip is the smallest team."""
    spec = problem.spec
    if deadline - time.perf_counter() <= MIN_START:
        search.not_tried.append("agent: one more agent (budget spent)")
        return
    where = Pos(1, 1)  # candidates are free map cells: no message will point at it
    radius = spec.agents[0].radius if spec.agents else None
    team = (list(spec.agents) if spec.team else
            [AgentSpec("a1", spec.agent_speed, spec.agent_start, radius, where)])
    taken = {a.name for a in team}
    name = next(f"a{i}" for i in range(len(team) + 1, len(team) + 100) if f"a{i}" not in taken)

    def another(r: int, c: int) -> dict:
        start = CellSet((Cell(r, c, where),), where, f"({r}, {c})")
        return {"agents": [*team, AgentSpec(name, team[0].speed, start, radius, where)]}

    cells = agent_candidates(problem)
    _in_order(problem, "agent", f"{len(team)} agent{'s' if len(team) > 1 else ''}",
              [(f"({r}, {c})", another(r, c), False) for r, c in cells], deadline, search,
              log)


def agent_candidates(problem: Problem, count: int = AGENT_CANDIDATES) -> list[tuple[int, int]]:
    """Where a second agent is tried to start: the cells :func:`camera_candidates` ranks first
    (the largest views, spread over the map), but not the first agent's start cell."""
    start = problem.agent_start_cell
    return [c for c in camera_candidates(problem, count + 1) if c != start][:count]


def camera_candidates(problem: Problem, count: int = CAMERA_CANDIDATES,
                      views: int = CAMERA_VIEWS) -> list[tuple[int, int]]:
    """Where one more camera is tried (module docstring): free cells, not already a camera's,
    by the size of their field of view (the spec's model and range; measured on a stride of at
    most ``views`` free cells), each at least an eighth of the map's shorter side (at least 2
    cells) from those picked before."""
    from synth.model.visibility import VisibilityModel, visible_from

    free = problem.grid.free
    model = VisibilityModel(problem.visibility.model, problem.visibility.radius)
    taken = {cam.cell for cam in (problem.visibility.sensors.cameras
                                  if problem.visibility.sensors else ())}
    cells = np.argwhere(free)[:: max(1, int(free.sum()) // views)]
    sizes = np.array([int(visible_from(free, (int(r), int(c)), model).sum()) for r, c in cells])
    spread = max(2, min(free.shape) // 8)
    picked: list[tuple[int, int]] = []
    for i in np.argsort(-sizes, kind="stable"):
        cell = (int(cells[i][0]), int(cells[i][1]))
        if cell in taken or any(max(abs(cell[0] - r), abs(cell[1] - c)) < spread
                                for r, c in picked):
            continue
        picked.append(cell)
        if len(picked) == count:
            break
    return picked


def diameter_bound(free: np.ndarray) -> int:
    """An upper bound D on the longest shortest path (4-connected steps through free cells)
    between two cells of one component: twice the largest distance from one cell of each
    component (the triangle inequality).  A player of reach >= D reaches its whole component in
    one step, so every speed of at least D cells gives the same moves (and the same game)."""
    from scipy import ndimage
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    h, w = free.shape
    index = -np.ones(free.shape, dtype=np.int64)
    index[free] = np.arange(int(free.sum()))
    pairs = [(index[:, :-1], index[:, 1:]), (index[:-1, :], index[1:, :])]
    src = np.concatenate([a[(a >= 0) & (b >= 0)] for a, b in pairs])
    dst = np.concatenate([b[(a >= 0) & (b >= 0)] for a, b in pairs])
    n = int(free.sum())
    if n == 0:
        return 1
    graph = coo_matrix((np.ones(len(src)), (src, dst)), shape=(n, n)).tocsr()
    labels, _ = ndimage.label(free)  # 4-connected components
    _, first = np.unique(labels.ravel(), return_index=True)  # a cell of each (label 0: walls)
    firsts = [int(index.ravel()[i]) for i in first if labels.ravel()[i] > 0]
    dist = dijkstra(graph, directed=False, indices=firsts, unweighted=True, min_only=True)
    return max(1, 2 * int(dist.max()))
