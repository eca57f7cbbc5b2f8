"""``synth main [--spec SPEC] [--map FILE]``: the main job of ``make synth``, end to end.

A pipeline of stages, each taking and returning a typed artifact: the problem (built), its
compiled slugs files (:class:`Compiled`), W solved by every available backend and compared
(:class:`Solved`), R* from the initial state, the claims of the check with the certificates
(:class:`Checked`), the patrol and the baseline simulated and tracked on the fine map
(:class:`Runs`); pictures and a report under ``out/NAME/``.  Each game is solved once and its
solution handed on.  The compile, check and simulation stages are stored by content
(:mod:`synth.cli.stage_store`: the inputs' digests, the code's, the solver's and the stage's
options), so a rerun on the same inputs is served from the store and says so; ``--no-cache``
recomputes.  ``--check quick`` skips the concrete game (the soundness claim sampled by concrete
plays instead of certified).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from synth.cli.common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    STEPS,
    folder_path,
    load,
    output_folder,
    progress,
    say,
    write_json,
)

NAME = "main"
HELP = "the main job: a spec end to end, results under out/NAME/"
CHECK_MODES = ("full", "quick")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--spec", default="specs/case_study.surv", help="the spec (default: the case "
                                                                    "study)")
    p.add_argument("--map", metavar="FILE", help="use this map instead of the spec's")
    p.add_argument("--out", metavar="DIR", type=folder_path,
                   help="results folder (default out/NAME)")
    p.add_argument("--steps", type=STEPS, default=None, help="simulation steps (default: "
                                                                  "the spec's)")
    p.add_argument("--check", choices=CHECK_MODES, default="full",
                   help="full: the abstraction certified on the concrete game (default); quick: "
                        "the rules and the solvers' certificates, the soundness claim sampled "
                        "by concrete plays (not proved)")
    p.add_argument("--no-cache", action="store_true",
                   help="recompute every stage instead of serving stored results")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON line")


# the artifacts ----------------------------------------------------------------------------
@dataclass
class Keys:
    """What a stage's key is made of (:func:`synth.cli.stage_store.stage_key`)."""

    inputs: dict
    code: str  # the sources' digest, library versions, the gain weights' digest (JSON)
    solver: str | None
    use_store: bool

    def of(self, stage: str, **options: object) -> str:
        from synth.cli.stage_store import stage_key

        return stage_key(stage, self.inputs, self.code, self.solver, **options)


@dataclass
class Compiled:
    """The problem's slugs files in the job's folder and the summary's entry."""

    files: dict[str, Path]
    record: dict


@dataclass
class Solved:
    """W by every backend: the solution the later stages use, the per-backend report, and the
    slugs backends' results (for the native W's certificate)."""

    solution: object
    backends: dict
    results: dict = field(default_factory=dict)

    @property
    def as_tuple(self) -> tuple:
        return self.solution, self.backends, self.results


@dataclass
class Checked:
    """The check's report (check.json), and how it was obtained."""

    report: dict
    cache: dict


@dataclass
class Runs:
    """The run and the baseline (run.json, baseline.json), and how they were obtained."""

    runs: dict[str, dict]
    cache: dict


def run(args: argparse.Namespace) -> int:
    t_start = time.perf_counter()
    ns = argparse.Namespace(spec=args.spec, map=args.map, command="main")
    say(f"[1/6] building the game of {args.spec}" + (f" on {args.map}" if args.map else ""))
    problem = load(ns)
    name = problem.name if not args.map else f"{problem.name}_{Path(args.map).stem}"
    dest = Path(args.out) if args.out else Path("out") / name
    with output_folder(dest, "--out" if args.out else "the output folder") as out:
        return _job(args, problem, out, t_start)


