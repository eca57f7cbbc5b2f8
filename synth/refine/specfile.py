"""A refined abstraction written back as a spec: a refined spec is a spec.

The refined spec is the original with

* ``abstraction blocks "NAME.blocks.png"``: the refined blocks as a label image of the map (one
  colour per block, :func:`label_colours`), so speeds are written in map cells: s * v for a spec
  with ``abstraction block s`` (the fine speeds the abstract game already had);
* ``belief partition image "NAME.regions.png"`` when the partition is not the single region
  (one colour per region, on the map's cells: every region is a union of whole blocks);
* every ``block (r, c)`` of its cell sets replaced by the map cells it stood for: the ``rect`` of
  the s x s block for sets, and the block's first free cell for the agent's start (the cell the
  original game starts the agent on), because ``block (r, c)`` names another set under
  non-uniform blocks (docs/spec-language.md);
* paths written relative to the refined spec's own folder.

Everything else (objective, k, visibility, cameras and alarms, collision, patrol window, planner)
is copied.  A
scripted target's file lists cells of the original game grid, which are not locations of the
refined one: the refined spec's planner target is ``random`` instead, and its header says so.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

from synth.compile.problem import Problem
from synth.compile.spec import (
    Anywhere,
    BlocksFile,
    Cell,
    CellList,
    CellSet,
    Goal,
    Rect,
    RegionRef,
    Spec,
    Value,
    parse_spec,
)
from synth.model.grid import GridMap, atomic_write_bytes


# cell sets on map cells ----------------------------------------------------------------------
def _block_rect(c: Cell, block: int, grid: GridMap) -> Rect:
    h, w = grid.shape
    r0, c0 = c.row * block, c.col * block
    r1, c1 = min(h, r0 + block) - 1, min(w, c0 + block) - 1
    return Rect(Cell(r0, c0, c.pos), Cell(r1, c1, c.pos), c.pos)


def map_cell_set(cs: CellSet, block: int | None, grid: GridMap) -> CellSet:
    """``cs`` with every ``block (r, c)`` term replaced by the rect of its s x s block."""
    if block is None:
        return cs
    terms = tuple(_block_rect(t, block, grid) if isinstance(t, Cell) and t.block else t
                  for t in cs.terms)
    return dataclasses.replace(cs, terms=terms, text=cell_set_text(terms))


def first_free_cell(c: Cell, block: int, grid: GridMap) -> Cell:
    """The first free map cell (row-major) of the s x s block ``block (r, c)``."""
    r0, c0 = c.row * block, c.col * block
    sub = grid.free[r0:r0 + block, c0:c0 + block]
    r, cc = (int(x) for x in np.argwhere(sub)[0])
    return Cell(r0 + r, c0 + cc, c.pos)


def cell_text(c: Cell) -> str:
    return f"{'block ' if c.block else ''}({c.row}, {c.col})"


def cell_set_text(terms: tuple) -> str:
    out = []
    for t in terms:
        if isinstance(t, Cell):
            out.append(cell_text(t))
        elif isinstance(t, Rect):
            out.append(f"rect {cell_text(t.corner1)} to {cell_text(t.corner2)}")
        elif isinstance(t, Anywhere):
            out.append("anywhere")
        elif isinstance(t, CellList):
            out.append("{" + ", ".join(cell_text(c) for c in t.cells) + "}")
        elif isinstance(t, RegionRef):
            out.append(t.name)
        else:  # pragma: no cover
            raise AssertionError(t)
    return " + ".join(out)


# the spec as text ------------------------------------------------------------------------------
def spec_text(spec: Spec, header: list[str] | None = None) -> str:
    """The spec as source text (statements in the order of docs/spec-language.md)."""
    lines = [f"# {h}" for h in header or []]
    lines.append(f'map "{spec.map_path.value}"')
    b = None if spec.block is None else spec.block.value
    if isinstance(b, BlocksFile):
        lines.append(f'abstraction blocks "{b.path}"')
    elif b is None:
        lines.append("abstraction none")
    else:
        lines.append(f"abstraction block {b}")
    lines.append(f"agent speed {spec.agent_speed.value} start "
                 f"{cell_set_text(spec.agent_start.terms)}")
    lines.append(f"target speed {spec.target_speed.value} start "
                 f"{cell_set_text(spec.target_start.terms)}")
    if spec.visibility is not None:
        model, radius = spec.visibility.value  # type: ignore[misc]
        lines.append(f"visibility {model}" + ("" if radius is None else f" range {radius:g}"))
    for cam in spec.cameras:
        lines.append(f"camera at {cell_text(cam.cell)}"
                     + ("" if cam.radius is None else f" range {cam.radius:g}"))
    for cs in spec.alarms:
        lines.append(f"alarm at {cell_set_text(cs.terms)}")
    if spec.partition is not None:
        p = spec.partition.value
        if p[0] == "one":  # type: ignore[index]
            lines.append("belief partition one")
        elif p[0] == "grid":  # type: ignore[index]
            lines.append(f"belief partition grid {p[1]} x {p[2]}")  # type: ignore[index]
        else:
            lines.append(f'belief partition image "{p[1]}"')  # type: ignore[index]
    if spec.unit is not None:
        u = spec.unit.value
        lines.append({"block": lambda: f"belief unit block {u[1]}",  # type: ignore[index]
                      "blocks": lambda: f'belief unit blocks "{u[1]}"',  # type: ignore[index]
                      "cells": lambda: "belief unit cells"}[u[0]]())  # type: ignore[index]
    for name, cs in spec.regions.items():
        lines.append(f"region {name} = {cell_set_text(cs.terms)}")
    if spec.safety_k is not None:
        lines.append(f"always belief <= {spec.safety_k.value}")
    if spec.liveness_k is not None:
        lines.append(f"always eventually belief <= {spec.liveness_k.value}")
    for g in spec.goals:
        lines.append(f"always eventually agent in {cell_set_text(g.cells.terms)}")
    if spec.collision is not None:
        lines.append(f"collision {spec.collision.value}")
    if spec.patrol_window is not None:
        lines.append(f"patrol window {spec.patrol_window.value}")
    items = []
    for key in ("steps", "gain", "target", "seed"):
        if key in spec.planner:
            v = str(spec.planner[key].value)
            if key == "target" and v.startswith("scripted:"):
                items.append(f'target scripted "{v.split(":", 1)[1]}"')
            else:
                items.append(f"{key} {v}")
    if items:
        lines.append("planner " + " ".join(items))
    return "\n".join(lines) + "\n"


# label images ------------------------------------------------------------------------------
def label_colours(labels: np.ndarray) -> np.ndarray:
    """An RGB image with one colour per label >= 0 (black where < 0): label i gets
    (i + 1) * 0x9E3779 mod 2^24, a bijection on 24-bit numbers (an odd multiplier), so distinct
    labels get distinct colours and neighbours rarely look alike."""
    code = ((labels.astype(np.int64) + 1) * 0x9E3779) % (1 << 24)
    code = np.where(labels >= 0, code, 0)
    return np.stack([(code >> 16) & 255, (code >> 8) & 255, code & 255], axis=-1).astype(np.uint8)


def png_bytes(rgb: np.ndarray) -> bytes:
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(rgb, mode="RGB").save(buf, format="PNG")
    return buf.getvalue()


# writing the refined spec ------------------------------------------------------------------
@dataclasses.dataclass
class RefinedFiles:
    spec: Path
    blocks: Path | None
    regions: Path | None
    text: str
    notes: list[str]


def _rel(path: Path, folder: Path) -> str:
    return os.path.relpath(Path(path).resolve(), Path(folder).resolve())


def _member_cells(c: Cell, problem: Problem) -> CellList:
    """The map cells of the block ``block (r, c)`` names in ``problem`` (a blocks file)."""
    loc = problem.arena.location_of(c.row, c.col)
    rr, cc = np.divmod(np.asarray(problem.arena.members[loc]), problem.grid.width)
    return CellList(tuple(Cell(int(r), int(k), c.pos) for r, k in zip(rr, cc, strict=True)),
                    c.pos)


def cells_of_problem_set(cs: CellSet, problem: Problem) -> CellSet:
    """``cs`` with every ``block (r, c)`` term replaced by the map cells it stands for in
    ``problem``: the rect of the s x s block under ``abstraction block s``, the block's cells
    under ``abstraction blocks "FILE"``; unchanged without an abstraction."""
    if problem.block is None:
        return cs
    if problem.blocks_file is None:
        return map_cell_set(cs, problem.block, problem.grid)

    def term(t):
        if isinstance(t, Cell) and t.block:
            return _member_cells(t, problem)
        if isinstance(t, CellList) and any(c.block for c in t.cells):
            cells = []
            for c in t.cells:
                cells.extend(_member_cells(c, problem).cells if c.block else [c])
            return CellList(tuple(cells), t.pos)
        return t

    terms = tuple(term(t) for t in cs.terms)
    return dataclasses.replace(cs, terms=terms, text=cell_set_text(terms))


def refined_spec(problem: Problem, speeds: tuple[int, int], blocks_name: str | None,
                 regions_name: str | None, final_dir: Path) -> tuple[Spec, list[str]]:
    """The refined spec of ``problem``'s spec (module docstring) as it will read from
    ``final_dir``: ``speeds`` are the fine speeds, ``blocks_name`` the blocks image (None: no
    spatial abstraction), ``regions_name`` the regions image (None: one region).  The agent
    starts on ``problem.agent_start_cell``, the map cell the concrete game starts it on."""
    spec = problem.spec
    notes: list[str] = []
    start = Cell(*problem.agent_start_cell, spec.agent_start.pos)
    agent_start = dataclasses.replace(spec.agent_start, terms=(start,), text=cell_text(start))
    regions = {k: cells_of_problem_set(v, problem) for k, v in spec.regions.items()}
    goals = [Goal(cells_of_problem_set(g.cells, problem), g.pos) for g in spec.goals]
    planner = dict(spec.planner)
    target = str(spec.planner_defaults["target"])
    block = problem.block
    if target.startswith("scripted:"):
        if block not in (None, 1):
            planner["target"] = Value("random", None)
            notes.append("the scripted target's file lists cells of the original game grid, "
                         "not locations of the refined game: the planner target is random")
        else:
            planner["target"] = Value("scripted:" + _rel(Path(target.split(":", 1)[1]),
                                                         final_dir), None)
    map_path = _rel(spec.base_dir / str(spec.map_path.value), final_dir)
    partition = (Value(("image", regions_name, None), None) if regions_name
                 else Value(("one",), None))
    abstraction = (Value(BlocksFile(blocks_name, None), None) if blocks_name else
                   spec.block if block is None else Value(None, None))
    out = dataclasses.replace(
        spec, map_path=Value(map_path, None), block=abstraction, unit=original_unit(
            problem, final_dir),
        agent_speed=Value(speeds[0], None), target_speed=Value(speeds[1], None),
        agent_start=agent_start,
        target_start=cells_of_problem_set(spec.target_start, problem),
        partition=partition, regions=regions, goals=goals, planner=planner)
    return out, notes


def original_unit(problem: Problem, final_dir: Path) -> Value:
    """The unit the original spec counts k in, as a ``belief unit`` of map cells: its own
    statement (a path made relative to ``final_dir``), else its abstraction's blocks (``block
    S``, the blocks image, or ``cells`` without an abstraction).  A refined spec read back with
    it has exactly the original requirement (docs/semantics.md, "The unit of k")."""
    spec = problem.spec
    u = None if spec.unit is None else spec.unit.value
    if u is None:
        if problem.blocks_file is not None:
            u = ("blocks", str(problem.blocks_file))
        else:
            u = ("cells",) if problem.block is None else ("block", problem.block)
    elif u[0] == "blocks":  # type: ignore[index]
        u = ("blocks", str(spec.base_dir / str(u[1])))  # type: ignore[index]
    if u[0] == "blocks":  # type: ignore[index]
        u = ("blocks", _rel(Path(str(u[1])), final_dir))  # type: ignore[index]
    return Value(u, None)


def write_refined(spec: Spec, out_dir: Path, final_dir: Path, name: str,
                  blocks: np.ndarray | None, regions: np.ndarray | None, header: list[str]
                  ) -> RefinedFiles:
    """Write ``NAME.surv`` with its ``NAME.blocks.png`` and ``NAME.regions.png`` (label grids
    of the map, -1 on obstacles; either may be None) into ``out_dir`` (which will become
    ``final_dir``).  The text is parsed back before it is written."""
    files: dict[str, Path | None] = {"blocks": None, "regions": None}
    for key, labels in (("blocks", blocks), ("regions", regions)):
        if labels is not None:
            path = out_dir / f"{name}.{key}.png"
            atomic_write_bytes(path, png_bytes(label_colours(labels)))
            files[key] = path
    text = spec_text(spec, header)
    parse_spec(text, file=str(final_dir / f"{name}.surv"))  # a refined spec is a spec
    path = out_dir / f"{name}.surv"
    atomic_write_bytes(path, text.encode())
    return RefinedFiles(path, files["blocks"], files["regions"], text, [])
