"""What the subcommands share: exit codes, argument types with bounds, the one-line usage error,
the atomic output folder, loading a spec with ``--map``, cells.

Contract (DESIGN.md section 7): bad input or usage exits 2 with one line
``FILE:LINE:COL: message`` (position parts where they exist; a spec error adds the source line and
a caret under it), no traceback, and nothing left behind: every output set is written into a
temporary folder and moved into place only when the command succeeded (:func:`output_folder`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from synth.errors import SynthError
from synth.model.grid import atomic_write_bytes

EXIT_OK, EXIT_CHECK_FAILED, EXIT_USAGE = 0, 1, 2


class ArgumentParser(argparse.ArgumentParser):
    """argparse with the contract's one-line usage error (``synth check: error: ...``), exit 2;
    ``synth COMMAND --help`` still shows the full usage."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def bounded_int(flag: str, lo: int, hi: int):
    """An argparse type: an integer with ``lo <= value <= hi``, else a one-line error."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be between {lo:,} and {hi:,}, got {text}")
        return value

    parse.__name__ = flag
    return parse


def bounded_float(flag: str, lo: float, hi: float):
    """An argparse type: a finite number with ``lo <= value <= hi``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not lo <= value <= hi:  # also rejects nan
            raise argparse.ArgumentTypeError(f"must be between {lo:g} and {hi:g}, got {text}")
        return value

    parse.__name__ = flag
    return parse


