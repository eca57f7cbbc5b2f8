"""Soundness of the spatial abstraction (paper section VI), stated precisely, checked exhaustively.

References: S. Bharadwaj, R. Ly, B. Wu, R. Tsai, U. Topcu, "Strategy Synthesis for
Surveillance-Evasion Games with Learning-Enabled Visibility Optimization", CDC 2019, section VI;
S. Bharadwaj, R. Dimitrova, U. Topcu, "Synthesis of Surveillance Strategies via Belief
Abstraction", CDC 2018 (belief regions).

Setting.  A fine map, a partition psi of its free cells into blocks (the uniform s x s blocks of
paper section VI, speeds v_a, v_t in blocks per step, or any partition, ``abstraction blocks
"FILE"``, speeds in cells; docs/semantics.md, "Non-uniform blocks"), a partition Q of the blocks
into belief regions.  The *abstract game* G_psi is the belief game on the partition's arena
(``block_arena`` or ``partition_arena``, rules in :mod:`synth.model.abstraction`).  The *concrete
game* G is the belief game on the fine map itself with the concrete speeds (s*v_a and s*v_t for
uniform blocks; one abstract step is one concrete step), the fine visibility, and Q pulled back
to fine cells (a fine cell belongs to the region of its block).  The blocks of the fine cells
are read from the abstract arena's members (:func:`synth.check.rules.blocks_of_cells`).
Each conjunct of the objective has a label on both sides
(:mod:`synth.check.objective`); for ``p_k`` the concrete label is

    p^psi_k(a, B)  iff  at most k blocks T contain a cell of B hidden from a,

which implies the cell count |B minus V(a)| <= k * s^2.

Relation.  (a, v) ~ (A, w) iff a lies in A and gamma(v) is contained in the cells of gamma_psi(w)
(a concrete "seen at t" relates to "seen at T" for t in T and to every belief holding T's region;
a concrete belief relates to every abstract belief holding its regions, and to "seen at T" when
its regions are exactly the region {T}).

Claim (proved in docs/semantics.md, "Spatial abstraction (paper VI) and its soundness").  For an
objective PHI built from G and GF of these labels: if (A, w) wins PHI in G_psi, every
(a, v) ~ (A, w) wins PHI^psi in G.

:func:`related_pairs` checks the claim on every related pair at once: with R[v, w] the relation on
values and W, W_psi the two winning regions, the violations are
sum over (A, w) in W_psi, a in A, v with R[v, w] of [not W(a, v)], one matrix product.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from synth.errors import GameError
from synth.model.abstraction import block_arena
from synth.model.arena import Arena, grid_arena
from synth.model.cache import cached_arena
from synth.model.game import BeliefGame, build_game
from synth.model.grid import GridMap
from synth.model.visibility import VisibilityModel
from synth.solve.explicit import Solution


@dataclass(frozen=True, eq=False)
class ConcreteGame:
    """The concrete game G of the module docstring; ``block_of[l]`` is the block (abstract
    location) of the concrete location l."""

    game: BeliefGame
    block_of: np.ndarray
    n_blocks: int


def concrete_arena(fine: GridMap, block: int, agent_speed: int, target_speed: int,
                   visibility: VisibilityModel | None) -> Arena:
    """The fine map's own arena at the concrete speeds s*v (cached like any grid arena)."""
    va, vt = agent_speed * block, target_speed * block
    vm = visibility or VisibilityModel()
    return cached_arena(fine, lambda: grid_arena(fine, va, vt, vm), "grid", va, vt, vm,
                        name=fine.name)


