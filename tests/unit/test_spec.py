"""The spec language: every construct parses to what it says; an error is one positioned line
with the offending source line and a caret (the flawed specs are in tests/flawed/specs)."""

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
    # a scripted target's file is resolved from the spec's folder, like the map
    moves = Path("x.surv").resolve().parent / "moves.txt"
    assert s.planner_defaults == {"steps": 12, "gain": "exact", "target": f"scripted:{moves}",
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


BASE = 'map "maps/tiny_room.txt"\nagent speed 1 start (0, 0)\ntarget speed 1 start (2, 3)\n'


def test_an_error_carries_its_position_and_the_source_line() -> None:
    """The flawed specs themselves are data files (tests/flawed/specs); here the error object."""
    text = BASE + "visibility permisive\n"
    with pytest.raises(SpecError) as info:
        parse_spec(text, "e.surv")
    e = info.value
    assert (e.file, e.line, e.col) == ("e.surv", 4, 12)
    assert str(e).startswith("e.surv:4:12: ") and "\n" not in str(e)
    src, caret = e.detail.splitlines()
    assert src.strip() == "visibility permisive" and caret.index("^") == 11 + 2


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
