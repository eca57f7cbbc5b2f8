"""Lowering of a :class:`Problem` to ``.structuredslugs`` (readable, for upstream's compiler).

The same game and the same factors as the direct lowering (:mod:`synth.compile.to_slugsin`,
:mod:`synth.compile.relations`), written with the four integer variables of the encoding:
``tr, tc`` (the target knowledge: where it was seen, or ``tr >= R``: a belief) and ``ar, ac``
(the agent).  A set of cells of a pair (xr, xc) is written row by row, rows with the same
columns merged: ``(xr >= r0 & xr <= r1 & (xc = c | (xc >= c0 & xc <= c1)))``.  Lines::

    ENV_TRANS   cell of t -> t' in TM(t) or a belief              one line per value
                cell of a -> t' visible from a or a belief          one line per location
                t = v & a in A(v, b) -> t' not a belief | t' = b    per value v and belief b
                t' is a value
    SYS_TRANS   cell of a -> a' in succ_a(a)                        one line per location
                t' = b -> a' in {l : p_k(l, b)}                     per belief b (G objectives)
                t' not a belief | a' != t'                          under ``collision forbidden``
    SYS_INIT    a = a0, and p_k on (a, t) like the SYS_TRANS lines, unprimed
    ENV_INIT    t in the initial values
    SYS_LIVENESS  p_k_live as one line; each agent goal ``a in G``

A relation whose readable lines would exceed :data:`READABLE_BUDGET` terms (visibility on a
large map, say) is written instead as its BDD in prefix notation, which upstream's compiler
passes through unchanged (DESIGN.md section 4); a comment says so.  Upstream's compiler adds the
integers' range constraints itself.  Comments name every location's cells and every belief's
regions (up to :data:`COMMENT_LIMIT` of them).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from synth.compile.dag import bdd_line
from synth.compile.encoding import Encoding
from synth.compile.problem import Problem
from synth.compile.relations import Factors, Relations, factors
from synth.compile.to_slugsin import header_comments

READABLE_BUDGET = 400_000  # terms per relation written readably
COMMENT_LIMIT = 5_000  # locations and beliefs named one per comment line


@dataclass
class StructuredLowering:
    text: str
    lines: int
    seconds: float


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs [lo, hi] of True in a boolean vector."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    d = np.diff(m.astype(np.int8))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def _interval(x: str, lo: int, hi: int, vlo: int, vhi: int) -> str:
    """``x in [lo, hi]`` for a variable with range [vlo, vhi]."""
    if lo == hi:
        return f"{x} = {lo}"
    if lo <= vlo and hi >= vhi:
        return "TRUE"
    if lo <= vlo:
        return f"{x} <= {hi}"
    if hi >= vhi:
        return f"{x} >= {lo}"
    return f"({x} >= {lo} & {x} <= {hi})"


def _any(parts: list[str]) -> str:
    parts = [p for p in parts if p != "FALSE"]
    if not parts:
        return "FALSE"
    if "TRUE" in parts:
        return "TRUE"
    return parts[0] if len(parts) == 1 else "(" + " | ".join(parts) + ")"


def _all(parts: list[str]) -> str:
    parts = [p for p in parts if p != "TRUE"]
    if not parts:
        return "TRUE"
    if "FALSE" in parts:
        return "FALSE"
    return parts[0] if len(parts) == 1 else "(" + " & ".join(parts) + ")"


class Writer:
    """Readable formulas over the encoding's integer pairs; counts the terms it writes."""

    def __init__(self, enc: Encoding) -> None:
        self.enc = enc
        self.terms = 0

    def cell(self, pair: tuple[str, str], code) -> str:
        self.terms += 2
        return f"({pair[0]} = {int(code[0])} & {pair[1]} = {int(code[1])})"

    def cells(self, pair: tuple[str, str], codes: np.ndarray, ranges) -> str:
        """The set of (row, col) ``codes`` of ``pair`` (variables with ``ranges``)."""
        codes = np.asarray(codes, dtype=np.int64).reshape(-1, 2)
        if len(codes) == 0:
            return "FALSE"
        (rlo, rhi), (clo, chi) = ranges
        width = chi - clo + 1
        order = np.lexsort((codes[:, 1], codes[:, 0]))
        codes = codes[order]
        rows, starts = np.unique(codes[:, 0], return_index=True)
        bounds = list(starts) + [len(codes)]
        col_formulas = []
        for i in range(len(rows)):
            mask = np.zeros(width, dtype=bool)
            mask[codes[bounds[i]:bounds[i + 1], 1] - clo] = True
            col_formulas.append(_any([_interval(pair[1], lo + clo, hi + clo, clo, chi)
                                      for lo, hi in runs(mask)]))
        parts = []
        i = 0
        while i < len(rows):
            j = i
            while (j + 1 < len(rows) and rows[j + 1] == rows[j] + 1
                   and col_formulas[j + 1] == col_formulas[i]):
                j += 1
            parts.append(_all([_interval(pair[0], int(rows[i]), int(rows[j]), rlo, rhi),
                               col_formulas[i]]))
            self.terms += 1 + col_formulas[i].count("&") + col_formulas[i].count("|") + 1
            i = j + 1
        return _any(parts)


