"""The last resort of a refinement that stalls: the concrete game solved symbolically.

When the CEGAR loop ends at a limit (out of time, of rounds, of blocks to split, or with the fine
map over the explicit solver's limit), the spec's own game on the map itself decides: the spec
is written as ``concrete.surv`` (``abstraction none``, the concrete speeds in cells, the
original ``belief unit`` and, with several regions, the original regions pulled back to cells:
the user's requirement exactly; :func:`synth.refine.specfile.refined_spec`), read back, and
solved by the native BDD solver (no dense matrix).  Its W is then checked as a certificate on
the game's own relations (:func:`synth.check.solver_certificate.native_certificate_claim`):

* realizable, with the certificate (inductive, the initial condition) held: **realizable**,
  proved by the concrete game's certified W;
* unrealizable: **unrealizable** by the native solver's exact verdict on the concrete game;
  certificates cover wins only, so this ending says it is the solver's verdict, not certified;
* no native solver, or the solve fails (a time or memory limit): the ending stays a limit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synth.compile.problem import Problem

NAME = "concrete"


@dataclass
class ConcreteVerdict:
    """The concrete game's verdict: ``realizable``; ``certified`` (its W's certificate held:
    the proof of a realizable verdict); the spec file written (its final path); sizes and
    seconds; ``problem``: the concrete game as read back from the written spec."""

    realizable: bool
    certified: bool | None
    spec_path: Path
    states: int
    winning_states: int
    seconds: float
    certificate: dict
    problem: Problem

    @property
    def ending(self) -> str:
        if self.realizable:
            return "realizable" if self.certified else "limit"
        return "unrealizable"

    @property
    def proof(self) -> str:
        if self.realizable:
            return ("the concrete game solved by the native solver, its W certified"
                    if self.certified else "none: the concrete W's certificate failed")
        return ("the native solver's exact verdict on the concrete game (not certified: "
                "certificates cover wins only)")

    def to_json(self) -> dict:
        return {"realizable": self.realizable, "certified": self.certified,
                "ending": self.ending, "proof": self.proof, "spec": str(self.spec_path),
                "states": self.states, "winning_states": self.winning_states,
                "seconds": self.seconds, "certificate": self.certificate}


def region_labels(problem: Problem) -> np.ndarray | None:
    """The original regions pulled back to map cells (a label grid, -1 on obstacles), or None
    for one region."""
    from synth.model.abstraction import blocks_of_cells

    game = problem.game
    if game.n_regions <= 1:
        return None
    grid = problem.grid
    labels = -np.ones(grid.free.size, dtype=np.int64)
    block_of = blocks_of_cells(problem.arena, grid) if problem.block is not None else \
        np.arange(grid.n_free)
    labels[grid.free_cells()] = game.regions[block_of]
    return labels.reshape(grid.shape)


def solve_concrete(problem: Problem, fine_speeds: tuple[int, int], out_dir: Path,
                   final_dir: Path, map_path: Path, log) -> ConcreteVerdict | None:
    """Write ``concrete.surv`` into ``out_dir`` and solve it natively (module docstring);
    None when the native solver is not built or gives no verdict."""
    import dataclasses

    from synth.check.solver_certificate import native_certificate_claim
    from synth.compile.problem import build_problem
    from synth.compile.spec import Value, load_spec
    from synth.errors import SynthError
    from synth.refine.specfile import refined_spec, write_refined
    from synth.solve.backends import winning_region
    from synth.solve.slugs_backend import NATIVE_BINARY

    if not NATIVE_BINARY.exists():
        return None
    t0 = time.perf_counter()
    regions = region_labels(problem)
    spec, notes = refined_spec(problem, fine_speeds, None,
                               f"{NAME}.regions.png" if regions is not None else None,
                               final_dir)
    header = [f"The concrete game of {problem.spec.file or 'a spec'}: the map itself, the "
              "concrete speeds in cells, k in the original spec's unit (synth refine's last "
              "resort, docs/refinement.md)."] + [f"Note: {n}" for n in notes]
    files = write_refined(spec, out_dir, final_dir, NAME, None, regions, header)
    read = load_spec(files.spec)
    read = dataclasses.replace(read, map_path=Value(str(map_path), None))
    concrete = build_problem(read)
    log(f"  the concrete game: {concrete.game.n:,} cells, {concrete.game.n_states:,} states; "
        "solving it with the native solver")
    try:
        res = winning_region(concrete, "native", dense=False)
    except SynthError as exc:
        log(f"  the concrete game gave no verdict: {exc.message}")
        return None
    realizable = bool(res.info["realizable"])
    claim = native_certificate_claim(concrete, res) if realizable else None
    verdict = ConcreteVerdict(
        realizable, None if claim is None else bool(claim.held),
        final_dir / Path(files.spec).relative_to(out_dir), int(concrete.game.n_states),
        int(res.info["winning_states"]), time.perf_counter() - t0,
        {} if claim is None else claim.to_json(), concrete)
    log(f"  the concrete game is {'realizable' if realizable else 'unrealizable'} "
        f"({verdict.proof}; {verdict.seconds:.1f} s)")
    return verdict
