"""The abstraction's rules (paper section VI) checked on the fine map, cell by cell.

Reference: S. Bharadwaj, R. Ly, B. Wu, R. Tsai, U. Topcu, "Strategy Synthesis for
Surveillance-Evasion Games with Learning-Enabled Visibility Optimization", CDC 2019, section VI.

The simulation argument of docs/semantics.md rests on three facts about the abstract arena, each a
finite statement about the fine map that is checked here on every case, from the fine arena (moves
at the concrete speeds, the fine visibility) by sparse counting, independently of how
:func:`synth.model.abstraction.partition_arena` (or :mod:`synth.refine.arena`) built the
abstraction, for any partition of the free cells into blocks (uniform or not):

* agent ("for all"): for every abstract move A -> A' and every free cell a of A, some concrete
  move of a ends in A';
* target ("exists"): every concrete target move t -> t' is covered by the abstract move
  block(t) -> block(t');
* visibility ("for all"): where vis_psi(A, T), every free a in A sees every free t in T.

A violation is a concrete witness (the cells and blocks where the rule fails).  These are the
directions soundness needs; the other directions (the abstraction is as fine as the rules allow)
are reported as ``missing`` moves or pairs, a matter of precision.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from synth.check.claims import EXHAUSTIVE, ClaimResult
from synth.model.abstraction import blocks_of_cells
from synth.model.arena import Arena
from synth.model.grid import GridMap

RULE_NAMES = ("abstraction rule: agent moves (for all cells of the block)",
              "abstraction rule: target moves (some cell of the block)",
              "abstraction rule: visibility (for all pairs of cells)")


def membership(block_of: np.ndarray, n_blocks: int) -> sp.csr_matrix:
    """P[l, B] = 1 iff fine location l lies in block B."""
    n = len(block_of)
    return sp.csr_matrix((np.ones(n, dtype=np.int64), (np.arange(n), block_of)),
                         shape=(n, n_blocks))


def _cell(fine: GridMap, fine_arena: Arena, loc: int) -> list[int]:
    return [int(x) for x in fine_arena.coords[loc]]


def agent_rule(abstract: Arena, fine: GridMap, fine_arena: Arena, block_of: np.ndarray
               ) -> ClaimResult:
    """Every abstract agent move can be made from every cell of its block."""
    t0 = time.perf_counter()
    P = membership(block_of, abstract.n)
    reach = (fine_arena.agent_moves.astype(np.int64) @ P) > 0  # (fine cell, block)
    covered = (P.T @ reach.astype(np.int64)).toarray()  # cells of A reaching B
    sizes = np.bincount(block_of, minlength=abstract.n)
    moves = abstract.agent_moves.tocoo()
    ok = covered[moves.row, moves.col] == sizes[moves.row]
    exact = covered == sizes[:, None]
    res = ClaimResult(RULE_NAMES[0], EXHAUSTIVE,
                      held=bool(ok.all()), method="fine agent moves counted per block",
                      cases={"cell_moves": int(sizes[moves.row].sum())},
                      violations=int((~ok).sum()),
                      details={"missing_moves": int(exact.sum() - ok.sum())})
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        A, B = int(moves.row[i]), int(moves.col[i])
        cells = np.flatnonzero(block_of == A)
        stuck = int(cells[~reach[cells][:, [B]].toarray().ravel()][0])
        res.counter_play = {"abstract_move": [[int(x) for x in abstract.coords[A]],
                                              [int(x) for x in abstract.coords[B]]],
                            "cell_without_move": _cell(fine, fine_arena, stuck)}
    res.seconds = time.perf_counter() - t0
    return res


def target_rule(abstract: Arena, fine: GridMap, fine_arena: Arena, block_of: np.ndarray
                ) -> ClaimResult:
    """Every concrete target move is covered by an abstract one."""
    t0 = time.perf_counter()
    tm = fine_arena.target_moves.tocoo()
    have = abstract.target_moves.toarray()
    ok = have[block_of[tm.row], block_of[tm.col]]
    P = membership(block_of, abstract.n)
    some = (P.T @ fine_arena.target_moves.astype(np.int64) @ P).toarray() > 0
    res = ClaimResult(RULE_NAMES[1], EXHAUSTIVE,
                      held=bool(ok.all()), method="fine target moves mapped to blocks",
                      cases={"cell_moves": int(tm.nnz)}, violations=int((~ok).sum()),
                      details={"extra_moves": int((have & ~some).sum())})
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        res.counter_play = {"concrete_move": [_cell(fine, fine_arena, int(tm.row[i])),
                                              _cell(fine, fine_arena, int(tm.col[i]))]}
    res.seconds = time.perf_counter() - t0
    return res


def visibility_rule(abstract: Arena, fine: GridMap, fine_arena: Arena, block_of: np.ndarray
                    ) -> ClaimResult:
    """Abstract visibility only where every fine pair sees each other."""
    t0 = time.perf_counter()
    nb = abstract.n
    order = np.argsort(block_of, kind="stable")
    starts = np.searchsorted(block_of[order], np.arange(nb))
    sizes = np.bincount(block_of, minlength=nb)
    seen = np.zeros((nb, nb), dtype=np.int64)  # visible fine pairs between blocks
    for A in range(nb):
        rows = fine_arena.vis[order[starts[A]:starts[A] + sizes[A]]][:, order]
        seen[A] = np.add.reduceat(rows.sum(axis=0, dtype=np.int64), starts)
    full = sizes[:, None] * sizes[None, :]
    claimed = abstract.vis
    ok = seen[claimed] == full[claimed]
    res = ClaimResult(RULE_NAMES[2], EXHAUSTIVE,
                      held=bool(ok.all()), method="fine visibility counted per block pair",
                      cases={"cell_pairs": int(full[claimed].sum())},
                      violations=int((~ok).sum()),
                      details={"missing_pairs": int(((seen == full) & ~claimed).sum())})
    if not ok.all():
        A, T = (int(x) for x in np.argwhere(claimed & (seen < full))[0])
        a_cells = np.flatnonzero(block_of == A)
        t_cells = np.flatnonzero(block_of == T)
        blind = np.argwhere(~fine_arena.vis[np.ix_(a_cells, t_cells)])[0]
        res.counter_play = {"abstract_pair": [[int(x) for x in abstract.coords[A]],
                                              [int(x) for x in abstract.coords[T]]],
                            "blind_cells": [_cell(fine, fine_arena, int(a_cells[blind[0]])),
                                            _cell(fine, fine_arena, int(t_cells[blind[1]]))]}
    res.seconds = time.perf_counter() - t0
    return res


def rule_claims(abstract: Arena, fine: GridMap, fine_arena: Arena) -> list[ClaimResult]:
    """The three rules, each an exhaustive claim, for any partition (:func:`blocks_of_cells`)."""
    block_of = blocks_of_cells(abstract, fine)
    return [rule(abstract, fine, fine_arena, block_of)
            for rule in (agent_rule, target_rule, visibility_rule)]