def _keys(problem, use_store: bool) -> Keys:
    """The parts of every stage key: the inputs' digests, the code (the toolkit's sources, the
    versions of the libraries the results rest on, the gain model's shipped weights) and the
    native solver binary."""
    from synth.check.provenance import PACKAGE_ROOT, file_digest, inputs, libraries, source_digest
    from synth.solve.slugs_backend import NATIVE_BINARY

    weights = PACKAGE_ROOT.parent / "gain_model" / "weights" / "gain_unet.pt"
    code = json.dumps({"sources": source_digest(), "libraries": libraries(),
                       "gain_weights": file_digest(weights)}, sort_keys=True)
    return Keys(inputs(problem), code, file_digest(NATIVE_BINARY), use_store)


def _job(args: argparse.Namespace, problem, out, t_start: float) -> int:
    """The stages, writing into ``out.path`` (moved to its destination at the end)."""
    from synth.cli.report import report_markdown
    from synth.model.grid import atomic_write_bytes
    from synth.render import render_map, render_team_winning_region, render_winning_region

    out_dir = out.path
    use_store = not args.no_cache
    keys = _keys(problem, use_store)
    game = problem.game
    summary: dict = {"spec": args.spec, "map": str(problem.grid.source), "out": str(out.dest),
                     **_game_figures(problem), "objective": problem.objective, "k": problem.k,
                     "build_seconds": sum(problem.seconds.values()), "check_mode": args.check}
    cache: dict = {}

    say(f"[2/6] compiling to slugs formats ({game.n_states:,} states)")
    compiled = compile_stage(problem, out, keys)
    summary["compile"], cache["compile"] = compiled.record, compiled.record.pop("cache")

    say("[3/6] solving (explicit oracle and native solver, compared state by state, where "
        "the explicit solver fits)")
    solved = solve_stage(problem)
    sections: list[str] = []
    if not solved.solution.realizable and problem.team is not None:
        sections.append("## A team's unrealizable spec\n\n`synth explain` and `synth refine` "
                        "do not handle a team yet (docs/teams.md): the job ends after the "
                        "check.\n")
    elif not solved.solution.realizable:
        refined, refined_solution = _explain_and_refine(problem, solved, out, summary, sections)
        if refined is not None:  # the rest of the job runs on the refined spec
            (out_dir / "original").mkdir()
            for key, path in compiled.files.items():  # the original's compiled files, apart
                compiled.files[key] = path.rename(out_dir / "original" / path.name)
            summary["compile"]["files"] = {k: str(out.final(v))
                                           for k, v in compiled.files.items()}
            summary["original"] = {k: summary[k] for k in ("locations", "values", "states",
                                                            "block", "abstraction", "compile")}
            summary["original"].update(spec=summary["spec"], realizable=False,
                                       winning_states=solved.solution.winning_states,
                                       solve=solved.backends)
            problem, game = refined, refined.game
            keys = _keys(problem, use_store)
            summary.update(spec=summary["refinement"]["spec"], **_game_figures(problem))
            say(f"[2/6] compiling the refined spec ({game.n_states:,} states)")
            compiled = compile_stage(problem, out, keys)
            summary["compile"], cache["compile"] = compiled.record, compiled.record.pop("cache")
            say("[3/6] solving the refined spec (the native solver beside the loop's W)")
            solved = solve_stage(problem, explicit=refined_solution)
    sol = solved.solution
    summary["solve"] = solved.backends
    summary["realizable"] = bool(sol.realizable)
    summary["winning_states"] = sol.winning_states
    render_map(problem.grid, out_dir / "map.png", visibility=problem.visibility)
    title = f"W of {problem.objective} p_{problem.k}: {sol.winning_states:,} states"
    if problem.team is None:
        render_winning_region(game, sol.winning, out_dir / "winning_region.png", title=title)
    elif game.n_states <= TEAM_PICTURE_STATES:
        render_team_winning_region(game, sol.winning, out_dir / "winning_region.png",
                                   title=title)
    else:  # a team's W over every joint position: too many rows to draw
        summary["winning_region_picture"] = (f"not drawn: {game.n_states:,} joint states, "
                                             f"over {TEAM_PICTURE_STATES:,}")

    if problem.team is not None:
        say("[4/6] R* is the single agent's (paper V-B): not computed for a team")
        summary["reach"] = {"size": None, "depth": None,
                            "note": "R* is not computed for a team (docs/teams.md)"}
    else:
        say("[4/6] maximal reach set R* from the initial state")
        summary["reach"] = reach_stage(problem, sol, out_dir)

    say(f"[5/6] checking the abstraction against the concrete game ({args.check})")
    checked = check_stage(problem, solved, out, keys, args.check)
    chk, cache["check"] = checked.report, checked.cache
    summary["check"] = {k: chk[k] for k in ("sound", "verdict", "violations", "conservatism",
                                            "backends_agree", "seconds", "claims")}
    summary["provenance"] = chk["provenance"]

    runs: dict = {}
    if sol.realizable and problem.team is not None:
        say("[6/6] simulating the team's patrol (joint moves inside the team's W)")
        steps = args.steps or int(problem.planner.get("steps", 60))
        runs = {"team": team_simulate_stage(problem, sol, out, steps)}
    elif sol.realizable:
        say("[6/6] simulating patrol + surveillance and surveillance only, each run tracked "
            "on the fine map")
        steps = args.steps or int(problem.planner.get("steps", 60))
        simulated = simulate_stage(problem, sol, out, keys, steps)
        runs, cache["simulation"] = simulated.runs, simulated.cache
    else:
        say("[6/6] unrealizable: from the initial state the target can defeat the objective "
            "(report.md); no simulation")
    summary["simulation"] = runs
    summary["cache"] = cache
    summary["seconds"] = time.perf_counter() - t_start
    write_json(out_dir / "summary.json", summary)
    report = report_markdown(summary, sections)
    atomic_write_bytes(out_dir / "report.md", report.encode())
    if args.json:
        print(json.dumps(summary))
    else:
        print(report)
    failed = (chk["sound"] is False) or (chk["backends_agree"] is False) or any(
        r["guard_violations"] or r["fine_map"]["held"] is False for r in runs.values())
    return EXIT_CHECK_FAILED if failed else EXIT_OK


