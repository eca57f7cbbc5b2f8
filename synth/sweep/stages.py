"""One point of a sweep as one task: build the problem, solve, and optionally reach, check,
simulate, each through the library code of the CLI's own subcommand.

* build: :func:`synth.compile.spec.load_spec`, the point's values applied
  (:func:`synth.sweep.params.apply`), :func:`synth.compile.problem.build_problem`;
* solve: :func:`synth.solve.backends.winning_region` (with ``check``: the check's
  :func:`synth.check.agreement.solve_all`, so the point is solved once);
* reach: :func:`synth.region.reach.maximal_reach_set` from the initial state (the agent's start
  and the first initial knowledge of the target, as ``synth reach`` without ``--agent``);
* check: :func:`synth.check.policy.check_problem` with the sweep's ``[check]`` options;
* simulate: the function the CLI hands in (``simulate`` of :attr:`PointTask.extras`, the code of
  ``synth simulate``, which is also where the CNN gain is wired in); skipped, and said so, when
  the point is unrealizable from its start.

:func:`run_point` returns the figures of the point as a flat dict of JSON scalars (the columns of
the results table, docs/sweeps.md, "The results table").
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from synth.errors import SynthError
from synth.sweep.params import ParameterError, apply, needs_map, refines


@dataclass(frozen=True)
class PointTask:
    """What a worker needs for one point (picklable: paths, values, module-level functions)."""

    spec: str
    map: str | None
    params: tuple[tuple[str, object], ...]
    tasks: tuple[str, ...]
    backend: str | None = None
    check: tuple[tuple[str, object], ...] = ()
    extras: Mapping[str, Callable] = field(default_factory=dict)


def build(task: PointTask) -> tuple[object, dict]:
    """The point's :class:`~synth.compile.problem.Problem`, and what the table says of its
    refinement loop (its rounds and why it stopped) when the block is ``"refined"``."""
    from synth.compile.problem import build_problem
    from synth.compile.spec import load_spec
    from synth.model.grid import load_map

    spec = load_spec(task.spec)
    params = dict(task.params)
    free = None
    if needs_map(params):
        free = load_map(task.map or spec.base_dir / str(spec.map_path.value)).free
    try:
        spec = apply(spec, params, task.map, free)
    except ParameterError as exc:
        raise SynthError(str(exc), file=task.spec) from None
    if spec.team and refines(params):
        raise SynthError(f"the point is a team of {len(spec.agents)} agents: block = "
                         "\"refined\" (synth refine's loop) does not handle teams yet "
                         "(docs/teams.md)", file=task.spec)
    if spec.team and set(task.tasks) - {"solve"}:
        others = ", ".join(sorted(set(task.tasks) - {"solve"}))
        raise SynthError(f"the point is a team of {len(spec.agents)} agents: the sweep's "
                         f"tasks {others} do not handle teams yet (tasks = [\"solve\"] does; "
                         "docs/teams.md)", file=task.spec)
    problem = build_problem(spec, command="sweep", team_ok=True)
    if not refines(params):
        return problem, {}
    from synth.refine.cegar import refine  # block = "refined": synth refine's loop, in memory

    ref = refine(problem)
    ref.problem.seconds["refine"] = ref.seconds
    return ref.problem, {"refine_rounds": len(ref.rounds), "refine_stopped": ref.stopped,
                         "refine_ending": ref.ending}


def problem_figures(problem) -> dict:
    """What the point is, after its values: sizes of the map and the game, the resolved
    parameters."""
    from synth.compile.problem import effective_speeds

    game = problem.game
    va, vt = effective_speeds(problem)
    vis = problem.visibility
    return {
        "map_name": problem.grid.name, "map_cells": int(problem.grid.free.size),
        "free_cells": int(problem.grid.n_free),
        "k": problem.k, "k_live": problem.k_live, "objective": problem.objective,
        "block": ("refined" if "refine" in problem.seconds else problem.block
                  if problem.block is not None else "none"),
        "agent_speed_used": va, "target_speed_used": vt,
        "visibility_model": vis.model, "visibility_range": vis.radius,
        "collision": game.collision, "agent_goals": len(problem.goals),
        "team_size": 1 if problem.team is None else problem.team.m,
        "locations": game.n, "values": game.n_values, "beliefs": game.n_values - game.n,
        "states": game.n_states,
        "build_seconds": sum(problem.seconds.values()),
    }


def _solve(problem, backend: str, with_check: bool) -> tuple[dict, object, object]:
    """Figures of the solve stage, W (an (n, n_values) matrix, or the backend's
    :class:`~synth.region.winning.WinningRegion` where no matrix was made) and the explicit
    solution when there is one (for simulate)."""
    if with_check:
        from synth.check.agreement import solve_all

        sol, report = solve_all(problem, None if backend == "explicit" else backend)
        info = report[backend] if backend in report else report["explicit"]
        figures = {"realizable": bool(info["realizable"]),
                   "winning_states": int(info["winning_states"]),
                   "solve_seconds": float(info["seconds"])}
        return figures, sol.winning, (sol, report)
    from synth.solve.backends import winning_region

    res = winning_region(problem, backend)
    figures = {"realizable": res.realizable, "winning_states": int(res.info["winning_states"]),
               "solve_seconds": float(res.info["seconds"])}
    region = res.region if res.winning is None else res.winning  # large games: W as a BDD
    return figures, region, (res.solution, None) if res.solution is not None else None


def _reach(problem, winning) -> dict:
    from synth.region.reach import maximal_reach_set

    game = problem.game
    agent, value = game.init_agent, int(game.init_values[0])
    t0 = time.perf_counter()
    R = maximal_reach_set(game, winning, agent, value)
    start = winning[agent, value] if isinstance(winning, np.ndarray) \
        else winning.contains(agent, value)
    return {"reach_locations": int(len(R.cells)), "reach_depth": int(R.depth),
            "start_winning": bool(start),
            "reach_seconds": time.perf_counter() - t0}


def _check(problem, backend: str, options: Mapping[str, object], solved) -> dict:
    from synth.check.policy import CheckOptions, check_problem

    opts = CheckOptions(full=str(options.get("full", "auto")),
                        plays=int(options.get("plays", 8)),  # type: ignore[call-overload]
                        steps=int(options.get("steps", 60)),  # type: ignore[call-overload]
                        seed=int(options.get("seed", 0)),  # type: ignore[call-overload]
                        memory_gib=options.get("memory"))  # type: ignore[arg-type]
    out = check_problem(problem, opts, None if backend == "explicit" else backend,
                        solved=solved)
    return {"check_sound": out["sound"], "check_verdict": out["verdict"],
            "check_violations": out["violations"], "check_conservatism": out["conservatism"],
            "check_exhaustive": out["claims_exhaustive"], "check_sampled": out["claims_sampled"],
            "check_not_checked": out["claims_not_checked"],
            "backends_agree": out["backends_agree"], "check_seconds": out["seconds"]}


def _simulate(problem, solution, task: PointTask) -> dict:
    simulate = task.extras.get("simulate")
    if simulate is None:
        raise RuntimeError("the simulate task needs the simulation the CLI hands in")
    if not solution.realizable:
        return {"sim_skipped": "unrealizable from the start: nothing to simulate"}
    t0 = time.perf_counter()
    out = simulate(problem, solution, dict(task.params))
    keep = ("steps", "planner", "gain", "guard_violations", "escapes", "receding_gain_sum",
            "receding_gain_mean", "decisions", "decision_seconds_median", "target_lost_steps")
    figures = {f"sim_{k}": out[k] for k in keep if k in out}
    figures["sim_seconds"] = time.perf_counter() - t0
    return figures


def run_point(task: PointTask) -> dict:
    """Every stage of ``task`` on its point; the figures (module docstring)."""
    from synth.solve.backends import default_backend

    params = dict(task.params)
    backend = str(params.get("backend") or task.backend or default_backend())
    problem, refinement = build(task)
    figures = problem_figures(problem) | refinement
    figures["backend"] = backend
    with_check = "check" in task.tasks
    solve_figs, winning, solved = _solve(problem, backend, with_check)
    figures.update(solve_figs)
    figures["winning_share"] = figures["winning_states"] / max(1, figures["states"])
    if "reach" in task.tasks:
        figures.update(_reach(problem, winning))
    if with_check:
        figures.update(_check(problem, backend, dict(task.check), solved))
    if "simulate" in task.tasks:
        solution = solved[0] if solved is not None else None
        if solution is None:
            from synth.solve.explicit import solve_problem

            solution = solve_problem(problem)
        figures.update(_simulate(problem, solution, task))
    return figures
