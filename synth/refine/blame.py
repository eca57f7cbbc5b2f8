"""What a counterexample relies on: the blocks to split and the belief regions to split.

A counter-tree (:func:`synth.explain.counterplay.counter_tree`) is a set of abstract plays the
target forces.  Each *escape* (from (A, w) the target moves into hiding, its hidden successor
blocks H) relies on the abstraction where the abstraction is coarser than the map:

* **visibility "for all"**: a block T' of H is hidden from A abstractly, but some fine cell of A
  sees some fine cell of T' (``partial``): splitting T' (and A, when it has more than one cell)
  lets the parts that do see each other be seen;
* **target "exists"**: the move S -> T' from a block S of gamma(w) is made by some, not every,
  cell of S: splitting S takes the move away from the cells that cannot make it.

Escapes that rely on neither are concrete in these respects (T' is hidden from every cell of A
and every cell of S reaches it).  Then the violation itself may rely on the *belief partition*
(S. Bharadwaj, R. Dimitrova, U. Topcu, "Synthesis of Surveillance Strategies via Belief
Abstraction", CDC 2018, Algorithm 1): after the escape the abstract belief is alpha(E), the
regions meeting the hidden successors E; where p_k fails at (A', alpha(E)) but holds for E
itself (|E minus V(A')| <= k), the regions of alpha(E) that are not inside E make the belief too
coarse, and each is split into its part inside E and the rest.

When nothing is blamed but the spec is still unrealizable, the blocks the counter-plays visit
are split (:func:`visited_blocks`), and where those are single cells, the blocks the agent could
move to from them (:func:`agent_alternatives`), so the abstraction keeps moving towards the fine
map.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from synth.explain.counterplay import CounterTree, Escape
from synth.model.arena import Arena
from synth.model.game import BeliefGame


@dataclass
class Blame:
    """Blocks (abstract locations) to split, with the reason for each, and belief splits as
    (region, set of locations inside E) pairs."""

    blocks: dict[int, str] = field(default_factory=dict)
    regions: list[tuple[int, np.ndarray]] = field(default_factory=list)
    escapes: int = 0
    concrete_escapes: int = 0

    def add(self, block: int, why: str) -> None:
        self.blocks.setdefault(int(block), why)


class FineFacts:
    """The fine map's visibility and target moves, asked per pair of blocks."""

    def __init__(self, fine: Arena, cell_pos: list[np.ndarray]) -> None:
        self.vis = fine.vis
        self.tm = fine.target_moves.tocsr()
        self.cells = cell_pos  # positions of every block's cells among the fine locations

    def visible_pairs(self, A: int, T: int) -> int:
        return int(self.vis[np.ix_(self.cells[A], self.cells[T])].sum())

    def cells_reaching(self, S: int, T: int) -> int:
        """How many cells of block S have a fine target move into block T."""
        sub = self.tm[self.cells[S]][:, self.cells[T]]
        return int((sub.getnnz(axis=1) > 0).sum())


def spatial_blame(game: BeliefGame, facts: FineFacts, esc: Escape, blame: Blame,
                  source_limit: int = 64) -> bool:
    """Blame the blocks of one escape (module docstring); True if any was blamed."""
    arena = game.arena
    A = esc.agent
    found = False
    src = np.flatnonzero(game.gamma(esc.value))
    tm = arena.target_moves
    for T2 in esc.hidden.tolist():
        if facts.visible_pairs(A, T2) > 0:
            blame.add(T2, "partly visible from the agent's block")
            if len(facts.cells[A]) > 1:
                blame.add(A, "sees part of a block it is counted blind to")
            found = True
        if len(src) <= source_limit:
            for S in src.tolist():
                if tm[S, T2] and len(facts.cells[S]) > 1 and \
                        facts.cells_reaching(S, T2) < len(facts.cells[S]):
                    blame.add(S, "the target's move out of it is made by some of its cells")
                    found = True
    return found


def belief_blame(game: BeliefGame, esc: Escape, labels: list[tuple[np.ndarray, int]],
                 blame: Blame) -> bool:
    """Blame the belief regions of one escape (module docstring) for the surveillance labels
    ``labels`` ((p_k matrix, k) pairs): where some best defence A' after the escape fails a
    label abstractly while the exact successors E would keep it.  True if any was blamed."""
    n = game.n
    E = np.zeros(n, dtype=bool)
    E[esc.hidden] = True
    vis = game.arena.vis
    replies = esc.replies
    exact_hidden = (E[None, :] & ~vis[replies]).sum(axis=1)
    if not any((~label[replies, esc.value_next] & (exact_hidden <= k)).any()
               for label, k in labels):
        return False
    found = False
    for q in game.belief_regions(esc.value_next):
        inside = (game.regions == q) & E
        if inside.any() and not (inside == (game.regions == q)).all():
            blame.regions.append((q, np.flatnonzero(inside)))
            found = True
    return found


def blame_tree(game: BeliefGame, facts: FineFacts, tree: CounterTree,
               labels: list[tuple[np.ndarray, int]]) -> Blame:
    """Blame every escape of the counter-tree: spatially first; the belief partition, for the
    surveillance labels ``labels``, for the escapes that rely on no block (module
    docstring)."""
    blame = Blame()
    for esc in tree.escapes:
        blame.escapes += 1
        if spatial_blame(game, facts, esc, blame):
            continue
        blame.concrete_escapes += 1
        belief_blame(game, esc, labels, blame)
    return blame


def visited_blocks(tree: CounterTree, n: int) -> set[int]:
    """Every agent and target location the counter-tree's states visit (the target's where it
    is seen, the hidden successors where it escapes); ``n`` the number of locations."""
    out = set()
    for r in tree.rounds:
        out.update((int(r.agent), int(r.agent_next)))
        out.update(int(v) for v in (r.value, r.value_next) if v < n)
    for esc in tree.escapes:
        out.update(int(x) for x in esc.hidden)
    return out


def agent_alternatives(game: BeliefGame, tree: CounterTree) -> set[int]:
    """Every block an agent move from an agent location of the counter-tree ends in: where
    the counter-plays' own blocks are single cells, the agent's other options still pass
    through coarse blocks, from which the "for all" rule under-approximates its moves."""
    out: set[int] = set()
    agents = {int(r.agent) for r in tree.rounds} | {int(r.agent_next) for r in tree.rounds}
    for a in agents:
        out.update(int(x) for x in game.agent_successors(a))
    return out
