"""``synth simulate SPEC``: the patrol under the surveillance guard (or the baseline), with
pictures."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import TYPE_CHECKING

from synth.cli.common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    SEED,
    STEPS,
    add_spec_args,
    check_decentralized_spec,
    check_output,
    folder_path,
    load,
    output_folder,
    progress,
    solve_log,
    write_json,
)
from synth.errors import SynthError

if TYPE_CHECKING:  # the annotations only: the parser of every command imports this module
    import numpy as np

    from synth.model.fine_view import FineView
    from synth.plan.fine_track import FineRun

NAME = "simulate"
HELP = "patrol under the surveillance guard (or the baseline), with pictures"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_spec_args(p)
    p.add_argument("--steps", type=STEPS, default=None, help="time steps (default: spec's, 60)")
    p.add_argument("--target", default=None,
                   help="random | evasive | flee | keyboard | scripted:FILE (default: spec's)")
    p.add_argument("--planner", choices=PLANNERS, default="receding",
                   help="receding: re-plans under the W shield after every observation "
                        "(docs/planner.md); paper: R* and its witness paths (paper V-B)")
    p.add_argument("--gain", choices=("exact", "cnn", "hybrid", "auto"), default=None,
                   help="auto: exact up to 256^2 cells, then the hybrid CNN (for the receding "
                        "planner always the exact gain, asked only where it searches)")
    p.add_argument("--baseline", choices=("still",), default=None,
                   help="surveillance only: a winning strategy that keeps still when it can")
    p.add_argument("--seed", type=SEED, default=None)
    p.add_argument("--mode", choices=("paper", "path"), default="paper",
                   help="R* reading of the paper planner")
    p.add_argument("--out", metavar="DIR", type=folder_path,
                   help="pictures and simulate.json (default out/NAME)")
    p.add_argument("--no-pictures", action="store_true", help="skip PNG/GIF output")
    p.add_argument("--decentralized", action="store_true",
                   help="a team with regions of responsibility: every agent plays its local "
                        "game's strategy, the global claim checked at every step "
                        "(docs/teams.md)")


PLANNERS = ("receding", "paper")


def make_controller(problem, sol, *, planner: str, gain: str | None, baseline: bool,
                    mode: str = "paper", views=None):
    """The agent of a run: the receding planner, the paper's, or the baseline, with the gain
    ``gain`` (``views``: a :class:`~synth.plan.views.ViewTable` to share); returns
    ``(controller, name of the gain used)``."""
    from synth.cli.gains import gain_function
    from synth.model.visibility import watched_cells
    from synth.plan.episode import PaperController, RecedingController, StillController
    from synth.plan.planner import PatrolPlanner
    from synth.plan.receding import RecedingPlanner

    if baseline:
        return StillController(sol), None
    if planner == "receding" and (gain or "auto") == "auto":
        # the receding planner asks g^K only at the locations its search visits: the exact gain
        # on packed visible sets (computed on first use) at any map size
        fn, gain_used = None, "exact"
    else:
        fn, gain_used = gain_function(gain or "auto", problem.grid.free.size)
    if planner == "paper":
        patrol = PatrolPlanner(problem.game, sol.winning, problem.grid, fn,
                               K=problem.patrol_window, reach_mode=mode,
                               watched=watched_cells(problem.grid.free, problem.visibility))
        return PaperController(patrol, sol), gain_used
    receding = RecedingPlanner(problem.game, sol.winning, problem.grid,
                               None if gain_used.startswith("exact") else fn,
                               K=problem.patrol_window, visibility=problem.visibility,
                               views=views)
    return RecedingController(receding, sol), gain_used


def simulate_problem(problem, sol, *, steps: int, target: str, gain: str | None,
                     baseline: bool, seed: int, mode: str = "paper", planner: str = "receding"):
    """One simulation: a planner (``receding`` or ``paper``) with the gain ``gain``, or the
    baseline, against the target policy ``target``; returns ``(result, name of the gain used)``."""
    from synth.plan.planner import vantage_cells
    from synth.plan.simulate import simulate
    from synth.plan.targets import make_target_policy
    from synth.plan.views import ViewTable

    if not sol.realizable:
        raise SynthError("the spec is unrealizable from its initial state: nothing to simulate",
                         file=problem.spec.file)
    if not getattr(sol, "has_strategy", True):
        raise SynthError(f"the {problem.objective} objective with goals needs the explicit "
                         "solver's ranks to play, and this game is too large for it: simulate "
                         "G objectives without agent goals on games this large",
                         file=problem.spec.file)
    views = ViewTable(problem.grid, vantage_cells(problem.game, problem.grid),
                      problem.visibility)
    views.fill(progress=progress("visible sets"))
    policy = make_target_policy(target, sol, views)
    controller, gain_used = make_controller(problem, sol, planner=planner, gain=gain,
                                            baseline=baseline, mode=mode, views=views)
    fine = fine_run(problem, views.cells, seed=seed)
    res = simulate(problem.game, sol, problem.grid, steps, policy, controller,
                   K=problem.patrol_window, seed=seed, progress=progress("simulating"),
                   visibility=problem.visibility, views=views, fine=fine)
    return res, gain_used


def fine_run(problem, vantage: np.ndarray, seed: int = 0, fine_view: FineView | None = None
             ) -> FineRun | None:
    """The :class:`FineRun` of a simulation of ``problem`` (None for ``abstraction none``:
    the game is played on the map itself, the run is concrete)."""
    from synth.compile.problem import effective_speeds
    from synth.model.fine_view import FineView
    from synth.plan.fine_track import FineRun

    if problem.block is None:
        return None
    game = problem.game
    fv = fine_view or FineView(problem.grid, problem.arena, problem.visibility)
    va, vt = effective_speeds(problem)
    s = game.arena.block
    ks = [problem.k] if problem.objective in ("G", "G+GF") else []  # the G p_k conjunct
    return FineRun(fv, game, ks, game.units, s * va, s * vt, problem.agent_start_cell,
                   problem.target_start_mask, vantage, seed=seed)


def team_fine_run(problem, vantage: np.ndarray, seed: int = 0):
    """The :class:`~synth.plan.fine_track.TeamFineRun` of a team's patrol (None for
    ``abstraction none``: the game is played on the map itself, the run is concrete)."""
    from synth.compile.problem import effective_speed, spec_visibility
    from synth.model.fine_view import FineView
    from synth.plan.fine_track import TeamFineRun, TeamFineView

    if problem.block is None or problem.team is None:
        return None
    spec, grid, game = problem.spec, problem.grid, problem.game
    s = game.arena.block
    members = [FineView(grid, arena, spec_visibility(spec, grid, i))
               for i, arena in enumerate(problem.team.arenas)]
    reaches = [s * effective_speed(int(a.speed.value), grid.n_free, problem.block)  # type: ignore
               for a in spec.agents]
    vt = effective_speed(int(spec.target_speed.value), grid.n_free, problem.block)  # type: ignore
    starts = [a.start.single_cell() for a in spec.agents]
    ks = [problem.k] if problem.objective in ("G", "G+GF") else []
    return TeamFineRun(TeamFineView(members), game, ks, game.units, reaches, s * vt,
                       [(c.row, c.col) for c in starts], problem.target_start_mask,  # type: ignore
                       vantage, seed=seed)


def render_simulation(problem, res, out_dir: Path, name: str) -> dict:
    """The run's GIF and receding-gain plot under ``out_dir``."""
    from synth.model.gain import window_seen
    from synth.render import SensorOverlay, render_run

    cells = res.cells

    def seen_fn(hist):
        return window_seen(problem.grid.free, [tuple(cells[x]) for x in hist], None,
                           problem.visibility)

    if res.controller == "receding":  # one decision per step: draw the move it made
        res = dataclasses.replace(res, decisions=[
            (s, dataclasses.replace(d, path=d.path[:1])) for s, d in res.decisions])
    return render_run(problem.grid, res, out_dir, problem.patrol_window, seen_fn, name=name,
                      sensors=SensorOverlay.of(problem.grid.free, problem.visibility))


