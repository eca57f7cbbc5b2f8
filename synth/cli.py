"""The ``synth`` command line (DESIGN.md section 7).

Subcommands are registered in :data:`COMMANDS` as ``name -> Command(help, add_arguments, run)``;
``run(args) -> int`` returns the exit code.  :func:`main` is the single place that turns a
:class:`~synth.errors.SynthError` into exit code 2 with its one-line ``FILE:LINE:COL: message``
(and the offending line with a caret, when the error has one), without a traceback.

Exit codes: 0 the command did its job (``solve``: whichever the verdict); 1 a check failed;
2 bad input or usage.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from synth.errors import SolverError, SynthError

EXIT_OK, EXIT_CHECK_FAILED, EXIT_USAGE = 0, 1, 2


@dataclass(frozen=True)
class Command:
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


COMMANDS: dict[str, Command] = {}


def command(name: str, help: str, add_arguments: Callable[[argparse.ArgumentParser], None]):
    """Register ``run`` as subcommand ``name`` (decorator)."""

    def deco(run: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
        COMMANDS[name] = Command(help, add_arguments, run)
        return run

    return deco


def _mb(n: int) -> str:
    return f"{n / 1e6:.2f} MB" if n >= 10_000 else f"{n} B"


def _default_out(spec_path: str) -> Path:
    return Path("out") / Path(spec_path).stem


def _emit_json(obj: dict) -> None:
    sys.stdout.write(json.dumps(obj, sort_keys=False) + "\n")


# compile ---------------------------------------------------------------------------------------
def _compile_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC", help="a .surv spec file")
    p.add_argument("-o", "--out", metavar="DIR",
                   help="output folder (default: out/NAME)")
    p.add_argument("--json", action="store_true", help="print a JSON summary instead")


@command("compile", "compile a spec to .structuredslugs, .slugsin and an encoding manifest",
         _compile_args)
def run_compile(args: argparse.Namespace) -> int:
    from synth.compile import compile_problem, load_problem

    t0 = time.perf_counter()
    problem = load_problem(args.spec)
    compiled = compile_problem(problem)
    out_dir = Path(args.out) if args.out else _default_out(args.spec)
    paths = compiled.write(out_dir)
    total = time.perf_counter() - t0
    sizes = {k: p.stat().st_size for k, p in paths.items()}
    game = problem.game
    summary = {
        "spec": args.spec, "name": problem.name,
        "files": {k: str(p) for k, p in paths.items()},
        "bytes": sizes,
        "bdd_nodes": compiled.bdd_nodes,
        "locations": game.n, "values": game.n_values, "beliefs": game.n_values - game.n,
        "states": game.n_states, "objective": problem.objective,
        "seconds": total,
        "phase_seconds": {k: round(v, 4) for k, v in compiled.seconds.items()},
    }
    if args.json:
        _emit_json(summary)
        return EXIT_OK
    ph = compiled.seconds
    lower = ph.get("slugsin", 0) + ph.get("structured", 0) + ph.get("manifest", 0)
    print(f"compiled {args.spec} in {total:.2f} s (model {ph['map'] + ph['arena'] + ph['game']:.2f}"
          f" s: arena {ph['arena']:.2f}, game {ph['game']:.2f}; lowering {lower:.2f} s: "
          f"slugsin {ph['slugsin']:.2f}, structured {ph.get('structured', 0):.2f})")
    nb = game.n_values - game.n
    print(f"  {game.n} locations, {game.n_values} values ({nb} belief{'s' if nb != 1 else ''}), "
          f"{game.n_states} states, objective {problem.objective}")
    width = max(len(str(p)) for p in paths.values())
    for k, p in paths.items():
        extra = f"  ({compiled.bdd_nodes} BDD nodes)" if k == "slugsin" else ""
        print(f"  {str(p):<{width}}  {_mb(sizes[k]):>10}{extra}")
    return EXIT_OK


# solve -----------------------------------------------------------------------------------------
BACKENDS = ("native", "explicit", "slugs")


def _solve_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC", help="a .surv spec file")
    p.add_argument("--backend", choices=BACKENDS, default=None,
                   help="native (tools/slugs, the default when built), explicit (the IR "
                        "solver, the default otherwise) or slugs (an upstream binary)")
    p.add_argument("--slugs", metavar="PATH",
                   help="solver binary (native: overrides tools/slugs/build/slugs; "
                        "slugs: the upstream binary, else $SLUGS)")
    p.add_argument("-o", "--out", metavar="DIR",
                   help="also write the compiled files and NAME.solve.json to DIR")
    p.add_argument("--json", action="store_true", help="print the result as one JSON line")


def _default_backend() -> str:
    from synth.solve.slugs_backend import NATIVE_BINARY

    return "native" if NATIVE_BINARY.exists() else "explicit"


def solve_problem(problem, backend: str, slugs_path: str | None = None,
                  out_dir: str | Path | None = None) -> dict:
    """Solve with one backend; the summary's ``winning_states`` is |W_explicit| for every
    backend (for slugs backends decoded as |W & S| on valid encodings, see
    docs/semantics-compile.md), ``winning_states_slugs`` slugs' own |W| on valid encodings."""
    game = problem.game
    base = {
        "spec": problem.spec.file, "name": problem.name, "backend": backend,
        "objective": problem.objective, "k": problem.k, "k_live": problem.k_live,
        "agent_goals": len(problem.goals),
        "locations": game.n, "values": game.n_values, "beliefs": game.n_values - game.n,
        "states": game.n_states,
        "initial_states": [[int(a), int(v)] for a, v in game.initial_states()],
    }
    if backend == "explicit":
        sol = problem.solve_explicit()
        out = {"realizable": bool(sol.realizable), "winning_states": sol.winning_states,
               "seconds": sol.seconds, **base, "iterations": sol.iterations}
        if out_dir is not None:
            from synth.compile import compile_problem
            compile_problem(problem).write(out_dir)
        return out
    return _solve_slugs(problem, backend, slugs_path, out_dir, base)


