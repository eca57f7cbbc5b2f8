"""From a parsed spec to a :class:`Problem`: the arena, the belief game IR, the objective and goals.

Reading of the spec's cells under a spatial abstraction with block size s (docs/spec-language.md,
"Cells and sets"): cells ``(r, c)`` are always *map* cells; ``block (r, c)`` names a cell of the
game grid (a block).  A set of cells S (a union of terms, free cells only) becomes a set of game
locations in the direction that keeps an abstract win a concrete win:

* the target's start ("anywhere in S", an existential choice of the target):
  the locations (blocks) that *meet* S;
* an agent goal ``always eventually agent in S``: the locations (blocks) *contained* in S, i.e.
  every free cell of the block lies in S (the abstract goal then implies the concrete one);
* the agent's start: the location containing the start cell (the abstract agent's moves hold for
  every cell of its block, paper section VI).

Without an abstraction locations are the free cells and both directions coincide.

With ``abstraction blocks "FILE"`` (non-uniform blocks, docs/spec-language.md) the game grid is
the map itself: ``block (r, c)`` names the whole block holding map cell (r, c), speeds are in map
cells per step, and k counts blocks.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synth.compile.spec import (
    Anywhere,
    BlocksFile,
    Cell,
    CellList,
    CellSet,
    Pos,
    Rect,
    RegionRef,
    Spec,
    load_spec,
)
from synth.errors import GameError, MapError, SpecError, SynthError
from synth.model.abstraction import block_arena, label_partition, partition_arena
from synth.model.arena import Arena, grid_arena
from synth.model.cache import cached_arena
from synth.model.game import MAX_REGIONS, BeliefGame, block_regions, build_game
from synth.model.grid import GridMap, load_map
from synth.model.team import Team
from synth.model.visibility import Camera, Sensors, VisibilityModel


@dataclass(frozen=True)
class AgentGoal:
    """``always eventually agent in S``: ``mask[l]`` iff location l is a goal location."""

    text: str
    mask: np.ndarray
    pos: Pos


@dataclass
class Problem:
    """Everything a spec determines: the game IR and what to synthesise on it.

    * ``objective``: ``"G"`` (G p_k), ``"GF"`` (GF p_k_live) or ``"G+GF"``; agent goals are
      further GR(1) goals ``GF (agent in S)`` in every case;
    * ``patrol_window``: the paper's K; ``planner``: the planner defaults of the spec.
    """

    spec: Spec
    grid: GridMap
    arena: Arena
    game: BeliefGame
    visibility: VisibilityModel
    objective: str
    k: int
    k_live: int | None
    goals: list[AgentGoal]
    patrol_window: int
    planner: dict[str, object]
    agent_start_cell: tuple[int, int]
    target_start_mask: np.ndarray  # over the map's cells (free cells of the start set)
    seconds: dict[str, float] = field(default_factory=dict)
    team: Team | None = None  # several agents: the joint game's positions (docs/teams.md)
    # the agents' regions of responsibility (``in SET``) as location masks, when given
    responsibility: tuple[np.ndarray, ...] | None = None
    # each agent's start location; the game is the team's joint game unless ``joint`` is False
    # (a decentralized solve: ``game`` is then the first agent's alone, docs/teams.md)
    team_starts: tuple[int, ...] | None = None
    joint: bool = True

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def n(self) -> int:
        return self.game.n

    @property
    def block(self) -> int | None:
        """The block size S of ``abstraction block S``; 1 for ``abstraction blocks "FILE"``
        (speeds in map cells, the game grid is the map); None without an abstraction."""
        return spec_block(self.spec)

    @property
    def blocks_file(self) -> Path | None:
        """The label image of ``abstraction blocks "FILE"`` (None for the other abstractions)."""
        v = None if self.spec.block is None else self.spec.block.value
        return self.spec.base_dir / v.path if isinstance(v, BlocksFile) else None

    @property
    def abstraction(self) -> str:
        """The abstraction in words, for reports."""
        if self.blocks_file is not None:
            return f"{self.arena.n} non-uniform blocks ({self.blocks_file.name})"
        b = self.block
        return "none" if b is None else f"{b} x {b} blocks"

    def safety(self) -> np.ndarray | None:
        """The safety predicate S as an (n, n_values) matrix: p_k for G, G+GF; None for GF."""
        return self.game.safe if self.objective in ("G", "G+GF") else None

    def liveness(self) -> list[tuple[str, np.ndarray]]:
        """The GR(1) goals in slugs' order, as (label, (n, n_values) mask) pairs: GF p_k_live
        first (objectives GF, G+GF), then the agent goals."""
        out: list[tuple[str, np.ndarray]] = []
        if self.objective in ("GF", "G+GF"):
            out.append((f"p_{self.k_live}", self.game.p(self.k_live)))
        nv = self.game.n_values
        for g in self.goals:
            out.append((f"agent in {g.text}", np.repeat(g.mask[:, None], nv, axis=1)))
        return out

    def describe_agent(self, position: int) -> str:
        """The agent's position in words: ``location i = ...``, or each team member's."""
        if self.team is None:
            return f"location {position} = {self.describe_location(position)}"
        return self.team.describe(position, self.describe_location)

    def describe_location(self, loc: int) -> str:
        """``(r, c)`` for a cell; ``block (R, C) = rows r0..r1, cols c0..c1`` for a block."""
        r, c = (int(x) for x in self.arena.coords[loc])
        b = self.block
        if b is None:
            return f"({r}, {c})"
        if self.blocks_file is not None:
            rr, cc = np.divmod(np.asarray(self.arena.members[loc]), self.grid.width)
            return (f"block at ({r}, {c}) = {len(rr)} cells in rows {rr.min()}..{rr.max()}, "
                    f"cols {cc.min()}..{cc.max()}")
        h, w = self.grid.shape
        return (f"block ({r}, {c}) = rows {r * b}..{min(h, (r + 1) * b) - 1}, "
                f"cols {c * b}..{min(w, (c + 1) * b) - 1}")


# cells and sets -------------------------------------------------------------------------------
class _Resolver:
    """Cell sets of the spec on the map, and on the arena's locations (``arena`` None: map cells
    only, for what is fixed before the arena is built: the static sensors)."""

    def __init__(self, spec: Spec, grid: GridMap, arena: Arena | None, block: int | None
                 ) -> None:
        self.spec, self.grid, self.arena, self.block = spec, grid, arena, block
        h, w = grid.shape
        # location of every map cell (-1 for obstacles); for blocks: of every free cell
        self.loc_of_cell = -np.ones(h * w, dtype=np.int64)
        if arena is None:
            pass
        elif arena.members is None:
            flat = arena.coords[:, 0] * w + arena.coords[:, 1]
            self.loc_of_cell[flat] = np.arange(arena.n)
        else:
            for i, m in enumerate(arena.members):
                self.loc_of_cell[m] = i
        self._region_masks: dict[str, np.ndarray] = {}

    def _resolve_regions(self, cs: CellSet) -> None:
        """The masks of every region ``cs`` refers to, directly or through other regions,
        computed in dependency order without recursion (a chain of thousands of regions is
        fine; cycles were refused by the parser)."""
        todo = [t.name for t in cs.terms if isinstance(t, RegionRef)
                and t.name not in self._region_masks]
        order: list[str] = []
        state: dict[str, int] = {}  # 1: its references pushed, 2: placed in order
        while todo:
            name = todo.pop()
            if state.get(name) == 2 or name in self._region_masks:
                continue
            if state.get(name) == 1:
                state[name] = 2
                order.append(name)
                continue
            state[name] = 1
            todo.append(name)
            todo.extend(t.name for t in self.spec.regions[name].terms
                        if isinstance(t, RegionRef) and t.name not in self._region_masks
                        and state.get(t.name) != 2)
        for name in order:
            self._region_masks[name] = self.cell_mask(self.spec.regions[name])

    def _check_map_cell(self, c: Cell, must_be_free: bool = True) -> None:
        h, w = self.grid.shape
        if not (0 <= c.row < h and 0 <= c.col < w):
            raise self.spec.error(f"cell ({c.row}, {c.col}) is outside the map "
                                  f"({h} rows x {w} columns)", c.pos)
        if must_be_free and not self.grid.free[c.row, c.col]:
            raise self.spec.error(f"cell ({c.row}, {c.col}) is an obstacle", c.pos)

    def _block_cells(self, c: Cell) -> np.ndarray:
        gh, gw = self.arena.shape
        if not (0 <= c.row < gh and 0 <= c.col < gw):
            raise self.spec.error(f"block ({c.row}, {c.col}) is outside the game grid "
                                  f"({gh} x {gw})", c.pos)
        loc = self.arena.location_of(c.row, c.col)
        if loc < 0 and self.arena.fine_shape == self.arena.shape:
            raise self.spec.error(f"block ({c.row}, {c.col}): map cell ({c.row}, {c.col}) is an "
                                  "obstacle, so it names no block", c.pos)
        if loc < 0:
            raise self.spec.error(f"block ({c.row}, {c.col}) has no free cell", c.pos)
        return self.cells_of_location(loc)

    def cells_of_location(self, loc: int) -> np.ndarray:
        if self.arena.members is None:
            r, c = self.arena.coords[loc]
            return np.array([r * self.grid.width + c])
        return np.asarray(self.arena.members[loc])

    def cell_mask(self, cs: CellSet) -> np.ndarray:
        """The free map cells of a set, as a flat boolean mask over the map."""
        h, w = self.grid.shape
        free = self.grid.free.ravel()
        out = np.zeros(h * w, dtype=bool)
        def mark(c: Cell) -> None:
            if c.block:
                out[self._block_cells(c)] = True
            else:
                self._check_map_cell(c)
                out[c.row * w + c.col] = True

        for term in cs.terms:
            if isinstance(term, Cell):
                mark(term)
            elif isinstance(term, CellList):
                for c in term.cells:
                    mark(c)
            elif isinstance(term, Rect):
                for c in (term.corner1, term.corner2):
                    if c.block:
                        raise self.spec.error("rect corners are map cells; drop `block`", c.pos)
                    self._check_map_cell(c, must_be_free=False)
                r0, r1 = sorted((term.corner1.row, term.corner2.row))
                c0, c1 = sorted((term.corner1.col, term.corner2.col))
                m = np.zeros((h, w), dtype=bool)
                m[r0:r1 + 1, c0:c1 + 1] = True
                m &= self.grid.free
                if not m.any():
                    raise self.spec.error(f"rect ({r0}, {c0}) to ({r1}, {c1}) has no free cell",
                                          term.pos)
                out |= m.ravel()
            elif isinstance(term, Anywhere):
                out |= free
            elif isinstance(term, RegionRef):
                if term.name not in self._region_masks:
                    self._resolve_regions(cs)
                out |= self._region_masks[term.name]
            else:  # pragma: no cover
                raise AssertionError(term)
        return out & free

    def meeting(self, cell_mask: np.ndarray) -> np.ndarray:
        """Locations that meet the cell set (boolean mask over locations)."""
        locs = self.loc_of_cell[cell_mask]
        out = np.zeros(self.arena.n, dtype=bool)
        out[locs[locs >= 0]] = True
        return out

    def inside(self, cell_mask: np.ndarray) -> np.ndarray:
        """Locations all of whose free cells are in the cell set."""
        return np.array([bool(cell_mask[self.cells_of_location(i)].all())
                         for i in range(self.arena.n)], dtype=bool)

    def start_location(self, c: Cell) -> int:
        if c.block:
            cells = self._block_cells(c)
            return int(self.loc_of_cell[cells[0]])
        self._check_map_cell(c)
        return int(self.loc_of_cell[c.row * self.grid.width + c.col])


# belief partition ------------------------------------------------------------------------------
def _load_labels(path: Path, spec: Spec, pos: Pos | None, what: str = "region image"
                 ) -> np.ndarray:
    if not path.exists():
        raise spec.error(f"{what} not found: {path}", pos)
    if path.is_dir():
        raise spec.error(f"{what} is a folder: {path}", pos)
    if path.suffix.lower() == ".png":
        from synth.model.grid import read_png_labels

        try:
            arr = read_png_labels(path)
        except MapError as exc:
            raise spec.error(f"{what} {path}: {exc.message}", pos) from None
        if arr.ndim == 3:
            flat = arr.reshape(-1, arr.shape[2])
            _, labels = np.unique(flat, axis=0, return_inverse=True)
            return labels.reshape(arr.shape[:2]).astype(np.int64)
        return arr.astype(np.int64)
    try:
        from synth.model.grid import read_text_map

        text = read_text_map(path)
    except MapError as exc:
        raise spec.error(f"{what} {path}: {exc.message}", pos) from None
    rows = [ln.rstrip() for ln in text.splitlines() if ln.strip() and not ln.startswith(";")]
    if not rows or len({len(r) for r in rows}) != 1:
        raise spec.error(f"{what} {path}: rows must be non-empty and of equal length", pos)
    return np.array([[ord(ch) for ch in r] for r in rows], dtype=np.int64)


def _regions(spec: Spec, grid: GridMap, arena: Arena, res: _Resolver) -> np.ndarray | None:
    if spec.partition is None or spec.partition.value[0] == "one":  # type: ignore[index]
        return None
    kind = spec.partition.value[0]  # type: ignore[index]
    pos = spec.partition.pos
    if kind == "grid":
        _, rows, cols = spec.partition.value  # type: ignore[misc]
        regions = block_regions(arena, rows, cols)
    else:
        _, rel, ipos = spec.partition.value  # type: ignore[misc]
        labels = _load_labels(spec.base_dir / rel, spec, ipos)
        if labels.shape == grid.shape:
            flat = labels.ravel()
            regions = np.empty(arena.n, dtype=np.int64)
            for i in range(arena.n):
                vals, counts = np.unique(flat[res.cells_of_location(i)], return_counts=True)
                regions[i] = vals[np.argmax(counts)]  # majority label; ties -> smallest
        elif labels.shape == tuple(arena.shape):
            regions = labels[arena.coords[:, 0], arena.coords[:, 1]]
        else:
            lh, lw = labels.shape
            h, w = grid.shape
            also = (f" or the {arena.shape[0]} x {arena.shape[1]} game grid"
                    if arena.members is not None else "")
            raise spec.error(f"region image is {lh} x {lw}, but the map is {h} x {w}{also}",
                             ipos)
    m = len(np.unique(regions))
    if m > MAX_REGIONS:
        raise spec.error(f"{m} belief regions; at most {MAX_REGIONS} are supported", pos)
    return regions


def cell_units(spec: Spec, grid: GridMap) -> np.ndarray | None:
    """The unit of every map cell under the spec's ``belief unit`` (a flat array over the map's
    cells, -1 on obstacles), or None without the statement (k counts the game's locations).

    ``block S``: the S x S blocks of the map (row-major, clipped at the edges); ``blocks
    "FILE"``: a label image of the map; ``cells``: every map cell."""
    if spec.unit is None:
        return None
    kind = spec.unit.value[0]  # type: ignore[index]
    h, w = grid.shape
    r, c = np.divmod(np.arange(h * w), w)
    if kind == "cells":
        out = np.arange(h * w, dtype=np.int64)
    elif kind == "block":
        s = int(spec.unit.value[1])  # type: ignore[index]
        out = (r // s) * (-(-w // s)) + c // s
    else:
        labels = _load_labels(spec.base_dir / str(spec.unit.value[1]), spec,  # type: ignore
                              spec.unit.pos, what="unit image")
        if labels.shape != grid.shape:
            lh, lw = labels.shape
            raise spec.error(f"unit image is {lh} x {lw}, but the map is {h} x {w} (one label "
                             "per map cell)", spec.unit.pos)
        out = labels.ravel().astype(np.int64)
    return np.where(grid.free.ravel(), out, -1)


def location_units(spec: Spec, grid: GridMap, arena: Arena, res: _Resolver
                   ) -> np.ndarray | None:
    """The unit of every location (:func:`cell_units`); a location must lie inside one unit,
    so that "a unit holds a hidden location" is exact (docs/semantics.md, "The unit of k")."""
    units = cell_units(spec, grid)
    if units is None:
        return None
    out = np.empty(arena.n, dtype=np.int64)
    for i in range(arena.n):
        u = np.unique(units[res.cells_of_location(i)])
        if len(u) != 1 or u[0] < 0:
            desc = ("a free cell without a unit label" if (u < 0).any() else
                    f"{len(u)} units")
            raise spec.error(f"the belief unit is finer than the abstraction: location "
                             f"{i} ({_cells_text(res.cells_of_location(i), grid)}) meets {desc};"
                             " every block must lie inside one unit", spec.unit.pos)
        out[i] = u[0]
    return out


def _cells_text(cells: np.ndarray, grid: GridMap) -> str:
    r, c = np.divmod(np.asarray(cells), grid.width)
    return f"rows {r.min()}..{r.max()}, cols {c.min()}..{c.max()}"


# the builder -----------------------------------------------------------------------------------
def effective_speed(speed: int, free_cells: int, block: int | None) -> int:
    """The speed the arena is built with: a player never needs more than ``free_cells - 1``
    elementary steps to reach a cell of its component, so a speed above
    ceil(free_cells / block) (in blocks; ``block`` None for the map itself) gives the same moves
    as that bound (docs/spec-language.md, "agent and target")."""
    cap = max(1, -(-free_cells // (block or 1)))
    return min(int(speed), cap)


def effective_speeds(problem: Problem) -> tuple[int, int]:
    """The agent's and the target's :func:`effective_speed` in ``problem``."""
    n, b = problem.grid.n_free, problem.block
    return (effective_speed(int(problem.spec.agent_speed.value), n, b),  # type: ignore[arg-type]
            effective_speed(int(problem.spec.target_speed.value), n, b))  # type: ignore


def _load_grid(spec: Spec) -> GridMap:
    """The spec's map.  A map given on the command line (``--map``, no position in the spec)
    is reported as the map file's own error, not at the spec's ``map`` line."""
    from synth.inputs import input_problem

    pos = spec.map_path.pos
    map_path = spec.base_dir / str(spec.map_path.value)
    why = input_problem(map_path)  # a stat that never raises (a name too long, no access)
    kind = None if why is None else why.kind
    if pos is None:
        if kind == "missing":
            raise MapError("map file not found (given with --map)", file=str(map_path))
        if kind == "folder":
            raise MapError("the map path is a folder (given with --map)", file=str(map_path))
        if kind == "unreadable":
            raise MapError(f"the map (given with --map): {why}", file=str(map_path))
        return load_map(map_path)
    if kind == "missing":
        raise spec.error(f"map file not found: {map_path}", pos)
    if kind == "folder":
        raise spec.error(f"map path is a folder: {map_path}", pos)
    if kind == "unreadable":
        raise spec.error(f"map {map_path}: {why}", pos)
    return load_map(map_path)


def spec_block(spec: Spec) -> int | None:
    """The unit of a spec's speeds and game grid: S for ``abstraction block S``, 1 for
    ``abstraction blocks "FILE"`` and None without an abstraction."""
    v = None if spec.block is None else spec.block.value
    if v is None:
        return None
    return 1 if isinstance(v, BlocksFile) else int(v)  # type: ignore[arg-type]


def spec_visibility(spec: Spec, grid: GridMap | None = None, agent: int = 0
                    ) -> VisibilityModel:
    """The line of sight of the spec's agent number ``agent`` (its own ``range`` over the
    spec's ``visibility ... range``), with the static sensors checked on ``grid`` when given."""
    vis_model, radius = spec.visibility.value if spec.visibility else ("permissive", None)
    if spec.agents and spec.agents[agent].radius is not None:
        radius = float(spec.agents[agent].radius.value)  # type: ignore[union-attr, arg-type]
    sensors = None if grid is None else spec_sensors(spec, grid)
    return VisibilityModel(vis_model, radius, sensors)  # type: ignore[arg-type]


#: the commands that solve a team's joint game (docs/teams.md); the others refuse a team
TEAM_COMMANDS = ("compile", "solve", "simulate", "check", "main", "play", "explain")


def refuse_team(spec: Spec, command: str) -> None:
    """A clear error (at the second agent) where ``command`` does not handle teams yet."""
    if spec.team:
        solvers = " and ".join(f"`synth {c}`" for c in TEAM_COMMANDS)
        raise spec.error(f"`synth {command}` does not handle a team of agents yet: {solvers} "
                         "solve the team's joint game (docs/teams.md)", spec.agents[1].pos)


def spec_sensors(spec: Spec, grid: GridMap) -> Sensors | None:
    """The spec's cameras and alarms on the map (docs/spec-language.md, "Cameras and alarms"):
    a camera stands on a free map cell, an alarm's cells are free map cells (a rect keeps its
    free ones); a camera without ``range`` sees as far as the agent (``visibility ... range``)."""
    if not spec.cameras and not spec.alarms:
        return None
    res = _Resolver(spec, grid, None, None)
    radius = spec.visibility.value[1] if spec.visibility else None  # type: ignore[index]
    cameras = []
    for cam in spec.cameras:
        c = cam.cell
        h, w = grid.shape
        if not (0 <= c.row < h and 0 <= c.col < w):
            raise spec.error(f"camera at ({c.row}, {c.col}) is outside the map ({h} rows x {w} "
                             "columns)", c.pos)
        if not grid.free[c.row, c.col]:
            raise spec.error(f"camera at ({c.row}, {c.col}) stands on an obstacle: a camera "
                             "needs a free cell", c.pos)
        cameras.append(Camera((c.row, c.col), radius if cam.radius is None else cam.radius))
    alarms: set[tuple[int, int]] = set()
    for cs in spec.alarms:
        flat = np.flatnonzero(res.cell_mask(cs))
        alarms.update((int(r), int(c)) for r, c in zip(*np.divmod(flat, grid.width),
                                                      strict=True))
    return Sensors(tuple(cameras), tuple(sorted(alarms)))


def load_blocks(spec: Spec, grid: GridMap) -> np.ndarray:
    """The label image of ``abstraction blocks "FILE"``, one label per map cell."""
    bf = spec.block.value  # type: ignore[union-attr]
    assert isinstance(bf, BlocksFile)
    labels = _load_labels(spec.base_dir / bf.path, spec, bf.pos, what="block image")
    if labels.shape != grid.shape:
        lh, lw = labels.shape
        raise spec.error(f"block image is {lh} x {lw}, but the map is {grid.height} x "
                         f"{grid.width} (one label per map cell)", bf.pos)
    return labels


def _digest(arr: np.ndarray) -> str:
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(arr, dtype=np.int64).tobytes()).hexdigest()


