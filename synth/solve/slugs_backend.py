"""Front end for slugs-compatible GR(1) solvers: the native one and upstream binaries.

API (used by ``synth solve --backend native|slugs``)::

    solve_slugsin(path, backend="native", slugs_path=None, robotics=False,
                  timeout=None, extra_args=()) -> SlugsResult

* ``backend="native"`` runs the project's solver, by default ``tools/slugs/build/slugs``
  (built by ``make -C tools/slugs``; ``slugs_path`` overrides it), with ``--json`` and
  ``--winning-region``, and loads W from the DDDMP file with :func:`load_dddmp` (the header's
  names are declared first).
* ``backend="slugs"`` runs an upstream slugs binary (``slugs_path``, else ``$SLUGS``) for the
  verdict.  Upstream writes no winning region, and a projection of its strategy onto the
  unprimed variables is only a superset of W (DESIGN section 4), so W is recovered exactly by
  recomputing the GR(1) fixpoint on the spec in dd.cudd (:mod:`synth.solve.gr1_dd`).

Both give a :class:`SlugsResult`: the verdict, W as a dd.cudd BDD over the unprimed
variables (``variables``, declaration order), counts of winning states over all encodings
and over valid integer ranges (``## Variable limits`` comments of compiled structured specs;
equal to the former when there are none), the solver's wall-clock seconds, and for the
native backend its JSON summary.  Failures raise :class:`SlugsError` (message of the
solver's ``Error:`` line); a time or memory limit raises :class:`SlugsLimitError`.

Semantics (upstream slugs): positions are valuations of the unprimed variables; the
environment moves first, the Mealy system answers having seen the inputs, a deadlocked
environment loses.  Default realizability: ``forall x. theta_e -> exists y. theta_s & W``;
``robotics=True`` (``--sysInitRoboticsSemantics``): ``theta_e & theta_s -> W``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from dd import cudd

from synth.slugs.dddmp import load_dddmp
from synth.slugs.slugsin import read_slugsin
from synth.solve import gr1_dd

REPO_ROOT = Path(__file__).resolve().parents[2]
NATIVE_BINARY = REPO_ROOT / "tools" / "slugs" / "build" / "slugs"
RESULT_REALIZABLE = "RESULT: Specification is realizable."
RESULT_UNREALIZABLE = "RESULT: Specification is unrealizable."


class SlugsError(RuntimeError):
    """The solver rejected the input or failed."""


class SlugsLimitError(SlugsError):
    """The solver stopped at its time or memory limit."""


@dataclass
class SlugsResult:
    realizable: bool
    bdd: cudd.BDD
    winning: cudd.Function
    variables: list[str]
    winning_states: int
    total_states: int
    winning_states_valid: int
    total_states_valid: int
    seconds: float
    backend: str
    binary: str
    summary: dict = field(default_factory=dict)
    stderr: str = ""

    def to_json(self) -> dict:
        return {
            "realizable": self.realizable,
            "winning_states": self.winning_states,
            "winning_states_valid_range": self.winning_states_valid,
            "total_states": self.total_states,
            "total_states_valid_range": self.total_states_valid,
            "seconds": self.seconds,
            "backend": self.backend,
        }


def _binary_path(text: str | os.PathLike) -> Path:
    """A solver path as given: a bare name that is not a file here is looked up on ``PATH``;
    anything else is a path, made absolute (so ``./slugs`` stays a path, not a command name)."""
    text = os.path.expanduser(str(text))
    if os.sep not in text and not os.path.exists(text):
        found = shutil.which(text)
        if found:
            return Path(found)
    return Path(os.path.abspath(text))


def check_binary(path: Path, origin: str) -> Path:
    """``path`` if it is an executable file; else :class:`SlugsError` naming ``origin`` (where
    the path came from: ``--slugs``, ``SLUGS=``, the native build)."""
    hint = " (build it with `make -C tools/slugs`)" if path == NATIVE_BINARY else ""
    if not path.exists():
        raise SlugsError(f"{origin}: no such solver binary: {path}{hint}")
    if path.is_dir():
        raise SlugsError(f"{origin}: {path} is a folder, not a solver binary")
    if not os.access(path, os.X_OK):
        raise SlugsError(f"{origin}: {path} is not executable (chmod +x it)")
    return path


def resolve_binary(backend: str, slugs_path: str | os.PathLike | None = None) -> Path:
    """The checked solver binary of ``backend``: ``native`` uses ``slugs_path`` (the ``--slugs``
    option) or ``tools/slugs/build/slugs``; ``slugs`` (upstream) uses ``slugs_path`` or the
    environment variable ``SLUGS``."""
    if slugs_path:
        return check_binary(_binary_path(slugs_path), f"--slugs {slugs_path}")
    if backend == "native":
        return check_binary(NATIVE_BINARY, "the native solver")
    env = os.environ.get("SLUGS")
    if not env:
        raise SlugsError("no upstream slugs binary: give --slugs PATH or set "
                         "SLUGS=/path/to/slugs")
    return check_binary(_binary_path(env), f"SLUGS={env}")


def native_binary(slugs_path: str | os.PathLike | None = None) -> Path:
    return resolve_binary("native", slugs_path)


def upstream_binary(slugs_path: str | os.PathLike | None = None) -> Path:
    return resolve_binary("slugs", slugs_path)


def parse_verdict(stderr: str) -> bool:
    """The verdict from upstream's ``RESULT:`` line; raises SlugsError on an error."""
    lines = stderr.splitlines()
    if RESULT_REALIZABLE in lines:
        return True
    if RESULT_UNREALIZABLE in lines:
        return False
    errors = [ln for ln in lines if ln.startswith("Error")]
    if not errors:
        last = (stderr.strip().splitlines() or ["nothing on stderr"])[-1]
        raise SlugsError(f"the solver printed no verdict (is it a slugs binary?): {last}")
    msg = errors[0]
    if "limit" in msg and "exceeded" in msg:
        raise SlugsLimitError(msg)
    raise SlugsError(msg)


