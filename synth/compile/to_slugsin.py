"""Direct lowering of a :class:`Problem` to ``.slugsin`` (compact: BDDs written as shared DAGs).

Sections (t = (tr, tc) the target knowledge, inputs; a = (ar, ac) the agent, outputs; the
factors of :mod:`synth.compile.relations`)::

    [ENV_INIT]      VALUE of the initial knowledge
    [SYS_INIT]      a = a0 ;  S(a, t)
    [ENV_TRANS]     TM(t, t') ; OBS(a, t') ; BEL(a, t, t') ; VALUE(t')
    [SYS_TRANS]     AM(a, a') ;  S(a', t')
    [SYS_LIVENESS]  GF p_k_live (a, t) ; agent goals a in G_j

S = p_k for the objectives G and G+GF (absent for GF).  Its primed copy in SYS_TRANS is the
safety guarantee; its unprimed copy in SYS_INIT makes the initial state satisfy p_k as well, so
that slugs' verdict equals the explicit one.  With a slugs winning region W (on values):

    W = CPre(W_explicit)      and      W_explicit = W & S        (W_explicit = W for GF)

(docs/semantics-compile.md).  Each line is one BDD (:func:`synth.compile.dag.bdd_line`), each
relation its own line of its section, so that a solver can keep the transition relation
partitioned.  The bits are declared in the encoding's order (repeated ``[INPUT]``/``[OUTPUT]``
sections where target and agent bits interleave).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from dd import cudd

from synth.compile.dag import bdd_line
from synth.compile.encoding import Encoding
from synth.compile.problem import Problem
from synth.compile.relations import Factors, Relations, check_environment, factors


@dataclass
class SlugsinLowering:
    text: str
    bdd: cudd.BDD
    sections: dict[str, list[cudd.Function]]
    nodes: int
    seconds: float
    checked_environment: bool


def header_comments(problem: Problem, enc: Encoding, what: str) -> list[str]:
    spec = problem.spec
    g = problem.game
    block = problem.block
    lines = [
        f"# {what} compiled by synth from {spec.file or '<string>'}",
        f"# map {spec.map_path.value} ({problem.grid.shape[0]} x {problem.grid.shape[1]})"
        + (f", abstraction block {block} -> {problem.arena.shape[0]} x "
           f"{problem.arena.shape[1]} game grid" if block else ""),
        f"# {g.n} locations, {g.n_values - g.n} beliefs over {g.n_regions} region(s), "
        f"{g.n_states} states; collision {g.collision}",
        f"# objective {problem.objective}, k = {problem.k}"
        + (f", k_live = {problem.k_live}" if problem.k_live is not None else "")
        + (f", {len(problem.goals)} agent goal(s)" if problem.goals else ""),
        f"# t = (tr, tc) target knowledge: the game cell where the target was seen, or "
        f"tr >= {enc.rows}: a belief (see the encoding manifest)",
        "# a = (ar, ac) the agent's location, its game cell; bits most significant first, "
        f"order {enc.order}",
        "# W of slugs (on values) = CPre(W_explicit); W_explicit = W & p_k",
    ]
    return lines


def lower_slugsin(problem: Problem, enc: Encoding | None = None,
                  fac: Factors | None = None, rel: Relations | None = None) -> SlugsinLowering:
    """Build every section as BDDs (or take ``fac``, built by ``rel``) and write them."""
    t0 = time.perf_counter()
    enc = enc or Encoding.of(problem)
    if fac is None or rel is None:
        rel = Relations(problem, enc)
        fac = factors(problem, rel)
    checked = check_environment(problem, rel, [f for _, f in fac.env_trans])
    out = header_comments(problem, enc, "slugsin")
    out.append("")
    for name, bits in enc.declaration_sections():
        out += [f"[{name}]", *bits, ""]
    funcs: dict[str, list[cudd.Function]] = {}
    nodes = 0
    for name, items in fac.sections().items():
        if not items:
            continue
        out.append(f"[{name}]")
        funcs[name] = []
        for comment, f in items:
            out.append(comment if comment.startswith("#") else f"# {comment}")
            funcs[name].append(f)
            nodes += f.dag_size
            out.append(bdd_line(rel.bdd, f))
        out.append("")
    return SlugsinLowering("\n".join(out) + "\n", rel.bdd, funcs, nodes,
                           time.perf_counter() - t0, checked)
