"""``synth refine`` end to end: the JSON keys, the files written, the refined spec read back by
``synth solve`` and ``synth check``, progress on stderr, bad input (exit 2, one line, nothing left
behind), and a refined spec refined again."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support import SPECS, random_grid

from synth.cli import main
from synth.model.grid import save_ascii

SPEC = """map "map.txt"
abstraction block 2
agent speed 2 start ({ar}, {ac})
target speed 1 start ({tr}, {tc})
belief partition one
always belief <= 1
planner steps 10 gain exact target random seed 0
"""


def synth(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "synth", *args], capture_output=True,
                          text=True, cwd=cwd)


@pytest.fixture(scope="module")
def spec(tmp_path_factory) -> Path:
    """A 12 x 12 map where block 2 is unrealizable and the refinement proves the spec
    realizable after several rounds (without splitting belief regions)."""
    grid = random_grid(51, 12, 12, 0.25)
    cells = np.argwhere(grid.free)
    d = tmp_path_factory.mktemp("spec")
    save_ascii(grid, d / "map.txt")
    (d / "small.surv").write_text(SPEC.format(ar=cells[0][0], ac=cells[0][1], tr=cells[-1][0],
                                              tc=cells[-1][1]))
    return d / "small.surv"


@pytest.fixture(scope="module")
def refined(spec, tmp_path_factory) -> tuple[subprocess.CompletedProcess, Path]:
    out = tmp_path_factory.mktemp("runs") / "refined"
    return synth("refine", str(spec), "--out", str(out), "--json"), out


def test_json_files_and_progress(refined):
    r, out = refined
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    for key in ("realizable", "locations", "regions", "rounds", "seconds", "spec", "blocks",
                "pictures", "stopped", "reached_fine_map", "history", "spec_check"):
        assert key in res
    assert res["realizable"] is True and res["ending"] == "realizable"
    assert res["counterplay"] is None
    assert res["rounds"] == len(res["history"]) > 1
    assert res["spec"] == str(out / "refined.surv")
    assert res["spec_check"]["same_winning_region"] is True
    assert res["spec_check"]["same_verdict"] and res["spec_check"]["same_initial_states"]
    names = {p.name for p in out.iterdir()}
    assert {"refined.surv", "refined.blocks.png", "refine_blocks.png", "refine_rounds.png",
            "refine.json", "report.md"} <= names
    if res["regions"] > 1:
        assert "refined.regions.png" in names and res["regions_image"]
    assert not [n for n in names if n.endswith(".partial")]
    assert json.loads((out / "refine.json").read_text())["locations"] == res["locations"]
    assert "round 0:" in r.stderr and "realizable" in r.stderr  # progress, one line a round
    assert "Refinement (CEGAR)" in (out / "report.md").read_text()


def test_the_refined_spec_is_a_spec(refined, tmp_path):
    """synth solve and synth check read it; the verdict and the locations are the refinement's,
    and every claim of the check is exhaustive and holds."""
    r, out = refined
    res = json.loads(r.stdout)
    s = synth("solve", res["spec"], "--backend", "explicit", "--json", cwd=tmp_path)
    assert s.returncode == 0, s.stderr
    solved = json.loads(s.stdout)
    assert solved["realizable"] is True and solved["locations"] == res["locations"]
    assert solved["winning_states"] == res["winning_states"]
    rc = main(["check", res["spec"], "--json", "--plays", "0"])
    assert rc == 0


def test_a_refined_spec_refines_again(refined, tmp_path):
    """A blocks image written by refine is a quadtree: refining the refined (realizable) spec
    stops at once with the same blocks."""
    r, _ = refined
    res = json.loads(r.stdout)
    out = tmp_path / "again"
    rc = main(["refine", res["spec"], "--out", str(out), "--json", "--no-spec-check"])
    assert rc == 0
    again = json.loads((out / "refine.json").read_text())
    assert again["realizable"] and again["rounds"] == 1
    assert again["locations"] == res["locations"]


def test_default_out_and_an_existing_out(spec, tmp_path, capsys):
    """Without --out the results go to out/NAME/refine (from the working folder); an
    existing --out folder keeps its other files."""
    r = synth("refine", str(spec), "--max-rounds", "1", "--no-spec-check", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out" / "small" / "refine" / "refined.surv").exists()
    assert "refined spec:" in r.stdout
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "mine.txt").write_text("x")
    assert main(["refine", str(spec), "--out", str(keep), "--max-rounds", "1",
                 "--no-spec-check"]) == 0
    assert (keep / "mine.txt").read_text() == "x" and (keep / "refined.surv").exists()
    assert not [p for p in keep.iterdir() if p.name.endswith(".partial")]


def test_a_written_spec_that_disagrees_exits_1(spec, tmp_path, monkeypatch, capsys):
    """The refined spec read back with another verdict, initial states or W is not a success:
    exit 1, the JSON says so in spec_check, and a line on stderr names the disagreement."""
    import synth.refine.run as refine_run

    real = refine_run.check_written_spec

    def wrong(*a, **k):
        out = real(*a, **k)
        return out | {"same_verdict": False}

    monkeypatch.setattr(refine_run, "check_written_spec", wrong)
    rc = main(["refine", str(spec), "--out", str(tmp_path / "o"), "--json"])
    assert rc == 1
    err = capsys.readouterr().err
    assert "disagrees" in err
    assert json.loads((tmp_path / "o" / "refine.json").read_text())["spec_check"][
        "same_verdict"] is False


@pytest.mark.parametrize("case", ["missing_spec", "bad_map", "forbidden"])
def test_bad_input_is_one_line_and_leaves_nothing(case, tmp_path):
    args = {"missing_spec": [str(tmp_path / "nope.surv")],
            "bad_map": [str(SPECS / "case_study.surv"), "--map", str(tmp_path / "nope.png")],
            "forbidden": [str(SPECS / "tiny_room.surv")]}[case]
    r = synth("refine", *args, "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) <= 3  # one line (+ source line and caret)
    assert not (tmp_path / "out").exists() and not list(tmp_path.glob(".out*"))
