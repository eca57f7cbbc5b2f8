"""Lowering of a :class:`Problem` to ``.structuredslugs`` (readable, for upstream's compiler).

The same game and the same factors as the direct lowering (:mod:`synth.compile.to_slugsin`),
written with integer variables and interval covers: a set X of values of a variable x becomes
the disjunction of its maximal runs, ``x = v`` or ``(x >= lo & x <= hi)`` (``x <= hi``,
``x >= lo`` at the ends of the range), or the negation of its complement's runs when that is
shorter.  Lines (n locations, nv values)::

    ENV_TRANS   t = v -> t' in TM(v) or t' >= n                 one line per value v
                a = l -> t' in V(l) or t' >= n                  one line per location l
                t = v & a in A(v, b) -> t' < n | t' = b         per value v and belief b
    SYS_TRANS   a = l -> a' in succ_a(l)                        one line per location l
                t' = b -> a' in {l : p_k(l, b)}                 per belief b violating p_k
                t' >= n | a' != t'                              under ``collision forbidden``
    SYS_INIT    a = a0, and p_k on (a, t) like the SYS_TRANS lines, unprimed
    ENV_INIT    t in init_values
    SYS_LIVENESS  p_k_live on (a, t) as one line; each agent goal ``a in G``

Upstream's compiler adds the range constraints itself (``t`` and ``a`` are declared
``t:0...nv-1``, ``a:0...n-1``), so the compiled file has the bits and constraints of the
direct ``.slugsin``.  Comments name every location's cells and every belief's regions.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from synth.compile.encoding import Encoding
from synth.compile.problem import Problem
from synth.compile.relations import decompose
from synth.compile.to_slugsin import header_comments
from synth.slugs.intvar import IntVar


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


def member(x: str, mask: np.ndarray, var: IntVar) -> str:
    """The formula "x in mask" for a variable with range ``var`` (mask over lo..hi)."""
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return "FALSE"
    if mask.all():
        return "TRUE"
    pos = runs(mask)
    neg = runs(~mask)
    if 2 * len(neg) < len(pos):  # the complement is much shorter
        f = _runs_formula(x, neg, var)
        return "!" + f if f.startswith("(") else f"!({f})"
    return _runs_formula(x, pos, var)


def _runs_formula(x: str, rs: list[tuple[int, int]], var: IntVar) -> str:
    lo_all, hi_all = var.lo, var.hi
    parts = []
    for lo, hi in rs:
        lo += var.lo
        hi += var.lo
        if lo == hi:
            parts.append(f"{x} = {lo}")
        elif lo == lo_all:
            parts.append(f"{x} <= {hi}")
        elif hi == hi_all:
            parts.append(f"{x} >= {lo}")
        else:
            parts.append(f"({x} >= {lo} & {x} <= {hi})")
    return parts[0] if len(parts) == 1 else "(" + " | ".join(parts) + ")"


def _safety_lines(safe: np.ndarray, n: int, collision: bool, enc: Encoding, primed: bool
                  ) -> list[str]:
    """Lines whose conjunction is S(a, t) (primed: S(a', t')) on valid encodings."""
    p = "'" if primed else ""
    a, t = f"a{p}", f"t{p}"
    out = []
    s = safe.copy()
    if collision:
        out.append(f"{t} >= {n} | {a} != {t}")
        s[np.arange(n), np.arange(n)] = True
    for v in np.flatnonzero(~s.all(axis=0)):
        out.append(f"{t} != {v} | {member(a, s[:, v], enc.agent)}")
    return out


def lower_structured(problem: Problem, enc: Encoding | None = None) -> StructuredLowering:
    t0 = time.perf_counter()
    enc = enc or Encoding.of(problem)
    dec = decompose(problem)
    game = problem.game
    n, nv = game.n, game.n_values
    T, A = enc.target, enc.agent
    collision = game.collision == "forbidden"
    out = header_comments(problem, enc, "structuredslugs")
    out.append("#")
    out.append("# Locations (values of a; a concrete value t = l means: target seen at l):")
    for loc in range(n):
        out.append(f"#   {loc}: {problem.describe_location(loc)}")
    if nv > n:
        out.append("# Beliefs (values t >= n: the target is somewhere in these regions):")
        for v in range(n, nv):
            regs = game.belief_regions(v)
            out.append(f"#   {v}: regions {{{', '.join(map(str, regs))}}} "
                       f"({int(game.gamma(v).sum())} locations)")
    out += ["", "[INPUT]", f"# t: {T.role} (the environment's)", T.declaration(), "",
            "[OUTPUT]", f"# a: {A.role} (the system's)", A.declaration(), ""]

    init = np.zeros(nv, dtype=bool)
    init[dec.init_values] = True
    out += ["[ENV_INIT]", "# initial target knowledge", member("t", init, T), ""]
    out += ["[SYS_INIT]",
            f"# the agent starts at location {dec.init_agent}: "
            f"{problem.describe_location(dec.init_agent)}",
            f"a = {dec.init_agent}"]
    if dec.safe is not None:
        out.append(f"# p_{problem.k} holds initially")
        out += _safety_lines(dec.safe, n, collision, enc, primed=False)
    out.append("")

    out += ["[ENV_TRANS]",
            "# Target moves: a seen t' must be a target successor of gamma(t)"]
    tail = np.zeros(nv, dtype=bool)
    tail[n:] = True
    for v in range(nv):
        row = np.concatenate([dec.tm[v], np.zeros(nv - n, dtype=bool)]) | tail
        out.append(f"t = {v} -> " + member("t'", row, T))
    out.append("# Observation: a seen t' must be visible from the agent's location a")
    for loc in range(n):
        row = np.concatenate([dec.obs[loc], np.zeros(nv - n, dtype=bool)]) | tail
        out.append(f"a = {loc} -> " + member("t'", row, T))
    out.append("# Hidden successors: a belief t' is alpha(succ_t(gamma(t)) minus V(a)), "
               "when some successor is hidden")
    for v in range(nv):
        col = dec.beta[:, v]
        for b in np.unique(col):
            where = member("a", col == b, A)
            rhs = f"t' < {n}" if b < 0 else f"t' < {n} | t' = {b}"
            lhs = f"t = {v}" if where == "TRUE" else f"t = {v} & {where}"
            out.append(f"{lhs} -> {rhs}")
    out.append("")

    out += ["[SYS_TRANS]", "# Agent moves"]
    for loc in range(n):
        out.append(f"a = {loc} -> " + member("a'", dec.am[loc], A))
    if dec.safe is not None:
        out.append(f"# G p_{problem.k}: the next state satisfies p_{problem.k}")
        out += _safety_lines(dec.safe, n, collision, enc, primed=True)
    out.append("")

    if dec.liveness:
        out.append("[SYS_LIVENESS]")
        for label, m in dec.liveness:
            out.append(f"# GF {label}")
            out.append(_liveness_line(m, n, enc))
        out.append("")
    text = "\n".join(out) + "\n"
    return StructuredLowering(text, len(out), time.perf_counter() - t0)


def _liveness_line(m: np.ndarray, n: int, enc: Encoding) -> str:
    """One formula for a goal mask over (a, t): an agent goal (constant in t) as ``a in G``,
    anything else as the conjunction of per-value constraints."""
    if (m == m[:, :1]).all():
        return member("a", m[:, 0], enc.agent)
    s = m.copy()
    parts = []
    diag_only = ~s[np.arange(n), np.arange(n)]
    off = s.copy()
    off[np.arange(n), np.arange(n)] = True
    if diag_only.all() and off[:, :n].all():
        # exactly the collision pattern on concrete values (plus maybe beliefs)
        parts.append(f"(t >= {n} | a != t)")
        s = off
    for v in np.flatnonzero(~s.all(axis=0)):
        parts.append(f"(t != {v} | {member('a', s[:, v], enc.agent)})")
    return " & ".join(parts) if parts else "TRUE"
