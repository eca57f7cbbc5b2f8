"""The composing subcommands of the CLI: ``reach``, ``check``, ``simulate`` and ``main``.

They are registered in :data:`synth.cli.COMMANDS` when :mod:`synth.cli` imports this module.
``main`` is what ``make synth`` runs: the spec end to end (compile, solve with every available
backend and compare, R*, the abstraction check, the patrol simulation against the surveillance-only
baseline, pictures and a report under ``out/NAME/``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from synth.cli import EXIT_CHECK_FAILED, EXIT_OK, command
from synth.errors import SynthError
from synth.model.grid import atomic_write_bytes

FULL_CHECK_LIMIT = 2500  # fine free cells up to which the concrete game is solved explicitly


# shared helpers --------------------------------------------------------------------------------
def progress(label: str):
    """A one-line progress printer on stderr (``label i/n``), silent when not a terminal."""
    t0 = time.perf_counter()
    tty = sys.stderr.isatty()

    def tick(i: int, n: int) -> None:
        if tty:
            end = "\n" if i >= n else ""
            sys.stderr.write(f"\r  {label} {i}/{n} ({time.perf_counter() - t0:.1f} s)" + end)
            sys.stderr.flush()

    return tick


def say(msg: str) -> None:
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()


def add_spec_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC", help="a .surv spec file")
    p.add_argument("--map", metavar="FILE", help="use this map instead of the spec's")
    p.add_argument("--json", action="store_true", help="print the result as one JSON line")


def load(args: argparse.Namespace):
    from synth.compile.problem import build_problem
    from synth.compile.spec import Value, load_spec

    spec = load_spec(args.spec)
    if getattr(args, "map", None):
        path = Path(args.map).resolve()
        spec = dataclasses.replace(spec, map_path=Value(str(path), spec.map_path.pos))
    return build_problem(spec)


def write_json(path: Path, obj: dict) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=1) + "\n").encode())


def parse_cell(text: str, flag: str) -> tuple[int, int]:
    try:
        r, c = (int(x) for x in text.replace("(", "").replace(")", "").split(","))
    except ValueError:
        raise SynthError(f"{flag}: expected ROW,COL, got {text!r}") from None
    return r, c


def location_of_cell(problem, cell: tuple[int, int], flag: str) -> int:
    r, c = cell
    grid = problem.grid
    if not grid.in_bounds(r, c):
        raise SynthError(f"{flag}: ({r}, {c}) is outside the {grid.height}x{grid.width} map")
    if not grid.free[r, c]:
        raise SynthError(f"{flag}: ({r}, {c}) is an obstacle")
    b = problem.block or 1
    loc = problem.arena.location_of(r // b, c // b)
    if loc < 0:
        raise SynthError(f"{flag}: ({r}, {c}) is not in any location of the game")
    return loc


def solve_all(problem, backend: str | None) -> tuple[object, dict]:
    """The explicit solution (always: the oracle) and, if available, the native/upstream W
    decoded and compared.  Returns (solution, report)."""
    from synth.solve.slugs_backend import NATIVE_BINARY

    sol = problem.solve_explicit()
    report: dict = {"explicit": {"realizable": bool(sol.realizable),
                                 "winning_states": sol.winning_states,
                                 "seconds": sol.seconds}}
    wanted = [backend] if backend and backend != "explicit" else []
    if backend is None and NATIVE_BINARY.exists():
        wanted = ["native"]
    for b in wanted:
        W, info = slugs_winning(problem, b)
        agree = bool(np.array_equal(W, sol.winning))
        report[b] = {**info, "agrees_with_explicit": agree}
        if not agree:
            report[b]["disagreeing_states"] = int((W != sol.winning).sum())
    return sol, report


def slugs_winning(problem, backend: str, slugs_path: str | None = None) -> tuple[np.ndarray, dict]:
    """Compile, run a slugs binary, decode W, and return W & S on the IR's states."""
    import tempfile

    from synth.compile import compile_problem
    from synth.errors import SolverError
    from synth.region.winning import decode_winning
    from synth.solve.slugs_backend import SlugsError, solve_slugsin

    compiled = compile_problem(problem, structured=False)
    with tempfile.TemporaryDirectory(prefix="synth-") as tmp:
        path = Path(tmp) / f"{problem.name}.slugsin"
        path.write_text(compiled.slugsin)
        try:
            res = solve_slugsin(path, backend=backend, slugs_path=slugs_path)
        except SlugsError as exc:
            raise SolverError(str(exc), file=problem.spec.file) from None
    enc = compiled.encoding
    t0 = time.perf_counter()
    W = decode_winning(res.bdd, res.winning, enc.agent.bits(), enc.target.bits(), enc.n,
                       enc.n_values)
    decode_s = time.perf_counter() - t0
    S = problem.safety()
    if S is not None:
        W &= S
    return W, {"realizable": bool(res.realizable), "winning_states": int(W.sum()),
               "seconds": float(res.seconds), "decode_seconds": decode_s}


