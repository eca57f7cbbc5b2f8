"""``synth main [--spec SPEC] [--map FILE]``: the main job of ``make synth``, end to end.

Compile, solve with every available backend and compare, R*, the abstraction check, the patrol
simulation against the surveillance-only baseline, pictures and a report under ``out/NAME/``.
"""

from __future__ import annotations

import argparse
import json
import time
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


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--spec", default="specs/case_study.surv", help="the spec (default: the case "
                                                                    "study)")
    p.add_argument("--map", metavar="FILE", help="use this map instead of the spec's")
    p.add_argument("--out", metavar="DIR", type=folder_path,
                   help="results folder (default out/NAME)")
    p.add_argument("--steps", type=STEPS, default=None, help="simulation steps (default: "
                                                                  "the spec's)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON line")


def run(args: argparse.Namespace) -> int:
    t_start = time.perf_counter()
    ns = argparse.Namespace(spec=args.spec, map=args.map)
    say(f"[1/6] building the game of {args.spec}" + (f" on {args.map}" if args.map else ""))
    problem = load(ns)
    name = problem.name if not args.map else f"{problem.name}_{Path(args.map).stem}"
    dest = Path(args.out) if args.out else Path("out") / name
    with output_folder(dest, "--out" if args.out else "the output folder") as out:
        return _job(args, problem, out, t_start)


def _job(args: argparse.Namespace, problem, out, t_start: float) -> int:
    """The stages, writing into ``out.path`` (moved to its destination at the end)."""
    from synth.check.agreement import solve_all
    from synth.check.policy import CheckOptions, check_problem
    from synth.cli.reach import reach_json
    from synth.cli.report import report_markdown
    from synth.cli.simulate import render_simulation, simulate_problem
    from synth.model.grid import atomic_write_bytes
    from synth.region.reach import maximal_reach_set
    from synth.region.winning import as_region
    from synth.render import render_map, render_reach, render_winning_region

    out_dir = out.path
    game = problem.game
    summary: dict = {"spec": args.spec, "map": str(problem.grid.source), "out": str(out.dest),
                     **_game_figures(problem), "objective": problem.objective, "k": problem.k,
                     "build_seconds": sum(problem.seconds.values())}

    say(f"[2/6] compiling to slugs formats ({game.n_states:,} states)")
    files, summary["compile"] = _compile(problem, out)

    say("[3/6] solving (explicit oracle and native solver, compared state by state, where "
        "the explicit solver fits)")
    results: dict = {}
    sol, backends = solve_all(problem, None, results=results)
    sections: list[str] = []
    if not sol.realizable:
        refined = _explain_and_refine(problem, out, summary, sections)
        if refined is not None:  # the rest of the job runs on the refined spec
            (out_dir / "original").mkdir()
            for key, path in files.items():  # the original's compiled files, kept apart
                files[key] = path.rename(out_dir / "original" / path.name)
            summary["compile"]["files"] = {k: str(out.final(v)) for k, v in files.items()}
            summary["original"] = {k: summary[k] for k in ("locations", "values", "states",
                                                            "block", "abstraction", "compile")}
            summary["original"].update(spec=summary["spec"], realizable=False,
                                       winning_states=sol.winning_states, solve=backends)
            problem, game = refined, refined.game
            summary.update(spec=summary["refinement"]["spec"], **_game_figures(problem))
            say(f"[2/6] compiling the refined spec ({game.n_states:,} states)")
            files, summary["compile"] = _compile(problem, out)
            say("[3/6] solving the refined spec")
            results = {}
            sol, backends = solve_all(problem, None, results=results)
    summary["solve"] = backends
    summary["realizable"] = bool(sol.realizable)
    summary["winning_states"] = sol.winning_states
    render_map(problem.grid, out_dir / "map.png")
    render_winning_region(game, sol.winning, out_dir / "winning_region.png",
                          title=f"W of {problem.objective} p_{problem.k}: "
                                f"{sol.winning_states:,} states")

    say("[4/6] maximal reach set R* from the initial state")
    a0, v0 = game.initial_states()[0]
    R = maximal_reach_set(game, sol.winning, a0, v0)
    reach = reach_json(problem, R, a0, v0, as_region(sol.winning).contains(a0, v0))
    write_json(out_dir / "reach.json", reach)
    render_reach(game, R, a0, v0, out_dir / "reach.png")
    summary["reach"] = {"size": len(R.cells), "depth": R.depth}

    say("[5/6] checking the abstraction against the concrete game")
    chk = check_problem(problem, CheckOptions(plays=6, steps=60),
                        solved=(sol, backends, results),
                        log=say, progress=progress("concrete plays"), certificate_dir=out_dir)
    if chk["certificate"]:
        chk["certificate"] = str(out.final(Path(chk["certificate"])))
    write_json(out_dir / "check.json", chk)
    summary["check"] = {k: chk[k] for k in ("sound", "verdict", "violations", "conservatism",
                                            "backends_agree", "seconds", "claims")}
    summary["provenance"] = chk["provenance"]

    runs = {}
    if sol.realizable:
        say("[6/6] simulating patrol + surveillance and surveillance only")
        d = problem.planner
        steps = args.steps or int(d.get("steps", 60))
        for label, baseline in (("run", False), ("baseline", True)):
            res, gain_used = simulate_problem(
                problem, sol, steps=steps, target=str(d.get("target", "random")),
                gain=str(d.get("gain", "auto")), baseline=baseline, seed=int(d.get("seed", 0)))
            m = res.to_json()
            m["gain"] = gain_used or "none (baseline)"
            m["files"] = {k: str(out.final(v)) for k, v in
                          render_simulation(problem, res, out_dir, label).items()}
            write_json(out_dir / f"{label}.json", m)
            runs[label] = m
    else:
        say("[6/6] unrealizable: from the initial state the target can defeat the objective "
            "(report.md); no simulation")
    summary["simulation"] = runs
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
    return {"locations": game.n, "values": game.n_values, "states": game.n_states,
            "block": problem.block, "abstraction": problem.abstraction}


