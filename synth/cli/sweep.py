"""``synth sweep SWEEP.toml [--scheduler ADDRESS] [--workers N] [--out DIR] [--json]``: every
point of a sweep file as one task on Dask distributed (:mod:`synth.sweep`, docs/sweeps.md).

The simulation of a point is the code of ``synth simulate`` (:func:`simulate_point`, handed to
the workers by reference), so the CNN gain is wired in here, in the CLI, as everywhere.
"""

from __future__ import annotations

import argparse
import signal

from synth.cli.common import (
    EXIT_OK,
    bounded_int,
    check_dask_options,
    emit_json,
    folder_path,
    say,
)

NAME = "sweep"
HELP = "run a sweep of specs, maps and parameters on Dask (a local cluster by default)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("sweep", metavar="SWEEP.toml", help="the sweep file (docs/sweeps.md)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler (tcp://host:port); default: a local cluster")
    p.add_argument("--workers", type=bounded_int("--workers", 1, 1024), default=None,
                   help="worker processes of the local cluster (default: the cores, at most "
                        "one per point)")
    p.add_argument("--out", metavar="DIR", type=folder_path,
                   help="results folder (default out/NAME); a rerun skips finished points")
    p.add_argument("--retry-failed", action="store_true",
                   help="run the points that failed in an earlier run again")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON line")


def simulate_point(problem, solution, params: dict) -> dict:
    """One point's simulation, as ``synth simulate`` runs it (the spec's planner items after
    the point's values; ``planner`` and ``baseline`` from the point)."""
    from synth.cli.simulate import simulate_problem

    d = problem.planner
    res, gain_used = simulate_problem(
        problem, solution, steps=int(d.get("steps", 60)), target=str(d.get("target", "random")),
        gain=str(d.get("gain", "auto")), baseline=params.get("baseline") == "still",
        seed=int(d.get("seed", 0)), planner=str(params.get("planner", "receding")))
    out = res.to_json()
    out["gain"] = gain_used or "none (baseline)"
    return out


def run(args: argparse.Namespace) -> int:
    from synth.sweep.run import run_sweep

    check_dask_options(args.scheduler, args.workers)

    def stop(signum, frame):  # a terminated sweep ends like an interrupted one: results kept
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        summary = run_sweep(args.sweep, args.out, args.scheduler, args.workers,
                            args.retry_failed, extras={"simulate": simulate_point}, log=say)
    finally:
        signal.signal(signal.SIGTERM, previous)
    if args.json:
        emit_json(summary)
    else:
        fails = ", ".join(f"{n} {k}" for k, n in sorted(summary["failures"].items()))
        print(f"{args.sweep}: {summary['tasks']} points, {summary['done']} done, "
              f"{summary['failed']} failed{f' ({fails})' if fails else ''}; this run "
              f"{summary['ran']} ({summary['skipped']} finished earlier) in "
              f"{summary['seconds']:.1f} s; table {summary['table']}")
    return EXIT_OK
