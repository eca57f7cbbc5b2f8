"""The README's commands as written: the synopsis equals the real parsers (every option shown
exists, every option that exists is shown, with the same choices), the "Try it" commands run,
and every file, make target and module the README names exists."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest
from support import ROOT

from synth.cli import build_parser, main

README = (ROOT / "README.md").read_text()


def code_blocks(after: str) -> list[str]:
    """The fenced blocks of the README section whose heading is ``after``."""
    section = README.split(f"## {after}\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```\n(.*?)```", section, flags=re.S)


def synopsis() -> dict[str, str]:
    """The command line block, one joined line per subcommand."""
    lines: list[str] = []
    for raw in code_blocks("The command line")[0].splitlines():
        if raw.startswith((" ", "\t")) and lines:
            lines[-1] += " " + raw.strip()
        elif raw.strip():
            lines.append(raw.strip())
    out = {}
    for line in lines:
        words = line.split()
        assert words[0] == "synth", line
        out[words[1]] = line
    return out


def subparsers() -> dict:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
    return sub.choices


def test_the_synopsis_lists_every_subcommand() -> None:
    assert sorted(synopsis()) == sorted(subparsers())


@pytest.mark.parametrize("name", sorted(subparsers()))
def test_the_synopsis_matches_the_parser(name: str) -> None:
    line = synopsis()[name]
    shown = set(re.findall(r"(?<![\w-])(--?[a-zA-Z][\w-]*)", line))
    actions = [a for a in subparsers()[name]._actions if "-h" not in a.option_strings]
    known = {o for a in actions for o in a.option_strings}
    assert shown <= known, f"{name}: the README shows options that do not exist: {shown - known}"
    for a in actions:
        if a.option_strings:
            assert set(a.option_strings) & shown, f"{name}: {a.option_strings} not in the README"
            if a.choices:
                flag = next(o for o in a.option_strings if o in shown)
                m = re.search(rf"{re.escape(flag)} ([\w|:]+)", line)
                assert m and set(m.group(1).split("|")) == set(a.choices), (name, flag)
        else:
            assert a.metavar in line.split(), (name, a.metavar)


TRY = [line for line in code_blocks("The command line")[1].splitlines() if line.strip()]


@pytest.mark.parametrize("command", TRY)
def test_the_try_it_commands_run_as_written(command: str, tmp_path, monkeypatch, capsys) -> None:
    """Run from a fresh working directory that has the repository's specs (the outputs land
    there), with this interpreter for ``.venv/bin/synth``."""
    words = command.split()
    assert words[0] == ".venv/bin/synth"
    (tmp_path / "specs").symlink_to(ROOT / "specs")
    monkeypatch.chdir(tmp_path)
    rc = main(words[1:])
    out, err = capsys.readouterr()
    assert rc == 0, err
    if "--json" in words:
        json.loads(out)
    if words[1] == "compile":
        dest = tmp_path / words[words.index("-o") + 1]
        assert sorted(p.suffix for p in dest.iterdir()) == [".json", ".slugsin",
                                                            ".structuredslugs"]
    if words[1] == "check":
        assert "SOUND: all" in out and "exhaustive" in out


def test_named_files_make_targets_and_modules_exist() -> None:
    """Files named in the sections on running the toolkit (up to "Layout"), make targets and
    variables, and the options of ``python -m`` modules, anywhere in the README."""
    commands = README.split("\n## Layout\n", 1)[0]
    for path in set(re.findall(r"`((?:\.\./shared|specs|docs|tests|bench|tools|synth|"
                               r"gain_model)/[^`\s*]*[\w/])`", commands)):
        assert (ROOT / path).exists() or "NAME" in path or "{" in path, path
    makefile = (ROOT / "Makefile").read_text()
    for target in set(re.findall(r"`?make ([\w-]+)", README)):
        if target not in ("check",):
            assert re.search(rf"^{re.escape(target)}:", makefile, flags=re.M), target
    for var in set(re.findall(r"make synth (\w+)=", README)):
        assert f"$({var})" in makefile, var
    for module, flags in re.findall(r"\.venv/bin/python -m ([\w.]+)((?: \S+)*)", README):
        help_text = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True,
                                   text=True, cwd=ROOT, timeout=120).stdout
        for flag in re.findall(r"(--[\w-]+)", flags):
            assert flag in help_text, (module, flag)