def _game_figures(problem) -> dict:
    """The summary's description of the game the job runs on."""
    game = problem.game
    sensors = problem.visibility.sensors
    return {"locations": game.n, "values": game.n_values, "states": game.n_states,
            "block": problem.block, "abstraction": problem.abstraction,
            "agents": list(problem.team.names) if problem.team is not None else ["agent"],
            "cameras": [list(c.cell) for c in sensors.cameras] if sensors else [],
            "alarm_cells": len(sensors.alarms) if sensors else 0}


# the stages -------------------------------------------------------------------------------
def _computed() -> dict:
    return {"served_from_cache": False}


def compile_stage(problem, out, keys: Keys) -> Compiled:
    """The problem's slugs files written into the job's folder (or served from the store)."""
    from synth.cli import stage_store
    from synth.compile import compile_problem
    from synth.compile.compiler import remember_slugsin

    key = keys.of("compile", name=problem.name)
    entry = stage_store.load("compile", key) if keys.use_store else None
    t0 = time.perf_counter()
    if entry is not None:
        entry.copy_into(out.path)
        files = {k: out.path / rel for k, rel in entry.result["files"].items()}
        remember_slugsin(problem, files["slugsin"].read_text())
        how = entry.served()
    else:
        compiled = compile_problem(problem)
        files = compiled.write(out.path)
        remember_slugsin(problem, compiled.slugsin)  # the solve stage then compiles nothing
        how = _computed()
    seconds = time.perf_counter() - t0
    if entry is None and keys.use_store:
        stage_store.store("compile", key, out.path, list(files.values()),
                          {"files": {k: v.relative_to(out.path).as_posix()
                                     for k, v in files.items()}}, seconds)
    return Compiled(files, {"seconds": seconds,
                            "files": {k: str(out.final(v)) for k, v in files.items()},
                            "bytes": {k: v.stat().st_size for k, v in files.items()},
                            "cache": how})


def solve_stage(problem, explicit=None) -> Solved:
    """W by the explicit oracle and the native solver, compared state by state where the
    explicit solver fits (:func:`synth.check.agreement.solve_all`); solved once per game
    (``explicit``: the explicit solution an earlier stage computed, reused)."""
    from synth.check.agreement import solve_all

    results: dict = {}
    sol, backends = solve_all(problem, None, results=results, explicit=explicit)
    return Solved(sol, backends, results)


