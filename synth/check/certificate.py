"""Certificates for winning regions: a claimed W checked in one step, not recomputed.

A solver (ours, upstream's, or the abstraction pulled back to the concrete game) claims that the
system wins from every state of a set W.  This module checks the claim with nothing but the
definition of a GR(1) game's controllable predecessor, on the game's BDDs (the compiled
relations): it shares no fixpoint code with any solver, and it never iterates.

Game (slugs' semantics; R. Ehlers, V. Raman, "Slugs: Extensible GR(1) Synthesis", CAV 2016).
States are assignments of the inputs X and outputs Y.  From state s the environment picks x'
with rho_e(s, x'), then the system, having seen x', picks y' with rho_s(s, x', y'); where the
environment has no move the system wins.  rho_e and rho_s are conjunctions of factors (the
TRANS lines).  The controllable predecessor of a set T of states is

    cpre(T) = { s : for every x' with rho_e(s, x') some y' has rho_s(s, x', y') and T(x', y') },

here computed through its complement, the states with an environment move no answer survives,

    bad(T) = exists x'. rho_e(s, x') and not (exists y'. rho_s(s, x', y') and T'(x', y')).

Certificate (docs/semantics.md, "Certificates").  A set W, an optional safe set S, and for each
system goal G_j (SYS_LIVENESS; no environment liveness) layers
L_j^1 <= L_j^2 <= ... <= L_j^m over the empty L_j^0.  It holds when

1. W <= S (the safe set, where given);
2. W <= cpre(W) (W is inductive: the system can stay in W, so rho_s holds for ever);
3. for every goal j and r >= 1: L_j^r <= cpre((G_j and W) or L_j^(r-1)), and W <= L_j^m
   (from rank r the system forces a goal state of W or a lower rank, so it reaches a goal of W
   within m steps from anywhere in W, and again from there: every goal infinitely often);
4. the initial condition: for every x with theta_e(x) some y has theta_s(x, y) and W(x, y)
   (upstream's realizability), or, with ``initial="all"``, every state of theta_e and theta_s
   is in W.

Conditions 2 and 3 give the system a strategy from W that keeps rho_s and visits every G_j
infinitely often (stay in W, and in the layer order of goal j until a goal of W is reached,
then of goal j+1), so every state of W wins; 4 makes the game realizable.  A failing condition
is reported with a state that breaks it and, for 2 and 3, the environment move that no system
answer survives.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from dd import cudd


@dataclass
class GameBDDs:
    """A GR(1) game as BDDs in one dd.cudd manager: the unprimed names of its inputs and
    outputs (the primed copies are ``name + "'"``), and each section as a list of factors."""

    bdd: cudd.BDD
    inputs: list[str]
    outputs: list[str]
    env_init: list[cudd.Function]
    sys_init: list[cudd.Function]
    env_trans: list[cudd.Function]
    sys_trans: list[cudd.Function]
    env_live: list[cudd.Function] = field(default_factory=list)
    sys_live: list[cudd.Function] = field(default_factory=list)

    def primed(self, u: cudd.Function) -> cudd.Function:
        return self.bdd.let({v: v + "'" for v in self.inputs + self.outputs}, u)

    def conj(self, factors: list[cudd.Function]) -> cudd.Function:
        f = self.bdd.true
        for x in factors:
            f &= x
        return f


@dataclass
class Certificate:
    """W, the safe set it must lie in (None: no safety condition beyond rho_s), and the layers
    of each system goal (``layers[j][r - 1]`` = L_j^r)."""

    winning: cudd.Function
    safe: cudd.Function | None = None
    layers: list[list[cudd.Function]] = field(default_factory=list)


@dataclass
class CertificateCheck:
    """The outcome: ``held``; the conditions checked, in order; on a failure the condition
    (``failed``), a state breaking it (``state``: name -> 0/1 over the unprimed variables) and,
    for a step condition, the environment move no answer survives (``move``: primed inputs)."""

    held: bool
    checked: list[str]
    failed: str | None = None
    state: dict | None = None
    move: dict | None = None
    seconds: float = 0.0

    def to_json(self) -> dict:
        return {"held": self.held, "checked": self.checked, "failed": self.failed,
                "state": self.state, "move": self.move, "seconds": self.seconds}


class NotCertifiable(ValueError):
    """The game is outside what a certificate of this module covers (environment liveness)."""


def bad_states(g: GameBDDs, target_next: cudd.Function, within: cudd.Function
               ) -> cudd.Function:
    """The states of ``within`` outside cpre(T), for ``target_next`` = T' (over primed
    variables): those with an environment move that no system answer keeps in T."""
    survives = _and_exist(g, [target_next, *g.sys_trans], [y + "'" for y in g.outputs])
    # within(a, t) restricts the transition factors (over a, t, t'), never the set over the
    # next target values (a, t'): that conjunction is a product over (a, t, t') that blows up
    return _and_exist(g, [~survives, *g.env_trans, within], [x + "'" for x in g.inputs])


def _and_exist(g: GameBDDs, factors: list[cudd.Function], names: list[str]) -> cudd.Function:
    """exists names. (the conjunction of ``factors``), scheduled as a relational product: the
    factors whose variables outside ``names`` lie among the first factor's are conjoined with
    it, the others (a relation to other variables: the agent's moves from the current location
    to the next) are conjoined apart, and the two are joined by CUDD's fused conjunction and
    quantification, so the conjunction of all of them (over current, next and target
    variables at once) is never built."""
    if len(factors) == 1:
        return g.bdd.exist(names, factors[0])
    quantified = set(names)
    head, rest = factors[0], factors[1:]
    kept = g.bdd.support(head) - quantified
    same = [f for f in rest if g.bdd.support(f) - quantified <= kept]
    other = [f for f in rest if not g.bdd.support(f) - quantified <= kept]
    acc = head
    for f in same:
        acc &= f
    if not other:
        return g.bdd.exist(names, acc)
    rel = other[0]
    for f in other[1:]:
        rel &= f
    return cudd.and_exists(acc, rel, names)


def _pick(g: GameBDDs, u: cudd.Function, names: list[str]) -> dict:
    """One assignment of ``names`` in ``u`` (every variable of ``names`` given, 0 where
    ``u`` does not depend on it)."""
    a = g.bdd.pick(u, care_vars=set(names) | g.bdd.support(u))
    return {k: int(bool(a.get(k, False))) for k in names}


def _step_failure(g: GameBDDs, name: str, target_next: cudd.Function, bad: cudd.Function,
                  checked: list[str], t0: float) -> CertificateCheck:
    """The report of a failed step condition: a bad state and its spoiling move."""
    state = _pick(g, bad, g.inputs + g.outputs)
    cube = g.bdd.cube({k: bool(v) for k, v in state.items()})
    answer = target_next
    for f in g.sys_trans:
        answer &= f
    spoiler = cube & ~g.bdd.exist([y + "'" for y in g.outputs], answer)
    for f in g.env_trans:
        spoiler &= f
    move = _pick(g, spoiler, [x + "'" for x in g.inputs])
    return CertificateCheck(False, checked, failed=name, state=state, move=move,
                            seconds=time.perf_counter() - t0)


def initial_lost(g: GameBDDs, W: cudd.Function, initial: str = "realizable") -> cudd.Function:
    """The initial states condition 4 finds outside ``W``: with ``"realizable"`` the initial
    inputs that have no initial output in W (upstream's realizability), with ``"all"`` the
    initial states (theta_e and theta_s) outside W.  FALSE when the condition holds."""
    theta_e, theta_s = g.conj(g.env_init), g.conj(g.sys_init)
    if initial == "all":
        return theta_e & theta_s & ~W
    return theta_e & ~g.bdd.exist(g.outputs, theta_s & W)


def check_certificate(g: GameBDDs, cert: Certificate, initial: str = "realizable",
                      log=None) -> CertificateCheck:
    """Check the conditions of the module docstring, in order; the first failure is reported.
    ``initial``: ``"realizable"`` (condition 4 as upstream's realizability), ``"all"`` (every
    initial state in W) or ``"none"`` (not checked: a certificate of W alone)."""
    t0 = time.perf_counter()
    bdd = g.bdd
    say = log or (lambda msg: None)
    if any(f != bdd.true for f in g.env_live):
        raise NotCertifiable("the game has environment liveness assumptions; this certificate "
                             "covers games without them")
    W = cert.winning
    checked: list[str] = []
    state_vars = g.inputs + g.outputs
    if cert.safe is not None:
        checked.append("W within the safe set")
        outside = W & ~cert.safe
        if outside != bdd.false:
            return CertificateCheck(False, checked, failed=checked[-1],
                                    state=_pick(g, outside, state_vars),
                                    seconds=time.perf_counter() - t0)
    say("  certificate: W inductive (one controllable predecessor)")
    Wn = g.primed(W)
    checked.append("W within cpre(W)")
    bad = bad_states(g, Wn, W)
    if bad != bdd.false:
        return _step_failure(g, checked[-1], Wn, bad, checked, t0)
    if len(cert.layers) != len(g.sys_live):
        raise ValueError(f"the certificate has layers for {len(cert.layers)} goals, the game "
                         f"{len(g.sys_live)}")
    for j, (goal, layers) in enumerate(zip(g.sys_live, cert.layers, strict=True)):
        if goal == bdd.true:
            continue
        say(f"  certificate: goal {j + 1} of {len(g.sys_live)}, {len(layers)} layers")
        goal_w = g.primed(goal & W)
        below = bdd.false
        for r, layer in enumerate(layers, start=1):
            name = f"goal {j + 1}: layer {r} within cpre(goal and W, or layer {r - 1})"
            checked.append(name)
            target_next = goal_w | g.primed(below)
            bad = bad_states(g, target_next, layer)
            if bad != bdd.false:
                return _step_failure(g, name, target_next, bad, checked, t0)
            below = layer | below
        checked.append(f"goal {j + 1}: W within its last layer")
        missing = W & ~below
        if missing != bdd.false:
            return CertificateCheck(False, checked, failed=checked[-1],
                                    state=_pick(g, missing, state_vars),
                                    seconds=time.perf_counter() - t0)
    if initial != "none":
        checked.append("every initial state in W" if initial == "all"
                       else "every initial input has an initial output in W")
        lost = initial_lost(g, W, initial)
        if lost != bdd.false:
            return CertificateCheck(False, checked, failed=checked[-1],
                                    state=_pick(g, lost, state_vars),
                                    seconds=time.perf_counter() - t0)
    return CertificateCheck(True, checked, seconds=time.perf_counter() - t0)
