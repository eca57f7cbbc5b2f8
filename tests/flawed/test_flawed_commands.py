"""Flawed command lines, kept as data files: ``commands/NAME.cmd`` and beside it
``NAME.expected``.

``NAME.cmd``: ``#`` comment lines (what is wrong), set-up lines, then the command line
(``synth ...``, split like a shell would).  Set-up, each relative to a fresh folder ``{tmp}``
that is also the working directory:

* ``@file PATH`` an empty file; ``@dir PATH`` a folder; ``@write PATH TEXT`` a file with TEXT
  (``\\n``, ``\\xNN`` escapes); ``@exec PATH TEXT`` the same, executable;
* ``@env NAME=VALUE`` and ``@unsetenv NAME``: the environment.

Placeholders: ``{tmp}``, ``{specs}`` (the shipped specs), ``{flawed}`` (this folder's parent).

``NAME.expected``: ``exit: CODE``, ``stderr: TEXT`` (part of the first line of stderr) and
optionally ``lines: N`` (default 1; the stage lines ``[i/6] ...`` of ``synth main`` are progress,
not messages, and do not count).  The contract (DESIGN.md section 7): that exit code, N lines
on stderr and no traceback, and nothing left behind: the folder holds exactly what the set-up made.
"""

from __future__ import annotations

import os
import re
import shlex
from pathlib import Path

import pytest
from support import FLAWED, SPECS

from synth.cli import main

CASES = sorted((FLAWED / "commands").glob("*.cmd"))
PROGRESS = re.compile(r"^\[\d+/\d+\] ")  # the stage lines of `synth main`, not messages


def _unescape(text: str) -> bytes:
    return text.encode("latin-1").decode("unicode_escape").encode("latin-1")


def parse_case(path: Path, tmp: Path) -> tuple[list[str], list[str], dict[str, str | None]]:
    """(set-up lines, argv, environment changes) of a case, placeholders filled in."""
    fill = {"tmp": str(tmp), "specs": str(SPECS), "flawed": str(FLAWED)}
    setup, env, argv = [], {}, None
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        line = line.format(**fill)
        if line.startswith("@env "):
            k, v = line[5:].split("=", 1)
            env[k] = v
        elif line.startswith("@unsetenv "):
            env[line[10:].strip()] = None
        elif line.startswith("@"):
            setup.append(line)
        else:
            argv = shlex.split(line)
    assert argv and argv[0] == "synth", path
    return setup, argv[1:], env


def run_setup(setup: list[str], tmp: Path) -> None:
    for line in setup:
        kind, rest = line.split(" ", 1)
        name, _, text = rest.partition(" ")
        p = tmp / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if kind == "@dir":
            p.mkdir(parents=True, exist_ok=True)
        elif kind == "@file":
            p.write_bytes(b"")
        elif kind in ("@write", "@exec"):
            p.write_bytes(_unescape(text))
            if kind == "@exec":
                p.chmod(0o755)
        else:  # pragma: no cover
            raise AssertionError(f"unknown set-up {kind}")


def expected(path: Path) -> dict[str, str]:
    out = {}
    for line in path.with_suffix(".expected").read_text().splitlines():
        k, v = line.split(": ", 1)
        out[k] = v
    return out


def snapshot(tmp: Path) -> set[str]:
    return {str(p.relative_to(tmp)) for p in tmp.rglob("*")}


def test_every_case_has_its_expected_result() -> None:
    assert len(CASES) >= 60
    assert sorted(p.stem for p in (FLAWED / "commands").glob("*.expected")) == \
        [p.stem for p in CASES]


@pytest.mark.parametrize("case", CASES, ids=lambda p: p.stem)
def test_a_flawed_command_is_one_line_and_leaves_nothing(case: Path, tmp_path, monkeypatch,
                                                         capsys) -> None:
    setup, argv, env = parse_case(case, tmp_path)
    run_setup(setup, tmp_path)
    for k, v in env.items():
        if v is None:
            monkeypatch.delenv(k, raising=False)
        else:
            monkeypatch.setenv(k, v)
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's usage errors
        rc = exc.code
    err = capsys.readouterr().err
    want = expected(case)
    fill = {"tmp": str(tmp_path), "specs": str(SPECS), "flawed": str(FLAWED)}
    assert rc == int(want["exit"]), err
    assert "Traceback" not in err
    lines = [x for x in err.splitlines() if not PROGRESS.match(x)]
    assert len(lines) == int(want.get("lines", 1)), err
    assert want["stderr"].format(**fill) in lines[0], lines[0]
    assert snapshot(tmp_path) == before, sorted(snapshot(tmp_path) - before)
    assert not os.environ.get("SYNTH_LEFTOVER")


def test_a_relative_solver_path_stays_a_path(tmp_path, monkeypatch, capsys) -> None:
    """Not a flaw: ``--slugs ./myslugs`` is the file in the working directory (the ``./`` used
    to be dropped, which made it a command name looked up on PATH)."""
    import shutil

    from synth.solve.slugs_backend import ensure_native

    shutil.copy(ensure_native(), tmp_path / "myslugs")
    monkeypatch.chdir(tmp_path)
    rc = main(["solve", str(SPECS / "tiny_room.surv"), "--backend", "native", "--slugs",
               "./myslugs", "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert '"realizable": true' in out
