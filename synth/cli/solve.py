"""``synth solve SPEC [--backend native|explicit|slugs] [--slugs PATH] [-o DIR] [--json]``."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from synth.cli.common import (
    EXIT_OK,
    bounded_int,
    check_dask_options,
    check_decentralized_spec,
    check_solver_binary,
    emit_json,
    folder_path,
    output_folder,
    solve_log,
)
from synth.errors import SynthError

NAME = "solve"
HELP = "solve a spec (explicit IR solver, native slugs-compatible solver, upstream)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from synth.solve.names import BACKENDS

    p.add_argument("spec", metavar="SPEC", help="a .surv spec file")
    p.add_argument("--backend", choices=BACKENDS, default=None,
                   help="native (tools/slugs, the default when built), explicit (the IR "
                        "solver, the default otherwise) or slugs (an upstream binary)")
    p.add_argument("--slugs", metavar="PATH",
                   help="solver binary (native: overrides tools/slugs/build/slugs; "
                        "slugs: the upstream binary, else $SLUGS)")
    p.add_argument("-o", "--out", metavar="DIR", type=folder_path,
                   help="also write the compiled files and NAME.solve.json to DIR")
    p.add_argument("--json", action="store_true", help="print the result as one JSON line")
    p.add_argument("--decentralized", action="store_true",
                   help="a team with regions of responsibility (`agent NAME ... in SET`): one "
                        "local game per agent, the premises and the global claim "
                        "(docs/teams.md, \"Decentralized synthesis\")")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="with --decentralized: solve the local games on this Dask scheduler "
                        "(tcp://host:port) through the sweep engine")
    p.add_argument("--workers", type=bounded_int("--workers", 1, 1024), default=None,
                   help="with --decentralized: solve the local games on a local Dask cluster "
                        "of N workers")


def solve_summary(problem, backend: str, slugs_path: str | None = None,
                  out_dir: str | Path | None = None) -> dict:
    """The JSON of ``synth solve``: the backend's figures and the problem's sizes.

    ``winning_states`` is |W| as the explicit solver defines W, for every backend (for slugs
    backends |W & S| on valid encodings, docs/semantics-compile.md); slugs backends add
    ``winning_states_slugs``, slugs' own |W| on valid encodings."""
    from synth.solve.backends import winning_region

    game = problem.game
    base = {
        "spec": problem.spec.file, "name": problem.name, "backend": backend,
        "objective": problem.objective, "k": problem.k, "k_live": problem.k_live,
        "agent_goals": len(problem.goals),
        "locations": game.n, "values": game.n_values, "beliefs": game.n_values - game.n,
        "states": game.n_states,
        "agents": list(problem.team.names) if problem.team is not None else ["agent"],
        "agent_positions": game.n_agent,
        "initial_states": [[int(a), int(v)] for a, v in game.initial_states()],
    }
    res = winning_region(problem, backend, slugs_path, out_dir, log=solve_log(problem),
                         dense=False)  # the command reads only counts: no matrix decoded
    info = dict(res.info)
    head = {k: info.pop(k) for k in ("realizable", "winning_states", "seconds")}
    return {**head, **base, **info}


