"""One winning region per backend: the door through which every command solves a problem.

:func:`winning_region` solves a :class:`~synth.compile.problem.Problem` with one backend and
returns W on the IR's states, as the explicit solver defines it (``W & S`` on valid encodings,
S = p_k for the objectives with ``G``; docs/semantics-compile.md):

* ``explicit``: the explicit-state solver on the IR (:mod:`synth.solve.explicit`), the oracle;
* ``native``: the project's slugs-compatible solver (``tools/slugs``) on the compiled
  ``.slugsin``, its W read back as DDDMP;
* ``slugs``: an upstream slugs binary for the verdict, W recomputed from the spec in dd.cudd.

For the slugs backends W comes as a BDD over the encoding's bits (slugs' own W, which is
CPre(W_explicit) since ``G p_k`` sits in SYS_TRANS) and is decoded by
:func:`synth.slugs.decode.decode_winning`, the one decoder.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synth.compile import compile_problem
from synth.compile.compiler import cached_slugsin
from synth.compile.problem import Problem
from synth.compile.relations import Relations
from synth.errors import SolverError
from synth.model.grid import atomic_write_bytes
from synth.region.winning import DenseRegion, SymbolicRegion, WinningRegion
from synth.slugs.decode import Codes
from synth.solve.explicit import Solution, solve_problem
from synth.solve.names import BACKENDS  # noqa: F401  (re-exported)
from synth.solve.slugs_backend import NATIVE_BINARY, SlugsError, solve_slugsin
from synth.solve.strategy import RegionSolution

DENSE_LIMIT = 20_000_000  # states up to which a slugs backend's W is also decoded to a matrix


def default_backend() -> str:
    """``native`` when the solver is built, else ``explicit``."""
    return "native" if NATIVE_BINARY.exists() else "explicit"


EXPLICIT_PREFERRED = 5_000_000  # states up to which ``auto`` picks the explicit solver


def choose_backend(problem: Problem, requested: str | None = None) -> str:
    """``requested``, or for ``None``/``"auto"``: the explicit solver on games of at most
    :data:`EXPLICIT_PREFERRED` states (no compile, strategies at hand), else the native solver
    when it is built."""
    if requested not in (None, "auto"):
        return requested
    if problem.game.n_states <= EXPLICIT_PREFERRED:
        return "explicit"
    return default_backend()


@dataclass
class BackendResult:
    """W of one backend on the IR's states, with what the backend measured.

    ``region`` answers every query; ``winning`` is W as an (n, n_values) matrix, ``None`` for a
    slugs backend on a game of more than :data:`DENSE_LIMIT` states.  ``info`` holds at least
    ``realizable``, ``winning_states`` (|W| on states, counted exactly) and ``seconds`` (the
    solver's own time); slugs backends add ``winning_states_slugs`` (slugs' |W| on states),
    ``winning_all_encodings``, ``total_all_encodings``, ``binary``, ``compile_seconds``,
    ``import_seconds`` (W & S and the counts as BDDs), ``decode_seconds`` (the matrix, where
    made) and ``slugsin_bytes``.  ``solution`` is the explicit solution (strategies, ranks) for
    the explicit backend, and for slugs backends a
    :class:`~synth.solve.strategy.RegionSolution` (the strategy W alone determines).
    """

    backend: str
    winning: np.ndarray | None
    region: WinningRegion
    info: dict = field(default_factory=dict)
    solution: Solution | RegionSolution | None = None

    @property
    def realizable(self) -> bool:
        return bool(self.info["realizable"])


def winning_region(problem: Problem, backend: str, slugs_path: str | None = None,
                   out_dir: str | Path | None = None,
                   log: Callable[[str], None] | None = None, dense: bool = True
                   ) -> BackendResult:
    """Solve ``problem`` with ``backend``; ``out_dir`` also receives the compiled files;
    ``log`` is told each phase (compile, solve, import) as it starts and how long it took.
    ``dense=False``: a slugs backend's W is not decoded to a matrix (``winning`` is None; the
    region answers every query, its count is a BDD operation), for callers that never read
    it state by state (``synth solve``)."""
    log = log or (lambda msg: None)
    if backend == "explicit":
        log(f"  solving {problem.game.n_states:,} states (explicit solver)")
        sol = solve_problem(problem)
        if out_dir is not None:
            compile_problem(problem).write(out_dir)
        info = {"realizable": bool(sol.realizable), "winning_states": sol.winning_states,
                "seconds": sol.seconds, "iterations": sol.iterations}
        return BackendResult("explicit", sol.winning, DenseRegion(sol.winning), info, sol)
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r} ({', '.join(BACKENDS)})")
    return _slugs_winning(problem, backend, slugs_path, out_dir, log, dense)


def _slugs_winning(problem: Problem, backend: str, slugs_path: str | None,
                   out_dir: str | Path | None, log: Callable[[str], None],
                   dense: bool = True) -> BackendResult:
    t0 = time.perf_counter()
    log(f"  compiling {problem.game.n_states:,} states to .slugsin")
    if out_dir is not None:  # the user's files: compiled here, every format
        compiled = compile_problem(problem, structured=True)
        slugsin, enc, cached = compiled.slugsin, compiled.encoding, False
    else:  # for the solver only: the same game's text from the cache when there is one
        slugsin, enc, cached = cached_slugsin(problem)
    compile_seconds = time.perf_counter() - t0
    log(f"  solving with the {backend} solver ("
        + ("the .slugsin from the cache" if cached else f"compiled in {compile_seconds:.1f} s")
        + ")")
    with tempfile.TemporaryDirectory(prefix="synth-solve-") as tmp:
        if out_dir is not None:
            path = compiled.write(out_dir)["slugsin"]
        else:
            path = Path(tmp) / f"{problem.name}.slugsin"
            atomic_write_bytes(path, slugsin.encode())
        try:
            res = solve_slugsin(path, backend=backend, slugs_path=slugs_path)
        except SlugsError as exc:
            where = str(path) if out_dir is not None else problem.spec.file
            raise SolverError(str(exc), file=where) from None
    t1 = time.perf_counter()
    log(f"  importing W as a BDD (solved in {t1 - t0 - compile_seconds:.1f} s)")
    bdd = res.bdd
    rel = Relations(problem, enc, bdd)
    valid = rel.locations(False) & rel.values(False)
    safe = bdd.true
    if problem.objective in ("G", "G+GF"):
        safe = rel.surveillance(problem.k, False)
    f = res.winning & safe
    codes = Codes(enc.agent, (enc.tr, enc.tc), enc.agent_code, enc.value_code)
    region = SymbolicRegion(bdd, f, codes, valid)
    nvars = sum(v.nbits for v in enc.variables)
    slugs_on_states = res.winning & valid
    info = {
        "realizable": bool(res.realizable),
        "winning_states": region.count(),
        "seconds": float(res.seconds),
        "winning_states_slugs": (0 if slugs_on_states == bdd.false
                                 else int(bdd.count(slugs_on_states, nvars=nvars))),
        "winning_all_encodings": res.winning_states,
        "total_all_encodings": res.total_states,
        "binary": res.binary,
        "compile_seconds": compile_seconds,
        "import_seconds": time.perf_counter() - t1,
        "solver_peak_mb": res.summary.get("peak_memory_mb"),
        "slugsin_bytes": len(slugsin.encode()),
        "slugsin_from_cache": cached,
    }
    matrix = None
    if dense and problem.game.n_states <= DENSE_LIMIT:
        t2 = time.perf_counter()
        matrix = region.to_matrix()
        info["decode_seconds"] = time.perf_counter() - t2
    solution = RegionSolution(problem.game, region, problem.objective, bool(problem.goals),
                              float(res.seconds))
    return BackendResult(backend, matrix, region, info, solution)
