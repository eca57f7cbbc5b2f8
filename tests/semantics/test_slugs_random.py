"""Random small slugsin specs (safety and GR(1), buffers included): the native solver's W
and verdicts equal an independent explicit-state implementation of the GR(1) fixpoint.

The generator produces each formula's prefix text together with its meaning (a Python
closure), so the oracle shares no parsing code with either solver.  The dd.cudd fixpoint
used for upstream W recovery (synth.solve.gr1_dd) is checked against the same oracle.
"""

from __future__ import annotations

import itertools
import json
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from synth.slugs.dddmp import load_dddmp
from synth.slugs.slugsin import parse_slugsin
from synth.solve import gr1_dd
from synth.solve.slugs_backend import ensure_native

Assign = dict[str, bool]  # "v" / "v'" -> value
Eval = Callable[[Assign], bool]

SECTION_ATOMS = {
    "ENV_INIT": lambda i, o: i,
    "SYS_INIT": lambda i, o: i + o,
    "ENV_TRANS": lambda i, o: i + o + [v + "'" for v in i],
    "SYS_TRANS": lambda i, o: i + o + [v + "'" for v in i + o],
    "ENV_LIVENESS": lambda i, o: i + o + [v + "'" for v in i + o],
    "SYS_LIVENESS": lambda i, o: i + o + [v + "'" for v in i + o],
}

# Solver levers: the defaults (partitioned relations, dynamic reordering) and each way off
# them: no recycling, frontier sets, Jacobi rounds, the monolithic relations, clusters of
# one conjunct each and one cluster of all, the static order and sifting from 64 nodes on;
# the verdict-only stop (also with Jacobi rounds and without recycling) and the full fixpoint
# (the plain runs below stop at the verdict by default).
OPTION_SETS = [[], ["--noRecycling"], ["--frontier", "--jacobi"], ["--frontier"],
               ["--monolithic"], ["--clusterNodes", "0"], ["--clusterNodes", "1000000"],
               ["--staticOrder"], ["--reorderFirst", "64"],
               ["--monolithic", "--staticOrder", "--frontier"],
               ["--verdictOnly"], ["--verdictOnly", "--jacobi", "--noRecycling"],
               ["--fullFixpoint"]]


@st.composite
def formula(draw, atoms: list[str], depth: int, buffers: list[list[Eval]] | None = None):
    """(tokens, meaning) of a random prefix formula over ``atoms``."""
    buffers = [] if buffers is None else buffers
    kinds = ["atom"] * 6 + ["const"] + (["ref"] * 3 if buffers and buffers[-1] else [])
    if depth > 0:
        kinds += ["not"] * 2 + ["bin"] * 8 + ["buf"] * 2
    kind = draw(st.sampled_from(kinds))
    if kind == "atom":
        a = draw(st.sampled_from(atoms))
        return [a], (lambda s, a=a: s[a])
    if kind == "const":
        c = draw(st.booleans())
        return ["1" if c else "0"], (lambda s, c=c: c)
    if kind == "ref":
        i = draw(st.integers(0, len(buffers[-1]) - 1))
        return ["?", str(i)], buffers[-1][i]
    if kind == "not":
        t, f = draw(formula(atoms, depth - 1, buffers))
        return ["!", *t], (lambda s, f=f: not f(s))
    if kind == "bin":
        op = draw(st.sampled_from("&|^"))
        ta, fa = draw(formula(atoms, depth - 1, buffers))
        tb, fb = draw(formula(atoms, depth - 1, buffers))
        fn = {"&": lambda a, b: a and b, "|": lambda a, b: a or b, "^": lambda a, b: a != b}[op]
        return [op, *ta, *tb], (lambda s, fa=fa, fb=fb, fn=fn: fn(fa(s), fb(s)))
    n = draw(st.integers(1, 3))
    buffers.append([])
    toks = ["$", str(n)]
    for _ in range(n):
        t, f = draw(formula(atoms, depth - 1, buffers))
        toks += t
        buffers[-1].append(f)
    last = buffers.pop()[-1]
    return toks, last


@st.composite
def game_spec(draw, liveness: bool):
    ni = draw(st.integers(1, 2))
    no = draw(st.integers(1, 2))
    ins = [f"i{k}" for k in range(ni)]
    outs = [f"o{k}" for k in range(no)]
    sections: dict[str, list[tuple[list[str], Eval]]] = {}
    counts = {"ENV_INIT": (0, 1), "SYS_INIT": (0, 1), "ENV_TRANS": (0, 3), "SYS_TRANS": (0, 4),
              "ENV_LIVENESS": (0, 2) if liveness else (0, 0),
              "SYS_LIVENESS": (0, 2) if liveness else (0, 0)}
    for sec, (lo, hi) in counts.items():
        atoms = SECTION_ATOMS[sec](ins, outs)
        k = draw(st.integers(lo, hi))
        sections[sec] = [draw(formula(atoms, draw(st.integers(1, 3)))) for _ in range(k)]
    # Sections in a random order, inputs possibly split over two [INPUT] sections.
    blocks = [["[INPUT]", *ins], ["[OUTPUT]", *outs]]
    body = [[f"[{sec}]", *(" ".join(t) for t, _ in fs)] for sec, fs in sections.items()]
    order = draw(st.permutations(body))
    text = "\n".join(line for block in blocks + list(order) for line in block) + "\n"
    return ins, outs, {s: [f for _, f in fs] for s, fs in sections.items()}, text