def gain_function(kind: str, vantage_area: int):
    """exact | cnn | hybrid | auto.  ``hybrid``: the CNN proposes vantage points among the
    candidates (R*), the exact gain at those few cells decides (``GainModel.refined``).  ``auto``:
    the exact gain up to 256^2 cells, above that the hybrid when weights exist, else exact."""
    from synth.model.gain import exact_gain

    def exact(free, seen, cand):
        return exact_gain(free, seen, cand)

    if kind == "exact" or (kind == "auto" and vantage_area <= 256 * 256):
        return exact, "exact"
    from gain_model import GainModel

    model = GainModel.load()
    if model.backend != "cnn":
        return exact, "exact (no CNN weights)"

    def cnn(free, seen, cand):
        return model.predict(free, seen)

    def hybrid(free, seen, cand):
        return model.refined(free, seen, cand)

    return (cnn, "cnn") if kind == "cnn" else (hybrid, "hybrid")


# reach -----------------------------------------------------------------------------------------
def _reach_args(p: argparse.ArgumentParser) -> None:
    add_spec_args(p)
    p.add_argument("--agent", metavar="R,C", help="the agent's map cell (default: spec start)")
    p.add_argument("--target", metavar="R,C",
                   help="the target's map cell, known to the agent (default: spec start)")
    p.add_argument("--mode", choices=("paper", "path"), default="paper",
                   help="R* reading: the paper's (default) or the tighter per-path version")
    p.add_argument("--backend", choices=("explicit", "native", "slugs"), default="explicit")
    p.add_argument("-o", "--out", metavar="DIR", help="write reach.json and reach.png here")


@command("reach", "the maximal reach set R* and its witness paths from a state", _reach_args)
def run_reach(args: argparse.Namespace) -> int:
    from synth.region.reach import maximal_reach_set

    t0 = time.perf_counter()
    problem = load(args)
    game = problem.game
    if args.backend == "explicit":
        W = problem.solve_explicit().winning
    else:
        W, _ = slugs_winning(problem, args.backend)
    if args.agent:
        agent = location_of_cell(problem, parse_cell(args.agent, "--agent"), "--agent")
    else:
        agent = game.init_agent
    if args.target:
        value = location_of_cell(problem, parse_cell(args.target, "--target"), "--target")
    else:
        value = int(game.init_values[0])
    t1 = time.perf_counter()
    R = maximal_reach_set(game, W, agent, value, mode=args.mode)
    reach_s = time.perf_counter() - t1
    out = reach_json(problem, R, agent, value, bool(W[agent, value]))
    out.update(seconds=time.perf_counter() - t0, reach_seconds=reach_s, mode=args.mode,
               backend=args.backend)
    if args.out:
        from synth.render import render_reach

        d = Path(args.out)
        write_json(d / "reach.json", out)
        render_reach(game, R, agent, value, d / "reach.png")
    if args.json:
        print(json.dumps(out))
    else:
        print(f"R* from agent {problem.describe_location(agent)} with "
              f"{game.describe_value(value)}: {len(R.cells)} locations in {R.depth} layers "
              f"({'winning' if out['winning'] else 'NOT winning'} state)")
        for cell, path in list(out["paths"].items())[:10]:
            print(f"  {cell}: {path}")
        if len(out["paths"]) > 10:
            print(f"  ... {len(out['paths']) - 10} more (use --json)")
    return EXIT_OK


def reach_json(problem, R, agent: int, value: int, winning: bool) -> dict:
    from synth.plan.planner import vantage_cells

    cells = vantage_cells(problem.game, problem.grid)
    coords = problem.arena.coords
    paths = {}
    for j, layer in enumerate(R.layers, start=1):
        for loc in layer.tolist():
            key = ",".join(map(str, cells[loc]))
            if key not in paths:
                paths[key] = [cells[x].tolist() for x in R.path_to(loc, layer=j)]
    return {
        "reach_set": [cells[x].tolist() for x in R.cells],
        "reach_locations": [coords[x].tolist() for x in R.cells],
        "paths": paths,
        "layers": [len(layer) for layer in R.layers],
        "depth": R.depth,
        "agent": cells[agent].tolist(),
        "knowledge": problem.game.describe_value(value),
        "winning": winning,
    }


