"""Counterexample-guided refinement (CEGAR) of the spatial and the belief abstraction.

References: E. Clarke, O. Grumberg, S. Jha, Y. Lu, H. Veith, "Counterexample-guided abstraction
refinement", CAV 2000 (the loop); S. Bharadwaj, R. Dimitrova, U. Topcu, "Synthesis of
Surveillance Strategies via Belief Abstraction", CDC 2018, Algorithm 1 (refining the belief
partition from counterexamples); S. Bharadwaj, R. Ly, B. Wu, R. Tsai, U. Topcu, "Strategy
Synthesis for Surveillance-Evasion Games with Learning-Enabled Visibility Optimization", CDC 2019,
section VI (the spatial abstraction refined here).

One round on a quadtree of blocks (:mod:`synth.refine.quadtree`) and a belief partition (a region
per leaf):

1. the abstract arena of the leaves (:class:`synth.refine.arena.ArenaBuilder`, reusing every
   block that did not change) and the problem of the spec on it
   (:func:`synth.compile.problem.assemble_problem`);
2. solve it (the explicit solver); realizable: stop;
3. the target's counter-tree from a losing initial state (:mod:`synth.explain.counterplay`) and
   what it relies on (:mod:`synth.refine.blame`): split the blamed blocks into quadrants; if no
   block is blamed, split the blamed belief regions (at most 64 regions); if nothing is blamed,
   split every block the counter-tree visits; if no block can be split and no region either, the
   abstraction has reached the fine map along the counterexample: stop.

Every refined game is again an abstraction of the same concrete game (any partition satisfies
the theorem of docs/semantics.md), so a realizable refinement is a concrete win of the spec; k
counts blocks of the refined partition, which only makes the requirement stricter
(docs/refinement.md).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from synth.compile.problem import Problem, assemble_problem, effective_speeds, load_blocks
from synth.errors import SynthError
from synth.explain.counterplay import TargetStrategy, counter_tree, losing_initial_state
from synth.model.arena import Arena, grid_arena
from synth.model.cache import cached_arena
from synth.model.game import MAX_REGIONS
from synth.refine.arena import ArenaBuilder
from synth.refine.blame import FineFacts, agent_alternatives, blame_tree, visited_blocks
from synth.refine.quadtree import Quadtree
from synth.refine.specfile import refined_spec
from synth.solve.explicit import Solution, solve_problem

EXPLICIT_LIMIT = 10_000_000  # states up to which a round is solved (the explicit solver)


@dataclass
class RefineOptions:
    """Limits of the loop: rounds, locations of the refined game, seconds (None: no limit),
    the size of each round's counter-tree, and ``extra_trees``: counter-trees from that many
    further losing states per round (drawn at random, seeded by the round; a quarter of the
    tree limit each), whose spatial blame is split too (more blocks per round, fewer rounds)."""

    max_rounds: int = 60
    max_locations: int | None = None
    seconds: float | None = None
    tree_limit: int = 3000
    extra_trees: int = 0


@dataclass
class RoundReport:
    round: int
    locations: int
    regions: int
    states: int
    realizable: bool
    winning_states: int
    split_blocks: int = 0
    split_regions: int = 0
    why: dict[str, int] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


@dataclass
class Refinement:
    """The loop's result: the last round's problem and solution, the quadtree and the region of
    every leaf, one report per round, and why it stopped."""

    realizable: bool
    problem: Problem
    solution: Solution
    tree: Quadtree
    leaf_regions: np.ndarray
    rounds: list[RoundReport]
    stopped: str
    seconds: float
    fine_speeds: tuple[int, int]
    unit: int | None
    history: list[list] = field(default_factory=list)  # the leaves of every round's quadtree

    def block_labels(self) -> np.ndarray:
        """The leaf of every map cell (-1 on obstacles)."""
        return self.tree.label_grid()

    def region_labels(self) -> np.ndarray:
        lab = self.tree.label_grid()
        return np.where(lab >= 0, self.leaf_regions[np.maximum(lab, 0)], -1)


def _start_tree(problem: Problem) -> Quadtree:
    grid = problem.grid
    if problem.blocks_file is not None:
        tree = Quadtree.from_labels(grid, load_blocks(problem.spec, grid))
        if tree is None:
            raise SynthError("the blocks are not the rectangles of a quadtree; synth refine "
                             "starts from uniform blocks (abstraction block S), no abstraction, "
                             "or a blocks image it wrote", file=str(problem.blocks_file))
        return tree
    return Quadtree.uniform(grid, problem.block or 1)


def _leaf_regions(problem: Problem, tree: Quadtree) -> np.ndarray:
    """The region of every leaf: that of the original location holding the leaf's first cell."""
    grid, arena = problem.grid, problem.arena
    loc_of_cell = -np.ones(grid.height * grid.width, dtype=np.int64)
    if arena.members is None:
        loc_of_cell[arena.coords[:, 0] * grid.width + arena.coords[:, 1]] = np.arange(arena.n)
    else:
        for i, m in enumerate(arena.members):
            loc_of_cell[m] = i
    out = np.empty(tree.n, dtype=np.int64)
    for j, (r0, c0, h, w) in enumerate(tree.leaves):
        sub = np.argwhere(grid.free[r0:r0 + h, c0:c0 + w])[0]
        out[j] = problem.game.regions[loc_of_cell[(r0 + sub[0]) * grid.width + c0 + sub[1]]]
    return _normalized(out)


