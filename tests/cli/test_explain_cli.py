"""``synth explain`` end to end: the JSON contract (DESIGN.md section 7), the pictures as valid
PNG and GIF, report.md, a realizable spec, ``--map``, and bad input (one line, exit 2, no
traceback, nothing left behind)."""

from __future__ import annotations

import json

import pytest
from PIL import Image
from support import REFERENCE_MAPS, SPECS

from synth.cli import main


def run(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        rc = main(["explain", *argv])
    except SystemExit as exc:  # argparse's usage errors
        rc = int(exc.code or 0)
    out, err = capsys.readouterr()
    return rc, out, err


def test_the_json_contract_pictures_and_report(tmp_path, capsys) -> None:
    dest = tmp_path / "o"
    rc, out, err = run(capsys, str(SPECS / "tiny_ring.surv"), "--out", str(dest), "--json",
                       "--budget", "1")
    assert rc == 0, err
    res = json.loads(out)
    for key in ("realizable", "least_k", "escape", "reason", "pictures", "flips", "tried",
                "not_tried", "counterplay", "seconds", "search_seconds"):
        assert key in res, key
    assert res["realizable"] is False and res["least_k"] == 7
    assert res["escape"] and all(len(c) == 2 for c in res["escape"])
    assert "p_6 breaks" in res["reason"]
    team = any(f["parameter"] in ("camera", "cameras") for f in res["flips"])
    assert [p.rsplit("/", 1)[1] for p in res["pictures"]] == ["counterplay.png",
                                                              "counterplay.gif"] + (
        ["team.png"] if team else [])  # a camera flip found within the budget is drawn
    png, gif = (dest / "counterplay.png"), (dest / "counterplay.gif")
    assert [str(png), str(gif)] == res["pictures"][:2]
    with Image.open(png) as im:
        assert im.format == "PNG"
        im.verify()
    with Image.open(gif) as im:
        assert im.format == "GIF"
        assert im.n_frames >= len(res["counterplay"])
    report = (dest / "report.md").read_text()
    assert res["reason"] in report and "counterplay.png" in report
    saved = json.loads((dest / "explain.json").read_text())
    assert saved["reason"] == res["reason"] and saved["least_k"] == 7
    # the counter-play in map cells: state 0 is the spec's start, the last breaks p_k
    assert res["counterplay"][0]["agent"] == [0, 0]
    assert res["counterplay"][-1]["p_k"] is False
    assert not list(tmp_path.glob(".*partial"))


def test_a_realizable_spec_says_so(tmp_path, capsys) -> None:
    rc, out, err = run(capsys, str(SPECS / "tiny_room.surv"), "--out", str(tmp_path / "o"),
                       "--json", "--budget", "1")
    assert rc == 0, err
    res = json.loads(out)
    assert res["realizable"] is True and res["counterplay"] == [] and res["pictures"] == []
    assert res["least_k"] is not None and res["least_k"] <= res["k"]
    assert "realizable" in res["reason"] and (tmp_path / "o" / "report.md").exists()


def test_the_map_flag_and_the_text_output(tmp_path, capsys) -> None:
    chicago = REFERENCE_MAPS / "chicago4_45_2454_5673_32.png"
    if not chicago.exists():
        pytest.skip("the shared reference maps are not here")
    rc, out, err = run(capsys, str(SPECS / "case_study.surv"), "--map", str(chicago), "--out",
                       str(tmp_path / "o"), "--budget", "1")
    assert rc == 0, err
    assert out.startswith(("realizable", "unrealizable"))
    saved = json.loads((tmp_path / "o" / "explain.json").read_text())
    assert saved["map"].endswith("chicago4_45_2454_5673_32.png")
    assert "explain: solving" in err  # progress on stderr


@pytest.mark.parametrize("case", ["missing spec", "missing map", "out is a file",
                                  "negative budget", "nan budget", "spec error"])
def test_bad_input_is_one_line_exit_2_and_leaves_nothing(case, tmp_path, capsys) -> None:
    spec = str(SPECS / "tiny_ring.surv")
    dest = tmp_path / "o"
    argv = [spec, "--out", str(dest)]
    if case == "missing spec":
        argv[0] = str(tmp_path / "nope.surv")
    elif case == "missing map":
        argv += ["--map", str(tmp_path / "nope.txt")]
    elif case == "out is a file":
        dest.write_text("x")
    elif case == "negative budget":
        argv += ["--budget", "-1"]
    elif case == "nan budget":
        argv += ["--budget", "nan"]
    else:
        bad = tmp_path / "bad.surv"
        bad.write_text((SPECS / "tiny_ring.surv").read_text().replace("agent speed 1",
                                                                      "agent speed x"))
        argv[0] = str(bad)
    before = sorted(p.name for p in tmp_path.iterdir())
    rc, out, err = run(capsys, *argv)
    assert rc == 2
    assert out == "" and "Traceback" not in err
    lines = err.strip().splitlines()
    first = lines[0]
    assert len(lines) == 1 or case == "spec error"  # a spec error adds its line and a caret
    assert first and (case != "spec error" or "bad.surv:" in first)
    if case == "missing map":
        assert "nope.txt" in first
    if case == "out is a file":
        assert "--out" in first and dest.read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_a_camera_flip_is_drawn_on_the_map(tmp_path, capsys) -> None:
    """tiny_ring.surv flips with one camera; ``team.png`` shows it (what it watches)."""
    dest = tmp_path / "o"
    rc, out, err = run(capsys, str(SPECS / "tiny_ring.surv"), "--out", str(dest), "--json",
                       "--budget", "10")
    assert rc == 0, err
    res = json.loads(out)
    assert any(f["parameter"] == "camera" for f in res["flips"]), res["flips"]
    assert str(dest / "team.png") in res["pictures"]
    with Image.open(dest / "team.png") as im:
        assert im.format == "PNG"
        im.verify()