def run(args: argparse.Namespace) -> int:
    from synth.solve.backends import choose_backend, winning_region

    if args.decentralized:
        return _decentralized_run(args)
    problem = load(args)
    check_output(Path(args.out) if args.out else Path("out") / problem.name,
                 "--out" if args.out else "the output folder")
    if problem.team is not None:
        return _team_run(args, problem)
    defaults = problem.planner
    steps = args.steps or int(defaults.get("steps", 60))
    target = args.target or str(defaults.get("target", "random"))
    seed = args.seed if args.seed is not None else int(defaults.get("seed", 0))
    gain = args.gain or str(defaults.get("gain", "auto"))
    sol = winning_region(problem, choose_backend(problem), log=solve_log(problem)).solution
    res, gain_used = simulate_problem(problem, sol, steps=steps, target=target, gain=gain,
                                      baseline=args.baseline is not None, seed=seed,
                                      mode=args.mode, planner=args.planner)
    out = res.to_json()
    out.update(spec=args.spec, target=target, gain=gain_used or "none (baseline)",
               baseline=args.baseline, seed=seed, K=problem.patrol_window)
    dest = Path(args.out) if args.out else Path("out") / problem.name
    name = "baseline" if args.baseline else "run"
    with output_folder(dest, "--out" if args.out else "the output folder") as folder:
        if not args.no_pictures:
            files = render_simulation(problem, res, folder.path, name)
            out["files"] = {k: str(folder.final(v)) for k, v in files.items()}
        write_json(folder.path / f"{name}.json", out)
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{steps} steps, {out['planner']} planner, target {target}, gain {out['gain']}: "
              f"receding gain sum "
              f"{out['receding_gain_sum']:.3f} ({100 * out['receding_gain_mean']:.2f} % per "
              f"step), {out['decisions']} decisions (median {out['decision_seconds_median']:.3f}"
              f" s), guard violations {out['guard_violations']}")
        print(fine_summary(out["fine_map"]))
    fine_failed = res.fine is not None and not res.fine.held
    return EXIT_OK if res.guard_violations == 0 and not fine_failed else EXIT_CHECK_FAILED


