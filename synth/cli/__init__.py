"""The ``synth`` command line (DESIGN.md section 7): one module per subcommand.

Each subcommand module has ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> exit code``; :data:`SUBCOMMANDS` lists them in the order of ``synth --help``.
:func:`main` is the single place that turns a :class:`~synth.errors.SynthError` into exit code 2
with its one-line ``FILE:LINE:COL: message`` (and the offending line with a caret, when the error
has one), without a traceback.

Exit codes: 0 the command did its job (``solve``: whichever the verdict); 1 a check failed;
2 bad input or usage.
"""

from __future__ import annotations

import argparse
import sys

from synth.cli import check, compile, explain, job, play, reach, refine, simulate, solve, sweep
from synth.cli.common import EXIT_USAGE, ArgumentParser
from synth.errors import SynthError

SUBCOMMANDS = (compile, solve, reach, check, explain, simulate, play, sweep, refine, job)


def build_parser() -> argparse.ArgumentParser:
    from synth import __version__

    parser = ArgumentParser(
        prog="synth", description="Surveillance-evasion strategy synthesis (Bharadwaj et al., "
                                  "CDC 2019): specs, slugs compilation, solving.")
    parser.add_argument("--version", action="version", version=f"synth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for cmd in SUBCOMMANDS:
        p = sub.add_parser(cmd.NAME, help=cmd.HELP, description=cmd.HELP)
        cmd.add_arguments(p)
        p.set_defaults(_run=cmd.run)
    return parser


def report_error(exc: SynthError) -> None:
    sys.stderr.write(f"{exc}\n")
    if exc.detail:
        sys.stderr.write(exc.detail.rstrip("\n") + "\n")


class Terminated(BaseException):
    """SIGTERM, raised in the main thread like SIGINT's KeyboardInterrupt, so that every
    command unwinds the same way: temporary output folders removed, child solvers killed."""


def _on_sigterm(signum, frame) -> None:  # noqa: ARG001 - the signal module's signature
    raise Terminated()


def main(argv: list[str] | None = None) -> int:
    import signal
    import threading

    parser = build_parser()
    args = parser.parse_args(argv)
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return int(args._run(args))
    except SynthError as exc:
        report_error(exc)
        return EXIT_USAGE
    except KeyboardInterrupt:  # pragma: no cover
        sys.stderr.write("interrupted\n")
        return 130
    except Terminated:
        sys.stderr.write("terminated (SIGTERM); nothing was left half-written\n")
        return 143
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