def _compile(problem, out) -> tuple[dict, dict]:
    """The problem's slugs files written into the job's folder, and the summary's entry."""
    from synth.compile import compile_problem

    t0 = time.perf_counter()
    files = compile_problem(problem).write(out.path)
    return files, {"seconds": time.perf_counter() - t0,
                   "files": {k: str(out.final(v)) for k, v in files.items()},
                   "bytes": {k: v.stat().st_size for k, v in files.items()}}


def _explain_and_refine(problem, out, summary: dict, sections: list[str]):
    """An unrealizable spec: explain it (``synth explain``) and refine its abstraction
    (``synth refine``), both into the job's folder, their JSON under ``explanation`` and
    ``refinement`` and their report sections in ``sections``.  Returns the refined problem when
    the refinement made the spec realizable (it was read back from the refined spec it wrote),
    else None."""
    from synth.errors import SynthError
    from synth.explain import explain
    from synth.refine.run import run as refine_run

    say("[3/6] unrealizable: explaining why from the target's counter-strategy")
    ex = explain(problem, out.path, log=say)
    summary["explanation"] = ex.to_json(out.final)
    sections.append(ex.markdown())
    say("[3/6] refining the abstraction until its verdict is proved (CEGAR: must and may games)")
    try:
        res = refine_run(problem, out.path, log=say, final_dir=out.dest)
    except SynthError as exc:  # e.g. the forbidden collision rule: said, not fatal
        summary["refinement"] = {"realizable": None, "skipped": exc.message}
        sections.append(f"## Refinement (CEGAR)\n\nNot run: {exc.message}.\n")
        return None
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
        return None
    return res.problem if res.realizable else None
