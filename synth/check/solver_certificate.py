"""The native solver's W certified on the game it solved, without the explicit oracle.

Backend agreement compares the native W with the explicit solver's state by state, which needs
the explicit solver (at most :data:`synth.check.agreement.EXPLICIT_LIMIT` states).  This claim
needs only the native W itself: the game's relations are built again from the IR in a fresh
BDD manager in the compiler's variable order (:func:`synth.compile.relations.factors`, the
compiler's factors), the solver's W copied into it, and W & S (the solver's W on the IR's states,
:mod:`synth.solve.backends`) is checked as a
certificate (:mod:`synth.check.certificate`): inductive, with goal layers where the objective
has goals, and, when the solver says realizable, the initial condition.

The goal layers are produced here from W by repeated controllable predecessors (the producer:
it is not trusted, every layer is checked by the checker).
"""

from __future__ import annotations

import time

from synth.check.certificate import Certificate, GameBDDs, bad_states, check_certificate
from synth.check.claims import CERTIFIED, ClaimResult

MAX_LAYERS = 10_000


def goal_layers(g: GameBDDs, W, goal) -> list:
    """L^r = W and cpre((goal and W) or L^(r-1)) from the empty set until stable (the
    certificate's ranks for ``goal``; computed, not trusted)."""
    bdd = g.bdd
    target = g.primed(goal & W)
    layers, below = [], bdd.false
    while len(layers) < MAX_LAYERS:
        nxt = W & ~bad_states(g, target | g.primed(below), W)
        if layers and nxt == below:
            break
        layers.append(nxt)
        below = nxt
    return layers


#: games from which the relations with no objective come from the relations cache (building the
#: visibility and hidden-successor relations of a concrete 128 x 128 game takes about 30 s)
CACHED_FROM_STATES = 2_000_000


def certificate_factors(problem, rel):
    """The game's factors (:func:`synth.compile.relations.factors`); on large games the part
    without the objective from the relations cache (:func:`synth.check.concretize.
    cached_factors`, shared with the concrete game of an abstraction's check), the objective
    added (:func:`synth.compile.relations.with_objective`)."""
    from synth.check.concretize import cached_factors
    from synth.compile.relations import factors, with_objective

    if problem.game.n_states < CACHED_FROM_STATES:
        return factors(problem, rel)
    base = cached_factors(problem, rel, lambda: factors(problem, rel, labels=[]))
    return with_objective(problem, rel, base)


def native_certificate_claim(problem, result) -> ClaimResult:
    """``winning region certificate (native)`` for a native :class:`BackendResult`."""
    from synth.check.concretize import game_bdds
    from synth.compile.encoding import Encoding
    from synth.compile.relations import Relations

    t0 = time.perf_counter()
    region = result.region
    # a fresh manager in the compiler's variable order (each bit beside its primed copy): the
    # solver's manager holds W in the order of its file, where the primed bits the relations
    # need would come last, far from their unprimed ones (a 3.5 x 10^6-state game's one CPre:
    # 220 s there, a second here)
    rel = Relations(problem, Encoding.of(problem))
    g = game_bdds(rel, certificate_factors(problem, rel))
    W = region.bdd.copy(region.f, rel.bdd)
    layers = [goal_layers(g, W, goal) for goal in g.sys_live]
    realizable = bool(result.info["realizable"])
    chk = check_certificate(g, Certificate(W, layers=layers),
                            initial="realizable" if realizable else "none")
    res = ClaimResult(
        f"winning region certificate ({result.backend})", CERTIFIED, held=chk.held,
        method="the solver's W checked inductive on the game's relations"
               + (", with goal layers" if layers else "")
               + (", and the initial condition" if realizable else ""),
        cases={"states": int(result.info["winning_states"])},
        violations=0 if chk.held else 1,
        details={"conditions": chk.checked, "layers": [len(ls) for ls in layers]},
        seconds=time.perf_counter() - t0)
    if not chk.held:
        res.counter_play = {"failed": chk.failed, "state": chk.state, "move": chk.move}
    return res
