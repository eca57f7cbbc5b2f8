"""Both lowerings describe the IR's game, state by state (tests/oracles/lowering.py).

For the direct ``.slugsin`` and for the ``.structuredslugs`` after our own translation, every
section's BDD (built by the independent parser synth.slugs.slugsin / synth.solve.gr1_dd) is
tabulated on every valid encoding and compared with the IR; the GR(1) fixpoint on the file gives
exactly W = CPre(W_explicit) and W & S = W_explicit, and the same verdict.  Hypothesis draws
random small maps and random specs over every construct that changes the game.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from dd import cudd
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from oracles.lowering import check_slugsin, expected
from support import SPECS, random_grid

from synth.compile import compile_problem, load_problem, parse_spec
from synth.compile.dag import bdd_line
from synth.compile.encoding import Encoding
from synth.compile.problem import build_problem
from synth.compile.relations import Relations
from synth.errors import SpecError
from synth.model.grid import save_ascii
from synth.slugs.decode import Codes, Evaluator, decode_winning
from synth.slugs.slugsin import parse_slugsin
from synth.slugs.structured import translate_structured
from synth.solve import gr1_dd

SMALL_SPECS = ["tiny_ring.surv", "tiny_room.surv", "tiny_corridor.surv"]


def _check_both(problem, order: str = "target-first") -> None:
    compiled = compile_problem(problem, order=order)
    exp = expected(problem)
    assert check_slugsin(problem, compiled.slugsin, exp, order=order) == []
    assert check_slugsin(problem, translate_structured(compiled.structured), exp,
                         order=order) == []


@pytest.mark.parametrize("order", ["target-first", "interleaved"])
@pytest.mark.parametrize("name", SMALL_SPECS)
def test_shipped_small_specs_match_the_ir(name: str, order: str) -> None:
    _check_both(load_problem(SPECS / name), order)


# random specs ----------------------------------------------------------------------------------
@st.composite
def random_specs(draw) -> tuple[str, np.ndarray]:
    h = draw(st.integers(2, 5))
    w = draw(st.integers(2, 5))
    grid = random_grid(draw(st.integers(0, 10_000)), h, w, density=draw(st.sampled_from(
        [0.0, 0.2, 0.35])))
    free = np.argwhere(grid.free)
    pick = st.integers(0, len(free) - 1)
    ar, ac = free[draw(pick)]
    lines = ['map "m.txt"']
    block = draw(st.sampled_from([None, None, 2])) if min(h, w) >= 4 else None
    if block:
        lines.append(f"abstraction block {block}")
    lines.append(f"agent speed {draw(st.integers(1, 2))} start ({ar}, {ac})")
    tkind = draw(st.sampled_from(["cell", "anywhere", "rect", "list"]))
    if tkind == "cell":
        tr, tc = free[draw(pick)]
        tstart = f"({tr}, {tc})"
    elif tkind == "anywhere":
        tstart = "anywhere"
    elif tkind == "rect":
        (r0, c0), (r1, c1) = free[draw(pick)], free[draw(pick)]
        tstart = f"rect ({r0}, {c0}) to ({r1}, {c1})"
    else:
        cells = {tuple(free[draw(pick)]) for _ in range(draw(st.integers(1, 3)))}
        tstart = "{" + ", ".join(f"({r}, {c})" for r, c in sorted(cells)) + "}"
    lines.append(f"target speed {draw(st.integers(1, 2))} start {tstart}")
    vis = draw(st.sampled_from(["permissive", "los", "permissive range 2"]))
    lines.append(f"visibility {vis}")
    part = draw(st.sampled_from(["one", "grid 2 x 2", "grid 1 x 3", "grid 3 x 2"]))
    lines.append(f"belief partition {part}")
    objective = draw(st.sampled_from(["G", "GF", "G+GF"]))
    if objective in ("G", "G+GF"):
        lines.append(f"always belief <= {draw(st.integers(1, 4))}")
    if objective in ("GF", "G+GF"):
        lines.append(f"always eventually belief <= {draw(st.integers(1, 3))}")
    if draw(st.booleans()):
        gr, gc = free[draw(pick)]
        lines.append(f"always eventually agent in rect (0, 0) to ({gr}, {gc}) + anywhere"
                     if block and draw(st.booleans()) else
                     f"always eventually agent in rect (0, 0) to ({h - 1}, {w - 1})")
    lines.append(f"collision {draw(st.sampled_from(['allowed', 'forbidden']))}")
    return "\n".join(lines) + "\n", grid.free


@settings(max_examples=40, deadline=None)
@given(random_specs())
def test_random_specs_both_lowerings_match_the_ir(case) -> None:
    text, free = case
    with tempfile.TemporaryDirectory() as tmp:
        from synth.model.grid import GridMap

        save_ascii(GridMap(free), Path(tmp) / "m.txt")
        try:
            problem = build_problem(parse_spec(text, str(Path(tmp) / "r.surv")))
        except SpecError as exc:  # e.g. an abstraction with a single location
            assume("at least 2" not in str(exc))
            raise
        _check_both(problem)


# the winning-region relation, spelled out ------------------------------------------------------
def test_slugs_w_is_cpre_of_explicit_w_and_can_differ() -> None:
    """In the corridor, W_slugs = CPre(W_explicit) strictly contains W_explicit: a state that
    violates p_1 now still has every successor answered inside W_explicit."""
    text = ('map "maps/tiny_corridor.txt"\nagent speed 1 start (1, 1)\n'
            "target speed 1 start anywhere\nalways belief <= 1\n")
    problem = build_problem(parse_spec(text, str(SPECS / "corridor_k1.surv")))
    exp = expected(problem)
    g = gr1_dd.build_game(parse_slugsin(compile_problem(problem).slugsin))
    enc = Encoding.of(problem)
    codes = Codes(enc.agent, enc.target, enc.agent_code, enc.value_code)
    w = decode_winning(g.bdd, gr1_dd.winning_region(g), codes)
    assert np.array_equal(w, exp.cpre_winning)
    assert np.array_equal(w & exp.safe, exp.winning)
    assert (w & ~exp.safe).sum() == 1


# BDD building blocks ---------------------------------------------------------------------------
@pytest.mark.parametrize("order", ["target-first", "interleaved"])
def test_point_sets_roundtrip_through_bdds_and_dag_lines(order: str) -> None:
    """A random relation over (a, t') built from its points (synth.compile.nodes) holds exactly
    at those points, in the manager and after a trip through a slugsin line and the parser."""
    problem = load_problem(SPECS / "tiny_corridor.surv")
    enc = Encoding.of(problem, order)
    rel = Relations(problem, enc)
    every_a = np.array([(r, c) for r in range(enc.ar.size) for c in range(enc.ac.size)])
    every_t = np.array([(r, c) for r in range(enc.tr.size) for c in range(enc.tc.size)])
    ia, it = np.meshgrid(np.arange(len(every_a)), np.arange(len(every_t)), indexing="ij")
    ia, it = ia.ravel(), it.ravel()
    rng = np.random.default_rng(3)
    for density in (0.0, 0.1, 0.5, 1.0):
        keep = rng.random(len(ia)) < density
        f = rel.pairs(rel.A, rel.Tp, every_a[ia[keep]], every_t[it[keep]])
        for g, want in ((f, keep), (~f, ~keep)):
            text = ("[INPUT]\n" + "\n".join(enc.inputs) + "\n[OUTPUT]\n"
                    + "\n".join(enc.outputs) + "\n[SYS_TRANS]\n" + bdd_line(rel.bdd, g) + "\n")
            game = gr1_dd.build_game(parse_slugsin(text))
            for manager, h in ((rel.bdd, g), (game.bdd, game.trans_sys)):
                ev = Evaluator(manager, h, [enc.ar, enc.ac, (enc.tr, True), (enc.tc, True)])
                got = ev([every_a[ia, 0], every_a[ia, 1], every_t[it, 0], every_t[it, 1]])
                assert np.array_equal(got, want)


def test_dag_line_has_no_forward_references() -> None:
    bdd = cudd.BDD()
    bdd.declare("x", "y", "z", "u")
    f = bdd.add_expr(r"(x /\ ~ y) \/ (y /\ z) \/ (~ x /\ z /\ u) \/ (x /\ u)")
    tokens = bdd_line(bdd, f).split()
    assert tokens[0] == "$" and int(tokens[1]) >= 1
    n = int(tokens[1])
    pos = 2

    def formula(refs: list[int]) -> None:
        nonlocal pos
        tok = tokens[pos]
        pos += 1
        if tok == "!":
            formula(refs)
        elif tok in ("&", "|", "^"):
            formula(refs)
            formula(refs)
        elif tok == "?":
            refs.append(int(tokens[pos]))
            pos += 1
        else:
            assert tok in ("0", "1", "x", "y", "z", "u")

    for i in range(n):
        refs: list[int] = []
        formula(refs)
        assert all(r < i for r in refs), (i, refs)
    assert pos == len(tokens)