def fine_summary(fine: dict) -> str:
    """One line on a run's fine-map tracking (:mod:`synth.plan.fine_track`)."""
    if fine["held"] is None:
        return f"on the fine map: not tracked ({fine['untracked']})"
    reqs = " & ".join(fine["requirement"]) or "no G p_k conjunct"
    head = (f"on the fine map: {reqs} held at all {fine['steps_tracked']} tracked steps"
            if fine["held"] else
            f"on the fine map: {fine['violations']} violations of {reqs} in "
            f"{fine['steps_tracked']} tracked steps ({'; '.join(fine['first_violations'])})")
    tail = f" (at most {fine['max_hidden_units']} units, {fine['max_hidden_cells']} cells " \
           "hidden)"
    if fine["untracked"]:
        tail += f"; tracking ended: {fine['untracked']}"
    return head + tail


def _team_run(args: argparse.Namespace, problem) -> int:
    """A team's patrol (:mod:`synth.plan.team_patrol`): the joint moves shielded by the team's
    W, against a random or an evasive target; ``team_run.json`` and its pictures."""
    from synth.model.gain import window_seen
    from synth.plan.team_patrol import TeamPatrol, patrol
    from synth.render import SensorOverlay, render_team_run
    from synth.solve.backends import choose_backend, winning_region

    spec = problem.spec
    for flag, default in (("planner", "receding"), ("mode", "paper")):
        if getattr(args, flag) != default:
            raise spec.error(f"--{flag} is for one agent: a team patrols with its own planner "
                             "(docs/teams.md)", spec.agents[1].pos)
    if args.baseline or args.gain not in (None, "auto", "exact"):
        raise spec.error("--baseline and --gain cnn/hybrid are for one agent: a team patrols "
                         "with the exact gain (docs/teams.md)", spec.agents[1].pos)
    defaults = problem.planner
    steps = args.steps or int(defaults.get("steps", 60))
    target = args.target or str(defaults.get("target", "random"))
    if target not in ("random", "evasive"):
        raise spec.error(f"a team patrols against a random or an evasive target, not "
                         f"{target!r} (docs/teams.md)", spec.agents[1].pos)
    seed = args.seed if args.seed is not None else int(defaults.get("seed", 0))
    res = winning_region(problem, choose_backend(problem), log=solve_log(problem), dense=False)
    if not res.realizable:
        raise SynthError("the team's spec is unrealizable from its initial state: nothing to "
                         "simulate", file=spec.file)
    tp = TeamPatrol(problem, res.region)
    run_ = patrol(problem, res.region, steps, target=target, seed=seed,
                  progress=progress("simulating"), team=tp,
                  fine=team_fine_run(problem, tp.views.cells, seed=seed))
    out = run_.to_json()
    out.update(spec=args.spec, seed=seed, K=problem.patrol_window, backend=res.backend)
    dest = Path(args.out) if args.out else Path("out") / problem.name
    with output_folder(dest, "--out" if args.out else "the output folder") as folder:
        if not args.no_pictures:
            cells = tp.views.cells

            def seen_fn(locs):
                return window_seen(problem.grid.free, [tuple(cells[x]) for x in locs], None,
                                   problem.visibility)

            files = render_team_run(problem.grid, cells, run_, folder.path,
                                    problem.patrol_window, seen_fn,
                                    sensors=SensorOverlay.of(problem.grid.free,
                                                             problem.visibility))
            out["files"] = {k: str(folder.final(v)) for k, v in files.items()}
        write_json(folder.path / "team_run.json", out)
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{steps} steps, team of {len(run_.names)} ({', '.join(run_.names)}), target "
              f"{target}: team receding gain sum {out['receding_gain_sum']:.3f} "
              f"({100 * out['receding_gain_mean']:.2f} % per step), decisions median "
              f"{out['decision_seconds_median']:.3f} s, guard violations "
              f"{out['guard_violations']}")
        print(fine_summary(out["fine_map"]))
    fine_failed = run_.fine is not None and not run_.fine.held
    return EXIT_OK if run_.guard_violations == 0 and not fine_failed else EXIT_CHECK_FAILED