DEFAULT_TIMEOUT = 3600.0  # seconds a solver binary may run unless SYNTH_SOLVER_TIMEOUT says


def solver_timeout() -> float:
    """The time limit of a solver binary: ``$SYNTH_SOLVER_TIMEOUT`` seconds (positive), else
    :data:`DEFAULT_TIMEOUT`; a binary that never answers is killed, not waited for."""
    value = os.environ.get("SYNTH_SOLVER_TIMEOUT", "")
    try:
        t = float(value)
    except ValueError:
        return DEFAULT_TIMEOUT
    return t if t > 0 and t == t else DEFAULT_TIMEOUT


def _run(cmd: list[str], timeout: float | None) -> tuple[subprocess.CompletedProcess, float]:
    """Run a solver binary with a time limit (``timeout``, else :func:`solver_timeout`); on the
    limit, or on any exception here (SIGTERM, SIGINT), the child is killed by subprocess.run."""
    timeout = timeout if timeout is not None else solver_timeout()
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as e:
        raise SlugsLimitError(f"{cmd[0]} gave no answer within {timeout:g} s and was stopped "
                              "(SYNTH_SOLVER_TIMEOUT sets the limit)") from e
    except OSError as e:
        raise SlugsError(f"cannot run {cmd[0]}: {e.strerror or e}") from None
    return proc, time.perf_counter() - t0


def _counts(bdd: cudd.BDD, w: cudd.Function, spec, nvars: int) -> tuple[int, int, int, int]:
    valid = gr1_dd.valid_range(spec, bdd)
    return (
        int(bdd.count(w, nvars=nvars)) if w != bdd.false else 0,
        2**nvars,
        int(bdd.count(w & valid, nvars=nvars)) if (w & valid) != bdd.false else 0,
        int(bdd.count(valid, nvars=nvars)) if valid != bdd.false else 0,
    )


def solve_slugsin(
    path: str | os.PathLike,
    backend: str = "native",
    slugs_path: str | os.PathLike | None = None,
    robotics: bool = False,
    timeout: float | None = None,
    extra_args: tuple[str, ...] | list[str] = (),
) -> SlugsResult:
    """Solve a ``.slugsin`` file; see the module docstring."""
    path = Path(path)
    spec = read_slugsin(path, formulas=backend != "native")  # native: names and ranges only
    sem = ["--sysInitRoboticsSemantics"] if robotics else []
    if backend == "native":
        binary = resolve_binary("native", slugs_path)
        with tempfile.TemporaryDirectory(prefix="slugs-") as tmp:
            wfile = Path(tmp) / "winning.dddmp"
            cmd = [str(binary), "--json", "--winning-region", str(wfile), *sem, *extra_args,
                   str(path)]
            proc, secs = _run(cmd, timeout)
            realizable = parse_verdict(proc.stderr)
            summary = {}
            for line in proc.stdout.splitlines():
                if line.startswith("{"):
                    summary = json.loads(line)
            if not wfile.exists():
                raise SlugsError(f"{binary} wrote no winning region: --backend native needs "
                                 "the project's solver (an upstream binary goes with "
                                 "--backend slugs)")
            bdd = cudd.BDD()
            bdd.declare(*spec.variables)  # exactly the header's names (checked below)
            bdd, w, names = load_dddmp(wfile, bdd)
        if set(names) != set(spec.variables):
            raise SlugsError(f"winning-region header names differ from the spec's: {names[:5]}...")
        secs = float(summary.get("seconds", secs))
    elif backend == "slugs":
        binary = resolve_binary("slugs", slugs_path)
        proc, secs = _run([str(binary), *sem, *extra_args, str(path)], timeout)
        realizable = parse_verdict(proc.stderr)
        summary = {}
        game = gr1_dd.build_game(spec)
        bdd, w = game.bdd, gr1_dd.winning_region(game)
        if gr1_dd.realizable(game, w, robotics) != realizable:
            raise SlugsError(f"the winning region recovered from the spec disagrees with "
                             f"{binary}'s verdict")
    else:
        raise ValueError(f"unknown backend {backend!r} (native or slugs)")
    n = len(spec.variables)
    win, total, win_valid, total_valid = _counts(bdd, w, spec, n)
    return SlugsResult(realizable, bdd, w, list(spec.variables), win, total, win_valid,
                       total_valid, secs, backend, str(binary), summary, proc.stderr)


def ensure_native(build: bool = True) -> Path:
    """Path of the native binary, running ``make -C tools/slugs`` first if it is missing."""
    if not NATIVE_BINARY.exists() and build:
        subprocess.run(["make", "-s", "-C", str(REPO_ROOT / "tools" / "slugs")], check=True,
                       capture_output=True)
    if not NATIVE_BINARY.exists():
        raise SlugsError(f"native solver not built: {NATIVE_BINARY}")
    return NATIVE_BINARY
