"""``synth reach SPEC [--agent R,C] [--target R,C] [--json]``: R* and its witness paths."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from synth.cli.common import (
    EXIT_OK,
    add_spec_args,
    check_output,
    folder_path,
    load,
    location_of_cell,
    output_folder,
    parse_cell,
    solve_log,
    write_json,
)

NAME = "reach"
HELP = "the maximal reach set R* and its witness paths from a state"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_spec_args(p)
    p.add_argument("--agent", metavar="R,C", help="the agent's map cell (default: spec start)")
    p.add_argument("--target", metavar="R,C",
                   help="the target's map cell, known to the agent (default: spec start)")
    p.add_argument("--mode", choices=("paper", "path"), default="paper",
                   help="R* reading: the paper's (default) or the tighter per-path version")
    p.add_argument("--backend", choices=("auto", "explicit", "native", "slugs"), default="auto",
                   help="auto (default): explicit up to 5 million states, else native")
    p.add_argument("-o", "--out", metavar="DIR", type=folder_path,
                   help="write reach.json and reach.png here")


def run(args: argparse.Namespace) -> int:
    from synth.region.reach import maximal_reach_set
    from synth.solve.backends import choose_backend, winning_region

    t0 = time.perf_counter()
    if args.out:
        check_output(Path(args.out), "-o")
    problem = load(args)
    game = problem.game
    backend = choose_backend(problem, args.backend)
    W = winning_region(problem, backend, log=solve_log(problem)).region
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
    out = reach_json(problem, R, agent, value, W.contains(agent, value))
    out.update(seconds=time.perf_counter() - t0, reach_seconds=reach_s, mode=args.mode,
               backend=backend)
    if args.out:
        from synth.render import render_reach

        with output_folder(Path(args.out), "-o") as folder:
            write_json(folder.path / "reach.json", out)
            render_reach(game, R, agent, value, folder.path / "reach.png")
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
    """R* as JSON: map cells of its locations, a witness path to each, its layers."""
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
