"""``synth refine SPEC [--map FILE] [--out DIR] [--json]``: counterexample-guided refinement of
the spatial and the belief abstraction until the spec is realizable (docs/refinement.md).

Writes into DIR (default ``out/NAME/refine``, as ``synth explain`` uses ``out/NAME/explain``):
``refined.surv`` (a spec: ``synth solve`` and ``synth check`` read it), ``refined.blocks.png``
beside it (the blocks, one colour each), ``refined.regions.png`` when the belief partition has
more than one region, the pictures ``refine_blocks.png`` and ``refine_rounds.png``,
``refine.json`` and ``report.md``, and on a proved ``unrealizable`` ``counterplay.json`` and
``counterplay.png``.  The rounds' progress goes to stderr.  Exit 0 whichever the ending
(realizable, unrealizable or a limit, as ``synth solve``); 1 when the refined spec read back
disagrees with the loop's game.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from synth.cli.common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    add_spec_args,
    bounded_float,
    bounded_int,
    emit_json,
    folder_path,
    load,
    output_folder,
    say,
    write_json,
)

NAME = "refine"
HELP = "refine the abstraction from counterexamples (CEGAR) until the spec is realizable"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_spec_args(p)
    p.add_argument("--out", metavar="DIR", type=folder_path,
                   help="results folder (default out/NAME/refine)")
    p.add_argument("--seconds", type=bounded_float("--seconds", 0.0, 1e7), default=None,
                   help="stop after the first round that ends past this many seconds "
                        "(default: no limit)")
    p.add_argument("--max-rounds", type=bounded_int("--max-rounds", 1, 100_000), default=60,
                   help="at most this many rounds (default 60)")
    p.add_argument("--max-locations", type=bounded_int("--max-locations", 2, 10**9),
                   default=None, help="never refine past this many blocks (default: the "
                                      "map's free cells)")
    p.add_argument("--extra-trees", type=bounded_int("--extra-trees", 0, 10_000), default=0,
                   help="per round, also blame the counter-trees of this many random losing "
                        "states (default 0: the initial state's only)")
    p.add_argument("--no-spec-check", action="store_true",
                   help="do not read the refined spec back and solve it")
    p.add_argument("--split-regions", action="store_true",
                   help="also split belief regions (a finer concrete game: the guarantee is "
                        "then on the exact belief game, docs/refinement.md)")
    p.add_argument("--must-only", action="store_true",
                   help="solve the must game only (no may game: only realizable is proved)")
    p.add_argument("--no-concrete", action="store_true",
                   help="at a limit, do not solve the concrete game with the native solver "
                        "(the last resort, docs/refinement.md)")


def default_dest(args: argparse.Namespace, problem) -> Path:
    name = problem.name if not args.map else f"{problem.name}_{Path(args.map).stem}"
    return Path(args.out) if args.out else Path("out") / name / "refine"


def run(args: argparse.Namespace) -> int:
    from synth.model.grid import atomic_write_bytes
    from synth.refine.cegar import RefineOptions, check_refinable
    from synth.refine.run import run as refine_run

    problem = load(args)
    check_refinable(problem)
    dest = default_dest(args, problem)
    opts = RefineOptions(max_rounds=args.max_rounds, max_locations=args.max_locations,
                         seconds=args.seconds, extra_trees=args.extra_trees,
                         split_regions=args.split_regions, may=not args.must_only,
                         concrete=not args.no_concrete)
    with output_folder(dest, "--out" if args.out else "the output folder") as out:
        res = refine_run(problem, out.path, log=say, options=opts, final_dir=out.dest,
                         check_spec=not args.no_spec_check)
        result = res.to_json()
        result["input"] = args.spec
        result["out"] = str(out.dest)
        write_json(out.path / "refine.json", result)
        atomic_write_bytes(out.path / "report.md",
                           (f"# synth refine {args.spec}\n\n" + res.markdown()).encode())
    if args.json:
        emit_json(result)
    else:
        verdict = {"realizable": "realizable", "unrealizable": "unrealizable",
                   "limit": "no verdict (a limit)"}[result["ending"]]
        verdict += f" (proved by {result['proved_by']})" if result["ending"] != "limit" else ""
        plural = "s" if result["regions"] != 1 else ""
        print(f"{args.spec}: {verdict} after {result['rounds']} rounds: "
              f"{result['locations']:,} blocks, {result['regions']} region{plural} "
              f"({result['seconds']:.1f} s); stopped: {result['stopped']}")
        print(f"refined spec: {result['spec']}")
        if result["concrete"]:
            print(f"the concrete game's spec: {result['concrete']['spec']}")
        if result["counterplay"]:
            print(f"counter-play on the fine map: {result['counterplay']}")
    if not res.spec_agrees:
        say(f"{args.spec}: the refined spec read back disagrees with the refinement's game "
            "(verdict, initial states or winning region): not trusted")
        return EXIT_CHECK_FAILED
    return EXIT_OK
