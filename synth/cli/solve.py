"""``synth solve SPEC [--backend native|explicit|slugs] [--slugs PATH] [-o DIR] [--json]``."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from synth.cli.common import (
    EXIT_OK,
    check_solver_binary,
    emit_json,
    folder_path,
    output_folder,
    solve_log,
)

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