def _solve_slugs(problem, backend: str, slugs_path: str | None, out_dir, base: dict) -> dict:
    from synth.compile import compile_problem
    from synth.compile.relations import Tables, decompose, table_to_bdd
    from synth.solve.slugs_backend import SlugsError, solve_slugsin

    t0 = time.perf_counter()
    compiled = compile_problem(problem, structured=out_dir is not None)
    compile_seconds = time.perf_counter() - t0
    with tempfile.TemporaryDirectory(prefix="synth-solve-") as tmp:
        where = Path(out_dir) if out_dir is not None else Path(tmp)
        paths = compiled.write(where) if out_dir is not None else None
        if paths is None:
            path = where / (problem.name + ".slugsin")
            from synth.model.grid import atomic_write_bytes
            atomic_write_bytes(path, compiled.slugsin.encode())
        else:
            path = paths["slugsin"]
        try:
            res = solve_slugsin(path, backend=backend, slugs_path=slugs_path)
        except SlugsError as exc:
            raise SolverError(str(exc), file=str(path)) from None
    enc = compiled.encoding
    bdd, w = res.bdd, res.winning
    tabs = Tables(enc, decompose(problem))
    axes = [(enc.agent, False), (enc.target, False)]
    import numpy as np

    valid_tab = np.zeros((enc.agent.size, enc.target.size), dtype=bool)
    valid_tab[: enc.n, : enc.n_values] = True
    valid = table_to_bdd(bdd, valid_tab, axes)
    safe_tab = tabs.safety()
    safe = valid if safe_tab is None else table_to_bdd(bdd, safe_tab, axes)
    nvars = len(enc.inputs) + len(enc.outputs)

    def count(f) -> int:
        return 0 if f == bdd.false else int(bdd.count(f, nvars=nvars))

    return {
        "realizable": bool(res.realizable),
        "winning_states": count(w & safe & valid),
        "seconds": float(res.seconds),
        **base,
        "winning_states_slugs": count(w & valid),
        "winning_all_encodings": res.winning_states,
        "total_all_encodings": res.total_states,
        "binary": res.binary,
        "compile_seconds": compile_seconds,
        "slugsin_bytes": len(compiled.slugsin.encode()),
    }


@command("solve", "solve a spec (explicit IR solver, native slugs-compatible solver, upstream)",
         _solve_args)
def run_solve(args: argparse.Namespace) -> int:
    from synth.compile import load_problem

    t0 = time.perf_counter()
    backend = args.backend or _default_backend()
    problem = load_problem(args.spec)
    build_seconds = time.perf_counter() - t0
    out = solve_problem(problem, backend, args.slugs, args.out)
    out["build_seconds"] = build_seconds
    out["total_seconds"] = time.perf_counter() - t0
    if args.out:
        from synth.model.grid import atomic_write_bytes

        p = Path(args.out) / f"{problem.name}.solve.json"
        atomic_write_bytes(p, (json.dumps(out, indent=1) + "\n").encode())
    if args.json:
        _emit_json(out)
    else:
        verdict = "realizable" if out["realizable"] else "unrealizable"
        print(f"{args.spec}: {verdict} ({backend}); {out['winning_states']} of "
              f"{out['states']} states winning; solved in {out['seconds']:.2f} s "
              f"(total {out['total_seconds']:.2f} s)")
    return EXIT_OK


# main ------------------------------------------------------------------------------------------
def _load_extensions() -> None:
    """Register the subcommands of :mod:`synth.commands` (reach, check, simulate, main)."""
    try:
        import synth.commands  # noqa: F401
    except ModuleNotFoundError as exc:  # pragma: no cover - while it does not exist yet
        if exc.name != "synth.commands":
            raise


def build_parser() -> argparse.ArgumentParser:
    from synth import __version__

    _load_extensions()
    parser = argparse.ArgumentParser(
        prog="synth", description="Surveillance-evasion strategy synthesis (Bharadwaj et al., "
                                  "CDC 2019): specs, slugs compilation, solving.")
    parser.add_argument("--version", action="version", version=f"synth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, cmd in COMMANDS.items():
        p = sub.add_parser(name, help=cmd.help, description=cmd.help)
        cmd.add_arguments(p)
        p.set_defaults(_run=cmd.run)
    return parser


def report_error(exc: SynthError) -> None:
    sys.stderr.write(f"{exc}\n")
    if exc.detail:
        sys.stderr.write(exc.detail.rstrip("\n") + "\n")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args))
    except SynthError as exc:
        report_error(exc)
        return EXIT_USAGE
    except KeyboardInterrupt:  # pragma: no cover
        sys.stderr.write("interrupted\n")
        return 130


if __name__ == "__main__":
    # run the registry of the importable module (extensions register there), not __main__'s
    from synth.cli import main as _main

    sys.exit(_main())