def folder_path(text: str) -> str:
    """An argparse type for output folders: any path but the empty one."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path")
    return text


STEPS = bounded_int("--steps", 1, 1_000_000)
SEED = bounded_int("--seed", 0, 2**63 - 1)


def progress(label: str):
    """A one-line progress printer on stderr (``label i/n``), silent when not a terminal."""
    t0 = time.perf_counter()
    tty = sys.stderr.isatty()

    def tick(i: int, n: int) -> None:
        if tty:
            end = "\n" if i >= n else ""
            sys.stderr.write(f"\r  {label} {i}/{n} ({time.perf_counter() - t0:.1f} s)" + end)
            sys.stderr.flush()

    return tick


def say(msg: str) -> None:
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()


LARGE_GAME = 1_000_000  # states from which a solve takes seconds: its phases are said


def solve_log(problem):
    """``say`` for games of at least ``LARGE_GAME`` states (their solve takes seconds to
    minutes, so each phase is said on stderr), else nothing."""
    return say if problem.game.n_states >= LARGE_GAME else None


def emit_json(obj: dict) -> None:
    """One JSON line on stdout."""
    sys.stdout.write(json.dumps(obj) + "\n")


def write_json(path: Path, obj: dict) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=1) + "\n").encode())


def default_out(spec_path: str) -> Path:
    return Path("out") / Path(spec_path).stem


# the atomic output folder -------------------------------------------------------------------
class OutputFolder:
    """A temporary folder standing in for ``dest`` while a command writes its outputs.

    ``path`` is where to write; :meth:`final` maps a path inside it to where the file will be once
    the command succeeded (for messages and JSON).  Created by :func:`output_folder`."""

    def __init__(self, dest: Path, flag: str) -> None:
        self.dest, self.flag = dest, flag
        self.created: list[Path] = []  # folders made for dest, deepest last
        self.existed = dest.exists()
        self.path = self._make()

    def _fail(self, why: str) -> SynthError:
        return SynthError(f"{self.flag} {self.dest}: {why}")

    def _make(self) -> Path:
        dest = self.dest
        if dest.exists() and not dest.is_dir():
            raise self._fail("exists and is not a folder")
        if self.existed:
            parent = dest
        else:
            parent = dest.parent
            missing = []
            p = parent
            while not p.exists():
                missing.append(p)
                p = p.parent
            if not p.is_dir():
                raise self._fail(f"{p} is a file, not a folder")
            for q in reversed(missing):
                try:
                    q.mkdir()
                except OSError as exc:
                    self.rollback()
                    raise self._fail(f"cannot create {q}: {exc.strerror or exc}") from None
                self.created.append(q)
        try:
            # the temporary name stays within the 255 bytes of a file name whatever the
            # destination's length (a 250-character folder name is a valid destination)
            short = (dest.name or "out").encode()[:120].decode("utf-8", "ignore") or "out"
            tmp = Path(tempfile.mkdtemp(prefix=f".{short}.", suffix=".partial", dir=parent))
        except OSError as exc:
            self.rollback()
            raise self._fail(f"cannot write here: {exc.strerror or exc}") from None
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)  # a folder like any other once renamed into place
        return tmp

    def final(self, path: str | os.PathLike) -> Path:
        p = Path(path)
        try:
            return self.dest / p.relative_to(self.path)
        except ValueError:
            return p

    def hide(self, text: str) -> str:
        """``text`` with the temporary folder's name replaced by the destination's."""
        return text.replace(str(self.path), str(self.dest))

    def commit(self) -> list[Path]:
        """Move every output into ``dest``; refuses (and changes nothing) when a destination
        name is a folder.  Returns the final paths."""
        files = sorted(p for p in self.path.rglob("*") if not p.is_dir())
        targets = [self.dest / p.relative_to(self.path) for p in files]
        for t in targets:
            if t.is_dir():
                raise self._fail(f"cannot replace {t}: it is a folder")
            for parent in t.relative_to(self.dest).parents:
                q = self.dest / parent
                if q.exists() and not q.is_dir():
                    raise self._fail(f"cannot write into {q}: it is a file")
        if not self.existed:
            os.replace(self.path, self.dest)
            return targets
        for src, t in zip(files, targets, strict=True):
            t.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, t)
        shutil.rmtree(self.path, ignore_errors=True)
        return targets

    def rollback(self) -> None:
        """Remove the temporary folder and every folder made for ``dest``."""
        if getattr(self, "path", None) is not None:
            shutil.rmtree(self.path, ignore_errors=True)
        for q in reversed(self.created):
            try:
                q.rmdir()
            except OSError:
                pass
        self.created = []


def check_output(dest: str | os.PathLike, flag: str = "--out") -> None:
    """Fail now (exit 2) if ``dest`` could not receive an output set: the checks of
    :func:`output_folder`, leaving nothing behind.  For commands that choose the folder only
    after their work."""
    OutputFolder(Path(dest), flag).rollback()


@contextmanager
def output_folder(dest: str | os.PathLike, flag: str = "--out") -> Iterator[OutputFolder]:
    """The output set of a command, all or nothing.

    Checks at once that ``dest`` can be written (a file in the way, a missing or read-only
    parent: :class:`SynthError`, exit 2, before any work), yields an :class:`OutputFolder` whose
    ``path`` is a fresh temporary folder beside ``dest`` (inside it when it exists), and when the
    block ends normally moves the outputs into ``dest`` (renaming the whole folder when ``dest``
    is new).  When the block raises, the temporary folder and any parent made for it are removed,
    so nothing is left behind and earlier files in ``dest`` are untouched.  An ``OSError`` while
    writing becomes a one-line :class:`SynthError` naming ``dest``."""
    out = OutputFolder(Path(dest), flag)
    try:
        yield out
        out.commit()
    except SynthError as exc:
        out.rollback()
        exc.message = out.hide(exc.message)
        if exc.file:
            exc.file = out.hide(exc.file)
        raise
    except OSError as exc:
        out.rollback()
        what = out.hide(str(exc.filename)) if exc.filename else str(out.dest)
        raise SynthError(f"{flag} {out.dest}: cannot write {what}: "
                         f"{exc.strerror or exc}") from None
    except BaseException:
        out.rollback()
        raise


# specs, maps, cells, solvers ----------------------------------------------------------------
def add_spec_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC", help="a .surv spec file")
    p.add_argument("--map", metavar="FILE", help="use this map instead of the spec's")
    p.add_argument("--json", action="store_true", help="print the result as one JSON line")


def load(args: argparse.Namespace):
    """The problem of ``args.spec``, on ``args.map`` when given (a map from the command line has
    no position in the spec: its errors name the map file)."""
    from synth.compile.spec import Value, load_spec

    spec = load_spec(args.spec)  # parsed before the model and the compiler are imported
    from synth.compile.problem import build_problem

    if getattr(args, "map", None):
        path = Path(args.map).resolve()
        spec = dataclasses.replace(spec, map_path=Value(str(path), None))  # type: ignore
    return build_problem(spec, log=say, command=getattr(args, "command", None))


def check_decentralized_spec(spec, what: str = "--decentralized", hint: str = "") -> None:
    """A spec the decentralized commands take (docs/teams.md, "Decentralized synthesis"): a
    team with regions of responsibility, and a safety objective alone (``hint`` follows that
    message)."""
    if not spec.team or all(a.region is None for a in spec.agents):
        pos = spec.agents[0].pos if spec.agents else spec.agent_speed.pos
        raise spec.error(f"{what} needs a team whose every agent has a region of "
                         "responsibility: `agent NAME ... in SET` (docs/teams.md)", pos)
    if spec.objective != "G" or spec.goals:
        raise spec.error(f"{what} composes safety only (`always belief <= k`): a liveness "
                         f"requirement or an agent goal does not split over regions{hint}",
                         (spec.liveness_k or spec.goals[0]).pos)  # type: ignore[union-attr]


def check_dask_options(scheduler: str | None, workers: int | None) -> None:
    """``--scheduler`` and ``--workers``, checked before any work: an empty address is not
    "local", and ``--workers`` sizes only the local cluster."""
    from synth.errors import SynthError

    if scheduler is not None:
        from synth.sweep.engine import parse_scheduler

        parse_scheduler(scheduler)
    if scheduler and workers:
        raise SynthError("--workers: sets the local cluster's size; with --scheduler the "
                         "cluster's own workers run the tasks")


def check_solver_binary(backend: str | None, slugs_path: str | None) -> None:
    """Fail early (exit 2) when the solver binary of ``backend`` is missing, a folder or not
    executable; ``--slugs`` without a slugs backend is an error too."""
    from synth.errors import SolverError
    from synth.solve.slugs_backend import SlugsError, resolve_binary

    if backend in (None, "explicit"):
        if slugs_path:
            raise SynthError("--slugs needs --backend native or --backend slugs")
        return
    try:
        resolve_binary(backend, slugs_path)
    except SlugsError as exc:
        raise SolverError(str(exc)) from None


def parse_cell(text: str, flag: str) -> tuple[int, int]:
    try:
        r, c = (int(x) for x in text.replace("(", "").replace(")", "").split(","))
    except ValueError:
        raise SynthError(f"{flag}: expected ROW,COL, got {text!r}") from None
    return r, c


def location_of_cell(problem, cell: tuple[int, int], flag: str) -> int:
    """The game location holding the map cell ``cell``."""
    r, c = cell
    grid = problem.grid
    if not grid.in_bounds(r, c):
        raise SynthError(f"{flag}: ({r}, {c}) is outside the {grid.height}x{grid.width} map")
    if not grid.free[r, c]:
        raise SynthError(f"{flag}: ({r}, {c}) is an obstacle")
    b = problem.block or 1
    loc = problem.arena.location_of(r // b, c // b)
    if loc < 0:
        raise SynthError(f"{flag}: ({r}, {c}) is not in any location of the game")
    return loc