def reach_stage(problem, sol, out_dir: Path) -> dict:
    """R* from the initial state: reach.json and reach.png; the summary's entry."""
    from synth.cli.reach import reach_json
    from synth.region.reach import maximal_reach_set
    from synth.region.winning import as_region
    from synth.render import render_reach

    game = problem.game
    a0, v0 = game.initial_states()[0]
    R = maximal_reach_set(game, sol.winning, a0, v0)
    write_json(out_dir / "reach.json",
               reach_json(problem, R, a0, v0, as_region(sol.winning).contains(a0, v0)))
    render_reach(game, R, a0, v0, out_dir / "reach.png")
    return {"size": len(R.cells), "depth": R.depth}


def check_options(mode: str):
    """The check of ``synth main --check MODE``."""
    from synth.check.policy import CheckOptions

    if mode == "quick":
        return CheckOptions(full="no", certificate=False, plays=6, steps=60)
    return CheckOptions(plays=6, steps=60)


def check_stage(problem, solved: Solved, out, keys: Keys, mode: str) -> Checked:
    """Every claim of the problem (:func:`synth.check.policy.check_problem`) with its
    certificates saved under ``certificate/``, written to check.json (or served from the
    store, with the provenance of this run)."""
    from synth.check.policy import check_problem
    from synth.check.provenance import provenance
    from synth.cli import stage_store

    opts = check_options(mode)
    key = keys.of("check", mode=mode, options=repr(opts))
    entry = stage_store.load("check", key) if keys.use_store else None
    if entry is not None:
        entry.copy_into(out.path)
        chk = dict(entry.result)
        chk["provenance"] = provenance(problem)
        how = entry.served()
    else:
        t0 = time.perf_counter()
        chk = check_problem(problem, opts, solved=solved.as_tuple, log=say,
                            progress=progress("concrete plays"), certificate_dir=out.path)
        how = _computed()
        if keys.use_store:
            saved = sorted(p for p in (out.path / "certificate").rglob("*") if p.is_file()) \
                if chk["certificate"] else []
            stage_store.store("check", key, out.path, saved,
                              {**chk, "certificate": bool(chk["certificate"])},
                              time.perf_counter() - t0)
    chk["certificate"] = (str(out.final(out.path / "certificate")) if chk["certificate"]
                          else None)
    chk["cache"] = how
    write_json(out.path / "check.json", chk)
    return Checked(chk, how)




def simulate_stage(problem, sol, out, keys: Keys, steps: int) -> Runs:
    """The patrol and the surveillance-only baseline, each tracked on the fine map, with their
    pictures (or served from the store)."""
    from synth.cli import stage_store
    from synth.cli.simulate import render_simulation, simulate_problem

    d = problem.planner
    target, gain, seed = str(d.get("target", "random")), str(d.get("gain", "auto")), \
        int(d.get("seed", 0))
    key = keys.of("simulate", steps=steps, target=target, gain=gain, seed=seed)
    entry = stage_store.load("simulate", key) if keys.use_store else None
    if entry is not None:
        entry.copy_into(out.path)
        runs, how = entry.result["runs"], entry.served()
    else:
        t0 = time.perf_counter()
        runs, written = {}, []
        for label, baseline in (("run", False), ("baseline", True)):
            res, gain_used = simulate_problem(problem, sol, steps=steps, target=target,
                                              gain=gain, baseline=baseline, seed=seed)
            m = res.to_json()
            m["gain"] = gain_used or "none (baseline)"
            files = render_simulation(problem, res, out.path, label)
            m["files"] = {k: v.relative_to(out.path).as_posix() for k, v in files.items()}
            write_json(out.path / f"{label}.json", m)
            written += [out.path / f"{label}.json", *files.values()]
            runs[label] = m
        if keys.use_store:
            stage_store.store("simulate", key, out.path, written, {"runs": runs},
                              time.perf_counter() - t0)
        how = _computed()
    for m in runs.values():  # the summary names the pictures where they end up
        m["files"] = {k: str(out.final(out.path / rel)) for k, rel in m["files"].items()}
    return Runs(runs, how)