#: the default of ``$SYNTH_MAX_VIEW_SECONDS``: the longest arena build started (estimated)
MAX_VIEW_SECONDS = 3600.0
LONG_BUILD_SECONDS = 20.0  # an arena build estimated longer than this is announced


def view_budget(spec: Spec, grid: GridMap, visibility, log: Callable[[str], None] | None,
                blocks: int | None = None) -> None:
    """Before an arena is built (not when it is cached): its fields of view, one per free map
    cell, estimated by :func:`~synth.model.visibility.views_seconds` (with ``blocks``, the
    number of blocks of an abstraction, by
    :func:`~synth.model.visibility.block_views_seconds`: most of its views are windowed).  Over
    ``$SYNTH_MAX_VIEW_SECONDS`` (default :data:`MAX_VIEW_SECONDS`) the spec is refused at its
    abstraction (or map) line with the estimate, instead of a build that runs for hours; a long
    build is announced through ``log``."""
    import os

    from synth.model.pool import resolve_workers
    from synth.model.visibility import block_views_seconds, views_seconds

    text = os.environ.get("SYNTH_MAX_VIEW_SECONDS", "")
    try:
        limit = float(text) if text else MAX_VIEW_SECONDS
        if not limit > 0 or limit == float("inf"):
            raise ValueError
    except ValueError:
        raise SynthError(f"SYNTH_MAX_VIEW_SECONDS must be a positive number of seconds, got "
                         f"{text!r}") from None
    workers = resolve_workers()
    est = (views_seconds(grid.free, visibility, grid.n_free) if blocks is None else
           block_views_seconds(grid.free, visibility, grid.n_free, blocks)) / workers
    if est > limit:
        pos = spec.block.pos if spec.block is not None else spec.map_path.pos
        raise spec.error(
            f"building this game's arena takes one field of view per free map cell: "
            f"{grid.n_free:,} cells of the {grid.height} x {grid.width} map, "
            + ("each scanning the map" if blocks is None else
               f"one per block ({blocks:,}) scanning the map and the others a window of it")
            + f", about {_duration(est)} on this machine"
            + (f" with {workers} workers" if workers > 1 else "")
            + f", over the limit of {_duration(limit)} (SYNTH_MAX_VIEW_SECONDS raises it, "
            "SYNTH_WORKERS=N splits the work over N processes; a smaller map or a crop of it "
            "is the way today)", pos)
    if est > LONG_BUILD_SECONDS and log is not None:
        log(f"  building the arena: {grid.n_free:,} fields of view, about {_duration(est)} "
            "(cached for the next run)")


