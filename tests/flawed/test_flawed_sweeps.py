"""Flawed sweep files, kept as data: ``sweeps/NAME.toml`` and beside it ``NAME.expected``, one
line ``FILE:LINE:COL: part of the message`` (FILE relative to ``sweeps/``: the sweep file
itself, or the spec or map it names when that is the flawed input).

The contract (DESIGN.md section 7): ``synth sweep`` exits 2 with that one line (a spec error
adds its source line and caret), no traceback, before any task runs, and nothing is written:
the output folder is not created.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from support import FLAWED

from synth.cli import main

FOLDER = FLAWED / "sweeps"
CASES = sorted(FOLDER.glob("*.toml"))


def test_every_case_has_its_expected_message() -> None:
    assert len(CASES) >= 30
    assert sorted(p.stem for p in FOLDER.glob("*.expected")) == [p.stem for p in CASES]


@pytest.mark.parametrize("case", CASES, ids=lambda p: p.stem)
def test_a_flawed_sweep_file_is_one_line_and_exit_2(case: Path, tmp_path, capsys) -> None:
    where, msg = case.with_suffix(".expected").read_text(encoding="utf-8").rstrip("\n") \
        .split(": ", 1)
    file, *pos = where.split(":")
    out = tmp_path / "out"
    rc = main(["sweep", str(case), "--out", str(out)])
    _, err = capsys.readouterr()
    assert rc == 2, err
    assert "Traceback" not in err
    first, *detail = err.splitlines()
    assert first.startswith(":".join([str(FOLDER / file), *pos]) + ": "), first
    assert msg in first, first
    assert len(detail) in ((0,) if file.endswith(".toml") else (0, 2)), err
    assert not out.exists()


def test_a_sweep_file_that_is_not_text(tmp_path, capsys) -> None:
    bad = tmp_path / "s.toml"
    bad.write_bytes(b'specs = ["a.surv"]\n# caf\xe9\n')
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err == f"{bad}:2:6: not UTF-8 text\n"
    bad.write_bytes(b"\x00\x01binary")
    assert main(["sweep", str(bad)]) == 2
    assert "binary data" in capsys.readouterr().err
    assert main(["sweep", str(tmp_path)]) == 2
    assert "a folder, not a sweep file" in capsys.readouterr().err
    assert main(["sweep", str(tmp_path / "none.toml")]) == 2
    assert "sweep file not found" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_usage_errors(tmp_path, capsys) -> None:
    case = FOLDER / "k_zero.toml"
    assert main(["sweep", str(FLAWED.parent.parent / "specs" / "sweeps" / "tiny.toml"),
                 "--scheduler", "tcp://127.0.0.1:1", "--workers", "2"]) == 2
    assert "--workers" in capsys.readouterr().err
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["sweep", str(case), "--out", str(f)]) == 2  # the sweep file is checked first
    assert "grid.k" in capsys.readouterr().err
    good = tmp_path / "good.toml"
    good.write_text(f'specs = ["{FLAWED.parent.parent / "specs" / "tiny_room.surv"}"]\n')
    assert main(["sweep", str(good), "--out", str(f)]) == 2
    assert capsys.readouterr().err == f"--out {f}: exists and is not a folder\n"


def test_an_unreachable_scheduler_is_one_line_and_nothing_is_written(tmp_path, monkeypatch,
                                                                      capsys) -> None:
    import synth.sweep.engine as engine

    monkeypatch.setattr(engine, "CONNECT_SECONDS", 1.0)
    tiny = FLAWED.parent.parent / "specs" / "sweeps" / "tiny.toml"
    out = tmp_path / "out"
    assert main(["sweep", str(tiny), "--scheduler", "tcp://127.0.0.1:9", "--out",
                 str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("--scheduler tcp://127.0.0.1:9: cannot connect: ") and \
        err.count("\n") == 1, err
    assert not out.exists()
