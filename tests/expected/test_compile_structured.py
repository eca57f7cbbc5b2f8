"""Our structuredslugs -> slugsin translation against upstream's compiler, and its arithmetic.

Every ``NAME.structuredslugs`` of the corpus comes with upstream's compiled
``NAME.compiled.slugsin``; our translation must have the same variables (names, order) and every
section must be the same BDD.
"""

from __future__ import annotations

import itertools

import pytest
from dd import cudd
from support import CORPUS

from synth.slugs.slugsin import parse_slugsin
from synth.slugs.structured import StructuredError, translate_structured
from synth.solve import gr1_dd

PAIRS = sorted(CORPUS.glob("*.structuredslugs")) if CORPUS.exists() else []


def _games(text_a: str, text_b: str):
    sa, sb = parse_slugsin(text_a), parse_slugsin(text_b)
    bdd = cudd.BDD()
    return sa, sb, gr1_dd.build_game(sa, bdd), gr1_dd.build_game(sb, bdd)


@pytest.mark.skipif(not PAIRS, reason="corpus ../shared/corpus/slugs-examples not present")
@pytest.mark.parametrize("path", PAIRS, ids=lambda p: p.stem)
def test_translation_equals_upstream_compiled(path) -> None:
    ours = translate_structured(path.read_text(), str(path))
    theirs = path.with_name(path.stem + ".compiled.slugsin").read_text()
    sa, sb, ga, gb = _games(ours, theirs)
    assert sa.inputs == sb.inputs and sa.outputs == sb.outputs
    assert [(x.name, x.lo, x.hi) for x in sa.limits] == [(x.name, x.lo, x.hi) for x in sb.limits]
    assert ga.init_env == gb.init_env
    assert ga.init_sys == gb.init_sys
    assert ga.trans_env == gb.trans_env
    assert ga.trans_sys == gb.trans_sys
    assert len(ga.env_live) == len(gb.env_live)
    assert all(x == y for x, y in zip(ga.env_live, gb.env_live, strict=True))
    assert len(ga.sys_live) == len(gb.sys_live)
    assert all(x == y for x, y in zip(ga.sys_live, gb.sys_live, strict=True))


@pytest.mark.parametrize("formula,pred", [
    ("x + 2 = y", lambda x, y: x + 2 == y),
    ("x' + 1 <= y", lambda x, y: x + 1 <= y),
    ("x > y + 3", lambda x, y: x > y + 3),
    ("x >= y", lambda x, y: x >= y),
    ("x < 9", lambda x, y: x < 9),
    ("x != y", lambda x, y: x != y),
    ("x + y = 12", lambda x, y: x + y == 12),
    ("(x + 1) + y >= 14", lambda x, y: x + 1 + y >= 14),
    ("!(x = 5) -> y = 4", lambda x, y: x == 5 or y == 4),
    ("x = 5 <-> y = 7", lambda x, y: (x == 5) == (y == 7)),
    ("next(x = 6) | y = 3", lambda x, y: x == 6 or y == 3),
])
def test_integer_comparisons_with_offsets(formula: str, pred) -> None:
    """Variables with a nonzero min (x:3...10, y:2...8): values are bits + min, no wrap-around;
    next(...) primes the variables inside (x here stands for x' where it is primed)."""
    head = "[INPUT]\n[OUTPUT]\nx:3...10\ny:2...8\n"
    out = translate_structured(head + "[SYS_TRANS]\n" + formula + "\n")
    primed_x = "x'" in formula or "next(" in formula
    # keep only the translated line (the range constraints follow it)
    head_out, body = out.split("[SYS_TRANS]\n")
    one = parse_slugsin(head_out + "[SYS_TRANS]\n" + body.splitlines()[0] + "\n")
    g = gr1_dd.build_game(one)
    bdd, f = g.bdd, g.trans_sys
    for x, y in itertools.product(range(3, 11), range(2, 9)):
        xbits = {f"x@{j}" + (".3.10" if j == 0 else "") + ("'" if primed_x else ""):
                 bool((x - 3) >> j & 1) for j in range(3)}
        ybits = {f"y@{j}" + (".2.8" if j == 0 else ""): bool((y - 2) >> j & 1)
                 for j in range(3)}
        val = bdd.let({**xbits, **ybits}, f)
        assert val in (bdd.true, bdd.false)
        assert (val == bdd.true) == pred(x, y), (formula, x, y)


def test_range_constraints_and_section_order() -> None:
    out = translate_structured("[INPUT]\nt:0...5\n[OUTPUT]\na:1...4\nb\n[SYS_TRANS]\nb'\n")
    lines = out.splitlines()
    assert lines[lines.index("[INPUT]") + 1:lines.index("[INPUT]") + 4] == \
        ["t@0.0.5", "t@1", "t@2"]
    assert "a@0.1.4" in lines and "a@1" in lines and "b" in lines
    assert "## Variable limits: 0<=t'<=5" in lines and "## Variable limits: 0<=t<=5" in lines
    assert not any("<=a" in ln for ln in lines)  # 1...4 has four values: no constraint
    order = [ln for ln in lines if ln.startswith("[")]
    assert order == ["[INPUT]", "[OUTPUT]", "[ENV_TRANS]", "[ENV_INIT]", "[SYS_TRANS]"]


def test_prefix_lines_pass_through() -> None:
    line = "| ! x@0.0.3 & x@1' y"
    out = translate_structured(f"[INPUT]\nx:0...3\n[OUTPUT]\ny\n[SYS_TRANS]\n{line}\n")
    assert line in out.splitlines()


@pytest.mark.parametrize("text,msg", [
    ("[INPUT]\nx:0...3\n[SYS_TRANS]\nx * 2 = 1\n", "not supported"),
    ("[INPUT]\nx:0...3\n[SYS_TRANS]\nx - 1 = 1\n", "not supported"),
    ("[INPUT]\nx\n[SYS_TRANS]\nG x\n", "temporal"),
    ("[INPUT]\nx\n[SYS_TRANS]\nx & z\n", "unknown variable"),
    ("[INPUT]\nx:4...2\n", "min 4 > max 2"),
    ("[INPUTS]\nx\n", "unknown section"),
    ("[INPUT]\nx:0...3\n[SYS_TRANS]\nx\n", "without a comparison"),
])
def test_translation_errors(text: str, msg: str) -> None:
    with pytest.raises(StructuredError, match=msg):
        translate_structured(text, "f.structuredslugs")
