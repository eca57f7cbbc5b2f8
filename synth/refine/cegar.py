"""Counterexample-guided refinement (CEGAR) with both sides of the verdict.

References: E. Clarke, O. Grumberg, S. Jha, Y. Lu, H. Veith, "Counterexample-guided abstraction
refinement", CAV 2000 (the loop); L. de Alfaro, P. Roy, "Solving games via three-valued
abstraction refinement", CONCUR 2007, and T. Henzinger, R. Jhala, R. Majumdar,
"Counterexample-guided control", ICALP 2003 (may and must abstractions of a game, refined where
they disagree); S. Bharadwaj, R. Dimitrova, U. Topcu, "Synthesis of Surveillance Strategies via
Belief Abstraction", CDC 2018, Algorithm 1 (refining the belief partition); S. Bharadwaj, R. Ly,
B. Wu, R. Tsai, U. Topcu, CDC 2019, section VI (the spatial abstraction refined here).

Each round, on a quadtree of blocks (:mod:`synth.refine.quadtree`), solves two abstract games of
the **user's requirement** (k counted in the spec's own unit, docs/semantics.md "The unit of
k"):

1. the **must** game (the paper's rules; :func:`round_game` with ``side="must"``): every
   initial state won proves the spec realizable;
2. the **may** game (every quantifier flipped): a losing initial state proves the spec
   unrealizable; the target's strategy is played out on the fine map
   (:mod:`synth.refine.concrete`) and must end in a concrete violation;
3. otherwise the two disagree: the must game's counter-tree from its losing initial state
   (won in the may game) is blamed (:mod:`synth.refine.blame`), the blamed blocks are split
   (:func:`split_step`), and the split is closed under the agent's moves
   (:func:`agent_consistent`), so that no won state becomes a lost one.

The loop ends with a proved verdict or at a limit the user set (rounds, blocks, seconds, the
explicit solver's states); belief regions are split only when asked (``split_regions``), since
that changes the concrete game (docs/refinement.md).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from synth.compile.problem import (
    Problem,
    assemble_problem,
    effective_speeds,
    load_blocks,
)
from synth.compile.problem import cell_units as spec_cell_units
from synth.compile.spec import Spec
from synth.errors import SynthError
from synth.explain.counterplay import TargetStrategy, counter_tree, losing_initial_state
from synth.model.arena import Arena, grid_arena
from synth.model.cache import cached_arena
from synth.model.game import MAX_REGIONS
from synth.refine.arena import ArenaBuilder
from synth.refine.blame import FineFacts, agent_alternatives, blame_tree, visited_blocks
from synth.refine.concrete import ConcreteCounterPlay, concrete_counterplay
from synth.refine.quadtree import Quadtree
from synth.refine.specfile import refined_spec
from synth.solve.explicit import Solution, solve_problem

EXPLICIT_LIMIT = 10_000_000  # states up to which a round is solved (the explicit solver)
ENDINGS = ("realizable", "unrealizable", "limit")


@dataclass
class RefineOptions:
    """Limits of the loop: rounds, locations of the refined game, seconds (None: no limit),
    the size of each round's counter-tree, and ``extra_trees``: counter-trees from that many
    further losing states per round (drawn at random, seeded by the round; a quarter of the
    tree limit each), whose spatial blame is split too (more blocks per round, fewer rounds).
    ``split_regions`` lets the loop split belief regions (a finer concrete game: the guarantee
    is then on the exact belief game, docs/refinement.md, and the may game, whose beliefs are
    the spec's regions, proves nothing there, so it is not solved); ``may`` solves the may game
    (off: the loop can only prove realizability).  ``fine_after``: after that many undecided
    rounds, when the fine map's game fits the explicit solver, the next round is the fine map
    itself (every block one cell: the must and the may game are both the concrete game, so it
    decides); None: never.  ``concrete``: when the loop ends at a limit,
    :func:`synth.refine.run.run` solves the concrete game with the native solver instead
    (:mod:`synth.refine.concrete_game`)."""

    max_rounds: int = 60
    max_locations: int | None = None
    seconds: float | None = None
    tree_limit: int = 3000
    extra_trees: int = 0
    split_regions: bool = False
    may: bool = True
    fine_after: int | None = 10
    concrete: bool = True


@dataclass
class RoundReport:
    round: int
    locations: int
    regions: int
    states: int
    realizable: bool
    winning_states: int
    may_realizable: bool | None = None
    may_winning_states: int | None = None
    split_blocks: int = 0
    split_regions: int = 0
    closure_blocks: int = 0
    why: dict[str, int] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    solver: str = "explicit"  # the must game's solver: native over EXPLICIT_LIMIT states

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


@dataclass
class NativeRound:
    """A round's must game over :data:`EXPLICIT_LIMIT` states, solved by the native solver: W
    as a matrix and the verdict, no ranks.  Only a won round ends on it (a win needs no ranks);
    a lost one stops the loop (its split step needs the explicit solver's counter-strategy)."""

    winning: np.ndarray
    realizable: bool
    winning_states: int
    seconds: float


@dataclass
class Refinement:
    """The loop's result: the last round's must problem and solution (the refined spec's game),
    its may counterpart, the quadtree and the region of every leaf, one report per round, the
    ending (:data:`ENDINGS`) and why it stopped, and on ``unrealizable`` the concrete
    counter-play that validates it."""

    realizable: bool | None
    problem: Problem
    solution: Solution | NativeRound
    tree: Quadtree
    leaf_regions: np.ndarray
    rounds: list[RoundReport]
    stopped: str
    seconds: float
    fine_speeds: tuple[int, int]
    unit: int | None
    history: list[list] = field(default_factory=list)  # the leaves of every round's quadtree
    ending: str = "limit"
    may_problem: Problem | None = None
    may_solution: Solution | None = None
    counterplay: ConcreteCounterPlay | None = None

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


def _loc_of_cell(problem: Problem) -> np.ndarray:
    grid, arena = problem.grid, problem.arena
    out = -np.ones(grid.height * grid.width, dtype=np.int64)
    if arena.members is None:
        out[arena.coords[:, 0] * grid.width + arena.coords[:, 1]] = np.arange(arena.n)
    else:
        for i, m in enumerate(arena.members):
            out[m] = i
    return out


def _leaf_regions(problem: Problem, tree: Quadtree) -> np.ndarray:
    """The region of every leaf: that of the original location holding the leaf's first cell."""
    grid = problem.grid
    loc_of_cell = _loc_of_cell(problem)
    out = np.empty(tree.n, dtype=np.int64)
    for j, (r0, c0, h, w) in enumerate(tree.leaves):
        sub = np.argwhere(grid.free[r0:r0 + h, c0:c0 + w])[0]
        out[j] = problem.game.regions[loc_of_cell[(r0 + sub[0]) * grid.width + c0 + sub[1]]]
    return _normalized(out)


def cell_units(problem: Problem) -> np.ndarray:
    """The unit the spec counts k in, for every map cell (-1 on obstacles): the spec's own
    ``belief unit`` (:func:`synth.compile.problem.cell_units`), else its abstraction's location
    (docs/semantics.md, "The unit of k")."""
    units = spec_cell_units(problem.spec, problem.grid)
    return _loc_of_cell(problem) if units is None else units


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


@dataclass
class _Loop:
    """What every round shares: the original problem, the fine arena and its speeds, the
    incremental arena builder, the refined spec the rounds' games are assembled from, and the
    unit of every map cell."""

    problem: Problem
    fine: Arena
    speeds: tuple[int, int]
    builder: ArenaBuilder
    spec: Spec
    units: np.ndarray
    options: RefineOptions
    log: Callable[[str], None]
    t_start: float

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t_start


@dataclass
class RoundGames:
    """One round's games: the must problem and solution, the may ones (None when the must game
    decided, or the may side is off), and the block of every leaf."""

    tree: Quadtree
    leaf_regions: np.ndarray
    must: Problem
    must_sol: Solution | NativeRound
    leaf_of_block: np.ndarray
    may: Problem | None = None
    may_sol: Solution | None = None


def round_game(loop: _Loop, tree: Quadtree, leaf_regions: np.ndarray, name: str,
               side: str) -> tuple[Problem, np.ndarray]:
    """The spec's game on the blocks of ``tree`` (``side`` "must" or "may") and
    ``leaf_of_block``; the regions are the leaves', k keeps the spec's unit."""
    arena, block_of_leaf = loop.builder.arena(tree, name, side=side)
    leaf_of_block = _inverse(block_of_leaf)
    p = assemble_problem(loop.spec, loop.problem.grid, arena, loop.problem.visibility,
                         regions=leaf_regions[leaf_of_block], side=side)
    return p, leaf_of_block


def solve_round(loop: _Loop, i: int, tree: Quadtree, leaf_regions: np.ndarray,
                rep: RoundReport) -> RoundGames:
    """Steps 1 and 2: the must game, and the may game when the must game is not won."""
    t0 = time.perf_counter()
    must, leaf_of_block = round_game(loop, tree, leaf_regions, f"{loop.problem.grid.name}/"
                                     f"refined{i}", "must")
    t1 = time.perf_counter()
    if must.game.n_states > EXPLICIT_LIMIT:
        sol = _native_must(loop, must)
        rep.solver = "native"
    else:
        sol = solve_problem(must)
    rep.locations, rep.regions, rep.states = must.game.n, must.game.n_regions, must.game.n_states
    rep.realizable, rep.winning_states = bool(sol.realizable), int(sol.winning_states)
    rep.seconds.update(arena=t1 - t0, solve=time.perf_counter() - t1)
    out = RoundGames(tree, leaf_regions, must, sol, leaf_of_block)
    if sol.realizable or not loop.options.may or loop.options.split_regions:
        return out  # split regions: the may game with the spec's regions proves nothing
    if tree.n == loop.problem.grid.n_free:  # the fine map: the may game is the must game
        out.may, out.may_sol = must, sol
        rep.may_realizable, rep.may_winning_states = False, int(sol.winning_states)
        return out
    t2 = time.perf_counter()
    may, _ = round_game(loop, tree, leaf_regions, f"{loop.problem.grid.name}/may{i}", "may")
    _check_size(loop, may)
    out.may, out.may_sol = may, solve_problem(may)
    rep.may_realizable = bool(out.may_sol.realizable)
    rep.may_winning_states = int(out.may_sol.winning_states)
    rep.seconds["may"] = time.perf_counter() - t2
    return out


class _TooLarge(Exception):
    pass


def _native_must(loop: _Loop, must: Problem) -> NativeRound:
    """The must game of a round over the explicit solver's limit, by the native solver; a win
    is returned, anything else stops the loop (:class:`_TooLarge`) with the reason."""
    from synth.solve.backends import winning_region
    from synth.solve.slugs_backend import NATIVE_BINARY

    over = (f"the refined game has {must.game.n_states:,} states, over the explicit solver's "
            f"limit of {EXPLICIT_LIMIT:,}")
    if not NATIVE_BINARY.exists():
        raise _TooLarge(f"{over}, and the native solver is not built")
    res = winning_region(must, "native")
    if not res.realizable or res.winning is None:
        raise _TooLarge(f"{over}; the native solver says its must game "
                        + ("loses, and the split step needs the explicit solver's "
                           "counter-strategy" if not res.realizable else
                           "wins, but its W is too large to compare as a matrix"))
    return NativeRound(np.asarray(res.winning, dtype=bool), True,
                       int(res.info["winning_states"]), float(res.info["seconds"]))


def _check_size(loop: _Loop, p: Problem) -> None:
    if p.game.n_states > EXPLICIT_LIMIT:
        raise _TooLarge(f"the refined game has {p.game.n_states:,} states, over the explicit "
                        f"solver's limit of {EXPLICIT_LIMIT:,}")


def validate_unrealizable(loop: _Loop, r: RoundGames) -> ConcreteCounterPlay | None:
    """The may game's counter-strategy played on the fine map (:mod:`synth.refine.concrete`)."""
    assert r.may is not None and r.may_sol is not None
    grid = loop.problem.grid
    cells = grid.free_cells()
    r0, c0 = loop.problem.agent_start_cell
    agent = int(np.searchsorted(cells, r0 * grid.width + c0))
    return concrete_counterplay(r.may, r.may_sol, loop.fine, cells, loop.units[cells], agent)


def split_step(loop: _Loop, r: RoundGames, i: int, rep: RoundReport) -> tuple[set[int], np.ndarray]:
    """Step 3: the leaves to split (and the regions, when allowed) from the must game's
    counter-tree at its losing initial state (module docstring)."""
    game, tree = r.must.game, r.tree
    strategy = TargetStrategy(r.must_sol)
    start = losing_initial_state(strategy)
    assert start is not None
    ctree = counter_tree(strategy, start, limit=loop.options.tree_limit)
    cells = [loop.builder.pos[m] for m in r.must.arena.members]
    facts = FineFacts(loop.fine, cells)
    labels = _labels(r.must)
    blame = blame_tree(game, facts, ctree, labels)
    if loop.options.extra_trees:
        rng = np.random.default_rng(i)
        losing = np.argwhere(~r.must_sol.winning[:, :game.n])
        for j in rng.choice(len(losing), size=min(loop.options.extra_trees, len(losing)),
                            replace=False):
            a, v = (int(x) for x in losing[j])
            extra = blame_tree(game, facts, counter_tree(strategy, (a, v),
                               limit=loop.options.tree_limit // 4), labels)
            for b, why in extra.blocks.items():
                blame.add(b, why)
    lob = r.leaf_of_block

    def splittable(blocks) -> set[int]:
        return {int(lob[b]) for b in blocks if tree.splittable(int(lob[b]))}

    leaves = splittable(blame.blocks)
    for b, why in blame.blocks.items():
        if tree.splittable(int(lob[b])):
            rep.why[why] = rep.why.get(why, 0) + 1
    leaf_regions = r.leaf_regions
    if not leaves and loop.options.split_regions and blame.regions \
            and game.n_regions < MAX_REGIONS:
        leaf_regions, rep.split_regions = _split_regions(leaf_regions, lob, blame.regions)
    if leaves or rep.split_regions:
        return leaves, leaf_regions
    for why, blocks in (
            ("visited by the counter-plays (nothing else blamed)", visited_blocks(ctree, game.n)),
            ("an agent move of the counter-plays ends in it (nothing else blamed)",
             agent_alternatives(game, ctree)),
            ("an agent location where the may and must games disagree", _disagreement(r))):
        leaves = splittable(blocks)
        if leaves:
            rep.why[why] = len(leaves)
            return leaves, leaf_regions
    return set(), leaf_regions


def _disagreement(r: RoundGames) -> set[int]:
    """The blocks of the states "agent at A, target seen at T" won in the may game and lost in
    the must game (both games number the seen values alike)."""
    if r.may_sol is None:
        return set()
    n = r.must.game.n
    diff = r.may_sol.winning[:, :n] & ~r.must_sol.winning[:, :n]
    a, t = np.nonzero(diff)
    return {int(x) for x in np.concatenate([a, t])}


def agent_consistent(builder: ArenaBuilder, old: RoundGames, tree: Quadtree,
                     safety: bool = True) -> tuple[Quadtree, int]:
    """Close a split under the agent's moves, so that no state the old must game wins is lost
    in the new one (docs/semantics.md, "Splits never lose a won state").  Returns the tree and
    the number of blocks split for it.

    A new block a inside the old block A needs, for every value w' the target can move to from
    a state (A, w) of the old W, a must move into a new block inside some old block B with
    (B, w') in the old W (the old strategy's answer; for GR(1) objectives, every old move
    A -> B, since a strategy there needs its ranks, not only W).  Where a has none it is split
    (a single cell always has one), until no block is left without.  With P the (new block x
    old block) inclusion and M the new must moves: a has (M P W_old)[a, w'] > 0 and needs
    Req[A, w']."""
    old_game, old_W = old.must.game, old.must_sol.winning
    if safety:
        need_old = _successor_values(old_game, old_W)  # (old block x old value)
        answer = old_W
    else:
        need_old = old.must.arena.agent_moves.astype(np.float32)  # (old block x old block)
        answer = np.eye(old.must.arena.n, dtype=bool)
    old_label = old.tree.label_grid()
    old_block_of_leaf = _inverse(old.leaf_of_block)
    answer32 = answer.astype(np.float32)
    extra = 0
    while True:  # ends: every pass splits a leaf, and single cells are not split
        arena, block_of_leaf = builder.arena(tree, "closure", side="must")
        first = np.array([_first_free(tree, leaf) for leaf in tree.leaves])
        owner = old_block_of_leaf[old_label[first[:, 0], first[:, 1]]]
        n_new, n_old = arena.n, old.must.arena.n
        owner_of_block = np.empty(n_new, dtype=np.int64)
        owner_of_block[block_of_leaf] = owner
        P = sp.csr_matrix((np.ones(n_new, dtype=np.float32), (np.arange(n_new),
                           owner_of_block)), shape=(n_new, n_old))
        reach_old = (arena.agent_moves.astype(np.float32) @ P).toarray()  # (new, old block)
        has = (reach_old @ answer32) > 0
        need = np.asarray(need_old[owner_of_block].todense() if sp.issparse(need_old)
                          else need_old[owner_of_block]) > 0
        bad = np.flatnonzero((need & ~has).any(axis=1))
        leaf_of_block = _inverse(block_of_leaf)
        split = {int(leaf_of_block[a]) for a in bad if tree.splittable(int(leaf_of_block[a]))}
        if not split:
            return tree, extra
        tree, _ = tree.split(split)
        extra += len(split)


def _successor_values(game, W: np.ndarray) -> np.ndarray:
    """Req[A, w']: the value w' is an environment successor of some state (A, w) in W."""
    nv = game.n_values
    states = np.flatnonzero(W.ravel())
    ptr, succ = game.env_ptr, game.env_succ
    counts = ptr[states + 1] - ptr[states]
    idx = np.repeat(ptr[states], counts) + (np.arange(counts.sum())
                                            - np.repeat(np.cumsum(counts) - counts, counts))
    out = np.zeros((game.n, nv), dtype=bool)
    out[np.repeat(states // nv, counts), succ[idx]] = True
    return out


def _inverse(perm: np.ndarray) -> np.ndarray:
    """The inverse of a permutation (block_of_leaf <-> leaf_of_block)."""
    out = np.empty(len(perm), dtype=np.int64)
    out[perm] = np.arange(len(perm))
    return out


def _first_free(tree: Quadtree, leaf: tuple[int, int, int, int]) -> tuple[int, int]:
    r0, c0, h, w = leaf
    r, c = np.argwhere(tree.grid.free[r0:r0 + h, c0:c0 + w])[0]
    return int(r0 + r), int(c0 + c)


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
    spatial = problem.block is not None
    spec_r, _ = refined_spec(problem, speeds, "refined.blocks.png" if spatial else None, None,
                             spec.base_dir)
    loop = _Loop(problem, fine, speeds, ArenaBuilder(grid, fine), spec_r, cell_units(problem),
                 options, log, t_start)
    tree = _start_tree(problem)
    leaf_regions = _leaf_regions(problem, tree)
    max_locations = options.max_locations or grid.n_free
    rounds: list[RoundReport] = []
    history: list[list] = []
    last: RoundGames | None = None

    def done(ending: str, stopped: str, r: RoundGames, play=None) -> Refinement:
        realizable = {"realizable": True, "unrealizable": False}.get(ending)
        return Refinement(realizable, r.must, r.must_sol, r.tree, r.leaf_regions, rounds,
                          stopped, time.perf_counter() - t_start, speeds,
                          None if problem.block is None else (problem.block or 1),
                          history[:len(rounds)], ending, r.may, r.may_sol, play)

    for i in range(options.max_rounds):
        rep = RoundReport(i, tree.n, 0, 0, False, 0)
        try:
            r = solve_round(loop, i, tree, leaf_regions, rep)
        except _TooLarge as exc:
            if last is None:
                raise SynthError(f"synth refine: {exc}", file=spec.file) from None
            return done("limit", str(exc), last)
        rounds.append(rep)
        history.append(list(tree.leaves))
        last = r
        head = (f"  round {i}: {rep.locations:,} blocks, {rep.regions} region"
                f"{'s' if rep.regions > 1 else ''}, {rep.states:,} states: ")
        if r.must_sol.realizable:
            log(head + f"realizable, proved by the must game ({rep.winning_states:,} winning "
                f"states; {_secs(rep):.1f} s)")
            return done("realizable", "realizable: every initial state of the must game wins",
                        r)
        if r.may_sol is not None and not r.may_sol.realizable:
            play = validate_unrealizable(loop, r)
            if play is not None and play.validated:
                log(head + f"unrealizable, proved by the may game; the target's strategy "
                    f"played on the fine map ends in a violation after {len(play.rounds)} "
                    f"rounds ({_secs(rep):.1f} s)")
                return done("unrealizable", "unrealizable: an initial state of the may game "
                            "loses, and its counter-play on the fine map ends in a violation",
                            r, play)
            if play is not None and not _is_safety(problem):
                log(head + "unrealizable, proved by the may game (a liveness counter-strategy:"
                    " its lasso is not replayed on the fine map)")
                return done("unrealizable", "unrealizable: an initial state of the may game "
                            "loses (a liveness counter-strategy; the proof, docs/semantics.md)",
                            r, play)
            raise SynthError("internal error: the may game's counter-play did not validate on "
                             f"the fine map ({'; '.join(play.problems) if play else 'none'})",
                             file=spec.file)
        if options.seconds is not None and loop.elapsed > options.seconds:
            log(head + "undecided; out of time")
            return done("limit", f"out of time ({options.seconds:g} s)", r)
        if _stalled(loop, i, rep) and tree.n < grid.n_free:
            log(head + f"undecided after {i + 1} rounds, and the fine map's game is over the "
                "explicit solver's limit: the concrete game decides")
            return done("limit", f"stalled: {i + 1} undecided rounds, and the fine map's game "
                        f"is over the explicit solver's limit of {EXPLICIT_LIMIT:,} states", r)
        t2 = time.perf_counter()
        fine_next = _go_fine(loop, i, rep) and tree.n < grid.n_free
        leaves, leaf_regions = split_step(loop, r, i, rep) if not fine_next \
            else (set(), leaf_regions)
        if not leaves and not rep.split_regions and not fine_next:
            log(head + "undecided; nothing left to split")
            return done("limit", "the must and may games disagree but no block the "
                        "counterexample relies on can be split", r)
        if fine_next:
            new_tree = Quadtree.cells(grid)
            leaf_regions = _inherit(tree, new_tree, leaf_regions)
            rep.why["undecided rounds: the next round is the fine map"] = new_tree.n
            tree = new_tree
        elif leaves:
            new_tree, _ = tree.split(leaves)
            new_tree, rep.closure_blocks = agent_consistent(loop.builder, r, new_tree,
                                                            _is_safety(problem))
            if new_tree.n > max_locations:
                log(head + f"undecided; the next round would have {new_tree.n:,} blocks")
                return done("limit", f"the next refinement would have {new_tree.n:,} blocks, "
                            f"over the limit of {max_locations:,}", r)
            leaf_regions = _inherit(tree, new_tree, leaf_regions)
            tree = new_tree
            rep.split_blocks = len(leaves)
        rep.seconds["blame"] = time.perf_counter() - t2
        may = "" if rep.may_realizable is None else ", may wins"
        if fine_next:
            log(head + f"must loses{may}; {i + 1} undecided rounds: the next round is the fine "
                f"map ({tree.n:,} cells, {_secs(rep):.1f} s)")
        else:
            log(head + f"must loses{may}; split {rep.split_blocks} blocks (+"
                f"{rep.closure_blocks} for the agent's moves), {rep.split_regions} regions "
                f"({_secs(rep):.1f} s)")
        loop.builder.forget(tree.leaves)
    assert last is not None
    return done("limit", f"{options.max_rounds} rounds", last)


def _fine_states(loop: _Loop, rep: RoundReport) -> float:
    """The fine map's game size, estimated from this round's values per location."""
    n = loop.problem.grid.n_free
    values = rep.states / max(rep.locations, 1) - rep.locations + n
    return n * values


def _go_fine(loop: _Loop, i: int, rep: RoundReport) -> bool:
    """After ``fine_after`` undecided rounds, go to the fine map when its game fits the explicit
    solver."""
    after = loop.options.fine_after
    if after is None or i + 1 < after:
        return False
    n = loop.problem.grid.n_free
    return _fine_states(loop, rep) <= EXPLICIT_LIMIT and n <= (loop.options.max_locations or n)


def _stalled(loop: _Loop, i: int, rep: RoundReport) -> bool:
    """After ``fine_after`` undecided rounds with the fine map over the explicit solver's limit,
    the loop stops so that the concrete game decides (``concrete``: the native solver,
    :mod:`synth.refine.concrete_game`)."""
    after = loop.options.fine_after
    return (loop.options.concrete and after is not None and i + 1 >= after
            and _fine_states(loop, rep) > EXPLICIT_LIMIT)


def _secs(rep: RoundReport) -> float:
    return sum(rep.seconds.values())


def _is_safety(problem: Problem) -> bool:
    return problem.objective == "G" and not problem.goals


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


__all__ = ["ENDINGS", "RefineOptions", "Refinement", "RoundGames", "RoundReport",
           "agent_consistent", "cell_units",
           "check_refinable", "refine"]