def explicit_solve(ins: list[str], outs: list[str], sec: dict[str, list[Eval]]):
    """Explicit GR(1) fixpoint (Jacobi iteration) over positions = valuations of ins+outs."""
    names = ins + outs
    pos = list(itertools.product([False, True], repeat=len(names)))
    xs = list(itertools.product([False, True], repeat=len(ins)))
    ys = list(itertools.product([False, True], repeat=len(outs)))

    def assign(p, q=None) -> Assign:
        s = dict(zip(names, p, strict=True))
        if q is not None:
            s.update({n + "'": v for n, v in zip(names, q, strict=True)})
        return s

    def holds(fs: list[Eval], s: Assign) -> bool:
        return all(f(s) for f in fs)

    moves = {}  # p -> list over legal x' of list of legal successor positions q
    for p in pos:
        env = [x for x in xs if holds(sec["ENV_TRANS"], assign(p, x + ys[0]))]
        moves[p] = [[x + y for y in ys if holds(sec["SYS_TRANS"], assign(p, x + y))] for x in env]
    goals = sec["SYS_LIVENESS"] or [lambda s: True]
    assumptions = sec["ENV_LIVENESS"] or [lambda s: True]

    def cox(target: Callable[[tuple, tuple], bool]) -> frozenset:
        return frozenset(p for p in pos if all(any(target(p, q) for q in qs) for qs in moves[p]))

    z = frozenset(pos)
    while True:
        z_next = frozenset(pos)
        for g in goals:
            y: frozenset = frozenset()
            while True:
                y_next = y
                for a in assumptions:
                    x = frozenset(pos)
                    while True:
                        def target(p, q, g=g, a=a, x=x, y=y, z=z) -> bool:
                            s = assign(p, q)
                            return (g(s) and q in z) or q in y or (not a(s) and q in x)

                        x_new = cox(target)
                        if x_new == x:
                            break
                        x = x_new
                    y_next = y_next | x
                if y_next == y:
                    break
                y = y_next
            z_next = z_next & y
        if z_next == z:
            break
        z = z_next
    w = z
    init_x = [x for x in xs if holds(sec["ENV_INIT"], assign(x + ys[0]))]
    default = all(any(holds(sec["SYS_INIT"], assign(x + y)) and x + y in w for y in ys)
                  for x in init_x)
    robotics = all(x + y in w for x in init_x for y in ys if holds(sec["SYS_INIT"], assign(x + y)))
    return w, default, robotics, names


@pytest.fixture(scope="module")
def slugs() -> Path:
    return ensure_native()


def check(slugs: Path, tmp: Path, case, options: list[str]) -> None:
    ins, outs, sec, text = case
    w_exp, default, robotics, names = explicit_solve(ins, outs, sec)
    f = tmp / "r.slugsin"
    f.write_text(text)
    wfile = tmp / "w.dddmp"
    verdict_only = "--verdictOnly" in options  # W not written: it may stop before W is known
    out = [] if verdict_only else ["--winning-region", str(wfile)]
    p = subprocess.run([str(slugs), "--nodes", "10000", "--json", *out, *options, str(f)],
                       capture_output=True, text=True, timeout=30)
    assert p.returncode == 0, p.stderr + text
    summary = json.loads(p.stdout.strip().splitlines()[-1])
    assert summary["realizable"] == default, text
    if verdict_only:
        # stopped early only on an unrealizable verdict, and then no counts are claimed
        assert summary["stopped_early"] == (summary["winning_all_encodings"] is None), text
        assert not (summary["stopped_early"] and default), text
        assert summary["winning_all_encodings"] in (None, len(w_exp)), text
    else:
        assert summary["winning_all_encodings"] == len(w_exp), text
        check_region(wfile, w_exp, names, text)
    for sem, want in (([], default), (["--sysInitRoboticsSemantics"], robotics)):
        # plain runs (no output needs W: the verdict-only stop unless --fullFixpoint)
        r = subprocess.run([str(slugs), "--nodes", "10000", *sem, *options, str(f)],
                           capture_output=True, text=True, timeout=30)
        verdict = "realizable" if want else "unrealizable"
        assert f"RESULT: Specification is {verdict}." in r.stderr, (sem, text)
    # The dd.cudd fixpoint (upstream W recovery) on the same spec.
    game = gr1_dd.build_game(parse_slugsin(text))
    wd = gr1_dd.winning_region(game)
    assert gr1_dd.realizable(game, wd) == default
    assert gr1_dd.realizable(game, wd, robotics=True) == robotics
    assert int(game.bdd.count(wd, nvars=len(names))) == len(w_exp) if wd != game.bdd.false \
        else not w_exp


def check_region(wfile: Path, w_exp: frozenset, names: list[str], text: str) -> None:
    """The DDDMP file holds exactly the explicit W."""
    bdd, w, header = load_dddmp(wfile)
    assert sorted(header) == sorted(names)
    for v in itertools.product([False, True], repeat=len(names)):
        member = bdd.let(dict(zip(names, v, strict=True)), w) == bdd.true
        assert member == (v in w_exp), (text, v)


SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                       HealthCheck.too_slow])


@settings(max_examples=150, **SETTINGS)
@given(case=game_spec(liveness=False), options=st.sampled_from(OPTION_SETS))
def test_random_safety_specs(slugs, tmp_path, case, options):
    check(slugs, tmp_path, case, options)


@settings(max_examples=200, **SETTINGS)
@given(case=game_spec(liveness=True), options=st.sampled_from(OPTION_SETS))
def test_random_gr1_specs(slugs, tmp_path, case, options):
    check(slugs, tmp_path, case, options)