def concrete_counterpart(fine: GridMap, abstract_game: BeliefGame, arena: Arena,
                         agent_start: int | None = None, target_cells: np.ndarray | None = None
                         ) -> ConcreteGame:
    """G on the fine ``arena``: Q pulled back from ``abstract_game``'s blocks, the agent starting
    on the fine location ``agent_start`` (default: the first cell of the abstract start block)
    and the target anywhere in ``target_cells`` (fine locations; default: the cells of the
    abstract start blocks).  Both defaults relate the concrete initial states to abstract ones."""
    from synth.model.abstraction import blocks_of_cells

    block_of = blocks_of_cells(abstract_game.arena, fine)
    if agent_start is None:
        agent_start = int(np.flatnonzero(block_of == abstract_game.init_agent)[0])
    if target_cells is None:
        target_cells = np.flatnonzero(np.isin(block_of, abstract_game.target_start))
    target = target_cells if len(target_cells) > 1 else int(target_cells[0])
    game = build_game(arena, k=abstract_game.k, agent_start=int(agent_start),
                      target_start=target, regions=abstract_game.regions[block_of])
    return ConcreteGame(game, block_of, abstract_game.n)


def concrete_size(arena: Arena, abstract_game: BeliefGame) -> dict[str, int]:
    """The concrete game's size before it is built: states (with the abstract game's number of
    beliefs as the estimate of the concrete one's) and environment edges, exactly
    sum over c' of indeg_t(c') |V(c')| for the "seen" successors of the concrete values, at most
    sum over a of |V(a)| for those of each belief, and one belief successor per state.  The
    explicit solver's memory grows with the edges (docs/semantics.md)."""
    n = arena.n
    beliefs = abstract_game.n_values - abstract_game.n
    indeg = np.asarray(arena.target_moves.sum(axis=0)).ravel().astype(np.int64)
    views = arena.vis.sum(axis=0).astype(np.int64)
    seen = int((indeg * views).sum())
    states = n * (n + beliefs)
    return {"locations": n, "states": states,
            "edges": seen + beliefs * int(views.sum()) + states}


def estimate_concrete_size(fine: GridMap, block: int, target_speed: int,
                           visibility: VisibilityModel | None, abstract_game: BeliefGame,
                           samples: int = 256, seed: int = 0) -> dict[str, int]:
    """:func:`concrete_size` estimated without building the fine arena: the mean of
    |ball_t(c)| |V(c)| over ``samples`` random fine cells (moves are symmetric, so the in-degree
    of c is the size of its ball), times the number of cells."""
    from scipy import ndimage

    from synth.model.visibility import visible_from

    free = fine.free
    cells = fine.free_cells()
    n = len(cells)
    rng = np.random.default_rng(seed)
    pick = cells if n <= samples else rng.choice(cells, samples, replace=False)
    cross = ndimage.generate_binary_structure(2, 1)
    reach = target_speed * block
    total = views = 0.0
    for flat in pick:
        r, c = divmod(int(flat), fine.width)
        seed_mask = np.zeros_like(free)
        seed_mask[r, c] = True
        r0, r1 = max(0, r - reach), min(fine.height, r + reach + 1)
        c0, c1 = max(0, c - reach), min(fine.width, c + reach + 1)
        ball = ndimage.binary_dilation(seed_mask[r0:r1, c0:c1], cross, iterations=reach,
                                       mask=free[r0:r1, c0:c1])
        view = float(visible_from(free, (r, c), visibility).sum())
        total += float(ball.sum()) * view
        views += view
    scale = n / len(pick)
    beliefs = abstract_game.n_values - abstract_game.n
    states = n * (n + beliefs)
    return {"locations": n, "states": states,
            "edges": int(total * scale + beliefs * views * scale + states),
            "estimated_from": int(len(pick))}


