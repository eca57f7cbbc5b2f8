"""The check policy: which claims a problem has, how each is checked, and the verdict.

Claims (:mod:`synth.check.claims`):

* ``backend agreement (B vs explicit)`` for the slugs backend B that ran (native when built):
  exhaustive, every state compared (:mod:`synth.check.agreement`); not checked when no backend
  is available;
* with a spatial abstraction, the three rules of the abstraction on the fine map (agent moves
  for all cells, target moves for some cell, visibility for all pairs; :mod:`synth.check.rules`),
  exhaustive, and ``abstraction soundness: PHI`` for each conjunct PHI of the objective and, when
  there are several, for the whole objective.  Methods, tried in order
  (:data:`SOUNDNESS_METHODS`):

  1. :func:`certified_concrete_game`: the abstract W of PHI (and its goal layers) pulled back to
     the concrete game and checked there as a certificate (:mod:`synth.check.concretize`,
     :mod:`synth.check.certificate`): certified, without solving the concrete game (not for
     an empty W, which the next two methods settle);
  2. :func:`explicit_concrete_game`: the concrete game solved explicitly and every related pair
     checked (:mod:`synth.check.soundness`): exhaustive, when the concrete game fits the memory
     budget (:func:`memory_budget`; ``full="yes"`` forces it, ``"no"`` skips it);
  3. :func:`vacuous`: the abstract winning region of PHI is empty, so the claim holds on every
     (no) case: exhaustive;
  4. :func:`~synth.check.symbolic.symbolic_concrete_game`: the concrete game solved by the
     native BDD solver, every related pair checked: exhaustive, where the explicit solver does
     not fit;
  5. :func:`sampled_plays`: concrete plays copying the abstract strategy
     (:mod:`synth.check.concrete_play`): sampled.
  With ``cross_check="concrete"`` (or ``full="yes"``) the concrete game is solved beside a
  certificate (methods 3 and 4) as a claim of its own, ``... (cross-check: concrete game
  solved)``; both must hold.
* ``every concrete initial state is won``, made when the abstract game wins from its initial
  state: the concrete initial states lie in the certified set of the whole objective.
  The ``forbidden`` collision rule is outside the theorem: its claims are not checked.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from synth.check.agreement import solve_all
from synth.check.claims import (
    CERTIFIED,
    EXHAUSTIVE,
    NOT_CHECKED,
    SAMPLED,
    ClaimResult,
    Skip,
    first_applicable,
    verdict,
    verdict_word,
)
from synth.check.memory import BASE_BYTES, BYTES_PER_EDGE, memory_budget
from synth.check.objective import (
    Conjunct,
    abstract_label,
    concrete_label,
    conjuncts,
    objective_name,
    solve_objective,
)
from synth.check.provenance import provenance
from synth.check.symbolic import symbolic_concrete_game, symbolic_w
from synth.compile.problem import Problem
from synth.solve.explicit import Solution


@dataclass
class CheckOptions:
    """``full``: ``auto`` (the explicit concrete game when it fits :func:`memory_budget`), ``yes``
    (always) or ``no`` (never); ``plays`` x ``steps`` concrete plays from ``seed``;
    ``memory_gib`` overrides the budget."""

    full: str = "auto"
    plays: int = 8
    steps: int = 60
    seed: int = 0
    memory_gib: float | None = None
    certificate: bool = True
    cross_check: str = "none"

    @property
    def solve_concrete(self) -> bool:
        """Whether the concrete game is solved beside a certificate that holds."""
        return self.cross_check == "concrete" or self.full == "yes"


@dataclass
class _Context:
    """What the methods of one check share: the problem, its abstract solution, and the
    concrete game (built at most once)."""

    problem: Problem
    solution: Solution
    options: CheckOptions
    log: Callable[[str], None]
    progress: Callable[[int, int], None] | None
    _cache: dict = field(default_factory=dict)
    #: objective name -> its certificate on the concrete game (:class:`PulledBack`)
    certificates: dict = field(default_factory=dict)

    @property
    def speeds(self) -> tuple[int, int]:
        from synth.compile.problem import effective_speeds

        return effective_speeds(self.problem)

    def concrete_arena(self):
        if "arena" not in self._cache:
            from synth.check.soundness import concrete_arena

            p = self.problem
            self.log(f"  building the fine arena ({p.grid.n_free:,} cells)")
            va, vt = self.speeds
            self._cache["arena"] = concrete_arena(p.grid, p.block, va, vt, p.visibility)
        return self._cache["arena"]

    def concrete(self):
        if "concrete" not in self._cache:
            from synth.check.soundness import concrete_counterpart

            p = self.problem
            size = self.size()
            self.log(f"  building the concrete game ({size['states']:,} states, "
                     f"{size['edges']:,} environment edges)")
            agent = int(np.searchsorted(p.grid.free_cells(),
                                        p.grid.index(*p.agent_start_cell)))
            cells = np.flatnonzero(p.target_start_mask.ravel()[p.grid.free_cells()])
            self._cache["concrete"] = concrete_counterpart(p.grid, p.game, self.concrete_arena(),
                                                           agent, cells)
        return self._cache["concrete"]

    def size(self) -> dict:
        if "size" not in self._cache:
            from synth.check.soundness import concrete_size

            self._cache["size"] = concrete_size(self.concrete_arena(), self.problem.game)
        return self._cache["size"]

    def estimate(self) -> dict:
        """:func:`~synth.check.soundness.estimate_concrete_size` (no arena built)."""
        if "size" in self._cache:
            return self._cache["size"]
        if "estimate" not in self._cache:
            from synth.check.soundness import estimate_concrete_size

            p = self.problem
            self._cache["estimate"] = estimate_concrete_size(
                p.grid, p.block, self.speeds[1], p.visibility, p.game)
        return self._cache["estimate"]

    def abstract_solution(self, parts: list[Conjunct]) -> Solution:
        if len(parts) == len(conjuncts(self.problem)):
            return self.solution
        key = ("abstract", tuple(c.name for c in parts))
        if key not in self._cache:
            p = self.problem
            self._cache[key] = solve_objective(p.game, [(c.kind, abstract_label(p, c))
                                                         for c in parts])
        return self._cache[key]

    def concrete_bdds(self):
        """The concrete game's relations and every conjunct's concrete label as BDDs
        (:class:`synth.check.concretize.ConcreteBDDs`), built once."""
        if "bdds" not in self._cache:
            from synth.check.concretize import ConcreteBDDs

            p = self.problem
            conc = self.concrete()
            self.log(f"  compiling the concrete game's relations ({conc.game.n_states:,} "
                     "states)")
            labels = {c.name: concrete_label(p, c, conc.game, conc.block_of)
                      for c in conjuncts(p)}
            self._cache["bdds"] = ConcreteBDDs(p, conc, self.concrete_arena(), labels)
        return self._cache["bdds"]

    def fine_view(self):
        if "view" not in self._cache:
            from synth.check.concrete_play import FineView

            p = self.problem
            self._cache["view"] = FineView(p.grid, p.arena, p.visibility)
        return self._cache["view"]


# the methods of a soundness claim -----------------------------------------------------------
def vacuous(ctx: _Context, claim: str, parts: list[Conjunct]) -> ClaimResult | Skip:
    """Exhaustive when the abstract winning region is empty: no related pair can fail."""
    if (skip := symbolic_w(ctx, parts)) is not None:
        return skip
    t0 = time.perf_counter()
    if ctx.abstract_solution(parts).winning.any():
        return Skip("")
    return ClaimResult(claim, EXHAUSTIVE, held=True, method="empty abstract winning region",
                       cases={"winning_pairs": 0}, seconds=time.perf_counter() - t0)


CERTIFICATE_BYTES_PER_PAIR = 3  # the fine visibility (1 byte per cell pair) and its products
FINE_ARENA_BYTES_PER_PAIR = 2  # the fine arena's dense visibility and the rule check's products


def certified_concrete_game(ctx: _Context, claim: str, parts: list[Conjunct]
                            ) -> ClaimResult | Skip:
    """The abstract W of ``parts`` pulled back to the concrete game and checked there as a
    certificate (:mod:`synth.check.concretize`): certified when it holds.  A certificate that
    fails proves nothing either way (the claim may still hold by another strategy), so the
    methods after this one decide; the failure is kept in the claim's details."""
    from synth.check.certificate import Certificate, check_certificate
    from synth.check.concretize import PulledBack, abstract_layers, concretization
    from synth.check.soundness import relation

    opts = ctx.options
    if not opts.certificate:
        return Skip("the certificate was switched off")
    p = ctx.problem
    sol = ctx.abstract_solution(parts)
    if (skip := symbolic_w(ctx, parts)) is not None:
        return skip
    if not sol.winning.any():
        return Skip("")  # nothing to certify: the empty W is settled by the methods after
    n_fine = p.grid.n_free
    need = BASE_BYTES + CERTIFICATE_BYTES_PER_PAIR * n_fine * n_fine
    budget = memory_budget(opts.memory_gib)
    if need > budget:
        return Skip(f"the concrete relations of {n_fine:,} fine cells need about "
                    f"{need / 2**30:.1f} GiB, over the budget of {budget / 2**30:.1f} GiB")
    t0 = time.perf_counter()
    conc = ctx.concrete()
    bdds = ctx.concrete_bdds()
    safety = [c.name for c in parts if c.kind == "G"]
    goals = [c for c in parts if c.kind == "GF"]
    ctx.log(f"  pulling the abstract W of {objective_name(parts)} back to the concrete game")
    W = np.asarray(sol.winning, dtype=bool)
    layers = [abstract_layers(p.game, W, abstract_label(p, c)) for c in goals]
    R = relation(p.game, conc)
    (C,) = concretization(bdds.rel, p.game, conc, [W], R)
    cert_layers = [concretization(bdds.rel, p.game, conc, ls, R) for ls in layers]
    game = bdds.game(safety, [c.name for c in goals])
    chk = check_certificate(game, Certificate(C, safe=bdds.safe(safety), layers=cert_layers),
                            initial="none", log=ctx.log)
    rel = bdds.rel
    nvars = sum(v.nbits for v, _ in rel.A + rel.T)
    covered = int(rel.bdd.count(C, nvars=nvars)) if C != rel.bdd.false else 0
    ctx.certificates[objective_name(parts)] = PulledBack(game, C, chk, parts, cert_layers)
    details = {"certified": covered, "concrete_states": conc.game.n_states,
               "abstract_winning": int(W.sum()), "conditions": chk.checked,
               "layers": [len(ls) for ls in layers], "certificate_seconds": chk.seconds}
    if not chk.held:
        return Skip(f"the pulled-back certificate failed ({chk.failed}); the concrete game "
                    "decides")
    return ClaimResult(
        claim, CERTIFIED, held=True,
        method="certificate: the abstract W pulled back to the concrete game, checked "
               "inductive on its BDDs",
        cases={"states": covered}, details=details, seconds=time.perf_counter() - t0)