# check -----------------------------------------------------------------------------------------
def _check_args(p: argparse.ArgumentParser) -> None:
    add_spec_args(p)
    p.add_argument("--plays", type=int, default=8, help="concrete plays (large maps)")
    p.add_argument("--steps", type=int, default=60, help="steps per concrete play")
    p.add_argument("--full", choices=("auto", "yes", "no"), default="auto",
                   help=f"solve the concrete game explicitly (auto: up to {FULL_CHECK_LIMIT} "
                        "fine free cells)")
    p.add_argument("--backend", choices=("native", "slugs"), default=None,
                   help="compare this backend with the explicit solver (default: native if "
                        "built)")
    p.add_argument("--seed", type=int, default=0)


def check_problem(problem, full: str = "auto", plays: int = 8, steps: int = 60, seed: int = 0,
                  backend: str | None = None, solved: tuple | None = None) -> dict:
    """Backend agreement and abstraction soundness; ``solved`` reuses a :func:`solve_all`."""
    from synth.region.concrete_play import concrete_plays
    from synth.region.soundness import check_soundness

    t0 = time.perf_counter()
    sol, backends = solved if solved is not None else solve_all(problem, backend)
    agree = all(v.get("agrees_with_explicit", True) for v in backends.values())
    out: dict = {"backends": backends, "backends_agree": agree}
    violations = 0
    conservatism = None
    if problem.block is not None:
        b = problem.block
        va, vt = int(problem.spec.agent_speed.value), int(problem.spec.target_speed.value)
        do_full = full == "yes" or (full == "auto" and problem.grid.n_free <= FULL_CHECK_LIMIT)
        if do_full and problem.game.collision == "allowed":
            rep = check_soundness(problem.grid, b, va, vt, problem.k,
                                  agent_start=problem.game.init_agent,
                                  target_start=problem.game.target_start,
                                  regions=problem.game.regions, visibility=problem.visibility)
            out["concrete_game"] = rep.to_json()
            violations += rep.violations
            conservatism = rep.conservatism
        if sol.realizable and problem.objective == "G" and not problem.goals:
            rep2 = concrete_plays(problem.grid, problem.game, sol, va, vt, problem.k,
                                  problem.visibility, plays=plays, steps=steps, seed=seed,
                                  target_start=problem.target_start_mask,
                                  progress=progress("concrete plays"))
            out["concrete_plays"] = rep2.to_json()
            violations += rep2.violations
    else:
        out["abstraction"] = "none (the game is played on the map itself)"
    out.update(sound=violations == 0, violations=violations, conservatism=conservatism,
               seconds=time.perf_counter() - t0)
    return out


@command("check", "soundness of the abstraction and agreement of the backends", _check_args)
def run_check(args: argparse.Namespace) -> int:
    problem = load(args)
    out = check_problem(problem, args.full, args.plays, args.steps, args.seed, args.backend)
    ok = out["sound"] and out["backends_agree"]
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{args.spec}: {'OK' if ok else 'FAILED'}: abstraction "
              f"{'sound' if out['sound'] else 'UNSOUND'} ({out['violations']} violations), "
              f"backends {'agree' if out['backends_agree'] else 'DISAGREE'} "
              f"({', '.join(out['backends'])}); {out['seconds']:.1f} s")
        if out["conservatism"] is not None:
            print(f"  conservatism: {out['conservatism']:.3f} of the concrete winning states "
                  "are not certified by the abstraction")
        if "concrete_plays" in out:
            cp = out["concrete_plays"]
            print(f"  concrete plays: {cp['plays']} plays, {cp['steps']} steps, "
                  f"{cp['violations']} violations")
    return EXIT_OK if ok else EXIT_CHECK_FAILED


