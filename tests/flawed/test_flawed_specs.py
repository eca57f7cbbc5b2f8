"""Flawed specs, kept as data files: ``specs/NAME.surv`` and beside it ``NAME.expected``, one line
``LINE:COL: part of the message``.

The contract (DESIGN.md section 7): ``synth compile`` exits 2 and prints the one-line message
``FILE:LINE:COL: message``, then the offending source line and a caret under the column; no
traceback, and nothing is written.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from support import FLAWED

from synth.cli import main

CASES = sorted((FLAWED / "specs").glob("*.surv"))


def expected(spec: Path) -> tuple[int, int, str]:
    pos, msg = spec.with_suffix(".expected").read_text(encoding="utf-8").strip().split(": ", 1)
    line, col = (int(x) for x in pos.split(":"))
    return line, col, msg


def test_every_case_has_its_expected_message() -> None:
    assert len(CASES) >= 80
    assert sorted(p.stem for p in (FLAWED / "specs").glob("*.expected")) == [p.stem for p in CASES]


@pytest.mark.parametrize("spec", CASES, ids=lambda p: p.stem)
def test_a_flawed_spec_is_one_positioned_line_with_a_caret(spec: Path, tmp_path, capsys) -> None:
    line, col, msg = expected(spec)
    out = tmp_path / "out"
    rc = main(["compile", str(spec), "-o", str(out)])
    _, err = capsys.readouterr()
    assert rc == 2, err
    assert "Traceback" not in err
    first, *detail = err.splitlines()
    assert first.startswith(f"{spec}:{line}:{col}: "), first
    assert msg in first, first
    text = spec.read_text(encoding="utf-8")
    if not text.strip():  # an empty file has no line to show
        assert detail == []
    else:
        source, caret = detail
        assert source.strip() == text.splitlines()[line - 1].strip()
        assert caret.index("^") == col - 1 + 2  # two spaces of indent
    assert not out.exists()


def test_accepted_variants(tmp_path, monkeypatch, capsys) -> None:
    """Not flaws: a UTF-8 byte-order mark and Windows line ends in a spec; a scripted target
    file beside the spec (resolved from the spec's folder, like the map), itself with a
    byte-order mark, run from another working directory."""
    from support import MAPS

    room = (MAPS / "tiny_room.txt").as_posix()
    text = (f'map "{room}"\r\nagent speed 1 start (0, 0)\r\ntarget speed 1 start (2, 3)\r\n'
            'always belief <= 1\r\nplanner steps 3 target scripted "moves.txt"\r\n')
    d = tmp_path / "specs"
    d.mkdir()
    (d / "s.surv").write_bytes(b"\xef\xbb\xbf" + text.encode())
    (d / "moves.txt").write_bytes("\ufeff# row col\n1 3\n1, 2\n".encode())
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["compile", str(d / "s.surv"), "-o", str(tmp_path / "out")]) == 0
    rc = main(["simulate", str(d / "s.surv"), "--no-pictures", "--out", str(tmp_path / "sim")])
    assert rc == 0, capsys.readouterr().err
    assert (tmp_path / "sim" / "run.json").exists()


@pytest.mark.parametrize("separator", ["\u2028", "\u0085", "\u000c", "\u2029"])
def test_a_unicode_line_separator_in_a_comment_keeps_the_caret_on_its_line(
        tmp_path, capsys, separator) -> None:
    """Only "\\n" ends a line for the parser, so the shown line and caret are the file's
    line 5 even when a comment above holds U+2028, U+0085, a form feed or U+2029."""
    from support import MAPS

    spec = tmp_path / "s.surv"
    spec.write_text(f'map "{(MAPS / "tiny_room.txt").as_posix()}"\n# a {separator} comment\n'
                    "agent speed 1 start (0, 0)\ntarget speed 1 start (0, 1)\n"
                    "always belief <= 1 oops\n", encoding="utf-8")
    assert main(["compile", str(spec), "-o", str(tmp_path / "out")]) == 2
    first, source, caret = capsys.readouterr().err.splitlines()
    assert first.startswith(f"{spec}:5:20: unexpected 'oops'"), first
    assert source.strip() == "always belief <= 1 oops"
    assert caret.index("^") == 19 + 2


def test_classic_mac_line_ends_are_line_ends(tmp_path) -> None:
    """CR alone ends a line like LF and CR LF (the old message said "unexpected end of line;
    expected end of line")."""
    from support import MAPS

    lines = [f'map "{(MAPS / "tiny_room.txt").as_posix()}"', "agent speed 1 start (0, 0)",
             "target speed 1 start (0, 1)", "always belief <= 1"]
    for end in ("\r", "\r\n", "\n"):
        spec = tmp_path / "s.surv"
        spec.write_bytes(end.join(lines).encode() + end.encode())
        assert main(["compile", str(spec), "-o", str(tmp_path / f"out{len(end)}{ord(end[0])}")]
                    ) == 0


def test_long_region_chains_and_cycles_are_no_recursion(tmp_path, capsys) -> None:
    """A chain of 1,000 regions solves; a cycle of 3,001 is one positioned error (both used
    to raise RecursionError)."""
    from support import MAPS

    head = [f'map "{(MAPS / "tiny_room.txt").as_posix()}"', "agent speed 1 start (0, 0)",
            "target speed 1 start (0, 1)", "always belief <= 1"]
    chain = head + ["region r0 = rect (0, 0) to (1, 1)"] + [
        f"region r{i} = r{i - 1}" for i in range(1, 1000)] + ["always eventually agent in r999"]
    spec = tmp_path / "chain.surv"
    spec.write_text("\n".join(chain) + "\n")
    assert main(["compile", str(spec), "-o", str(tmp_path / "out")]) == 0
    cycle = head + [f"region c{i} = c{(i + 1) % 3001}" for i in range(3001)] + [
        "always eventually agent in c0"]
    spec = tmp_path / "cycle.surv"
    spec.write_text("\n".join(cycle) + "\n")
    assert main(["compile", str(spec), "-o", str(tmp_path / "out2")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "in a cycle of 3001 regions" in err
