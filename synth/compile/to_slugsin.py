"""Direct lowering of a :class:`Problem` to ``.slugsin`` (compact: BDDs written as shared DAGs).

Sections (t = target knowledge, input; a = agent location, output; see
:mod:`synth.compile.encoding` and :mod:`synth.compile.relations`)::

    [ENV_INIT]      t in init_values                      + range constraint of t
    [SYS_INIT]      a = init_agent ;  S(a, t)             + range constraint of a
    [ENV_TRANS]     TM(t, t') ; OBS(a, t') ; BEL(a, t, t') + range constraint of t'
    [SYS_TRANS]     AM(a, a') ;  S(a', t')                + range constraint of a'
    [SYS_LIVENESS]  GF p_k_live (a, t) ; agent goals a in G_j

S = p_k for the objectives G and G+GF (absent for GF).  Its primed copy in SYS_TRANS is the
safety guarantee; its unprimed copy in SYS_INIT makes the initial state satisfy p_k as well, so
that slugs' verdict equals the explicit one.  With a slugs winning region W (valid encodings):

    W = CPre(W_explicit)      and      W_explicit = W & S        (W_explicit = W for GF)

(docs/semantics-compile.md).  Each line is one BDD (:func:`synth.compile.dag.bdd_line`), built in
the solver's variable order.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from dd import cudd

from synth.compile.dag import bdd_line
from synth.compile.encoding import Encoding
from synth.compile.problem import Problem
from synth.compile.relations import (
    CompileError,
    Tables,
    decompose,
    function_to_bdd,
    new_manager,
    table_to_bdd,
)


@dataclass
class SlugsinLowering:
    text: str
    bdd: cudd.BDD
    sections: dict[str, list[cudd.Function]]
    nodes: int
    seconds: float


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
        f"# t = target knowledge: t < {g.n} target seen at location t; "
        f"t >= {g.n} a belief (see the encoding manifest)",
        "# a = agent location (location i = game cell coords[i], see the manifest)",
        "# W of slugs (valid encodings) = CPre(W_explicit); W_explicit = W & p_k",
    ]
    return lines


def lower_slugsin(problem: Problem, enc: Encoding | None = None) -> SlugsinLowering:
    """Build every section as BDDs and write them."""
    t0 = time.perf_counter()
    enc = enc or Encoding.of(problem)
    dec = decompose(problem)
    tabs = Tables(enc, dec)
    bdd = new_manager(enc)
    t, a = enc.target, enc.agent
    g = problem.game

    def limit(v, primed: bool) -> list[tuple[str, cudd.Function | str]]:
        if not v.needs_limit:
            return []
        return [(v.limit_comment(primed), v.limit_formula(primed))]

    sections: dict[str, list[tuple[str | None, cudd.Function | str]]] = {}
    tv = ", ".join(str(int(v)) for v in dec.init_values[:8])
    more = " ..." if len(dec.init_values) > 8 else ""
    sections["ENV_INIT"] = [
        (f"# initial target knowledge t in {{{tv}{more}}}",
         table_to_bdd(bdd, tabs.init_target(), [(t, False)])),
        *limit(t, False),
    ]
    sys_init: list = [
        (f"# the agent starts at location {dec.init_agent} = "
         f"{problem.describe_location(dec.init_agent)}",
         table_to_bdd(bdd, tabs.init_agent(), [(a, False)])),
    ]
    safe_tab = tabs.safety()
    if safe_tab is not None:
        sys_init.append((f"# p_{problem.k} holds initially",
                         table_to_bdd(bdd, safe_tab, [(a, False), (t, False)])))
    sections["SYS_INIT"] = sys_init + limit(a, False)
    sections["ENV_TRANS"] = [
        ("# target moves: a seen t' is a target successor of gamma(t)",
         table_to_bdd(bdd, tabs.target_moves(), [(t, False), (t, True)])),
        ("# observation: a seen t' is visible from the agent's current location a",
         table_to_bdd(bdd, tabs.observation(), [(a, False), (t, True)])),
        ("# hidden successors: a belief t' is alpha(succ_t(gamma(t)) minus V(a))",
         ~table_to_bdd(bdd, _is_belief(tabs), [(t, True)])
         | function_to_bdd(bdd, tabs.belief_function(), [(a, False), (t, False)], (t, True))),
        *limit(t, True),
    ]
    sys_trans: list = [
        ("# agent moves", table_to_bdd(bdd, tabs.agent_moves(), [(a, False), (a, True)])),
    ]
    if safe_tab is not None:
        sys_trans.append((f"# G p_{problem.k}: the next state satisfies p_{problem.k}",
                          table_to_bdd(bdd, safe_tab, [(a, True), (t, True)])))
    sections["SYS_TRANS"] = sys_trans + limit(a, True)
    sections["SYS_LIVENESS"] = [
        (f"# GF {label}", table_to_bdd(bdd, m, [(a, False), (t, False)]))
        for label, m in tabs.liveness()
    ]

    _check_env_count(bdd, enc, sections["ENV_TRANS"], g)

    out = header_comments(problem, enc, "slugsin")
    out += ["", "[INPUT]", *enc.inputs, "", "[OUTPUT]", *enc.outputs, ""]
    funcs: dict[str, list[cudd.Function]] = {}
    nodes = 0
    for name in ("ENV_INIT", "SYS_INIT", "ENV_TRANS", "SYS_TRANS", "SYS_LIVENESS"):
        items = sections[name]
        if not items:
            continue
        out.append(f"[{name}]")
        funcs[name] = []
        for comment, f in items:
            if comment:
                out.append(comment)
            if isinstance(f, str):
                out.append(f)
            else:
                funcs[name].append(f)
                nodes += f.dag_size
                out.append(bdd_line(bdd, f))
        out.append("")
    return SlugsinLowering("\n".join(out) + "\n", bdd, funcs, nodes,
                           time.perf_counter() - t0)


def _is_belief(tabs: Tables):
    import numpy as np

    out = np.zeros(tabs.enc.target.size, dtype=bool)
    out[tabs.enc.n:] = True
    return out


def _check_env_count(bdd: cudd.BDD, enc: Encoding, items: list, game) -> None:
    """|ENV_TRANS on valid (a, t, t')| must be the IR's number of environment edges."""
    t, a = enc.target, enc.agent
    rel = bdd.true
    for _, f in items:
        if not isinstance(f, str):
            rel &= f
    valid = table_to_bdd(bdd, _range(t), [(t, False)]) & \
        table_to_bdd(bdd, _range(t), [(t, True)]) & table_to_bdd(bdd, _range(a), [(a, False)])
    support = t.bits() + t.bits(True) + a.bits()
    count = int(bdd.count(rel & valid, nvars=len(support))) if (rel & valid) != bdd.false else 0
    if count != len(game.env_succ):
        raise CompileError(f"ENV_TRANS holds for {count} valid triples, the IR has "
                           f"{len(game.env_succ)} environment edges")


def _range(v):
    import numpy as np

    out = np.zeros(v.size, dtype=bool)
    out[: v.hi - v.lo + 1] = True
    return out