def initial_state_claim(ctx: _Context) -> ClaimResult:
    """``every concrete initial state is won``: for every initial target knowledge of the
    concrete game, the agent's start lies in the certified set of the whole objective."""
    claim = "every concrete initial state is won"
    parts = conjuncts(ctx.problem)
    from synth.check.certificate import initial_lost

    found = ctx.certificates.get(objective_name(parts))
    if found is None or not found.check.held:
        return ClaimResult(claim, NOT_CHECKED, reason="no certificate of the whole objective "
                           "held on the concrete game")
    t0 = time.perf_counter()
    game = found.game
    bdd = game.bdd
    lost = initial_lost(game, found.winning)
    inits = len(ctx.concrete().game.init_values)
    res = ClaimResult(claim, CERTIFIED, held=lost == bdd.false,
                      method="the concrete initial states inside the certified set",
                      cases={"states": inits}, violations=0 if lost == bdd.false else 1,
                      seconds=time.perf_counter() - t0)
    if lost != bdd.false:
        res.counter_play = {"initial_knowledge": bdd.pick(lost, care_vars=set(game.inputs))}
    return res


def explicit_concrete_game(ctx: _Context, claim: str, parts: list[Conjunct]
                           ) -> ClaimResult | Skip:
    """Solve the concrete game explicitly and check every related pair."""
    from synth.check.soundness import counter_play, related_pairs, relation

    opts = ctx.options
    if opts.full == "no":
        return Skip("the explicit concrete game was switched off (--full no)")
    if (skip := symbolic_w(ctx, parts)) is not None:
        return skip
    t0 = time.perf_counter()
    budget = memory_budget(opts.memory_gib)
    size = ctx.estimate()
    need = BASE_BYTES + BYTES_PER_EDGE * size["edges"]
    if opts.full == "auto" and need <= 1.25 * budget:  # close enough: count exactly
        size = ctx.size()
        need = BASE_BYTES + BYTES_PER_EDGE * size["edges"]
    if opts.full == "auto" and need > budget:
        edges = (f"about {size['edges']:,} environment edges, estimated from "
                 f"{size['estimated_from']} cells" if "estimated_from" in size
                 else f"{size['edges']:,} environment edges")
        return Skip(f"the concrete game ({size['locations']:,} fine cells, {size['states']:,} "
                    f"states, {edges}) needs about "
                    f"{need / 2**30:.1f} GiB, over the explicit solver's budget of "
                    f"{budget / 2**30:.1f} GiB (--memory GIB or --full yes to raise it)")
    p = ctx.problem
    conc = ctx.concrete()
    ctx.log(f"  solving {objective_name(parts)} on the concrete game")
    labels = [(c.kind, concrete_label(p, c, conc.game, conc.block_of)) for c in parts]
    sol_c = solve_objective(conc.game, labels)
    w_psi = ctx.abstract_solution(parts).winning
    pc = related_pairs(w_psi, sol_c.winning, relation(p.game, conc), conc.block_of)
    res = ClaimResult(
        claim, EXHAUSTIVE, held=pc.violations == 0, method="explicit concrete game",
        cases={"related_pairs": pc.related_pairs, "winning_pairs": pc.winning_pairs},
        violations=pc.violations,
        details={"conservatism": pc.conservatism, "concrete_states": conc.game.n_states,
                 "concrete_winning": pc.concrete_winning, "certified": pc.certified,
                 "abstract_winning": int(w_psi.sum())})
    if pc.witness is not None:
        res.counter_play = counter_play(p.game, conc, sol_c, pc.witness)
    res.seconds = time.perf_counter() - t0
    return res


