"""``synth explain SPEC [--map FILE] [--out DIR] [--budget S] [--json]``: why a spec is
unrealizable, on the map (docs/explanation.md).

Writes ``counterplay.png`` and ``counterplay.gif`` (unrealizable specs whose game the explicit
solver takes), ``report.md`` and ``explain.json`` into ``--out`` (default ``out/NAME/explain``),
all or nothing.  Exit 0 whichever the verdict; 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from synth.cli.common import (
    EXIT_OK,
    add_spec_args,
    bounded_float,
    check_output,
    default_out,
    folder_path,
    load,
    output_folder,
    say,
    write_json,
)
from synth.model.grid import atomic_write_bytes

NAME = "explain"
HELP = "why a spec is unrealizable: a counter-play on the map, the least k, the flips"
BUDGET = bounded_float("--budget", 0.0, 3600.0)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_spec_args(p)
    p.add_argument("--out", metavar="DIR", type=folder_path,
                   help="write counterplay.png, counterplay.gif, report.md and explain.json "
                        "here (default out/NAME/explain)")
    p.add_argument("--budget", metavar="SECONDS", type=BUDGET, default=None,
                   help="seconds for the searches of the least k and the flips (default 6)")


def run(args: argparse.Namespace) -> int:
    from synth.explain import DEFAULT_BUDGET, explain

    out = Path(args.out) if args.out else None
    if out is not None:
        check_output(out, "--out")
    problem = load(args)
    dest = out or default_out(args.spec) / "explain"
    budget = DEFAULT_BUDGET if args.budget is None else args.budget
    with output_folder(dest, "--out") as folder:
        ex = explain(problem, folder.path, log=say, budget=budget)
        result = ex.to_json(folder.final)
        report = f"# Explanation: {problem.name}\n\n" + ex.markdown()
        atomic_write_bytes(folder.path / "report.md", report.encode())
        write_json(folder.path / "explain.json", result)
    result["report"] = str(dest / "report.md")
    if args.json:
        print(json.dumps(result))
        return EXIT_OK
    print(("realizable" if ex.realizable else "unrealizable") + f": {ex.words}")
    s = ex.search
    if s is not None:
        lo, hi = s.least_k_bounds
        lk = {"found": str(s.least_k), "none": f"none (not even k = {lo} or above)",
              "unfinished": "not found within the budget" + (
                  f" (unrealizable at {lo}, realizable at {hi})" if hi is not None else ""),
              "not searched": "not searched"}[s.least_k_status]
        print(f"least k: {lk} (spec: {problem.k})")
        for f in s.flips:
            print(f"flips: {f.words()}")
        if s.not_tried:
            print("not tried: " + "; ".join(s.not_tried))
    for pic in result["pictures"]:
        print(f"wrote {pic}")
    print(f"wrote {dest / 'report.md'} ({ex.seconds:.1f} s)")
    return EXIT_OK
