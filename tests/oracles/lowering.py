"""Checking a compiled file against the IR, state by state (tests, and a debugging aid).

For a slugsin text (the direct lowering, or the structured file after
:func:`synth.slugs.structured.translate_structured`) every section is built as a BDD (with
:mod:`synth.slugs.slugsin` and :mod:`synth.solve.gr1_dd`, an independent parser), tabulated over
the integer variables and compared with what the IR says, on every valid encoding:

    ENV_INIT(t)          = t in init_values
    SYS_INIT(a, t)       = a = init_agent  and  S(a, t)
    ENV_TRANS(a, t, t')  = t' in env_successors(a, t)
    SYS_TRANS(a, t, t', a') = a' in succ_a(a)  and  S(a', t')
    SYS_LIVENESS_j(a, t) = goal_j(a, t)          (no ENV_LIVENESS)

with S = p_k for G and G+GF and S = true for GF; primed encodings out of range are excluded
from every valid current state.  The slugs winning region W (GR(1) fixpoint in dd) satisfies,
on valid encodings, W = CPre(W_explicit) and W_explicit = W & S; both are checked as set
equalities, and slugs' verdict against the explicit one.  The expectations are computed here
straight from the IR's arrays (loops over ``env_successors``), not from the lowering's
factorisation.

Intended for small games: the SYS_TRANS table has 2^(2 bits(a) + 2 bits(t)) entries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synth.compile.encoding import Encoding
from synth.compile.problem import Problem
from synth.slugs.decode import Evaluator
from synth.slugs.slugsin import parse_slugsin
from synth.solve import gr1_dd
from synth.solve.explicit import solve_problem


@dataclass
class Expected:
    init_t: np.ndarray          # (nv,)
    init_sys: np.ndarray        # (n, nv)
    env: np.ndarray             # (n, nv, nv)  [a, t, t']
    agent: np.ndarray           # (n, n)       [a, a']
    safe: np.ndarray            # (n, nv)
    goals: list[np.ndarray]     # (n, nv) each
    winning: np.ndarray         # W_explicit (n, nv)
    cpre_winning: np.ndarray    # CPre(W_explicit)
    realizable: bool


def expected(problem: Problem) -> Expected:
    """The IR's sections as tables (a team's rows and columns of agents: joint positions)."""
    game = problem.game
    n, nv = game.n_agent, game.n_values
    env = np.zeros((n, nv, nv), dtype=bool)
    for a in range(n):
        for v in range(nv):
            env[a, v, game.env_successors(a, v)] = True
    agent = np.zeros((n, n), dtype=bool)
    for a in range(n):
        agent[a, game.agent_successors(a)] = True
    safe = problem.safety()
    safe = np.ones((n, nv), dtype=bool) if safe is None else np.asarray(safe)
    init_t = np.zeros(nv, dtype=bool)
    init_t[list(game.init_values)] = True
    init_sys = np.zeros((n, nv), dtype=bool)
    init_sys[game.init_agent] = safe[game.init_agent]
    sol = solve_problem(problem)
    W = np.asarray(sol.winning, dtype=bool)
    return Expected(init_t, init_sys, env, agent, safe,
                    [m for _, m in problem.liveness()], W, cpre(game, W), bool(sol.realizable))


def cpre(game, Z: np.ndarray) -> np.ndarray:
    """CPre(Z)(a, v): for every successor value v' of (a, v) some agent move a -> a' has
    (a', v') in Z (written out here, independently of the explicit solver)."""
    n, nv = game.n_agent, game.n_values
    am = game.agent_moves.tocsr().astype(np.int32)
    reach = (am @ Z.astype(np.int32)) > 0                       # [a, v']
    counts = np.diff(game.env_ptr)
    owner_agent = np.repeat(np.arange(n * nv) // nv, counts)
    ok = reach[owner_agent, game.env_succ]
    bad = np.zeros(n * nv, dtype=bool)
    bad[np.repeat(np.arange(n * nv), counts)[~ok]] = True
    return ~bad.reshape(n, nv)


def _all_codes(pair) -> np.ndarray:
    """Every encoding of integer variables (a pair, or a team's pairs; in range or not), as
    (m, len(pair)) codes."""
    axes = [np.arange(v.lo, v.lo + v.size) for v in pair]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def _others(codes: np.ndarray, pair) -> np.ndarray:
    """The encodings of the variables that are not in ``codes``."""
    every = _all_codes(pair)
    mine = {tuple(x) for x in np.asarray(codes).tolist()}
    return np.array([x for x in every.tolist() if tuple(x) not in mine],
                    dtype=np.int64).reshape(-1, len(pair))


def check_slugsin(problem: Problem, text: str, exp: Expected | None = None,
                  winning: bool = True, order: str = "target-first") -> list[str]:
    """Mismatches between a slugsin text and the IR (empty: it describes the IR's game).

    Every section is evaluated at every combination of codes of locations and values (and at
    the codes that are neither, where a transition must be refused)."""
    exp = exp or expected(problem)
    enc = Encoding.of(problem, order)
    spec = parse_slugsin(text)
    errors: list[str] = []
    if set(spec.inputs) != set(enc.inputs) or set(spec.outputs) != set(enc.outputs):
        errors.append(f"variables {spec.inputs} / {spec.outputs} differ from the encoding's")
        return errors
    g = gr1_dd.build_game(spec)
    bdd = g.bdd
    n, nv = len(enc.agent_code), enc.n_values
    A, T = enc.agent, (enc.tr, enc.tc)

    def tab(f, axes) -> np.ndarray:
        """f at every combination of the axes' codes: axes are (pair, primed, codes)."""
        variables = [(v, p) for pair, p, _ in axes for v in pair]
        ev = Evaluator(bdd, f, variables)
        sizes = [len(c) for _, _, c in axes]
        grids = np.meshgrid(*[np.arange(k) for k in sizes], indexing="ij")
        values = []
        for (_, _, codes), idx in zip(axes, grids, strict=True):
            values += [codes[idx.ravel(), g] for g in range(codes.shape[1])]
        return ev(values).reshape(sizes)

    def cmp(name: str, got: np.ndarray, want: np.ndarray) -> None:
        if got.shape != want.shape:
            errors.append(f"{name}: shape {got.shape} != {want.shape}")
        elif not np.array_equal(got, want):
            bad = np.argwhere(got != want)
            errors.append(f"{name}: {len(bad)} mismatches, first at {bad[0].tolist()} "
                          f"(file {bool(got[tuple(bad[0])])}, IR {bool(want[tuple(bad[0])])})")

    a_, t_ = enc.agent_code, enc.value_code
    cmp("ENV_INIT", tab(g.init_env, [(T, False, t_)]), exp.init_t)
    cmp("SYS_INIT", tab(g.init_sys, [(A, False, a_), (T, False, t_)]), exp.init_sys)
    cmp("ENV_TRANS", tab(g.trans_env, [(A, False, a_), (T, False, t_), (T, True, t_)]), exp.env)
    no_value = _others(t_, T)
    if len(no_value) and tab(g.trans_env, [(A, False, a_), (T, False, t_),
                                           (T, True, no_value)]).any():
        errors.append("ENV_TRANS allows a t' that is not a value")
    sys_t = tab(g.trans_sys, [(A, False, a_), (T, False, t_), (T, True, t_), (A, True, a_)])
    want_sys = exp.agent[:, None, None, :] & exp.safe.T[None, None, :, :]
    want_sys = np.broadcast_to(want_sys, (n, nv, nv, n))
    cmp("SYS_TRANS", sys_t, want_sys)
    no_loc = _others(a_, A)
    if len(no_loc) and tab(g.trans_sys, [(A, False, a_), (T, False, t_), (T, True, t_),
                                         (A, True, no_loc)]).any():
        errors.append("SYS_TRANS allows an a' that is not a location")
    if len(spec.formulas["ENV_LIVENESS"]):
        errors.append("unexpected ENV_LIVENESS")
    live = spec.formulas["SYS_LIVENESS"]
    if len(live) != len(exp.goals):
        errors.append(f"{len(live)} SYS_LIVENESS lines, expected {len(exp.goals)}")
    elif live:
        for j, (f, want) in enumerate(zip(g.sys_live, exp.goals, strict=True)):
            cmp(f"SYS_LIVENESS[{j}]", tab(f, [(A, False, a_), (T, False, t_)]), want)
    if winning and not errors:
        w = gr1_dd.winning_region(g)
        W = tab(w, [(A, False, a_), (T, False, t_)])
        cmp("W = CPre(W_explicit)", W, exp.cpre_winning)
        cmp("W & S = W_explicit", W & exp.safe, exp.winning)
        if gr1_dd.realizable(g, w) != exp.realizable:
            errors.append(f"slugs verdict {not exp.realizable}, explicit {exp.realizable}")
    return errors