def _normalized(regions: np.ndarray) -> np.ndarray:
    return np.unique(regions, return_inverse=True)[1].astype(np.int64)


def fine_arena(problem: Problem) -> tuple[Arena, tuple[int, int]]:
    """The concrete arena at the fine speeds (cached like every arena) and those speeds."""
    unit = problem.block or 1
    va, vt = effective_speeds(problem)
    fva, fvt = va * unit, vt * unit
    grid, vm = problem.grid, problem.visibility
    arena = cached_arena(grid, lambda: grid_arena(grid, fva, fvt, vm), "grid", fva, fvt, vm,
                         name=grid.name)
    return arena, (fva, fvt)


def check_refinable(problem: Problem) -> None:
    """Raise :class:`SynthError` (one line, naming the spec) when ``problem`` cannot be refined:
    collisions forbidden (outside the soundness theorem) or a blocks image that is not the
    rectangles of a quadtree."""
    if problem.game.collision != "allowed":
        raise SynthError("synth refine covers the 'allowed' collision rule only: under "
                         "'forbidden' the soundness theorem does not hold (docs/semantics.md)",
                         file=problem.spec.file)
    _start_tree(problem)


def refine(problem: Problem, options: RefineOptions | None = None,
           log: Callable[[str], None] | None = None) -> Refinement:
    """The CEGAR loop of the module docstring from ``problem``'s own abstraction."""
    options = options or RefineOptions()
    log = log or (lambda msg: None)
    t_start = time.perf_counter()
    grid, spec = problem.grid, problem.spec
    check_refinable(problem)
    t0 = time.perf_counter()
    fine, speeds = fine_arena(problem)
    log(f"  the fine arena: {fine.n:,} cells at speeds {speeds[0]} / {speeds[1]} "
        f"({time.perf_counter() - t0:.1f} s)")
    builder = ArenaBuilder(grid, fine)
    tree = _start_tree(problem)
    leaf_regions = _leaf_regions(problem, tree)
    spatial = problem.block is not None
    spec_r, _ = refined_spec(problem, speeds, "refined.blocks.png" if spatial else None, None,
                             spec.base_dir)
    max_locations = options.max_locations or grid.n_free
    rounds: list[RoundReport] = []
    history: list[list] = []
    prev: tuple | None = None
    for i in range(options.max_rounds):
        t0 = time.perf_counter()
        arena, block_of_leaf = builder.arena(tree, f"{grid.name}/refined{i}")
        history.append(list(tree.leaves))
        leaf_of_block = np.empty(arena.n, dtype=np.int64)
        leaf_of_block[block_of_leaf] = np.arange(tree.n)
        regions = leaf_regions[leaf_of_block]
        p_i = assemble_problem(spec_r, grid, arena, problem.visibility, regions=regions)
        t1 = time.perf_counter()
        if p_i.game.n_states > EXPLICIT_LIMIT:
            rep = RoundReport(i, arena.n, p_i.game.n_regions, p_i.game.n_states, False, 0,
                              seconds={"arena": t1 - t0})
            stopped = (f"the refined game has {p_i.game.n_states:,} states, over the explicit "
                       f"solver's limit of {EXPLICIT_LIMIT:,}")
            if prev is None:
                raise SynthError(f"synth refine: {stopped}", file=spec.file)
            rounds.append(rep)
            return _done(False, prev, rounds, stopped, t_start, speeds, problem, history)
        sol = solve_problem(p_i)
        t2 = time.perf_counter()
        rep = RoundReport(i, arena.n, p_i.game.n_regions, p_i.game.n_states,
                          bool(sol.realizable), sol.winning_states,
                          seconds={"arena": t1 - t0, "solve": t2 - t1})
        rounds.append(rep)
        prev = (p_i, sol, tree, leaf_regions)
        head = (f"  round {i}: {arena.n:,} blocks, {p_i.game.n_regions} region"
                f"{'s' if p_i.game.n_regions > 1 else ''}, {p_i.game.n_states:,} states: ")
        if sol.realizable:
            log(head + f"realizable ({sol.winning_states:,} winning states)")
            return _done(True, prev, rounds, "realizable", t_start, speeds, problem, history)
        elapsed = time.perf_counter() - t_start
        if options.seconds is not None and elapsed > options.seconds:
            log(head + "unrealizable; out of time")
            return _done(False, prev, rounds, f"out of time ({options.seconds:g} s)", t_start,
                         speeds, problem, history)
        strategy = TargetStrategy(sol)
        start = losing_initial_state(strategy)
        assert start is not None
        ctree = counter_tree(strategy, start, limit=options.tree_limit)
        cells = [builder.pos[m] for m in arena.members]
        facts = FineFacts(fine, cells)
        blame = blame_tree(p_i.game, facts, ctree, _labels(p_i))
        if options.extra_trees:
            rng = np.random.default_rng(i)
            W = sol.winning
            n = p_i.game.n
            losing = np.argwhere(~W[:, :n])
            for j in rng.choice(len(losing), size=min(options.extra_trees, len(losing)),
                                replace=False):
                a, v = (int(x) for x in losing[j])  # a losing state "seen at v"
                extra = blame_tree(p_i.game, facts, counter_tree(strategy, (a, v),
                                   limit=options.tree_limit // 4), _labels(p_i))
                for b, why in extra.blocks.items():
                    blame.add(b, why)
        leaves = {int(leaf_of_block[b]) for b in blame.blocks}
        leaves = {x for x in leaves if tree.splittable(x)}
        for b, why in blame.blocks.items():
            if tree.splittable(int(leaf_of_block[b])):
                rep.why[why] = rep.why.get(why, 0) + 1
        if not leaves and blame.regions and p_i.game.n_regions < MAX_REGIONS:
            leaf_regions, done = _split_regions(leaf_regions, leaf_of_block, blame.regions)
            rep.split_regions = done
        if not leaves and not rep.split_regions:
            visited = visited_blocks(ctree, arena.n)
            leaves = {int(leaf_of_block[b]) for b in visited}
            leaves = {x for x in leaves if tree.splittable(x)}
            if leaves:
                rep.why["visited by the counter-plays (nothing else blamed)"] = len(leaves)
            else:
                leaves = {int(leaf_of_block[b]) for b in agent_alternatives(p_i.game, ctree)}
                leaves = {x for x in leaves if tree.splittable(x)}
                if leaves:
                    rep.why["an agent move of the counter-plays ends in it (nothing else "
                            "blamed)"] = len(leaves)
        rep.seconds["blame"] = time.perf_counter() - t2
        if not leaves and not rep.split_regions:
            log(head + "unrealizable; nothing left to refine along the counterexample")
            return _done(False, prev, rounds, "every block the counter-plays visit or the "
                         "agent could move to from them is a single map cell, and no belief "
                         "region is blamed: the counterexample is concrete in its blocks (the "
                         "rest of the map may still be coarse)", t_start, speeds, problem,
                         history)
        if leaves:
            new_tree, _ = tree.split(leaves)
            if new_tree.n > max_locations:
                log(head + f"unrealizable; the next round would have {new_tree.n:,} blocks")
                return _done(False, prev, rounds, f"the next refinement would have "
                             f"{new_tree.n:,} blocks, over the limit of {max_locations:,}",
                             t_start, speeds, problem, history)
            leaf_regions = _inherit(tree, new_tree, leaf_regions)
            tree = new_tree
            rep.split_blocks = len(leaves)
        log(head + f"unrealizable; split {rep.split_blocks} blocks, {rep.split_regions} "
            f"regions ({rep.seconds['arena'] + rep.seconds['solve'] + rep.seconds['blame']:.1f}"
            " s)")
        builder.forget(tree.leaves)
    assert prev is not None
    return _done(False, prev, rounds, f"{options.max_rounds} rounds", t_start, speeds,
                 problem, history)


def _labels(p: Problem) -> list[tuple[np.ndarray, int]]:
    """The surveillance labels of the objective: (p_k, k) for G p_k and GF p_k'."""
    out = []
    if p.objective in ("G", "G+GF"):
        out.append((p.game.p(p.k), p.k))
    if p.objective in ("GF", "G+GF"):
        assert p.k_live is not None
        out.append((p.game.p(p.k_live), p.k_live))
    return out


def _inherit(old: Quadtree, new: Quadtree, leaf_regions: np.ndarray) -> np.ndarray:
    """Every new leaf keeps the region of the old leaf that holds it."""
    lab = old.label_grid()
    out = np.empty(new.n, dtype=np.int64)
    for j, (r0, c0, h, w) in enumerate(new.leaves):
        sub = lab[r0:r0 + h, c0:c0 + w]
        out[j] = leaf_regions[sub[sub >= 0][0]]
    return out


def _split_regions(leaf_regions: np.ndarray, leaf_of_block: np.ndarray,
                   splits: list[tuple[int, np.ndarray]]) -> tuple[np.ndarray, int]:
    """Split region q into its locations ``inside`` and the rest, for each (q, inside), while
    there are fewer than 64 regions; returns the new regions and how many splits were made."""
    out = leaf_regions.copy()
    done = 0
    for q, inside in splits:
        if len(np.unique(out)) >= MAX_REGIONS:
            break
        leaves = leaf_of_block[inside]
        members = out == q
        if not members.any() or members.sum() == len(leaves) or not (out[leaves] == q).all():
            continue
        out[leaves] = out.max() + 1
        done += 1
    return _normalized(out), done


def _done(realizable: bool, prev: tuple, rounds: list[RoundReport], stopped: str,
          t_start: float, speeds: tuple[int, int], problem: Problem,
          history: list[list]) -> Refinement:
    p_i, sol, tree, leaf_regions = prev
    return Refinement(realizable, p_i, sol, tree, leaf_regions, rounds, stopped,
                      time.perf_counter() - t_start, speeds,
                      None if problem.block is None else (problem.block or 1),
                      history[:len(rounds)])


__all__ = ["RefineOptions", "Refinement", "RoundReport", "check_refinable", "refine"]