def lower_structured(problem: Problem, enc: Encoding | None = None,
                     fac: Factors | None = None, rel: Relations | None = None
                     ) -> StructuredLowering:
    t0 = time.perf_counter()
    enc = enc or Encoding.of(problem)
    if fac is None or rel is None:
        rel = Relations(problem, enc)
        fac = factors(problem, rel)
    game = problem.game
    n, nv = game.n, game.n_values
    R = enc.rows
    rng_t = ((enc.tr.lo, enc.tr.hi), (enc.tc.lo, enc.tc.hi))
    rng_a = ((enc.ar.lo, enc.ar.hi), (enc.ac.lo, enc.ac.hi))
    T, Tp, A, Ap = ("tr", "tc"), ("tr'", "tc'"), ("ar", "ac"), ("ar'", "ac'")
    # a team: the relations of the joint position are written as BDDs (docs/teams.md)
    team = problem.team is not None
    out = header_comments(problem, enc, "structuredslugs")
    out.append("#")
    who = "each agent's (ar_i, ac_i)" if team else "the agent's (ar, ac)"
    out.append(f"# Locations ({who}; a seen target's (tr, tc)):")
    for loc in range(min(n, COMMENT_LIMIT)):
        r, c = problem.arena.coords[loc]
        out.append(f"#   ({r}, {c}): {problem.describe_location(loc)}")
    if n > COMMENT_LIMIT:
        out.append(f"#   ... {n - COMMENT_LIMIT} more (see the encoding manifest)")
    if nv > n:
        out.append(f"# Beliefs ((tr, tc) with tr >= {R}: the target is somewhere in these "
                   "regions):")
        for v in range(n, min(nv, n + COMMENT_LIMIT)):
            r, c = enc.value_code[v]
            out.append(f"#   ({r}, {c}): regions {{{', '.join(map(str, game.belief_regions(v)))}}}"
                       f" ({int(game.gamma(v).sum())} locations)")
    out += ["", "[INPUT]", f"# tr, tc: {enc.tr.role}, {enc.tc.role} (the environment's)",
            enc.tr.declaration(), enc.tc.declaration(), "",
            "[OUTPUT]"]
    for ar, ac in enc.pairs:
        out += [f"# {ar.name}, {ac.name}: {ar.role}, {ac.role} (the system's)",
                ar.declaration(), ac.declaration()]
    out.append("")

    def block(comment: str, build, f) -> list[str]:
        """Readable lines from ``build(writer)``, or the BDD ``f`` in prefix notation when
        they would exceed the budget."""
        w = Writer(enc)
        lines = build(w)
        if lines is not None and w.terms <= READABLE_BUDGET:
            return [f"# {comment}", *lines]
        return [f"# {comment} (as a BDD in prefix notation: its readable form is too long)",
                bdd_line(rel.bdd, f)]

    belief_tp = f"tr' >= {R}" if enc.tr.lo + enc.tr.size > R else "FALSE"
    seen_tp = f"tr' < {R}" if enc.tr.lo + enc.tr.size > R else "TRUE"

    def value_set(w: Writer, pair) -> str:
        return w.cells(pair, enc.value_code, rng_t)

    def tm_lines(w: Writer) -> list[str] | None:
        tm = game.arena.target_moves.tocsr()
        lines = []
        for v in range(nv):
            succ = (tm.indices[tm.indptr[v]:tm.indptr[v + 1]] if v < n
                    else np.flatnonzero(game.target_successors(v)))
            rhs = _any([w.cells(Tp, enc.value_code[succ], rng_t), belief_tp])
            lines.append(f"{w.cell(T, enc.value_code[v])} -> {rhs}")
            if w.terms > READABLE_BUDGET:
                return None
        return lines

    def obs_lines(w: Writer) -> list[str] | None:
        if team:
            return None
        vis = game.arena.vis
        lines = []
        for loc in range(n):
            rhs = _any([w.cells(Tp, enc.value_code[np.flatnonzero(vis[loc])], rng_t), belief_tp])
            lines.append(f"{w.cell(A, enc.agent_code[loc])} -> {rhs}")
            if w.terms > READABLE_BUDGET:
                return None
        return lines

    def bel_lines(w: Writer) -> list[str] | None:
        if team:
            return None if nv > n else []
        if nv == n or game.n_states > 4 * READABLE_BUDGET:
            return None if nv > n else []
        lines = []
        for v in range(nv):
            succ_b = game.belief_successors(v)
            for b in np.unique(succ_b):
                where = w.cells(A, enc.agent_code[succ_b == b], rng_a)
                rhs = seen_tp if b < 0 else f"{seen_tp} | {w.cell(Tp, enc.value_code[b])}"
                lhs = _all([w.cell(T, enc.value_code[v]), where])
                lines.append(f"{lhs} -> {rhs}")
            if w.terms > READABLE_BUDGET:
                return None
        return lines

    def am_lines(w: Writer) -> list[str] | None:
        if team:
            return None
        am = game.arena.agent_moves.tocsr()
        lines = []
        for loc in range(n):
            succ = am.indices[am.indptr[loc]:am.indptr[loc + 1]]
            lines.append(f"{w.cell(A, enc.agent_code[loc])} -> "
                         f"{w.cells(Ap, enc.agent_code[succ], rng_a)}")
            if w.terms > READABLE_BUDGET:
                return None
        return lines

    def safety_lines(w: Writer, k: int, primed: bool) -> list[str] | None:
        if team:
            return None
        a, t = (Ap, Tp) if primed else (A, T)
        p = "'" if primed else ""
        lines = []
        if game.collision == "forbidden":
            lines.append(f"tr{p} >= {R} | ar{p} != tr{p} | ac{p} != tc{p}")
        ok = game.belief_hidden <= k
        singleton = game.singleton_location()
        for i in range(nv - n):
            good = ok[:, i].copy()
            if game.collision == "forbidden" and singleton[n + i] >= 0:
                good[singleton[n + i]] = False
            lines.append(f"!{w.cell(t, enc.value_code[n + i])} | "
                         f"{w.cells(a, enc.agent_code[good], rng_a)}")
        # the rest of the belief codes are no values; t' is a value by ENV_TRANS
        return lines

    env_f = [f for _, f in fac.env_trans]
    out += ["[ENV_INIT]", f"# {fac.env_init[0][0]}"]
    w0 = Writer(enc)
    out += [w0.cells(T, enc.value_code[np.asarray(game.init_values)], rng_t), ""]
    start = enc.agent_code[game.init_agent].reshape(-1, 2)
    out += ["[SYS_INIT]", f"# {fac.sys_init[0][0]}",
            _all([w0.cell((ar.name, ac.name), code)
                  for (ar, ac), code in zip(enc.pairs, start, strict=True)])]
    safe_objective = problem.objective in ("G", "G+GF")
    if safe_objective:
        out += block(f"p_{problem.k} holds initially",
                     lambda w: safety_lines(w, problem.k, False), fac.sys_init[1][1])
    out.append("")
    out += ["[ENV_TRANS]"]
    out += block("target moves: a seen t' is a target successor of gamma(t)", tm_lines, env_f[0])
    out += block("observation: a seen t' is visible from the agent's location a", obs_lines,
                 env_f[1])
    out += block("hidden successors: a belief t' is alpha(succ_t(gamma(t)) minus V(a)), when "
                 "some successor is hidden", bel_lines, env_f[2])
    out += block("t' is a value (a free cell of the game grid, or a belief)",
                 lambda w: [value_set(w, Tp)], env_f[3])
    out.append("")
    out += ["[SYS_TRANS]"]
    out += block("agent moves", am_lines, fac.sys_trans[0][1])
    if safe_objective:
        out += block(f"G p_{problem.k}: the next state satisfies p_{problem.k}",
                     lambda w: safety_lines(w, problem.k, True), fac.sys_trans[1][1])
    out.append("")
    if fac.sys_liveness:
        out.append("[SYS_LIVENESS]")
        i = 0
        if problem.objective in ("GF", "G+GF"):
            label, f = fac.sys_liveness[0]
            kl = int(problem.k_live)
            out += block(label, lambda w: None if team else
                         [_all([f"({x})" for x in safety_lines(w, kl, False)])], f)
            i = 1
        for (label, f), g in zip(fac.sys_liveness[i:], problem.goals, strict=True):
            out += block(label, lambda w, g=g: None if team else
                         [w.cells(A, enc.agent_code[g.mask], rng_a)], f)
        out.append("")
    text = "\n".join(out) + "\n"
    return StructuredLowering(text, len(out), time.perf_counter() - t0)
