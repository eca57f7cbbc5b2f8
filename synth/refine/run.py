"""One refinement end to end: the CEGAR loop, the refined spec written back, its pictures.

:func:`run` is the library entry of ``synth refine`` and of the main job: it refines
``problem``'s abstraction (:func:`synth.refine.cegar.refine`), writes the refined spec with its
blocks (and regions) label images (:mod:`synth.refine.specfile`), reads the written spec back
and solves it to confirm that it is the game the loop solved (same locations, same verdict, the
same winning states up to the numbering of beliefs), and draws the blocks over the map
(:mod:`synth.refine.pictures`).  Reading of k: the refined spec says ``belief unit`` in the
original's own unit, so it means exactly the original requirement (docs/semantics.md, "The unit
of k").  On ``unrealizable`` the may game's counter-play on the fine map is written as
``counterplay.json`` and drawn as ``counterplay.png``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synth.compile.problem import Problem, build_problem
from synth.model.grid import atomic_write_bytes
from synth.refine.cegar import Refinement, RefineOptions, refine
from synth.refine.concrete_game import ConcreteVerdict
from synth.refine.pictures import render_blocks, render_counterplay, render_rounds
from synth.refine.quadtree import Quadtree
from synth.refine.specfile import refined_spec, write_refined

NAME = "refined"


@dataclass
class RefineResult:
    """What :func:`run` did: the loop's :class:`Refinement`, the files it wrote (their final
    paths), and the check of the written spec (``spec_check``: None when skipped)."""

    refinement: Refinement
    original: dict
    spec_path: Path
    blocks_path: Path | None
    regions_path: Path | None
    pictures: list[Path]
    spec_check: dict | None
    notes: list[str] = field(default_factory=list)
    seconds: float = 0.0
    written_at: Path | None = None  # where the spec lies now (``out_dir``, before any move)
    map_path: Path | None = None  # the map, absolute

    @property
    def problem(self) -> Problem:
        """The refined game (the loop's last problem: the written spec's game, same W)."""
        return self.refinement.problem

    def load_written(self) -> Problem:
        """The written spec built again from ``written_at`` (its map path, written relative to
        the final folder, replaced by the absolute ``map_path``)."""
        import dataclasses

        from synth.compile.spec import Value, load_spec

        spec = load_spec(self.written_at or self.spec_path)
        if self.map_path is not None:
            spec = dataclasses.replace(spec, map_path=Value(str(self.map_path), None))
        return build_problem(spec)

    counterplay_path: Path | None = None
    concrete: ConcreteVerdict | None = None  # the last resort's verdict, after a limit

    @property
    def decided_by_concrete(self) -> bool:
        """The loop ended at a limit and the concrete game decided instead."""
        return self.concrete is not None and self.concrete.ending != "limit"

    @property
    def realizable(self) -> bool | None:
        if self.decided_by_concrete:
            return self.concrete.realizable  # type: ignore[union-attr]
        return self.refinement.realizable

    @property
    def ending(self) -> str:
        if self.decided_by_concrete:
            return self.concrete.ending  # type: ignore[union-attr]
        return self.refinement.ending

    @property
    def proved_by(self) -> str:
        if self.decided_by_concrete:
            return self.concrete.proof  # type: ignore[union-attr]
        return {"realizable": "the must game (the refined spec, read back)",
                "unrealizable": "the may game, its counter-play on the fine map",
                "limit": "nothing: a limit"}[self.refinement.ending]

    @property
    def spec_agrees(self) -> bool:
        """The written spec read back has the loop's verdict, initial states and W (True when
        the check was skipped: nothing to disagree with)."""
        c = self.spec_check
        return c is None or bool(c["same_winning_region"] and c["same_verdict"]
                                 and c["same_initial_states"])

    @property
    def reached_fine_map(self) -> bool:
        """Every block of the final partition is one map cell."""
        r = self.refinement
        return r.tree.n == r.problem.grid.n_free

    def to_json(self) -> dict:
        r = self.refinement
        game = r.problem.game
        return {
            "realizable": self.realizable,
            "ending": self.ending,
            "proved_by": self.proved_by,
            "loop_ending": r.ending,
            "concrete": None if self.concrete is None else self.concrete.to_json(),
            "counterplay": None if self.counterplay_path is None else str(self.counterplay_path),
            "counterplay_validated": None if r.counterplay is None else r.counterplay.validated,
            "may": None if r.may_problem is None else {
                "locations": int(r.may_problem.game.n),
                "states": int(r.may_problem.game.n_states),
                "realizable": bool(r.may_solution.realizable),  # type: ignore[union-attr]
                "winning_states": int(r.may_solution.winning_states)},  # type: ignore[union-attr]
            "locations": int(game.n),
            "regions": int(game.n_regions),
            "rounds": len(r.rounds),
            "seconds": self.seconds,
            "refine_seconds": r.seconds,
            "spec": str(self.spec_path),
            "blocks": None if self.blocks_path is None else str(self.blocks_path),
            "regions_image": None if self.regions_path is None else str(self.regions_path),
            "pictures": [str(p) for p in self.pictures],
            "stopped": r.stopped,
            "reached_fine_map": self.reached_fine_map,
            "states": int(game.n_states),
            "winning_states": int(r.solution.winning_states),
            "k_counts": "the original spec's unit (belief unit " + _unit_text(r) + ")",
            "fine_speeds": list(r.fine_speeds),
            "original": self.original,
            "history": [rep.to_json() for rep in r.rounds],
            "spec_check": self.spec_check,
            "notes": self.notes,
        }

    def markdown(self) -> str:
        """A report section: the verdict, why the loop stopped, the rounds, the files."""
        r = self.refinement
        o = self.original
        verdict = {"realizable": "realizable (proved by the must game)",
                   "unrealizable": "unrealizable (proved by the may game)",
                   "limit": "no verdict (a limit)"}[r.ending]
        if self.decided_by_concrete:
            c = self.concrete
            verdict = (f"no verdict from the loop ({r.stopped}); the concrete game decides: "
                       f"{c.ending} ({c.proof}, {c.seconds:.1f} s, "  # type: ignore[union-attr]
                       f"`{c.spec_path}`)")  # type: ignore[union-attr]
        lines = [
            "## Refinement (CEGAR)", "",
            "Each round solves the must game (a win proves the spec) and the may game (a loss "
            "proves it unrealizable; docs/semantics.md).", "",
            f"From {o['abstraction']} ({o['locations']:,} locations, {o['regions']} "
            f"region{'s' if o['regions'] != 1 else ''}): **{verdict}** after "
            f"{len(r.rounds)} round{'s' if len(r.rounds) != 1 else ''} with "
            f"{r.problem.game.n:,} blocks and {r.problem.game.n_regions} region"
            f"{'s' if r.problem.game.n_regions != 1 else ''} ({r.seconds:.1f} s); stopped: "
            f"{r.stopped}." + (" Every block is now a single map cell (the fine map)."
                               if self.reached_fine_map else ""), "",
            f"k counts the original spec's unit ({_unit_text(r)}), on every round: the "
            "refined spec's requirement is the original one (docs/semantics.md).", "",
            "| round | blocks | regions | states | must | may | split blocks | for the agent's "
            "moves | split regions | seconds |", "|---|---|---|---|---|---|---|---|---|---|"]
        for rep in r.rounds:
            may = {None: "-", True: "wins", False: "loses"}[rep.may_realizable]
            lines.append(f"| {rep.round} | {rep.locations:,} | {rep.regions} | {rep.states:,} | "
                         f"{'wins' if rep.realizable else 'loses'} | {may} | "
                         f"{rep.split_blocks} | {rep.closure_blocks} | {rep.split_regions} | "
                         f"{sum(rep.seconds.values()):.1f} |")
        if r.counterplay is not None:
            cp = r.counterplay
            lines += ["", f"Counter-play on the fine map (`{self.counterplay_path}`): "
                      f"{len(cp.rounds)} rounds against the agent's best defence, ending with "
                      f"{cp.hidden_units} hidden units > k = {cp.k}: "
                      f"{'validated' if cp.validated else 'NOT validated'}."]
        lines += ["", f"Refined spec: `{self.spec_path}`"]
        if self.spec_check is not None:
            c = self.spec_check
            lines.append(f"(read back and solved: {c['locations']:,} locations, "
                         f"{'realizable' if c['realizable'] else 'unrealizable'}, "
                         f"{c['winning_states']:,} winning states; the same verdict, initial "
                         f"states and winning region as the loop's: "
                         f"{'yes' if self.spec_agrees else 'NO'})")
        else:
            lines.append("(not read back and solved: skipped)")
        for note in self.notes:
            lines.append(f"Note: {note}")
        lines += [""] + [f"![{p.stem}]({p.name})" for p in self.pictures] + [""]
        return "\n".join(lines)


def _describe(problem: Problem) -> dict:
    return {"abstraction": problem.abstraction, "locations": int(problem.game.n),
            "regions": int(problem.game.n_regions), "states": int(problem.game.n_states)}


def canonical_winning(problem: Problem, winning: np.ndarray) -> set[tuple[int, bytes]]:
    """The winning states as (agent location, the locations of the knowledge) pairs: a reading
    of W that does not depend on how the game numbers its beliefs."""
    return _canonical_states(problem, np.argwhere(winning))


def check_written_spec(path: Path, refinement: Refinement, map_path: Path | None = None
                       ) -> dict:
    """Read the written spec back, build and solve it (explicit solver), and compare with the
    loop's last game: the same locations, verdict and winning states.  ``map_path`` replaces
    the spec's map (the spec at ``path`` may sit in a temporary folder, while its map path is
    written relative to its final one)."""
    import dataclasses

    from synth.compile.spec import Value, load_spec
    from synth.solve.explicit import solve_problem

    t0 = time.perf_counter()
    spec = load_spec(path)
    if map_path is not None:
        spec = dataclasses.replace(spec, map_path=Value(str(map_path), None))
    p = build_problem(spec)
    from synth.refine import cegar

    if p.game.n_states > cegar.EXPLICIT_LIMIT:  # as the loop's round was: the native solver
        from synth.solve.backends import winning_region

        res = winning_region(p, "native")
        W, realizable, count = res.winning, res.realizable, int(res.info["winning_states"])
    else:
        sol = solve_problem(p)
        W, realizable, count = sol.winning, bool(sol.realizable), int(sol.winning_states)
    mine = refinement.problem
    same_locs = (p.game.n == mine.game.n and bool((p.arena.coords == mine.arena.coords).all()))
    same = same_locs and W is not None and canonical_winning(p, W) \
        == canonical_winning(mine, refinement.solution.winning)
    init = same_locs and _canonical_states(p, p.game.initial_states()) \
        == _canonical_states(mine, mine.game.initial_states())
    return {"locations": int(p.game.n), "regions": int(p.game.n_regions),
            "realizable": bool(realizable), "winning_states": count,
            "same_winning_region": bool(same),
            "same_verdict": bool(realizable) == bool(refinement.solution.realizable),
            "same_initial_states": bool(init), "seconds": time.perf_counter() - t0}


def _canonical_states(problem: Problem, states) -> set[tuple[int, bytes]]:
    """States (agent, value) as (agent, the locations of the knowledge, seen or not)."""
    game = problem.game
    return {(int(a), np.packbits(game.gamma(int(v))).tobytes() + bytes([int(v < game.n)]))
            for a, v in states}


def _unit_text(r: Refinement) -> str:
    u = r.problem.spec.unit
    if u is None:
        return "the abstraction's blocks"
    v = u.value
    return {"block": lambda: f"block {v[1]}", "blocks": lambda: f'blocks "{v[1]}"',  # type: ignore
            "cells": lambda: "cells"}[v[0]]()  # type: ignore[index]


def run(problem: Problem, out_dir: Path, log: Callable[[str], None] | None = None,
        options: RefineOptions | None = None, final_dir: Path | None = None,
        check_spec: bool = True, pictures: bool = True) -> RefineResult:
    """Refine ``problem`` (module docstring) and write into ``out_dir``: ``refined.surv``,
    ``refined.blocks.png`` (when the spec has a spatial abstraction), ``refined.regions.png``
    (when there is more than one region), ``refine_blocks.png`` and ``refine_rounds.png``.
    ``final_dir`` is where ``out_dir`` will be moved (the spec's paths are written relative to
    it; default ``out_dir``); reported paths are final ones.  ``check_spec`` reads the written
    spec back and solves it (:func:`check_written_spec`); ``pictures`` draws the two PNGs."""
    log = log or (lambda msg: None)
    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    final_dir = Path(final_dir) if final_dir is not None else out_dir
    what = (problem.abstraction if problem.block is not None
            else "the belief partition of the map itself (no spatial abstraction)")
    log(f"refining {what} ({problem.game.n:,} locations, "
        f"{problem.game.n_regions} region{'s' if problem.game.n_regions != 1 else ''})")
    ref = refine(problem, options, log=log)
    spatial = problem.block is not None
    blocks = ref.tree.label_grid() if spatial else None
    regions = ref.region_labels() if ref.problem.game.n_regions > 1 else None
    spec, notes = refined_spec(problem, ref.fine_speeds,
                               f"{NAME}.blocks.png" if spatial else None,
                               f"{NAME}.regions.png" if regions is not None else None,
                               final_dir)
    header = [f"Refined from {problem.spec.file or 'a spec'} by synth refine "
              f"(docs/refinement.md): {ref.problem.game.n} blocks, "
              f"{ref.problem.game.n_regions} region(s), "
              f"must game {'realizable' if ref.solution.realizable else 'unrealizable'} "
              f"(ending: {ref.ending}).",
              "Speeds are in map cells; k counts the original spec's unit (belief unit)."]
    header += [f"Note: {n}" for n in notes]
    files = write_refined(spec, out_dir, final_dir, NAME, blocks, regions, header)
    spec_check = None
    map_path = (problem.spec.base_dir / str(problem.spec.map_path.value)).resolve()
    if check_spec:
        log("  reading the refined spec back and solving it")
        spec_check = check_written_spec(files.spec, ref, map_path)
        if not (spec_check["same_winning_region"] and spec_check["same_verdict"]
                and spec_check["same_initial_states"]):
            notes.append("the written spec read back differs from the loop's game (verdict, "
                         "initial states or winning region): the refinement is not trusted")
    concrete = None
    if ref.ending == "limit" and (options or RefineOptions()).concrete:
        from synth.refine.concrete_game import solve_concrete

        log(f"  the loop ended at a limit ({ref.stopped}): the concrete game decides")
        concrete = solve_concrete(problem, ref.fine_speeds, out_dir, final_dir, map_path, log)
    drawn = _pictures(problem, ref, out_dir) if pictures else []
    cp_path = None
    if ref.counterplay is not None:
        import json

        cp_path = out_dir / "counterplay.json"
        atomic_write_bytes(cp_path, json.dumps(ref.counterplay.to_json(), indent=1).encode())
        if pictures:
            drawn.append(render_counterplay(
                ref.problem.grid, ref.tree.label_grid(), ref.counterplay,
                out_dir / "counterplay.png",
                f"the may game's counter-play on the fine map: {len(ref.counterplay.rounds)} "
                f"rounds,\n{ref.counterplay.hidden_units} hidden units > k = "
                f"{ref.counterplay.k} at the end (red: the belief's hidden cells)"))

    def final(p: Path | None) -> Path | None:
        return None if p is None else final_dir / Path(p).relative_to(out_dir)

    return RefineResult(ref, _describe(problem), final(files.spec), final(files.blocks),
                        final(files.regions), [final(p) for p in drawn], spec_check, notes,
                        time.perf_counter() - t_start, files.spec, map_path, final(cp_path),
                        concrete)


def _split_cells(first: np.ndarray, last: np.ndarray) -> np.ndarray:
    """Cells whose block of the first round is not a block of the last (it was cut)."""
    free = first >= 0
    out = np.zeros(first.shape, dtype=bool)
    pairs = np.unique(np.stack([first[free], last[free]], axis=1), axis=0)
    parts = np.bincount(pairs[:, 0], minlength=int(first.max()) + 1)
    out[free] = parts[first[free]] > 1
    return out


def _pictures(problem: Problem, ref: Refinement, out_dir: Path) -> list[Path]:
    grid = ref.problem.grid
    verdict = ref.ending if ref.ending != "limit" else "no verdict (a limit)"
    first = Quadtree(grid, ref.history[0], ref.tree.unit) if ref.history else ref.tree
    split = _split_cells(first.label_grid(), ref.tree.label_grid())
    out = [render_blocks(
        grid, ref.tree.label_grid(), out_dir / "refine_blocks.png",
        f"{grid.name}: {ref.tree.n:,} blocks ({int(split.sum()):,} cells in blocks the "
        f"refinement cut, outlined red),\n{ref.problem.game.n_regions} region(s), {verdict} "
        f"after {len(ref.rounds)} round(s)",
        problem.agent_start_cell, problem.target_start_mask, split)]
    if len(ref.history) > 1:
        labels = [Quadtree(grid, leaves, ref.tree.unit).label_grid() for leaves in ref.history]
        captions = [f"round {rep.round}: {rep.locations:,} blocks, "
                    f"must {'wins' if rep.realizable else 'loses'}"
                    + ("" if rep.may_realizable is None else
                       f", may {'wins' if rep.may_realizable else 'loses'}")
                    for rep in ref.rounds]
        out.append(render_rounds(grid, labels, captions, out_dir / "refine_rounds.png"))
    return out


__all__ = ["RefineOptions", "RefineResult", "canonical_winning", "check_written_spec", "run"]
