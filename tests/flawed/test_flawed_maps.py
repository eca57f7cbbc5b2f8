"""Flawed maps, kept as data files: ``maps/NAME.EXT`` and beside it ``NAME.expected``, one line
``LINE:COL: part of the message`` (``-: part of the message`` where the error has no position).

The contract (DESIGN.md section 7): the map is named in the one-line message
``MAP:LINE:COL: message`` (a map error is the map file's, not the spec's), exit 2, no traceback,
nothing written; the same through ``--map`` on the command line.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from support import FLAWED, SPECS

from synth.cli import main

CASES = sorted(p for p in (FLAWED / "maps").iterdir() if p.suffix != ".expected")
SPEC = 'map "{map}"\nagent speed 1 start (0, 0)\ntarget speed 1 start (0, 1)\nalways belief <= 1\n'


def expected(path: Path) -> tuple[str, str]:
    pos, msg = (FLAWED / "maps" / f"{path.stem}.expected").read_text().strip().split(": ", 1)
    return ("" if pos == "-" else pos + ":"), msg


def test_every_case_has_its_expected_message() -> None:
    assert len(CASES) >= 25
    stems = sorted(p.stem for p in (FLAWED / "maps").glob("*.expected"))
    assert stems == sorted(p.stem for p in CASES)


def _check(err: str, path: Path) -> None:
    pos, msg = expected(path)
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"{path}:{pos}"), lines[0]
    assert msg in lines[0], lines[0]


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.name)
def test_a_flawed_map_is_one_line_naming_the_map(path: Path, tmp_path, capsys) -> None:
    spec = tmp_path / "s.surv"
    spec.write_text(SPEC.format(map=path.as_posix()))
    out = tmp_path / "out"
    assert main(["compile", str(spec), "-o", str(out)]) == 2
    _check(capsys.readouterr().err, path)
    assert not out.exists()


@pytest.mark.parametrize("path", CASES[::3], ids=lambda p: p.name)
def test_the_same_through_the_map_option(path: Path, capsys) -> None:
    assert main(["reach", str(SPECS / "tiny_room.surv"), "--map", str(path)]) == 2
    _check(capsys.readouterr().err, path)


def test_accepted_variants(tmp_path) -> None:
    """Not flaws: a UTF-8 byte-order mark, Windows line ends, trailing blanks, an upper-case
    .PNG extension, a colour or 16-bit PNG."""
    import numpy as np
    from PIL import Image

    from synth.model.grid import load_map

    plain = load_map(SPECS / "maps" / "tiny_room.txt")
    text = (SPECS / "maps" / "tiny_room.txt").read_text()
    for name, data in (("bom.txt", "\ufeff" + text), ("crlf.txt", text.replace("\n", "\r\n")),
                       ("blanks.txt", text.replace("\n", "   \n"))):
        (tmp_path / name).write_bytes(data.encode("utf-8"))
        assert load_map(tmp_path / name) == plain, name
    grey = np.where(plain.free, 255, 0).astype(np.uint8)
    Image.fromarray(grey).save(tmp_path / "UPPER.PNG")
    Image.fromarray(np.stack([grey] * 3, axis=2)).save(tmp_path / "rgb.png")
    Image.fromarray(grey.astype(np.uint16) * 257).save(tmp_path / "deep.png")
    for name in ("UPPER.PNG", "rgb.png", "deep.png"):
        assert load_map(tmp_path / name) == plain, name