def sampled_plays(ctx: _Context, claim: str, parts: list[Conjunct]) -> ClaimResult | Skip:
    """Concrete plays copying the abstract strategy, checking the relation and the labels."""
    from synth.check.concrete_play import HOW, concrete_plays, goal_label, surveillance_label

    opts = ctx.options
    if opts.plays == 0:
        return Skip("no concrete plays were asked for (--plays 0)")
    if (skip := symbolic_w(ctx, parts)) is not None:
        return skip
    t0 = time.perf_counter()
    p = ctx.problem
    labels = []
    for c in parts:
        if c.k is not None:
            labels.append(surveillance_label(c.name, p.game.p(c.k), c.k, p.game.units))
        else:
            labels.append(goal_label(c.name, p.goals[c.goal].mask, p.game.n_values))
    va, vt = ctx.speeds
    ctx.log(f"  {opts.plays} concrete plays of {opts.steps} steps for {objective_name(parts)}")
    rep = concrete_plays(p.grid, p.game, ctx.abstract_solution(parts), va, vt, labels,
                         p.visibility, plays=opts.plays, steps=opts.steps, seed=opts.seed,
                         target_start=p.target_start_mask, agent_cell=p.agent_start_cell,
                         fine_view=ctx.fine_view(), progress=ctx.progress)
    return ClaimResult(
        claim, SAMPLED, held=rep.sound, method="concrete plays",
        cases={"plays": rep.plays, "steps": rep.steps}, how=f"{HOW}; seed {opts.seed}",
        violations=rep.violations, counter_play=rep.counter_play,
        details={"first_violations": rep.first_violations,
                 "max_hidden_blocks": rep.max_hidden_blocks,
                 "max_hidden_cells": rep.max_hidden_cells},
        seconds=time.perf_counter() - t0)


