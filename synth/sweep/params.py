"""The parameters of a sweep's grid, and how a point's values override a parsed spec.

A point of a sweep is a spec, optionally a map that replaces the spec's, and one value for each
key of the sweep file's ``[grid]`` (docs/sweeps.md, "The grid").  Every value is checked when
the sweep file is read (:func:`normalize`), then applied to the parsed :class:`Spec` by
:func:`apply` with :func:`dataclasses.replace`, as ``--map`` is applied by the CLI: an override
has no position in the spec (``Value(v, None)``), so a later error about it names the spec file
without pointing at a line that did not say it.

The readings fixed here (docs/sweeps.md, "What each key overrides"):

* ``k`` is the bound of the spec's requirement: of ``always belief <= k`` when the spec has it,
  else of ``always eventually belief <= k``; ``k_live`` is the liveness bound alone;
* ``objective`` ``G`` / ``GF`` / ``G+GF`` chooses the requirements: ``G`` keeps only the safety
  bound (``k``, else the spec's bound), ``GF`` only the liveness bound (``k_live``, else ``k``,
  else the spec's), ``G+GF`` both (a missing liveness bound takes the safety bound);
* ``block`` is the block size of the spatial abstraction (paper section VI), ``"none"`` the
  game on the map itself; ``"refined"`` keeps the spec's own abstraction and the point's task
  refines it first (:func:`refines`; :func:`synth.sweep.stages.build` runs the CEGAR loop of
  ``synth refine``, :func:`synth.refine.cegar.refine`, and the point's stages run on the
  refined game);
* ``agent_start`` / ``target_start``: ``[row, col]``, ``"first free"`` / ``"last free"`` (the
  first or last free map cell in row-major order, so one spec runs on every map), and for the
  target also ``"anywhere"``;
* ``cameras``: one camera set per value, a list of ``[row, col]`` map cells (``[]`` or
  ``"none"``: no camera), replacing the spec's ``camera`` statements (docs/spec-language.md,
  "Cameras and alarms"; each camera sees as far as the agent);
* ``agents``: the team (docs/teams.md): a number N >= 1 (the spec's agent and N - 1 more like
  it, placed by :func:`spread_starts`: each on the free map cell farthest from the agents before
  it), or a list of ``[row, col]`` start cells of the agents after the spec's (``[]``: the
  spec's agent alone); a team point runs the ``solve`` task only (the other tasks do not handle
  teams yet);
* ``steps``, ``seed``, ``target``, ``gain`` are the spec's ``planner`` items; ``planner``
  (``receding`` | ``paper``), ``baseline`` (``none`` | ``still``) and ``backend`` are settings of
  the point's tasks, not of the spec.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from synth.compile.spec import Anywhere, CameraStmt, Cell, CellSet, Spec, Value

# the refined abstraction (``synth refine``): ``block = "refined"`` is accepted
REFINED_AVAILABLE = True
BACKENDS = ("native", "explicit", "slugs")
START_WORDS = ("first free", "last free")


class ParameterError(ValueError):
    """A grid value that makes no sense (the sweep file reports it at its key)."""


@dataclass(frozen=True)
class Parameter:
    """One key of ``[grid]``: what it is (for messages and docs) and its value check."""

    name: str
    what: str
    check: Callable[[object], object]
    applies_to: str  # "spec" | "planner" | "task"


def _int_at_least(lo: int, hi: int = 10**9) -> Callable[[object], object]:
    def check(v: object) -> object:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ParameterError(f"expected an integer, got {v!r}")
        if not lo <= v <= hi:
            raise ParameterError(f"must be between {lo:,} and {hi:,}, got {v}")
        return v
    return check


def _choice(*options: str) -> Callable[[object], object]:
    def check(v: object) -> object:
        if v not in options:
            raise ParameterError(f"expected one of {', '.join(map(repr, options))}, got {v!r}")
        return v
    return check


def _block(v: object) -> object:
    if v in ("none", "refined"):
        if v == "refined" and not REFINED_AVAILABLE:
            raise ParameterError("the refined abstraction (synth refine, issue 16) is not "
                                 "available yet: use block sizes or \"none\"")
        return v
    if isinstance(v, bool) or not isinstance(v, int):
        raise ParameterError(f"expected a block size, \"none\" or \"refined\", got {v!r}")
    return _int_at_least(1, 4096)(v)


def _partition(v: object) -> object:
    if v == "one":
        return v
    m = re.fullmatch(r"\s*(?:grid\s+)?([0-9]+)\s*[xX]\s*([0-9]+)\s*", str(v)) \
        if isinstance(v, str) else None
    if m is None:
        raise ParameterError(f"expected \"one\" or \"R x C\" (a grid of regions), got {v!r}")
    r, c = int(m.group(1)), int(m.group(2))
    if not (1 <= r <= 4096 and 1 <= c <= 4096):
        raise ParameterError(f"a grid of regions needs 1..4,096 rows and columns, got {v!r}")
    return f"{r}x{c}"


def _start(words: tuple[str, ...]) -> Callable[[object], object]:
    def check(v: object) -> object:
        if isinstance(v, str):
            if v not in words:
                raise ParameterError(f"expected [row, col] or one of "
                                     f"{', '.join(map(repr, words))}, got {v!r}")
            return v
        if (isinstance(v, list) and len(v) == 2
                and all(isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in v)):
            return [int(v[0]), int(v[1])]
        raise ParameterError(f"expected [row, col] (two integers >= 0) or one of "
                             f"{', '.join(map(repr, words))}, got {v!r}")
    return check


def _range(v: object) -> object:
    if v == "none":
        return v
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) \
            or not 0 <= v <= 1_000_000:
        raise ParameterError(f"expected a range between 0 and 1,000,000 or \"none\", got {v!r}")
    return v


def _target(v: object) -> object:
    if not isinstance(v, str) or not (v in ("random", "evasive", "flee")
                                      or v.startswith("scripted:")):
        raise ParameterError("expected 'random', 'evasive', 'flee' or 'scripted:FILE', got "
                             f"{v!r}")
    return v


def is_cell(v: object) -> bool:
    """``[row, col]``: two integers >= 0."""
    return (isinstance(v, list) and len(v) == 2
            and all(isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in v))


def _agents(v: object) -> object:
    if isinstance(v, int) and not isinstance(v, bool):
        if not 1 <= v <= 4:
            raise ParameterError(f"expected a number of agents from 1 to 4, got {v!r}")
        return int(v)
    if not isinstance(v, list) or not all(is_cell(c) for c in v) or len(v) > 3:
        raise ParameterError("expected a number of agents (1 to 4) or a list of up to 3 "
                             f"[row, col] start cells of the agents after the spec's, got {v!r}")
    return [list(c) for c in v]


def _cameras(v: object) -> object:
    if v == "none":
        return []
    if not isinstance(v, list) or not all(is_cell(c) for c in v):
        raise ParameterError(f"expected a camera set: a list of [row, col] cells, [] or \"none\""
                             f", got {v!r}")
    return [list(c) for c in v]


PARAMETERS: dict[str, Parameter] = {p.name: p for p in (
    Parameter("k", "the bound of the requirement (belief <= k)", _int_at_least(1), "spec"),
    Parameter("k_live", "the bound of always eventually belief <= k", _int_at_least(1),
              "spec"),
    Parameter("objective", "G, GF or G+GF", _choice("G", "GF", "G+GF"), "spec"),
    Parameter("block", "block size of the abstraction, \"none\" or \"refined\"", _block,
              "spec"),
    Parameter("partition", "the belief partition: \"one\" or \"R x C\"", _partition, "spec"),
    Parameter("agent_speed", "the agent's speed", _int_at_least(1, 1_000_000), "spec"),
    Parameter("target_speed", "the target's speed", _int_at_least(1, 1_000_000), "spec"),
    Parameter("agent_start", "the agent's start cell", _start(START_WORDS), "spec"),
    Parameter("target_start", "the target's start", _start(START_WORDS + ("anywhere",)),
              "spec"),
    Parameter("visibility", "permissive or los", _choice("permissive", "los"), "spec"),
    Parameter("range", "the visibility range", _range, "spec"),
    Parameter("collision", "allowed or forbidden", _choice("allowed", "forbidden"), "spec"),
    Parameter("cameras", "a camera set: [[row, col], ...]", _cameras, "spec"),
    Parameter("agents", "the number of agents, or the start cells of the others", _agents,
              "spec"),
    Parameter("patrol_window", "the patrol window K", _int_at_least(1, 10_000), "spec"),
    Parameter("steps", "simulation steps", _int_at_least(1, 1_000_000), "planner"),
    Parameter("seed", "the simulation's seed", _int_at_least(0, 2**63 - 1), "planner"),
    Parameter("target", "the target behaviour", _target, "planner"),
    Parameter("gain", "the planner's gain", _choice("exact", "cnn", "hybrid", "auto"),
              "planner"),
    Parameter("planner", "receding or paper", _choice("receding", "paper"), "task"),
    Parameter("baseline", "none or still", _choice("none", "still"), "task"),
    Parameter("backend", "the solver backend", _choice(*BACKENDS), "task"),
)}


def normalize(key: str, value: object) -> object:
    """The checked value of ``key``; :class:`ParameterError` when it makes no sense."""
    return PARAMETERS[key].check(value)


# applying a point's values to a spec ------------------------------------------------------------
def _free_cell(free: np.ndarray, which: str) -> tuple[int, int]:
    cells = np.argwhere(free)
    r, c = cells[0] if which == "first free" else cells[-1]
    return int(r), int(c)


def _start_set(value: object, free: np.ndarray | None, label: str) -> CellSet:
    if value == "anywhere":
        return CellSet((Anywhere(None),), None, "anywhere")  # type: ignore[arg-type]
    if isinstance(value, str):
        if free is None:  # pragma: no cover - the caller loads the map for start words
            raise AssertionError("a start word needs the map")
        r, c = _free_cell(free, value)
    else:
        r, c = value  # type: ignore[misc]
    cell = Cell(int(r), int(c), None)  # type: ignore[arg-type]
    return CellSet((cell,), None, f"({r}, {c})")  # type: ignore[arg-type]


def needs_map(params: Mapping[str, object]) -> bool:
    """Whether applying ``params`` needs the map's free cells (a start word, a number of
    agents to place)."""
    return (any(params.get(k) in START_WORDS for k in ("agent_start", "target_start"))
            or isinstance(params.get("agents"), int))


def _requirements(spec: Spec, params: Mapping[str, object]) -> dict[str, Value | None]:
    """The safety and liveness bounds after ``k``, ``k_live`` and ``objective``."""
    safety, live = spec.safety_k, spec.liveness_k
    k, k_live = params.get("k"), params.get("k_live")
    objective = params.get("objective", spec.objective)
    if "objective" not in params:
        if k_live is not None and live is None:
            raise ParameterError(f"k_live: the spec ({spec.file}) has no liveness requirement "
                                 "(always eventually belief <= k); add objective = "
                                 "[\"GF\"] or [\"G+GF\"]")
        if k is not None:
            if safety is not None:
                safety = Value(int(k), None)  # type: ignore[arg-type, call-overload]
            else:
                live = Value(int(k), None)  # type: ignore[arg-type, call-overload]
        if k_live is not None:
            live = Value(int(k_live), None)  # type: ignore[arg-type, call-overload]
        return {"safety_k": safety, "liveness_k": live}
    spec_k = spec.k
    if objective == "G":
        if k_live is not None:
            raise ParameterError("k_live: the objective G has no liveness requirement")
        bound = k if k is not None else (safety.value if safety is not None else spec_k)
        return {"safety_k": Value(int(bound), None), "liveness_k": None}  # type: ignore
    if objective == "GF":
        bound = next(b for b in (k_live, k, live.value if live is not None else None, spec_k)
                     if b is not None)
        return {"safety_k": None, "liveness_k": Value(int(bound), None)}  # type: ignore
    s_bound = k if k is not None else (safety.value if safety is not None else spec_k)
    l_bound = k_live if k_live is not None else (live.value if live is not None else s_bound)
    return {"safety_k": Value(int(s_bound), None),  # type: ignore[arg-type, call-overload]
            "liveness_k": Value(int(l_bound), None)}  # type: ignore[arg-type, call-overload]


def apply(spec: Spec, params: Mapping[str, object], map_path: str | None = None,
          free: np.ndarray | None = None) -> Spec:
    """``spec`` with the point's map (``map_path``, absolute) and values applied.

    ``free`` (the map's free cells) is needed when a start is ``"first free"`` or ``"last
    free"``.  Raises :class:`ParameterError` for a combination that makes no sense on this
    spec (``k_live`` without a liveness requirement, ``k_live`` with ``objective = "G"``)."""
    changes: dict[str, object] = {}
    if map_path is not None:
        changes["map_path"] = Value(str(map_path), None)  # type: ignore[arg-type]
    changes.update(_requirements(spec, params))
    if "block" in params:
        b = params["block"]
        if b != "refined":  # "refined": the spec's own abstraction, refined by the task
            changes["block"] = None if b == "none" else Value(int(b), None)  # type: ignore
    if "partition" in params:
        p = str(params["partition"])
        val: tuple = ("one",) if p == "one" else ("grid", *map(int, p.split("x")))
        changes["partition"] = Value(val, None)  # type: ignore[arg-type]
    for who in ("agent", "target"):
        if f"{who}_speed" in params:
            changes[f"{who}_speed"] = Value(int(params[f"{who}_speed"]), None)  # type: ignore
        if f"{who}_start" in params:
            changes[f"{who}_start"] = _start_set(params[f"{who}_start"], free, who)
    if "visibility" in params or "range" in params:
        model, radius = spec.visibility.value if spec.visibility else ("permissive", None)
        model = params.get("visibility", model)
        if "range" in params:
            radius = None if params["range"] == "none" else float(params["range"])  # type: ignore
        changes["visibility"] = Value((model, radius), None)  # type: ignore[arg-type]
    if "collision" in params:
        changes["collision"] = Value(str(params["collision"]), None)  # type: ignore[arg-type]
    if "cameras" in params:
        changes["cameras"] = [CameraStmt(Cell(int(r), int(c), None), None, None)  # type: ignore
                              for r, c in params["cameras"]]  # type: ignore[union-attr]
    if "agents" in params:
        changes["agents"] = _team(spec, changes, params["agents"], free)
    if "patrol_window" in params:
        changes["patrol_window"] = Value(int(params["patrol_window"]), None)  # type: ignore
    planner = dict(spec.planner)
    for key in ("steps", "seed", "target", "gain"):
        if key in params:
            planner[key] = Value(params[key], None)  # type: ignore[arg-type]
    changes["planner"] = planner
    return dataclasses.replace(spec, **changes)  # type: ignore[arg-type]


def refines(params: Mapping[str, object]) -> bool:
    """Whether the point's abstraction is refined (``block = "refined"``) before its stages."""
    return params.get("block") == "refined"


def check_against(spec: Spec, params: Mapping[str, object]) -> None:
    """Raise :class:`ParameterError` when ``params`` make no sense on ``spec`` (the checks of
    :func:`apply` that need no map)."""
    _requirements(spec, params)


__all__ = ["PARAMETERS", "REFINED_AVAILABLE", "Parameter", "ParameterError",
           "apply", "check_against", "is_cell", "needs_map", "normalize", "refines"]


def _team(spec: Spec, changes: dict, agents: object, free: np.ndarray | None) -> list:
    """The spec's agent (after the point's speed and start) and the others of ``agents``."""
    from synth.compile.spec import AgentSpec

    speed = changes.get("agent_speed", spec.agent_speed)
    start = changes.get("agent_start", spec.agent_start)
    radius = spec.agents[0].radius if spec.agents else None
    first = start.single_cell()  # type: ignore[union-attr]
    if isinstance(agents, int):
        assert free is not None
        cells = spread_starts(free, (first.row, first.col), agents - 1)  # type: ignore
    else:
        cells = [tuple(c) for c in agents]  # type: ignore[union-attr]
    if not cells:
        return [AgentSpec(None, speed, start, radius, spec.agents[0].pos  # type: ignore
                          if spec.agents else None)]  # type: ignore[arg-type]
    out = [AgentSpec("a1", speed, start, radius, None)]  # type: ignore[arg-type]
    for i, (r, c) in enumerate(cells):
        cs = CellSet((Cell(int(r), int(c), None),), None, f"({r}, {c})")  # type: ignore
        out.append(AgentSpec(f"a{i + 2}", speed, cs, radius, None))  # type: ignore[arg-type]
    return out


def spread_starts(free: np.ndarray, first: tuple[int, int], more: int) -> list[tuple[int, int]]:
    """``more`` start cells after ``first``: each the free map cell farthest (Euclidean, the
    first such cell in row-major order on ties) from the cells chosen before."""
    cells = np.argwhere(free)
    dist = np.full(len(cells), np.inf)
    out: list[tuple[int, int]] = []
    last = np.array(first)
    for _ in range(more):
        dist = np.minimum(dist, np.hypot(*(cells - last).T))
        i = int(np.argmax(dist))
        last = cells[i]
        out.append((int(last[0]), int(last[1])))
    return out