def _decentralized_run(args: argparse.Namespace) -> int:
    """``--decentralized``: the local strategies at play (:mod:`synth.plan.local_patrol`);
    ``decentralized_run.json``; exit 1 when a check failed."""
    from synth.compile.problem import build_problem
    from synth.compile.spec import load_spec
    from synth.plan.local_patrol import play_decentralized
    from synth.solve.decentralized import solve_decentralized

    spec = load_spec(args.spec)
    check_decentralized_spec(spec)
    problem = build_problem(spec, log=None, command="simulate", joint=False)
    dest = Path(args.out) if args.out else Path("out") / problem.name
    check_output(dest, "--out" if args.out else "the output folder")
    solved = solve_decentralized(problem, joint=False)
    if solved["claim"] != "holds":
        raise SynthError("the composition theorem's claim does not hold for this team (a "
                         "premise fails or a local game is lost: synth solve --decentralized "
                         "says which): nothing to play", file=spec.file)
    defaults = problem.planner
    steps = args.steps or int(defaults.get("steps", 60))
    target = args.target or str(defaults.get("target", "random"))
    if target not in ("random", "evasive"):
        raise SynthError(f"a decentralized team plays a random or an evasive target, not "
                         f"{target!r}", file=spec.file)
    seed = args.seed if args.seed is not None else int(defaults.get("seed", 0))
    out = play_decentralized(problem, steps, target=target, seed=seed).to_json()
    out.update(spec=args.spec, seed=seed, K=problem.patrol_window)
    with output_folder(dest, "--out" if args.out else "the output folder") as folder:
        write_json(folder.path / "decentralized_run.json", out)
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{steps} steps, decentralized team of {len(out['agents'])}, target {target}: "
              f"the global claim {'held' if out['held'] else 'FAILED'} at every step "
              f"(at most {out['max_hidden_units']} hidden units; model violations "
              f"{out['model_violations']}, claim violations {out['claim_violations']})")
    return EXIT_OK if out["held"] else EXIT_CHECK_FAILED