SOUNDNESS_METHODS = (certified_concrete_game, explicit_concrete_game, vacuous,
                     symbolic_concrete_game, sampled_plays)
CROSS_CHECK_METHODS = (explicit_concrete_game, symbolic_concrete_game)


# the claims ---------------------------------------------------------------------------------
def agreement_claims(backends: dict) -> list[ClaimResult]:
    """One exhaustive claim per slugs backend that ran; one unchecked claim when none did."""
    out = []
    for b, r in backends.items():
        if b == "explicit":
            continue
        if "not_compared" in r:
            out.append(ClaimResult(f"backend agreement ({b} vs explicit)", NOT_CHECKED,
                                   reason=r["not_compared"]))
            continue
        res = ClaimResult(f"backend agreement ({b} vs explicit)", EXHAUSTIVE,
                          held=bool(r["agrees_with_explicit"]),
                          method="winning regions compared state by state",
                          cases={"states": r["compared_states"]},
                          violations=r.get("disagreeing_states", 0), seconds=r["seconds"])
        if "first_disagreement" in r:
            res.counter_play = {"state": r["first_disagreement"]}
        out.append(res)
    if not out:
        out.append(ClaimResult("backend agreement", NOT_CHECKED,
                               reason="no slugs backend ran: the native solver is not built "
                                      "(make -C tools/slugs) and no --backend was given"))
    return out


