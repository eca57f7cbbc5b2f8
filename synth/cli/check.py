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
from pathlib import Path

from synth.cli.common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    bounded_float,
    bounded_int,
    emit_json,
    folder_path,
    load,
    progress,
    say,
)
from synth.errors import SynthError

NAME = "check"
HELP = "check the claims of a spec: backend agreement, abstraction soundness per conjunct"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC", nargs="?", help="a .surv spec file")
    p.add_argument("--map", metavar="FILE", help="use this map instead of the spec's")
    p.add_argument("--json", action="store_true", help="print the result as one JSON line")
    p.add_argument("-o", "--out", metavar="DIR", type=folder_path,
                   help="write check.json and the certificates that held (certificate/) to DIR")
    p.add_argument("--verify", metavar="DIR", help="re-check the certificates saved in DIR "
                   "(by --out or synth main) against their spec, solving nothing")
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

    if args.verify:
        return _verify(args)
    if not args.spec:
        raise SynthError("synth check needs a SPEC (or --verify DIR)")
    check_solver_binary(args.backend, args.slugs)
    from synth.compile.spec import load_spec

    spec = load_spec(args.spec)
    if spec.team and any(a.region is not None for a in spec.agents):
        return _decentralized(args, spec)
    problem = load(args)
    opts = CheckOptions(full=args.full, plays=args.plays, steps=args.steps, seed=args.seed,
                        memory_gib=args.memory, certificate=not args.no_certificate,
                        cross_check=args.cross_check)
    if args.out:
        from synth.cli.common import output_folder, write_json

        with output_folder(args.out) as folder:
            out = check_problem(problem, opts, args.backend, args.slugs, log=say,
                                progress=progress("concrete plays"),
                                certificate_dir=folder.path)
            if out["certificate"]:
                out["certificate"] = str(folder.final(Path(out["certificate"])))
            write_json(folder.path / "check.json", out)
    else:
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


def _decentralized(args: argparse.Namespace, spec) -> int:
    """A team with regions of responsibility: the composition theorem's claims
    (:mod:`synth.check.decentralized`)."""
    import dataclasses

    from synth.check.decentralized import check_decentralized
    from synth.check.policy import describe
    from synth.cli.common import check_decentralized_spec
    from synth.compile.problem import build_problem
    from synth.compile.spec import Value

    check_decentralized_spec(spec, "a team with regions of responsibility",
                             ": drop the `in` items to check the joint game")
    if getattr(args, "map", None):
        spec = dataclasses.replace(spec, map_path=Value(str(Path(args.map).resolve()), None))
    problem = build_problem(spec, log=say, command="check", joint=False)
    out = check_decentralized(problem)
    if args.out:
        from synth.cli.common import output_folder, write_json

        with output_folder(args.out) as folder:
            write_json(folder.path / "check.json", out)
    if args.json:
        emit_json(out)
    else:
        lines = describe(out)
        if out["sound"] is None:  # a premise or a local game failed: no claim was made
            lines[0] = ("NOT SHOWN: a premise of the composition theorem or a local game "
                        "fails (below), so no claim is made about the team")
        print(f"{args.spec}: {lines[0]}; {out['seconds']:.1f} s")
        for line in lines[1:]:
            print(line)
    return EXIT_CHECK_FAILED if out["sound"] is False else EXIT_OK


def _verify(args: argparse.Namespace) -> int:
    """``--verify DIR``: the saved certificates re-checked (exit 1 when one fails)."""
    from synth.check.claims import ClaimResult
    from synth.check.verify import verify

    out = verify(args.verify, log=say)
    if args.json:
        emit_json(out)
    else:
        word = "VERIFIED" if out["verified"] else "FAILED"
        print(f"{args.verify}: {word}: {len(out['claims'])} saved certificates re-checked; "
              f"{out['seconds']:.1f} s")
        for c in out["claims"]:
            print("  " + ClaimResult.from_json(c).summary())
    return EXIT_OK if out["verified"] else EXIT_CHECK_FAILED