def run(args: argparse.Namespace) -> int:
    from contextlib import nullcontext

    from synth.compile.spec import load_spec

    t0 = time.perf_counter()
    spec = load_spec(args.spec)  # a bad spec fails before the solvers and the compiler load
    from synth.compile.problem import build_problem
    from synth.errors import SolverError
    from synth.model.grid import atomic_write_bytes
    from synth.solve.backends import default_backend

    if (args.scheduler is not None or args.workers) and not args.decentralized:
        raise SynthError("--scheduler and --workers solve the local games of --decentralized")
    if args.decentralized:
        return _decentralized(args, spec, t0)
    backend = args.backend or ("native" if args.slugs else default_backend())
    check_solver_binary(backend, args.slugs)
    with output_folder(args.out, "-o") if args.out else nullcontext() as out:
        problem = build_problem(spec, command="solve")
        build_seconds = time.perf_counter() - t0
        try:
            out_dir = out.path if out is not None else None
            result = solve_summary(problem, backend, args.slugs, out_dir)
        except SolverError as exc:
            if out is not None and exc.file and exc.file.startswith(str(out.path)):
                exc.file = args.spec  # the compiled files are not kept: name the spec
            raise
        result["build_seconds"] = build_seconds
        result["total_seconds"] = time.perf_counter() - t0
        if out is not None:
            p = out.path / f"{problem.name}.solve.json"
            atomic_write_bytes(p, (json.dumps(result, indent=1) + "\n").encode())
    if args.json:
        emit_json(result)
    else:
        verdict = "realizable" if result["realizable"] else "unrealizable"
        print(f"{args.spec}: {verdict} ({backend}); {result['winning_states']} of "
              f"{result['states']} states winning; solved in {result['seconds']:.2f} s "
              f"(total {result['total_seconds']:.2f} s)")
    return EXIT_OK


def _decentralized(args: argparse.Namespace, spec, t0: float) -> int:
    """``--decentralized``: the local games (:mod:`synth.solve.decentralized`)."""
    from contextlib import nullcontext

    from synth.compile.problem import build_problem
    from synth.model.grid import atomic_write_bytes
    from synth.solve.decentralized import solve_decentralized

    check_decentralized_spec(spec)
    check_dask_options(args.scheduler, args.workers)
    on_dask = args.scheduler is not None or args.workers is not None
    with output_folder(args.out, "-o") if args.out else nullcontext() as out:
        problem = build_problem(spec, command="solve", joint=False)
        result = solve_decentralized(problem, map_locals=_on_dask(args) if on_dask else None)
        if on_dask:
            result["dask"] = args.scheduler or f"a local cluster of {args.workers} workers"
        result["total_seconds"] = time.perf_counter() - t0
        if out is not None:
            p = out.path / f"{problem.name}.decentralized.json"
            atomic_write_bytes(p, (json.dumps(result, indent=1) + "\n").encode())
    if args.json:
        emit_json(result)
        return EXIT_OK
    print(f"{args.spec}: decentralized, {len(result['local_games'])} local games; the global "
          f"claim {result['claim']}: {result['claim_text']}")
    for g in result["local_games"]:
        verdict = "realizable" if g["realizable"] else "unrealizable"
        print(f"  agent {g['agent']}: {g['locations']} locations, {g['states']:,} states, "
              f"{verdict} ({g['seconds']:.2f} s)")
    for p in result["premises"]:
        print(f"  {p['name']} ({p['agent']}): {'holds' if p['holds'] else 'fails'}"
              + (f": {p['detail']}" if p["detail"] else ""))
    j = result["joint"]
    if j.get("status") == "solved":
        print(f"  the joint game with exact beliefs ({j['states']:,} states): "
              f"{'realizable' if j['realizable'] else 'unrealizable'} ({j['seconds']:.2f} s)")
    else:
        print(f"  the joint game with exact beliefs: {j['status']} ({j.get('why', '')})")
    print(f"  total {result['total_seconds']:.2f} s")
    return EXIT_OK


def _on_dask(args: argparse.Namespace):
    """The local games solved by the sweep engine (one task each, on Dask)."""
    from synth.solve.decentralized import solve_local
    from synth.sweep.engine import run_tasks

    def solve_all(games: list) -> list[dict]:
        items = [(f"local-{i}", g) for i, g in enumerate(games)]
        outcomes = run_tasks(solve_local, items, scheduler=args.scheduler,
                             workers=args.workers or 2)
        failed = [o for o in outcomes.values() if o.status != "done"]
        if failed:
            raise SynthError(f"a local game failed on Dask: {failed[0].error}",
                             file=args.spec)
        return [outcomes[key].value for key, _ in items]
    return solve_all
