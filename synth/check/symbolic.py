"""Abstraction soundness checked exhaustively on a concrete game too large for the explicit solver.

The claim of :mod:`synth.check.soundness` (every concrete state related to a winning abstract
state wins the concrete objective) needs W of the concrete game G: the fine map at the concrete
speeds, the partition pulled back to fine cells, and each conjunct's concrete label
(:func:`synth.check.objective.concrete_label`, p^psi_k for p_k).  Here G is compiled with those
labels in place of its own objective (:func:`synth.compile.compile_problem` with ``labels``; the
encoding and factors of :mod:`synth.compile.relations`), solved by the native BDD solver, and
its W decoded into the (n, n_values) matrix of G's states (on the case study: 1.8 x 10^8 states,
a 176 MB matrix; the explicit solver would need about 34 GiB).  Every related pair is then
checked as the explicit method does (:func:`synth.check.soundness.related_pairs`), so the
claim's status is ``exhaustive``.  On a violation the witness pair is reported; the concrete
counter-play needs the explicit solver's ranks and is left out (said so).
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from synth.check.claims import EXHAUSTIVE, ClaimResult, Skip
from synth.check.memory import BASE_BYTES, memory_budget
from synth.check.objective import Conjunct, concrete_label, objective_name
from synth.solve.slugs_backend import NATIVE_BINARY, solve_slugsin

MAX_STATES = 400_000_000  # concrete states whose W matrix (1 byte each) is decoded
BYTES_PER_STATE = 18  # W, the label and the related-pair products, per concrete state


def concrete_problem(problem, concrete, arena):
    """The problem of the concrete game: the same spec on the fine arena, no abstraction."""
    spec = dataclasses.replace(problem.spec, block=None)
    return dataclasses.replace(problem, spec=spec, arena=arena, game=concrete.game, goals=[],
                               seconds={})


def symbolic_w(ctx, parts: list[Conjunct]) -> Skip | None:
    """A Skip when the abstract W of ``parts`` is symbolic (the abstract game is over the
    explicit solver's limit): the methods that compare or pull back W need it as a matrix."""
    if isinstance(ctx.abstract_solution(parts).winning, np.ndarray):
        return None
    return Skip("the abstract winning region is symbolic (the abstract game is over the "
                "explicit solver's limit), and this method needs it as a matrix")


def symbolic_concrete_game(ctx, claim: str, parts: list[Conjunct]) -> ClaimResult | Skip:
    """Solve the concrete game with the native solver and check every related pair."""
    from synth.check.soundness import related_pairs, relation
    from synth.compile import compile_problem
    from synth.region.winning import SymbolicRegion
    from synth.slugs.decode import Codes

    if ctx.options.full == "no":
        return Skip("the concrete game was switched off (--full no)")
    if (skip := symbolic_w(ctx, parts)) is not None:
        return skip
    if not NATIVE_BINARY.exists():
        return Skip("the native solver is not built (make -C tools/slugs)")
    size = ctx.estimate()
    if size["states"] > MAX_STATES:
        return Skip(f"the concrete game's {size['states']:,} states are over the "
                    f"{MAX_STATES:,} whose winning region is decoded")
    budget = memory_budget(ctx.options.memory_gib)
    need = BASE_BYTES + BYTES_PER_STATE * size["states"]
    if ctx.options.full == "auto" and need > budget:
        return Skip(f"the symbolic check of the concrete game needs about {need / 2**30:.1f} "
                    f"GiB, over the budget of {budget / 2**30:.1f} GiB")
    t0 = time.perf_counter()
    p = ctx.problem
    conc = ctx.concrete()
    arena = ctx.concrete_arena()
    labels = [(c.kind, c.name, concrete_label(p, c, conc.game, conc.block_of)) for c in parts]
    cp = concrete_problem(p, conc, arena)
    ctx.log(f"  compiling {objective_name(parts)} on the concrete game "
            f"({conc.game.n_states:,} states)")
    compiled = compile_problem(cp, structured=False, labels=labels)
    ctx.log("  solving it with the native solver")
    with tempfile.TemporaryDirectory(prefix="synth-check-") as tmp:
        path = Path(tmp) / "concrete.slugsin"
        path.write_text(compiled.slugsin)
        res = solve_slugsin(path, backend="native")
    enc = compiled.encoding
    codes = Codes(enc.agent, enc.target, enc.agent_code, enc.value_code)
    ctx.log("  decoding its winning region")
    w_slugs = SymbolicRegion(res.bdd, res.winning, codes, res.bdd.true).to_matrix()
    safety = [t for kind, _, t in labels if kind == "G"]
    w_conc = w_slugs & np.logical_and.reduce(safety) if safety else w_slugs
    w_psi = ctx.abstract_solution(parts).winning
    pc = related_pairs(w_psi, w_conc, relation(p.game, conc), conc.block_of)
    out = ClaimResult(
        claim, EXHAUSTIVE, held=pc.violations == 0,
        method="concrete game solved by the native BDD solver",
        cases={"related_pairs": pc.related_pairs, "winning_pairs": pc.winning_pairs},
        violations=pc.violations,
        details={"conservatism": pc.conservatism, "concrete_states": conc.game.n_states,
                 "concrete_winning": pc.concrete_winning, "certified": pc.certified,
                 "abstract_winning": int(w_psi.sum()), "solver_seconds": res.seconds})
    if pc.witness is not None:
        A, w, a, v = pc.witness
        out.counter_play = {
            "abstract_state": {"agent_block": [int(x) for x in p.game.arena.coords[A]],
                               "knowledge": p.game.describe_value(w)},
            "concrete_start": {"agent": [int(x) for x in arena.coords[a]],
                               "knowledge": conc.game.describe_value(v)},
            "play": None,
            "ends": "the concrete state loses (its counter-play needs the explicit solver's "
                    "ranks, which this game is too large for)"}
    out.seconds = time.perf_counter() - t0
    return out