def _soundness_name(obj: list[Conjunct]) -> str:
    name = obj[0].name if len(obj) == 1 else f"the whole objective {objective_name(obj)}"
    return f"abstraction soundness: {name}"


def soundness_claims(ctx: _Context) -> list[ClaimResult]:
    """The abstraction's rules on the fine map (:mod:`synth.check.rules`), then the soundness
    claim of each conjunct and of the whole objective."""
    from synth.check.rules import RULE_NAMES, rule_claims

    p = ctx.problem
    parts = conjuncts(p)
    objectives = [[c] for c in parts]
    if len(parts) > 1:
        objectives.append(parts)
    n_fine = p.grid.n_free
    need = BASE_BYTES + FINE_ARENA_BYTES_PER_PAIR * n_fine * n_fine
    budget = memory_budget(ctx.options.memory_gib)
    if need > budget:  # asked before the fine arena is built: its visibility is dense
        why = (f"the fine arena's visibility ({n_fine:,} cells, a dense {n_fine:,} x "
               f"{n_fine:,} table) needs about {need / 2**30:.1f} GiB, over the budget of "
               f"{budget / 2**30:.1f} GiB (--memory GIB)")
        out = [ClaimResult(n, NOT_CHECKED, reason=why) for n in RULE_NAMES]
    else:
        ctx.log("  the abstraction's rules on the fine map")
        out = rule_claims(p.arena, p.grid, ctx.concrete_arena())
    for obj in objectives:
        claim = _soundness_name(obj)
        if p.game.collision != "allowed":
            out.append(ClaimResult(claim, NOT_CHECKED, reason=(
                "the theorem covers the 'allowed' collision rule only: under 'forbidden' a "
                "concrete collision need not be an abstract one (docs/semantics.md)")))
            continue
        methods = [partial(m, ctx, claim, obj) for m in SOUNDNESS_METHODS]
        res = first_applicable(claim, methods)
        pulled = ctx.certificates.get(objective_name(obj))
        if pulled is not None and not pulled.check.held:
            res.details["certificate_failed"] = pulled.check.to_json()
        out.append(res)
        if res.status == CERTIFIED and ctx.options.solve_concrete:
            name = f"{claim} (cross-check: concrete game solved)"
            cross = first_applicable(name, [partial(m, ctx, name, obj)
                                            for m in CROSS_CHECK_METHODS])
            out.append(cross)
    if p.game.collision == "allowed" and ctx.solution.realizable:
        out.append(initial_state_claim(ctx))
    return out