def _duration(seconds: float) -> str:
    if seconds < 10:
        return f"{seconds:.2g} s"
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 172_800:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86_400:.0f} days"


def build_problem(spec: Spec, log: Callable[[str], None] | None = None,
                  command: str | None = None, team_ok: bool = False,
                  joint: bool = True) -> Problem:
    """Load the map, build the arena and the belief game, resolve starts and goals; an arena
    not in the cache is first weighed by :func:`view_budget` (``log``: its announcement).

    A team (several agents) is built for the commands of :data:`TEAM_COMMANDS` only (``command``
    names the caller; the others get :func:`refuse_team`'s error): one arena per agent, its own
    speed and range, and the team's joint positions (:mod:`synth.model.team`).  ``team_ok``:
    an internal caller that solves a team's verdict itself (explain's "one more agent").
    ``joint=False`` (``synth solve --decentralized``): the team's joint game is not built."""
    if spec.team and command not in TEAM_COMMANDS and not team_ok:
        refuse_team(spec, command or "this command")
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    grid = _load_grid(spec)
    seconds["map"] = time.perf_counter() - t0

    block = spec_block(spec)
    blocks_file = spec.block is not None and isinstance(spec.block.value, BlocksFile)
    if block is not None and not blocks_file:
        gh, gw = -(-grid.height // block), -(-grid.width // block)
        if gh * gw < 2:
            raise spec.error(f"block size {block} leaves a single block on the "
                             f"{grid.height} x {grid.width} map; at least 2 locations are "
                             "needed", spec.block.pos)  # type: ignore[union-attr]
    vt = effective_speed(int(spec.target_speed.value), grid.n_free, block)  # type: ignore
    t0 = time.perf_counter()
    # one agent: the spec's agent_speed (which a design change may replace); a team: each's
    given = [a.speed for a in spec.agents] if spec.team else [spec.agent_speed]
    speeds = [effective_speed(int(v.value), grid.n_free, block)  # type: ignore[arg-type]
              for v in given]
    models = [spec_visibility(spec, grid, i) for i in range(len(speeds))]
    arenas = [_arena(spec, grid, va, vt, model, log) for va, model in zip(speeds, models,
                                                                          strict=True)]
    seconds["arena"] = time.perf_counter() - t0
    team = None
    if spec.team:
        from synth.model.team import build_team

        collision = str(spec.collision.value) if spec.collision else "allowed"
        team = build_team([a.name for a in spec.agents], arenas, collision)
    return assemble_problem(spec, grid, arenas[0], models[0], seconds, team=team, joint=joint)


def _arena(spec: Spec, grid: GridMap, va: int, vt: int, visibility: VisibilityModel,
           log: Callable[[str], None] | None) -> Arena:
    """The arena of the spec's abstraction for one agent's speed and line of sight (from the
    cache, or built after :func:`view_budget`)."""
    block = spec_block(spec)
    blocks_file = spec.block is not None and isinstance(spec.block.value, BlocksFile)

    def weighed(build: Callable[[], Arena], blocks: int | None = None) -> Callable[[], Arena]:
        def run() -> Arena:
            view_budget(spec, grid, visibility, log, blocks)
            return build()
        return run

    if blocks_file:
        labels = load_blocks(spec, grid)
        part = label_partition(grid, labels)
        arena = cached_arena(grid, weighed(lambda: partition_arena(grid, part, va, vt,
                                                                   visibility), part.n),
                             "blocks", _digest(part.block_of_free), va, vt, visibility,
                             name=f"{grid.name}/blocks")
    elif block is None:
        arena = cached_arena(grid, weighed(lambda: grid_arena(grid, va, vt, visibility)),
                             "grid", va, vt, visibility, name=grid.name)
    else:
        arena = cached_arena(grid, weighed(lambda: block_arena(grid, block, va, vt,
                                                               visibility),
                                           -(-grid.height // block) * -(-grid.width // block)),
                             "block", block, va, vt, visibility,
                             name=f"{grid.name}/{block}")
    return arena


def assemble_problem(spec: Spec, grid: GridMap, arena: Arena, visibility: VisibilityModel,
                     seconds: dict[str, float] | None = None,
                     regions: np.ndarray | None = None, side: str = "must",
                     units: np.ndarray | None = None, team: Team | None = None,
                     joint: bool = True) -> Problem:
    """The problem of ``spec`` on a given ``arena`` of ``grid`` (starts, goals, the belief
    game); ``regions`` (a region per location) replaces the spec's belief partition, ``units``
    (a unit per location) the spec's ``belief unit``.

    ``side`` is the reading of the goals: ``"must"`` (the default, the agent's side of the
    verdict: a goal holds on the blocks inside S) or ``"may"`` (the optimistic abstraction of
    docs/semantics.md, "Both sides of the verdict": on the blocks meeting S).

    With ``team`` the agent is the team (docs/teams.md): its start is the joint position of the
    agents' starts, and a goal ``always eventually agent in S`` holds where some agent is in S."""
    if side not in ("must", "may"):
        raise ValueError(f"side must be 'must' or 'may', got {side!r}")
    seconds = dict(seconds or {})
    block = spec_block(spec)
    if arena.n < 2:
        pos = spec.block.pos if spec.block is not None else spec.map_path.pos
        if pos is None:
            raise MapError(f"the game on this map has {arena.n} location; at least 2 are "
                           "needed", file=str(grid.source))
        raise spec.error(f"the game has {arena.n} location; at least 2 are needed", pos)

    res = _Resolver(spec, grid, arena, block)
    start_cell = spec.agent_start.single_cell()
    assert start_cell is not None  # checked by the parser
    agent_start = res.start_location(start_cell)
    target_cells = res.cell_mask(spec.target_start)
    if not target_cells.any():
        raise spec.error("the target's start set has no free cell", spec.target_start.pos)
    target_locs = np.flatnonzero(res.meeting(target_cells))
    collision = str(spec.collision.value) if spec.collision else "allowed"
    responsibility = starts = None
    if team is not None:
        starts = _team_starts(spec, res, collision)
        try:
            agent_start = team.index(starts) if joint else starts[0]
        except GameError as exc:  # too many joint positions for the joint game
            hint = (" (its agents have regions of responsibility: `synth solve "
                    "--decentralized`, `synth check` and `synth simulate --decentralized` "
                    "work on the local games)" if any(a.region is not None for a in spec.agents)
                    else " (fewer agents, or a coarser abstraction)")
            raise spec.error(f"the team's joint game is too large: {exc.message}{hint}",
                             spec.agents[-1].pos) from None
        responsibility = _responsibility(spec, res, arena.n)
    goals = []
    for g in spec.goals:
        cells = res.cell_mask(g.cells)
        mask = res.inside(cells) if side == "must" else res.meeting(cells)
        if team is not None:
            mask = mask[team.positions].any(axis=1)
        if not mask.any():
            what = ("free cell" if block is None else "whole block"
                    if arena.fine_shape == arena.shape else f"whole block of size {block}")
            raise spec.error(f"the goal region contains no {what}: the goal could never hold",
                             g.cells.pos)
        goals.append(AgentGoal(g.cells.text, mask, g.pos))
    for cs in spec.regions.values():  # every region is checked, used or not
        res.cell_mask(cs)
    if regions is None:
        regions = _regions(spec, grid, arena, res)
    if units is None:
        units = location_units(spec, grid, arena, res)

    t0 = time.perf_counter()
    game = build_game(arena, k=spec.k, agent_start=agent_start,
                      target_start=target_locs if len(target_locs) > 1 else int(target_locs[0]),
                      regions=regions, collision=collision, units=units,
                      team=team if joint else None)
    seconds["game"] = time.perf_counter() - t0
    sc = start_cell
    if sc.block:
        cells = res.cells_of_location(agent_start)
        sc_cell = divmod(int(cells[0]), grid.width)
    else:
        sc_cell = (sc.row, sc.col)
    return Problem(
        spec=spec, grid=grid, arena=arena, game=game, visibility=visibility,
        objective=spec.objective, k=spec.k, k_live=spec.k_live, goals=goals,
        patrol_window=spec.patrol_k, planner=spec.planner_defaults,
        agent_start_cell=(int(sc_cell[0]), int(sc_cell[1])),
        target_start_mask=target_cells.reshape(grid.shape), seconds=seconds, team=team,
        responsibility=responsibility, team_starts=starts, joint=joint,
    )


def _responsibility(spec: Spec, res: _Resolver, n: int) -> tuple[np.ndarray, ...] | None:
    """The agents' regions of responsibility as location masks (the locations meeting each
    ``in SET``): none given, or one per agent that partition the locations, each holding its
    agent's start (docs/teams.md, "Decentralized synthesis")."""
    given = [a for a in spec.agents if a.region is not None]
    if not given:
        return None
    if len(given) < len(spec.agents):
        missing = next(a for a in spec.agents if a.region is None)
        raise spec.error(f"agent {missing.name} has no region of responsibility (`in SET`), "
                         f"but agent {given[0].name} has one: give every agent one, or none",
                         missing.pos)
    owner = -np.ones(n, dtype=np.int64)
    masks = []
    for i, a in enumerate(spec.agents):
        mask = res.meeting(res.cell_mask(a.region))  # type: ignore[arg-type]
        clash = np.flatnonzero(mask & (owner >= 0))
        if len(clash):
            other = spec.agents[int(owner[clash[0]])].name
            raise spec.error(f"the region of agent {a.name} meets agent {other}'s at "
                             f"{_location_text(res, int(clash[0]))}: regions of "
                             "responsibility must not share a location",
                             a.region.pos)  # type: ignore[union-attr]
        owner[mask] = i
        start = res.start_location(a.start.single_cell())  # type: ignore[arg-type]
        if not mask[start]:
            raise spec.error(f"agent {a.name} starts outside its region of responsibility",
                             a.start.pos)
        mask.setflags(write=False)
        masks.append(mask)
    if (owner < 0).any():
        loc = int(np.flatnonzero(owner < 0)[0])
        raise spec.error(f"no agent is responsible for {_location_text(res, loc)}: the regions "
                         "of responsibility must cover the map's free cells",
                         spec.agents[0].region.pos)  # type: ignore[union-attr]
    return tuple(masks)


def _location_text(res: _Resolver, loc: int) -> str:
    cells = res.cells_of_location(loc)
    r, c = divmod(int(cells[0]), res.grid.width)
    return f"({r}, {c})" if len(cells) == 1 else f"the block of ({r}, {c})"


def _team_starts(spec: Spec, res: _Resolver, collision: str) -> tuple[int, ...]:
    """The locations of the agents' start cells; under ``collision forbidden`` two agents on
    one location is an error at the later agent's start."""
    locs = []
    for a in spec.agents:
        cell = a.start.single_cell()
        assert cell is not None  # checked by the parser
        loc = res.start_location(cell)
        if collision == "forbidden" and loc in locs:
            other = spec.agents[locs.index(loc)].name
            where = "cell" if spec.block is None else "block"
            raise spec.error(f"agent {a.name} starts on the {where} of agent {other} and "
                             "collisions are forbidden (`collision forbidden`)", a.start.pos)
        locs.append(loc)
    return tuple(locs)


def load_problem(path: str | Path) -> Problem:
    """:func:`load_spec` then :func:`build_problem`."""
    return build_problem(load_spec(path))


__all__ = ["AgentGoal", "Problem", "SpecError", "assemble_problem", "build_problem",
           "effective_speed", "effective_speeds", "load_blocks", "load_problem", "spec_block",
           "spec_visibility"]