# simulate --------------------------------------------------------------------------------------
def _simulate_args(p: argparse.ArgumentParser) -> None:
    add_spec_args(p)
    p.add_argument("--steps", type=int, default=None, help="time steps (default: spec's, 60)")
    p.add_argument("--target", default=None,
                   help="random | evasive | keyboard | scripted:FILE (default: spec's)")
    p.add_argument("--gain", choices=("exact", "cnn", "hybrid", "auto"), default=None)
    p.add_argument("--baseline", choices=("still",), default=None,
                   help="surveillance only: a winning strategy that keeps still when it can")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--mode", choices=("paper", "path"), default="paper", help="R* reading")
    p.add_argument("--out", metavar="DIR", help="pictures and simulate.json (default out/NAME)")
    p.add_argument("--no-pictures", action="store_true", help="skip PNG/GIF output")


def simulate_problem(problem, sol, *, steps: int, target: str, gain: str | None,
                     baseline: bool, seed: int, mode: str = "paper"):
    from synth.plan.planner import PatrolPlanner
    from synth.plan.simulate import simulate
    from synth.plan.targets import make_target_policy

    if not sol.realizable:
        raise SynthError("the spec is unrealizable from its initial state: nothing to simulate",
                         file=problem.spec.file)
    policy = make_target_policy(target)
    planner, gain_used = None, None
    if not baseline:
        fn, gain_used = gain_function(gain or "auto", problem.grid.free.size)
        planner = PatrolPlanner(problem.game, sol.winning, problem.grid, fn,
                                K=problem.patrol_window, reach_mode=mode)
    res = simulate(problem.game, sol, problem.grid, steps, policy, planner=planner,
                   K=problem.patrol_window, seed=seed, progress=progress("simulating"))
    return res, gain_used


@command("simulate", "patrol under the surveillance guard (or the baseline), with pictures",
         _simulate_args)
def run_simulate(args: argparse.Namespace) -> int:
    problem = load(args)
    defaults = problem.planner
    steps = args.steps or int(defaults.get("steps", 60))
    target = args.target or str(defaults.get("target", "random"))
    seed = args.seed if args.seed is not None else int(defaults.get("seed", 0))
    gain = args.gain or str(defaults.get("gain", "auto"))
    sol = problem.solve_explicit()
    res, gain_used = simulate_problem(problem, sol, steps=steps, target=target, gain=gain,
                                      baseline=args.baseline is not None, seed=seed,
                                      mode=args.mode)
    out = res.to_json()
    out.update(spec=args.spec, target=target, gain=gain_used or "none (baseline)",
               baseline=args.baseline, seed=seed, K=problem.patrol_window)
    d = Path(args.out) if args.out else Path("out") / problem.name
    name = "baseline" if args.baseline else "run"
    if not args.no_pictures:
        files = render_simulation(problem, res, d, name)
        out["files"] = {k: str(v) for k, v in files.items()}
    write_json(d / f"{name}.json", out)
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{steps} steps, target {target}, gain {out['gain']}: receding gain sum "
              f"{out['receding_gain_sum']:.3f} ({100 * out['receding_gain_mean']:.2f} % per "
              f"step), {out['decisions']} decisions (median {out['decision_seconds_median']:.3f}"
              f" s), guard violations {out['guard_violations']}")
    return EXIT_OK if res.guard_violations == 0 else EXIT_CHECK_FAILED


def render_simulation(problem, res, out_dir: Path, name: str) -> dict:
    from synth.model.gain import window_seen
    from synth.render import render_run

    cells = res.cells

    def seen_fn(hist):
        return window_seen(problem.grid.free, [tuple(cells[x]) for x in hist], None)

    return render_run(problem.grid, res, out_dir, problem.patrol_window, seen_fn, name=name)


# main: the end-to-end job of `make synth` ------------------------------------------------------
def _main_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--spec", default="specs/case_study.surv", help="the spec (default: the case "
                                                                    "study)")
    p.add_argument("--map", metavar="FILE", help="use this map instead of the spec's")
    p.add_argument("--out", metavar="DIR", help="results folder (default out/NAME)")
    p.add_argument("--steps", type=int, default=None)
    p.add_argument("--json", action="store_true", help="print the summary as one JSON line")