def check_problem(problem: Problem, options: CheckOptions | None = None,
                  backend: str | None = None, slugs_path: str | None = None,
                  solved: tuple | None = None, log: Callable[[str], None] | None = None,
                  progress: Callable[[int, int], None] | None = None,
                  certificate_dir: Path | None = None) -> dict:
    """Every claim of ``problem`` checked (module docstring); ``solved`` reuses a
    :func:`solve_all` (``(solution, report)``, or with its ``results`` as a third item, for the
    native W's certificate); ``log`` receives stage messages, ``progress(i, n)`` the plays; with
    ``certificate_dir`` the certificates that held are saved under ``certificate/`` there
    (:mod:`synth.check.saved`, re-checked by ``synth check --verify``)."""
    options = options or CheckOptions()
    t0 = time.perf_counter()
    results: dict = {}
    if solved is None:
        sol, backends = solve_all(problem, backend, slugs_path, results=results)
    else:
        sol, backends = solved[0], solved[1]
        results = solved[2] if len(solved) > 2 else {}
    claims = agreement_claims(backends)
    if "native" in results:
        from synth.check.solver_certificate import native_certificate_claim

        (log or (lambda msg: None))("  the native solver's W as a certificate")
        claims.append(native_certificate_claim(problem, results["native"]))
    ctx = _Context(problem, sol, options, log or (lambda msg: None), progress)
    if problem.team is not None and problem.block is not None:
        # a team's abstraction: argued per agent (docs/teams.md), not checked on its concrete
        # joint game, whose product of fine maps no check here enumerates
        claims.append(ClaimResult(
            "abstract win implies concrete win (team)", NOT_CHECKED,
            reason="a team's concrete joint game is not built: the abstraction argument is "
                   "per agent (docs/teams.md, \"The game\"), not checked"))
        abstraction = problem.abstraction
    elif problem.block is not None:
        claims += soundness_claims(ctx)
        abstraction = problem.abstraction
    else:
        abstraction = "none (the game is played on the map itself)"
    sound = verdict(claims)
    saved = None
    if certificate_dir is not None and problem.block is not None and problem.team is None:
        from synth.check.saved import save

        saved = save(ctx, Path(certificate_dir))
    measured = [c.details["conservatism"] for c in claims if "conservatism" in c.details]
    conservatism = measured[-1] if measured else None  # the whole objective's, when measured
    counts = {s: sum(c.status == s for c in claims)
              for s in (CERTIFIED, EXHAUSTIVE, SAMPLED, NOT_CHECKED)}
    return {
        "sound": sound, "verdict": verdict_word(sound),
        "claims": [c.to_json() for c in claims],
        "violations": sum(c.violations for c in claims),
        "conservatism": conservatism,
        "seconds": time.perf_counter() - t0,
        "claims_certified": counts[CERTIFIED],
        "claims_exhaustive": counts[EXHAUSTIVE], "claims_sampled": counts[SAMPLED],
        "claims_not_checked": counts[NOT_CHECKED],
        "abstraction": abstraction,
        "backends": backends,
        "backends_agree": _agree(backends),
        "realizable": bool(sol.realizable),
        "provenance": provenance(problem),
        "certificate": None if saved is None else str(saved),
    }


def _agree(backends: dict) -> bool | None:
    """Whether every compared backend agreed with the explicit solver; None when none was
    compared (an uncompared backend is not counted as agreeing)."""
    compared = [bool(v["agrees_with_explicit"]) for v in backends.values()
                if "agrees_with_explicit" in v]
    return all(compared) if compared else None


def describe(out: dict) -> list[str]:
    """The check's result as text lines: the verdict, then one line per claim."""
    sound = out["sound"]
    n = len(out["claims"])
    if sound is True:
        head = ("SOUND: the claim was proved (certified or exhaustive) and held" if n == 1 else
                f"SOUND: all {n} claims proved ({out['claims_certified']} certified, "
                f"{out['claims_exhaustive']} exhaustive) and held")
    elif sound is False:
        head = f"UNSOUND: {out['violations']} violations"
    else:
        head = (f"UNCHECKED: {out['claims_certified']} of {n} claims certified, "
                f"{out['claims_exhaustive']} exhaustive, "
                f"{out['claims_sampled']} sampled, {out['claims_not_checked']} not checked; "
                "no violation found, but this is not a proof")
    lines = [head]
    for c in out["claims"]:
        lines.append("  " + ClaimResult.from_json(c).summary())
    if out["conservatism"] is not None:
        lines.append(f"  conservatism: {out['conservatism']:.3f} of the concrete winning states "
                     "are not certified by the abstraction")
    return lines