def gamma_blocks(game: BeliefGame, block_of: np.ndarray | None = None, n_blocks: int | None = None
                 ) -> np.ndarray:
    """For every value of ``game``, the blocks its gamma meets, an (n_values, n_blocks) boolean
    matrix.  Without ``block_of`` the game's locations are the blocks themselves."""
    n = game.n
    if block_of is None:
        block_of, n_blocks = np.arange(n), n
    assert n_blocks is not None
    out = np.zeros((game.n_values, n_blocks), dtype=bool)
    out[np.arange(n), block_of] = True
    region_of_block = np.full(n_blocks, -1, dtype=np.int64)
    region_of_block[block_of] = game.regions
    bits = np.left_shift(np.uint64(1), np.maximum(region_of_block, 0).astype(np.uint64))
    for i, mask in enumerate(game.beliefs):
        out[n + i] = ((bits & mask) != 0) & (region_of_block >= 0)
    return out


def relation(abstract_game: BeliefGame, concrete: ConcreteGame) -> np.ndarray:
    """R[v, w] iff gamma(v) lies inside the cells of gamma_psi(w), for concrete values v and
    abstract values w (an (concrete n_values, abstract n_values) boolean matrix).

    Regions are unions of blocks, so gamma(v) is inside gamma_psi(w) iff every block gamma(v)
    meets is a block of gamma_psi(w)."""
    touch = gamma_blocks(concrete.game, concrete.block_of, concrete.n_blocks).astype(np.float32)
    outside = (~gamma_blocks(abstract_game)).astype(np.float32)
    return (touch @ outside.T) == 0


@dataclass
class PairCheck:
    """The claim checked on every related pair: ``related_pairs`` in all, ``winning_pairs`` with
    the abstract state winning, ``violations`` of them with the concrete state losing (one is
    ``witness`` = (A, w, a, v)); ``certified`` concrete states (related to some winning abstract
    state) and ``conservatism``, the share of concrete winning states not certified."""

    related_pairs: int
    winning_pairs: int
    violations: int
    witness: tuple[int, int, int, int] | None
    certified: int
    concrete_winning: int
    conservatism: float


def related_pairs(w_psi: np.ndarray, w_conc: np.ndarray, R: np.ndarray, block_of: np.ndarray
                  ) -> PairCheck:
    """Check W_psi(A, w) => W(a, v) for every related pair (module docstring), exactly."""
    nb = w_psi.shape[0]
    Rf = R.astype(np.float64)
    sizes = np.bincount(block_of, minlength=nb).astype(np.float64)
    per_w = Rf.sum(axis=0)  # related concrete values per abstract value
    related = float(sizes @ np.ones_like(w_psi, dtype=np.float64) @ per_w)
    winning = float(sizes @ w_psi.astype(np.float64) @ per_w)
    lost = (~w_conc).astype(np.float64) @ Rf  # (a, w): related losing concrete values
    lost_b = np.zeros((nb, R.shape[1]))
    np.add.at(lost_b, block_of, lost)
    bad = (lost_b > 0) & w_psi
    violations = int(round(float((lost_b * w_psi).sum())))
    witness = None
    if bad.any():
        A, w = (int(x) for x in np.argwhere(bad)[0])
        members = np.flatnonzero(block_of == A)
        a = int(members[np.flatnonzero(lost[members, w] > 0)[0]])
        v = int(np.flatnonzero(~w_conc[a] & R[:, w])[0])
        witness = (A, w, a, v)
    # certified concrete states: some related abstract state wins
    cert_b = (w_psi.astype(np.float64) @ Rf.T) > 0  # (A, v)
    cert = cert_b[block_of]
    concrete_winning = int(w_conc.sum())
    cert_win = int((cert & w_conc).sum())
    return PairCheck(
        related_pairs=int(round(related)), winning_pairs=int(round(winning)),
        violations=violations, witness=witness, certified=int(cert.sum()),
        concrete_winning=concrete_winning,
        conservatism=1.0 - cert_win / concrete_winning if concrete_winning else 0.0)


