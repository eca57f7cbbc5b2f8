"""The spec language: every construct parses to what it says; every error is one positioned line
with the offending source line and a caret, and names what to do."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from support import ROOT, SPECS

from synth.compile.problem import build_problem
from synth.compile.spec import (
    Anywhere,
    Cell,
    CellList,
    Rect,
    RegionRef,
    keywords,
    parse_spec,
)
from synth.errors import SpecError, SynthError

FULL = """\
map "maps/tiny_room.txt"          # a comment
abstraction none
agent speed 2 start (0, 0)
target speed 1 start rect (1, 1) to (2, 3) + {(0, 3), (2, 0),} + depot
visibility los range 2.5
belief partition grid 2 x 1
always belief <= 2
always eventually belief <= 1
region depot = block (0, 2)
always eventually agent in depot + (2, 2)
collision forbidden
patrol window 4
planner steps 12 gain exact target scripted "moves.txt" seed 5
"""


def test_every_construct_parses() -> None:
    s = parse_spec(FULL, "x.surv")
    assert s.map_path.value == "maps/tiny_room.txt"
    assert s.block is None  # "abstraction none"
    assert s.agent_speed.value == 2 and s.agent_start.single_cell() == Cell(0, 0, s.agent_start
                                                                            .terms[0].pos)
    kinds = [type(t) for t in s.target_start.terms]
    assert kinds == [Rect, CellList, RegionRef]
    assert s.visibility.value == ("los", 2.5)
    assert s.partition.value == ("grid", 2, 1)
    assert s.objective == "G+GF" and s.k == 2 and s.k_live == 1
    assert s.collision.value == "forbidden" and s.patrol_k == 4
    assert s.planner_defaults == {"steps": 12, "gain": "exact", "target": "scripted:moves.txt",
                                  "seed": 5}
    assert list(s.regions) == ["depot"] and s.regions["depot"].terms[0].block
    assert s.goals[0].cells.text == "depot + (2, 2)"
    assert s.name == "x"


def test_defaults() -> None:
    s = parse_spec('map "m.txt"\nagent speed 1 start (0,0)\ntarget speed 1 start anywhere\n'
                   "always eventually belief <= 3", "d.surv")  # no final newline
    assert s.objective == "GF" and s.k == 3 and s.block is None and s.visibility is None
    assert s.patrol_k == 5 and s.planner_defaults["gain"] == "auto"
    assert isinstance(s.target_start.terms[0], Anywhere)
    for gain in ("exact", "cnn", "hybrid", "auto"):
        t = parse_spec(f'map "m.txt"\nagent speed 1 start (0,0)\ntarget speed 1 start anywhere\n'
                       f"always belief <= 3\nplanner gain {gain}\n", "g.surv")
        assert t.planner_defaults["gain"] == gain


def test_problem_of_the_full_spec() -> None:
    p = build_problem(parse_spec(FULL, str(SPECS / "full.surv")))
    g = p.game
    assert p.objective == "G+GF" and g.collision == "forbidden" and g.n_regions == 2
    # depot = block (0, 2) is the cell (0, 2) (no abstraction), plus (2, 2)
    assert p.goals[0].mask.sum() == 2
    # the initial knowledge: each start cell seen from (0, 0) concretely, the rest as a belief
    covered = np.zeros(g.n, dtype=bool)
    for v in g.init_values:
        covered |= g.gamma(int(v))
    cells = {(int(r), int(c)) for r, c in p.arena.coords[covered]}
    want = {(r, c) for r in (1, 2) for c in (1, 2, 3)} | {(0, 3), (2, 0), (0, 2)}
    assert want <= cells  # a belief covers whole regions, so it may cover more


def _err(text: str, file: str = "e.surv") -> SynthError:
    with pytest.raises(SynthError) as info:
        p = parse_spec(text, file)
        build_problem(p)
    return info.value


BASE = 'map "maps/tiny_room.txt"\nagent speed 1 start (0, 0)\ntarget speed 1 start (2, 3)\n'


@pytest.mark.parametrize("text,line,col,msg", [
    ("agnet speed 4\n", 1, 1, "unknown keyword 'agnet' (did you mean 'agent'?)"),
    ("mapp \"m\"\n", 1, 1, "unknown keyword 'mapp' (did you mean 'map'?)"),
    (BASE + "visibility permisive\n", 4, 12, "did you mean 'permissive'?"),
    (BASE + "belief partition grd 2 x 2\n", 4, 18, "did you mean 'grid'?"),
    (BASE + "always belief <= 0\n", 4, 18, "k must be >= 1, got 0"),
    (BASE + "always eventually belief <= -2\n", 4, 29, "k must be >= 1, got -2"),
    ('map "m"\nagent speed 0 start (0, 0)\n', 2, 13, "agent speed must be >= 1, got 0"),
    ('map "m"\ntarget speed -1\n', 2, 14, "target speed must be >= 1"),
    (BASE + "agent speed 2\n", 4, 7, "agent speed given twice (first on line 2)"),
    (BASE + "region a = b\nregion b = (0, 0) + a\n", 5, 21,
     "regions refer to each other in a cycle: a -> b -> a"),
    (BASE + "region depot = anywhere\nalways eventually agent in dpot\n", 5, 28,
     "unknown region 'dpot' (did you mean 'depot'?)"),
    (BASE + "region rect = anywhere\n", 4, 8, "'rect' is a keyword"),
    (BASE + "always belief < 1\n", 4, 15, "expected '<='"),
    (BASE + "agent speed 1 start (0,0\n", 4, 25, "expected ')'"),
    ('map "m"\nagent start anywhere\n', 2, 13, "the agent starts on one cell"),
    (BASE, 1, 1, "missing a surveillance requirement"),
    ('agent speed 1 start (0, 0)\n', 1, 1, "missing a map"),
    (BASE + "abstraction block 0\n", 4, 19, "block size must be >= 1"),
    (BASE + "belief partition grid 0 x 2\n", 4, 23, "partition rows must be >= 1"),
    (BASE + "patrol window 0\n", 4, 15, "patrol window must be >= 1"),
])
def test_parse_errors(text: str, line: int, col: int, msg: str) -> None:
    e = _err(text)
    assert isinstance(e, SpecError)
    assert (e.file, e.line, e.col) == ("e.surv", line, col), str(e)
    assert msg in e.message
    assert str(e).startswith(f"e.surv:{line}:{col}: ")
    assert "\n" not in str(e)
    src, caret = e.detail.splitlines()
    assert src.strip() == text.splitlines()[line - 1].strip()
    assert caret.index("^") == col - 1 + 2  # two spaces of indent


REQ = "always belief <= 1\n"


@pytest.mark.parametrize("text,line,col,msg", [
    ('map "maps/nope.txt"\n' + BASE.split("\n", 1)[1] + REQ, 1, 5, "map file not found"),
    (BASE.replace("start (0, 0)", "start (9, 0)") + REQ, 2, 21, "outside the map"),
    (BASE.replace("start (2, 3)", "start (-1, 3)") + REQ, 3, 22, "outside the map"),
    ('map "maps/tiny_ring.txt"\nagent speed 1 start (2, 2)\ntarget speed 1 start (0, 0)\n'
     + REQ, 2, 21, "cell (2, 2) is an obstacle"),
    ('map "maps/tiny_ring.txt"\nagent speed 1 start (0, 0)\ntarget speed 1 start '
     "rect (1, 1) to (3, 3)\n" + REQ, 3, 22, "has no free cell"),
    ('map "maps/tiny_ring.txt"\nabstraction block 2\nagent speed 1 start (0, 0)\n'
     "target speed 1 start (4, 4)\nalways belief <= 2\nalways eventually agent in (0, 1)\n",
     6, 28, "contains no whole block of size 2"),
    (BASE + REQ + 'belief partition image "labels/nope.png"\n', 5, 24, "not found"),
    (BASE + REQ + 'belief partition image "labels/rooms_64_quadrants.txt"\n', 5, 24,
     "region image is 16 x 16, but the map is 3 x 4"),
    ('map "maps/rooms_64.txt"\nagent speed 1 start (1, 1)\ntarget speed 1 start (1, 2)\n'
     + REQ + "belief partition grid 9 x 9\n", 5, 18, "81 belief regions; at most 64"),
    ('map "maps/tiny_room.txt"\nabstraction block 4\nagent speed 1 start (0, 0)\n'
     "target speed 1 start (0, 1)\n" + REQ, 2, 19, "at least 2 are needed"),
])
def test_problem_errors(text: str, line: int, col: int, msg: str) -> None:
    file = str(SPECS / "e.surv")
    e = _err(text, file)
    assert (e.line, e.col) == (line, col), str(e)
    assert msg in e.message, str(e)
    assert e.detail and "^" in e.detail


def test_errors_in_the_map_file_point_into_the_map(tmp_path: Path) -> None:
    (tmp_path / "bad.txt").write_text("..\n.x\n")
    (tmp_path / "s.surv").write_text('map "bad.txt"\nagent speed 1 start (0, 0)\n'
                                     "target speed 1 start (0, 1)\nalways belief <= 1\n")
    from synth.compile import load_problem

    with pytest.raises(SynthError) as info:
        load_problem(tmp_path / "s.surv")
    assert str(info.value).startswith(f"{tmp_path / 'bad.txt'}:2:2: ")


def test_region_label_images(tmp_path: Path) -> None:
    """A label image may have the map's shape (majority label per block) or the game grid's."""
    from PIL import Image

    (tmp_path / "m.txt").write_text("....\n....\n....\n....\n")
    labels = np.zeros((4, 4), dtype=np.uint8)
    labels[:, 2:] = 200
    labels[0, 0] = 200  # a minority inside block (0, 0)
    Image.fromarray(labels).save(tmp_path / "lab.png")
    (tmp_path / "g.txt").write_text("ab\ncc\n")
    for img, want in (("lab.png", [0, 1, 0, 1]), ("g.txt", [0, 1, 2, 2])):
        text = ('map "m.txt"\nabstraction block 2\nagent speed 1 start (0, 0)\n'
                f'target speed 1 start anywhere\nbelief partition image "{img}"\n'
                "always belief <= 3\n")
        p = build_problem(parse_spec(text, str(tmp_path / "s.surv")))
        got = p.game.regions.tolist()
        # regions are relabelled 0..m-1 in sorted label order
        assert got == want, (img, got)


def test_keywords_are_documented() -> None:
    doc = (ROOT / "docs" / "spec-language.md").read_text()
    missing = [k for k in keywords() if re.fullmatch(r"[a-z]+", k) and f"{k}" not in doc]
    assert not missing, missing