#: a team's winning-region picture is drawn up to these joint states (one column of W each)
TEAM_PICTURE_STATES = 20_000_000


def team_simulate_stage(problem, sol, out, steps: int) -> dict:
    """A team's patrol (:mod:`synth.plan.team_patrol`) against the spec's target (random or
    evasive; another policy is played as random), with its pictures; not stored."""
    from synth.cli.simulate import team_fine_run
    from synth.model.gain import window_seen
    from synth.plan.team_patrol import TeamPatrol, patrol
    from synth.render import SensorOverlay, render_team_run

    d = problem.planner
    target = str(d.get("target", "random"))
    target = target if target in ("random", "evasive") else "random"
    tp = TeamPatrol(problem, sol.winning)
    seed = int(d.get("seed", 0))
    run = patrol(problem, sol.winning, steps, target=target, seed=seed,
                 progress=progress("team patrol"), team=tp,
                 fine=team_fine_run(problem, tp.views.cells, seed=seed))
    m = run.to_json()
    cells = tp.views.cells

    def seen_fn(locs):
        return window_seen(problem.grid.free, [tuple(cells[x]) for x in locs], None,
                           problem.visibility)

    files = render_team_run(problem.grid, cells, run, out.path, problem.patrol_window, seen_fn,
                            name="team", sensors=SensorOverlay.of(problem.grid.free,
                                                                  problem.visibility))
    m.update(gain="exact (team)", files={k: str(out.final(v)) for k, v in files.items()})
    write_json(out.path / "team.json", m)
    return m


def _explain_and_refine(problem, solved: Solved, out, summary: dict, sections: list[str]):
    """An unrealizable spec: explain it (``synth explain``, on the solution the job has) and
    refine its abstraction (``synth refine``), both into the job's folder, their JSON under
    ``explanation`` and ``refinement`` and their report sections in ``sections``.  Returns the
    refined problem when the refinement made the spec realizable (it was read back from the
    refined spec it wrote), else None."""
    from synth.errors import SynthError
    from synth.explain import explain
    from synth.refine.run import run as refine_run

    say("[3/6] unrealizable: explaining why from the target's counter-strategy")
    ex = explain(problem, out.path, log=say, solution=solved.solution)
    summary["explanation"] = ex.to_json(out.final)
    sections.append(ex.markdown())
    say("[3/6] refining the abstraction until its verdict is proved (CEGAR: must and may games)")
    try:
        res = refine_run(problem, out.path, log=say, final_dir=out.dest)
    except SynthError as exc:  # e.g. the forbidden collision rule: said, not fatal
        summary["refinement"] = {"realizable": None, "skipped": exc.message}
        sections.append(f"## Refinement (CEGAR)\n\nNot run: {exc.message}.\n")
        return None, None
    summary["refinement"] = res.to_json()
    sections.append(res.markdown())
    if res.decided_by_concrete:
        say(f"[3/6] refinement ending: {res.ending} (the loop stopped: "
            f"{res.refinement.stopped}; decided by the concrete game: {res.proved_by})")
    else:
        say(f"[3/6] refinement ending: {res.ending}"
            + {"realizable": " (proved by the must game; the job goes on with the refined "
                             "spec)",
               "unrealizable": " (proved by the may game; counter-play on the fine map: "
                               f"{res.counterplay_path})",
               "limit": f" (no verdict: {res.refinement.stopped})"}[res.ending])
    if res.realizable and res.decided_by_concrete:
        say("[3/6] the concrete game is realizable (its W certified); the job goes on with the "
            "original spec's abstraction, which does not prove it")
        return None, None
    if not res.realizable:
        return None, None
    from synth.solve.explicit import Solution

    loop_solution = res.refinement.solution  # the explicit one, unless the round was native
    return res.problem, loop_solution if isinstance(loop_solution, Solution) else None
