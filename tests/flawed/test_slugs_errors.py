"""Every malformed .slugsin input is rejected with `Error: ` and its line number (exit 1),
by the native solver and by the Python parser alike."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from synth.slugs.slugsin import SlugsinError, parse_slugsin
from synth.solve.slugs_backend import SlugsError, ensure_native, solve_slugsin

HEAD = "[INPUT]\na\n[OUTPUT]\nb\n"  # lines 1-4

# (name, text, line of the error, a word the message must contain)
CASES = [
    ("unknown section", HEAD + "[SYS_TRANSITIONS]\nb\n", 5, "unknown section"),
    ("lowercase section", "[input]\na\n", 1, "unknown section"),
    ("undeclared variable", HEAD + "[SYS_TRANS]\n| b c\n", 6, "undeclared"),
    ("undeclared primed", HEAD + "[SYS_TRANS]\nc'\n", 6, "undeclared"),
    ("use before declaration", "[SYS_TRANS]\nb\n[OUTPUT]\nb\n", 2, "undeclared"),
    ("duplicate variable", HEAD + "[INPUT]\nb\n", 6, "duplicate"),
    ("duplicate in one section", "[INPUT]\na\na\n", 3, "duplicate"),
    ("output in ENV_INIT", HEAD + "[ENV_INIT]\nb\n", 6, "not allowed"),
    ("primed in ENV_INIT", HEAD + "[ENV_INIT]\na'\n", 6, "not allowed"),
    ("primed in SYS_INIT", HEAD + "[SYS_INIT]\nb'\n", 6, "not allowed"),
    ("primed output in ENV_TRANS", HEAD + "[ENV_TRANS]\n| a b'\n", 6, "not allowed"),
    ("stray token", HEAD + "[SYS_TRANS]\n& a b b\n", 6, "stray"),
    ("two variables on a line", "[INPUT]\na b\n", 2, "stray"),
    ("text after section", "[INPUT] a\n", 1, "stray"),
    ("premature end", HEAD + "[SYS_TRANS]\n& a\n", 6, "premature"),
    ("premature end in buffer", HEAD + "[SYS_TRANS]\n$ 3 a b\n", 6, "premature"),
    ("premature end after $", HEAD + "[SYS_TRANS]\n$\n", 6, "premature"),
    ("forward buffer reference", HEAD + "[SYS_TRANS]\n$ 2 ? 1 a\n", 6, "buffer reference"),
    ("buffer reference out of range", HEAD + "[SYS_TRANS]\n$ 2 a ? 5\n", 6, "buffer reference"),
    ("reference outside buffer", HEAD + "[SYS_TRANS]\n& ? 0 a\n", 6, "buffer"),
    ("empty buffer", HEAD + "[SYS_TRANS]\n$ 0\n", 6, "$ 0"),
    ("non-numeric buffer size", HEAD + "[SYS_TRANS]\n$ x a\n", 6, "number"),
    ("text before any section", "a\n[INPUT]\na\n", 1, "outside"),
    ("later error line", HEAD + "[SYS_TRANS]\nb\n\n# c\n| a\n", 9, "premature"),
    ("malformed integer bounds", "[INPUT]\nx@0.a.b\n", 2, "malformed integer"),
    ("integer bit 0 without a maximum", "[INPUT]\nx@0.3\n", 2, "malformed integer"),
    ("a NUL byte in a name", "[INPUT]\nx\x00z\n", 2, "invalid variable name"),
    ("a DEL in a name", "[OUTPUT]\nx\x7fz\n", 2, "invalid variable name"),
]


@pytest.fixture(scope="session")
def slugs() -> Path:
    return ensure_native()


@pytest.mark.parametrize("name,text,line,word", CASES, ids=[c[0] for c in CASES])
def test_native_rejects(slugs, tmp_path, name, text, line, word):
    f = tmp_path / "bad.slugsin"
    f.write_text(text)
    p = subprocess.run([str(slugs), str(f)], capture_output=True, text=True, timeout=30)
    assert p.returncode == 1
    assert "RESULT" not in p.stderr
    assert p.stderr.startswith("Error: "), p.stderr
    assert f"line {line}." in p.stderr, p.stderr
    assert word.lower() in p.stderr.lower(), p.stderr
    d = subprocess.run([str(slugs), "--distinctExitCodes", str(f)], capture_output=True, text=True)
    assert d.returncode == 1


@pytest.mark.parametrize("name,text,line,word", CASES, ids=[c[0] for c in CASES])
def test_python_parser_rejects(name, text, line, word):
    with pytest.raises(SlugsinError) as e:
        parse_slugsin(text)
    assert e.value.line == line


def test_front_end_raises(slugs, tmp_path):
    f = tmp_path / "bad.slugsin"
    f.write_text(CASES[0][1])
    with pytest.raises((SlugsError, SlugsinError)):
        solve_slugsin(f)


def test_missing_file_and_bad_options(slugs, tmp_path):
    p = subprocess.run([str(slugs), str(tmp_path / "nope.slugsin")], capture_output=True, text=True)
    assert p.returncode == 1 and p.stderr.startswith("Error: ")
    p = subprocess.run([str(slugs), "--noSuchOption", "x"], capture_output=True, text=True)
    assert p.returncode == 1 and p.stderr.startswith("Error: ")
    p = subprocess.run([str(slugs)], capture_output=True, text=True)
    assert p.returncode == 1


@pytest.mark.parametrize("option,value", [
    ("--timeLimit", "nan"), ("--timeLimit", "0"), ("--timeLimit", "inf"),
    ("--reorderShare", "nan"), ("--memoryLimit", "1e300"), ("--memoryLimit", "nan"),
    ("--nodes", "inf"),
])
def test_option_values_that_are_not_numbers_in_range(slugs, tmp_path, option, value):
    f = tmp_path / "ok.slugsin"
    f.write_text(HEAD)
    p = subprocess.run([str(slugs), option, value, str(f)], capture_output=True, text=True)
    assert p.returncode == 1 and p.stderr.startswith("Error: option " + option), p.stderr
    assert "RESULT" not in p.stderr


def test_comments_blank_lines_and_repeated_sections_are_fine(slugs, tmp_path):
    f = tmp_path / "ok.slugsin"
    f.write_text("# c\n\n[INPUT]\n  a  \n[OUTPUT]\nb\n[SYS_TRANS]\n# x\n\n$ 2 a ? 0\n"
                 "[INPUT]\nc\n[SYS_TRANS]\n| b' ! b'\n[ENV_TRANS]\n^ c a'\n")
    p = subprocess.run([str(slugs), str(f)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "RESULT: Specification is" in p.stderr
    parse_slugsin(f.read_text())
