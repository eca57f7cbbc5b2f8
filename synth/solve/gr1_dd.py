"""GR(1) fixpoint in dd.cudd on a parsed ``.slugsin`` spec (upstream slugs' semantics).

References: R. Bloem, B. Jobstmann, N. Piterman, A. Pnueli, Y. Sa'ar, "Synthesis of Reactive(1)
designs", Journal of Computer and System Sciences 78(3), 2012 (the fixpoint); R. Ehlers,
V. Raman, "Slugs: Extensible GR(1) Synthesis", CAV 2016 (the format and its semantics).

    W = nu Z. AND_j mu Y. OR_i nu X. cox((G_j & Z') | Y' | (!A_i & X'))
    cox(T) = forall x'. (rho_e -> exists y'. rho_s & T)

The environment moves first (inputs x'), then the Mealy system (outputs y') having seen x';
where the environment has no legal move the system wins.  Realizable (default) iff
``forall x. theta_e -> exists y. theta_s & W``; with robotics semantics iff
``(theta_e & theta_s) -> W``.

Used to recover W exactly for upstream slugs binaries, which write no winning region (a
projection of their strategy onto the unprimed variables is a superset of W, DESIGN
section 4), and as an independent check of the native solver.
"""

from __future__ import annotations

from dataclasses import dataclass

from dd import cudd

from synth.slugs.slugsin import Node, SlugsSpec, fold


def prime(name: str) -> str:
    return name + "'"


@dataclass
class DDGame:
    """The BDDs of a slugs spec in a dd.cudd manager (unprimed names as declared)."""

    spec: SlugsSpec
    bdd: cudd.BDD
    init_env: cudd.Function
    init_sys: cudd.Function
    trans_env: cudd.Function
    trans_sys: cudd.Function
    env_live: list[cudd.Function]
    sys_live: list[cudd.Function]

    @property
    def inputs(self) -> list[str]:
        return self.spec.inputs

    @property
    def outputs(self) -> list[str]:
        return self.spec.outputs

    def primed(self, u: cudd.Function) -> cudd.Function:
        return self.bdd.let({v: prime(v) for v in self.spec.variables}, u)

    def cox(self, t: cudd.Function) -> cudd.Function:
        """Controllable predecessor: forall x'. rho_e -> exists y'. rho_s & t."""
        e = cudd.and_exists(self.trans_sys, t, [prime(v) for v in self.outputs])
        return cudd.or_forall(~self.trans_env, e, [prime(v) for v in self.inputs])


def build_game(spec: SlugsSpec, bdd: cudd.BDD | None = None) -> DDGame:
    """Declare ``v, v'`` for every variable (interleaved) and build the spec's BDDs."""
    bdd = bdd if bdd is not None else cudd.BDD()
    for v in spec.variables:
        bdd.declare(v, prime(v))

    def leaf(n: Node) -> cudd.Function:
        if n.op == "0":
            return bdd.false
        if n.op == "1":
            return bdd.true
        return bdd.var(prime(n.name) if n.primed else n.name)

    ops = {"!": lambda a: ~a, "&": lambda a, b: a & b, "|": lambda a, b: a | b,
           "^": lambda a, b: bdd.apply("xor", a, b)}

    def build(n: Node) -> cudd.Function:
        return fold(n, leaf, ops)  # type: ignore[return-value]

    def conj(section: str) -> cudd.Function:
        r = bdd.true
        for f in spec.formulas[section]:
            r &= build(f)
        return r

    env_live = [build(f) for f in spec.formulas["ENV_LIVENESS"]] or [bdd.true]
    sys_live = [build(f) for f in spec.formulas["SYS_LIVENESS"]] or [bdd.true]
    return DDGame(spec, bdd, conj("ENV_INIT"), conj("SYS_INIT"), conj("ENV_TRANS"),
                  conj("SYS_TRANS"), env_live, sys_live)


def winning_region(game: DDGame) -> cudd.Function:
    """The GR(1) winning region (Gauss-Seidel over the goals, same greatest fixpoint)."""
    bdd = game.bdd
    z = bdd.true
    while True:
        z_old = z
        for g in game.sys_live:
            zg = g & game.primed(z)
            y = bdd.false
            while True:
                yp = game.primed(y)
                y_new = y
                for a in game.env_live:
                    x = bdd.true
                    while True:
                        x_new = game.cox(zg | yp | (~a & game.primed(x)))
                        if x_new == x:
                            break
                        x = x_new
                    y_new |= x
                if y_new == y:
                    break
                y = y_new
            z &= y
        if z == z_old:
            return z


def realizable(game: DDGame, w: cudd.Function, robotics: bool = False) -> bool:
    if robotics:
        return (~(game.init_env & game.init_sys) | w) == game.bdd.true
    e = cudd.and_exists(game.init_sys, w, game.outputs)
    return cudd.or_forall(~game.init_env, e, game.inputs) == game.bdd.true


def valid_range(spec: SlugsSpec, bdd: cudd.BDD) -> cudd.Function:
    """Every integer variable with a ``## Variable limits`` comment inside its range."""
    r = bdd.true
    for lim in spec.limits:
        bits = spec.limit_bits(lim)
        if not bits:
            continue
        c = lim.hi - lim.lo
        if c >= 2 ** len(bits) - 1:
            continue
        le = bdd.true  # value of bits[0..i] <= c[0..i]
        for i, b in enumerate(bits):
            x = bdd.var(b)
            le = (~x | le) if (c >> i) & 1 else (~x & le)
        r &= le
    return r
