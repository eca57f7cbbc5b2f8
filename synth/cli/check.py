"""``synth check SPEC [--json]``: the claims of a spec checked, each certified, exhaustively,
sampled or not at all (:mod:`synth.check.policy`).

The abstraction's soundness is certified by pulling the abstract W back to the concrete game and
checking it there as a certificate (one controllable predecessor on the concrete BDDs); the
concrete game is solved only with ``--cross-check concrete`` (or ``--full yes``), or where no
certificate holds.

``sound`` is true only when every claim was certified or checked exhaustively and held, false
on a violation
(exit 1, with a counter-play), null when some claim was only sampled or not checked (exit 0:
nothing failed, but nothing more is claimed).
"""

from __future__ import annotations

import argparse

from synth.cli.common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    add_spec_args,
    bounded_float,
    bounded_int,
    emit_json,
    load,
    progress,
    say,
)

NAME = "check"
HELP = "check the claims of a spec: backend agreement, abstraction soundness per conjunct"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_spec_args(p)
    p.add_argument("--cross-check", choices=("none", "concrete"), default="none",
                   help="also solve the concrete game where a certificate proved the claim, "
                        "and require both to hold (default: none)")
    p.add_argument("--no-certificate", action="store_true",
                   help="do not pull the abstract W back as a certificate (solve the "
                        "concrete game instead)")
    p.add_argument("--full", choices=("auto", "yes", "no"), default="auto",
                   help="where the concrete game is solved: explicitly when it fits the "
                        "memory budget (auto), always explicitly (yes, implies --cross-check "
                        "concrete), never (no)")
    p.add_argument("--memory", metavar="GIB", type=bounded_float("--memory", 0.01, 4096),
                   default=None, help="memory budget of the explicit concrete game in GiB "
                                      "(default: half the available memory, at most 8)")
    p.add_argument("--plays", type=bounded_int("--plays", 0, 100_000), default=8,
                   help="concrete plays where the concrete game is too large (0: none)")
    p.add_argument("--steps", type=bounded_int("--steps", 1, 1_000_000), default=60,
                   help="steps per concrete play")
    p.add_argument("--seed", type=bounded_int("--seed", 0, 2**63 - 1), default=0,
                   help="seed of the concrete plays")
    p.add_argument("--backend", choices=("native", "slugs"), default=None,
                   help="compare this backend with the explicit solver (default: native if "
                        "built)")
    p.add_argument("--slugs", metavar="PATH", help="solver binary for --backend")


def run(args: argparse.Namespace) -> int:
    from synth.check.policy import CheckOptions, check_problem, describe
    from synth.cli.common import check_solver_binary

    check_solver_binary(args.backend, args.slugs)
    problem = load(args)
    opts = CheckOptions(full=args.full, plays=args.plays, steps=args.steps, seed=args.seed,
                        memory_gib=args.memory, certificate=not args.no_certificate,
                        cross_check=args.cross_check)
    out = check_problem(problem, opts, args.backend, args.slugs, log=say,
                        progress=progress("concrete plays"))
    if args.json:
        emit_json(out)
    else:
        lines = describe(out)
        print(f"{args.spec}: {lines[0]}; {out['seconds']:.1f} s")
        for line in lines[1:]:
            print(line)
    return EXIT_CHECK_FAILED if out["sound"] is False else EXIT_OK