def counter_play(abstract_game: BeliefGame, concrete: ConcreteGame, solution: Solution,
                 witness: tuple[int, int, int, int], max_steps: int = 40) -> dict:
    """A concrete play refuting the claim at ``witness`` = (A, w, a, v): (A, w) wins abstractly,
    (a, v) ~ (A, w), and from (a, v) the target forces a violation of the concrete objective
    (the target's counter-strategy of :class:`~synth.solve.explicit.Solution`; the agent plays
    the move that stays longest in the concrete winning region)."""
    A, w, a, v = witness
    game = concrete.game
    path = solution.counter_play(a, v, max_steps=max_steps)
    coords = game.arena.coords

    def state(agent: int, value: int) -> dict:
        return {"agent": [int(x) for x in coords[agent]], "knowledge": game.describe_value(value)}

    last = path[-1]
    if not solution.safe[last]:
        ends = "the safety label fails at the last state"
    elif len(path) >= max_steps:
        ends = f"cut after {max_steps} states"
    else:
        ends = "the play returns to its last state: a loop that avoids a goal forever"
    return {"abstract_state": {"agent_block": [int(x) for x in abstract_game.arena.coords[A]],
                               "knowledge": abstract_game.describe_value(w)},
            "concrete_start": state(a, v),
            "play": [state(x, y) for x, y in path], "ends": ends}


# the G p_k claim on a fine map, for tests and experiments ------------------------------------
@dataclass
class SoundnessReport:
    sound: bool
    violations: int
    related_pairs: int
    winning_pairs: int
    conservatism: float
    abstract_winning: int
    concrete_winning: int
    certified: int
    seconds: float
    abstract_realizable: bool
    concrete_realizable: bool
    witness: tuple[int, int, int, int] | None = None

    def to_json(self) -> dict:
        return dict(self.__dict__)


def check_soundness(fine: GridMap, block: int, agent_speed: int, target_speed: int, k: int,
                    agent_start: int = 0, target_start: int | list[int] = 0,
                    regions: np.ndarray | None = None,
                    visibility: VisibilityModel | None = None,
                    abstract: Arena | None = None, objective: str = "G",
                    k_live: int | None = None) -> SoundnessReport:
    """Solve ``objective`` (``"G"``: G p_k; ``"GF"``: GF p_k; ``"G+GF"``: G p_k & GF p_k_live)
    on the abstraction and its counterpart on the concrete game; check every related pair.

    ``abstract`` overrides the abstract arena (tests use it to show that an unsound abstraction
    is caught).
    """
    from synth.check.objective import block_predicate, solve_objective

    t0 = time.perf_counter()
    if abstract is None:
        abstract = block_arena(fine, block, agent_speed, target_speed, visibility)
    game_psi = build_game(abstract, k=k, agent_start=agent_start, target_start=target_start,
                          regions=regions)
    if game_psi.collision != "allowed":
        raise GameError("the soundness check covers the 'allowed' collision rule")
    ks = {"G": [("G", k)], "GF": [("GF", k)], "G+GF": [("G", k), ("GF", k_live or k)]}[objective]
    w_psi = solve_objective(game_psi, [(kind, game_psi.p(kk)) for kind, kk in ks]).winning
    arena = grid_arena(fine, agent_speed * block, target_speed * block, visibility)
    conc = concrete_counterpart(fine, game_psi, arena)
    labels = [(kind, block_predicate(conc.game, conc.block_of, kk))
              for kind, kk in ks]
    w = solve_objective(conc.game, labels).winning
    pc = related_pairs(w_psi, w, relation(game_psi, conc), conc.block_of)
    return SoundnessReport(
        sound=pc.violations == 0, violations=pc.violations, related_pairs=pc.related_pairs,
        winning_pairs=pc.winning_pairs, conservatism=pc.conservatism,
        abstract_winning=int(w_psi.sum()), concrete_winning=pc.concrete_winning,
        certified=pc.certified, seconds=time.perf_counter() - t0,
        abstract_realizable=all(w_psi[a, v] for a, v in game_psi.initial_states()),
        concrete_realizable=all(w[a, v] for a, v in conc.game.initial_states()),
        witness=pc.witness,
    )
