"""The arena of a surveillance game: locations L and who can move where (paper section II-B).

An :class:`Arena` is the part of the surveillance game G = (S, s_init, delta, vis) that does not
depend on the belief: the locations (cells of the grid, or blocks of an abstraction, section VI),
the agent's and the target's one-step move relations succ_a and succ_t (the target moves first,
then the agent; moves do not depend on the other player's position), and the symmetric visibility
predicate vis between locations.

Relations are boolean scipy CSR matrices over location indices; ``vis`` is a dense boolean matrix.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from synth.errors import GameError
from synth.model.grid import GridMap
from synth.model.moves import reach_within
from synth.model.visibility import VisibilityModel, visibility_table


@dataclass(frozen=True, eq=False)
class Arena:
    """Locations, move relations and visibility of a surveillance game.

    * ``coords[i]`` is the (row, col) of location i on the game grid of shape ``shape`` (the map
      itself, or the block grid of an abstraction).
    * ``agent_moves[i, j]`` iff the agent may move from i to j in one step; ``target_moves`` alike.
    * ``vis[i, j]`` iff a player at i sees j: symmetric, unless ``sensed``; then ``vis[i, j]``
      iff the team of the agent at i and the static sensors sees j (docs/semantics.md, "Static
      sensors"), and the sensors' part is not symmetric.
    * ``members``: for an abstraction, ``members[i]`` are the flat fine-map indices of the free
      cells of block i (``fine_shape`` is the fine map's shape); ``None`` for a concrete arena.
    """

    shape: tuple[int, int]
    coords: np.ndarray
    agent_moves: sp.csr_matrix
    target_moves: sp.csr_matrix
    vis: np.ndarray
    name: str = "arena"
    block: int = 1
    fine_shape: tuple[int, int] | None = None
    members: tuple[np.ndarray, ...] | None = field(default=None, repr=False)
    sensed: bool = False

    def __post_init__(self) -> None:
        n = len(self.coords)
        for nm, m in (("agent_moves", self.agent_moves), ("target_moves", self.target_moves)):
            if m.shape != (n, n):
                raise GameError(f"{nm} has shape {m.shape}, expected {(n, n)}")
        if self.vis.shape != (n, n) or self.vis.dtype != np.bool_:
            raise GameError("vis must be a boolean n x n matrix")
        if not self.sensed and not np.array_equal(self.vis, self.vis.T):
            raise GameError("visibility must be symmetric")
        if n and (self.target_moves.sum(axis=1) == 0).any():
            raise GameError("every location needs at least one target move (staying)")
        self.vis.setflags(write=False)
        self.coords.setflags(write=False)

    @property
    def n(self) -> int:
        return len(self.coords)

    def location_of(self, row: int, col: int) -> int:
        """Index of the location at game-grid cell (row, col); -1 if none (obstacle/outside).
        For non-uniform blocks (the game grid is the map) every free cell names its block."""
        lookup = self._lookup()
        if not (0 <= row < self.shape[0] and 0 <= col < self.shape[1]):
            return -1
        return int(lookup[row * self.shape[1] + col])

    def _lookup(self) -> np.ndarray:
        cached = self.__dict__.get("_lookup_cache")
        if cached is None:
            cached = -np.ones(self.shape[0] * self.shape[1], dtype=np.int64)
            cached[self.coords[:, 0] * self.shape[1] + self.coords[:, 1]] = np.arange(self.n)
            if self.members is not None and self.fine_shape == self.shape:
                # non-uniform blocks: the game grid is the map, every cell names its block
                for i, m in enumerate(self.members):
                    cached[m] = i
            object.__setattr__(self, "_lookup_cache", cached)
        return cached

    def free_grid(self) -> np.ndarray:
        """Boolean grid of the game-grid cells that are locations."""
        out = np.zeros(self.shape, dtype=bool)
        out[self.coords[:, 0], self.coords[:, 1]] = True
        return out

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Compact arrays for serialisation (see :mod:`synth.model.serialize`)."""
        am, tm = self.agent_moves.tocsr(), self.target_moves.tocsr()
        out = {
            "arena_shape": np.asarray(self.shape),
            "arena_coords": self.coords,
            "arena_agent_ptr": am.indptr, "arena_agent_idx": am.indices,
            "arena_target_ptr": tm.indptr, "arena_target_idx": tm.indices,
            "arena_vis": np.packbits(self.vis, axis=1),
            "arena_block": np.asarray(self.block),
            "arena_sensed": np.asarray(self.sensed),
        }
        if self.members is not None:
            out["arena_fine_shape"] = np.asarray(self.fine_shape)
            out["arena_members_ptr"] = np.cumsum([0] + [len(m) for m in self.members])
            out["arena_members"] = (
                np.concatenate(self.members) if self.members else np.zeros(0, np.int64)
            )
        return out

    @classmethod
    def from_arrays(cls, d: dict[str, np.ndarray], name: str = "arena") -> Arena:
        n = len(d["arena_coords"])

        def csr(ptr: np.ndarray, idx: np.ndarray) -> sp.csr_matrix:
            return sp.csr_matrix((np.ones(len(idx), bool), idx, ptr), shape=(n, n))

        members = None
        fine_shape = None
        if "arena_members" in d:
            ptr = d["arena_members_ptr"]
            members = tuple(d["arena_members"][ptr[i] : ptr[i + 1]] for i in range(n))
            fine_shape = tuple(int(x) for x in d["arena_fine_shape"])
        return cls(
            shape=tuple(int(x) for x in d["arena_shape"]),  # type: ignore[arg-type]
            coords=np.asarray(d["arena_coords"]),
            agent_moves=csr(d["arena_agent_ptr"], d["arena_agent_idx"]),
            target_moves=csr(d["arena_target_ptr"], d["arena_target_idx"]),
            vis=np.unpackbits(d["arena_vis"], axis=1, count=n).astype(bool),
            name=name,
            block=int(d["arena_block"]),
            fine_shape=fine_shape,  # type: ignore[arg-type]
            members=members,
            sensed=bool(d["arena_sensed"]) if "arena_sensed" in d else False,
        )


def check_speeds(agent_speed: int, target_speed: int) -> None:
    if agent_speed < 1 or target_speed < 1:
        raise GameError(f"speeds must be >= 1 (agent {agent_speed}, target {target_speed})")


def grid_arena(
    grid: GridMap,
    agent_speed: int,
    target_speed: int,
    visibility: VisibilityModel | None = None,
) -> Arena:
    """The concrete arena of a grid map: locations are the free cells (paper II-A)."""
    check_speeds(agent_speed, target_speed)
    cells = grid.free_cells()
    coords = np.stack(np.divmod(cells, grid.width), axis=1).astype(np.int64)
    table = visibility_table(grid.free, visibility)
    return Arena(
        shape=grid.shape,
        coords=coords,
        agent_moves=reach_within(grid.free, agent_speed),
        target_moves=reach_within(grid.free, target_speed),
        vis=table.matrix(),
        name=grid.name,
        sensed=bool(visibility is not None and visibility.sensed),
    )
