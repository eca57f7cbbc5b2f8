"""The target's counter-strategy of the "may" abstraction, played out on the fine map.

Reference: L. de Alfaro, P. Roy, "Solving games via three-valued abstraction refinement",
CONCUR 2007 (a loss in the abstraction that favours the player is a loss in the concrete game);
docs/semantics.md, "Both sides of the verdict" (the relation and the proof used here).

From a losing initial state of the may game G^+ the target's strategy (its ranks) is copied onto
the concrete belief game G on the fine map (fine moves at the fine speeds, fine visibility, the
belief partition pulled back, the spec's label p_k in its own units).  The concrete play keeps
an abstract *companion* (A, w) of G^+ related to the concrete state (a, v) by

    (a, v) ~+ (A, w)  iff  a in A, and gamma(v) meets the block T when w is "seen at T",
                           and gamma(v) contains gamma(w) when w is a belief.

One round: the abstract target picks w' (:meth:`TargetStrategy.move`); the concrete target
realizes it from a cell of gamma(v) (a cell t' of T' reached from a cell of T, which the "for
all" target rule guarantees, or the hidden successors when w' is a belief); the concrete agent
plays its best defence, the fine move whose block has the highest rank in G^+ (every fine move
is a "may" move of its blocks); the companion follows.  Every step is checked on the fine map:
the relation holds, every move is a fine move, and the play ends where the concrete label
fails (safety objectives).  A play that breaks a check is reported as not validated, never as
a proof.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from synth.compile.problem import Problem
from synth.explain.counterplay import TargetStrategy, losing_initial_state
from synth.model.arena import Arena
from synth.solve.explicit import Solution


@dataclass
class ConcreteRound:
    """One concrete round: the agent's cell, the knowledge (a cell, or -1 with a belief), the
    target's cell after its move (where it actually went), and the agent's next cell."""

    agent: tuple[int, int]
    seen: tuple[int, int] | None
    target_next: tuple[int, int]
    seen_next: bool
    agent_next: tuple[int, int]


@dataclass
class ConcreteCounterPlay:
    """A counter-play on the fine map (module docstring).  ``validated``: every check held and
    the concrete label failed at the end; ``problems`` names the first check that broke."""

    rounds: list[ConcreteRound]
    validated: bool
    ends: str
    hidden_units: int
    k: int
    problems: list[str] = field(default_factory=list)
    start: tuple[tuple[int, int], tuple[int, int] | None] | None = None
    final_belief: np.ndarray | None = field(default=None, repr=False)  # cells (map mask)

    def to_json(self) -> dict:
        return {"validated": self.validated, "ends": self.ends, "rounds": len(self.rounds),
                "hidden_units_at_end": self.hidden_units, "k": self.k,
                "agent": [list(r.agent) for r in self.rounds]
                + ([list(self.rounds[-1].agent_next)] if self.rounds else []),
                "target": [list(r.target_next) for r in self.rounds],
                "problems": self.problems}


class FineGame:
    """The concrete belief game on the fine map, for one play: knowledge as a cell mask."""

    def __init__(self, fine: Arena, cell_regions: np.ndarray, cell_units: np.ndarray) -> None:
        self.fine = fine
        self.regions = cell_regions  # region of every fine location (free-cell order)
        self.units = cell_units

    def alpha_gamma(self, hidden: np.ndarray) -> np.ndarray:
        """gamma(alpha(H)): the union of the regions meeting the cells H (a mask)."""
        return np.isin(self.regions, np.unique(self.regions[hidden]))

    def hidden_units(self, agent: int, knowledge: np.ndarray) -> int:
        h = knowledge & ~self.fine.vis[agent]
        return len(np.unique(self.units[h]))

    def target_successors(self, knowledge: np.ndarray) -> np.ndarray:
        tm = self.fine.target_moves
        rows = np.flatnonzero(knowledge)
        out = np.zeros(self.fine.n, dtype=bool)
        out[np.unique(tm[rows].indices)] = True
        return out


def concrete_counterplay(may: Problem, solution: Solution, fine: Arena, cells: np.ndarray,
                         cell_units: np.ndarray, agent_cell: int, max_rounds: int = 200
                         ) -> ConcreteCounterPlay | None:
    """Copy the target's strategy of the may game ``may`` (solved: ``solution``) onto the fine
    map from the concrete initial state related to its first losing initial state.  ``fine`` is
    the concrete arena (locations = ``cells``, the map's free cells in order), ``cell_units``
    the unit of every fine location, ``agent_cell`` the agent's concrete start (a fine index).
    None when the may game has no losing initial state."""
    strategy = TargetStrategy(solution)
    start = losing_initial_state(strategy)
    if start is None:
        return None
    game, arena = may.game, may.arena
    width = may.grid.width
    block_of = np.empty(fine.n, dtype=np.int64)
    for b, m in enumerate(arena.members):
        block_of[np.searchsorted(cells, m)] = b
    cell_regions = game.regions[block_of]
    fg = FineGame(fine, cell_regions, cell_units)
    members = [block_of == b for b in range(arena.n)]

    def rc(i: int) -> tuple[int, int]:
        return divmod(int(cells[i]), width)

    # the concrete initial knowledge related to the abstract start (A0, w0)
    A, w = start
    a = agent_cell
    problems: list[str] = []
    if block_of[a] != A:
        problems.append("the agent's start cell is not in the abstract start block")
    tstart = np.flatnonzero(may.target_start_mask.ravel()[cells])
    vis_a = fine.vis[a]
    if w < game.n:  # "seen at T": a start cell of T (seen, or hidden within the belief)
        inside = tstart[block_of[tstart] == w]
        seen_start = inside[vis_a[inside]]
        if len(tstart) == 1 or len(seen_start):
            t = int(seen_start[0] if len(seen_start) else inside[0])
            knowledge = np.zeros(fine.n, dtype=bool)
            knowledge[t] = True
            seen = t
        else:
            knowledge = fg.alpha_gamma(tstart[~vis_a[tstart]])
            seen = -1
    else:
        hidden = tstart[~vis_a[tstart]]
        knowledge = fg.alpha_gamma(hidden) if len(hidden) else np.zeros(fine.n, dtype=bool)
        seen = -1
    rounds: list[ConcreteRound] = []
    k = may.k
    start_json = (rc(a), None if seen < 0 else rc(seen))
    goal = strategy.memory(A, w)
    for _ in range(max_rounds):
        if not _related(game, members, A, w, knowledge):
            problems.append(f"round {len(rounds)}: the concrete state left the relation")
            break
        hid = fg.hidden_units(a, knowledge)
        if hid > k:
            return ConcreteCounterPlay(rounds, not problems, "violation", hid, k, problems,
                                       start_json, knowledge)
        if strategy.violated(A, w):
            problems.append(f"round {len(rounds)}: the abstract label fails, the concrete one "
                            f"holds ({hid} <= {k} hidden units)")
            break
        w2, goal = strategy.move(A, w, goal)
        succ = fg.target_successors(knowledge)
        hidden_succ = succ & ~fine.vis[a]
        if w2 < game.n:  # the target goes to the block T' = w2
            src = knowledge & members[w] if w < game.n else knowledge
            reach = fg.target_successors(src) & members[w2]
            if not reach.any():
                problems.append(f"round {len(rounds)}: no fine target move realizes the "
                                "abstract one")
                break
            hid_reach = np.flatnonzero(reach & hidden_succ)
            t2 = int(hid_reach[0] if len(hid_reach) else np.flatnonzero(reach)[0])
            seen_next = bool(fine.vis[a, t2])
        else:
            hid_cells = np.flatnonzero(hidden_succ)
            if not len(hid_cells):
                problems.append(f"round {len(rounds)}: the abstract target hides, the concrete "
                                "one cannot")
                break
            t2 = int(hid_cells[0])
            seen_next = False
        if seen_next:
            knowledge2 = np.zeros(fine.n, dtype=bool)
            knowledge2[t2] = True
        else:
            knowledge2 = fg.alpha_gamma(np.flatnonzero(hidden_succ))
        # the agent's best defence: the fine move into the block of highest rank
        succ_a = fine.agent_moves.indices[fine.agent_moves.indptr[a]:fine.agent_moves.indptr[a + 1]]
        ranks = strategy.rank[block_of[succ_a], w2]
        best = succ_a[ranks == ranks.max()]
        a2 = a if a in best else int(best[0])
        rounds.append(ConcreteRound(rc(a), None if seen < 0 else rc(seen), rc(t2), seen_next,
                                    rc(a2)))
        old_rank = strategy.rank[A, w]
        A, w, a, knowledge, seen = int(block_of[a2]), int(w2), a2, knowledge2, (
            t2 if seen_next else -1)
        if strategy.rank[A, w] < old_rank:
            goal = strategy.memory(A, w, goal)
    else:
        problems.append(f"cut after {max_rounds} rounds (a loop of a liveness objective is "
                        "not validated concretely)")
        return ConcreteCounterPlay(rounds, False, "cut", fg.hidden_units(a, knowledge), k,
                                   problems, start_json, knowledge)
    return ConcreteCounterPlay(rounds, False, "broken", fg.hidden_units(a, knowledge), k,
                               problems, start_json, knowledge)


def _related(game, members: list[np.ndarray], A: int, w: int, knowledge: np.ndarray) -> bool:
    """gamma(v) meets T for w = "seen at T"; gamma(v) contains gamma(w) for a belief w."""
    if w < game.n:
        return bool((knowledge & members[w]).any())
    locs = np.flatnonzero(game.gamma(w))
    return all(bool(knowledge[members[b]].all()) for b in locs)


__all__ = ["ConcreteCounterPlay", "ConcreteRound", "concrete_counterplay"]
