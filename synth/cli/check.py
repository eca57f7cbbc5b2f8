"""``synth check SPEC [--json]``: soundness of the abstraction and agreement of the backends."""

from __future__ import annotations

import argparse
import json

from synth.cli.common import EXIT_CHECK_FAILED, EXIT_OK, add_spec_args, load, progress

NAME = "check"
HELP = "soundness of the abstraction and agreement of the backends"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from synth.check.policy import FULL_CHECK_LIMIT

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


def run(args: argparse.Namespace) -> int:
    from synth.check.policy import check_problem

    problem = load(args)
    out = check_problem(problem, args.full, args.plays, args.steps, args.seed, args.backend,
                        progress=progress("concrete plays"))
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