@command("main", "the main job: a spec end to end, results under out/NAME/", _main_args)
def run_main(args: argparse.Namespace) -> int:
    from synth.compile import compile_problem
    from synth.region.reach import maximal_reach_set
    from synth.render import render_map, render_reach, render_winning_region

    t_start = time.perf_counter()
    ns = argparse.Namespace(spec=args.spec, map=args.map)
    say(f"[1/6] building the game of {args.spec}" + (f" on {args.map}" if args.map else ""))
    problem = load(ns)
    name = problem.name if not args.map else f"{problem.name}_{Path(args.map).stem}"
    out_dir = Path(args.out) if args.out else Path("out") / name
    game = problem.game
    summary: dict = {"spec": args.spec, "map": str(problem.grid.source), "out": str(out_dir),
                     "locations": game.n, "values": game.n_values, "states": game.n_states,
                     "objective": problem.objective, "k": problem.k, "block": problem.block,
                     "build_seconds": sum(problem.seconds.values())}

    say(f"[2/6] compiling to slugs formats ({game.n_states:,} states)")
    t0 = time.perf_counter()
    compiled = compile_problem(problem)
    files = compiled.write(out_dir)
    summary["compile"] = {"seconds": time.perf_counter() - t0,
                          "files": {k: str(v) for k, v in files.items()},
                          "bytes": {k: v.stat().st_size for k, v in files.items()}}

    say("[3/6] solving (explicit oracle and native solver, compared state by state)")
    sol, backends = solve_all(problem, None)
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
    reach = reach_json(problem, R, a0, v0, bool(sol.winning[a0, v0]))
    write_json(out_dir / "reach.json", reach)
    render_reach(game, R, a0, v0, out_dir / "reach.png")
    summary["reach"] = {"size": len(R.cells), "depth": R.depth}

    say("[5/6] checking the abstraction against the concrete game")
    chk = check_problem(problem, "auto", plays=6, steps=60, solved=(sol, backends))
    write_json(out_dir / "check.json", chk)
    summary["check"] = {k: chk[k] for k in ("sound", "violations", "conservatism",
                                            "backends_agree", "seconds")}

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
            m["files"] = {k: str(v) for k, v in
                          render_simulation(problem, res, out_dir, label).items()}
            write_json(out_dir / f"{label}.json", m)
            runs[label] = m
    else:
        say("[6/6] unrealizable from the initial state: no simulation")
    summary["simulation"] = runs
    summary["seconds"] = time.perf_counter() - t_start
    write_json(out_dir / "summary.json", summary)
    atomic_write_bytes(out_dir / "report.md", report_markdown(summary).encode())
    if args.json:
        print(json.dumps(summary))
    else:
        print(report_markdown(summary))
    failed = (not chk["sound"]) or (not chk["backends_agree"]) or any(
        r["guard_violations"] for r in runs.values())
    return EXIT_CHECK_FAILED if failed else EXIT_OK


def report_markdown(s: dict) -> str:
    lines = [f"# {s['spec']}", "",
             f"map {s['map']}, {s['locations']} locations, {s['states']:,} states, "
             f"objective {s['objective']} p_{s['k']}"
             + (f", {s['block']}x{s['block']} blocks" if s["block"] else ""), "",
             "| stage | result | seconds |", "|---|---|---|",
             f"| build IR | {s['values']} knowledge values | {s['build_seconds']:.2f} |",
             "| compile | " + ", ".join(f"{k} {v / 1e6:.2f} MB"
                                        for k, v in s["compile"]["bytes"].items())
             + f" | {s['compile']['seconds']:.2f} |"]
    for b, r in s["solve"].items():
        agree = "" if b == "explicit" else (", agrees with explicit" if
                                            r["agrees_with_explicit"] else ", DISAGREES")
        lines.append(f"| solve ({b}) | {'realizable' if r['realizable'] else 'unrealizable'}, "
                     f"{r['winning_states']:,} winning states{agree} | {r['seconds']:.2f} |")
    lines.append(f"| R* from the start | {s['reach']['size']} locations, depth "
                 f"{s['reach']['depth']} | |")
    c = s["check"]
    cons = "" if c["conservatism"] is None else f", conservatism {c['conservatism']:.3f}"
    lines.append(f"| abstraction check | {'sound' if c['sound'] else 'UNSOUND'} "
                 f"({c['violations']} violations{cons}) | {c['seconds']:.2f} |")
    for label, r in s["simulation"].items():
        lines.append(f"| simulate {label} ({r['gain']}) | {r['steps']} steps, receding gain sum "
                     f"{r['receding_gain_sum']:.2f}, guard violations {r['guard_violations']}, "
                     f"decision median {r['decision_seconds_median']:.3f} s | |")
    pictures = ["map.png", "winning_region.png", "reach.png"]
    pictures += [f"{label}.gif" for label in s["simulation"]]
    lines += ["", f"total {s['seconds']:.1f} s; pictures: {', '.join(pictures)}"]
    return "\n".join(lines) + "\n"
