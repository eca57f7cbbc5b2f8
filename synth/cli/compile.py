"""``synth compile SPEC [-o DIR]``: the spec lowered to ``.structuredslugs``, ``.slugsin`` and the
encoding manifest."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from synth.cli.common import EXIT_OK, default_out, emit_json, folder_path, output_folder

NAME = "compile"
HELP = "compile a spec to .structuredslugs, .slugsin and an encoding manifest"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC", help="a .surv spec file")
    p.add_argument("-o", "--out", metavar="DIR", type=folder_path,
                   help="output folder (default: out/NAME)")
    p.add_argument("--json", action="store_true", help="print a JSON summary instead")


def _mb(n: int) -> str:
    return f"{n / 1e6:.2f} MB" if n >= 10_000 else f"{n} B"


def run(args: argparse.Namespace) -> int:
    from synth.compile import compile_problem
    from synth.compile.problem import build_problem
    from synth.compile.spec import load_spec

    t0 = time.perf_counter()
    out_dir = Path(args.out) if args.out else default_out(args.spec)
    with output_folder(out_dir, "-o" if args.out else "the output folder") as out:
        problem = build_problem(load_spec(args.spec), command="compile")
        compiled = compile_problem(problem)
        paths = {k: out.final(p) for k, p in compiled.write(out.path).items()}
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
        "agents": list(problem.team.names) if problem.team is not None else ["agent"],
        "agent_positions": game.n_agent,
        "seconds": total,
        "phase_seconds": {k: round(v, 4) for k, v in compiled.seconds.items()},
    }
    if args.json:
        emit_json(summary)
        return EXIT_OK
    ph = compiled.seconds
    lower = ph.get("slugsin", 0) + ph.get("structured", 0) + ph.get("manifest", 0)
    print(f"compiled {args.spec} in {total:.2f} s (model {ph['map'] + ph['arena'] + ph['game']:.2f}"
          f" s: arena {ph['arena']:.2f}, game {ph['game']:.2f}; lowering {lower:.2f} s: "
          f"slugsin {ph['slugsin']:.2f}, structured {ph.get('structured', 0):.2f})")
    nb = game.n_values - game.n
    team = ("" if problem.team is None else
            f", a team of {problem.team.m} ({game.n_agent:,} joint positions)")
    print(f"  {game.n} locations, {game.n_values} values ({nb} belief{'s' if nb != 1 else ''}), "
          f"{game.n_states} states, objective {problem.objective}{team}")
    width = max(len(str(p)) for p in paths.values())
    for k, p in paths.items():
        extra = f"  ({compiled.bdd_nodes} BDD nodes)" if k == "slugsin" else ""
        print(f"  {str(p):<{width}}  {_mb(sizes[k]):>10}{extra}")
    return EXIT_OK
